#pragma once
// Collision-free motion planning for one arm with the other arm and the scene as obstacles
// (the paper's stabilize and rearrange primitives record only target EE poses and let a planner
// generate the motion, Section III-A). OMPL RRTConnect in the arm's joint space, validity from
// planning::CollisionModel, goal configurations from kinematics::IkSolver, then shortcutting and
// time parametrisation with our TOTG. Expected failures are statuses, never exceptions.

#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "odil/geometry/pose.h"
#include "odil/kinematics/ik.h"
#include "odil/planning/collision_model.h"
#include "odil/planning/totg.h"

namespace odil::planning {

struct PlannerOptions {
  /// RRTConnect's budget in loop iterations (never time, so a plan is a function of its
  /// inputs; it replaced a 2 s time budget). A detour around one obstacle needs 1-5
  /// (motion_planner_test); the budget bounds the work of a plan that cannot succeed.
  int max_iterations = 2000;
  /// Edge validity is checked every this many rad of joint-space motion (max over joints):
  /// 0.01 rad moves a point 0.7 m from the axis by at most 7 mm, below the 5 mm padding plus
  /// the capsule radii.
  double check_resolution_rad = 0.01;
  int ik_attempts = 8;              ///< Distinct IK goal solutions tried (seeded restarts).
  kinematics::IkOptions ik;         ///< For goal poses.
  TotgOptions totg;                 ///< Time parametrisation of the result.
  double velocity_scale = 0.5;      ///< Fraction of the joint velocity limits used.
  double acceleration_scale = 0.5;  ///< Fraction of the joint acceleration limits used.
  std::uint64_t seed = 0;           ///< OMPL and IK restarts are seeded: plans are repeatable.
  void Validate() const;            ///< Throws std::invalid_argument naming the field.
};

enum class PlanStatus {
  kSuccess,          ///< An exact, collision-free, time-parametrised path.
  kInvalidStart,     ///< The start configuration collides or violates the limits.
  kInvalidGoal,      ///< The goal configuration collides or violates the limits.
  kNoIkSolution,     ///< No collision-free IK solution for the goal pose.
  kBudgetExhausted,  ///< OMPL found no exact path within max_iterations.
  kTimeParametrizationFailed,
  kInvalidInput,  ///< Non-finite input or bad options.
};
const char* ToString(PlanStatus status);

struct PlanResult {
  PlanStatus status = PlanStatus::kInvalidInput;
  std::string message;
  std::vector<robot::ArmJoints> waypoints;  ///< The shortcut joint path (start ... goal).
  std::optional<Trajectory> trajectory;     ///< TOTG of the waypoints.
  CollisionPair collision;                  ///< For kInvalidStart / kInvalidGoal.
  int iterations = 0;            ///< RRTConnect iterations used (0: the straight line was free).
  double planning_time_s = 0.0;  ///< Wall time, for reporting only: no decision reads it.
  bool ok() const { return status == PlanStatus::kSuccess; }
};

class MotionPlanner {
 public:
  /// The collision model must outlive the planner.
  explicit MotionPlanner(const CollisionModel* model);

  /// Plans `arm` from q_start to q_goal while the other arm stays at q_other.
  [[nodiscard]] PlanResult PlanToConfiguration(robot::Arm arm, const robot::ArmJoints& q_start,
                                               const robot::ArmJoints& q_goal,
                                               const robot::ArmJoints& q_other,
                                               const PlannerOptions& options) const;

  /// Plans `arm` to an EE pose X_RE_goal: IK (seeded from q_start, then restarts) for
  /// collision-free goal configurations, the nearest first. A goal_filter, if given, must also
  /// accept a goal configuration (e.g. what the arm does next is feasible from it).
  [[nodiscard]] PlanResult PlanToPose(
      robot::Arm arm, const robot::ArmJoints& q_start, const geometry::Pose& X_RE_goal,
      const robot::ArmJoints& q_other, const PlannerOptions& options,
      const std::function<bool(const robot::ArmJoints&)>& goal_filter = {}) const;

  /// True if the straight joint-space segment from a to b is collision-free at the given
  /// resolution (rad).
  bool SegmentValid(robot::Arm arm, const robot::ArmJoints& a, const robot::ArmJoints& b,
                    const robot::ArmJoints& q_other, double resolution_rad) const;

 private:
  bool Valid(robot::Arm arm, const robot::ArmJoints& q, const robot::ArmJoints& q_other,
             CollisionPair* pair = nullptr) const;
  const CollisionModel* model_;
};

}  // namespace odil::planning
