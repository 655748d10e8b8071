#pragma once
// The adaptation's working state, internal to src/coordination (not installed): one Adapter
// per Adapt() call. Its methods live in one file per part of the paradigm:
//   adapt.cc          the schedule (blocks of acts, stabilize / rearrange events), barriers,
//                     the output, and the public API of odil/coordination/adapt.h
//   adapt_act.cc      acts: the demo's EE path moved by dX_RO (Eq. 1) and tracked by IK, joint
//                     replay after a rearrange, blocks of acts on one clock
//   adapt_planned.cc  stabilize / rearrange: planned and straight-line moves to key poses
//   arms_apart.cc     the arms keeping clear of each other in acts
// What each does and why: docs/coordination.md.

#include <array>
#include <cstddef>
#include <functional>
#include <string>
#include <utility>
#include <vector>

#include <Eigen/Cholesky>

#include "odil/coordination/adapt.h"
#include "odil/coordination/arm_timeline.h"

namespace odil::coordination::internal {

using geometry::Pose;
using robot::Arm;
using robot::ArmJoints;

// Two demo times closer than this are the same instant (window ends that coincide with a
// sample); far below any recording period, far above round-off of times like 0.1 * k.
inline constexpr double kSameTimeS = 1e-9;

inline constexpr Arm kArms[] = {Arm::kLeft, Arm::kRight};

inline std::string ArmName(Arm arm) { return robot::ToString(arm); }

inline double MaxAbs(const ArmJoints& q) { return q.cwiseAbs().maxCoeff(); }

// Damped least squares on the TCP Jacobian, its rotation rows weighted as the IK weights its task
// space: J_w = [J_v; w J_ω] with w = 0.1 m per rad, and (J_w J_wᵀ + λ² I) with λ = 5 mm, so that
// near a singularity a step stays bounded. The branch continuation (ContinueOnBranch) steps
// along Solve; KeepClear along NullSpace. Either step is limited to kMaxStepRad per joint.
class DampedJacobian {
 public:
  static constexpr double kRotationWeightM = 0.1;
  static constexpr double kDampingM = 0.005;
  // Per iteration, max over joints: small against the branch-jump bound (0.1 rad + the demo's
  // step), so several iterations fit within one waypoint's bound.
  static constexpr double kMaxStepRad = 0.05;

  explicit DampedJacobian(kinematics::ArmJacobian J);
  // The joint step J_wᵀ (J_w J_wᵀ + λ² I)⁻¹ e for a TCP error e = [m; rad] (weighted here).
  ArmJoints Solve(geometry::Vector6d error) const;
  // v minus its damped projection on the TCP motion: v − J_wᵀ (J_w J_wᵀ + λ² I)⁻¹ J_w v, the
  // part of v that leaves the TCP (nearly) where it is.
  ArmJoints NullSpace(const ArmJoints& v) const;
  // step scaled down, if needed, so that no joint moves more than kMaxStepRad.
  static ArmJoints Limited(ArmJoints step);

 private:
  kinematics::ArmJacobian J_weighted_;
  Eigen::LDLT<Eigen::Matrix<double, 6, 6>> JJt_;
};

// "[x, y, z] m, θu [...] rad", for messages.
std::string Describe(const Pose& X);

// Demo joints of `arm` at time t, linear between samples (the demo is the piecewise-linear
// trajectory through its samples, which is also how the robot interpolates it).
ArmJoints DemoJointsAt(const JointTrajectory& demo, Arm arm, double t_s);

// "0.8 mm apart" or "overlapping by 3.1 mm", for messages.
std::string Clearance(double clearance_m);

// Joints along adapted waypoints at demo time t, linear between them (as the output
// interpolates them); before the first, the first (where the approach left the arm), after the
// last, the last.
ArmJoints WaypointsAt(const std::vector<TimedJoints>& waypoints, double demo_t_s);

// Where the other arm is at each demo time of a block, for an act that keeps clear of it:
// along its adapted act, or where it stands (it has no act in the block).
class OtherArmPath {
 public:
  explicit OtherArmPath(const ArmJoints& standing) : standing_(standing) {}
  explicit OtherArmPath(const std::vector<TimedJoints>* waypoints) : waypoints_(waypoints) {}
  ArmJoints At(double demo_t_s) const {
    return waypoints_ == nullptr ? standing_ : WaypointsAt(*waypoints_, demo_t_s);
  }

 private:
  ArmJoints standing_ = ArmJoints::Zero();
  const std::vector<TimedJoints>* waypoints_ = nullptr;
};

// The acts of one arm inside a block, adapted as one continuous motion from the first act's
// start to the last act's end (the demo between two of them is adapted the same way, since the
// other arm acts meanwhile and the arm cannot stop to plan).
struct ActSpan {
  Arm arm = Arm::kRight;
  double t_begin_s = 0.0;
  double t_end_s = 0.0;
  std::vector<int> primitives;
  bool replay = false;  // Joint-space replay (after a rearrange) instead of Cartesian.
};

// Act windows that overlap in the demo, across both arms: they run simultaneously on the
// output clock with their demo timing (uniformly scaled), starting after a barrier.
struct ActBlock {
  double t_begin_s = 0.0;
  double t_end_s = 0.0;
  std::vector<ActSpan> spans;  // At most one per arm, sorted by start.
};

// One step of the schedule: a block of acts, or a stabilize / rearrange of one arm.
struct Event {
  double order_time_s = 0.0;
  int priority = 0;  // At the same time: planned primitives (0) before blocks of acts (1).
  int block = -1;    // >= 0: a block; otherwise (arm, primitive).
  Arm arm = Arm::kRight;
  int primitive = -1;
  std::string note;
};

class Adapter {
 public:
  Adapter(const TaskPlan& plan, const JointTrajectory& demo, const Pose& dX_RO,
          const robot::JointState& current, const AdaptContext& context,
          const AdaptOptions& options)
      : plan_(plan),
        demo_(demo),
        dX_RO_(dX_RO),
        current_(current),
        context_(context),
        options_(options) {}

