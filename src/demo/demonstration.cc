#include "odil/demo/demonstration.h"

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <system_error>
#include <vector>

#include "odil/camera/image_io.h"
#include "odil/config/output_dir.h"
#include "odil/config/user_path.h"
#include "odil/config/yaml_node.h"
#include "odil/demo/trajectory_csv.h"
#include "odil/robot/description.h"

// The on-disk layout is documented in docs/demo-format.md; keep the two in step.

namespace odil::demo {
namespace {

namespace fs = std::filesystem;
using config::ConfigError;
using config::YamlNode;
using coordination::JointTrajectory;
using coordination::KeyPose;
using coordination::KeyPoseFrame;
using coordination::Primitive;
using coordination::TaskPlan;
using geometry::Pose;
using robot::Arm;
using robot::kArmDof;
using robot::kNumArms;

constexpr char kYamlFile[] = "demo.yaml";
constexpr char kTrajectoryFile[] = "trajectory.csv";

// Depth PNG units. 1 mm is the RealSense Z16 default (the global D415); 0.1 mm is the D405's
// depth unit (librealsense depth scale 1e-4), so storing the wrist camera in mm would throw away
// the sensor's own resolution, which matters at its 7-50 cm working range (docs/camera.md).
constexpr double kMillimetreUnitsPerM = 1000.0;
constexpr double kTenthMillimetreUnitsPerM = 10000.0;
constexpr double kMaxDepthUnits = 65535.0;  // 16-bit PNG.
// What a depth_units_per_m read from demo.yaml may be: from 1 (units of 1 m, coarser than any
// depth camera) to 1e6 (1 um, finer than any). Outside, the unit is a typo, and a tiny one such as
// 1e-300 turned every stored depth into inf and the invalid zeros into NaN (fuzz_demo_loader).
constexpr double kMinDepthUnitsPerM = 1.0;
constexpr double kMaxDepthUnitsPerM = 1e6;

// A quaternion read from a file must be unit length up to what a person or another tool typing
// ~7 significant digits produces; anything further off is a typo, not rounding.
constexpr double kQuaternionNormTolerance = 1e-6;
// The optional 4x4 matrix is for readers; it must agree with xyz + quat_xyzw to the same
// ~7-digit level (the value Pose::FromMatrix uses to call a matrix a rotation), or one of the
// two was edited and we cannot know which is meant.
constexpr double kMatrixAgreementTolerance = 1e-6;

const std::array<const char*, 2> kCameraSlots = {"global", "wrist"};

// --- Writing helpers ---------------------------------------------------------------------------

template <typename Vector>
void EmitNumbers(YAML::Emitter& out, const Vector& values) {
  out << YAML::Flow << YAML::BeginSeq;
  for (int i = 0; i < static_cast<int>(values.size()); ++i) out << FormatDouble(values[i]);
  out << YAML::EndSeq;
}

void EmitPose(YAML::Emitter& out, const Pose& X) {
  const Eigen::Quaterniond& q = X.rotation();
  const Eigen::Matrix4d T = X.matrix();
  out << YAML::BeginMap;
  out << YAML::Key << "xyz" << YAML::Value;
  EmitNumbers(out, X.translation());
  out << YAML::Key << "quat_xyzw" << YAML::Value;
  EmitNumbers(out, Eigen::Vector4d(q.x(), q.y(), q.z(), q.w()));
  out << YAML::Key << "matrix" << YAML::Value << YAML::BeginSeq;
  for (int r = 0; r < 4; ++r) EmitNumbers(out, Eigen::Vector4d(T.row(r).transpose()));
  out << YAML::EndSeq << YAML::EndMap;
}

const char* ToString(KeyPoseFrame frame) {
  return frame == KeyPoseFrame::kObject ? "object" : "robot";
}

// Prefer the camera's own depth unit; fall back to mm if the image reaches beyond what 16 bits
// hold at 0.1 mm (6.5535 m), e.g. a noiseless render that sees the far background.
double ChooseDepthUnitsPerM(const std::string& slot, const cv::Mat& depth_m) {
  const double preferred = slot == "wrist" ? kTenthMillimetreUnitsPerM : kMillimetreUnitsPerM;
  double max_depth_m = 0.0;
  for (int v = 0; v < depth_m.rows; ++v) {
    const float* z = depth_m.ptr<float>(v);
    for (int u = 0; u < depth_m.cols; ++u) {
      if (std::isfinite(z[u])) max_depth_m = std::max(max_depth_m, static_cast<double>(z[u]));
    }
  }
  return max_depth_m * preferred < kMaxDepthUnits + 0.5 ? preferred : kMillimetreUnitsPerM;
}

[[noreturn]] void FailSave(const fs::path& dir, const std::string& what) {
  throw ConfigError(dir.string() + ": cannot save the demonstration: " + what);
}

// Checks what the loader would refuse, so a demo that saves also loads.
void CheckSavable(const Demonstration& demo, const fs::path& dir) {
  if (demo.task.empty()) FailSave(dir, "task name is empty");
  for (const char* slot : kCameraSlots) {
    const BottleneckView& view = std::string(slot) == "global" ? demo.global : demo.wrist;
    std::string why;
    if (!camera::ValidateFrame(view.frame, &why)) {
      FailSave(dir, std::string(slot) + " camera frame: " + why);
    }
    if (!camera::ValidateMask(view.mask, view.frame.intrinsics, &why)) {
      FailSave(dir, std::string(slot) + " camera mask: " + why);
    }
    if (cv::countNonZero(view.mask) == 0) {
      FailSave(dir, std::string(slot) + " camera mask is empty (no object pixels)");
    }
  }
  try {
    demo.trajectory.Validate();
  } catch (const std::invalid_argument& e) {
    FailSave(dir, std::string("trajectory: ") + e.what());
  }
  try {
    demo.plan.Validate();
  } catch (const std::invalid_argument& e) {
    FailSave(dir, std::string("task plan: ") + e.what());
  }
  if (demo.plan.servo_arm != demo.servo_arm) {
    FailSave(dir, std::string("the task plan's servo arm (") +
                      robot::ToString(demo.plan.servo_arm) + ") is not the demo's (" +
                      robot::ToString(demo.servo_arm) + ")");
  }
}

std::string EmitYaml(const Demonstration& demo, const std::array<double, 2>& depth_units_per_m) {
  YAML::Emitter out;
  out << YAML::Comment("odil demonstration; the format is described in docs/demo-format.md");
  out << YAML::BeginMap;
  out << YAML::Key << "format_version" << YAML::Value << kFormatVersion;
  out << YAML::Key << "task" << YAML::Value << demo.task;
  out << YAML::Key << "created_by" << YAML::Value << demo.created_by;
  if (!demo.sim_lab.empty()) out << YAML::Key << "sim_lab" << YAML::Value << demo.sim_lab;
  out << YAML::Key << "servo_arm" << YAML::Value << robot::ToString(demo.servo_arm);
  out << YAML::Key << "X_RB" << YAML::Value;
  EmitPose(out, demo.X_RB);

  const robot::JointState& state = demo.bottleneck_state;
  out << YAML::Key << "bottleneck_state" << YAML::Value << YAML::BeginMap;
  out << YAML::Key << "stamp_s" << YAML::Value << FormatDouble(state.stamp_s);
  for (int a = 0; a < kNumArms; ++a) {
    out << YAML::Key << robot::ToString(static_cast<Arm>(a)) << YAML::Value << YAML::BeginMap;
    out << YAML::Key << "position_rad" << YAML::Value;
    EmitNumbers(out, state.position_rad[a]);
    out << YAML::Key << "velocity_rad_s" << YAML::Value;
    EmitNumbers(out, state.velocity_rad_s[a]);
    out << YAML::Key << "gripper_opening_m" << YAML::Value
        << FormatDouble(state.gripper_opening_m[a]);
    out << YAML::EndMap;
  }
  out << YAML::EndMap;

  out << YAML::Key << "cameras" << YAML::Value << YAML::BeginMap;
  for (int c = 0; c < 2; ++c) {
    const std::string slot = kCameraSlots[c];
    const BottleneckView& view = c == 0 ? demo.global : demo.wrist;
    const camera::Intrinsics& K = view.frame.intrinsics;
    out << YAML::Key << slot << YAML::Value << YAML::BeginMap;
    out << YAML::Key << "name" << YAML::Value << view.camera;
    out << YAML::Key << "stamp_s" << YAML::Value << FormatDouble(view.frame.stamp_s);
    out << YAML::Key << "intrinsics" << YAML::Value << YAML::Flow << YAML::BeginMap;
    out << YAML::Key << "width" << YAML::Value << K.width;
    out << YAML::Key << "height" << YAML::Value << K.height;
    out << YAML::Key << "fx" << YAML::Value << FormatDouble(K.fx);
    out << YAML::Key << "fy" << YAML::Value << FormatDouble(K.fy);
    out << YAML::Key << "cx" << YAML::Value << FormatDouble(K.cx);
    out << YAML::Key << "cy" << YAML::Value << FormatDouble(K.cy);
    out << YAML::EndMap;
    out << YAML::Key << (slot == "global" ? "X_RC" : "X_EC") << YAML::Value;
    EmitPose(out, view.X_extrinsics);
    out << YAML::Key << "rgb" << YAML::Value << slot + "_rgb.png";
    out << YAML::Key << "depth" << YAML::Value << slot + "_depth.png";
    out << YAML::Key << "depth_units_per_m" << YAML::Value << FormatDouble(depth_units_per_m[c]);
    out << YAML::Key << "mask" << YAML::Value << slot + "_mask.png";
    out << YAML::EndMap;
  }
  out << YAML::EndMap;

  out << YAML::Key << "trajectory" << YAML::Value << kTrajectoryFile;

  const TaskPlan& plan = demo.plan;
  out << YAML::Key << "plan" << YAML::Value << YAML::BeginMap;
  out << YAML::Key << "paradigm" << YAML::Value << coordination::ToString(plan.paradigm);
  out << YAML::Key << "servo_arm" << YAML::Value << robot::ToString(plan.servo_arm);
  out << YAML::Key << "primitives" << YAML::Value << YAML::BeginMap;
  for (int a = 0; a < kNumArms; ++a) {
    out << YAML::Key << robot::ToString(static_cast<Arm>(a)) << YAML::Value << YAML::BeginSeq;
    for (const Primitive& p : plan.primitives[a]) {
      out << YAML::BeginMap;
      out << YAML::Key << "kind" << YAML::Value << coordination::ToString(p.kind);
      out << YAML::Key << "t_begin_s" << YAML::Value << FormatDouble(p.t_begin_s);
      out << YAML::Key << "t_end_s" << YAML::Value << FormatDouble(p.t_end_s);
      if (!p.object.empty()) out << YAML::Key << "object" << YAML::Value << p.object;
      if (!p.key_poses.empty()) {
        out << YAML::Key << "key_poses" << YAML::Value << YAML::BeginSeq;
        for (const KeyPose& key : p.key_poses) {
          out << YAML::BeginMap;
          out << YAML::Key << "X_RE" << YAML::Value;
          EmitPose(out, key.X_RE);
          out << YAML::Key << "frame" << YAML::Value << ToString(key.frame);
          out << YAML::Key << "linear" << YAML::Value << key.linear;
          out << YAML::Key << "gripper_opening_m" << YAML::Value
              << FormatDouble(key.gripper_opening_m);
          out << YAML::Key << "gripper_force_n" << YAML::Value << FormatDouble(key.gripper_force_n);
          out << YAML::Key << "dwell_s" << YAML::Value << FormatDouble(key.dwell_s);
          out << YAML::EndMap;
        }
        out << YAML::EndSeq;
      }
      out << YAML::EndMap;
    }
    out << YAML::EndSeq;
  }
  out << YAML::EndMap << YAML::EndMap;
  out << YAML::EndMap;
  if (!out.good()) throw std::logic_error("demo.yaml emitter: " + out.GetLastError());
  return std::string(out.c_str()) + "\n";
}

// --- Reading helpers ---------------------------------------------------------------------------

void RequireMap(const YamlNode& node) {
  if (node.path().empty() && (!node.IsDefined() || node.raw().IsNull())) {
    // The whole file: "missing required field" would name no field (issue 23).
    node.Fail(
        "the file is empty (a demo.yaml holds format_version, task, servo_arm, X_RB, "
        "bottleneck_state, cameras, trajectory and plan; docs/demo-format.md)");
  }
  if (!node.IsDefined()) node.Fail("missing required field");
  if (!node.IsMap()) node.Fail("expected a map");
}

Pose ReadPose(const YamlNode& node) {
  RequireMap(node);
  node.CheckKeys({"xyz", "quat_xyzw", "matrix"});
  const Eigen::Vector3d xyz = node["xyz"].AsVector<3>();
  const Eigen::Vector4d q_xyzw = node["quat_xyzw"].AsVector<4>();
  if (std::abs(q_xyzw.norm() - 1.0) > kQuaternionNormTolerance) {
    node["quat_xyzw"].Fail("quaternion has norm " + FormatDouble(q_xyzw.norm()) +
                           ", expected 1 (x, y, z, w order)");
  }
  const Pose X(Eigen::Quaterniond(q_xyzw[3], q_xyzw[0], q_xyzw[1], q_xyzw[2]), xyz);
  if (node.Has("matrix")) {
    const YamlNode rows = node["matrix"];
    if (!rows.IsSequence() || rows.size() != 4) rows.Fail("expected 4 rows of 4 numbers");
    Eigen::Matrix4d T;
    for (size_t r = 0; r < 4; ++r) T.row(r) = rows[r].AsVector<4>().transpose();
    const double disagreement = (T - X.matrix()).cwiseAbs().maxCoeff();
    if (!(disagreement <= kMatrixAgreementTolerance)) {
      rows.Fail("disagrees with xyz and quat_xyzw by " + FormatDouble(disagreement) +
                " (edit both, or delete the matrix: it is only for reading)");
    }
  }
  return X;
}

robot::Arm ReadArm(const YamlNode& node) {
  try {
    return robot::ArmFromString(node.AsString());
  } catch (const std::invalid_argument& e) {
    node.Fail(e.what());
  }
}

// A file named in demo.yaml: a plain name inside the demo folder (a path would let a demo depend
// on files outside itself and break when copied).
std::string ReadFileName(const YamlNode& node, const fs::path& dir) {
  const std::string name = node.AsString();
  const fs::path p(name);
  if (name.empty() || p.has_parent_path() || p.is_absolute() || name == "." || name == "..") {
    node.Fail("'" + name + "' must be a plain file name inside the demo folder");
  }
  const fs::path full = dir / name;
  // A folder, a FIFO or a loop of links is named as what it is, not as "does not exist".
  const std::string problem = config::RegularFileProblem(full);
  if (!problem.empty()) node.Fail("file '" + full.string() + "' " + problem);
  return full.string();
}

camera::Intrinsics ReadIntrinsics(const YamlNode& node) {
  RequireMap(node);
  node.CheckKeys({"width", "height", "fx", "fy", "cx", "cy"});
  camera::Intrinsics K;
  K.width = node["width"].AsInt();
  K.height = node["height"].AsInt();
  K.fx = node["fx"].AsDouble();
  K.fy = node["fy"].AsDouble();
  K.cx = node["cx"].AsDouble();
  K.cy = node["cy"].AsDouble();
  try {
    K.Validate();
  } catch (const std::invalid_argument& e) {
    node.Fail(e.what());
  }
  return K;
}

std::string SizeText(const cv::Mat& image) {
  return std::to_string(image.cols) + "x" + std::to_string(image.rows);
}

// The image at `path` (named by `file_node`) must have the size the intrinsics give.
void RequireSize(const cv::Mat& image, const std::string& path, const YamlNode& file_node,
                 const camera::Intrinsics& K, const YamlNode& intrinsics_node) {
  if (image.cols != K.width || image.rows != K.height) {
    throw ConfigError(path + " (" + file_node.path() + "): image is " + SizeText(image) + " but " +
                      intrinsics_node.source() + ": " + intrinsics_node.path() + " says " +
                      std::to_string(K.width) + "x" + std::to_string(K.height));
  }
}

BottleneckView ReadView(const YamlNode& node, const std::string& slot, const fs::path& dir) {
  RequireMap(node);
  const char* extrinsics_key = slot == "global" ? "X_RC" : "X_EC";
  node.CheckKeys({"name", "stamp_s", "intrinsics", extrinsics_key, "rgb", "depth",
                  "depth_units_per_m", "mask"});
  BottleneckView view;
  view.camera = node["name"].AsString();
  view.frame.stamp_s = node["stamp_s"].AsDouble();
  const YamlNode intrinsics_node = node["intrinsics"];
  const camera::Intrinsics K = ReadIntrinsics(intrinsics_node);
  view.frame.intrinsics = K;
  view.X_extrinsics = ReadPose(node[extrinsics_key]);

  const YamlNode units_node = node["depth_units_per_m"];
  const double units_per_m = units_node.AsDouble();
  if (!(units_per_m >= kMinDepthUnitsPerM && units_per_m <= kMaxDepthUnitsPerM)) {
    units_node.Fail("expected a number of depth units per metre within [" +
                    FormatDouble(kMinDepthUnitsPerM) + ", " + FormatDouble(kMaxDepthUnitsPerM) +
                    "] (1000: 1 mm units, 10000: 0.1 mm), got " + FormatDouble(units_per_m));
  }

  // image_io names the function, path and problem; the field tells the user which entry of
  // demo.yaml pointed there.
  auto read = [&](const char* key, auto reader) {
    const YamlNode file_node = node[key];
    const std::string path = ReadFileName(file_node, dir);
    cv::Mat image;
    try {
      image = reader(path);
    } catch (const std::runtime_error& e) {
      file_node.Fail(e.what());
    }
    RequireSize(image, path, file_node, K, intrinsics_node);
    return image;
  };
  view.frame.rgb = read("rgb", [](const std::string& p) { return camera::ReadRgbPng(p); });
  view.frame.depth_m =
      read("depth", [&](const std::string& p) { return camera::ReadDepthPng(p, units_per_m); });
  const cv::Mat mask = read("mask", [](const std::string& p) { return camera::ReadMaskPng(p); });
  if (cv::countNonZero(mask) == 0) {
    throw ConfigError(ReadFileName(node["mask"], dir) +
                      ": mask is empty (no object pixels); the servo needs the object segmented");
  }
  // The servo lifts the object's pixels with the bottleneck depth (stage 1's demo cloud, stage
  // 2's 3-D matches): an object without depth would fail every trial with a misleading cause.
  const int with_depth = cv::countNonZero((mask != 0) & (view.frame.depth_m > 0.0f));
  if (with_depth == 0) {
    node["depth"].Fail("no pixel of the object (" + ReadFileName(node["mask"], dir) +
                       ") has a valid depth in '" + ReadFileName(node["depth"], dir) +
                       "' (all 0 there); the servo lifts the object's pixels with it");
  }
  // Nonzero = object (other tools may store 1); the in-memory convention is 255.
  cv::compare(mask, 0, view.mask, cv::CMP_NE);
  return view;
}

robot::JointState ReadJointState(const YamlNode& node) {
  RequireMap(node);
  node.CheckKeys({"stamp_s", "left", "right"});
  robot::JointState state;
  state.stamp_s = node["stamp_s"].AsDouble();
  for (int a = 0; a < kNumArms; ++a) {
    const YamlNode arm = node[robot::ToString(static_cast<Arm>(a))];
    RequireMap(arm);
    arm.CheckKeys({"position_rad", "velocity_rad_s", "gripper_opening_m"});
    state.position_rad[a] = arm["position_rad"].AsVector<kArmDof>();
    state.velocity_rad_s[a] = arm["velocity_rad_s"].AsVector<kArmDof>();
    state.gripper_opening_m[a] = arm["gripper_opening_m"].AsDouble();
  }
  return state;
}

KeyPose ReadKeyPose(const YamlNode& node) {
  RequireMap(node);
  node.CheckKeys({"X_RE", "frame", "linear", "gripper_opening_m", "gripper_force_n", "dwell_s"});
  KeyPose key;
  key.X_RE = ReadPose(node["X_RE"]);
  const std::string frame = node["frame"].AsString();
  if (frame == "object") {
    key.frame = KeyPoseFrame::kObject;
  } else if (frame == "robot") {
    key.frame = KeyPoseFrame::kRobot;
  } else {
    node["frame"].Fail("unknown key pose frame '" + frame + "' (expected object or robot)");
  }
  key.linear = node["linear"].AsBool();
  key.gripper_opening_m = node["gripper_opening_m"].AsDouble();
  key.gripper_force_n = node["gripper_force_n"].AsDouble();
  key.dwell_s = node["dwell_s"].AsDouble();
  return key;
}

TaskPlan ReadPlan(const YamlNode& node) {
  RequireMap(node);
  node.CheckKeys({"paradigm", "servo_arm", "primitives"});
  TaskPlan plan;
  try {
    plan.paradigm = coordination::ParadigmFromString(node["paradigm"].AsString());
  } catch (const std::invalid_argument& e) {
    node["paradigm"].Fail(e.what());
  }
  plan.servo_arm = ReadArm(node["servo_arm"]);
  const YamlNode primitives = node["primitives"];
  RequireMap(primitives);
  primitives.CheckKeys({"left", "right"});
  for (int a = 0; a < kNumArms; ++a) {
    const YamlNode list = primitives[robot::ToString(static_cast<Arm>(a))];
    if (!list.IsDefined()) continue;  // An arm without primitives may be omitted.
    if (!list.IsSequence()) list.Fail("expected a list of primitives");
    for (size_t i = 0; i < list.size(); ++i) {
      const YamlNode p_node = list[i];
      RequireMap(p_node);
      p_node.CheckKeys({"kind", "t_begin_s", "t_end_s", "object", "key_poses"});
      Primitive p;
      try {
        p.kind = coordination::PrimitiveKindFromString(p_node["kind"].AsString());
      } catch (const std::invalid_argument& e) {
        p_node["kind"].Fail(e.what());
      }
      p.t_begin_s = p_node["t_begin_s"].AsDouble();
      p.t_end_s = p_node["t_end_s"].AsDouble();
      p.object = p_node.StringOr("object", "");
      const YamlNode keys = p_node["key_poses"];
      if (keys.IsDefined()) {
        if (!keys.IsSequence()) keys.Fail("expected a list of key poses");
        for (size_t k = 0; k < keys.size(); ++k) p.key_poses.push_back(ReadKeyPose(keys[k]));
      }
      plan.primitives[a].push_back(std::move(p));
    }
  }
  try {
    plan.Validate();
  } catch (const std::invalid_argument& e) {
    node.Fail(std::string("invalid task plan: ") + e.what());
  }
  return plan;
}

}  // namespace

void SaveDemonstration(const Demonstration& demo, const fs::path& dir, bool force,
                       const std::vector<fs::path>& inputs) {
  CheckSavable(demo, dir);
  // Refuses a non-empty `dir` (or one holding an input) before anything is written.
  config::OutputDir out(dir, force, inputs);
  WriteDemonstration(demo, out);
  out.Commit();
}

void WriteDemonstration(const Demonstration& demo, const config::OutputDir& out) {
  const fs::path& dir = out.target();
  CheckSavable(demo, dir);
  std::array<double, 2> depth_units_per_m{};
  try {
    for (int c = 0; c < 2; ++c) {
      const std::string slot = kCameraSlots[c];
      const BottleneckView& view = c == 0 ? demo.global : demo.wrist;
      depth_units_per_m[c] = ChooseDepthUnitsPerM(slot, view.frame.depth_m);
      camera::WriteRgbPng(out.Path(slot + "_rgb.png"), view.frame.rgb);
      camera::WriteDepthPng(out.Path(slot + "_depth.png"), view.frame.depth_m,
                            depth_units_per_m[c]);
      camera::WriteMaskPng(out.Path(slot + "_mask.png"), view.mask);
    }
  } catch (const std::runtime_error& e) {
    // Leaving `out` unwound removes the staging folder: no partial demo appears at `dir`.
    FailSave(dir, e.what());
  }
  WriteTrajectoryCsv(out.Path(kTrajectoryFile), demo.trajectory);
  const std::string yaml_path = out.Path(kYamlFile);
  std::ofstream yaml(yaml_path);
  yaml << EmitYaml(demo, depth_units_per_m);
  yaml.close();
  if (!yaml)
    throw ConfigError(yaml_path + ": could not write the file (permissions or disk space?)");
}

Demonstration LoadDemonstration(const fs::path& dir) {
  // A file, a FIFO or a loop of links is named as what it is, not as "does not exist".
  const config::PathStatus status = config::InspectPath(dir);
  switch (status.kind) {
    case config::PathKind::kMissing:
      throw ConfigError(dir.string() + ": demo folder does not exist");
    case config::PathKind::kUnreadable:
      throw ConfigError(config::ShownText(dir.string()) + ": cannot be inspected: " + status.error);
    case config::PathKind::kRegularFile:
      throw ConfigError(dir.string() + ": is a file, not a demo folder (a demo is a folder " +
                        "holding demo.yaml)");
    case config::PathKind::kOther:
      throw ConfigError(dir.string() + ": is a device, FIFO or socket, not a demo folder (a " +
                        "demo is a folder holding demo.yaml)");
    case config::PathKind::kDirectory:
      break;
  }
  const fs::path yaml_path = dir / kYamlFile;
  const std::string yaml_problem = config::RegularFileProblem(yaml_path);
  if (yaml_problem == "does not exist") {
    throw ConfigError(yaml_path.string() + ": missing (every demo folder has a demo.yaml)");
  }
  if (!yaml_problem.empty()) throw ConfigError(yaml_path.string() + ": " + yaml_problem);
  const YamlNode root = YamlNode::LoadFile(yaml_path.string());
  RequireMap(root);

  // The version first: a newer format may have keys this loader does not know, and "unknown
  // key" would hide the real problem.
  const YamlNode version = root["format_version"];
  Demonstration demo;
  demo.format_version = version.AsInt();
  if (demo.format_version != kFormatVersion) {
    version.Fail("unknown format version " + std::to_string(demo.format_version) +
                 " (this odil reads version " + std::to_string(kFormatVersion) + ")");
  }
  root.CheckKeys({"format_version", "task", "created_by", "sim_lab", "servo_arm", "X_RB",
                  "bottleneck_state", "cameras", "trajectory", "plan"});
  demo.task = root["task"].AsString();
  if (demo.task.empty()) root["task"].Fail("task name is empty");
  demo.created_by = root.StringOr("created_by", "");
  demo.sim_lab = root.StringOr("sim_lab", "");
  demo.servo_arm = ReadArm(root["servo_arm"]);
  demo.X_RB = ReadPose(root["X_RB"]);
  demo.bottleneck_state = ReadJointState(root["bottleneck_state"]);

  const YamlNode cameras = root["cameras"];
  RequireMap(cameras);
  cameras.CheckKeys({"global", "wrist"});
  demo.global = ReadView(cameras["global"], "global", dir);
  demo.wrist = ReadView(cameras["wrist"], "wrist", dir);

  demo.trajectory = ReadTrajectoryCsv(ReadFileName(root["trajectory"], dir));
  const YamlNode plan = root["plan"];
  demo.plan = ReadPlan(plan);
  if (demo.plan.servo_arm != demo.servo_arm) {
    plan["servo_arm"].Fail(std::string(robot::ToString(demo.plan.servo_arm)) +
                           " differs from the demo's servo_arm " + robot::ToString(demo.servo_arm));
  }
  demo.loaded_from = dir;
  return demo;
}

}  // namespace odil::demo
