#pragma once
// Trajectory adaptation under the dual-arm coordination paradigm (paper Section III-A): the
// demonstrated task plan tau(B, t) is re-targeted to the test scene through dX_RO, the object's
// pose change in R from demonstration to test (Eq. 1: dX_RO = X_RBt * X_RB⁻¹), and turned into
// one joint trajectory of both arms on one clock.
//
//   act (Act-Act, Stabilize-Act)      Cartesian: X_RE'(t) = dX_RO * FK(q_demo(t)), IK along the
//                                     path seeded from the previous solution, demo timing kept.
//   act (Rearrange-Act / -Rearrange)  joint space: the demo joints replayed as recorded, after
//                                     the rearrange brought the object back to its demo pose.
//   stabilize                         planned (OMPL + FCL, TOTG) or straight-line (IK, TOTG)
//                                     motions to the key poses, then hold still.
//   rearrange                         pick key poses moved by dX_RO (KeyPoseFrame::kObject),
//                                     place key poses as demonstrated (kRobot).
//
// How the two arms are synchronised and what TOTG time-parametrises: docs/coordination.md.
// Everything is in the robot base frame R; joint values in rad, times in s.

#include <array>
#include <limits>
#include <memory>
#include <string>
#include <vector>

#include "odil/coordination/task_plan.h"
#include "odil/geometry/pose.h"
#include "odil/kinematics/arm_model.h"
#include "odil/kinematics/ik.h"
#include "odil/planning/collision_model.h"
#include "odil/planning/motion_planner.h"
#include "odil/robot/description.h"
#include "odil/robot/types.h"

namespace odil::coordination {

/// The models Adapt works with, all built from one robot description: both arms' kinematics
/// and IK, the collision model (robot + the obstacles the caller adds, e.g. the table) and the
/// motion planner on top of it. Not copyable (the planner points into the collision model).
class AdaptContext {
 public:
  explicit AdaptContext(const robot::RobotDescription& description,
                        const planning::CollisionModelOptions& collision_options = {});
  AdaptContext(const AdaptContext&) = delete;
  AdaptContext& operator=(const AdaptContext&) = delete;

  const kinematics::ArmModel& arm_model(robot::Arm arm) const;
  const kinematics::IkSolver& ik(robot::Arm arm) const;
  /// Mutable so that the caller can add the table and the obstacles perception found.
  planning::CollisionModel& collision_model() { return *collision_; }
  const planning::CollisionModel& collision_model() const { return *collision_; }
  const planning::MotionPlanner& planner() const { return *planner_; }

