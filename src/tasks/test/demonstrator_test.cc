// The scripted demonstrator in simulation: the scripted demos succeed (each task's predicate
// holds afterwards), scripted mistakes fail it, and the record holds only what a real
// demonstration yields.

#include "odil/tasks/demonstrator.h"

#include <gtest/gtest.h>

#include <opencv2/core.hpp>

#include "odil/kinematics/arm_model.h"
#include "odil/tasks/checked_demonstration.h"
#include "odil/tasks/evaluator.h"
#include "odil/tasks/test_placement.h"

namespace odil::tasks {
namespace {

using geometry::Pose;
using robot::Arm;

// FK of the same joint vector by the same model: only round-off differs.
constexpr double kFkTolerance = 1e-12;
// The servo settles to well under a millimetre at the bottleneck (docs/robot.md: 2 mrad in
// 1 s); 2 mm is 10x the ~0.2 mm measured.
constexpr double kBottleneckReachedM = 2e-3;
// A bottleneck image must show the task object: at least this many mask pixels (the rack and
// sharpener cover 10^4 - 10^5 pixels in the wrist image, 10^3 - 10^4 in the global one).
constexpr int kMinMaskPixels = 300;

struct Recorded {
  TaskSpec task;
  std::unique_ptr<sim::World> world;
  DemonstratorResult result;
  Outcome outcome;
  CheckedDemonstration checked;  ///< As `odil demo` and `odil task check` see it.
  Pose X_RO_demo;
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
  r.X_RO_demo = r.world->ObjectPose(r.task.task_object);
  const StartPoses start = RecordStartPoses(*r.world, r.task.success);
  r.checked = DemonstrateAndCheck(*r.world, r.task, options);
  r.result = r.checked.recorded;
  // A script that stopped early is not evaluated by DemonstrateAndCheck; its tests look at
  // the predicate all the same.
  r.outcome = r.checked.evaluated ? r.checked.verdict : Evaluate(*r.world, r.task, &start);
  return r;
}

void ExpectOnlyWhatARealDemoYields(const Recorded& r) {
  const demo::Demonstration& d = r.result.demonstration;
  const sim::World& world = *r.world;
  EXPECT_EQ(d.task, r.task.name);
  EXPECT_EQ(d.servo_arm, r.task.servo_arm);
  // X_RB: forward kinematics of the measured bottleneck joints, at the declared bottleneck.
  const kinematics::ArmModel model =
      kinematics::ArmModel::FromDescription(world.robot_description(), d.servo_arm);
  EXPECT_TRUE(d.X_RB.isApprox(model.TcpPose(d.bottleneck_state.q(d.servo_arm)), kFkTolerance,
                              kFkTolerance));
  EXPECT_LT(geometry::TranslationDistance(d.X_RB, r.X_RO_demo * r.task.X_OB), kBottleneckReachedM);
  // Views: the calibrated (believed) extrinsics, never the true ones; the object visible.
  for (const demo::BottleneckView* view : {&d.global, &d.wrist}) {
    SCOPED_TRACE(view->camera);
    const int index = world.CameraIndex(view->camera);
    ASSERT_GE(index, 0);
    EXPECT_TRUE(view->X_extrinsics.isApprox(world.calibrated_extrinsics(index), 0.0, 0.0));
    EXPECT_FALSE(view->X_extrinsics.isApprox(world.TrueCameraExtrinsics(index), 1e-6, 1e-6));
    const camera::Intrinsics K = world.camera_intrinsics(index);
    ASSERT_EQ(view->frame.rgb.cols, K.width);
    ASSERT_EQ(view->frame.rgb.rows, K.height);
    ASSERT_EQ(view->frame.depth_m.size(), view->frame.rgb.size());
    ASSERT_EQ(view->mask.size(), view->frame.rgb.size());
    EXPECT_GT(cv::countNonZero(view->mask), kMinMaskPixels);
  }
  EXPECT_EQ(d.global.camera, "global");
  EXPECT_EQ(world.camera_mount(world.CameraIndex(d.wrist.camera)), robot::CameraMount::kEyeInHand);
  // The trajectory starts at the bottleneck and is sampled at the control period.
  ASSERT_NO_THROW(d.trajectory.Validate());
  ASSERT_GT(d.trajectory.size(), 10u);
  for (int a = 0; a < robot::kNumArms; ++a) {
    EXPECT_EQ(d.trajectory.q_rad[a][0], d.bottleneck_state.position_rad[a]);
  }
  const double period_s = world.options().control_period_s;
  for (size_t i = 1; i < d.trajectory.size(); ++i) {
    ASSERT_NEAR(d.trajectory.t_s[i] - d.trajectory.t_s[i - 1], period_s, 1e-9) << "sample " << i;
  }
  ASSERT_NO_THROW(d.plan.Validate());
  EXPECT_EQ(d.plan.paradigm, r.task.paradigm);
}

class LiftRackDemo : public ::testing::Test {
 protected:
  static void SetUpTestSuite() { recorded_ = new Recorded(Record("lift_rack")); }
  static void TearDownTestSuite() { delete recorded_; }
  static Recorded* recorded_;
};
Recorded* LiftRackDemo::recorded_ = nullptr;

TEST_F(LiftRackDemo, SucceedsInSimulation) {
  ASSERT_TRUE(recorded_->result.ok()) << recorded_->result.message;
  EXPECT_TRUE(recorded_->outcome.success) << recorded_->outcome.reason;
  EXPECT_NEAR(recorded_->outcome.held_s, recorded_->task.success.hold_s, 1e-9);
  EXPECT_TRUE(recorded_->checked.achieved());
  EXPECT_FALSE(recorded_->checked.broken());
  EXPECT_EQ(recorded_->checked.Why("lift_rack"), "");
}

TEST_F(LiftRackDemo, RecordsOnlyWhatARealDemoYields) {
  ASSERT_TRUE(recorded_->result.ok()) << recorded_->result.message;
  ExpectOnlyWhatARealDemoYields(*recorded_);
}

TEST_F(LiftRackDemo, BothArmsActOverTheWholeDemo) {
  const demo::Demonstration& d = recorded_->result.demonstration;
  for (int a = 0; a < robot::kNumArms; ++a) {
    ASSERT_EQ(d.plan.primitives[a].size(), 1u);
    const coordination::Primitive& p = d.plan.primitives[a][0];
    EXPECT_EQ(p.kind, coordination::PrimitiveKind::kAct);
    EXPECT_EQ(p.t_begin_s, 0.0);
    EXPECT_NEAR(p.t_end_s, d.trajectory.duration_s(), 1e-9);
    // The gripper command opens to the scripted 34 mm, then closes.
    const std::vector<double>& opening = d.trajectory.gripper_opening_m[a];
    EXPECT_NE(std::find(opening.begin(), opening.end(), 0.034), opening.end());
    EXPECT_EQ(opening.back(), 0.0);
  }
}

TEST(LiftRack, FailsWhenOneGripperDoesNotClose) {
  DemonstratorOptions options;
  options.gripper_never_closes = Arm::kRight;
  const Recorded r = Record("lift_rack", options);
  ASSERT_TRUE(r.result.ok()) << r.result.message;
  EXPECT_FALSE(r.outcome.success);
  // What `odil demo` refuses it with: the predicate's verdict, not a broken world.
  EXPECT_TRUE(r.checked.evaluated);
  EXPECT_FALSE(r.checked.broken()) << r.checked.physics_problem << r.checked.arm_collision;
  EXPECT_FALSE(r.checked.achieved());
  const std::string why = r.checked.Why("lift_rack");
  EXPECT_EQ(why.rfind("the demonstration of lift_rack did not achieve the task: ", 0), 0u) << why;
  EXPECT_NE(why.find(r.outcome.reason), std::string::npos) << why;
  // Lifted by the left handle alone the rack hangs tilted with its right end on the table.
  ASSERT_EQ(r.outcome.measurements.size(), 2u);
  EXPECT_FALSE(r.outcome.measurements[1].ok) << r.outcome.measurements[1].detail;
  // The record shows the right gripper's command never narrowing onto the 12 mm fin.
  const std::vector<double>& opening =
      r.result.demonstration.trajectory.gripper_opening_m[robot::Index(Arm::kRight)];
  EXPECT_GE(*std::min_element(opening.begin(), opening.end()), 0.034);
}

class InsertPencilDemo : public ::testing::Test {
 protected:
  static void SetUpTestSuite() { recorded_ = new Recorded(Record("insert_pencil")); }
  static void TearDownTestSuite() { delete recorded_; }
  static Recorded* recorded_;
};
Recorded* InsertPencilDemo::recorded_ = nullptr;

TEST_F(InsertPencilDemo, SucceedsInSimulation) {
  ASSERT_TRUE(recorded_->result.ok()) << recorded_->result.message;
  EXPECT_TRUE(recorded_->outcome.success) << recorded_->outcome.reason;
}

TEST_F(InsertPencilDemo, RecordsOnlyWhatARealDemoYields) {
  ASSERT_TRUE(recorded_->result.ok()) << recorded_->result.message;
  ExpectOnlyWhatARealDemoYields(*recorded_);
}

TEST_F(InsertPencilDemo, LeftStabilizesWithKeyPosesWhileRightActs) {
  const demo::Demonstration& d = recorded_->result.demonstration;
  const auto& left = d.plan.primitives[robot::Index(Arm::kLeft)];
  const auto& right = d.plan.primitives[robot::Index(Arm::kRight)];
  ASSERT_EQ(left.size(), 1u);
  ASSERT_EQ(right.size(), 1u);
  EXPECT_EQ(left[0].kind, coordination::PrimitiveKind::kStabilize);
  EXPECT_EQ(right[0].kind, coordination::PrimitiveKind::kAct);
  // Pregrasp (free motion, open), grasp (linear, then closed), lift (linear, held closed).
  ASSERT_EQ(left[0].key_poses.size(), 3u);
  EXPECT_FALSE(left[0].key_poses[0].linear);
  EXPECT_EQ(left[0].key_poses[0].gripper_opening_m, 0.046);
  EXPECT_TRUE(left[0].key_poses[1].linear);
  EXPECT_EQ(left[0].key_poses[1].gripper_opening_m, 0.0);
  for (const coordination::KeyPose& key : left[0].key_poses) {
    EXPECT_EQ(key.frame, coordination::KeyPoseFrame::kObject);
  }
  // The grasp key pose is where the script put the TCP (FK of the measured joints).
  const MoveSpec& grasp = *recorded_->task.script[1].arms[robot::Index(Arm::kLeft)]->move;
  EXPECT_LT(
      geometry::TranslationDistance(left[0].key_poses[1].X_RE, recorded_->X_RO_demo * grasp.X_FE),
      kBottleneckReachedM);
  // The lift key pose is 6 cm above the grasp.
  EXPECT_NEAR(
      left[0].key_poses[2].X_RE.translation().z() - left[0].key_poses[1].X_RE.translation().z(),
      0.06, kBottleneckReachedM);
}

TEST(InsertPencil, FailsWithThePencilOneCentimetreOff) {
  DemonstratorOptions options;
  options.offset_arm = Arm::kRight;
  options.target_offset_m = Eigen::Vector3d(0.01, 0.0, 0.0);
  const Recorded r = Record("insert_pencil", options);
  ASSERT_TRUE(r.result.ok()) << r.result.message;
  EXPECT_FALSE(r.outcome.success);
  ASSERT_FALSE(r.outcome.measurements.empty());
  EXPECT_FALSE(r.outcome.measurements[0].ok) << r.outcome.measurements[0].detail;
  // The body stops on the rim: the tip's end is far above the required depth.
  EXPECT_GT(r.outcome.measurements[0].value, 0.01);
}

TEST(InsertPencil, FailsWithoutTheStabilizingGrasp) {
  DemonstratorOptions options;
  options.gripper_never_closes = Arm::kLeft;
  const Recorded r = Record("insert_pencil", options);
  ASSERT_TRUE(r.result.ok()) << r.result.message;
  EXPECT_FALSE(r.outcome.success);
  EXPECT_NE(r.outcome.reason.find("above(sharpener)"), std::string::npos) << r.outcome.reason;
}

// The demonstrator uses ground truth, so its demos succeed at test placements too: a check that
// the scripts are not tuned to one pose (the -46 deg yaw of seed 3 is the hardest of 0..12).
// Issue 22's latency sweep: a frame shows the world its age before it is read, so with an age
// above the bottleneck settle (0.5 s) the demo's bottleneck images showed the arm still moving
// there (1 s: 29 mm off). They are read again once they can show the arm at rest; with the
// default ages the first frames already do, and the demo is as before.
TEST(Demonstrator, BottleneckImagesShowTheArmAtRestWhateverTheFrameAge) {
  const TaskSpec task = LoadTask("lift_rack");
  auto bottleneck_stamps = [&](double global_age_s, double wrist_age_s) {
    sim::WorldOptions options;
    options.seed = 5;
    options.reality.timing.global_frame_age_s = global_age_s;
    options.reality.timing.wrist_frame_age_s = wrist_age_s;
    auto world = MakeWorld(task, options);
    const DemonstratorResult r = RecordDemonstration(*world, task);
    EXPECT_TRUE(r.ok()) << r.message;
    return std::make_pair(r.demonstration.global.frame.stamp_s,
                          r.demonstration.wrist.frame.stamp_s);
  };
  // Age 0: the frames show the capture instant, the settle (0.5 s) after the arm arrived.
  const auto [read_s, read_wrist_s] = bottleneck_stamps(0.0, 0.0);
  EXPECT_EQ(read_s, read_wrist_s);
  const double arrived_s = read_s - 0.5;
  // The default ages (0.1 s, 0.07 s) keep the first frames: each shows the capture instant
  // minus its age.
  const sim::TimingRealism defaults;
  const auto [old_global_s, old_wrist_s] =
      bottleneck_stamps(defaults.global_frame_age_s, defaults.wrist_frame_age_s);
  EXPECT_NEAR(old_global_s, read_s - defaults.global_frame_age_s, 1e-9);
  EXPECT_NEAR(old_wrist_s, read_s - defaults.wrist_frame_age_s, 1e-9);
  // A 1 s age: read again later, the frames show the arm 0.35 s or more after it arrived
  // (before: arrived_s - 0.5, the arm still moving).
  const auto [late_global_s, late_wrist_s] = bottleneck_stamps(1.0, 1.0);
  EXPECT_GE(late_global_s, arrived_s + 0.35 - 1e-9);
  EXPECT_GE(late_wrist_s, arrived_s + 0.35 - 1e-9);
  EXPECT_LT(late_global_s, arrived_s + 0.35 + 0.1 + 1e-9);  // Within a control period.
}

TEST(Demonstrator, SucceedsAtATestPlacement) {
  for (const char* name : {"lift_rack", "insert_pencil"}) {
    SCOPED_TRACE(name);
    const Recorded r = Record(name, {}, /*placement_seed=*/3);
    ASSERT_TRUE(r.result.ok()) << r.result.message;
    EXPECT_TRUE(r.outcome.success) << r.outcome.reason;
  }
}

TEST(Demonstrator, MoveTcpLinearReachesTheTargetOrSaysWhyNot) {
  const TaskSpec task = LoadTask("lift_rack");
  sim::WorldOptions options;
  options.sensor_noise = false;
  const auto world = MakeWorld(task, options);
  const Pose X_RE_start = world->TcpPoseInRobot(Arm::kLeft);
  const Pose X_RE_target = Pose::FromTranslation(Eigen::Vector3d(0.03, -0.05, -0.08)) * X_RE_start;
  std::string message;
  ASSERT_TRUE(MoveTcpLinear(*world, Arm::kLeft, X_RE_target, 0.1, 0.5, &message)) << message;
  EXPECT_LT(geometry::TranslationDistance(world->TcpPoseInRobot(Arm::kLeft), X_RE_target),
            kBottleneckReachedM);
  // 2 m away is beyond the arm's reach (about 0.6 m from the shoulder).
  const Pose far = Pose::FromTranslation(Eigen::Vector3d(2.0, 0.0, 0.0)) * X_RE_start;
  EXPECT_FALSE(MoveTcpLinear(*world, Arm::kLeft, far, 1.0, 0.0, &message));
  EXPECT_NE(message.find("cannot reach"), std::string::npos) << message;
}

}  // namespace
}  // namespace odil::tasks
