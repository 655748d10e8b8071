// The built-in Rearrange-Act task split_blocks in simulation: the scripted demo succeeds with
// the predicate's margins the task file states, its plan has the rearrange's pick key poses in
// the object frame and its place in R with the act after it, and scripted mistakes (the acting
// arm's gripper never closing, its grasp off by more than the play) fail it for the stated
// reason.

#include <gtest/gtest.h>

#include <opencv2/core.hpp>

#include "odil/tasks/demonstrator.h"
#include "odil/tasks/evaluator.h"
#include "odil/tasks/test_placement.h"

namespace odil::tasks {
namespace {

using coordination::KeyPoseFrame;
using coordination::PrimitiveKind;
using robot::Arm;

// A bottleneck image must show the task object: at least this many mask pixels (block_a
// covers ~10^4 pixels in the wrist image and ~10^3 in the global one).
constexpr int kMinMaskPixels = 300;
// Joined, the blocks' origins are 6.5 cm apart; the left pulls block_b 5 cm (measured 11.5 cm
// apart at the end). 1 cm below the pull allows the grasp's slip and the pair's sag.
constexpr double kJoinedApartM = 0.065;
constexpr double kPulledApartM = 0.105;
// The pair is held with block_a's bottom 12 cm up (measured 11.9 cm; block_b hangs 4 mm lower
// on the peg's play). Dropped, a block lies on the table (under 1 cm up).
constexpr double kHeldHeightM = 0.11;
constexpr double kOnTheTableM = 0.01;
// Tolerance on "the joined pair did not come apart": the peg's 0.75 mm play plus contacts.
constexpr double kJoinedToleranceM = 0.003;

struct Recorded {
  TaskSpec task;
  std::unique_ptr<sim::World> world;
  DemonstratorResult result;
  Outcome outcome;
};

Recorded Record(const std::string& task_name, const DemonstratorOptions& options = {},
                std::optional<std::uint64_t> placement_seed = std::nullopt) {
  Recorded r;
  r.task = LoadTask(task_name);
  sim::WorldOptions world_options;
  world_options.seed = 5;
  // The ideal robot: the scripted mistakes below are measured against the play of the grasps,
  // which the robot's own millimetre of kinematic error (reality.robot) would add to.
  world_options.reality = sim::RealityOptions::Ideal();
  r.world = MakeWorld(r.task, world_options);
  if (placement_seed) {
    ApplyTestPlacement(*r.world, SampleTestPlacement(r.task, Condition::k4Dof, *placement_seed));
  }
  const StartPoses start = RecordStartPoses(*r.world, r.task.success);
  r.result = RecordDemonstration(*r.world, r.task, options);
  r.outcome = Evaluate(*r.world, r.task, &start);
  return r;
}

// The measurement of the condition labelled `label` (e.g. "apart(block_a, block_b)").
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

// ---------------------------------------------------------------------------------------------
// split_blocks

class SplitBlocksDemo : public ::testing::Test {
 protected:
  static void SetUpTestSuite() { recorded_ = new Recorded(Record("split_blocks")); }
  static void TearDownTestSuite() { delete recorded_; }
  static Recorded* recorded_;
};
Recorded* SplitBlocksDemo::recorded_ = nullptr;

TEST_F(SplitBlocksDemo, SucceedsWithTheBlocksPulledApartAndBothHeld) {
  const Recorded& r = *recorded_;
  ASSERT_TRUE(r.result.ok()) << r.result.message;
  EXPECT_TRUE(r.outcome.success) << r.outcome.reason;
  EXPECT_NEAR(r.outcome.held_s, r.task.success.hold_s, 1e-9);
  EXPECT_GT(Find(r.outcome, "apart(block_a, block_b)").value, kPulledApartM);
  EXPECT_GT(Height(*r.world, "block_a"), kHeldHeightM);
  EXPECT_GT(Height(*r.world, "block_b"), kHeldHeightM - 0.005);
  for (const demo::BottleneckView* view :
       {&r.result.demonstration.global, &r.result.demonstration.wrist}) {
    SCOPED_TRACE(view->camera);
    EXPECT_GT(cv::countNonZero(view->mask), kMinMaskPixels);
  }
}

TEST_F(SplitBlocksDemo, RightRearrangesThenLeftActs) {
  const demo::Demonstration& d = recorded_->result.demonstration;
  ASSERT_NO_THROW(d.plan.Validate());
  EXPECT_EQ(d.plan.paradigm, coordination::Paradigm::kRearrangeAct);
  const auto& left = d.plan.primitives[robot::Index(Arm::kLeft)];
  const auto& right = d.plan.primitives[robot::Index(Arm::kRight)];
  ASSERT_EQ(right.size(), 1u);
  ASSERT_EQ(left.size(), 1u);
  EXPECT_EQ(right[0].kind, PrimitiveKind::kRearrange);
  EXPECT_EQ(right[0].object, "block_a");
  EXPECT_EQ(left[0].kind, PrimitiveKind::kAct);
  // The act starts where the rearrange ends, so the adaptation replays its joints.
  EXPECT_GE(left[0].t_begin_s, right[0].t_end_s - 1e-9);
  // Pregrasp, grasp (then closed) and lift relative to where the pair lay; the place in R.
  const auto& keys = right[0].key_poses;
  ASSERT_EQ(keys.size(), 4u);
  for (int k = 0; k < 3; ++k) EXPECT_EQ(keys[k].frame, KeyPoseFrame::kObject) << k;
  EXPECT_EQ(keys[3].frame, KeyPoseFrame::kRobot);
  EXPECT_EQ(keys[0].gripper_opening_m, 0.05);
  EXPECT_EQ(keys[1].gripper_opening_m, 0.0);
  EXPECT_EQ(keys[3].gripper_opening_m, 0.0);  // Still holding the pair for the act.
}

TEST(SplitBlocks, FailsWhenTheLeftGripperNeverCloses) {
  DemonstratorOptions options;
  options.gripper_never_closes = Arm::kLeft;
  const Recorded r = Record("split_blocks", options);
  ASSERT_TRUE(r.result.ok()) << r.result.message;
  EXPECT_FALSE(r.outcome.success);
  // The open pads slide past block_b: the pair stays joined in the right gripper.
  const Measurement& apart = Find(r.outcome, "apart(block_a, block_b)");
  EXPECT_FALSE(apart.ok) << apart.detail;
  EXPECT_NEAR(apart.value, kJoinedApartM, kJoinedToleranceM);
  EXPECT_TRUE(Find(r.outcome, "above(block_a)").ok);
}

// 5 mm across the left gripper's pads (R's x) is beyond the 3 mm of play per pad (measured with
// the coupled fingers: ±4 mm still succeed; ±5 and ±6 mm land a pad on block_b's edge, and
// block_b, pulled off, drops to the table at 3-3.7 cm; ±7 to 10 mm leave the pair joined).
TEST(SplitBlocks, FailsWithTheLeftGraspFiveMillimetresOff) {
  DemonstratorOptions options;
  options.offset_arm = Arm::kLeft;
  options.target_offset_m = Eigen::Vector3d(0.005, 0.0, 0.0);
  const Recorded r = Record("split_blocks", options);
  ASSERT_TRUE(r.result.ok()) << r.result.message;
  EXPECT_FALSE(r.outcome.success);
  const Measurement& b_height = Find(r.outcome, "above(block_b)");
  EXPECT_FALSE(b_height.ok) << b_height.detail;
  EXPECT_LT(b_height.value, 0.05);  // On the table, not held.
}

// Without the right arm's grasp the pair is never lifted: both blocks stay on the table.
TEST(SplitBlocks, FailsWhenTheRightGripperNeverCloses) {
  DemonstratorOptions options;
  options.gripper_never_closes = Arm::kRight;
  const Recorded r = Record("split_blocks", options);
  ASSERT_TRUE(r.result.ok()) << r.result.message;
  EXPECT_FALSE(r.outcome.success);
  EXPECT_LT(Height(*r.world, "block_a"), kOnTheTableM);
  EXPECT_FALSE(Find(r.outcome, "above(block_a)").ok);
}

}  // namespace
}  // namespace odil::tasks