 private:
  std::unique_ptr<planning::CollisionModel> collision_;
  std::unique_ptr<planning::MotionPlanner> planner_;
  std::vector<kinematics::IkSolver> ik_;  // Indexed by robot::Index(arm).
};

/// IK options for tracking adapted paths (see AdaptOptions::ik).
kinematics::IkOptions DefaultTrackingIkOptions();

struct AdaptOptions {
  /// Period (s) of the output samples. The robot is commanded at 10 Hz and interpolates; 50 Hz
  /// gives it five samples per command.
  double sample_period_s = 0.02;
  /// IK along act paths and straight-line key-pose moves. Tolerances 1e-7 m / 1e-7 rad: the
  /// adapted EE poses must reproduce the transformed demo to 1 um / 1 urad (Newton converges
  /// quadratically near a solution, so tighter tolerances cost an iteration or two).
  /// The budget counts thread CPU time: adaptation runs before execution, not in a control
  /// loop, and a descheduled solve on a loaded machine must not become an ik_failed.
  /// Few restarts (5): a restart from a random configuration usually lands on another
  /// branch, which the step bound below refuses anyway, and an unsolvable pose stays cheap.
  kinematics::IkOptions ik = DefaultTrackingIkOptions();
  /// Where the exact IK from the branch seed fails or jumps (near the wrist singularity), a
  /// damped continuation from the previous waypoint is accepted within these: 0.5 mm / 0.5° is
  /// below the tasks' clearances (2 mm) and the servo's own error.
  double continuation_tolerance_m = 5e-4;
  double continuation_tolerance_rad = 0.0087;
  /// Branch-jump test between consecutive act waypoints: the adapted step (max over joints)
  /// may exceed the demo's step by at most this factor plus max_joint_step_rad. IK seeded from
  /// the previous waypoint stays on its branch with steps close to the demo's; an elbow or
  /// wrist flip moves a joint by > 1 rad.
  double branch_step_ratio = 3.0;
  /// rad: absolute part of the branch-jump bound (and the whole bound for straight-line moves,
  /// whose Cartesian steps are linear_step_m / linear_step_rad).
  double max_joint_step_rad = 0.1;
  /// Redundancy pull of Cartesian acts: each waypoint's IK seed, the previous solution moved by
  /// the demo's joint step, is moved a further this fraction of the previous solution's offset
  /// from the demo's joints (at most redundancy_pull_max_rad per joint and waypoint). The 7-DoF arm can hold a pose with many elbow angles; the seed's
  /// pose error is undone by IK, so what stays is a drift of the elbow towards the demo's
  /// choice. Without it, an arm that starts an act on another elbow angle (the servo arm after
  /// 3-VS, or a first waypoint solved away from the demo) keeps that angle and can run into a
  /// wrist singularity the demo avoided (lift_rack seed 4: joint 5 crossing 0, a 0.5 rad step
  /// refused as a branch jump). 0 disables; for dX_RO = I it has no effect (the solution is
  /// the demo's).
  double redundancy_pull = 0.2;
  double redundancy_pull_max_rad = 0.05;
  /// A tracking step that exceeds the branch-jump bound is tried again with the demo step
  /// divided in 2, 4, ... up to this many parts (each part under the same bound); 1 disables.
  int max_step_subdivision = 8;
  /// A Cartesian act that fails from its first waypoint's IK branch is tried again from up to
  /// this many random IK starts of its first pose (distinct solutions only; not for the servo
  /// arm, which starts the act at the bottleneck on its own branch); 0 disables.
  int first_waypoint_branches = 8;
  /// A Cartesian act whose first adapted poses are out of reach (the demo's approach from far
  /// away, swung by a tilted object's dX_RO) starts at the first reachable one within this much
  /// demo time of its start; the planned approach goes there instead. Not for the servo arm.
  /// 0 disables.
  double max_unreachable_approach_s = 3.0;
  /// A stabilize/rearrange primitive whose first key pose is a straight line that cannot be
  /// followed (IK or branch jump) is planned to that pose instead; later key poses keep their
  /// lines.
  bool plan_refused_first_line = true;
  /// Straight-line key-pose moves are interpolated with at most this translation (m) and
  /// rotation (rad) between IK waypoints: small against max_joint_step_rad, and the TCP stays
  /// within 2e-5 m of the line between them, TOTG's blends included (measured in the tests).
  double linear_step_m = 0.005;
  double linear_step_rad = 0.05;
  /// Fraction of the joint velocity limits an act may use. If the adapted act (Cartesian IK or
  /// joint replay) would exceed it anywhere, the whole block of overlapping acts is slowed
  /// down uniformly (time scaled, never clipped), keeping the velocity profile's shape and the
  /// arms' relative timing. 1: the demo's own timing is kept whenever it is feasible.
  double act_velocity_scale = 1.0;
  /// An arm whose TCP is this close (m, rad) to the first adapted act pose counts as being at
  /// it (e.g. the servo arm at the test bottleneck): the act's IK is then seeded from the
  /// arm's joints, so it keeps the arm's branch; otherwise from the demo's joints. 5 mm /
  /// 0.05 rad: a converged servo is well inside, a different waypoint well outside.
  double at_pose_tolerance_m = 0.005;
  double at_pose_tolerance_rad = 0.05;
  /// The arms keep clear of each other in acts: where a tracked act waypoint brings the arm
  /// closer than this (m) to the other arm at the same instant (the other arm's own adapted
  /// act, or where it holds still), the waypoint is moved along the arm's self-motion (the null
  /// space of its Jacobian, so the EE pose stays) until the distance is this again, within the
  /// branch-jump bound. Distances are between the collision model's padded shapes (each already
  /// planning::CollisionModelOptions::padding_m larger than the link), so 0.02 m is about 3 cm
  /// between the real links. The arms came this close where the object's pose change moved the
  /// two EE paths towards each other: lift_rack's elbows as both arms lift a turned rack,
  /// place_in_cooker's left elbow past the right arm waiting at the bottleneck. 0 disables.
  double arm_clearance_m = 0.02;
  /// Act blocks (both arms on one clock, or one arm acting while the other holds) and
  /// straight-line key-pose moves are checked for contact between the two arms at
  /// planner.check_resolution_rad of joint motion; one that would still collide fails with
  /// AdaptStatus::kArmCollision before anything moves. Planned motions are collision-free by
  /// construction. false: not checked.
  bool check_arm_collisions = true;
  /// Planned motions (stabilize / rearrange key poses, approaches to acts): OMPL RRTConnect,
  /// FCL validity, TOTG at planner.velocity_scale / acceleration_scale of the limits, which
  /// also time straight-line moves.
  planning::PlannerOptions planner;

