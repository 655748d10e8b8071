// The built-in tasks place_in_cooker (Act-Act) and uncover_scissor (Stabilize-Act) in
// simulation: each scripted demo succeeds with the predicate's margins the task file states,
// and scripted mistakes (the other arm's gripper never closing, the servo arm's targets off by
// more than the clearance) fail it for the stated reason.

#include <gtest/gtest.h>

#include <opencv2/core.hpp>

#include "odil/tasks/demonstrator.h"
#include "odil/tasks/evaluator.h"
#include "odil/tasks/test_placement.h"

namespace odil::tasks {
namespace {

using robot::Arm;

// A bottleneck image must show the task object: at least this many mask pixels (the cooker
// covers ~10^5 pixels in the wrist image and ~10^4 in the global one, the cover ~10^4 / 10^3).
constexpr int kMinMaskPixels = 300;
// The cooker's well is 30 mm square around a 24 mm block: lying in it, the block's centre is
// within 3 mm of the axis and 27 mm above the cooker's bottom (15 mm floor + 12 mm). 1 mm
// allows the contacts' penetration and a slight tilt.
constexpr double kWellPlayM = 0.003 + 0.001;
constexpr double kBlockOnFloorZ = 0.027;
// The demo's lid is lifted 14 cm from z = 0.06 (0.20); 5 mm allows the grasp's sag.
constexpr double kLidHeldZ = 0.20;
// A block stopped on or in the rim rather than at the floor: its centre at least 2 cm higher.
constexpr double kBlockOnTheRimM = 0.02;
// Pulled 10 cm and lifted 4 cm, the cover's centre ends ~7 cm from the blades' tip (measured
// 7.06 cm); the predicate needs 6.
constexpr double kCoverPulledOffM = 0.065;
// Held by the shank the scissors move by under 1 mm (measured 0.8 mm); dragged along with
// the cover they move several centimetres (measured 9.9 cm of the 10 cm pull).
constexpr double kHeldScissorsMoveM = 0.002;
constexpr double kDraggedScissorsMoveM = 0.05;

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
  r.world = MakeWorld(r.task, world_options);
  if (placement_seed) {
    ApplyTestPlacement(*r.world, SampleTestPlacement(r.task, Condition::k4Dof, *placement_seed));
  }
  const StartPoses start = RecordStartPoses(*r.world, r.task.success);
  r.result = RecordDemonstration(*r.world, r.task, options);
  r.outcome = Evaluate(*r.world, r.task, &start);
  return r;
}

// The measurement of the condition labelled `label` (e.g. "inside(block, cooker)").
const Measurement& Find(const Outcome& outcome, const std::string& label) {
  for (const Measurement& m : outcome.measurements) {
    if (m.label == label) return m;
  }
  ADD_FAILURE() << "no measurement " << label;
  static const Measurement kNone;
  return kNone;
}

// The point of `object` (its origin) in `frame_object`'s frame, now.
Eigen::Vector3d PointIn(const sim::World& world, const std::string& object,
                        const std::string& frame_object) {
  return world.ObjectPose(frame_object).inverse() * world.ObjectPose(object).translation();
}

void ExpectTaskObjectVisible(const Recorded& r) {
  for (const demo::BottleneckView* view :
       {&r.result.demonstration.global, &r.result.demonstration.wrist}) {
    SCOPED_TRACE(view->camera);
    EXPECT_GT(cv::countNonZero(view->mask), kMinMaskPixels);
  }
}

// ---------------------------------------------------------------------------------------------
// place_in_cooker

class PlaceInCookerDemo : public ::testing::Test {
 protected:
  static void SetUpTestSuite() { recorded_ = new Recorded(Record("place_in_cooker")); }
  static void TearDownTestSuite() { delete recorded_; }
  static Recorded* recorded_;
};
Recorded* PlaceInCookerDemo::recorded_ = nullptr;

TEST_F(PlaceInCookerDemo, SucceedsWithTheBlockOnTheWellsFloorAndTheLidHeldUp) {
  const Recorded& r = *recorded_;
  ASSERT_TRUE(r.result.ok()) << r.result.message;
  EXPECT_TRUE(r.outcome.success) << r.outcome.reason;
  EXPECT_NEAR(r.outcome.held_s, r.task.success.hold_s, 1e-9);
  const Eigen::Vector3d p_OB = PointIn(*r.world, "block", "cooker");
  EXPECT_LT(std::abs(p_OB.x()), kWellPlayM);
  EXPECT_LT(std::abs(p_OB.y()), kWellPlayM);
  EXPECT_NEAR(p_OB.z(), kBlockOnFloorZ, 0.001);
  EXPECT_NEAR(r.world->ObjectPose("lid").translation().z(), kLidHeldZ, 0.005);
  ExpectTaskObjectVisible(r);
}

TEST_F(PlaceInCookerDemo, BothArmsActOverTheWholeDemo) {
  const demo::Demonstration& d = recorded_->result.demonstration;
  ASSERT_NO_THROW(d.plan.Validate());
  EXPECT_EQ(d.plan.paradigm, coordination::Paradigm::kActAct);
  for (int a = 0; a < robot::kNumArms; ++a) {
    ASSERT_EQ(d.plan.primitives[a].size(), 1u);
    EXPECT_EQ(d.plan.primitives[a][0].kind, coordination::PrimitiveKind::kAct);
    EXPECT_NEAR(d.plan.primitives[a][0].t_end_s, d.trajectory.duration_s(), 1e-9);
  }
  // The right gripper lets the block go (34 mm) after holding it at 24 mm.
  const std::vector<double>& opening = d.trajectory.gripper_opening_m[robot::Index(Arm::kRight)];
  EXPECT_EQ(opening.back(), 0.034);
}

TEST(PlaceInCooker, FailsWhenTheLidIsNotLifted) {
  DemonstratorOptions options;
  options.gripper_never_closes = Arm::kLeft;
  const Recorded r = Record("place_in_cooker", options);
  ASSERT_TRUE(r.result.ok()) << r.result.message;
  EXPECT_FALSE(r.outcome.success);
  // The lid stays on the cooker, and the block comes down on it instead of into the well.
  EXPECT_FALSE(Find(r.outcome, "above(lid)").ok);
  const Measurement& inside = Find(r.outcome, "inside(block, cooker)");
  EXPECT_FALSE(inside.ok) << inside.detail;
  EXPECT_GT(inside.value, kBlockOnTheRimM);
}

// 5 mm across the right gripper's pads (R's y at the demo pose) is beyond the 3 mm clearance
// (measured: 4 mm succeeds, 5 mm leaves the block jammed 35 mm up in the well's mouth).
TEST(PlaceInCooker, FailsWithTheBlockFiveMillimetresOff) {
  DemonstratorOptions options;
  options.offset_arm = Arm::kRight;
  options.target_offset_m = Eigen::Vector3d(0.0, 0.005, 0.0);
  const Recorded r = Record("place_in_cooker", options);
  ASSERT_TRUE(r.result.ok()) << r.result.message;
  EXPECT_FALSE(r.outcome.success);
  EXPECT_TRUE(Find(r.outcome, "above(lid)").ok);  // The left arm did its part.
  const Measurement& inside = Find(r.outcome, "inside(block, cooker)");
  EXPECT_FALSE(inside.ok) << inside.detail;
  EXPECT_GT(inside.value, kBlockOnTheRimM);
}

// ---------------------------------------------------------------------------------------------
// uncover_scissor

class UncoverScissorDemo : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    recorded_ = new Recorded(Record("uncover_scissor"));
  }
  static void TearDownTestSuite() { delete recorded_; }
  static Recorded* recorded_;
};
Recorded* UncoverScissorDemo::recorded_ = nullptr;

