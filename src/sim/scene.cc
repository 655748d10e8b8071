#include "odil/sim/scene.h"

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>

#include "odil/config/user_path.h"
#include "odil/config/yaml_node.h"
#include "odil/robot/description.h"
#include "odil/sim/mjcf_fragment.h"

namespace odil::sim {

namespace fs = std::filesystem;
using config::ConfigError;
using config::YamlNode;
using geometry::Pose;

std::optional<std::size_t> SceneDescription::FindObject(const std::string& object_name) const {
  for (std::size_t i = 0; i < objects.size(); ++i) {
    if (objects[i].name == object_name) return i;
  }
  return std::nullopt;
}

Pose LookAt(const Eigen::Vector3d& eye, const Eigen::Vector3d& target, const Eigen::Vector3d& up) {
  const Eigen::Vector3d z = (target - eye).normalized();
  Eigen::Vector3d x = z.cross(up);
  if (x.norm() < 1e-9) x = z.cross(Eigen::Vector3d::UnitX());  // Looking straight along up.
  x.normalize();
  const Eigen::Vector3d y = z.cross(x);
  Eigen::Matrix3d R;
  R.col(0) = x;
  R.col(1) = y;
  R.col(2) = z;
  return Pose(R, eye);
}

bool LooksTheSameWhateverTheSeed(const ObjectInstance& instance) {
  const std::vector<MaterialSpec>& materials = instance.object.materials;
  if (materials.empty()) return true;
  if (instance.plain) return materials.front().texture.base_rgb[0] >= 0.0;
  return std::all_of(materials.begin(), materials.end(),
                     [](const MaterialSpec& m) { return LooksTheSameWhateverTheSeed(m.texture); });
}

namespace {

std::string ReadText(const std::string& path, const YamlNode& where) {
  // Only regular files: a folder reads as empty and a device or FIFO (/dev/zero) never ends.
  const config::PathStatus status = config::InspectPath(path);
  if (status.kind == config::PathKind::kDirectory || status.kind == config::PathKind::kOther) {
    where.Fail("'" + config::ShownText(path) +
               "' is not a regular file (a folder, device or FIFO?)");
  }
  if (status.kind == config::PathKind::kUnreadable) {
    where.Fail("'" + config::ShownText(path) + "' cannot be inspected: " + status.error);
  }
  std::ifstream in(path);
  if (!in) where.Fail("cannot read file '" + config::ShownText(path) + "'");
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

Pose ReadPose(const YamlNode& node) {
  node.CheckKeys({"xyz", "rpy", "look_at"});
  if (node.Has("look_at")) {
    const YamlNode la = node["look_at"];
    la.CheckKeys({"eye", "target"});
    return LookAt(la["eye"].AsVector<3>(), la["target"].AsVector<3>());
  }
  const Eigen::Vector3d rpy = node.Has("rpy") ? node["rpy"].AsVector<3>() : Eigen::Vector3d::Zero();
  return robot::PoseFromXyzRpy(node["xyz"].AsVector<3>(), rpy);
}

void ReadRgb(const YamlNode& node, double rgb[3]) {
  const Eigen::Vector3d v = node.AsVector<3>();
  for (int i = 0; i < 3; ++i) {
    if (v[i] < 0.0 || v[i] > 1.0) node.Fail("colour components must be within 0..1");
    rgb[i] = v[i];
  }
}

MaterialSpec ReadMaterial(const YamlNode& node, const std::string& default_name) {
  node.CheckKeys({"name", "cube", "pattern", "seed", "size", "rgb", "texrepeat", "specular",
                  "shininess"});
  MaterialSpec m;
  m.name = node.StringOr("name", default_name);
  m.cube = node.BoolOr("cube", true);
  try {
    m.texture.pattern = TexturePatternFromString(node.StringOr("pattern", "label"));
  } catch (const std::invalid_argument& e) {
    node["pattern"].Fail(e.what());
  }
  const int seed = node.IntOr("seed", 0);
  if (seed < 0) node["seed"].Fail("seed must be non-negative");
  m.texture.seed = static_cast<std::uint64_t>(seed);
  const int size = node.IntOr("size", 256);
  if (size < 8 || size > 2048) node["size"].Fail("size must be within 8..2048 pixels");
  m.texture.width_px = m.texture.height_px = size;
  if (node.Has("rgb")) ReadRgb(node["rgb"], m.texture.base_rgb);
  if (node.Has("texrepeat")) {
    const Eigen::Vector2d r = node["texrepeat"].AsVector<2>();
    m.texrepeat[0] = r.x();
    m.texrepeat[1] = r.y();
  }
  m.specular = node.DoubleOr("specular", m.specular);
  m.shininess = node.DoubleOr("shininess", m.shininess);
  return m;
}

// Resolves a path given in a YAML file: relative to that file's folder, else to the assets.
std::string Resolve(const std::string& path, const std::string& relative_to_file) {
  const fs::path p(path);
  if (p.is_absolute()) return p.string();
  const fs::path beside = fs::path(relative_to_file).parent_path() / p;
  if (config::PathExists(beside)) return beside.string();
  const fs::path in_assets = fs::path(robot::AssetDir()) / p;
  if (config::PathExists(in_assets)) return in_assets.string();
  return beside.string();  // Fails later with this name in the message.
}

}  // namespace

ObjectDescription LoadObject(const std::string& yaml_path) {
  const YamlNode root = YamlNode::LoadFile(yaml_path);
  root.CheckKeys({"name", "mjcf", "free", "materials"});
  ObjectDescription o;
  o.type_name = root["name"].AsString();
  o.source = yaml_path;
  o.free = root.BoolOr("free", true);
  const std::string fragment_path = Resolve(root["mjcf"].AsString(), yaml_path);
  o.mjcf_fragment = ReadText(fragment_path, root["mjcf"]);
  o.mjcf_fragment_path = fragment_path;
  if (o.mjcf_fragment.find("<geom") == std::string::npos) {
    root["mjcf"].Fail("the MJCF fragment '" + fragment_path + "' has no <geom>");
  }
  const std::string problem = CheckMjcfFragment(o.mjcf_fragment);
  if (!problem.empty()) {
    root["mjcf"].Fail("the MJCF fragment '" + config::ShownText(fragment_path) + "', " + problem);
  }
  const YamlNode materials = root["materials"];
  std::set<std::string> names;
  for (std::size_t i = 0; i < materials.size(); ++i) {
    o.materials.push_back(ReadMaterial(materials[i], "material" + std::to_string(i)));
    if (!names.insert(o.materials.back().name).second) {
      materials[i].Fail("duplicate material name '" + o.materials.back().name + "'");
    }
  }
  return o;
}

std::vector<std::string> BuiltinSceneNames() {
  std::vector<std::string> names;
  const fs::path dir = fs::path(robot::AssetDir()) / "scenes";
  if (!fs::is_directory(dir)) return names;
  for (const auto& entry : fs::directory_iterator(dir)) {
    if (entry.path().extension() == ".yaml") names.push_back(entry.path().stem().string());
  }
  std::sort(names.begin(), names.end());
  return names;
}

SceneDescription LoadScene(const std::string& name_or_path) {
  std::string path = name_or_path;
  const bool looks_like_path = name_or_path.find('/') != std::string::npos ||
                               fs::path(name_or_path).extension() == ".yaml";
  if (!looks_like_path) {
    path = (fs::path(robot::AssetDir()) / "scenes" / (name_or_path + ".yaml")).string();
    if (!config::PathExists(path)) {
      std::string known;
      for (const auto& n : BuiltinSceneNames()) known += (known.empty() ? "" : ", ") + n;
      throw ConfigError("unknown scene '" + config::ShownText(name_or_path) +
                        "' (built-in scenes: " + known + "; or give a path to a scene .yaml file)");
    }
  } else if (config::InspectPath(path).kind == config::PathKind::kMissing) {
    throw ConfigError(config::ShownText(path) + ": scene file not found");
  }
  config::RequireRegularFile(path, "scene file");
  const YamlNode root = YamlNode::LoadFile(path);
  root.CheckKeys({"name", "description", "table", "background", "lights", "global_camera",
                  "objects"});
  SceneDescription s;
  s.source = path;
  s.name = root["name"].AsString();
  s.description = root.StringOr("description", "");
  const YamlNode table = root["table"];
  table.CheckKeys({"size", "center", "material"});
  if (table.Has("size")) s.table_size = table["size"].AsVector<2>();
  if (table.Has("center")) s.table_center = table["center"].AsVector<2>();
  if ((s.table_size.array() <= 0.05).any()) table["size"].Fail("table size must exceed 5 cm");
  s.table_material = ReadMaterial(table["material"], "table");
  s.table_material.name = "table";
  s.background_material = ReadMaterial(root["background"], "background");
  s.background_material.name = "background";
  const YamlNode lights = root["lights"];
  for (std::size_t i = 0; i < lights.size(); ++i) {
    const YamlNode l = lights[i];
    l.CheckKeys({"pos", "dir", "diffuse", "ambient", "directional", "cast_shadow"});
    LightSpec spec;
    spec.pos_R = l["pos"].AsVector<3>();
    if (l.Has("dir")) spec.dir_R = l["dir"].AsVector<3>();
    if (spec.dir_R.norm() < 1e-9) l["dir"].Fail("direction must be non-zero");
    if (l.Has("diffuse")) spec.diffuse = l["diffuse"].AsVector<3>();
    if (l.Has("ambient")) spec.ambient = l["ambient"].AsVector<3>();
    spec.directional = l.BoolOr("directional", false);
    spec.cast_shadow = l.BoolOr("cast_shadow", false);
    s.lights.push_back(spec);
  }
  const YamlNode cam = root["global_camera"];
  cam.CheckKeys({"name", "model", "pose"});
  s.global_camera.name = cam.StringOr("name", "global");
  s.global_camera.model = cam.StringOr("model", "d415");
  s.global_camera.X_RC = ReadPose(cam["pose"]);
  const YamlNode objects = root["objects"];
  std::set<std::string> names;
  for (std::size_t i = 0; i < objects.size(); ++i) {
    const YamlNode o = objects[i];
    o.CheckKeys({"name", "file", "pose", "task_object", "texture_seed_offset", "print"});
    ObjectInstance inst;
    inst.name = o["name"].AsString();
    if (inst.name.find_first_of(" /\"<>&") != std::string::npos) {
      o["name"].Fail("object names may not contain spaces, '/', quotes or XML characters");
    }
    if (!names.insert(inst.name).second) o["name"].Fail("duplicate object name");
    try {
      inst.object = LoadObject(Resolve(o["file"].AsString(), path));
    } catch (const ConfigError& e) {
      o["file"].Fail(e.what());
    }
    inst.X_RO = ReadPose(o["pose"]);
    inst.task_object = o.BoolOr("task_object", false);
    inst.texture_seed_offset = static_cast<std::uint64_t>(o.IntOr("texture_seed_offset", 0));
    inst.plain = ReadPlainPrint(o);
    s.objects.push_back(std::move(inst));
  }
  return s;
}

bool ReadPlainPrint(const config::YamlNode& object_entry) {
  const std::string print = object_entry.StringOr("print", "as_designed");
  if (print == "as_designed") return false;
  if (print == "none") return true;
  object_entry["print"].Fail("expected as_designed or none (a plain object: one colour, no print)");
}

}  // namespace odil::sim
