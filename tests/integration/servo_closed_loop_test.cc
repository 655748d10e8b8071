// The three-stage servo in closed loop on the simulated world (default scene, its textured box
// as the task object): a bottleneck is captured, the box is moved, and the servo has to bring
// the wrist camera's arm back to the box-relative bottleneck using only the interfaces
// (SimRobot, SimCamera: noisy frames, calibrated extrinsics with the default calibration
// error). Ground truth is read only to set up and to check.

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <functional>
#include <memory>
#include <optional>

#include "odil/geometry/pose.h"
#include "odil/geometry/so3.h"
#include "odil/kinematics/arm_model.h"
#include "odil/kinematics/ik.h"
#include "odil/robot/description.h"
#include "odil/servo/servo_runner.h"
#include "odil/servo/three_stage_servo.h"
#include "odil/sim/scene.h"
#include "odil/sim/sim_robot.h"
#include "odil/sim/world.h"

namespace odil::servo {
namespace {

using geometry::Pose;
constexpr robot::Arm kServoArm = robot::Arm::kRight;
constexpr int kGlobal = 0;
constexpr int kWrist = 1;

// What a demonstration gives the servo, captured in `world` with the right arm at the
// bottleneck: ~22 cm above and in front of the box, looking at it.
struct Bottleneck {
  BottleneckViews views;
  Pose X_RO_demo;
  robot::ArmJoints q;
};

robot::ArmJoints SolveIk(const kinematics::ArmModel& model, const Pose& X_RE,
                         const robot::ArmJoints& seed) {
  kinematics::IkOptions options;
  options.timeout_s = 0.5;
  const kinematics::IkResult ik = kinematics::IkSolver(model).Solve(X_RE, seed, options);
  EXPECT_TRUE(ik.ok()) << "IK failed for the TCP pose at " << X_RE.translation().transpose()
                       << ": " << ik.message;
  return ik.q;
}

void SettleArm(sim::World& world, const robot::ArmJoints& q) {
  world.ResetArm(kServoArm, q);
  world.SetArmTarget(kServoArm, q);
  world.Advance(0.3);
}

Bottleneck CaptureBottleneck(sim::World& world, const kinematics::ArmModel& model) {
  Bottleneck b;
  b.X_RO_demo = world.ObjectPose("box");
  const Eigen::Vector3d box = b.X_RO_demo.translation() + Eigen::Vector3d(0, 0, 0.03);
  const Pose X_RCw = sim::LookAt(box + Eigen::Vector3d(-0.10, 0.0, 0.20), box);
  const Pose X_RE = X_RCw * world.TrueCameraExtrinsics(kWrist).inverse();
  b.q = SolveIk(model, X_RE, model.home());
  SettleArm(world, b.q);
  const sim::Capture global = world.CaptureCamera(kGlobal, /*with_labels=*/true);
  const sim::Capture wrist = world.CaptureCamera(kWrist, /*with_labels=*/true);
  b.views.servo_arm = kServoArm;
  // X_RB from forward kinematics of the measured joints, as a real demonstration records it.
  b.views.X_RB = model.TcpPose(world.joint_state().q(kServoArm));
  b.views.global_frame = global.frame;
  b.views.global_mask = global.task_mask;
  b.views.X_RCg = world.calibrated_extrinsics(kGlobal);
  b.views.wrist_frame = wrist.frame;
  b.views.wrist_mask = wrist.task_mask;
  b.views.X_ECw = world.calibrated_extrinsics(kWrist);
  return b;
}

struct Outcome {
  ServoRunResult run;
  double error_m = 0.0;
  double error_rad = 0.0;
};

// The box's pose after sliding it by (dx, dy) and turning it about its own vertical axis.
Pose MovedBox(const Pose& X_RO, double dx_m, double dy_m, double yaw_rad) {
  return Pose(X_RO.rotation() * geometry::RotZ(yaw_rad),
              X_RO.translation() + Eigen::Vector3d(dx_m, dy_m, 0.0));
}

// Places the box (settled) and returns its pose as it came to rest.
Pose PlaceBox(sim::World& world, const Pose& X_RO) {
  world.SetObjectPose("box", X_RO);
  world.Advance(0.2);
  return world.ObjectPose("box");
}

void PrintRun(const ServoRunResult& run) {
  const bool verbose = std::getenv("ODIL_SERVO_VERBOSE") != nullptr;
  for (std::size_t i = 0; i < run.steps.size(); ++i) {
    const StepRecord& s = run.steps[i];
    if (!s.event.empty()) {
      std::printf("  t=%5.1f %-9s %s\n", s.t_s, ToString(s.stage), s.event.c_str());
    } else if (verbose && i % 5 == 0) {
      std::printf("  t=%5.1f %-9s e %.4f %.4f inl %d/%d |V| %.4f %.4f  %.0f ms\n", s.t_s,
                  ToString(s.stage), s.error_translation_m, s.error_rotation_rad,
                  s.wrist_inliers, s.wrist_matches, s.V_RE.head<3>().norm(),
                  s.V_RE.tail<3>().norm(), s.compute_ms);
    }
  }
}

// Moves the box to `X_RO_test`, starts the arm `start_offset` (in the TCP frame) away from the
// true test bottleneck and runs the servo. `during(record)` may change the world mid-run and
// return the box's new pose (then the true bottleneck follows it). Errors of the true TCP
// against the true test bottleneck X_RBt = X_RO_test X_RO_demo⁻¹ X_RB.
Outcome MoveAndServo(
    sim::World& world, const kinematics::ArmModel& model, const Bottleneck& b,
    const Pose& X_RO_test_requested, const Pose& start_offset,
    const ThreeStageServoOptions& options,
    const std::function<std::optional<Pose>(const StepRecord&)>& during = nullptr) {
  SettleArm(world, model.home());  // Out of the way, so that the box lands on free table.
  Pose X_RO_test = PlaceBox(world, X_RO_test_requested);
  SettleArm(world, SolveIk(model, X_RO_test * b.X_RO_demo.inverse() * b.views.X_RB * start_offset,
                           b.q));

  ThreeStageServo servo(b.views, model, options);
  sim::SimRobot robot(&world);
  sim::SimCamera global(&world, kGlobal);
  sim::SimCamera wrist(&world, kWrist);
  ServoRunOptions run_options;
  if (during) {
    run_options.on_step = [&](const StepRecord& record, const camera::RgbdFrame*,
                              const camera::RgbdFrame*) {
      if (const std::optional<Pose> moved = during(record)) X_RO_test = *moved;
    };
  }
  Outcome outcome;
  outcome.run = RunServo(servo, robot, global, wrist, run_options);
  const Pose X_RBt_true = X_RO_test * b.X_RO_demo.inverse() * b.views.X_RB;
  const Pose X_RE_true = world.TcpPoseInRobot(kServoArm);
  outcome.error_m = geometry::TranslationDistance(X_RE_true, X_RBt_true);
  outcome.error_rad = geometry::RotationDistance(X_RE_true, X_RBt_true);
  PrintRun(outcome.run);
  std::printf("  %s after %.1f s: error %.2f mm / %.3f deg\n",
              outcome.run.converged ? "converged" : "FAILED", outcome.run.duration_s,
              1e3 * outcome.error_m, outcome.error_rad * 180.0 / M_PI);
  return outcome;
}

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
  const Outcome o = MoveAndServo(*world_, *model_, *bottleneck_,
                                 MovedBox(bottleneck_->X_RO_demo, 0.04, 0.045, 25.0 * M_PI / 180.0),
                                 start, ThreeStageServoOptions{});
  ASSERT_TRUE(o.run.converged) << o.run.failure_reason;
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
