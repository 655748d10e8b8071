#include "odil/sim/mjcf.h"

#include <algorithm>
#include <cctype>
#include <cstring>
#include <iomanip>
#include <optional>
#include <sstream>

#include "odil/sim/mujoco_conversions.h"

namespace odil::sim {

using geometry::Pose;
using robot::Arm;

Eigen::Matrix3d MujocoCameraFromOpticalRotation(const Eigen::Matrix3d& R_F_optical) {
  return R_F_optical * Eigen::Vector3d(1.0, -1.0, -1.0).asDiagonal();
}

namespace {

std::string Num(double v) {
  std::ostringstream os;
  os << std::setprecision(12) << v;
  return os.str();
}

std::string Vec(const Eigen::Vector3d& v) { return Num(v.x()) + " " + Num(v.y()) + " " + Num(v.z()); }

// pos="..." quat="..." attributes of a pose (MuJoCo quaternions are w x y z).
std::string PoseAttrs(const Pose& X) {
  return "pos=\"" + Vec(X.translation()) + "\" quat=\"" + QuatToMujocoString(X.rotation()) + "\"";
}

std::string CameraAttrs(const Pose& X_F_optical) {
  const Eigen::Matrix3d R = MujocoCameraFromOpticalRotation(X_F_optical.rotation_matrix());
  return "pos=\"" + Vec(X_F_optical.translation()) + "\" xyaxes=\"" + Vec(R.col(0)) + " " +
         Vec(R.col(1)) + "\"";
}

std::string ReplaceAll(std::string s, const std::string& from, const std::string& to) {
  for (std::size_t pos = s.find(from); pos != std::string::npos; pos = s.find(from, pos + to.size())) {
    s.replace(pos, from.size(), to);
  }
  return s;
}

// Adds the texture image(s) and the material to the asset section.
/// The one colour of a plain object (ObjectInstance::plain): its first material's base colour,
/// as that material's print would have it.
cv::Vec3d PlainColour(const ObjectInstance& inst) {
  if (inst.object.materials.empty()) return {0.5, 0.5, 0.5};
  TextureSpec spec = inst.object.materials.front().texture;
  spec.seed += inst.texture_seed_offset;
  if (spec.base_rgb[0] >= 0.0) {
    const cv::Vec3d given(spec.base_rgb[0], spec.base_rgb[1], spec.base_rgb[2]);
    return inst.recoloured ? LookalikeColour(given) : given;
  }
  const cv::Vec3b c = GenerateTexture(spec).at<cv::Vec3b>(0, 0);
  return {c[0] / 255.0, c[1] / 255.0, c[2] / 255.0};
}

/// `plain_rgb`: draw the material in this one colour, without its print (a plain object).
/// `recoloured`: a given base colour is drawn as LookalikeColour of it (ObjectInstance).
void AddMaterial(const MaterialSpec& m, const std::string& full_name, std::uint64_t seed_offset,
                 bool recoloured, std::ostringstream& assets, GeneratedModel& out,
                 const std::optional<cv::Vec3d>& plain_rgb = std::nullopt) {
  static const char* kFaces[] = {"fileright", "fileleft", "fileup", "filedown", "filefront",
                                 "fileback"};
  const std::string file_base = "tex_" + ReplaceAll(full_name, "/", "_");
  TextureSpec spec = m.texture;
  spec.seed += seed_offset;
  if (plain_rgb) {
    spec.pattern = TexturePattern::kUniform;
    for (int k = 0; k < 3; ++k) spec.base_rgb[k] = (*plain_rgb)[k];
  } else if (recoloured && spec.base_rgb[0] >= 0.0) {
    const cv::Vec3d other =
        LookalikeColour(cv::Vec3d(spec.base_rgb[0], spec.base_rgb[1], spec.base_rgb[2]));
    for (int k = 0; k < 3; ++k) spec.base_rgb[k] = other[k];
  }
  if (m.cube) {
    assets << "    <texture name=\"" << full_name << "\" type=\"cube\"";
    for (int face = 0; face < 6; ++face) {
      TextureSpec face_spec = spec;
      face_spec.seed = spec.seed * 7919 + face;  // A different print on every face.
      if (spec.base_rgb[0] < 0.0) {
        // Keep one base colour per object: derive it from the first face's seed.
        const cv::Mat first = GenerateTexture(spec);
        const cv::Vec3b c = first.at<cv::Vec3b>(0, 0);
        for (int k = 0; k < 3; ++k) face_spec.base_rgb[k] = c[k] / 255.0;
      }
      const std::string file = file_base + "_" + std::to_string(face) + ".png";
      out.files[file] = EncodePng(GenerateTexture(face_spec));
      assets << " " << kFaces[face] << "=\"" << file << "\"";
    }
    assets << "/>\n";
  } else {
    const std::string file = file_base + ".png";
    out.files[file] = EncodePng(GenerateTexture(spec));
    assets << "    <texture name=\"" << full_name << "\" type=\"2d\" file=\"" << file << "\"/>\n";
  }
  assets << "    <material name=\"" << full_name << "\" texture=\"" << full_name
         << "\" texrepeat=\"" << Num(m.texrepeat[0]) << " " << Num(m.texrepeat[1])
         << "\" specular=\"" << Num(m.specular) << "\" shininess=\"" << Num(m.shininess)
         << "\"" << (m.cube ? "" : " texuniform=\"true\"") << "/>\n";
}

// Collision groups: robot links (contype bit 1) do not collide with the links of their own arm
// (adjacent capsules overlap by construction; self-collision is the planner's job), but fingers,
// objects and the table (contype/conaffinity 2) collide with everything. With arm collisions
// (reality.hands), each arm's links also carry their arm's bit (4 left, 8 right) and take the
// other arm's bit as affinity, so the arms are solid to each other.
constexpr const char* kWorldContact = "contype=\"2\" conaffinity=\"3\"";

std::string LinkContact(Arm arm, bool arm_collisions) {
  if (!arm_collisions) return "contype=\"1\" conaffinity=\"2\"";
  return arm == Arm::kLeft ? "contype=\"5\" conaffinity=\"10\"" : "contype=\"9\" conaffinity=\"6\"";
}

void WriteArm(const robot::ArmDescription& arm, const MjcfOptions& opt, std::ostringstream& body,
              std::ostringstream& actuators) {
  const std::string prefix = robot::ToString(arm.arm);
  const std::string link_contact = LinkContact(arm.arm, opt.arm_collisions);
  const std::string rgba = arm.arm == Arm::kLeft ? "0.85 0.85 0.88 1" : "0.8 0.8 0.83 1";
  std::string indent = "    ";
  for (int i = 0; i < robot::kArmDof; ++i) {
    const robot::JointDescription& j = arm.joints[i];
    const bool proximal = i < 4;
    const std::string name = prefix + "/" + j.name;
    body << indent << "<body name=\"" << prefix << "/link" << i + 1 << "\" "
         << PoseAttrs(j.X_parent_joint) << ">\n";
    body << indent << "  <joint name=\"" << name << "\" type=\"hinge\" axis=\"" << Vec(j.axis)
         << "\" range=\"" << Num(j.lower_rad) << " " << Num(j.upper_rad)
         << "\" limited=\"true\" armature=\"" << Num(opt.armature) << "\" damping=\""
         << Num(proximal ? opt.kd_proximal : opt.kd_distal) << "\"/>\n";
    const Eigen::Vector3d end = j.link_end.norm() < 1e-6 ? Eigen::Vector3d(0, 0, 1e-3) : j.link_end;
    body << indent << "  <geom name=\"" << prefix << "/link" << i + 1
         << "\" type=\"capsule\" fromto=\"0 0 0 " << Vec(end) << "\" size=\""
         << Num(j.link_radius_m) << "\" mass=\"" << Num(j.link_mass_kg) << "\" rgba=\"" << rgba
         << "\" " << link_contact << "/>\n";
    // Position servo: tau = kp (q* - q); the joint's damping (integrated implicitly, so stable
    // at any gain) supplies -kd qd, and World adds the feedforward kd qd* and gravity.
    actuators << "    <position name=\"" << name << "\" joint=\"" << name << "\" kp=\""
              << Num(proximal ? opt.kp_proximal : opt.kp_distal) << "\" ctrllimited=\"true\" ctrlrange=\""
              << Num(j.lower_rad) << " " << Num(j.upper_rad) << "\" forcelimited=\"true\" forcerange=\""
              << Num(-j.max_effort_nm) << " " << Num(j.max_effort_nm) << "\"/>\n";
    indent += "  ";
  }
  // Gripper with two fingers that slide along the gripper's x axis; opening = qa + qb.
  const robot::GripperDescription& g = arm.gripper;
  body << indent << "<body name=\"" << prefix << "/gripper\" " << PoseAttrs(g.X_flange_gripper)
       << ">\n";
  const double finger_base_z = g.X_gripper_tcp.translation().z() - 0.5 * g.finger_length_m;
  body << indent << "  <geom name=\"" << prefix << "/gripper_base\" type=\"box\" size=\"0.025 0.03 "
       << Num(0.5 * finger_base_z) << "\" pos=\"0 0 " << Num(0.5 * finger_base_z)
       << "\" mass=\"0.2\" rgba=\"0.35 0.35 0.4 1\" " << link_contact << "/>\n";
  body << indent << "  <site name=\"" << prefix << "/tcp\" " << PoseAttrs(g.X_gripper_tcp)
       << " size=\"0.004\" rgba=\"1 0 0 0\"/>\n";
  for (const robot::MountedCameraDescription& cam : arm.cameras) {
    const CameraGeometry* geom = nullptr;
    for (const CameraGeometry& c : opt.cameras) {
      if (c.name == cam.name) geom = &c;
    }
    const double fovy = geom ? geom->fovy_deg : 58.0;
    body << indent << "  <camera name=\"" << cam.name << "\" "
         << CameraAttrs(g.X_gripper_tcp * cam.X_tcp_camera) << " fovy=\"" << Num(fovy) << "\"/>\n";
    // The camera's housing, for looks and so the other arm's camera view shows it.
    body << indent << "  <geom name=\"" << prefix << "/" << cam.name
         << "_housing\" type=\"box\" size=\"0.021 0.0115 0.012\" "
         << PoseAttrs(g.X_gripper_tcp * cam.X_tcp_camera *
                      Pose::FromTranslation(Eigen::Vector3d(0, 0, -0.014)))
         << " mass=\"0.05\" rgba=\"0.15 0.15 0.15 1\" " << link_contact << "/>\n";
  }
  const double half_t = 0.5 * g.finger_thickness_m;
  for (int f = 0; f < 2; ++f) {
    const std::string fname = prefix + (f == 0 ? "/finger_a" : "/finger_b");
    const double sign = f == 0 ? 1.0 : -1.0;
    body << indent << "  <body name=\"" << fname << "\" pos=\"0 0 " << Num(finger_base_z) << "\">\n";
    body << indent << "    <joint name=\"" << fname << "\" type=\"slide\" axis=\"" << Num(sign)
         << " 0 0\" range=\"0 " << Num(g.finger_travel_m)
         << "\" limited=\"true\" damping=\"5\" armature=\"0.01\"/>\n";
    body << indent << "    <geom name=\"" << fname << "\" type=\"box\" size=\"" << Num(half_t)
         << " " << Num(0.5 * g.finger_width_m) << " " << Num(0.5 * g.finger_length_m)
         << "\" pos=\"" << Num(sign * half_t) << " 0 " << Num(0.5 * g.finger_length_m)
         << "\" mass=\"0.02\" friction=\"1.5 0.02 0.002\" condim=\"4\" rgba=\"0.2 0.3 0.6 1\" "
         << kWorldContact << "/>\n";
    body << indent << "  </body>\n";
    actuators << "    <position name=\"" << fname << "\" joint=\"" << fname
              << "\" kp=\"2000\" ctrllimited=\"true\" ctrlrange=\"0 " << Num(g.finger_travel_m)
              << "\" forcelimited=\"true\" forcerange=\"" << Num(-g.finger_max_force_n) << " "
              << Num(g.finger_max_force_n) << "\"/>\n";
  }
  body << indent << "</body>\n";
  for (int i = robot::kArmDof - 1; i >= 0; --i) {
    indent.resize(indent.size() - 2);
    body << indent << "</body>\n";
  }
}

// The number after the first "line" (as in "line 132" or "line = 134"), or 0. A plain scan: GCC
// 12 under -fsanitize warns (maybe-uninitialized) inside std::regex's own code.
int FirstLineNumber(const std::string& text) {
  for (std::size_t at = text.find("line"); at != std::string::npos; at = text.find("line", at + 1)) {
    std::size_t i = at + 4;
    while (i < text.size() && (text[i] == ' ' || text[i] == '=')) ++i;
    int value = 0, digits = 0;
    while (i < text.size() && digits < 9 && std::isdigit(static_cast<unsigned char>(text[i]))) {
      value = 10 * value + (text[i++] - '0');
      ++digits;
    }
    if (digits > 0) return value;
  }
  return 0;
}

// Lines ended so far in `text` (the 1-based number of the line being written, minus one).
int LineCount(const std::string& text) {
  return static_cast<int>(std::count(text.begin(), text.end(), '\n'));
}

}  // namespace

ContactCapacity ContactCapacityFor(int geoms) {
  ContactCapacity c;
  c.nconmax = 100 + 8 * std::max(0, geoms);
  c.njmax = 6 * c.nconmax + 200;
  return c;
}

GeneratedModel GenerateWorldMjcf(const robot::RobotDescription& robot,
                                 const SceneDescription& scene, const MjcfOptions& opt,
                                 const std::atomic<bool>* stop) {
  // A material takes up to ~0.1 s (its texture drawn, noised and encoded): the check between
  // two keeps a stop's wait well under a second.
  auto stop_if_asked = [stop] {
    if (stop != nullptr && stop->load()) throw WorldBuildInterrupted();
  };
  GeneratedModel out;
  int offwidth = 640, offheight = 480;
  for (const CameraGeometry& c : opt.cameras) {
    offwidth = std::max(offwidth, c.width);
    offheight = std::max(offheight, c.height);
  }
  std::ostringstream assets, world, actuators, contacts, equalities;
  AddMaterial(scene.table_material, "table", 0, false, assets, out);
  AddMaterial(scene.background_material, "background", 0, false, assets, out);

  // Table: the top surface is z = 0 in R. The visible slab does not collide; a plane at its top
  // surface does (group 3: collision only, not rendered). MuJoCo 2.2's box-box collider returns
  // spurious contacts ~0.7 m deep between a small box and the large thin slab right after an
  // object is placed (SetObjectPose), which launched it off the table; box-plane is exact. The
  // plane is unbounded: an object pushed past the table's edge rests in the air at z = 0.
  const Pose& X_WR = robot.X_WR;
  world << "    <body name=\"table\" " << PoseAttrs(X_WR) << ">\n"
        << "      <geom name=\"table\" type=\"box\" size=\"" << Num(0.5 * scene.table_size.x())
        << " " << Num(0.5 * scene.table_size.y()) << " 0.02\" pos=\""
        << Num(scene.table_center.x()) << " " << Num(scene.table_center.y())
        << " -0.02\" material=\"table\" contype=\"0\" conaffinity=\"0\"/>\n"
        << "      <geom name=\"table_top\" type=\"plane\" group=\"3\" size=\""
        << Num(0.5 * scene.table_size.x()) << " " << Num(0.5 * scene.table_size.y())
        << " 0.01\" pos=\"" << Num(scene.table_center.x()) << " "
        << Num(scene.table_center.y()) << " 0\" friction=\"0.8 0.01 0.001\" " << kWorldContact
        << "/>\n"
        << "    </body>\n";
  // Floor and a backdrop wall behind the workspace (seen by the global camera).
  world << "    <geom name=\"floor\" type=\"plane\" size=\"4 4 0.1\" pos=\"" << Vec(X_WR * Eigen::Vector3d(0, 0, -0.75))
        << "\" material=\"background\" contype=\"0\" conaffinity=\"0\"/>\n";
  world << "    <geom name=\"backdrop\" type=\"box\" size=\"0.01 3 2\" pos=\""
        << Vec(X_WR * Eigen::Vector3d(-0.6, 0, 0.4)) << "\" material=\"background\" contype=\"0\" conaffinity=\"0\"/>\n";
  for (std::size_t i = 0; i < scene.lights.size(); ++i) {
    const LightSpec& l = scene.lights[i];
    world << "    <light name=\"light" << i << "\" pos=\"" << Vec(X_WR * l.pos_R) << "\" dir=\""
          << Vec(X_WR.rotation() * l.dir_R.normalized()) << "\" diffuse=\"" << Vec(l.diffuse)
          << "\" ambient=\"" << Vec(l.ambient) << "\" directional=\""
          << (l.directional ? "true" : "false") << "\" castshadow=\""
          << (l.cast_shadow ? "true" : "false") << "\"/>\n";
  }
  // Global camera, fixed in R.
  double global_fovy = 42.5;
  for (const CameraGeometry& c : opt.cameras) {
    if (c.name == scene.global_camera.name) global_fovy = c.fovy_deg;
  }
  world << "    <camera name=\"" << scene.global_camera.name << "\" "
        << CameraAttrs(X_WR * scene.global_camera.X_RC) << " fovy=\"" << Num(global_fovy)
        << "\"/>\n";

  // An overview camera for people (reports, videos); no controller ever sees it.
  world << "    <camera name=\"overview\" "
        << CameraAttrs(X_WR * LookAt(Eigen::Vector3d(1.25, 0.9, 0.95), Eigen::Vector3d(0.3, 0.0, 0.15)))
        << " fovy=\"50\"/>\n";

  // Robot.
  world << "    <body name=\"robot\" " << PoseAttrs(X_WR) << ">\n";
  world << "      <geom name=\"torso\" type=\"box\" size=\"" << Vec(robot.torso_half_size)
        << "\" pos=\"" << Vec(robot.torso_center) << "\" rgba=\"0.75 0.75 0.78 1\" "
        << "contype=\"1\" conaffinity=\"2\"/>\n";
  for (const robot::ArmDescription& arm : robot.arms) {
    WriteArm(arm, opt, world, actuators);
    // The two pads of one gripper touch only through a held object.
    const std::string prefix = robot::ToString(arm.arm);
    contacts << "    <exclude body1=\"" << prefix << "/finger_a\" body2=\"" << prefix
             << "/finger_b\"/>\n";
    // The fingers are coupled (one motor moves both, symmetrically: the YuMi description's
    // second finger joint mimics the first, ../shared/robot/yumi.urdf). Coupled, the first pad
    // to touch pushes the object until the other arrives, so a grasp centres the object
    // between the pads; with independent force-limited fingers it stayed wherever the first
    // pad met it (insert_pencil 6dof+: the sharpener 4-5 mm off centre in the left grasp, the
    // hole as far off the pencil).
    equalities << "    <joint name=\"" << prefix << "/finger_coupling\" joint1=\"" << prefix
               << "/finger_a\" joint2=\"" << prefix << "/finger_b\" polycoef=\"0 1 0 0 0\"/>\n";
  }
  world << "    </body>\n";

  // Objects. Their lines are recorded (relative to their section for now) for the source map.
  std::vector<MjcfSourceSpan> asset_spans, world_spans;
  for (const ObjectInstance& inst : scene.objects) {
    const int assets_before = LineCount(assets.str());
    const std::optional<cv::Vec3d> plain_rgb =
        inst.plain ? std::optional<cv::Vec3d>(PlainColour(inst)) : std::nullopt;
    for (const MaterialSpec& m : inst.object.materials) {
      stop_if_asked();
      AddMaterial(m, inst.name + "/" + m.name, inst.texture_seed_offset, inst.recoloured, assets,
                  out, plain_rgb);
    }
    asset_spans.push_back({assets_before, LineCount(assets.str()) - assets_before, inst.name,
                           "materials", inst.object.source, 0});
    const int body_before = LineCount(world.str());
    const Pose X_WO = X_WR * inst.X_RO;
    world << "    <body name=\"" << inst.name << "\" " << PoseAttrs(X_WO) << ">\n";
    if (inst.object.free) world << "      <freejoint name=\"" << inst.name << "/free\"/>\n";
    const int fragment_before = LineCount(world.str());
    world_spans.push_back({body_before, fragment_before - body_before, inst.name,
                           "body and free joint", inst.object.source, 0});
    world << ReplaceAll(inst.object.mjcf_fragment, "${name}", inst.name) << "\n";
    world_spans.push_back({fragment_before, LineCount(world.str()) - fragment_before, inst.name,
                           "MJCF fragment", inst.object.mjcf_fragment_path, 1});
    world << "    </body>\n";
  }

  // Every geom written counts (visual-only ones too: a little more capacity than needed).
  ContactCapacity capacity{opt.nconmax, opt.njmax};
  if (capacity.nconmax <= 0 || capacity.njmax <= 0) {
    const std::string body = world.str();
    int geoms = 0;
    for (std::size_t at = body.find("<geom"); at != std::string::npos;
         at = body.find("<geom", at + 1)) {
      ++geoms;
    }
    capacity = ContactCapacityFor(geoms);
  }
  std::ostringstream xml;
  xml << "<mujoco model=\"odil:" << scene.name << "\">\n"
      << "  <compiler angle=\"radian\" autolimits=\"true\"/>\n"
      << "  <option timestep=\"" << Num(opt.timestep_s)
      << "\" integrator=\"Euler\" cone=\"elliptic\" impratio=\"10\"/>\n"
      << "  <statistic extent=\"2\" center=\"0.4 0 0.2\"/>\n"
      << "  <size nconmax=\"" << capacity.nconmax << "\" njmax=\"" << capacity.njmax << "\"/>\n"
      << "  <visual>\n"
      << "    <global offwidth=\"" << offwidth << "\" offheight=\"" << offheight << "\"/>\n"
      << "    <quality offsamples=\"" << opt.offscreen_samples << "\" shadowsize=\"2048\"/>\n"
      << "    <map znear=\"0.01\" zfar=\"5\"/>\n"
      << "    <headlight ambient=\"0.25 0.25 0.25\" diffuse=\"0.35 0.35 0.35\" specular=\"0.05 "
         "0.05 0.05\"/>\n"
      << "  </visual>\n"
      << "  <default>\n"
      << "    <geom solref=\"0.01 1\" solimp=\"0.95 0.99 0.001\"/>\n"
      << "  </default>\n"
      << "  <asset>\n";
  const int assets_first_line = LineCount(xml.str()) + 1;
  xml << assets.str() << "  </asset>\n"
      << "  <worldbody>\n";
  const int world_first_line = LineCount(xml.str()) + 1;
  xml << world.str() << "  </worldbody>\n"
      << "  <contact>\n"
      << contacts.str() << "  </contact>\n"
      << "  <equality>\n"
      << equalities.str() << "  </equality>\n"
      << "  <actuator>\n"
      << actuators.str() << "  </actuator>\n"
      << "</mujoco>\n";
  out.xml = xml.str();
  for (MjcfSourceSpan& span : asset_spans) span.first_line += assets_first_line;
  for (MjcfSourceSpan& span : world_spans) span.first_line += world_first_line;
  out.spans = std::move(asset_spans);
  out.spans.insert(out.spans.end(), world_spans.begin(), world_spans.end());
  return out;
}

std::string CompileErrorMessage(const GeneratedModel& model, const std::string& mujoco_error) {
  // MuJoCo 2.2 writes "XML Error: <what>\n\nElement 'geom', line 132\n" (parser) or
  // "Error: <what>\nObject name = tray/rail_b, id = 28, line = 134, column = -1" (compiler).
  std::string what = mujoco_error.substr(0, mujoco_error.find('\n'));
  for (const char* prefix : {"XML Error: ", "Error: "}) {
    if (what.rfind(prefix, 0) == 0) what = what.substr(std::strlen(prefix));
  }
  const int line = FirstLineNumber(mujoco_error);
  const std::string where = line > 0 ? model.DescribeLine(line) : "";
  if (!where.empty()) return where + " does not compile in MuJoCo: " + what;
  return "the generated MuJoCo model does not compile: " + what +
         (line > 0 ? " (line " + std::to_string(line) + " of the model odil generates)" : "");
}

std::string GeneratedModel::DescribeLine(int line) const {
  for (const MjcfSourceSpan& span : spans) {
    if (line < span.first_line || line >= span.first_line + span.line_count) continue;
    const std::string object = "object '" + span.object + "' (" + span.what;
    if (span.file_first_line > 0 && !span.file.empty()) {
      return span.file + ":" + std::to_string(span.file_first_line + line - span.first_line) +
             ": " + object + ")";
    }
    return object + (span.file.empty() ? "" : ", " + span.file) + ")";
  }
  return "";
}

}  // namespace odil::sim
