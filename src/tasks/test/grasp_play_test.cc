// reality.hands.grasp_play: an object handed to the robot at set-up (the task's initial_grasps)
// sits where a person put it, within the pads' play, anew in each session.

#include <gtest/gtest.h>

#include <cmath>

#include "odil/geometry/pose.h"
#include "odil/tasks/task_spec.h"

namespace odil::tasks {
namespace {

using geometry::Pose;

// The pencil in the right TCP's frame after MakeWorld (objects settled, the grasp closed).
Pose PencilInHand(std::uint64_t seed, bool play) {
  const TaskSpec task = LoadTask("insert_pencil");
  sim::WorldOptions options;
  options.seed = seed;
  options.sensor_noise = false;
  options.reality = sim::RealityOptions::Ideal();
  options.reality.hands.grasp_play = play;
  const auto world = MakeWorld(task, options);
  return world->TcpPoseInRobot(robot::Arm::kRight).inverse() * world->ObjectPose("pencil");
}

TEST(GraspPlay, TheHandedObjectSitsAnewEachSessionWithinThePlay) {
  const Pose fixed_1 = PencilInHand(1, false), fixed_2 = PencilInHand(2, false);
  const Pose played_1 = PencilInHand(1, true), played_2 = PencilInHand(2, true);
  // Without play the grasp is the same in every session (up to the settling, ~0).
  EXPECT_LT(geometry::TranslationDistance(fixed_1, fixed_2), 1e-6);
  // With it, sessions differ, by no more than the play (per axis, and the turn) plus settling.
  const sim::HandRealism play;
  const double moved_m = geometry::TranslationDistance(played_1, played_2);
  const double turned_rad = geometry::RotationDistance(played_1, played_2);
  EXPECT_GT(moved_m + turned_rad, 1e-4);
  EXPECT_LT(geometry::TranslationDistance(played_1, fixed_1),
            std::sqrt(2.0) * play.grasp_play_m + 0.05 * play.grasp_play_rad + 1e-3);
  EXPECT_LT(geometry::RotationDistance(played_1, fixed_1), play.grasp_play_rad + 0.01);
  // The same session seed gives the same grasp.
  EXPECT_LT(geometry::TranslationDistance(played_1, PencilInHand(1, true)), 1e-9);
}

}  // namespace
}  // namespace odil::tasks