TEST_F(UncoverScissorDemo, SucceedsWithTheCoverOffAndTheScissorsInPlace) {
  const Recorded& r = *recorded_;
  ASSERT_TRUE(r.result.ok()) << r.result.message;
  EXPECT_TRUE(r.outcome.success) << r.outcome.reason;
  EXPECT_NEAR(r.outcome.held_s, r.task.success.hold_s, 1e-9);
  EXPECT_GT(Find(r.outcome, "apart(sleeve, scissors)").value, kCoverPulledOffM);
  // The mat's origin is where the scissors' pivot lay.
  EXPECT_LT(PointIn(*r.world, "scissors", "mat").head<2>().norm(), kHeldScissorsMoveM);
  ExpectTaskObjectVisible(r);
}

TEST_F(UncoverScissorDemo, LeftStabilizesWhileRightActs) {
  const demo::Demonstration& d = recorded_->result.demonstration;
  ASSERT_NO_THROW(d.plan.Validate());
  const auto& left = d.plan.primitives[robot::Index(Arm::kLeft)];
  const auto& right = d.plan.primitives[robot::Index(Arm::kRight)];
  ASSERT_EQ(left.size(), 1u);
  ASSERT_EQ(right.size(), 1u);
  EXPECT_EQ(left[0].kind, coordination::PrimitiveKind::kStabilize);
  EXPECT_EQ(right[0].kind, coordination::PrimitiveKind::kAct);
  // Pregrasp (free motion, open), grasp (linear, then closed).
  ASSERT_EQ(left[0].key_poses.size(), 2u);
  EXPECT_FALSE(left[0].key_poses[0].linear);
  EXPECT_TRUE(left[0].key_poses[1].linear);
  EXPECT_EQ(left[0].key_poses[1].gripper_opening_m, 0.0);
}

