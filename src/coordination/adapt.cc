#include "odil/coordination/adapt.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>
#include <stdexcept>
#include <utility>

#include "adapter.h"
#include "odil/geometry/so3.h"

namespace odil::coordination::internal {
namespace {

// The current state may sit this far outside a joint limit (encoder round-off, a controller
// that stops on the limit) before it counts as out of limits.
constexpr double kCurrentLimitToleranceRad = 1e-6;

}  // namespace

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

}  // namespace odil::coordination::internal

namespace odil::coordination {

using geometry::Pose;
using internal::kArms;
using robot::Arm;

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
    return internal::Adapter(plan, demo, dX_RO, current, context, options).Run();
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
