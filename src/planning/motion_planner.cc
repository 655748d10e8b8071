#include "odil/planning/motion_planner.h"

#include <ompl/base/goals/GoalState.h>
#include <ompl/base/spaces/RealVectorStateSpace.h>
#include <ompl/datastructures/NearestNeighborsLinear.h>
#include <ompl/geometric/SimpleSetup.h>
#include <ompl/geometric/planners/rrt/RRTConnect.h>
#include <ompl/util/Console.h>
#include <ompl/util/RandomNumbers.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <random>
#include <stdexcept>

namespace odil::planning {

using robot::Arm;
using robot::ArmJoints;
using robot::kArmDof;
namespace ob = ompl::base;
namespace og = ompl::geometric;

const char* ToString(PlanStatus status) {
  switch (status) {
    case PlanStatus::kSuccess:
      return "success";
    case PlanStatus::kInvalidStart:
      return "invalid start";
    case PlanStatus::kInvalidGoal:
      return "invalid goal";
    case PlanStatus::kNoIkSolution:
      return "no collision-free IK solution";
    case PlanStatus::kBudgetExhausted:
      return "budget exhausted";
    case PlanStatus::kTimeParametrizationFailed:
      return "time parametrisation failed";
    case PlanStatus::kInvalidInput:
      return "invalid input";
  }
  return "?";
}

void PlannerOptions::Validate() const {
  auto require = [](bool ok, const char* what) {
    if (!ok) throw std::invalid_argument(std::string("planner options: ") + what);
  };
  require(max_iterations >= 1 && max_iterations <= 1000000,
          "max_iterations must be within 1..1000000");
  require(check_resolution_rad > 0.0 && check_resolution_rad <= 0.1,
          "check_resolution_rad must be within (0, 0.1] rad");
  require(ik_attempts >= 1 && ik_attempts <= 100, "ik_attempts must be within 1..100");
  require(velocity_scale > 0.0 && velocity_scale <= 1.0, "velocity_scale must be within (0, 1]");
  require(acceleration_scale > 0.0 && acceleration_scale <= 1.0,
          "acceleration_scale must be within (0, 1]");
  ik.Validate();
  totg.Validate();
}

MotionPlanner::MotionPlanner(const CollisionModel* model) : model_(model) {
  if (model == nullptr) throw std::invalid_argument("MotionPlanner: null collision model");
}

bool MotionPlanner::Valid(Arm arm, const ArmJoints& q, const ArmJoints& q_other,
                          CollisionPair* pair) const {
  if (!model_->arm_model(arm).WithinLimits(q, 1e-9)) {
    if (pair) *pair = {std::string(robot::ToString(arm)) + " joint limits", ""};
    return false;
  }
  // The other arm stands still: only contacts of the moving arm can change (InCollisionFor).
  return arm == Arm::kLeft ? !model_->InCollisionFor(arm, q, q_other, pair)
                           : !model_->InCollisionFor(arm, q_other, q, pair);
}

bool MotionPlanner::SegmentValid(Arm arm, const ArmJoints& a, const ArmJoints& b,
                                 const ArmJoints& q_other, double resolution_rad) const {
  const int steps =
      std::max(1, static_cast<int>(std::ceil((b - a).cwiseAbs().maxCoeff() / resolution_rad)));
  for (int k = 0; k <= steps; ++k) {
    if (!Valid(arm, a + (b - a) * (static_cast<double>(k) / steps), q_other)) return false;
  }
  return true;
}

namespace {

ArmJoints FromState(const ob::State* state) {
  const auto* s = state->as<ob::RealVectorStateSpace::StateType>();
  ArmJoints q;
  for (int i = 0; i < kArmDof; ++i) q[i] = s->values[i];
  return q;
}

void ToState(const ArmJoints& q, ob::State* state) {
  auto* s = state->as<ob::RealVectorStateSpace::StateType>();
  for (int i = 0; i < kArmDof; ++i) s->values[i] = q[i];
}

double Seconds(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

// OMPL's random engines draw their seeds from one process-wide sequence (ompl::RNG::setSeed
// takes effect only before the first engine exists), so a plan would depend on how many
// engines the process made before it. The planner's sampler and RRTConnect's own engine get
// the plan's seed instead; the nearest-neighbour structure is the exact, RNG-free linear one
// (OMPL's default GNAT picks random pivots), and the path is shortcut by our own deterministic
// pass rather than OMPL's randomised simplifier.
class SeededSampler : public ob::RealVectorStateSampler {
 public:
  SeededSampler(const ob::StateSpace* space, std::uint_fast32_t seed)
      : ob::RealVectorStateSampler(space) {
    rng_.setLocalSeed(seed);
  }
};

class SeededRrtConnect : public og::RRTConnect {
 public:
  SeededRrtConnect(const ob::SpaceInformationPtr& si, std::uint_fast32_t seed)
      : og::RRTConnect(si) {
    rng_.setLocalSeed(seed);
  }
};

// Greedy shortcutting: from each kept waypoint, jump to the furthest later one whose straight
// segment is valid (the first pass of "shortcut to the furthest visible vertex"; no sampling).
std::vector<ArmJoints> Shortcut(
    const std::vector<ArmJoints>& path,
    const std::function<bool(const ArmJoints&, const ArmJoints&)>& segment_valid) {
  if (path.size() <= 2) return path;
  std::vector<ArmJoints> out = {path.front()};
  std::size_t i = 0;
  while (i + 1 < path.size()) {
    std::size_t j = path.size() - 1;
    while (j > i + 1 && !segment_valid(path[i], path[j])) --j;
    out.push_back(path[j]);
    i = j;
  }
  return out;
}

}  // namespace

PlanResult MotionPlanner::PlanToConfiguration(Arm arm, const ArmJoints& q_start,
                                              const ArmJoints& q_goal, const ArmJoints& q_other,
                                              const PlannerOptions& options) const {
  const auto t0 = std::chrono::steady_clock::now();
  PlanResult result;
  try {
    options.Validate();
  } catch (const std::invalid_argument& e) {
    result.message = e.what();
    return result;
  }
  if (!q_start.allFinite() || !q_goal.allFinite() || !q_other.allFinite()) {
    result.message = "non-finite joint vector";
    return result;
  }
  if (!Valid(arm, q_start, q_other, &result.collision)) {
    result.status = PlanStatus::kInvalidStart;
    result.message = "start is invalid: " + result.collision.a + " / " + result.collision.b;
    return result;
  }
  if (!Valid(arm, q_goal, q_other, &result.collision)) {
    result.status = PlanStatus::kInvalidGoal;
    result.message = "goal is invalid: " + result.collision.a + " / " + result.collision.b;
    return result;
  }
  const kinematics::ArmModel& model = model_->arm_model(arm);
  if (SegmentValid(arm, q_start, q_goal, q_other, options.check_resolution_rad)) {
    result.waypoints = {q_start, q_goal};  // The straight line is free: no sampling needed.
  } else {
    ompl::msg::setLogLevel(ompl::msg::LOG_WARN);
    // A 32-bit seed from the 64-bit one (both halves count); 0 is avoided, OMPL reserves it.
    const auto seed32 =
        static_cast<std::uint_fast32_t>(((options.seed ^ (options.seed >> 32)) & 0xffffffffu) | 1u);
    auto space = std::make_shared<ob::RealVectorStateSpace>(kArmDof);
    ob::RealVectorBounds bounds(kArmDof);
    for (int i = 0; i < kArmDof; ++i) {
      bounds.setLow(i, model.lower_limits()[i]);
      bounds.setHigh(i, model.upper_limits()[i]);
    }
    space->setBounds(bounds);
    space->setStateSamplerAllocator([seed32](const ob::StateSpace* s) -> ob::StateSamplerPtr {
      return std::make_shared<SeededSampler>(s, seed32);
    });
    og::SimpleSetup setup(space);
    setup.setStateValidityChecker(
        [this, arm, q_other](const ob::State* s) { return Valid(arm, FromState(s), q_other); });
    // OMPL's resolution is a fraction of the space's extent.
    setup.getSpaceInformation()->setStateValidityCheckingResolution(options.check_resolution_rad /
                                                                    space->getMaximumExtent());
    ob::ScopedState<> start(space), goal(space);
    ToState(q_start, start.get());
    ToState(q_goal, goal.get());
    setup.setStartAndGoalStates(start, goal);
    auto planner = std::make_shared<SeededRrtConnect>(setup.getSpaceInformation(), seed32);
    planner->setNearestNeighbors<ompl::NearestNeighborsLinear>();
    setup.setPlanner(planner);
    // The budget counts the planner's loop iterations (one evaluation of the termination
    // condition each), never time: the plan is the same on any machine under any load.
    int iterations = 0;
    const ob::PlannerTerminationCondition budget(
        [&iterations, &options] { return ++iterations > options.max_iterations; });
    const ob::PlannerStatus status = setup.solve(budget);
    result.iterations = iterations;
    if (status != ob::PlannerStatus::EXACT_SOLUTION) {
      result.status = PlanStatus::kBudgetExhausted;
      result.message = "budget exhausted: no exact path within " +
                       std::to_string(options.max_iterations) +
                       " RRTConnect iterations (OMPL: " + status.asString() + ")";
      result.planning_time_s = Seconds(t0);
      return result;
    }
    const og::PathGeometric& path = setup.getSolutionPath();
    std::vector<ArmJoints> raw;
    for (std::size_t i = 0; i < path.getStateCount(); ++i)
      raw.push_back(FromState(path.getState(i)));
    raw.front() = q_start;  // Exact endpoints.
    raw.back() = q_goal;
    result.waypoints = Shortcut(raw, [&](const ArmJoints& a, const ArmJoints& b) {
      return SegmentValid(arm, a, b, q_other, options.check_resolution_rad);
    });
  }
  std::vector<Eigen::VectorXd> waypoints(result.waypoints.begin(), result.waypoints.end());
  TotgOptions totg = options.totg;
  TotgResult timed =
      ComputeTimeOptimalTrajectory(waypoints, options.velocity_scale * model.max_velocity(),
                                   options.acceleration_scale * model.max_acceleration(), totg);
  if (!timed.ok()) {
    result.status = PlanStatus::kTimeParametrizationFailed;
    result.message = timed.message;
    result.planning_time_s = Seconds(t0);
    return result;
  }
  result.trajectory = std::move(timed.trajectory);
  result.status = PlanStatus::kSuccess;
  result.planning_time_s = Seconds(t0);
  return result;
}

PlanResult MotionPlanner::PlanToPose(
    Arm arm, const ArmJoints& q_start, const geometry::Pose& X_RE_goal, const ArmJoints& q_other,
    const PlannerOptions& options,
    const std::function<bool(const ArmJoints&)>& goal_filter) const {
  PlanResult result;
  if (!X_RE_goal.translation().allFinite() || !X_RE_goal.rotation().coeffs().allFinite()) {
    result.message = "non-finite goal pose";
    return result;
  }
  const kinematics::IkSolver ik(model_->arm_model(arm));
  std::vector<ArmJoints> goals;
  kinematics::IkOptions ik_options = options.ik;
  std::string last_reason;
  int filtered = 0;  // Collision-free goals the caller's filter refused.
  for (int attempt = 0; attempt < options.ik_attempts; ++attempt) {
    ik_options.seed = options.seed * 1000 + attempt;
    // The first attempt starts at the current configuration (the nearest branch); later ones
    // from random configurations, for alternatives when that goal collides.
    ArmJoints seed = q_start;
    if (attempt > 0) {
      std::mt19937_64 rng(ik_options.seed);
      const kinematics::ArmModel& m = model_->arm_model(arm);
      for (int i = 0; i < kArmDof; ++i) {
        seed[i] =
            std::uniform_real_distribution<double>(m.lower_limits()[i], m.upper_limits()[i])(rng);
      }
    }
    const kinematics::IkResult sol = ik.Solve(X_RE_goal, seed, ik_options);
    if (!sol.ok()) {
      last_reason = sol.message;
      continue;
    }
    CollisionPair pair;
    if (!Valid(arm, sol.q, q_other, &pair)) {
      last_reason = "IK solution collides: " + pair.a + " / " + pair.b;
      continue;
    }
    if (goal_filter) {
      const bool seen = std::any_of(goals.begin(), goals.end(), [&](const ArmJoints& q) {
        return (q - sol.q).cwiseAbs().maxCoeff() < 1e-3;
      });
      if (seen) continue;
      if (!goal_filter(sol.q)) {
        ++filtered;
        continue;
      }
    }
    goals.push_back(sol.q);
  }
  if (goals.empty()) {
    result.status = PlanStatus::kNoIkSolution;
    result.message = last_reason.empty() ? "no IK solution" : last_reason;
    if (filtered > 0) {
      result.message = std::to_string(filtered) +
                       " collision-free IK goal(s), none accepted by the caller's filter" +
                       (last_reason.empty() ? "" : "; other attempts: " + last_reason);
    }
    return result;
  }
  std::sort(goals.begin(), goals.end(), [&](const ArmJoints& a, const ArmJoints& b) {
    return (a - q_start).norm() < (b - q_start).norm();
  });
  for (const ArmJoints& goal : goals) {
    result = PlanToConfiguration(arm, q_start, goal, q_other, options);
    if (result.ok() || result.status == PlanStatus::kInvalidStart) return result;
  }
  return result;
}

}  // namespace odil::planning