TEST(UncoverScissor, FailsWithoutTheStabilizingGrasp) {
  DemonstratorOptions options;
  options.gripper_never_closes = Arm::kLeft;
  const Recorded r = Record("uncover_scissor", options);
  ASSERT_TRUE(r.result.ok()) << r.result.message;
  EXPECT_FALSE(r.outcome.success);
  // The cover drags the unheld scissors along: they leave their place on the mat, and the
  // cover is still on their blades.
  const Measurement& inside = Find(r.outcome, "inside(scissors, mat)");
  EXPECT_FALSE(inside.ok) << inside.detail;
  EXPECT_GT(PointIn(*r.world, "scissors", "mat").head<2>().norm(), kDraggedScissorsMoveM);
  EXPECT_FALSE(Find(r.outcome, "apart(sleeve, scissors)").ok);
}

// 1 cm across the cover (R's x at the demo pose) lands a pad on its top: the grasp slips and
// the cover stays on the blades (measured: 6 mm still succeeds).
TEST(UncoverScissor, FailsWhenTheGraspMissesTheCoverByOneCentimetre) {
  DemonstratorOptions options;
  options.offset_arm = Arm::kRight;
  options.target_offset_m = Eigen::Vector3d(0.01, 0.0, 0.0);
  const Recorded r = Record("uncover_scissor", options);
  ASSERT_TRUE(r.result.ok()) << r.result.message;
  EXPECT_FALSE(r.outcome.success);
  const Measurement& apart = Find(r.outcome, "apart(sleeve, scissors)");
  EXPECT_FALSE(apart.ok) << apart.detail;
}

// The demonstrator uses ground truth, so its demos succeed at a test placement too (seed 3:
// yaw -46 deg, the hardest of seeds 0..12 for the first two tasks).
TEST(NewTasks, DemosSucceedAtATestPlacement) {
  for (const char* name : {"place_in_cooker", "uncover_scissor"}) {
    SCOPED_TRACE(name);
    const Recorded r = Record(name, {}, /*placement_seed=*/3);
    ASSERT_TRUE(r.result.ok()) << r.result.message;
    EXPECT_TRUE(r.outcome.success) << r.outcome.reason;
  }
}

}  // namespace
}  // namespace odil::tasks
