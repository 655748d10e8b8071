// Acts (docs/coordination.md "Act in Cartesian space"): the demo's EE path moved by dX_RO
// (Eq. 1) and tracked by IK on the arm's branch, or the demo's joints replayed after a
// rearrange; a block of overlapping acts runs on one clock.
#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>
#include <optional>
#include <random>
#include <sstream>

#include "adapter.h"
#include "odil/geometry/so3.h"

namespace odil::coordination::internal {
namespace {

// Replayed demo joints are recorded within the limits; this only absorbs file round-off.
constexpr double kReplayLimitToleranceRad = 1e-9;
// An approach shorter than this (max over joints) is no motion at all.
constexpr double kNoMotionRad = 1e-12;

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

}  // namespace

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
      os << ArmName(arm) << " arm act at demo t = " << times.front() << " s, X_RE' = dX_RO X_RE at "
         << Describe(X_RE_first) << ": IK " << kinematics::ToString(solution.status) << ": "
         << solution.message;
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
std::vector<double> Adapter::ReachableFrom(Arm arm, const std::vector<double>& times,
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
Adapter::TrackedStep Adapter::TrackStep(Arm arm, const ArmJoints& q_previous, double t_previous_s,
                                        double t_s) const {
  const ArmJoints q_demo_previous = DemoJointsAt(demo_, arm, t_previous_s);
  const ArmJoints q_demo = DemoJointsAt(demo_, arm, t_s);
  const Pose X_RE = dX_RO_ * model(arm).TcpPose(q_demo);
  const ArmJoints pull = (options_.redundancy_pull * (q_demo_previous - q_previous))
                             .cwiseMax(-options_.redundancy_pull_max_rad)
                             .cwiseMin(options_.redundancy_pull_max_rad);
  const double bound_rad =
      options_.max_joint_step_rad + options_.branch_step_ratio * MaxAbs(q_demo - q_demo_previous);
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
        step.solution.message +=
            "; " + (continued.ok() ? std::string("damped continuation jumps") : continued.message);
        step.solution.message += JointsAtLimits(model(arm), exact.q);
      }
    }
  }
  step.within_bound = within_bound(step.solution);
  if (step.solution.ok()) step.step_rad = MaxAbs(step.solution.q - q_previous);
  return step;
}

DampedJacobian::DampedJacobian(kinematics::ArmJacobian J) : J_weighted_(std::move(J)) {
  J_weighted_.bottomRows<3>() *= kRotationWeightM;
  JJt_.compute(J_weighted_ * J_weighted_.transpose() +
               kDampingM * kDampingM * Eigen::Matrix<double, 6, 6>::Identity());
}

ArmJoints DampedJacobian::Solve(geometry::Vector6d error) const {
  error.tail<3>() *= kRotationWeightM;
  return J_weighted_.transpose() * JJt_.solve(error);
}

ArmJoints DampedJacobian::NullSpace(const ArmJoints& v) const {
  return v - J_weighted_.transpose() * JJt_.solve(J_weighted_ * v);
}

ArmJoints DampedJacobian::Limited(ArmJoints step) {
  const double largest = MaxAbs(step);
  if (largest > kMaxStepRad) step *= kMaxStepRad / largest;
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
    error.tail<3>() =
        geometry::LogSO3(Eigen::Matrix3d(X_RE_target.rotation_matrix() * R_RE.transpose()));
    position_error_m = error.head<3>().norm();
    rotation_error_rad = error.tail<3>().norm();
    if (position_error_m < options_.ik.position_tolerance_m &&
        rotation_error_rad < options_.ik.rotation_tolerance_rad) {
      break;
    }
    const ArmJoints dq = DampedJacobian::Limited(DampedJacobian(J).Solve(error));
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
  if (options_.check_arm_collisions && !CheckArmsApart(block, order, adapted) &&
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

}  // namespace odil::coordination::internal
