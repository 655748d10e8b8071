#include "odil/planning/motion_planner.h"

#include <gtest/gtest.h>

namespace odil::planning {
namespace {

using geometry::Pose;
using robot::Arm;
using robot::ArmJoints;

// Planned trajectories are re-checked at this joint resolution, 5x finer than the planner's.
constexpr double kRecheckResolutionRad = 0.002;

class MotionPlannerTest : public ::testing::Test {
 protected:
  MotionPlannerTest() : description_(robot::DefaultRobotDescription()), model_(description_) {
    model_.AddTable({0.45, 0.0}, {0.8, 1.2});
  }
  ArmJoints Home(Arm arm) const { return description_.arm(arm).home_rad; }

  // Every sample of the trajectory, and every segment between consecutive samples, is free.
  void ExpectCollisionFree(const PlanResult& plan, Arm arm, const ArmJoints& q_other) {
    ASSERT_TRUE(plan.trajectory.has_value());
    const MotionPlanner planner(&model_);
    ArmJoints previous = plan.trajectory->position(0.0);
    for (double t : plan.trajectory->SampleTimes(0.005)) {
      const ArmJoints q = plan.trajectory->position(t);
      ASSERT_TRUE(planner.SegmentValid(arm, previous, q, q_other, kRecheckResolutionRad))
          << "collision near t = " << t;
      previous = q;
    }
  }

