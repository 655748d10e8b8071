// The three-stage servo in closed loop on the simulated world (default scene, its textured box
// as the task object): a bottleneck is captured, the box is moved, and the servo has to bring
// the wrist camera's arm back to the box-relative bottleneck using only the interfaces
// (SimRobot, SimCamera: noisy frames, calibrated extrinsics with the default calibration
// error). Ground truth is read only to set up and to check.

#include <gtest/gtest.h>

#include <cmath>
#include <memory>
#include <optional>
#include <string>

#include "closed_loop_fixture.h"
#include "odil/geometry/pose.h"
#include "odil/geometry/so3.h"
#include "odil/kinematics/arm_model.h"
#include "odil/robot/description.h"
#include "odil/servo/servo_runner.h"
#include "odil/servo/three_stage_servo.h"
#include "odil/sim/scene.h"
#include "odil/sim/sim_robot.h"
#include "odil/sim/world.h"

namespace odil::servo {
namespace {

using geometry::Pose;
using closed_loop::Bottleneck;
using closed_loop::CaptureBottleneck;
using closed_loop::kGlobal;
using closed_loop::kServoArm;
using closed_loop::kWrist;
using closed_loop::MovedBox;
using closed_loop::MoveAndServo;
using closed_loop::Outcome;
using closed_loop::PlaceBox;
using closed_loop::PrintRun;
using closed_loop::SettleArm;

class ServoClosedLoop : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    sim::WorldOptions options;
    options.seed = 11;
    world_ = std::make_unique<sim::World>(robot::DefaultRobotDescription(),
                                          sim::LoadScene("default"), options);
    model_ = std::make_unique<kinematics::ArmModel>(
        kinematics::ArmModel::FromDescription(robot::DefaultRobotDescription(), kServoArm));
    bottleneck_ = std::make_unique<Bottleneck>(CaptureBottleneck(*world_, *model_));
  }
  static void TearDownTestSuite() {
    bottleneck_.reset();
    model_.reset();
    world_.reset();
  }
  static std::unique_ptr<sim::World> world_;
  static std::unique_ptr<kinematics::ArmModel> model_;
  static std::unique_ptr<Bottleneck> bottleneck_;
};
std::unique_ptr<sim::World> ServoClosedLoop::world_;
std::unique_ptr<kinematics::ArmModel> ServoClosedLoop::model_;
std::unique_ptr<Bottleneck> ServoClosedLoop::bottleneck_;

TEST_F(ServoClosedLoop, ConvergesFromAMovedObjectIn4Dof) {
  // 6 cm slide and 25° turn of the box; the arm starts 8 cm back along its approach axis and
  // 5 cm aside of the new bottleneck, turned by 15°.
  const Pose start(geometry::RotZ(15.0 * M_PI / 180.0), Eigen::Vector3d(0.05, 0.0, -0.08));
  const ThreeStageServoOptions options;
  const ThreeStageServo* servo = nullptr;
  int kept_at_stage2_entry = -1;  // The filter's measurements after the step that starts stage 2.
  const Outcome o = MoveAndRun(
      *world_, *model_, *bottleneck_,
      MovedBox(bottleneck_->X_RO_demo, 0.04, 0.045, 25.0 * M_PI / 180.0),
      [&](const Pose& X_RBt) { return X_RBt * start; },
      [&]() -> std::unique_ptr<VisualServo> {
        auto made = std::make_unique<ThreeStageServo>(bottleneck_->views, *model_, options);
        servo = made.get();
        return made;
      },
      [&](const StepRecord& record) -> std::optional<Pose> {
        if (kept_at_stage2_entry < 0 && record.stage == Stage::kStage2) {
          kept_at_stage2_entry = servo->ukf().history_size();
        }
        return std::nullopt;
      });
  ASSERT_TRUE(o.run.converged) << o.run.failure_reason;
  // Each frame of the stability window is fused once: the last one, the entry step's own, by
  // the stage-2 step rather than a second time with the window.
  EXPECT_EQ(kept_at_stage2_entry, options.stability_window);
  // All three stages ran, in order.
  ASSERT_GE(o.run.stages.size(), 4u);
  EXPECT_EQ(o.run.stages[0].stage, Stage::kStage1);
  EXPECT_EQ(o.run.stages[1].stage, Stage::kStage2);
  EXPECT_EQ(o.run.stages[2].stage, Stage::kStage3);
  EXPECT_EQ(o.run.stages.back().stage, Stage::kConverged);
  // The goal is 1 mm / 0.2° (median over the task benchmark); one run gets some slack.
  EXPECT_LT(o.error_m, 0.002);
  EXPECT_LT(o.error_rad, 0.4 * M_PI / 180.0);
}

