// servo::JointStateAt: the joints when a frame with an age was taken, from the runner's readings.

#include <gtest/gtest.h>

#include <deque>
#include <stdexcept>

#include "odil/servo/servo_runner.h"

namespace odil::servo {
namespace {

robot::JointState Reading(double stamp_s, double q0, double opening_m) {
  robot::JointState js;
  js.stamp_s = stamp_s;
  js.position_rad[0] = robot::ArmJoints::Constant(q0);
  js.position_rad[1] = robot::ArmJoints::Constant(-q0);
  js.gripper_opening_m = {opening_m, 0.0};
  return js;
}

TEST(JointStateAt, InterpolatesBetweenTheReadingsAroundTheStamp) {
  const std::deque<robot::JointState> history = {Reading(0.0, 0.0, 0.02), Reading(0.1, 1.0, 0.0),
                                                 Reading(0.2, 3.0, 0.0)};
  const robot::JointState at = JointStateAt(history, 0.13);
  EXPECT_NEAR(at.stamp_s, 0.13, 1e-15);
  EXPECT_NEAR(at.position_rad[0][3], 1.6, 1e-12);  // 1 + 0.3 * (3 - 1).
  EXPECT_NEAR(at.position_rad[1][6], -1.6, 1e-12);
  EXPECT_NEAR(JointStateAt(history, 0.05).gripper_opening_m[0], 0.01, 1e-15);
  // A reading's own stamp gives that reading.
  EXPECT_EQ(JointStateAt(history, 0.1).position_rad[0], history[1].position_rad[0]);
}

TEST(JointStateAt, OutsideTheHistoryTakesTheNearestEnd) {
  const std::deque<robot::JointState> history = {Reading(1.0, 0.5, 0.0), Reading(1.1, 0.7, 0.0)};
  EXPECT_EQ(JointStateAt(history, 0.2).position_rad[0], history.front().position_rad[0]);
  EXPECT_EQ(JointStateAt(history, 5.0).position_rad[0], history.back().position_rad[0]);
  EXPECT_THROW(JointStateAt({}, 0.0), std::invalid_argument);
}

}  // namespace
}  // namespace odil::servo