  AdaptResult Run();

 private:
  bool ValidateInput();
  bool BuildSchedule(std::vector<ActBlock>* blocks, std::vector<Event>* events);
  bool RunPlannedPrimitive(Arm arm, int index, const std::string& note);
  bool RunBlock(const ActBlock& block);
  bool AdaptSpan(const ActSpan& span, const OtherArmPath* other,
                 std::vector<TimedJoints>* waypoints);
  bool AdaptCartesian(const ActSpan& span, const std::vector<double>& times,
                      const OtherArmPath* other, std::vector<TimedJoints>* waypoints);
  std::vector<size_t> AdaptationOrder(const ActBlock& block) const;
  bool AtFirstActPose(const ActSpan& span) const;
  double ArmsDistance(Arm arm, const ArmJoints& q, const ArmJoints& q_other) const;
  ArmJoints KeepClear(Arm arm, const ArmJoints& q, const ArmJoints& q_other, const Pose& X_RE,
                      const ArmJoints& q_previous, double bound_rad) const;
  bool CheckArmsApart(const ActBlock& block, const std::vector<size_t>& order,
                      const std::vector<std::vector<TimedJoints>>& adapted);
  bool ArmsTouch(const ArmJoints& q_left, const ArmJoints& q_right, planning::CollisionPair* pair,
                 double* clearance_m) const;
  bool ClearOfEachOther(const ActBlock& block, const std::vector<size_t>& order,
                        std::vector<std::vector<TimedJoints>>* adapted);
  struct TrackedStep {
    kinematics::IkResult solution;
    bool within_bound = false;
    double step_rad = 0.0;   // Max over joints from the previous waypoint (if solved).
    double bound_rad = 0.0;  // The branch-jump bound of this step.
    // Straight lines: the step was solved, but the arm would touch the other arm there.
    bool arms_collide = false;
    planning::CollisionPair pair;
    double clearance_m = 0.0;  // Between the links there (negative: overlap).
  };
  bool TrackSpan(Arm arm, const std::vector<double>& times, const OtherArmPath* other,
                 std::vector<TimedJoints>* waypoints);
  std::vector<double> ReachableFrom(Arm arm, const std::vector<double>& times,
                                    const std::function<Pose(double)>& adapted_pose) const;
  bool RetryOnOtherBranches(Arm arm, const std::vector<double>& times, const Pose& X_RE_first,
                            const OtherArmPath* other, std::vector<TimedJoints>* waypoints);
  TrackedStep TrackStep(Arm arm, const ArmJoints& q_previous, double t_previous_s,
                        double t_s) const;
  TrackedStep SolveStep(Arm arm, const ArmJoints& q_seed, const ArmJoints& q_previous,
                        const Pose& X_RE, double bound_rad) const;
  bool LineSegment(Arm arm, const ArmJoints& q_previous, const Pose& X_RE_from, const Pose& X_RE_to,
                   std::vector<Eigen::VectorXd>* waypoints, TrackedStep* failed) const;
  kinematics::IkResult ContinueOnBranch(Arm arm, const ArmJoints& q_start,
                                        const Pose& X_RE_target) const;
  bool AdaptReplay(const ActSpan& span, const std::vector<double>& times,
                   std::vector<TimedJoints>* waypoints);
  bool MoveLinear(Arm arm, const Pose& X_RE_goal, double demo_t_s, const std::string& what);
  bool LinePath(Arm arm, const ArmJoints& q_start, const Pose& X_RE_goal,
                std::vector<Eigen::VectorXd>* waypoints, TrackedStep* failed, int* failed_step,
                int* steps) const;
  bool MovePlannedToPose(Arm arm, const Pose& X_RE_goal, double demo_t_s, const std::string& what,
                         const std::vector<Pose>& lines_after);
  bool MovePlannedToJoints(Arm arm, const ArmJoints& q_goal, double demo_t_s,
                           const std::string& what);
  void ReplayGripper(const ActSpan& span, double t0_s, double block_begin_s, double scale);
  double ActTimeScale(const ActBlock& block,
                      const std::vector<std::vector<TimedJoints>>& adapted) const;
  void Sync();
  void AddPhase(Phase phase);
  void Finish();
  /// Fail()'s fields: saved before a retry, cleared when it succeeds, restored when it fails.
  struct Failure {
    AdaptStatus status;
    Arm arm;
    double demo_t_s;
    Pose X_RE;
    std::string message;
  };
  Failure SavedFailure() const;
  void ClearFailure();
  bool Fail(AdaptStatus status, Arm arm, double demo_t_s, const Pose& X_RE,
            const std::string& message);

  ArmTimeline& timeline(Arm arm) { return timelines_[robot::Index(arm)]; }
  const kinematics::ArmModel& model(Arm arm) const { return context_.arm_model(arm); }
  bool CartesianMode() const {
    return plan_.paradigm == Paradigm::kActAct || plan_.paradigm == Paradigm::kStabilizeAct;
  }

  const TaskPlan& plan_;
  const JointTrajectory& demo_;
  const Pose dX_RO_;
  const robot::JointState& current_;
  const AdaptContext& context_;
  const AdaptOptions& options_;

  std::vector<ArmTimeline> timelines_;
  std::array<int, robot::kNumArms> open_hold_{-1, -1};  // Phase index of a stabilize's hold.
  AdaptResult result_;
};

}  // namespace odil::coordination::internal