  robot::RobotDescription description_;
  CollisionModel model_;
};

TEST_F(MotionPlannerTest, AroundAnObstacle) {
  // A wall-like box between the right arm's home and a goal beside it.
  const kinematics::ArmModel& arm = model_.arm_model(Arm::kRight);
  const ArmJoints start = Home(Arm::kRight);
  ArmJoints goal = start;
  goal[0] += 0.6;
  ASSERT_FALSE(model_.InCollision(Home(Arm::kLeft), goal));
  const Pose X_start = arm.TcpPose(start), X_goal = arm.TcpPose(goal);
  const Eigen::Vector3d mid = 0.5 * (X_start.translation() + X_goal.translation());
  model_.SetBox({"wall", Pose::FromTranslation(Eigen::Vector3d(mid.x(), mid.y(), 0.15)),
                 Eigen::Vector3d(0.02, 0.02, 0.15)});
  MotionPlanner planner(&model_);
  ASSERT_FALSE(planner.SegmentValid(Arm::kRight, start, goal, Home(Arm::kLeft), 0.01))
      << "the straight line should be blocked for this test to mean anything";
  PlannerOptions options;
  options.seed = 3;
  const PlanResult plan =
      planner.PlanToConfiguration(Arm::kRight, start, goal, Home(Arm::kLeft), options);
  ASSERT_TRUE(plan.ok()) << ToString(plan.status) << ": " << plan.message;
  EXPECT_LT((plan.trajectory->position(0.0) - start).norm(), 1e-9);
  EXPECT_LT((plan.trajectory->position(plan.trajectory->duration()) - goal).norm(), 1e-9);
  ExpectCollisionFree(plan, Arm::kRight, Home(Arm::kLeft));
}

TEST_F(MotionPlannerTest, APlanIsAFunctionOfItsInputsAndItsBudgetCountsIterations) {
  // The obstacle of the test above. The same plan, bit for bit, whatever ran before it in the
  // process (OMPL's engines draw their seeds from one process-wide sequence: a plan must not).
  const kinematics::ArmModel& arm = model_.arm_model(Arm::kRight);
  const ArmJoints start = Home(Arm::kRight);
  ArmJoints goal = start;
  goal[0] += 0.6;
  const Eigen::Vector3d mid =
      0.5 * (arm.TcpPose(start).translation() + arm.TcpPose(goal).translation());
  model_.SetBox({"wall", Pose::FromTranslation(Eigen::Vector3d(mid.x(), mid.y(), 0.15)),
                 Eigen::Vector3d(0.02, 0.02, 0.15)});
  MotionPlanner planner(&model_);
  PlannerOptions options;
  options.seed = 3;
  const PlanResult first =
      planner.PlanToConfiguration(Arm::kRight, start, goal, Home(Arm::kLeft), options);
  ASSERT_TRUE(first.ok()) << first.message;
  EXPECT_GT(first.iterations, 0);  // RRTConnect ran (the straight line is blocked).
  EXPECT_LE(first.iterations, options.max_iterations);
  // Other plans in between, with other seeds: they consume OMPL's process-wide seed sequence.
  for (std::uint64_t seed : {7u, 11u}) {
    PlannerOptions other = options;
    other.seed = seed;
    (void)planner.PlanToConfiguration(Arm::kRight, start, goal, Home(Arm::kLeft), other);
  }
  const PlanResult again =
      planner.PlanToConfiguration(Arm::kRight, start, goal, Home(Arm::kLeft), options);
  ASSERT_TRUE(again.ok()) << again.message;
  EXPECT_EQ(again.iterations, first.iterations);
  ASSERT_EQ(again.waypoints.size(), first.waypoints.size());
  for (std::size_t i = 0; i < first.waypoints.size(); ++i) {
    EXPECT_EQ(again.waypoints[i], first.waypoints[i]) << "waypoint " << i;  // Bit for bit.
  }
  EXPECT_EQ(again.trajectory->duration(), first.trajectory->duration());
  // A budget below what the plan needs ends it, named as such.
  options.max_iterations = 1;
  const PlanResult starved =
      planner.PlanToConfiguration(Arm::kRight, start, goal, Home(Arm::kLeft), options);
  EXPECT_EQ(starved.status, PlanStatus::kBudgetExhausted);
  EXPECT_NE(starved.message.find("budget exhausted"), std::string::npos) << starved.message;
  EXPECT_NE(starved.message.find("1 RRTConnect iterations"), std::string::npos) << starved.message;
}

TEST_F(MotionPlannerTest, BlockedGoalReturnsStatus) {
  const kinematics::ArmModel& arm = model_.arm_model(Arm::kRight);
  ArmJoints goal = Home(Arm::kRight);
  goal[0] += 0.8;
  model_.SetBox({"block", arm.TcpPose(goal), Eigen::Vector3d(0.02, 0.02, 0.02)});
  MotionPlanner planner(&model_);
  const PlanResult plan = planner.PlanToConfiguration(Arm::kRight, Home(Arm::kRight), goal,
                                                      Home(Arm::kLeft), PlannerOptions{});
  EXPECT_EQ(plan.status, PlanStatus::kInvalidGoal) << plan.message;
  EXPECT_FALSE(plan.trajectory.has_value());
  EXPECT_FALSE(plan.collision.b.empty());
}

TEST_F(MotionPlannerTest, InvalidStartReturnsStatus) {
  ArmJoints start = Home(Arm::kRight);
  start[1] = 0.759218224618;  // Shoulder fully down: into the table.
  start[3] = 1.3;
  MotionPlanner planner(&model_);
  if (!model_.InCollision(Home(Arm::kLeft), start)) GTEST_SKIP() << "pose not in collision";
  const PlanResult plan = planner.PlanToConfiguration(Arm::kRight, start, Home(Arm::kRight),
                                                      Home(Arm::kLeft), PlannerOptions{});
  EXPECT_EQ(plan.status, PlanStatus::kInvalidStart);
}

TEST_F(MotionPlannerTest, ToPoseReachesThePose) {
  const kinematics::ArmModel& arm = model_.arm_model(Arm::kLeft);
  const Pose X_home = arm.TcpPose(Home(Arm::kLeft));
  const Pose X_goal(X_home.rotation(), X_home.translation() + Eigen::Vector3d(0.05, 0.05, -0.1));
  MotionPlanner planner(&model_);
  PlannerOptions options;
  const PlanResult plan =
      planner.PlanToPose(Arm::kLeft, Home(Arm::kLeft), X_goal, Home(Arm::kRight), options);
  ASSERT_TRUE(plan.ok()) << ToString(plan.status) << ": " << plan.message;
  const ArmJoints q_end = plan.trajectory->position(plan.trajectory->duration());
  EXPECT_LT(geometry::TranslationDistance(arm.TcpPose(q_end), X_goal), 1e-4);
  ExpectCollisionFree(plan, Arm::kLeft, Home(Arm::kRight));
}

// The caller's goal filter: the plan ends on an accepted goal configuration (here: another
// one than the nearest, which the filter refuses), and a filter that accepts none is a
// kNoIkSolution naming it.
TEST_F(MotionPlannerTest, ToPoseEndsOnAGoalTheFilterAccepts) {
  const kinematics::ArmModel& arm = model_.arm_model(Arm::kLeft);
  const Pose X_home = arm.TcpPose(Home(Arm::kLeft));
  const Pose X_goal(X_home.rotation(), X_home.translation() + Eigen::Vector3d(0.05, 0.05, -0.1));
  MotionPlanner planner(&model_);
  const PlannerOptions options;
  const PlanResult nearest =
      planner.PlanToPose(Arm::kLeft, Home(Arm::kLeft), X_goal, Home(Arm::kRight), options);
  ASSERT_TRUE(nearest.ok()) << nearest.message;
  const ArmJoints q_nearest = nearest.trajectory->position(nearest.trajectory->duration());
  int calls = 0;
  auto not_nearest = [&](const ArmJoints& q) {
    ++calls;
    return (q - q_nearest).cwiseAbs().maxCoeff() > 0.2;
  };
  const PlanResult other = planner.PlanToPose(Arm::kLeft, Home(Arm::kLeft), X_goal,
                                              Home(Arm::kRight), options, not_nearest);
  EXPECT_GE(calls, 1);
  ASSERT_TRUE(other.ok()) << ToString(other.status) << ": " << other.message;
  const ArmJoints q_end = other.trajectory->position(other.trajectory->duration());
  EXPECT_GT((q_end - q_nearest).cwiseAbs().maxCoeff(), 0.2);
  EXPECT_LT(geometry::TranslationDistance(arm.TcpPose(q_end), X_goal), 1e-4);
  ExpectCollisionFree(other, Arm::kLeft, Home(Arm::kRight));

  const PlanResult none = planner.PlanToPose(Arm::kLeft, Home(Arm::kLeft), X_goal,
                                             Home(Arm::kRight), options,
                                             [](const ArmJoints&) { return false; });
  EXPECT_EQ(none.status, PlanStatus::kNoIkSolution);
  EXPECT_NE(none.message.find("filter"), std::string::npos) << none.message;
}

TEST_F(MotionPlannerTest, UnreachablePoseHasNoIk) {
  MotionPlanner planner(&model_);
  const Pose far = Pose::FromTranslation(Eigen::Vector3d(2.0, 0.0, 0.3));
  const PlanResult plan =
      planner.PlanToPose(Arm::kLeft, Home(Arm::kLeft), far, Home(Arm::kRight), PlannerOptions{});
  EXPECT_EQ(plan.status, PlanStatus::kNoIkSolution);
}

}  // namespace
}  // namespace odil::planning