TEST_F(ServoClosedLoop, ReinitialisesWhenTheObjectMovesMidRun) {
  // Once the servo is in stage 2 or 3, the box is slid another 5 cm and turned by 20°: the
  // global camera's re-check must send the servo back to stage 1, and it must converge to the
  // box's new bottleneck.
  const Pose X_RO_first = MovedBox(bottleneck_->X_RO_demo, -0.03, 0.03, -15.0 * M_PI / 180.0);
  bool moved = false;
  bool restarted = false;
  const Outcome o = MoveAndServo(
      *world_, *model_, *bottleneck_, X_RO_first,
      Pose(geometry::RotZ(0.0), Eigen::Vector3d(0.0, 0.0, -0.05)), ThreeStageServoOptions{},
      [&](const StepRecord& record) -> std::optional<Pose> {
        if (moved && record.stage == Stage::kStage1) restarted = true;
        if (moved || record.stage == Stage::kStage1) return std::nullopt;
        moved = true;
        return PlaceBox(*world_, MovedBox(world_->ObjectPose("box"), 0.05, -0.02,
                                          20.0 * M_PI / 180.0));
      });
  EXPECT_TRUE(moved);
  EXPECT_TRUE(restarted) << "the servo never went back to stage 1 after the box moved";
  ASSERT_TRUE(o.run.converged) << o.run.failure_reason;
  EXPECT_LT(o.error_m, 0.003);
  EXPECT_LT(o.error_rad, 0.5 * M_PI / 180.0);
}

int CountEvents(const ServoRunResult& run, const std::string& text) {
  int n = 0;
  for (const StepRecord& s : run.steps) n += s.event.find(text) != std::string::npos ? 1 : 0;
  return n;
}

TEST_F(ServoClosedLoop, ARefusedRegistrationIsTriedAsATentativePriorForTheWristCamera) {
  // The registration gates are set so that the (right) pose is always refused: without
  // tentative priors the servo gives up after max_global_failures frames; with them it takes
  // the refused pose, the wrist camera confirms it, and the servo converges.
  const Pose X_RO = MovedBox(bottleneck_->X_RO_demo, 0.03, -0.03, 15.0 * M_PI / 180.0);
  const Pose start(geometry::RotZ(0.0), Eigen::Vector3d(0.0, 0.0, -0.05));
  ThreeStageServoOptions strict;
  strict.registration.min_fitness = 0.999;
  strict.registration.occlusion_aware_fitness = false;
  strict.tentative_after_refusals = 0;
  const Outcome refused = MoveAndServo(*world_, *model_, *bottleneck_, X_RO, start, strict);
  EXPECT_FALSE(refused.run.converged);
  EXPECT_NE(refused.run.failure_reason.find("global camera"), std::string::npos)
      << refused.run.failure_reason;

  ThreeStageServoOptions tentative = strict;
  tentative.tentative_after_refusals = 2;
  const Outcome o = MoveAndServo(*world_, *model_, *bottleneck_, X_RO, start, tentative);
  ASSERT_TRUE(o.run.converged) << o.run.failure_reason;
  EXPECT_EQ(CountEvents(o.run, "tentative prior"), 1);
  EXPECT_LT(o.error_m, 0.003);
}

TEST_F(ServoClosedLoop, APriorTheWristCameraDidNotConfirmIsNotTriedAgain) {
  // The wrist camera can never become stable (an unreachable inlier count): at the prior the
  // servo re-runs stage 1 once, and the same pose from the global camera is then skipped, so the
  // servo fails naming that instead of driving to the same prior max_stage1_reruns times.
  const Pose X_RO = MovedBox(bottleneck_->X_RO_demo, -0.02, 0.03, -10.0 * M_PI / 180.0);
  ThreeStageServoOptions options;
  options.stage2_min_inliers = 100000;
  options.tentative_after_refusals = 0;
  const Outcome o = MoveAndServo(*world_, *model_, *bottleneck_, X_RO,
                                 Pose(geometry::RotZ(0.0), Eigen::Vector3d(0.0, 0.0, -0.04)),
                                 options);
  EXPECT_FALSE(o.run.converged);
  EXPECT_EQ(CountEvents(o.run, "re-running stage 1"), 1);
  EXPECT_NE(o.run.failure_reason.find("already rejected by the wrist camera"), std::string::npos)
      << o.run.failure_reason;
}

TEST_F(ServoClosedLoop, FailsWithAReasonWhenTheObjectIsGone) {
  // The box is put far outside both cameras' views: the servo must not move towards a made-up
  // pose, and must fail naming the global camera.
  SettleArm(*world_, model_->home());
  PlaceBox(*world_, Pose(Eigen::Quaterniond::Identity(), Eigen::Vector3d(3.0, 3.0, 0.0)));
  SettleArm(*world_, bottleneck_->q);
  ThreeStageServo servo(bottleneck_->views, *model_);
  sim::SimRobot robot(world_.get());
  sim::SimCamera global(world_.get(), kGlobal);
  sim::SimCamera wrist(world_.get(), kWrist);
  const ServoRunResult run = RunServo(servo, robot, global, wrist);
  PrintRun(run);
  EXPECT_FALSE(run.converged);
  EXPECT_NE(run.failure_reason.find("global camera"), std::string::npos) << run.failure_reason;
  for (const StepRecord& s : run.steps) {
    EXPECT_EQ(s.V_RE, geometry::Vector6d::Zero()) << "moved at t = " << s.t_s;
  }
}

}  // namespace
}  // namespace odil::servo
