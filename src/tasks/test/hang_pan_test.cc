// The built-in Rearrange-Act task hang_pan in simulation: the scripted demo hangs the pan on the
// hook's peg (the right arm's rearrange, then the left's act after it), and scripted mistakes
// (the left gripper never closing, the left's grasp 1 cm along the handle so that the hole
// misses the peg) fail it for the stated reason.

#include <gtest/gtest.h>

#include <opencv2/core.hpp>

#include "odil/tasks/demonstrator.h"
#include "odil/tasks/evaluator.h"

namespace odil::tasks {
namespace {

using coordination::KeyPoseFrame;
using coordination::PrimitiveKind;
using robot::Arm;

// A bottleneck image must show the task object (the pan's disc covers thousands of pixels).
constexpr int kMinMaskPixels = 300;
// Hanging, the pan's origin is 0.155 m below the hole and the hole 3 mm below the peg's axis
// (z = 0.28): 0.121 m up, measured. Left on the table it is at 0.
constexpr double kHangingHeightM = 0.11;
constexpr double kOnTheTableM = 0.01;

struct Recorded {
  TaskSpec task;
  std::unique_ptr<sim::World> world;
  DemonstratorResult result;
  Outcome outcome;
};

Recorded Record(const DemonstratorOptions& options = {}) {
  Recorded r;
  r.task = LoadTask("hang_pan");
  sim::WorldOptions world_options;
  world_options.seed = 5;
  r.world = MakeWorld(r.task, world_options);
  const StartPoses start = RecordStartPoses(*r.world, r.task.success);
  r.result = RecordDemonstration(*r.world, r.task, options);
  r.outcome = Evaluate(*r.world, r.task, &start);
  return r;
}

const Measurement& Find(const Outcome& outcome, const std::string& label) {
  for (const Measurement& m : outcome.measurements) {
    if (m.label == label) return m;
  }
  ADD_FAILURE() << "no measurement " << label;
  static const Measurement kNone;
  return kNone;
}

double Height(const sim::World& world, const std::string& object) {
  return world.ObjectPose(object).translation().z();
}

// The hole's centre in the hook's frame (the point the `inside` condition tests).
Eigen::Vector3d HoleInHook(const sim::World& world) {
  return world.ObjectPose("hook").inverse() *
         (world.ObjectPose("pan") * Eigen::Vector3d(0.0, 0.155, 0.019));
}

class HangPanDemo : public ::testing::Test {
 protected:
  static void SetUpTestSuite() { recorded_ = new Recorded(Record()); }
  static void TearDownTestSuite() { delete recorded_; }
  static Recorded* recorded_;
};
Recorded* HangPanDemo::recorded_ = nullptr;

TEST_F(HangPanDemo, SucceedsWithThePanHangingOnThePeg) {
  const Recorded& r = *recorded_;
  ASSERT_TRUE(r.result.ok()) << r.result.message;
  EXPECT_TRUE(r.outcome.success) << r.outcome.reason;
  EXPECT_NEAR(r.outcome.held_s, r.task.success.hold_s, 1e-9);
  EXPECT_TRUE(Find(r.outcome, "inside(pan, hook)").ok);
  EXPECT_GT(Height(*r.world, "pan"), kHangingHeightM);
  // On the peg (threaded 4 cm: 11 cm from the post), hanging from it: within the 3 mm of play
  // (plus the peg's radius) of its axis, below it.
  const Eigen::Vector3d hole = HoleInHook(*r.world);
  EXPECT_NEAR(hole.x(), -0.11, 0.01);
  EXPECT_NEAR(hole.y(), 0.0, 0.0035);
  EXPECT_NEAR(hole.z(), 0.28 - 0.003, 0.0015);
  // Hanging: the handle (the pan's y, from the disc to the hole) pointing up, not lying level.
  const Eigen::Matrix3d R_RO = r.world->ObjectPose("pan").rotation().toRotationMatrix();
  EXPECT_GT(R_RO(2, 1), 0.95);
  for (const demo::BottleneckView* view :
       {&r.result.demonstration.global, &r.result.demonstration.wrist}) {
    SCOPED_TRACE(view->camera);
    EXPECT_GT(cv::countNonZero(view->mask), kMinMaskPixels);
  }
}

TEST_F(HangPanDemo, RightRearrangesThenLeftActs) {
  const demo::Demonstration& d = recorded_->result.demonstration;
  ASSERT_NO_THROW(d.plan.Validate());
  EXPECT_EQ(d.plan.paradigm, coordination::Paradigm::kRearrangeAct);
  const auto& left = d.plan.primitives[robot::Index(Arm::kLeft)];
  const auto& right = d.plan.primitives[robot::Index(Arm::kRight)];
  ASSERT_EQ(right.size(), 1u);
  ASSERT_EQ(left.size(), 1u);
  EXPECT_EQ(right[0].kind, PrimitiveKind::kRearrange);
  EXPECT_EQ(right[0].object, "pan");
  EXPECT_EQ(left[0].kind, PrimitiveKind::kAct);
  // The act starts where the rearrange ends, so the adaptation replays its joints.
  EXPECT_GE(left[0].t_begin_s, right[0].t_end_s - 1e-9);
  // Pregrasp, grasp (then closed) and lift relative to where the pan lay; every move after
  // (carry, set down, release, up, away) in R, so that the pan ends where the demo put it.
  const auto& keys = right[0].key_poses;
  ASSERT_GE(keys.size(), 4u);
  for (int k = 0; k < 3; ++k) EXPECT_EQ(keys[k].frame, KeyPoseFrame::kObject) << k;
  for (std::size_t k = 3; k < keys.size(); ++k) {
    EXPECT_EQ(keys[k].frame, KeyPoseFrame::kRobot) << k;
  }
  EXPECT_EQ(keys[1].gripper_opening_m, 0.0);
  EXPECT_GT(keys.back().gripper_opening_m, 0.04);  // Let go before the left acts.
}

// The open pads pass either side of the handle: the pan is never lifted.
TEST(HangPan, FailsWhenTheLeftGripperNeverCloses) {
  DemonstratorOptions options;
  options.gripper_never_closes = Arm::kLeft;
  const Recorded r = Record(options);
  ASSERT_TRUE(r.result.ok()) << r.result.message;
  EXPECT_FALSE(r.outcome.success);
  EXPECT_LT(Height(*r.world, "pan"), kOnTheTableM);
  EXPECT_FALSE(Find(r.outcome, "above(pan)").ok);
  EXPECT_FALSE(Find(r.outcome, "inside(pan, hook)").ok);
}

// 1 cm along the handle (R's y) is beyond the 3 mm of play across the peg (measured: −2 to
// +4 mm succeed, +5 mm slides off the tip): the hole's rim meets the peg's tip and the pan
// falls back to the table when the left lets go.
TEST(HangPan, FailsWithTheLeftGraspOneCentimetreAlongTheHandle) {
  DemonstratorOptions options;
  options.offset_arm = Arm::kLeft;
  options.target_offset_m = Eigen::Vector3d(0.0, 0.01, 0.0);
  const Recorded r = Record(options);
  ASSERT_TRUE(r.result.ok()) << r.result.message;
  EXPECT_FALSE(r.outcome.success);
  EXPECT_FALSE(Find(r.outcome, "inside(pan, hook)").ok);
  EXPECT_FALSE(Find(r.outcome, "above(pan)").ok);
  EXPECT_LT(Height(*r.world, "pan"), kOnTheTableM);
}

}  // namespace
}  // namespace odil::tasks
