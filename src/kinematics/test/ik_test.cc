#include "odil/kinematics/ik.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>
#include <stdexcept>
#include <string>

#include "odil/geometry/so3.h"
#include "odil/robot/description.h"

namespace odil::kinematics {
namespace {

using geometry::Pose;
using robot::Arm;
using robot::ArmJoints;
using robot::kArmDof;

// Tests give the solver a generous work budget so that max_restarts, not the budget, ends a
// failing solve; the default budget is measured by `odil bench kinematics`.
constexpr int kTestIterations = 1000000;
constexpr int kRoundTrips = 150;
// Near seeds: the target is FK of the seed moved by up to this much per joint.
constexpr double kNearSeedPerturbation = 0.05;  // rad
// A solution from a near seed must stay within this of the seed (max over joints): the
// perturbation plus the small self-motion a minimum-norm Newton step allows; a branch jump
// (elbow flip, wrist flip) moves some joint by > 1 rad.
constexpr double kSameBranchTolerance = 0.25;  // rad
// An unreachable target is rejected by the reach bound without iterating; 1 ms is ~100x what
// the check takes, and far below a solve that tries restarts.
constexpr double kQuickRejectTime = 1e-3;  // s

IkSolver Solver(Arm arm = Arm::kRight) {
  return IkSolver(ArmModel::FromDescription(robot::DefaultRobotDescription(), arm));
}

ArmJoints RandomJoints(const ArmModel& model, std::mt19937_64& rng) {
  ArmJoints q;
  for (int i = 0; i < kArmDof; ++i) {
    std::uniform_real_distribution<double> u(model.lower_limits()[i], model.upper_limits()[i]);
    q[i] = u(rng);
  }
  return q;
}

IkOptions TestOptions(IkMode mode, std::uint64_t seed) {
  IkOptions options;
  options.mode = mode;
  options.max_iterations = kTestIterations;
  options.seed = seed;
  return options;
}

void ExpectSolves(const IkSolver& ik, const Pose& target, const IkResult& r,
                  const IkOptions& options) {
  ASSERT_TRUE(r.ok()) << ToString(r.status) << ": " << r.message;
  EXPECT_TRUE(ik.model().WithinLimits(r.q)) << r.q.transpose();
  const TaskError e = ComputeTaskError(options.mode, ik.model().TcpPose(r.q), target);
  EXPECT_LE(e.position_m, options.position_tolerance_m);
  EXPECT_LE(e.rotation_rad, options.rotation_tolerance_rad);
  EXPECT_NEAR(r.position_error_m, e.position_m, 1e-12);
  EXPECT_NEAR(r.rotation_error_rad, e.rotation_rad, 1e-12);
  EXPECT_TRUE(r.message.empty());
  EXPECT_GE(r.attempts, 1);
  EXPECT_GT(r.solve_time_s, 0.0);
}

void RoundTripsFromRandomSeeds(Arm arm, IkMode mode, std::uint64_t seed) {
  const IkSolver ik = Solver(arm);
  std::mt19937_64 rng(seed);
  for (int k = 0; k < kRoundTrips; ++k) {
    SCOPED_TRACE("seed " + std::to_string(seed) + ", sample " + std::to_string(k));
    const ArmJoints q_true = RandomJoints(ik.model(), rng);
    const ArmJoints q_seed = RandomJoints(ik.model(), rng);
    const Pose target = ik.model().TcpPose(q_true);
    const IkOptions options = TestOptions(mode, seed + k);
    ExpectSolves(ik, target, ik.Solve(target, q_seed, options), options);
  }
}

TEST(IkSolver, RoundTrip6DofFromRandomSeeds) {
  RoundTripsFromRandomSeeds(Arm::kRight, IkMode::k6Dof, 101);
}

TEST(IkSolver, RoundTrip4DofFromRandomSeeds) {
  RoundTripsFromRandomSeeds(Arm::kRight, IkMode::k4Dof, 202);
}

TEST(IkSolver, RoundTripLeftArm) { RoundTripsFromRandomSeeds(Arm::kLeft, IkMode::k6Dof, 303); }

TEST(IkSolver, FourDofLeavesRollAndPitchFree) {
  // A target tilted from the home pose about a horizontal axis of R has home's position and
  // yaw: 4-DoF accepts home as it is (roll/pitch are not constrained), 6-DoF must move.
  const IkSolver ik = Solver();
  const ArmJoints q_home = ik.model().home();
  const Pose X_home = ik.model().TcpPose(q_home);
  const Eigen::Vector3d horizontal = Eigen::Vector3d(1.0, 2.0, 0.0).normalized();
  const Pose target(geometry::ExpSO3(0.5 * horizontal) * X_home.rotation(), X_home.translation());
  const IkOptions options4 = TestOptions(IkMode::k4Dof, 1);
  const IkResult r4 = ik.Solve(target, q_home, options4);
  ExpectSolves(ik, target, r4, options4);
  EXPECT_EQ(r4.q, q_home);
  EXPECT_NEAR(geometry::RotationDistance(ik.model().TcpPose(r4.q), target), 0.5, 1e-9);
  const IkOptions options6 = TestOptions(IkMode::k6Dof, 1);
  const IkResult r6 = ik.Solve(target, q_home, options6);
  ExpectSolves(ik, target, r6, options6);
  EXPECT_GT((r6.q - q_home).norm(), 0.1);
}

TEST(IkSolver, NearSeedStaysOnTheSeedsBranch) {
  constexpr std::uint64_t kSeed = 404;
  const IkSolver ik = Solver();
  std::mt19937_64 rng(kSeed);
  std::uniform_real_distribution<double> perturb(-kNearSeedPerturbation, kNearSeedPerturbation);
  for (IkMode mode : {IkMode::k6Dof, IkMode::k4Dof}) {
    for (int k = 0; k < kRoundTrips; ++k) {
      SCOPED_TRACE("seed " + std::to_string(kSeed) + ", sample " + std::to_string(k) + ", " +
                   ToString(mode));
      const ArmJoints q_seed = RandomJoints(ik.model(), rng);
      ArmJoints q_target = q_seed;
      for (int i = 0; i < kArmDof; ++i) q_target[i] += perturb(rng);
      q_target = ik.model().ClampToLimits(q_target);
      const Pose target = ik.model().TcpPose(q_target);
      const IkOptions options = TestOptions(mode, k);
      const IkResult r = ik.Solve(target, q_seed, options);
      ExpectSolves(ik, target, r, options);
      EXPECT_EQ(r.attempts, 1) << "solved only after a restart";
      EXPECT_LT((r.q - q_seed).cwiseAbs().maxCoeff(), kSameBranchTolerance)
          << "seed " << q_seed.transpose() << "\nq    " << r.q.transpose();
    }
  }
}

TEST(IkSolver, CartesianLineGivesAContinuousJointPath) {
  // Trajectory adaptation: consecutive waypoints 2 mm apart, each seeded with the previous
  // solution. The joint path must be continuous: no step larger than what 2 mm needs.
  constexpr double kMaxJointStep = 0.05;  // rad per 2 mm waypoint (measured < 0.01).
  const IkSolver ik = Solver();
  ArmJoints q = ik.model().home();
  const Pose start = ik.model().TcpPose(q);
  const IkOptions options = TestOptions(IkMode::k6Dof, 0);
  for (int k = 1; k <= 100; ++k) {
    SCOPED_TRACE("waypoint " + std::to_string(k));
    const Pose target(geometry::RotZ(0.004 * k) * start.rotation(),
                      start.translation() + Eigen::Vector3d(0.001, 0.0017, -0.0005) * k);
    const IkResult r = ik.Solve(target, q, options);
    ExpectSolves(ik, target, r, options);
    EXPECT_LT((r.q - q).cwiseAbs().maxCoeff(), kMaxJointStep);
    q = r.q;
  }
}

TEST(IkSolver, FarTargetIsUnreachableQuickly) {
  const IkSolver ik = Solver();
  const Pose target = Pose::FromTranslation(ik.model().shoulder_R() + Eigen::Vector3d(2.0, 0, 0));
  IkOptions options;  // Defaults, as the controller uses them.
  IkResult r;
  EXPECT_NO_THROW(r = ik.Solve(target, ik.model().home(), options));
  EXPECT_EQ(r.status, IkStatus::kUnreachable);
  EXPECT_FALSE(r.ok());
  EXPECT_LT(r.solve_time_s, kQuickRejectTime);
  EXPECT_NE(r.message.find("reaches at most"), std::string::npos) << r.message;
  EXPECT_EQ(r.q, ik.model().home());
}

TEST(IkSolver, TargetInsideTheBoundButOutOfReachFailsWithinBudget) {
  // An arm whose joints may only move by ±0.01 rad: the TCP stays within 7 x 0.01 rad x 0.8 m
  // = 5.6 cm of FK(0), so a target 10 cm away is provably unreachable, yet well inside the
  // reach bound, so the solver must try (and give up within its budget).
  robot::RobotDescription description = robot::DefaultRobotDescription();
  for (robot::JointDescription& j : description.arms[robot::Index(Arm::kRight)].joints) {
    j.lower_rad = -0.01;
    j.upper_rad = 0.01;
  }
  const IkSolver ik(ArmModel::FromDescription(description, Arm::kRight));
  const ArmJoints q0 = ArmJoints::Zero();
  const Pose target(ik.model().TcpPose(q0).rotation(),
                    ik.model().TcpPose(q0).translation() + Eigen::Vector3d(0.0, 0.0, 0.1));
  IkOptions options;
  options.max_restarts = 20;
  IkResult r;
  EXPECT_NO_THROW(r = ik.Solve(target, q0, options));
  EXPECT_TRUE(r.status == IkStatus::kNoSolution || r.status == IkStatus::kBudgetExhausted)
      << ToString(r.status);
  // The budget is honoured: at most one SLSQP evaluation or Newton iteration past it.
  EXPECT_LE(r.iterations, options.max_iterations + 1);
  EXPECT_TRUE(ik.model().WithinLimits(r.q));
  // The best configuration found is returned: as close as the limits allow (>= 4.4 cm off).
  EXPECT_GT(r.position_error_m, 0.1 - 0.056);
  EXPECT_LT(r.position_error_m, 0.1);
  EXPECT_FALSE(r.message.empty());
}

TEST(IkSolver, WorkBudgetEndsTheSolveWithTheSameResultEveryTime) {
  // The provably unreachable target of the test above, with only the budget to end it: the
  // solver works until max_iterations are spent, then reports the budget exhausted; the best
  // configuration found is a function of the inputs alone (no clock is read).
  robot::RobotDescription description = robot::DefaultRobotDescription();
  for (robot::JointDescription& j : description.arms[robot::Index(Arm::kRight)].joints) {
    j.lower_rad = -0.01;
    j.upper_rad = 0.01;
  }
  const IkSolver ik(ArmModel::FromDescription(description, Arm::kRight));
  const ArmJoints q0 = ArmJoints::Zero();
  const Pose target(ik.model().TcpPose(q0).rotation(),
                    ik.model().TcpPose(q0).translation() + Eigen::Vector3d(0.0, 0.0, 0.1));
  IkOptions options;
  options.max_iterations = 3000;
  options.max_restarts = 1000000;  // Only the budget can end it.
  const IkResult r = ik.Solve(target, q0, options);
  EXPECT_EQ(r.status, IkStatus::kBudgetExhausted) << r.message;
  EXPECT_GE(r.iterations, options.max_iterations);
  EXPECT_LE(r.iterations, options.max_iterations + 1);
  EXPECT_NE(r.message.find("budget exhausted (3000 iterations)"), std::string::npos) << r.message;
  const IkResult again = ik.Solve(target, q0, options);
  EXPECT_EQ(again.iterations, r.iterations);
  EXPECT_EQ(again.attempts, r.attempts);
  EXPECT_EQ(again.q, r.q);  // Bit for bit.
  // A larger budget gets further (more restarts), so it is the budget that ended the solve.
  options.max_iterations = 6000;
  EXPECT_GT(ik.Solve(target, q0, options).attempts, r.attempts);
  options.max_iterations = 3000;
  // And a reachable target still solves.
  const IkSolver full = Solver();
  const Pose reachable = full.model().TcpPose(full.model().home());
  ExpectSolves(full, reachable, full.Solve(reachable, ArmJoints::Zero(), options), options);
}

TEST(IkSolver, NonFiniteInputsAreInvalidNotExceptions) {
  const IkSolver ik = Solver();
  const ArmJoints q = ik.model().home();
  const double nan = std::numeric_limits<double>::quiet_NaN();
  IkOptions options;
  const Pose nan_target = Pose::FromTranslation(Eigen::Vector3d(nan, 0.0, 0.3));
  IkResult r;
  EXPECT_NO_THROW(r = ik.Solve(nan_target, q, options));
  EXPECT_EQ(r.status, IkStatus::kInvalidInput);
  EXPECT_NE(r.message.find("target"), std::string::npos) << r.message;
  ArmJoints nan_seed = q;
  nan_seed[4] = nan;
  r = ik.Solve(ik.model().TcpPose(q), nan_seed, options);
  EXPECT_EQ(r.status, IkStatus::kInvalidInput);
  EXPECT_NE(r.message.find("seed"), std::string::npos) << r.message;
}

TEST(IkSolver, InvalidOptionsAreReportedNotThrown) {
  const IkSolver ik = Solver();
  IkOptions options;
  options.position_tolerance_m = -1.0;
  EXPECT_THROW(options.Validate(), std::invalid_argument);
  const IkResult r = ik.Solve(ik.model().TcpPose(ik.model().home()), ik.model().home(), options);
  EXPECT_EQ(r.status, IkStatus::kInvalidInput);
  EXPECT_NE(r.message.find("position_tolerance_m"), std::string::npos) << r.message;
  options = IkOptions();
  options.max_iterations = 0;
  EXPECT_THROW(options.Validate(), std::invalid_argument);
  EXPECT_NO_THROW(IkOptions().Validate());
}

TEST(IkSolver, SeedOutsideTheLimitsIsClamped) {
  const IkSolver ik = Solver();
  const ArmJoints q_true = ik.model().home();
  ArmJoints q_seed = q_true;
  q_seed[1] = ik.model().upper_limits()[1] + 0.5;
  const Pose target = ik.model().TcpPose(q_true);
  const IkOptions options = TestOptions(IkMode::k6Dof, 0);
  ExpectSolves(ik, target, ik.Solve(target, q_seed, options), options);
}

TEST(IkSolver, DeterministicGivenTheSeed) {
  // A target that needs restarts from this seed; the same options give the same answer, and a
  // different restart seed explores differently.
  constexpr std::uint64_t kSeed = 505;
  const IkSolver ik = Solver();
  std::mt19937_64 rng(kSeed);
  int compared = 0;
  for (int k = 0; k < 200 && compared < 5; ++k) {
    const ArmJoints q_true = RandomJoints(ik.model(), rng);
    const ArmJoints q_seed = RandomJoints(ik.model(), rng);
    const Pose target = ik.model().TcpPose(q_true);
    const IkOptions options = TestOptions(IkMode::k6Dof, 42);
    const IkResult a = ik.Solve(target, q_seed, options);
    if (!a.ok() || a.attempts < 3) continue;
    SCOPED_TRACE("seed " + std::to_string(kSeed) + ", sample " + std::to_string(k));
    const IkResult b = ik.Solve(target, q_seed, options);
    ASSERT_TRUE(b.ok());
    EXPECT_EQ(a.q, b.q);
    EXPECT_EQ(a.attempts, b.attempts);
    EXPECT_EQ(a.iterations, b.iterations);
    ++compared;
  }
  EXPECT_EQ(compared, 5) << "too few targets needed restarts to test determinism";
}

TEST(IkStatus, Names) {
  EXPECT_STREQ(ToString(IkStatus::kSuccess), "success");
  EXPECT_STREQ(ToString(IkStatus::kUnreachable), "unreachable");
  EXPECT_STREQ(ToString(IkStatus::kNoSolution), "no_solution");
  EXPECT_STREQ(ToString(IkStatus::kBudgetExhausted), "budget_exhausted");
  EXPECT_STREQ(ToString(IkStatus::kInvalidInput), "invalid_input");
}

}  // namespace
}  // namespace odil::kinematics
