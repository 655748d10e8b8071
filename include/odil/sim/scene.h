#pragma once
// Scenes and objects are data: a scene YAML names the table, lights, the global camera and the
// objects; an object is a YAML description plus an MJCF fragment (the body's geoms), so that
// users add their own without recompiling (docs/scenes.md documents the format).

#include <optional>
#include <string>
#include <vector>

#include "odil/geometry/pose.h"

namespace odil::config {
class YamlNode;
}
#include "odil/sim/textures.h"

namespace odil::sim {

/// A material whose texture odil generates procedurally. `cube` materials get a different
/// image on each of the six faces (so that no face pattern repeats), 2-D ones one image.
struct MaterialSpec {
  std::string name;           ///< Referenced in the fragment as ${name}/<material name>.
  bool cube = true;
  TextureSpec texture;
  double texrepeat[2] = {1.0, 1.0};
  double specular = 0.2;
  double shininess = 0.2;
};

struct ObjectDescription {
  std::string type_name;      ///< e.g. "textured_box".
  std::string source;         ///< The YAML file it came from (for messages).
  std::string mjcf_fragment;  ///< Body contents with ${name} placeholders.
  /// The file the fragment was read from (its whole text), for MuJoCo's compile errors; empty
  /// for a fragment made in code.
  std::string mjcf_fragment_path;
  std::vector<MaterialSpec> materials;
  bool free = true;           ///< Has a free joint (can be moved and grasped).
};

struct ObjectInstance {
  std::string name;           ///< Unique instance name, the MuJoCo body name.
  ObjectDescription object;
  geometry::Pose X_RO;        ///< Initial pose of the object frame in the robot frame.
  bool task_object = false;   ///< Labelled in the masks.
  std::uint64_t texture_seed_offset = 0;  ///< Added to the materials' seeds (variants).
  /// Plain (issue 21): every material of the object is drawn in one colour with no print, the
  /// colour chosen from its first material's seed (plus texture_seed_offset), so a plain
  /// look-alike with another offset has another colour. `print: none` in a scene or task
  /// file's object entry; world.plain_task_objects sets it for the task objects.
  bool plain = false;
  /// A look-alike (the first 4dof+ distractor) of an object that its seeds draw the same,
  /// plain in a given colour or every material uniform in a given colour: each given colour is
  /// drawn as sim::LookalikeColour of it, so that it does not look the same as the task object.
  bool recoloured = false;
};

/// Whether another texture_seed_offset would draw `instance` the same: plain with its first
/// material's colour given, or every material uniform in a given colour (sim::TextureSpec).
bool LooksTheSameWhateverTheSeed(const ObjectInstance& instance);

struct LightSpec {
  Eigen::Vector3d pos_R{0.6, 0.0, 1.6};
  Eigen::Vector3d dir_R{0.0, 0.0, -1.0};
  Eigen::Vector3d diffuse{0.6, 0.6, 0.6};
  Eigen::Vector3d ambient{0.1, 0.1, 0.1};
  bool directional = false;
  bool cast_shadow = false;
  /// In [0, 1]: where this light's colour temperature lies in world.reality.lighting's range (a
  /// 4dof+ / 6dof+ placement draws it; sim/light_colour.h). Negative: the scene's own colour.
  double colour_draw = -1.0;
};

struct GlobalCameraSpec {
  std::string name = "global";
  std::string model = "d415";
  geometry::Pose X_RC;        ///< True optical frame (OpenCV convention) in R.
};

struct SceneDescription {
  std::string name;
  std::string source;
  std::string description;
  Eigen::Vector2d table_size{0.8, 1.2};     ///< x, y extent (m); the top is at z = 0 in R.
  Eigen::Vector2d table_center{0.45, 0.0};  ///< x, y in R.
  MaterialSpec table_material;
  MaterialSpec background_material;
  std::vector<LightSpec> lights;
  GlobalCameraSpec global_camera;
  std::vector<ObjectInstance> objects;

  /// Index of the object named `name`, or nullopt.
  std::optional<std::size_t> FindObject(const std::string& name) const;
};

/// Loads a scene: `name_or_path` is a built-in scene name (assets/scenes/<name>.yaml) or a path
/// to a YAML file. Throws config::ConfigError naming the file and field on bad input.
SceneDescription LoadScene(const std::string& name_or_path);
/// Loads an object description (YAML + the MJCF fragment it names, relative to the YAML).
ObjectDescription LoadObject(const std::string& yaml_path);
/// The `print` key of a scene or task file's object entry: "as_designed" (default) or "none"
/// (plain, ObjectInstance::plain). Throws config::ConfigError naming the key otherwise.
bool ReadPlainPrint(const config::YamlNode& object_entry);
/// Names of the built-in scenes.
std::vector<std::string> BuiltinSceneNames();

/// Camera pose looking from `eye` at `target` (both in the same frame F), with `up` as the
/// world's up: returns X_FC with C in OpenCV convention (z forward, x right, y down).
geometry::Pose LookAt(const Eigen::Vector3d& eye, const Eigen::Vector3d& target,
                      const Eigen::Vector3d& up = Eigen::Vector3d::UnitZ());

}  // namespace odil::sim
