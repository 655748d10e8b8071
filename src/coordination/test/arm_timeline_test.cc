#include "odil/coordination/arm_timeline.h"

#include <gtest/gtest.h>

#include <vector>

namespace odil::coordination {
namespace {

using robot::ArmJoints;

// Positions are combinations of the inputs with weights that sum to 1: round-off only.
constexpr double kRoundOffRad = 1e-12;

ArmJoints Joints(double value) { return ArmJoints::Constant(value); }

TEST(ArmTimeline, StartsAtRestAndHolds) {
  ArmTimeline line(Joints(0.3), 0.05, 5.0);
  EXPECT_EQ(line.end_time_s(), 0.0);
  EXPECT_EQ(line.Position(-1.0), Joints(0.3));
  line.HoldUntil(2.0);
  line.HoldUntil(1.0);  // Earlier than the end: no-op.
  EXPECT_EQ(line.end_time_s(), 2.0);
  EXPECT_EQ(line.Position(1.5), Joints(0.3));
  EXPECT_EQ(line.Position(10.0), Joints(0.3));
}

TEST(ArmTimeline, WaypointsInterpolateLinearlyAfterAWait) {
  ArmTimeline line(Joints(0.0), 0.05, 5.0);
  line.AppendWaypoints({1.0, 2.0, 4.0}, {Joints(0.0), Joints(1.0), Joints(0.0)});
  EXPECT_EQ(line.Position(0.5), Joints(0.0));  // Waits until the first waypoint.
  EXPECT_LT((line.Position(1.25) - Joints(0.25)).cwiseAbs().maxCoeff(), kRoundOffRad);
  EXPECT_EQ(line.Position(2.0), Joints(1.0));
  EXPECT_LT((line.Position(3.0) - Joints(0.5)).cwiseAbs().maxCoeff(), kRoundOffRad);
  EXPECT_EQ(line.end_time_s(), 4.0);
  EXPECT_EQ(line.end_q(), Joints(0.0));
}

TEST(ArmTimeline, TrajectoryIsEvaluatedFromWhereItStarts) {
  ArmTimeline line(Joints(0.0), 0.05, 5.0);
  line.HoldUntil(0.5);
  const planning::TotgResult timed = planning::ComputeTimeOptimalTrajectory(
      {Eigen::VectorXd(Joints(0.0)), Eigen::VectorXd(Joints(0.4))},
      Eigen::VectorXd::Constant(7, 1.0), Eigen::VectorXd::Constant(7, 2.0));
  ASSERT_TRUE(timed.ok()) << timed.message;
  const planning::Trajectory& trajectory = *timed.trajectory;
  line.AppendTrajectory(trajectory);
  EXPECT_NEAR(line.end_time_s(), 0.5 + trajectory.duration(), kRoundOffRad);
  EXPECT_EQ(line.end_q(), Joints(0.4));
  const double t_mid = 0.5 * trajectory.duration();
  EXPECT_LT((line.Position(0.5 + t_mid) - trajectory.position(t_mid)).cwiseAbs().maxCoeff(),
            kRoundOffRad);
  EXPECT_EQ(line.Position(0.25), Joints(0.0));
}

TEST(ArmTimeline, GripperCommandsAreSampleAndHold) {
  ArmTimeline line(Joints(0.0), 0.05, 5.0);
  line.CommandGripper(1.0, 0.0, 15.0);
  line.CommandGripper(2.0, 0.02, 10.0);
  line.CommandGripper(2.0, 0.03, 12.0);  // Same instant: the later command wins.
  EXPECT_EQ(line.GripperOpening(0.5), 0.05);
  EXPECT_EQ(line.GripperForce(0.5), 5.0);
  EXPECT_EQ(line.GripperOpening(1.0), 0.0);
  EXPECT_EQ(line.GripperForce(1.5), 15.0);
  EXPECT_EQ(line.GripperOpening(2.0), 0.03);
  EXPECT_EQ(line.GripperForce(9.0), 12.0);
}

TEST(ArmTimelineDeathTest, DiscontinuousAppendIsAProgrammerError) {
  ArmTimeline line(Joints(0.0), 0.05, 5.0);
  EXPECT_DEATH(line.AppendWaypoints({1.0}, {Joints(0.5)}), "do not start where the arm is");
}

}  // namespace
}  // namespace odil::coordination
