#include "odil/coordination/adapt.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <functional>
#include <limits>
#include <optional>
#include <random>
#include <sstream>
#include <stdexcept>
#include <utility>

#include "odil/coordination/arm_timeline.h"
#include "odil/geometry/so3.h"
#include "odil/planning/totg.h"

namespace odil::coordination {

using geometry::Pose;
using robot::Arm;
using robot::ArmJoints;

namespace {

// Two demo times closer than this are the same instant (window ends that coincide with a
// sample); far below any recording period, far above round-off of times like 0.1 * k.
constexpr double kSameTimeS = 1e-9;
// The current state may sit this far outside a joint limit (encoder round-off, a controller
// that stops on the limit) before it counts as out of limits.
constexpr double kCurrentLimitToleranceRad = 1e-6;
// Replayed demo joints are recorded within the limits; this only absorbs file round-off.
constexpr double kReplayLimitToleranceRad = 1e-9;
// An approach shorter than this (max over joints) is no motion at all.
constexpr double kNoMotionRad = 1e-12;
// The arms touch where their links (the collision model's shapes without the padding) come
// closer than this: about the controller's kinematic model error at the TCP in the realistic
// world (~1.2 mm, docs/reality-gap.md), rounded up. The padding is a margin for planned
// motions; counted here it would refuse what the demonstration itself did (the arms passing
// 8 mm apart).
constexpr double kArmsTouchM = 0.002;

constexpr Arm kArms[] = {Arm::kLeft, Arm::kRight};

std::string ArmName(Arm arm) { return robot::ToString(arm); }

std::string Describe(const Pose& X) {
  std::ostringstream os;
  const geometry::Vector6d x = geometry::ToTranslationAxisAngle(X);
  os << "[" << x(0) << ", " << x(1) << ", " << x(2) << "] m, θu [" << x(3) << ", " << x(4) << ", "
     << x(5) << "] rad";
  return os.str();
}

// Demo joints of `arm` at time t, linear between samples (the demo is the piecewise-linear
// trajectory through its samples, which is also how the robot interpolates it).
ArmJoints DemoJointsAt(const JointTrajectory& demo, Arm arm, double t_s) {
  const auto& t = demo.t_s;
  const auto& q = demo.q_rad[robot::Index(arm)];
  if (t_s <= t.front()) return q.front();
  if (t_s >= t.back()) return q.back();
  const size_t k = static_cast<size_t>(std::upper_bound(t.begin(), t.end(), t_s) - t.begin());
  if (t_s - t[k - 1] < kSameTimeS) return q[k - 1];
  const double alpha = (t_s - t[k - 1]) / (t[k] - t[k - 1]);
  return q[k - 1] + alpha * (q[k] - q[k - 1]);
}

// Index of the last demo sample at or before t.
size_t SampleAtOrBefore(const JointTrajectory& demo, double t_s) {
  const auto& t = demo.t_s;
  const size_t k =
      static_cast<size_t>(std::upper_bound(t.begin(), t.end(), t_s + kSameTimeS) - t.begin());
  return k == 0 ? 0 : k - 1;
}

// The demo times an act window is adapted at: its ends and every sample strictly inside, so
// the adapted path keeps the demo's waypoint density and its velocity profile.
std::vector<double> WindowTimes(const JointTrajectory& demo, double t_begin_s, double t_end_s) {
  std::vector<double> times = {t_begin_s};
  for (double t : demo.t_s) {
    if (t > t_begin_s + kSameTimeS && t < t_end_s - kSameTimeS) times.push_back(t);
  }
  if (t_end_s > t_begin_s + kSameTimeS) times.push_back(t_end_s);
  return times;
}

double MaxAbs(const ArmJoints& q) { return q.cwiseAbs().maxCoeff(); }

// "0.8 mm apart" or "overlapping by 3.1 mm", for messages.
std::string Clearance(double clearance_m) {
  std::ostringstream os;
  os.precision(2);
  os << std::fixed;
  if (clearance_m >= 0.0) {
    os << clearance_m * 1e3 << " mm apart";
  } else {
    os << "overlapping by " << -clearance_m * 1e3 << " mm";
  }
  return os.str();
}

// Joints along adapted waypoints at demo time t, linear between them (as the output
// interpolates them); before the first, the first (where the approach left the arm), after the
// last, the last.
ArmJoints WaypointsAt(const std::vector<TimedJoints>& waypoints, double demo_t_s) {
  if (demo_t_s <= waypoints.front().demo_t_s) return waypoints.front().q_rad;
  if (demo_t_s >= waypoints.back().demo_t_s) return waypoints.back().q_rad;
  const auto after =
      std::upper_bound(waypoints.begin(), waypoints.end(), demo_t_s,
                       [](double t, const TimedJoints& w) { return t < w.demo_t_s; });
  const TimedJoints& a = *(after - 1);
  const TimedJoints& b = *after;
  const double alpha = (demo_t_s - a.demo_t_s) / (b.demo_t_s - a.demo_t_s);
  return a.q_rad + alpha * (b.q_rad - a.q_rad);
}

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

// "; joints at their limits: 2 (lower), 6 (upper)" for a failure message, or "" (1-based
// joint numbers, as the robot's documentation counts them).
std::string JointsAtLimits(const kinematics::ArmModel& arm_model, const ArmJoints& q) {
  constexpr double kAtLimitRad = 1e-3;
  std::ostringstream os;
  for (int j = 0; j < robot::kArmDof; ++j) {
    const bool lower = q[j] <= arm_model.lower_limits()[j] + kAtLimitRad;
    const bool upper = q[j] >= arm_model.upper_limits()[j] - kAtLimitRad;
    if (!lower && !upper) continue;
    os << (os.tellp() == 0 ? "; joints at their limits: " : ", ") << j + 1
       << (lower ? " (lower)" : " (upper)");
  }
  return os.str();
}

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
  bool CheckArmsApart(const ActBlock& block, const std::vector<std::vector<TimedJoints>>& adapted);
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
  bool LineSegment(Arm arm, const ArmJoints& q_previous, const Pose& X_RE_from,
                   const Pose& X_RE_to, std::vector<Eigen::VectorXd>* waypoints,
                   TrackedStep* failed) const;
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

bool Adapter::Fail(AdaptStatus status, Arm arm, double demo_t_s, const Pose& X_RE,
                   const std::string& message) {
  result_.status = status;
  result_.failed_arm = arm;
  result_.failed_demo_time_s = demo_t_s;
  result_.failed_X_RE = X_RE;
  result_.message = message;
  return false;
}

Adapter::Failure Adapter::SavedFailure() const {
  return {result_.status, result_.failed_arm, result_.failed_demo_time_s, result_.failed_X_RE,
          result_.message};
}

void Adapter::ClearFailure() {
  const AdaptResult defaults;
  result_.status = defaults.status;
  result_.failed_arm = defaults.failed_arm;
  result_.failed_demo_time_s = defaults.failed_demo_time_s;
  result_.failed_X_RE = defaults.failed_X_RE;
  result_.message = defaults.message;
}

bool Adapter::ValidateInput() {
  const Arm none = plan_.servo_arm;
  const double nan = std::numeric_limits<double>::quiet_NaN();
  try {
    options_.Validate();
    plan_.Validate();
    demo_.Validate();
  } catch (const std::invalid_argument& e) {
    return Fail(AdaptStatus::kInvalidInput, none, nan, Pose(), e.what());
  }
  for (Arm arm : kArms) {
    for (const Primitive& p : plan_.primitives[robot::Index(arm)]) {
      if (p.t_end_s > demo_.duration_s() + kSameTimeS) {
        std::ostringstream os;
        os << ArmName(arm) << " arm " << ToString(p.kind) << " window ends at " << p.t_end_s
           << " s, after the demo's end at " << demo_.duration_s() << " s";
        return Fail(AdaptStatus::kInvalidInput, arm, p.t_end_s, Pose(), os.str());
      }
    }
  }
  if (!dX_RO_.translation().allFinite() || !dX_RO_.rotation().coeffs().allFinite()) {
    return Fail(AdaptStatus::kInvalidInput, none, nan, Pose(), "dX_RO is not finite");
  }
  for (Arm arm : kArms) {
    const ArmJoints& q = current_.q(arm);
    const double opening = current_.gripper_opening_m[robot::Index(arm)];
    if (!q.allFinite() || !std::isfinite(opening) || opening < 0.0) {
      return Fail(AdaptStatus::kInvalidInput, arm, nan, Pose(),
                  "current state of the " + ArmName(arm) +
                      " arm has a non-finite joint or a negative / non-finite gripper opening");
    }
    if (!model(arm).WithinLimits(q, kCurrentLimitToleranceRad)) {
      return Fail(AdaptStatus::kJointLimit, arm, nan, model(arm).TcpPose(q),
                  "current configuration of the " + ArmName(arm) + " arm is outside its limits");
    }
  }
  return true;
}

// Blocks: acts sorted by start, merged while they overlap an open block (touching windows are
// sequential). Events: blocks and planned primitives in demo order; a planned primitive that
// starts inside a block runs before it (its result, a stabilized or rearranged object, is what
// the acts need) unless its arm acts in that block before it, in which case it runs after.
bool Adapter::BuildSchedule(std::vector<ActBlock>* blocks, std::vector<Event>* events) {
  struct ActRef {
    Arm arm;
    int index;
    double t_begin_s, t_end_s;
  };
  std::vector<ActRef> acts;
  for (Arm arm : kArms) {
    const auto& primitives = plan_.primitives[robot::Index(arm)];
    for (int i = 0; i < static_cast<int>(primitives.size()); ++i) {
      if (primitives[i].kind == PrimitiveKind::kAct) {
        acts.push_back({arm, i, primitives[i].t_begin_s, primitives[i].t_end_s});
      }
    }
  }
  std::stable_sort(acts.begin(), acts.end(),
                   [](const ActRef& a, const ActRef& b) { return a.t_begin_s < b.t_begin_s; });
  // The first rearrange's end: acts after it replay joints in Rearrange-Act / -Rearrange.
  double first_rearrange_end_s = std::numeric_limits<double>::infinity();
  for (const auto& arm_primitives : plan_.primitives) {
    for (const Primitive& p : arm_primitives) {
      if (p.kind == PrimitiveKind::kRearrange) {
        first_rearrange_end_s = std::min(first_rearrange_end_s, p.t_end_s);
      }
    }
  }
  for (const ActRef& act : acts) {
    if (blocks->empty() || act.t_begin_s >= blocks->back().t_end_s - kSameTimeS) {
      blocks->push_back({act.t_begin_s, act.t_end_s, {}});
    }
    ActBlock& block = blocks->back();
    block.t_end_s = std::max(block.t_end_s, act.t_end_s);
    auto span = std::find_if(block.spans.begin(), block.spans.end(),
                             [&](const ActSpan& s) { return s.arm == act.arm; });
    if (span == block.spans.end()) {
      ActSpan fresh;
      fresh.arm = act.arm;
      fresh.t_begin_s = act.t_begin_s;
      fresh.t_end_s = act.t_end_s;
      fresh.replay = !CartesianMode() && act.t_begin_s >= first_rearrange_end_s - kSameTimeS;
      block.spans.push_back(fresh);
      span = block.spans.end() - 1;
    }
    span->t_end_s = std::max(span->t_end_s, act.t_end_s);
    span->primitives.push_back(act.index);
  }
  for (int b = 0; b < static_cast<int>(blocks->size()); ++b) {
    events->push_back({(*blocks)[b].t_begin_s, 1, b, Arm::kRight, -1, ""});
  }
  for (Arm arm : kArms) {
    const auto& primitives = plan_.primitives[robot::Index(arm)];
    for (int i = 0; i < static_cast<int>(primitives.size()); ++i) {
      const Primitive& p = primitives[i];
      if (p.kind == PrimitiveKind::kAct) continue;
      Event event{p.t_begin_s, 0, -1, arm, i, ""};
      for (const ActBlock& block : *blocks) {
        if (!(p.t_begin_s > block.t_begin_s + kSameTimeS &&
              p.t_begin_s < block.t_end_s - kSameTimeS)) {
          continue;
        }
        const auto own = std::find_if(block.spans.begin(), block.spans.end(),
                                      [&](const ActSpan& s) { return s.arm == arm; });
        if (own != block.spans.end() && p.t_begin_s < own->t_end_s) {
          std::ostringstream os;
          os << ArmName(arm) << " arm " << ToString(p.kind) << " at " << p.t_begin_s
             << " s falls between two of its acts that overlap the other arm's act: the arm "
                "cannot stop to plan while the other acts";
          return Fail(AdaptStatus::kInvalidInput, arm, p.t_begin_s, Pose(), os.str());
        }
        std::ostringstream os;
        if (own == block.spans.end()) {
          event.order_time_s = block.t_begin_s;
          os << "run before the acts of [" << block.t_begin_s << ", " << block.t_end_s
             << "] s that it overlaps in the demo";
        } else {
          event.order_time_s = block.t_end_s;
          os << "run after the acts of [" << block.t_begin_s << ", " << block.t_end_s
             << "] s that it overlaps in the demo";
        }
        event.note = os.str();
      }
      events->push_back(event);
    }
  }
  std::stable_sort(events->begin(), events->end(), [](const Event& a, const Event& b) {
    if (a.order_time_s != b.order_time_s) return a.order_time_s < b.order_time_s;
    return a.priority < b.priority;
  });
  return true;
}

AdaptResult Adapter::Run() {
  if (!ValidateInput()) return std::move(result_);
  for (Arm arm : kArms) {
    const int a = robot::Index(arm);
    // The demo starts at the bottleneck, where the test scene corresponds to it: its first
    // grip force is the one to keep until a primitive commands another.
    timelines_.emplace_back(current_.q(arm), current_.gripper_opening_m[a],
                            demo_.gripper_force_n[a].front());
  }
  std::vector<ActBlock> blocks;
  std::vector<Event> events;
  if (!BuildSchedule(&blocks, &events)) return std::move(result_);
  for (const Event& event : events) {
    const bool ok = event.block >= 0 ? RunBlock(blocks[event.block])
                                     : RunPlannedPrimitive(event.arm, event.primitive, event.note);
    if (!ok) {
      result_.phases.clear();
      result_.act_waypoints = {};
      return std::move(result_);
    }
  }
  Finish();
  result_.status = AdaptStatus::kSuccess;
  result_.message.clear();
  return std::move(result_);
}

// Phase barrier: both arms continue from the same instant; the one that finished first holds.
void Adapter::Sync() {
  const double t = std::max(timelines_[0].end_time_s(), timelines_[1].end_time_s());
  for (ArmTimeline& timeline : timelines_) timeline.HoldUntil(t);
}

void Adapter::AddPhase(Phase phase) {
  // Phases are added when they end, so the arm's timeline ends where the phase does.
  phase.q_end_rad = timeline(phase.arm).end_q();
  int& hold = open_hold_[robot::Index(phase.arm)];
  if (hold >= 0) {
    result_.phases[hold].t_end_s = phase.t_begin_s;
    hold = -1;
  }
  result_.phases.push_back(std::move(phase));
}

// Stabilize / rearrange: the key poses in order, each reached by a planned or straight-line
// motion and followed by its gripper command and dwell, while the other arm holds still (the
// planner treats it as a static obstacle, so planned motions of the two arms never overlap).
bool Adapter::RunPlannedPrimitive(Arm arm, int index, const std::string& note) {
  Sync();
  const Primitive& p = plan_.primitives[robot::Index(arm)][index];
  ArmTimeline& line = timeline(arm);
  for (size_t k = 0; k < p.key_poses.size(); ++k) {
    const KeyPose& key = p.key_poses[k];
    const Pose X_RE_goal = KeyPoseTarget(key, dX_RO_);
    std::ostringstream what;
    what << ToString(p.kind) << (p.object.empty() ? "" : " " + p.object) << " (primitive " << index
         << "), key pose " << k << " ("
         << (key.frame == KeyPoseFrame::kObject ? "object frame, moved by dX_RO"
                                                : "robot frame, as demonstrated")
         << ")";
    const double t_begin = line.end_time_s();
    // A planned key pose's goal configuration must let the straight lines that follow it run
    // (look-ahead): the IK goal nearest the arm can put a joint where the next line drives it
    // onto its limit (uncover_scissor seed 10: joint 2, 5 mm into the line to the scissors).
    std::vector<Pose> lines_after;
    for (size_t n = k + 1; n < p.key_poses.size() && p.key_poses[n].linear; ++n) {
      lines_after.push_back(KeyPoseTarget(p.key_poses[n], dX_RO_));
    }
    bool moved = key.linear ? MoveLinear(arm, X_RE_goal, p.t_begin_s, what.str())
                            : MovePlannedToPose(arm, X_RE_goal, p.t_begin_s, what.str(),
                                                lines_after);
    bool planned_instead = false;
    if (!moved && key.linear && k == 0 && options_.plan_refused_first_line) {
      // The primitive's first move starts wherever the arm was left (the servo arm at the test
      // bottleneck, on the branch the servo's differential IK ended on) and goes to a pose in
      // free space above the object (a pregrasp): the demo's straight line is not needed there,
      // and on the servo's branch it can cross a singularity (hang_pan 4dof seed 6: a 0.75 rad
      // step half-way). Planned instead, with the same look-ahead; the line's failure is the
      // one reported if planning fails too.
      const Failure line_failure = SavedFailure();
      moved = MovePlannedToPose(arm, X_RE_goal, p.t_begin_s, what.str(), lines_after);
      if (moved) {
        ClearFailure();
        planned_instead = true;
      } else {
        Fail(line_failure.status, line_failure.arm, line_failure.demo_t_s, line_failure.X_RE,
             line_failure.message + " (planned instead: " + result_.message + ")");
      }
    }
    if (!moved) return false;
    if (planned_instead) what << "; the straight line was refused, planned instead";
    Phase motion{arm,         p.kind,
                 index,       key.linear && !planned_instead ? PhaseKind::kLinear
                                                             : PhaseKind::kPlanned,
                 t_begin,     line.end_time_s(),
                 p.t_begin_s, p.t_end_s,
                 1.0,         what.str() + (note.empty() ? "" : "; " + note)};
    AddPhase(motion);
    const double t_grip = line.end_time_s();
    line.CommandGripper(t_grip, key.gripper_opening_m, key.gripper_force_n);
    line.HoldUntil(t_grip + key.dwell_s);
    std::ostringstream grip;
    grip << "gripper to " << key.gripper_opening_m << " m, " << key.gripper_force_n << " N, dwell "
         << key.dwell_s << " s";
    AddPhase({arm, p.kind, index, PhaseKind::kGripper, t_grip, line.end_time_s(), p.t_begin_s,
              p.t_end_s, 1.0, grip.str()});
  }
  if (p.kind == PrimitiveKind::kStabilize) {
    // Held until the arm's next phase (or the end): through the other arm's acts.
    AddPhase({arm, p.kind, index, PhaseKind::kHold, line.end_time_s(), line.end_time_s(),
              p.t_begin_s, p.t_end_s, 1.0, "stabilize: hold still"});
    open_hold_[robot::Index(arm)] = static_cast<int>(result_.phases.size()) - 1;
  }
  Sync();
  return true;
}

bool Adapter::MovePlannedToPose(Arm arm, const Pose& X_RE_goal, double demo_t_s,
                                const std::string& what, const std::vector<Pose>& lines_after) {
  const ArmJoints& q_other = timeline(robot::Other(arm)).end_q();
  std::function<bool(const ArmJoints&)> lines_run;
  if (!lines_after.empty()) {
    lines_run = [&](const ArmJoints& q_goal) {
      ArmJoints q = q_goal;
      for (const Pose& X_RE_next : lines_after) {
        std::vector<Eigen::VectorXd> waypoints;
        TrackedStep failed;
        int failed_step = 0, steps = 0;
        if (!LinePath(arm, q, X_RE_next, &waypoints, &failed, &failed_step, &steps)) return false;
        q = waypoints.back();
      }
      return true;
    };
  }
  planning::PlanResult plan = context_.planner().PlanToPose(
      arm, timeline(arm).end_q(), X_RE_goal, q_other, options_.planner, lines_run);
  if (!plan.ok() && lines_run) {
    // No goal lets the lines run: plan to the nearest goal anyway, and the line that fails
    // reports where and why.
    plan = context_.planner().PlanToPose(arm, timeline(arm).end_q(), X_RE_goal, q_other,
                                         options_.planner);
  }
  if (!plan.ok()) {
    return Fail(AdaptStatus::kPlanningFailed, arm, demo_t_s, X_RE_goal,
                ArmName(arm) + " arm " + what + " at " + Describe(X_RE_goal) + ": " +
                    planning::ToString(plan.status) + ": " + plan.message);
  }
  timeline(arm).AppendTrajectory(*plan.trajectory);
  return true;
}

bool Adapter::MovePlannedToJoints(Arm arm, const ArmJoints& q_goal, double demo_t_s,
                                  const std::string& what) {
  const ArmJoints& q_other = timeline(robot::Other(arm)).end_q();
  const planning::PlanResult plan = context_.planner().PlanToConfiguration(
      arm, timeline(arm).end_q(), q_goal, q_other, options_.planner);
  if (!plan.ok()) {
    const Pose X_RE_goal = model(arm).TcpPose(q_goal);
    return Fail(AdaptStatus::kPlanningFailed, arm, demo_t_s, X_RE_goal,
                ArmName(arm) + " arm " + what + " at " + Describe(X_RE_goal) + ": " +
                    planning::ToString(plan.status) + ": " + plan.message);
  }
  timeline(arm).AppendTrajectory(*plan.trajectory);
  return true;
}

// The IK waypoints of a straight Cartesian line (linear in translation, slerp in rotation)
// from q_start's TCP to the goal, each seeded from the previous one (LineSegment). On failure
// `failed` is the step that failed and *failed_step its index (1-based) of *steps.
bool Adapter::LinePath(Arm arm, const ArmJoints& q_start, const Pose& X_RE_goal,
                       std::vector<Eigen::VectorXd>* waypoints, TrackedStep* failed,
                       int* failed_step, int* steps) const {
  const Pose X_RE_start = model(arm).TcpPose(q_start);
  const double steps_for_translation =
      geometry::TranslationDistance(X_RE_start, X_RE_goal) / options_.linear_step_m;
  const double steps_for_rotation =
      geometry::RotationDistance(X_RE_start, X_RE_goal) / options_.linear_step_rad;
  *steps =
      std::max(1, static_cast<int>(std::ceil(std::max(steps_for_translation, steps_for_rotation))));
  waypoints->assign(1, q_start);
  // The other arm holds still meanwhile (RunPlannedPrimitive).
  const ArmJoints& q_other = timelines_[robot::Index(robot::Other(arm))].end_q();
  for (int i = 1; i <= *steps; ++i) {
    const Pose X_RE_from =
        geometry::Interpolate(X_RE_start, X_RE_goal, static_cast<double>(i - 1) / *steps);
    const Pose X_RE = geometry::Interpolate(X_RE_start, X_RE_goal, static_cast<double>(i) / *steps);
    const size_t first_new = waypoints->size();
    if (!LineSegment(arm, waypoints->back(), X_RE_from, X_RE, waypoints, failed)) {
      *failed_step = i;
      return false;
    }
    if (!options_.check_arm_collisions) continue;
    for (size_t k = first_new; k < waypoints->size(); ++k) {
      const ArmJoints q = (*waypoints)[k];
      const bool hit = arm == Arm::kLeft
                           ? ArmsTouch(q, q_other, &failed->pair, &failed->clearance_m)
                           : ArmsTouch(q_other, q, &failed->pair, &failed->clearance_m);
      if (hit) {
        failed->arms_collide = true;
        *failed_step = i;
        return false;
      }
    }
  }
  return true;
}

// A straight line from the arm's TCP to the goal (LinePath), timed by TOTG.
bool Adapter::MoveLinear(Arm arm, const Pose& X_RE_goal, double demo_t_s, const std::string& what) {
  const kinematics::ArmModel& arm_model = model(arm);
  std::vector<Eigen::VectorXd> waypoints;
  TrackedStep failed;
  int failed_step = 0, steps = 0;
  if (!LinePath(arm, timeline(arm).end_q(), X_RE_goal, &waypoints, &failed, &failed_step,
                &steps)) {
    const Pose X_RE = geometry::Interpolate(arm_model.TcpPose(timeline(arm).end_q()), X_RE_goal,
                                            static_cast<double>(failed_step) / steps);
    std::ostringstream os;
    os << ArmName(arm) << " arm " << what << ": straight line, step " << failed_step << "/"
       << steps;
    if (failed.arms_collide) {
      os << " at " << Describe(X_RE) << ": the arms would collide (" << failed.pair.a << " and "
         << failed.pair.b << " " << Clearance(failed.clearance_m)
         << ", the other arm holding still)";
      return Fail(AdaptStatus::kArmCollision, arm, demo_t_s, X_RE, os.str());
    }
    if (!failed.solution.ok()) {
      os << " at " << Describe(X_RE) << ": IK " << kinematics::ToString(failed.solution.status)
         << ": " << failed.solution.message;
      return Fail(AdaptStatus::kIkFailed, arm, demo_t_s, X_RE, os.str());
    }
    os << " needs a joint step of " << failed.step_rad << " rad (bound " << failed.bound_rad
       << " rad, also divided in up to " << options_.max_step_subdivision
       << " parts): the line leaves the IK branch";
    return Fail(AdaptStatus::kBranchJump, arm, demo_t_s, X_RE, os.str());
  }
  const planning::TotgResult timed = planning::ComputeTimeOptimalTrajectory(
      waypoints, options_.planner.velocity_scale * arm_model.max_velocity(),
      options_.planner.acceleration_scale * arm_model.max_acceleration(), options_.planner.totg);
  if (!timed.ok()) {
    return Fail(AdaptStatus::kTimeParametrizationFailed, arm, demo_t_s, X_RE_goal,
                ArmName(arm) + " arm " + what + ": TOTG: " + timed.message);
  }
  timeline(arm).AppendTrajectory(*timed.trajectory);
  return true;
}

bool Adapter::AdaptSpan(const ActSpan& span, const OtherArmPath* other,
                        std::vector<TimedJoints>* waypoints) {
  const std::vector<double> times = WindowTimes(demo_, span.t_begin_s, span.t_end_s);
  return span.replay ? AdaptReplay(span, times, waypoints)
                     : AdaptCartesian(span, times, other, waypoints);
}

// Cartesian act (Act-Act, Stabilize-Act): X_RE'(t) = dX_RO * FK(q_demo(t)) at the demo's
// times, IK seeded from the previous solution moved by the demo's own joint step. On the same
// branch this follows the demo's redundancy resolution (the elbow moves as demonstrated), and
// for dX_RO = I the seed is already the demo's configuration, so the demo is reproduced.
bool Adapter::AdaptCartesian(const ActSpan& span, const std::vector<double>& all_times,
                             const OtherArmPath* other, std::vector<TimedJoints>* waypoints) {
  const Arm arm = span.arm;
  const kinematics::IkSolver& ik = context_.ik(arm);
  const ArmJoints q_now = timeline(arm).end_q();
  const Pose X_RE_now = model(arm).TcpPose(q_now);
  auto adapted_pose = [&](double t_s) {  // Eq. 1 on the EE path.
    return dX_RO_ * model(arm).TcpPose(DemoJointsAt(demo_, arm, t_s));
  };
  // At the first pose already (the servo arm at the test bottleneck): keep the arm's branch.
  const bool at_start = [&] {
    const Pose X_RE_first = adapted_pose(all_times.front());
    return geometry::TranslationDistance(X_RE_now, X_RE_first) < options_.at_pose_tolerance_m &&
           geometry::RotationDistance(X_RE_now, X_RE_first) < options_.at_pose_tolerance_rad;
  }();
  const std::vector<double> times =
      at_start ? all_times : ReachableFrom(arm, all_times, adapted_pose);
  // --- The first waypoint: keep the arm's branch if it is there, else the demo's. ---
  const ArmJoints q_demo_first = DemoJointsAt(demo_, arm, times.front());
  const Pose X_RE_first = adapted_pose(times.front());
  {
    // Elsewhere than at the first pose the demo's configuration is the natural branch; try
    // both.
    const std::vector<ArmJoints> seeds = at_start ? std::vector<ArmJoints>{q_now, q_demo_first}
                                                  : std::vector<ArmJoints>{q_demo_first, q_now};
    // First from the seeds alone (no random restarts: a restart lands on whichever branch it
    // finds), then with restarts: any branch will do for the first waypoint.
    kinematics::IkOptions local = options_.ik;
    local.max_restarts = 0;
    kinematics::IkResult solution;
    for (const ArmJoints& seed : seeds) {
      solution = ik.Solve(X_RE_first, seed, local);
      if (solution.ok()) break;
    }
    for (size_t k = 0; !solution.ok() && k < seeds.size(); ++k) {
      solution = ik.Solve(X_RE_first, seeds[k], options_.ik);
    }
    if (!solution.ok()) {
      std::ostringstream os;
      os << ArmName(arm) << " arm act at demo t = " << times.front()
         << " s, X_RE' = dX_RO X_RE at " << Describe(X_RE_first) << ": IK "
         << kinematics::ToString(solution.status) << ": " << solution.message;
      return Fail(AdaptStatus::kIkFailed, arm, times.front(), X_RE_first, os.str());
    }
    // The servo arm starts where it is; another arm's first waypoint is reached by a planned
    // approach, from any configuration that keeps clear.
    if (other != nullptr && !at_start) {
      solution.q = KeepClear(arm, solution.q, other->At(times.front()), X_RE_first, solution.q,
                             std::numeric_limits<double>::infinity());
    }
    waypoints->push_back({0.0, times.front(), solution.q});
    if (TrackSpan(arm, times, other, waypoints)) return true;
    if (at_start) return false;  // The servo arm keeps its branch at the bottleneck.
  }
  return RetryOnOtherBranches(arm, times, X_RE_first, other, waypoints);
}

// The act's demo times from the first whose adapted pose has an IK solution, if the first has
// none and one within max_unreachable_approach_s has (sampled every 0.1 s of demo time); else
// all of them (the first pose's failure is then reported).
std::vector<double> Adapter::ReachableFrom(
    Arm arm, const std::vector<double>& times,
    const std::function<Pose(double)>& adapted_pose) const {
  if (options_.max_unreachable_approach_s <= 0.0 || times.size() < 2) return times;
  const kinematics::IkSolver& ik = context_.ik(arm);
  const ArmJoints q_seed = DemoJointsAt(demo_, arm, times.front());
  if (ik.Solve(adapted_pose(times.front()), q_seed, options_.ik).ok()) return times;
  constexpr double kProbeS = 0.1;
  double next_probe_s = times.front() + kProbeS;
  for (std::size_t i = 1; i < times.size(); ++i) {
    if (times[i] - times.front() > options_.max_unreachable_approach_s) break;
    if (times[i] < next_probe_s - 1e-9) continue;
    next_probe_s = times[i] + kProbeS;
    if (ik.Solve(adapted_pose(times[i]), DemoJointsAt(demo_, arm, times[i]), options_.ik).ok()) {
      return std::vector<double>(times.begin() + static_cast<std::ptrdiff_t>(i), times.end());
    }
  }
  return times;
}

// A span that failed from its first waypoint's branch is tried again from other IK solutions
// of the first pose (random starts within the limits, deterministic): the demo's branch can
// run into a joint limit once the object has turned (lift_rack's left arm under a 56 deg yaw
// stalls with joint 2 at its limit, while the same path is reachable with the shoulder turned
// the other way). The planned approach to the act then takes the arm to that branch. The
// first attempt's failure is the one reported if no branch carries the whole span.
bool Adapter::RetryOnOtherBranches(Arm arm, const std::vector<double>& times,
                                   const Pose& X_RE_first, const OtherArmPath* other,
                                   std::vector<TimedJoints>* waypoints) {
  if (options_.first_waypoint_branches <= 0) return false;
  // Fail()'s fields of the first attempt (before it they had their defaults: a failure ends
  // the adaptation).
  const Failure first = SavedFailure();
  const kinematics::ArmModel& arm_model = model(arm);
  std::vector<ArmJoints> tried = {waypoints->front().q_rad};
  std::mt19937_64 rng(options_.ik.seed + 0x9e3779b97f4a7c15ULL * (robot::Index(arm) + 1));
  kinematics::IkOptions local = options_.ik;
  local.max_restarts = 0;
  constexpr double kDistinctRad = 0.2;  // Max over joints: another solution, not the same one.
  for (int k = 0; k < options_.first_waypoint_branches; ++k) {
    ArmJoints q_seed;
    for (int j = 0; j < robot::kArmDof; ++j) {
      q_seed[j] = std::uniform_real_distribution<double>(arm_model.lower_limits()[j],
                                                         arm_model.upper_limits()[j])(rng);
    }
    kinematics::IkResult solution = context_.ik(arm).Solve(X_RE_first, q_seed, local);
    if (!solution.ok()) continue;
    const bool seen = std::any_of(tried.begin(), tried.end(), [&](const ArmJoints& q) {
      return MaxAbs(q - solution.q) < kDistinctRad;
    });
    if (seen) continue;
    tried.push_back(solution.q);
    // The planned approach must be able to end there (not in collision with the table or the
    // other arm where it is now).
    const ArmJoints& q_other = timeline(robot::Other(arm)).end_q();
    if (!context_.planner().SegmentValid(arm, solution.q, solution.q, q_other,
                                         options_.planner.check_resolution_rad)) {
      continue;
    }
    if (other != nullptr) {
      solution.q = KeepClear(arm, solution.q, other->At(times.front()), X_RE_first, solution.q,
                             std::numeric_limits<double>::infinity());
    }
    waypoints->assign(1, {0.0, times.front(), solution.q});
    if (TrackSpan(arm, times, other, waypoints)) {
      ClearFailure();
      return true;
    }
  }
  std::ostringstream also;
  also << " (the same from " << tried.size() - 1 << " other IK branch(es) of the act's first pose, "
       << options_.first_waypoint_branches << " random starts)";
  return Fail(first.status, first.arm, first.demo_t_s, first.X_RE, first.message + also.str());
}

// Every demo sample after the first waypoint (waypoints->front()), tracked from the previous
// solution.
bool Adapter::TrackSpan(Arm arm, const std::vector<double>& times, const OtherArmPath* other,
                        std::vector<TimedJoints>* waypoints) {
  for (size_t i = 1; i < times.size(); ++i) {
    const TimedJoints previous = waypoints->back();
    const TrackedStep whole = TrackStep(arm, previous.q_rad, previous.demo_t_s, times[i]);
    TrackedStep step = whole;
    std::vector<TimedJoints> sub_waypoints;
    if (!step.within_bound) {
      // A continuous but fast swing (near a singularity: the adapted path passes it on another
      // side than the demo, and two joints turn against each other) shrinks when the demo step
      // is divided; a branch flip does not, one part keeps the whole jump. The parts become
      // waypoints, and the block's time scaling slows the act for the velocity limits.
      for (int parts = 2; parts <= options_.max_step_subdivision && !step.within_bound;
           parts *= 2) {
        sub_waypoints.clear();
        TimedJoints from = previous;
        bool all_within = true;
        for (int k = 1; k <= parts && all_within; ++k) {
          const double t = previous.demo_t_s + (times[i] - previous.demo_t_s) * k / parts;
          const TrackedStep part = TrackStep(arm, from.q_rad, from.demo_t_s, t);
          all_within = part.within_bound;
          from = {0.0, t, part.solution.q};
          sub_waypoints.push_back(from);
          if (k == parts) step = part;
        }
        if (!all_within) step.within_bound = false;
      }
      // Refused: the whole step's failure is the one to report (a part can fail otherwise,
      // e.g. IK at a part of a path that leaves the workspace).
      if (!step.within_bound) step = whole;
    }
    const ArmJoints q_demo = DemoJointsAt(demo_, arm, times[i]);
    const Pose X_RE = dX_RO_ * model(arm).TcpPose(q_demo);
    std::ostringstream where;
    where << ArmName(arm) << " arm act at demo t = " << times[i] << " s, X_RE' = dX_RO X_RE at "
          << Describe(X_RE);
    if (!step.solution.ok()) {
      return Fail(AdaptStatus::kIkFailed, arm, times[i], X_RE,
                  where.str() + ": IK " + kinematics::ToString(step.solution.status) + ": " +
                      step.solution.message);
    }
    if (!step.within_bound) {
      std::ostringstream os;
      os << where.str() << ": the IK solution is " << step.step_rad
         << " rad (max over joints) from the previous waypoint, bound " << step.bound_rad
         << " rad, also with the demo step divided in up to " << options_.max_step_subdivision
         << ": refusing a branch jump";
      return Fail(AdaptStatus::kBranchJump, arm, times[i], X_RE, os.str());
    }
    if (sub_waypoints.empty()) sub_waypoints.push_back({0.0, times[i], step.solution.q});
    if (other != nullptr) {
      // Each new waypoint keeps clear of the other arm at its instant, within the branch-jump
      // bound of its own demo step from the waypoint before it.
      for (TimedJoints& w : sub_waypoints) {
        const TimedJoints& before = waypoints->back();
        const double bound_rad =
            options_.max_joint_step_rad +
            options_.branch_step_ratio * MaxAbs(DemoJointsAt(demo_, arm, w.demo_t_s) -
                                                DemoJointsAt(demo_, arm, before.demo_t_s));
        const Pose X_RE_w = dX_RO_ * model(arm).TcpPose(DemoJointsAt(demo_, arm, w.demo_t_s));
        w.q_rad = KeepClear(arm, w.q_rad, other->At(w.demo_t_s), X_RE_w, before.q_rad, bound_rad);
        waypoints->push_back(w);
      }
    } else {
      waypoints->insert(waypoints->end(), sub_waypoints.begin(), sub_waypoints.end());
    }
  }
  return true;
}

// One tracking step of a Cartesian act: the pose dX_RO FK(q_demo(t_s)) solved from the previous
// solution moved by the demo's own joint step and the redundancy pull. First by the exact IK from
// that seed (no restarts: a restart lands on whichever branch it finds), then, if that fails or
// jumps, by a damped continuation from the previous solution, which cannot leave the branch.
// Near the wrist singularity (q6 ≈ 0) the exact solve can diverge although a nearby solution on
// the branch exists.
Adapter::TrackedStep Adapter::TrackStep(Arm arm, const ArmJoints& q_previous,
                                        double t_previous_s, double t_s) const {
  const ArmJoints q_demo_previous = DemoJointsAt(demo_, arm, t_previous_s);
  const ArmJoints q_demo = DemoJointsAt(demo_, arm, t_s);
  const Pose X_RE = dX_RO_ * model(arm).TcpPose(q_demo);
  const ArmJoints pull = (options_.redundancy_pull * (q_demo_previous - q_previous))
                             .cwiseMax(-options_.redundancy_pull_max_rad)
                             .cwiseMin(options_.redundancy_pull_max_rad);
  const double bound_rad = options_.max_joint_step_rad +
                           options_.branch_step_ratio * MaxAbs(q_demo - q_demo_previous);
  return SolveStep(arm, q_previous + (q_demo - q_demo_previous) + pull, q_previous, X_RE,
                   bound_rad);
}

// X_RE on q_previous's branch, a step of at most bound_rad (max over joints) from it:
//  1. the exact IK from q_seed without restarts (a restart lands on whichever branch it finds);
//  2. a damped continuation from q_previous (near the wrist singularity the exact solve can
//     diverge although a nearby solution on the branch exists);
//  3. the exact solver's best configuration when it stopped within the continuation
//     tolerances: at the edge of the workspace, with a joint at its limit, Newton and SQP
//     stall a fraction of a millimetre short of 1e-7 (lift_rack seeds 8 and 10 under a 56 deg
//     yaw: 0.1-0.7 mm, 1-7 mrad), while the continuation, clamped at the same limit, stalls
//     farther off.
Adapter::TrackedStep Adapter::SolveStep(Arm arm, const ArmJoints& q_seed,
                                        const ArmJoints& q_previous, const Pose& X_RE,
                                        double bound_rad) const {
  TrackedStep step;
  step.bound_rad = bound_rad;
  auto within_bound = [&](const kinematics::IkResult& r) {
    return r.ok() && MaxAbs(r.q - q_previous) <= bound_rad;
  };
  kinematics::IkOptions local = options_.ik;
  local.max_restarts = 0;
  step.solution = context_.ik(arm).Solve(X_RE, q_seed, local);
  if (!within_bound(step.solution)) {
    const kinematics::IkResult continued = ContinueOnBranch(arm, q_previous, X_RE);
    if (within_bound(continued)) {
      step.solution = continued;
    } else if (!step.solution.ok()) {
      const kinematics::IkResult exact = step.solution;
      if (exact.status == kinematics::IkStatus::kNoSolution &&
          exact.position_error_m <= options_.continuation_tolerance_m &&
          exact.rotation_error_rad <= options_.continuation_tolerance_rad &&
          MaxAbs(exact.q - q_previous) <= bound_rad) {
        step.solution.status = kinematics::IkStatus::kSuccess;
        step.solution.message.clear();
      } else {
        step.solution.message += "; " + (continued.ok() ? std::string("damped continuation jumps")
                                                        : continued.message);
        step.solution.message += JointsAtLimits(model(arm), exact.q);
      }
    }
  }
  step.within_bound = within_bound(step.solution);
  if (step.solution.ok()) step.step_rad = MaxAbs(step.solution.q - q_previous);
  return step;
}

// Damped least squares from q_start towards X_RE_target, every iteration a small joint step, so
// the result stays on q_start's branch. Near a singularity the damping trades a residual in the
// ill-conditioned direction for bounded joint motion (as the demonstrator did when it recorded
// the path): the result counts as a solution when the residual is within
// options_.continuation_tolerance_m / _rad, which are looser than the exact solver's.
kinematics::IkResult Adapter::ContinueOnBranch(Arm arm, const ArmJoints& q_start,
                                               const Pose& X_RE_target) const {
  constexpr int kIterations = 200;
  constexpr double kRotationWeightM = 0.1;  // m per rad, as the IK's task-space weighting.
  constexpr double kDampingM = 0.005;
  constexpr double kMaxIterationStepRad = 0.05;
  const kinematics::ArmModel& arm_model = model(arm);
  kinematics::IkResult result;
  result.q = q_start;
  Eigen::Matrix3d R_RE;
  Eigen::Vector3d p_RE;
  kinematics::ArmJacobian J;
  double position_error_m = 0.0, rotation_error_rad = 0.0;
  for (int k = 0; k < kIterations; ++k) {
    arm_model.TcpPoseAndJacobian(result.q, &R_RE, &p_RE, &J);
    geometry::Vector6d error;
    error.head<3>() = X_RE_target.translation() - p_RE;
    error.tail<3>() = geometry::LogSO3(Eigen::Matrix3d(X_RE_target.rotation_matrix() *
                                                       R_RE.transpose()));
    position_error_m = error.head<3>().norm();
    rotation_error_rad = error.tail<3>().norm();
    if (position_error_m < options_.ik.position_tolerance_m &&
        rotation_error_rad < options_.ik.rotation_tolerance_rad) {
      break;
    }
    error.tail<3>() *= kRotationWeightM;
    J.bottomRows<3>() *= kRotationWeightM;
    const Eigen::Matrix<double, 6, 6> JJt =
        J * J.transpose() + kDampingM * kDampingM * Eigen::Matrix<double, 6, 6>::Identity();
    ArmJoints dq = J.transpose() * JJt.ldlt().solve(error);
    const double largest = dq.cwiseAbs().maxCoeff();
    if (largest > kMaxIterationStepRad) dq *= kMaxIterationStepRad / largest;
    result.q = arm_model.ClampToLimits(result.q + dq);
  }
  result.position_error_m = position_error_m;
  result.rotation_error_rad = rotation_error_rad;
  result.status = position_error_m <= options_.continuation_tolerance_m &&
                          rotation_error_rad <= options_.continuation_tolerance_rad
                      ? kinematics::IkStatus::kSuccess
                      : kinematics::IkStatus::kNoSolution;
  if (!result.ok()) {
    std::ostringstream os;
    os << "damped continuation stopped " << position_error_m << " m, " << rotation_error_rad
       << " rad from the pose (tolerance " << options_.continuation_tolerance_m << " m, "
       << options_.continuation_tolerance_rad << " rad)";
    result.message = os.str();
  }
  return result;
}

// One step of a straight line, X_RE_from (the TCP at q_previous) to X_RE_to, appended to
// waypoints. A step over the branch bound is divided in 2, 4, ... max_step_subdivision parts
// (each under the same bound) before it is refused: near a singularity a short stretch of the
// line needs fast joint motion, which division spreads over parts; a branch flip keeps its
// whole jump in one part. Last, the exact IK with restarts, accepted only within the bound.
bool Adapter::LineSegment(Arm arm, const ArmJoints& q_previous, const Pose& X_RE_from,
                          const Pose& X_RE_to, std::vector<Eigen::VectorXd>* waypoints,
                          TrackedStep* failed) const {
  const double bound_rad = options_.max_joint_step_rad;
  *failed = SolveStep(arm, q_previous, q_previous, X_RE_to, bound_rad);
  if (failed->within_bound) {
    waypoints->push_back(failed->solution.q);
    return true;
  }
  for (int parts = 2; parts <= options_.max_step_subdivision; parts *= 2) {
    std::vector<Eigen::VectorXd> sub_waypoints;
    ArmJoints q = q_previous;
    bool all_within = true;
    for (int k = 1; k <= parts && all_within; ++k) {
      const Pose X_RE = geometry::Interpolate(X_RE_from, X_RE_to, static_cast<double>(k) / parts);
      const TrackedStep part = SolveStep(arm, q, q, X_RE, bound_rad);
      all_within = part.within_bound;
      q = part.solution.q;
      sub_waypoints.push_back(q);
    }
    if (all_within) {
      waypoints->insert(waypoints->end(), sub_waypoints.begin(), sub_waypoints.end());
      return true;
    }
  }
  const kinematics::IkResult restarted = context_.ik(arm).Solve(X_RE_to, q_previous, options_.ik);
  if (restarted.ok() && MaxAbs(restarted.q - q_previous) <= bound_rad) {
    waypoints->push_back(restarted.q);
    return true;
  }
  return false;
}

// Joint-space replay (Rearrange-Act, Rearrange-Rearrange): the object is back at its demo
// pose, so the demo's joints are the motion, untransformed (paper Section III-A).
bool Adapter::AdaptReplay(const ActSpan& span, const std::vector<double>& times,
                          std::vector<TimedJoints>* waypoints) {
  const Arm arm = span.arm;
  for (double t : times) {
    const ArmJoints q = DemoJointsAt(demo_, arm, t);
    if (!model(arm).WithinLimits(q, kReplayLimitToleranceRad)) {
      std::ostringstream os;
      os << ArmName(arm) << " arm joint replay at demo t = " << t
         << " s: the demo configuration is outside the joint limits";
      return Fail(AdaptStatus::kJointLimit, arm, t, model(arm).TcpPose(q), os.str());
    }
    waypoints->push_back({0.0, t, q});
  }
  return true;
}

// Output seconds per demo second for a block: 1 if every adapted act keeps within
// act_velocity_scale of the joint velocity limits at the demo's timing, else the factor that
// brings the fastest joint step down to it (the same for both arms: relative timing is kept).
double Adapter::ActTimeScale(const ActBlock& block,
                             const std::vector<std::vector<TimedJoints>>& adapted) const {
  double scale = 1.0;
  for (size_t s = 0; s < block.spans.size(); ++s) {
    const ArmJoints v_max = options_.act_velocity_scale * model(block.spans[s].arm).max_velocity();
    const std::vector<TimedJoints>& w = adapted[s];
    for (size_t i = 1; i < w.size(); ++i) {
      const double dt_demo = w[i].demo_t_s - w[i - 1].demo_t_s;
      const double ratio =
          ((w[i].q_rad - w[i - 1].q_rad).cwiseAbs().array() / (v_max.array() * dt_demo)).maxCoeff();
      scale = std::max(scale, ratio);
    }
  }
  return scale;
}

// True if the arm's TCP is already at the span's first adapted pose (the servo arm at the test
// bottleneck): its act then starts from its own joints (AdaptCartesian).
bool Adapter::AtFirstActPose(const ActSpan& span) const {
  const ArmJoints& q_now = timelines_[robot::Index(span.arm)].end_q();
  const Pose X_RE_now = model(span.arm).TcpPose(q_now);
  const Pose X_RE_first =
      dX_RO_ * model(span.arm).TcpPose(DemoJointsAt(demo_, span.arm, span.t_begin_s));
  return geometry::TranslationDistance(X_RE_now, X_RE_first) < options_.at_pose_tolerance_m &&
         geometry::RotationDistance(X_RE_now, X_RE_first) < options_.at_pose_tolerance_rad;
}

// The order a block's spans are adapted in: the span adapted second keeps clear of the first
// (KeepClear), so the one that can change least goes first: a joint replay (the demo's joints,
// as recorded), then an arm already at its first pose (the servo arm keeps its branch), then
// the rest in the block's order.
std::vector<size_t> Adapter::AdaptationOrder(const ActBlock& block) const {
  std::vector<size_t> order(block.spans.size());
  std::vector<int> rank(block.spans.size());
  for (size_t s = 0; s < block.spans.size(); ++s) {
    order[s] = s;
    rank[s] = block.spans[s].replay ? 0 : AtFirstActPose(block.spans[s]) ? 1 : 2;
  }
  std::stable_sort(order.begin(), order.end(),
                   [&](size_t a, size_t b) { return rank[a] < rank[b]; });
  return order;
}

// Padded distance between the two arms, `arm` at q and the other at q_other.
double Adapter::ArmsDistance(Arm arm, const ArmJoints& q, const ArmJoints& q_other) const {
  const planning::CollisionModel& collision = context_.collision_model();
  return arm == Arm::kLeft ? collision.ArmsDistance(q, q_other)
                           : collision.ArmsDistance(q_other, q);
}

// An act waypoint q (its TCP at X_RE) moved along the arm's self-motion until the arm is
// arm_clearance_m from the other arm at q_other: steps along the distance's gradient projected
// onto the null space of the TCP Jacobian, each followed by the exact IK from there (which
// removes the step's first-order drift off X_RE), while the distance grows and the waypoint
// stays within bound_rad (max over joints) of q_previous. Where the self-motion cannot reach
// the clearance (a joint limit, the bound), the best waypoint found is kept; CheckArmsApart
// then decides whether the arms still meet.
ArmJoints Adapter::KeepClear(Arm arm, const ArmJoints& q, const ArmJoints& q_other,
                             const Pose& X_RE, const ArmJoints& q_previous,
                             double bound_rad) const {
  const double clearance_m = options_.arm_clearance_m;
  if (clearance_m <= 0.0) return q;
  double distance_m = ArmsDistance(arm, q, q_other);
  if (distance_m >= clearance_m) return q;
  // Forward differences: distances change smoothly at this scale (capsules and boxes), and
  // 1e-4 rad moves a link point by at most ~0.05 mm.
  constexpr double kGradientStepRad = 1e-4;
  constexpr int kIterations = 6;
  // Per iteration, max over joints: small against the branch-jump bound (0.1 rad + the demo's
  // step), so a few iterations fit within one waypoint's bound.
  constexpr double kMaxStepRad = 0.05;
  constexpr double kDampingM = 0.005;
  constexpr double kRotationWeightM = 0.1;  // m per rad, as the IK's task-space weighting.
  const kinematics::ArmModel& arm_model = model(arm);
  kinematics::IkOptions local = options_.ik;
  local.max_restarts = 0;
  ArmJoints best = q;
  for (int k = 0; k < kIterations && distance_m < clearance_m; ++k) {
    ArmJoints gradient;
    for (int j = 0; j < robot::kArmDof; ++j) {
      ArmJoints q_j = best;
      q_j[j] += kGradientStepRad;
      gradient[j] = (ArmsDistance(arm, q_j, q_other) - distance_m) / kGradientStepRad;
    }
    kinematics::ArmJacobian J = arm_model.Jacobian(best);
    J.bottomRows<3>() *= kRotationWeightM;
    const Eigen::Matrix<double, 6, 6> JJt =
        J * J.transpose() + kDampingM * kDampingM * Eigen::Matrix<double, 6, 6>::Identity();
    const ArmJoints self_motion = gradient - J.transpose() * JJt.ldlt().solve(J * gradient);
    const double rate = gradient.dot(self_motion);  // d(distance)/d(step) along self_motion.
    if (!(rate > 1e-9)) break;
    ArmJoints step = ((clearance_m - distance_m) / rate) * self_motion;
    const double largest = MaxAbs(step);
    if (largest > kMaxStepRad) step *= kMaxStepRad / largest;
    const kinematics::IkResult solved =
        context_.ik(arm).Solve(X_RE, arm_model.ClampToLimits(best + step), local);
    if (!solved.ok() || MaxAbs(solved.q - q_previous) > bound_rad) break;
    const double solved_distance_m = ArmsDistance(arm, solved.q, q_other);
    if (solved_distance_m <= distance_m) break;
    best = solved.q;
    distance_m = solved_distance_m;
  }
  return best;
}

// The block's acts on their one clock (the time scale is the same for both arms, so demo time
// orders them), checked for contact between the arms at planner.check_resolution_rad of joint
// motion; an arm without an act in the block holds where it is.
bool Adapter::CheckArmsApart(const ActBlock& block,
                             const std::vector<std::vector<TimedJoints>>& adapted) {
  std::array<OtherArmPath, robot::kNumArms> path = {OtherArmPath(timelines_[0].end_q()),
                                                    OtherArmPath(timelines_[1].end_q())};
  std::vector<double> times = {block.t_begin_s, block.t_end_s};
  for (size_t s = 0; s < block.spans.size(); ++s) {
    path[robot::Index(block.spans[s].arm)] = OtherArmPath(&adapted[s]);
    for (const TimedJoints& w : adapted[s]) times.push_back(w.demo_t_s);
  }
  std::sort(times.begin(), times.end());
  times.erase(std::unique(times.begin(), times.end(),
                          [](double a, double b) { return b - a < kSameTimeS; }),
              times.end());
  const double resolution_rad = options_.planner.check_resolution_rad;
  ArmJoints q_left = path[0].At(times.front()), q_right = path[1].At(times.front());
  for (size_t i = 0; i < times.size(); ++i) {
    const ArmJoints q_left_to = path[0].At(times[i]), q_right_to = path[1].At(times[i]);
    const double largest = std::max(MaxAbs(q_left_to - q_left), MaxAbs(q_right_to - q_right));
    const int parts = std::max(1, static_cast<int>(std::ceil(largest / resolution_rad)));
    const double t_from = i == 0 ? times[0] : times[i - 1];
    for (int k = 1; k <= parts; ++k) {
      const double alpha = static_cast<double>(k) / parts;
      const ArmJoints ql = q_left + alpha * (q_left_to - q_left);
      const ArmJoints qr = q_right + alpha * (q_right_to - q_right);
      planning::CollisionPair pair;
      double clearance_m = 0.0;
      if (!ArmsTouch(ql, qr, &pair, &clearance_m)) continue;
      const double t = t_from + alpha * (times[i] - t_from);
      // Reported for the arm that adapted last (it tried to keep clear), or the one acting.
      const Arm arm = block.spans[AdaptationOrder(block).back()].arm;
      std::ostringstream os;
      os << "the arms would collide in the acts of demo [" << block.t_begin_s << ", "
         << block.t_end_s << "] s at demo t = " << t << " s: " << pair.a << " and " << pair.b << " "
         << Clearance(clearance_m);
      if (options_.arm_clearance_m > 0.0) {
        os << " (the " << ArmName(arm) << " arm's self-motion kept " << options_.arm_clearance_m
           << " m clear where it could)";
      } else {
        os << " (no avoidance: arm_clearance_m is 0)";
      }
      return Fail(AdaptStatus::kArmCollision, arm, t,
                  model(arm).TcpPose(arm == Arm::kLeft ? ql : qr), os.str());
    }
    q_left = q_left_to;
    q_right = q_right_to;
  }
  return true;
}

// True if a left-arm and a right-arm link come within kArmsTouchM of each other (the padded
// shapes' distance plus both paddings: exact for the capsules, about it for the boxes). The
// padded shapes' overlap test goes first: it is cheaper, and without it nothing touches.
bool Adapter::ArmsTouch(const ArmJoints& q_left, const ArmJoints& q_right,
                        planning::CollisionPair* pair, double* clearance_m) const {
  const planning::CollisionModel& collision = context_.collision_model();
  if (!collision.ArmsCollide(q_left, q_right)) return false;
  *clearance_m = collision.ArmsDistance(q_left, q_right, pair) + 2.0 * collision.padding_m();
  return *clearance_m < kArmsTouchM;
}

// Both arms act in the block and the arms still meet (CheckArmsApart failed): the arm adapted
// first (the servo arm, say) is adapted again keeping clear of the other's path, so that both
// elbows give way, and the block is checked again. The first check's failure is the one
// reported, with a note, if that does not separate them.
bool Adapter::ClearOfEachOther(const ActBlock& block, const std::vector<size_t>& order,
                               std::vector<std::vector<TimedJoints>>* adapted) {
  if (order.size() < 2 || options_.arm_clearance_m <= 0.0) return false;
  const size_t first = order.front();
  const ActSpan& span = block.spans[first];
  if (span.replay) return false;  // The demo's joints, as recorded: nothing to give.
  const Failure collision = SavedFailure();
  const OtherArmPath other(&(*adapted)[order.back()]);
  std::vector<TimedJoints> again;
  if (AdaptSpan(span, &other, &again)) {
    std::vector<TimedJoints> before = std::exchange((*adapted)[first], std::move(again));
    if (CheckArmsApart(block, *adapted)) {
      ClearFailure();
      return true;
    }
    (*adapted)[first] = std::move(before);
  }
  return Fail(
      collision.status, collision.arm, collision.demo_t_s, collision.X_RE,
      collision.message + "; the same with the " + ArmName(span.arm) + " arm also keeping clear");
}

bool Adapter::RunBlock(const ActBlock& block) {
  Sync();
  // 1. Adapt every span in demo time (IK or replay), from where each arm is now; a span adapted
  //    after the other arm's, or while the other arm holds still, keeps clear of it.
  std::vector<std::vector<TimedJoints>> adapted(block.spans.size());
  const std::vector<size_t> order = AdaptationOrder(block);
  for (size_t s : order) {
    const Arm other_arm = robot::Other(block.spans[s].arm);
    const auto other_span = std::find_if(block.spans.begin(), block.spans.end(),
                                         [&](const ActSpan& o) { return o.arm == other_arm; });
    std::optional<OtherArmPath> other;
    if (other_span == block.spans.end()) {
      other.emplace(timeline(other_arm).end_q());
    } else if (const auto& o = adapted[other_span - block.spans.begin()]; !o.empty()) {
      other.emplace(&o);
    }
    if (!AdaptSpan(block.spans[s], other ? &*other : nullptr, &adapted[s])) return false;
  }
  if (options_.check_arm_collisions && !CheckArmsApart(block, adapted) &&
      !ClearOfEachOther(block, order, &adapted)) {
    return false;
  }
  // 2. Approaches, one arm at a time (the planner holds the other still): each arm moves to
  //    its first adapted configuration while the other waits.
  for (size_t s = 0; s < block.spans.size(); ++s) {
    const ActSpan& span = block.spans[s];
    ArmTimeline& line = timeline(span.arm);
    const ArmJoints& q_first = adapted[s].front().q_rad;
    if (MaxAbs(q_first - line.end_q()) <= kNoMotionRad) continue;
    Sync();
    const double t_begin = line.end_time_s();
    std::ostringstream what;
    what << "approach to the " << (span.replay ? "replayed" : "adapted")
         << " act at demo t = " << span.t_begin_s << " s";
    if (!MovePlannedToJoints(span.arm, q_first, span.t_begin_s, what.str())) return false;
    AddPhase({span.arm, PrimitiveKind::kAct, span.primitives.front(), PhaseKind::kPlanned, t_begin,
              line.end_time_s(), span.t_begin_s, span.t_begin_s, 1.0, what.str()});
  }
  // 3. Barrier, then every span on one clock: t = t0 + scale (t_demo - block start).
  Sync();
  const double t0 = timelines_[0].end_time_s();
  const double scale = ActTimeScale(block, adapted);
  for (size_t s = 0; s < block.spans.size(); ++s) {
    const ActSpan& span = block.spans[s];
    std::vector<TimedJoints>& w = adapted[s];
    std::vector<double> t_out;
    std::vector<ArmJoints> q_out;
    for (TimedJoints& waypoint : w) {
      waypoint.t_s = t0 + scale * (waypoint.demo_t_s - block.t_begin_s);
      t_out.push_back(waypoint.t_s);
      q_out.push_back(waypoint.q_rad);
    }
    ArmTimeline& line = timeline(span.arm);
    line.AppendWaypoints(t_out, q_out);
    ReplayGripper(span, t0, block.t_begin_s, scale);
    std::ostringstream what;
    what << (span.replay ? "joint-space replay" : "Cartesian act (dX_RO X_RE, IK)") << " of demo ["
         << span.t_begin_s << ", " << span.t_end_s << "] s";
    if (scale > 1.0) what << ", slowed down " << scale << "x for the velocity limits";
    AddPhase({span.arm, PrimitiveKind::kAct, span.primitives.front(),
              span.replay ? PhaseKind::kJointReplay : PhaseKind::kCartesianAct, t_out.front(),
              t_out.back(), span.t_begin_s, span.t_end_s, scale, what.str()});
    auto& all = result_.act_waypoints[robot::Index(span.arm)];
    all.insert(all.end(), w.begin(), w.end());
  }
  Sync();
  return true;
}

// The demo's gripper commands inside the span, at their (mapped) demo times.
void Adapter::ReplayGripper(const ActSpan& span, double t0_s, double block_begin_s, double scale) {
  const int a = robot::Index(span.arm);
  ArmTimeline& line = timeline(span.arm);
  const auto map = [&](double t_demo) { return t0_s + scale * (t_demo - block_begin_s); };
  size_t k = SampleAtOrBefore(demo_, span.t_begin_s);
  line.CommandGripper(map(span.t_begin_s), demo_.gripper_opening_m[a][k],
                      demo_.gripper_force_n[a][k]);
  for (++k; k < demo_.size() && demo_.t_s[k] <= span.t_end_s + kSameTimeS; ++k) {
    line.CommandGripper(map(demo_.t_s[k]), demo_.gripper_opening_m[a][k],
                        demo_.gripper_force_n[a][k]);
  }
}

void Adapter::Finish() {
  Sync();
  const double duration = timelines_[0].end_time_s();
  for (int& hold : open_hold_) {
    if (hold >= 0) result_.phases[hold].t_end_s = duration;
    hold = -1;
  }
  // 0, T, 2T, ... and the end exactly (a last gap below 1 ns is merged into it).
  std::vector<double> times;
  const double period = options_.sample_period_s;
  for (long k = 0;; ++k) {
    const double t = static_cast<double>(k) * period;
    if (t >= duration - kSameTimeS) break;
    times.push_back(t);
  }
  if (times.empty() || duration > times.back()) times.push_back(duration);
  JointTrajectory& out = result_.trajectory;
  out.t_s = times;
  for (Arm arm : kArms) {
    const int a = robot::Index(arm);
    const ArmTimeline& line = timelines_[a];
    for (double t : times) {
      out.q_rad[a].push_back(line.Position(t));
      out.gripper_opening_m[a].push_back(line.GripperOpening(t));
      out.gripper_force_n[a].push_back(line.GripperForce(t));
    }
  }
}

}  // namespace

// ---------------------------------------------------------------------------------------------

AdaptContext::AdaptContext(const robot::RobotDescription& description,
                           const planning::CollisionModelOptions& collision_options)
    : collision_(std::make_unique<planning::CollisionModel>(description, collision_options)),
      planner_(std::make_unique<planning::MotionPlanner>(collision_.get())) {
  for (Arm arm : kArms) ik_.emplace_back(collision_->arm_model(arm));
}

const kinematics::ArmModel& AdaptContext::arm_model(Arm arm) const {
  return collision_->arm_model(arm);
}

const kinematics::IkSolver& AdaptContext::ik(Arm arm) const { return ik_[robot::Index(arm)]; }

kinematics::IkOptions DefaultTrackingIkOptions() {
  kinematics::IkOptions ik;
  ik.position_tolerance_m = 1e-7;
  ik.rotation_tolerance_rad = 1e-7;
  ik.max_restarts = 5;
  return ik;
}

void AdaptOptions::Validate() const {
  auto require = [](bool ok, const std::string& what) {
    if (!ok) throw std::invalid_argument("coordination::AdaptOptions: " + what);
  };
  require(std::isfinite(sample_period_s) && sample_period_s > 0.0 && sample_period_s <= 1.0,
          "sample_period_s must be within (0, 1] s");
  require(continuation_tolerance_m > 0.0 && continuation_tolerance_m < 0.01,
          "continuation_tolerance_m must be within (0, 0.01) m");
  require(continuation_tolerance_rad > 0.0 && continuation_tolerance_rad < 0.1,
          "continuation_tolerance_rad must be within (0, 0.1) rad");
  require(std::isfinite(branch_step_ratio) && branch_step_ratio >= 1.0,
          "branch_step_ratio must be finite and >= 1 (an adapted step may match the demo's)");
  require(std::isfinite(max_joint_step_rad) && max_joint_step_rad > 0.0,
          "max_joint_step_rad must be finite and > 0 rad");
  require(std::isfinite(redundancy_pull) && redundancy_pull >= 0.0 && redundancy_pull <= 1.0,
          "redundancy_pull must be within [0, 1]");
  require(std::isfinite(redundancy_pull_max_rad) && redundancy_pull_max_rad >= 0.0 &&
              redundancy_pull_max_rad <= max_joint_step_rad,
          "redundancy_pull_max_rad must be within [0, max_joint_step_rad]");
  require(max_step_subdivision >= 1 && max_step_subdivision <= 64,
          "max_step_subdivision must be within [1, 64]");
  require(max_unreachable_approach_s >= 0.0 && std::isfinite(max_unreachable_approach_s),
          "max_unreachable_approach_s must be >= 0");
  require(first_waypoint_branches >= 0 && first_waypoint_branches <= 1000,
          "first_waypoint_branches must be within [0, 1000]");
  require(std::isfinite(linear_step_m) && linear_step_m > 0.0,
          "linear_step_m must be finite and > 0 m");
  require(std::isfinite(linear_step_rad) && linear_step_rad > 0.0,
          "linear_step_rad must be finite and > 0 rad");
  require(
      std::isfinite(act_velocity_scale) && act_velocity_scale > 0.0 && act_velocity_scale <= 1.0,
      "act_velocity_scale must be within (0, 1]");
  require(std::isfinite(at_pose_tolerance_m) && at_pose_tolerance_m >= 0.0,
          "at_pose_tolerance_m must be finite and >= 0 m");
  require(std::isfinite(at_pose_tolerance_rad) && at_pose_tolerance_rad >= 0.0,
          "at_pose_tolerance_rad must be finite and >= 0 rad");
  require(std::isfinite(arm_clearance_m) && arm_clearance_m >= 0.0 && arm_clearance_m <= 0.2,
          "arm_clearance_m must be within [0, 0.2] m");
  try {
    ik.Validate();
    planner.Validate();
  } catch (const std::invalid_argument& e) {
    require(false, std::string("ik / planner: ") + e.what());
  }
}

const char* ToString(AdaptStatus status) {
  switch (status) {
    case AdaptStatus::kSuccess:
      return "success";
    case AdaptStatus::kInvalidInput:
      return "invalid_input";
    case AdaptStatus::kIkFailed:
      return "ik_failed";
    case AdaptStatus::kBranchJump:
      return "branch_jump";
    case AdaptStatus::kPlanningFailed:
      return "planning_failed";
    case AdaptStatus::kJointLimit:
      return "joint_limit";
    case AdaptStatus::kTimeParametrizationFailed:
      return "time_parametrization_failed";
    case AdaptStatus::kArmCollision:
      return "arm_collision";
  }
  return "?";
}

const char* ToString(PhaseKind kind) {
  switch (kind) {
    case PhaseKind::kPlanned:
      return "planned";
    case PhaseKind::kLinear:
      return "linear";
    case PhaseKind::kCartesianAct:
      return "cartesian_act";
    case PhaseKind::kJointReplay:
      return "joint_replay";
    case PhaseKind::kGripper:
      return "gripper";
    case PhaseKind::kHold:
      return "hold";
  }
  return "?";
}

Pose KeyPoseTarget(const KeyPose& key, const Pose& dX_RO) {
  return key.frame == KeyPoseFrame::kObject ? dX_RO * key.X_RE : key.X_RE;
}

AdaptResult Adapt(const TaskPlan& plan, const JointTrajectory& demo, const Pose& dX_RO,
                  const robot::JointState& current, const AdaptContext& context,
                  const AdaptOptions& options) {
  try {
    return Adapter(plan, demo, dX_RO, current, context, options).Run();
  } catch (const std::invalid_argument& e) {
    // Inputs are validated up front; this keeps the "never throws" promise should a model
    // still refuse a value (e.g. a non-finite joint produced from a degenerate demo).
    AdaptResult result;
    result.status = AdaptStatus::kInvalidInput;
    result.message = e.what();
    return result;
  }
}

}  // namespace odil::coordination
