#pragma once
// A simulated dual-arm task as data (docs/tasks.md documents the file format): the scene and
// objects, which arm servos, the bottleneck attached to the task object, the demonstrator's
// script (waypoints relative to objects, gripper actions, the per-arm primitive of each phase),
// the randomization ranges of the test conditions and the success predicate. The built-in tasks
// (assets/tasks/<name>.yaml) use the same format as a user's task file, so adding a task needs
// no recompiling.
//
// Poses are in the robot base frame R unless a field says otherwise; a pose "in object O" is
// X_OF, composed with the object's ground-truth pose X_RO at the time it is used.

#include <array>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "odil/coordination/task_plan.h"
#include "odil/geometry/pose.h"
#include "odil/robot/types.h"
#include "odil/sim/scene.h"
#include "odil/sim/world.h"

namespace odil::tasks {

/// Where a scripted TCP target is given.
enum class TargetFrame {
  kObject,     ///< X_OE in an object's frame as the object lay when the demonstration began
               ///< (at the bottleneck): X_RE = X_RO(t = 0) * X_OE. What an executor replaying
               ///< the demo through dX_RO reproduces.
  kObjectNow,  ///< X_OE in the object's current frame: X_RE = X_RO(now) * X_OE (a teacher's
               ///< visual feedback, e.g. after the object moved in a grasp).
  kRobot,      ///< X_RE directly.
  kRelative,   ///< An offset of the arm's current target, expressed in R at the TCP:
               ///< p' = p + t, R' = R_offset * R (e.g. "lift 10 cm": t = (0, 0, 0.1)).
};

struct MoveSpec {
  TargetFrame frame = TargetFrame::kObject;
  std::string object;   ///< For kObject and kObjectNow.
  geometry::Pose X_FE;  ///< Target of the TCP E in the frame F above.
  /// A straight Cartesian line (approach, retreat, insertion); false marks a free motion
  /// (recorded in stabilize/rearrange key poses, where the executor may plan it). The
  /// demonstrator moves along a Cartesian line either way.
  bool linear = true;
  double speed_m_s = 0.05;           ///< Average TCP speed along the move.
  double angular_speed_rad_s = 0.5;  ///< Average rotation rate along the move.
};

struct GripperCommand {
  double opening_m = 0.0;  ///< Commanded distance between the pads (0 = closed).
  double force_n = 0.0;    ///< Grip force limit.
};

/// The primitive label an arm's action sets for this phase and the following ones.
enum class PrimitiveLabel { kUnchanged, kNone, kAct, kStabilize, kRearrange };

/// What one arm does in a phase: move (optional), then command its gripper (optional).
struct ArmAction {
  PrimitiveLabel primitive = PrimitiveLabel::kUnchanged;
  std::optional<MoveSpec> move;
  std::optional<GripperCommand> gripper;
};

/// One step of the script. The arms' moves run simultaneously over the same duration (the
/// longest either needs), then the grippers are commanded, then the world runs `settle_s`.
struct Phase {
  std::string name;
  std::array<std::optional<ArmAction>, robot::kNumArms> arms;  ///< Index robot::Index(arm).
  double settle_s = 0.2;
  double min_duration_s = 0.5;  ///< Lower bound on the moves' duration (smooth starts).
};

/// An object in a gripper from the start (set up by placing it between the open pads and
/// closing them; it is then held by friction alone).
struct InitialGrasp {
  robot::Arm arm = robot::Arm::kRight;
  std::string object;
  geometry::Pose X_EO;     ///< Object pose in the TCP frame.
  double opening_m = 0.0;  ///< Pad distance when placed (the object's width).
  double force_n = 0.0;
};

/// An object a hand must keep, from the trial's start until the script opens that hand (task
/// file `holds:`; by default every initial grasp). Losing it during the servo or the replay
/// fails the trial at once with cause "dropped" (issue 23: a lid knocked from the hand went
/// unnoticed and an empty hand was replayed). Watched on ground truth, by the evaluator.
struct HeldObject {
  robot::Arm arm = robot::Arm::kRight;
  std::string object;
  /// How far the object's origin may move in the TCP frame from where it was at the start
  /// before it counts as lost (grasp play and slip stay well below the 3 cm default).
  double max_slip_m = 0.03;
};

/// A point fixed in an object's frame.
struct ObjectPoint {
  std::string object;
  Eigen::Vector3d p_OQ = Eigen::Vector3d::Zero();
};

enum class ConditionKind {
  kAbove,    ///< point.z in R >= height_m (from_start: its rise since the start >= height_m).
  kUpright,  ///< angle between the object's z axis and R's z <= max_tilt_rad (from_start: its
             ///< z axis now and at the start).
  kInside,   ///< point, expressed in region_object's frame, within [region_min, region_max].
  kNear,     ///< |a - b| <= distance_m.
  kApart,    ///< |a - b| >= distance_m.
};
const char* ToString(ConditionKind kind);

struct SuccessCondition {
  ConditionKind kind = ConditionKind::kAbove;
  std::string label;  ///< For reports, e.g. "above(rack)".
  ObjectPoint a;      ///< The point (kAbove, kInside, kNear, kApart) or object (kUpright).
  ObjectPoint b;      ///< kNear, kApart.
  double height_m = 0.0;
  double max_tilt_rad = 0.0;
  std::string region_object;
  Eigen::Vector3d region_min = Eigen::Vector3d::Zero();
  Eigen::Vector3d region_max = Eigen::Vector3d::Zero();
  double distance_m = 0.0;
  /// kAbove, kUpright: measured against the object's pose at the trial's start (task file
  /// `relative_to: start`), not against the table and R's z. On a tilted support (6-DoF+) the
  /// object starts raised and tilted; "lifted by 8 cm, kept level" is then what the arms did.
  bool from_start = false;
};

/// All conditions must hold together, continuously for hold_s (while the robot keeps still).
struct SuccessSpec {
  std::vector<SuccessCondition> all;
  double hold_s = 0.0;
};

/// Ranges of the test conditions (paper Section IV-B): objects that move together with the
/// task object (a rigid 4-DoF motion about its vertical axis through its origin).
struct RandomizationSpec {
  std::vector<std::string> objects;  ///< Moved together; the first is the task object.
  double yaw_range_rad = 0.0;        ///< Yaw uniform in [-range, range].
  Eigen::Vector2d offset_range_m = Eigen::Vector2d::Zero();  ///< x, y uniform in [-r, r].
  /// 6dof+: the largest tilt on the support (task file `max_tilt_deg`, default the condition's
  /// 30°). Lower where the objects would not stay on a steeper support (uncover_scissor: the
  /// scissors' friction 0.2 holds up to atan 0.2 = 11.3°).
  double max_tilt_rad = 30.0 * M_PI / 180.0;
  /// 6dof+: discs of the table (centre in R, radius) that the support must leave free, such as
  /// where a rearranging arm sets the object down (task file `support_keep_clear`). A support
  /// that would reach into one is moved away with its objects (TestPlacement::note says by how
  /// much), as an experimenter would not put it where the task needs the table.
  struct KeepClear {
    Eigen::Vector2d center_R = Eigen::Vector2d::Zero();
    double radius_m = 0.0;
  };
  std::vector<KeepClear> support_keep_clear;
  /// 6dof+: the support's top in the task object's frame (task file `support_top: {center:
  /// [x, y], size: [sx, sy]}`); size 0 (the default) takes the object's bounding box plus a rim.
  /// A top smaller than the object leaves a part of it (a pan's handle) in the air.
  Eigen::Vector2d support_top_center_O = Eigen::Vector2d::Zero();
  Eigen::Vector2d support_top_size_m = Eigen::Vector2d::Zero();
};

struct TaskSpec {
  std::string name;
  std::string source;  ///< The file it was loaded from.
  std::string description;
  coordination::Paradigm paradigm = coordination::Paradigm::kActAct;
  robot::Arm servo_arm = robot::Arm::kRight;
  sim::SceneDescription scene;  ///< Table, lights, camera and the task's objects.
  std::string task_object;      ///< O: the object the bottleneck is attached to.
  geometry::Pose X_OB;          ///< Bottleneck pose of the servo arm's TCP in O.
  /// Free text on the precision the task needs (clearance, grasp play), from the task file.
  std::string tolerance;
  std::vector<InitialGrasp> initial_grasps;
  std::vector<HeldObject> holds;  ///< Watched during the servo and the replay.
  std::vector<Phase> script;
  RandomizationSpec randomization;
  SuccessSpec success;
};

/// Loads a task: `name_or_path` is a built-in name (assets/tasks/<name>.yaml) or a path to a
/// YAML file. Throws config::ConfigError naming the file, the dotted field and what was
/// expected (unknown keys, unknown objects in the script, bad ranges, ...).
TaskSpec LoadTask(const std::string& name_or_path);
/// Loads the task file at `path`, whatever its name looks like (`--task-file adir` is a folder
/// named as one, not an unknown built-in task).
TaskSpec LoadTaskFile(const std::string& path);
/// Parses a task from YAML text; relative paths resolve against `source`'s folder, then the
/// assets folder.
TaskSpec ParseTask(const std::string& yaml_text, const std::string& source);
/// Names of the built-in tasks.
std::vector<std::string> BuiltinTaskNames();

/// Builds the world for the task (default robot description) and prepares it: objects settle
/// on the table, then the initial grasps are made (see PrepareWorld).
std::unique_ptr<sim::World> MakeWorld(const TaskSpec& task, const sim::WorldOptions& options);
/// Settles the objects and makes the task's initial grasps: each object is placed between the
/// open pads of its gripper at X_RE * X_EO and the pads are closed on it (set-up only; from then
/// on physics alone holds it).
void PrepareWorld(sim::World& world, const TaskSpec& task);

}  // namespace odil::tasks