  /// Throws std::invalid_argument naming the field unless every value is finite and in range.
  void Validate() const;
};

enum class AdaptStatus {
  kSuccess,
  kInvalidInput,    ///< Bad plan, demo, state or options (message says which field).
  kIkFailed,        ///< No IK solution for an adapted pose (failed_demo_time_s, failed_X_RE).
  kBranchJump,      ///< IK solved, but only by leaving the branch (a joint step too large).
  kPlanningFailed,  ///< No collision-free motion to a key pose or to the start of an act.
  kJointLimit,      ///< A replayed demo configuration or the current state is out of limits.
  kTimeParametrizationFailed,  ///< TOTG refused a straight-line move (a bug if it happens).
  kArmCollision,  ///< An act or a straight line would make the arms collide (message: the pair).
};
const char* ToString(AdaptStatus status);

/// What a phase of the output does.
enum class PhaseKind {
  kPlanned,       ///< OMPL + FCL motion, timed by TOTG (key pose or approach to an act).
  kLinear,        ///< Straight Cartesian line to a key pose (IK waypoints, TOTG).
  kCartesianAct,  ///< The demo's EE path moved by dX_RO, demo timing (Act-Act, Stabilize-Act).
  kJointReplay,   ///< The demo's joints replayed (after a rearrange).
  kGripper,       ///< Gripper command and dwell at a key pose.
  kHold,          ///< A stabilize holding still until the arm's next phase.
};
const char* ToString(PhaseKind kind);

/// One step of one arm on the output clock, for reports and tests.
struct Phase {
  robot::Arm arm = robot::Arm::kRight;
  PrimitiveKind primitive_kind = PrimitiveKind::kAct;
  int primitive = -1;  ///< Index into TaskPlan::primitives[arm].
  PhaseKind kind = PhaseKind::kPlanned;
  double t_begin_s = 0.0;  ///< Output clock.
  double t_end_s = 0.0;
  /// Act phases: the demo window they cover and the time scale (output s per demo s, >= 1).
  double demo_t_begin_s = 0.0;
  double demo_t_end_s = 0.0;
  double time_scale = 1.0;
  std::string description;
  /// The arm's joints at t_end_s (where a key pose was reached, an act ended, ...).
  robot::ArmJoints q_end_rad = robot::ArmJoints::Zero();
};

/// A joint configuration at a time of the output clock.
struct TimedJoints {
  double t_s = 0.0;
  double demo_t_s = 0.0;  ///< The demo time it adapts.
  robot::ArmJoints q_rad = robot::ArmJoints::Zero();
};

struct AdaptResult {
  AdaptStatus status = AdaptStatus::kInvalidInput;
  std::string message;  ///< Empty on success.
  /// On kIkFailed / kBranchJump / kPlanningFailed / kJointLimit / kArmCollision: the arm, the
  /// demo time and the EE target (in R, already moved by dX_RO where that applies) that failed.
  robot::Arm failed_arm = robot::Arm::kRight;
  double failed_demo_time_s = std::numeric_limits<double>::quiet_NaN();
  geometry::Pose failed_X_RE;

  /// Both arms on one clock, from t = 0 at `current`, sampled every sample_period_s (the last
  /// sample exactly at the end). Empty unless ok().
  JointTrajectory trajectory;
  std::vector<Phase> phases;
  /// Per arm: the act waypoints the trajectory interpolates linearly in joint space (IK
  /// solutions of the demo's samples, or the replayed demo joints), on the output clock.
  std::array<std::vector<TimedJoints>, robot::kNumArms> act_waypoints;

  bool ok() const { return status == AdaptStatus::kSuccess; }
};

/// Adapts the demonstration `demo` (both arms, demo clock, starting at the bottleneck), cut
/// into primitives by `plan`, to the test scene where the object moved by dX_RO (in R, Eq. 1).
/// `current` is the state of both arms now (the servo arm at the test bottleneck). Expected
/// failures are statuses; Adapt never throws. The context's collision model is used as is
/// (the caller adds the table and known obstacles).
[[nodiscard]] AdaptResult Adapt(const TaskPlan& plan, const JointTrajectory& demo,
                                const geometry::Pose& dX_RO, const robot::JointState& current,
                                const AdaptContext& context, const AdaptOptions& options = {});

/// Eq. 1: the object's pose change in R from the demo bottleneck X_RB to the test one X_RBt.
inline geometry::Pose ObjectPoseChange(const geometry::Pose& X_RB, const geometry::Pose& X_RBt) {
  return X_RBt * X_RB.inverse();
}

/// The key pose's target at test time: dX_RO * X_RE for an object-frame key pose, X_RE for a
/// robot-frame one.
geometry::Pose KeyPoseTarget(const KeyPose& key, const geometry::Pose& dX_RO);

}  // namespace odil::coordination
