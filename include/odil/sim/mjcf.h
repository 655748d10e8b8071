#pragma once
// Generates the MJCF of a whole world (robot + table + lights + cameras + objects) from the
// robot description and a scene, together with the procedural texture images it references.
// The robot's bodies and joints are written from robot::RobotDescription, so the simulated
// kinematics and odil's kinematic model share one source of truth.
//
// Naming in the generated model (used by sim::World and the tests):
//   bodies  "<arm>/link1".."<arm>/link7", "<arm>/gripper", "<arm>/finger_a|b", objects by name
//   joints  "<arm>/j1".."<arm>/j7", "<arm>/finger_a|b", "<object>/free"
//   sites   "<arm>/tcp" (the EE frame E), cameras "<camera name>" (MuJoCo convention)
//   actuators "<arm>/j1".."<arm>/j7", "<arm>/finger_a|b"

#include <atomic>
#include <map>
#include <stdexcept>
#include <string>
#include <vector>

#include "odil/robot/description.h"
#include "odil/sim/scene.h"

namespace odil::sim {

/// Camera resolution and field of view used for the MJCF camera and the offscreen buffer.
struct CameraGeometry {
  std::string name;
  int width = 0;
  int height = 0;
  double fovy_deg = 0.0;
};

struct MjcfOptions {
  double timestep_s = 0.002;  ///< Physics step: 2 ms keeps stiff position servos stable.
  int offscreen_samples = 4;  ///< MSAA for RGB.
  std::vector<CameraGeometry> cameras;  ///< Global and wrist cameras (to size the buffer).
  /// The two arms' links collide with each other (World sets it from reality.hands).
  bool arm_collisions = false;
  /// Contact and constraint capacity (MJCF <size nconmax njmax>); 0 = sized for the scene,
  /// ContactCapacityFor(the number of geoms written). MuJoCo's own defaults (100 contacts, 500
  /// rows) are too small for a cluttered scene.
  int nconmax = 0;
  int njmax = 0;
  /// Joint PD servo, for joints 1-4 and 5-7: stiffness kp (N m/rad) of the position actuator
  /// and damping kd (N m s/rad) as MuJoCo joint damping, which the Euler integrator treats
  /// implicitly (stable at any gain; an explicit velocity actuator with these gains went
  /// unstable on the light wrist joints). About critically damped for reflected inertias of
  /// ~0.3 and ~0.1 kg m^2 (armature included).
  double kp_proximal = 2000.0;
  double kd_proximal = 60.0;
  double kp_distal = 600.0;
  double kd_distal = 16.0;
  double armature = 0.1;      ///< Rotor inertia (kg m^2): keeps light distal links stable.
};

/// Lines of the generated model that come from a user's object, so that MuJoCo's compile errors,
/// which name a line of the generated model, can name the object and its file instead.
struct MjcfSourceSpan {
  int first_line = 0;  ///< 1-based line of GeneratedModel::xml.
  int line_count = 0;
  std::string object;       ///< Instance name.
  std::string what;         ///< "MJCF fragment", "body and free joint" or "materials".
  std::string file;         ///< The file these lines show (may be empty: made in code).
  int file_first_line = 0;  ///< Line of `file` that first_line shows (0: no line mapping).
};

struct GeneratedModel {
  std::string xml;
  /// Files for MuJoCo's virtual file system: name -> bytes (PNG textures).
  std::map<std::string, std::vector<unsigned char>> files;
  std::vector<MjcfSourceSpan> spans;

  /// Where a line of `xml` comes from: "FILE:LINE: object 'NAME' (MJCF fragment)" for a
  /// fragment's line, "object 'NAME' (materials, FILE)" for lines generated from an object's
  /// description, or "" for the lines odil writes itself (robot, table, cameras).
  std::string DescribeLine(int line) const;
};

/// Contacts a compiled world may need at rest and in use: MuJoCo's default 100, plus 8 for each
/// geom that can collide (a box resting on a box makes up to 8 contacts; a user's task with 92
/// resting contacts overflowed the default buffer and its objects fell through the table).
/// `njmax` is sized from it: 6 rows per contact (an elliptic cone with condim 4 takes 4, pyramidal
/// condim 4 takes 6) plus 200 for joint limits and equality constraints.
struct ContactCapacity {
  int nconmax = 0;
  int njmax = 0;
};
ContactCapacity ContactCapacityFor(int geoms);

/// One line for MuJoCo's (multi-line) compile error of `model`: the object file and its line
/// where the error's line lies in an object's fragment ("objects/bad.xml:10: object 'tray'
/// (MJCF fragment) does not compile in MuJoCo: material 'tray/nosuch' not found in geom 28"),
/// else the generated model's line.
std::string CompileErrorMessage(const GeneratedModel& model, const std::string& mujoco_error);

/// What GenerateWorldMjcf and the World's constructor throw when their `stop` flag is set (a
/// Ctrl-C or SIGTERM). Building a world takes seconds (textures, MuJoCo's compiler) and a stop
/// must be honoured within one (issue 23), so the flag is read between the parts: before each
/// material, before and after MuJoCo's compiler.
class WorldBuildInterrupted : public std::runtime_error {
 public:
  WorldBuildInterrupted() : std::runtime_error("interrupted while the world was built") {}
};

/// The MJCF of the robot and the scene, with the textures it refers to. `stop`, if given and
/// set, ends it between two materials with WorldBuildInterrupted.
GeneratedModel GenerateWorldMjcf(const robot::RobotDescription& robot,
                                 const SceneDescription& scene, const MjcfOptions& options,
                                 const std::atomic<bool>* stop = nullptr);

/// MuJoCo camera orientation (looks along -z, y up) from an OpenCV-convention optical frame
/// (looks along +z, y down): the same x axis, y and z flipped.
Eigen::Matrix3d MujocoCameraFromOpticalRotation(const Eigen::Matrix3d& R_F_optical);

}  // namespace odil::sim
