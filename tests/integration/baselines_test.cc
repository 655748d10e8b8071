// The paper's Table II baselines (Section IV-B) in closed loop on the simulated default scene,
// with the same demo capture, world seed, test pose, runner and error measure as ODIL's
// servo_closed_loop_test: FGR+ICP open loop from ODIL's start; DINOBot- and RoboTAP-style
// wrist-only servos from ~10 cm above the new bottleneck, as the paper initialised them.
// docs/baselines.md records the measured errors. Ground truth is read only to set up and check.

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <memory>

#include "closed_loop_fixture.h"
#include "odil/geometry/pose.h"
#include "odil/geometry/so3.h"
#include "odil/kinematics/arm_model.h"
#include "odil/robot/description.h"
#include "odil/servo/dinobot_servo.h"
#include "odil/servo/global_open_loop_servo.h"
#include "odil/servo/robotap_servo.h"
#include "odil/sim/scene.h"
#include "odil/sim/world.h"

namespace odil::servo {
namespace {

using closed_loop::Bottleneck;
using closed_loop::kGlobal;
using closed_loop::kServoArm;
using closed_loop::MovedBox;
using closed_loop::MoveAndRun;
using closed_loop::Outcome;
using geometry::Pose;

constexpr double kDeg = M_PI / 180.0;
// ODIL's closed-loop bound on the same scene (servo_closed_loop_test: 2 mm / 0.4°).
constexpr double kOdilBoundM = 0.002;
// Robot time the wrist-only baselines get (ODIL converges in ~12 s on this scene); bounds the
// test's wall time too.
constexpr double kWristTimeoutS = 30.0;

class Baselines : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    sim::WorldOptions options;
    options.seed = 11;  // The same world (calibration errors, noise) as ODIL's test.
    world_ = std::make_unique<sim::World>(robot::DefaultRobotDescription(),
                                          sim::LoadScene("default"), options);
    model_ = std::make_unique<kinematics::ArmModel>(
        kinematics::ArmModel::FromDescription(robot::DefaultRobotDescription(), kServoArm));
    bottleneck_ =
        std::make_unique<Bottleneck>(closed_loop::CaptureBottleneck(*world_, *model_));
  }
  static void TearDownTestSuite() {
    bottleneck_.reset();
    model_.reset();
    world_.reset();
  }
  // ODIL's 4-DoF test pose: the box slid by 6 cm and turned by 25°.
  static Pose TestBox() {
    return MovedBox(bottleneck_->X_RO_demo, 0.04, 0.045, 25.0 * kDeg);
  }
  // The baselines' start (Section IV-B: "we manually initialize the EE to approximately 10 cm
  // above the bottleneck"): 10 cm above the true test bottleneck in R, and, since a manual
  // placement is approximate, 1 cm aside and turned by 5° about the vertical.
  static Pose AboveBottleneck(const Pose& X_RBt) {
    const Pose lifted(geometry::RotZ(5.0 * kDeg) * X_RBt.rotation(),
                      X_RBt.translation() + Eigen::Vector3d(0.01, 0.0, 0.10));
    return lifted;
  }
  static std::unique_ptr<sim::World> world_;
  static std::unique_ptr<kinematics::ArmModel> model_;
  static std::unique_ptr<Bottleneck> bottleneck_;
};
std::unique_ptr<sim::World> Baselines::world_;
std::unique_ptr<kinematics::ArmModel> Baselines::model_;
std::unique_ptr<Bottleneck> Baselines::bottleneck_;

TEST_F(Baselines, FgrIcpOpenLoopIsLimitedByTheGlobalCamera) {
  // ODIL's start (8 cm back, 5 cm aside, 15° turned): the open loop never uses the wrist.
  const Pose start_offset(geometry::RotZ(15.0 * kDeg), Eigen::Vector3d(0.05, 0.0, -0.08));
  const GlobalOpenLoopServo* servo_seen = nullptr;
  const Outcome o = MoveAndRun(
      *world_, *model_, *bottleneck_, TestBox(),
      [&](const Pose& X_RBt) { return X_RBt * start_offset; },
      [&]() -> std::unique_ptr<VisualServo> {
        auto servo = std::make_unique<GlobalOpenLoopServo>(bottleneck_->views, *model_);
        servo_seen = servo.get();
        return servo;
      });
  ASSERT_TRUE(o.run.converged) << o.run.failure_reason;
  ASSERT_TRUE(o.run.X_RBt.has_value());
  // Never looked at the wrist camera; the result is the prior, and the TCP reached it.
  for (const StepRecord& s : o.run.steps) EXPECT_FALSE(s.used_wrist) << "t = " << s.t_s;
  const Pose X_RE_true = world_->TcpPoseInRobot(kServoArm);
  (void)servo_seen;
  // How much of the error the global camera's calibration alone explains: Eq. (2) with a
  // perfect registration (the true δT^O_Cg) but the calibrated X̃_RCg.
  const Pose X_RCg_true = world_->TrueCameraExtrinsics(kGlobal);
  const Pose dX_RO = o.X_RBt_true * bottleneck_->views.X_RB.inverse();
  const Pose dX_CgO_true = X_RCg_true.inverse() * dX_RO * X_RCg_true;
  const Pose X_RBt_calibration_only = perception::BottleneckPriorFromGlobal(
      world_->calibrated_extrinsics(kGlobal), dX_CgO_true, bottleneck_->views.X_RB);
  std::printf("  calibration alone: %.2f mm / %.3f deg; prior vs TCP %.2f mm\n",
              1e3 * geometry::TranslationDistance(X_RBt_calibration_only, o.X_RBt_true),
              geometry::RotationDistance(X_RBt_calibration_only, o.X_RBt_true) / kDeg,
              1e3 * geometry::TranslationDistance(*o.run.X_RBt, X_RE_true));
  // The open loop ends where the (imprecise) global estimate put it: farther from the true
  // bottleneck than ODIL's closed-loop bound, which is why it fails precise tasks.
  EXPECT_GT(o.error_m, kOdilBoundM);
}

TEST_F(Baselines, DinoBotConvergesFromAboveTheBottleneck) {
  const Outcome o = MoveAndRun(
      *world_, *model_, *bottleneck_, TestBox(), AboveBottleneck,
      [&]() -> std::unique_ptr<VisualServo> {
        DinoBotServoOptions options;
        options.timeout_s = kWristTimeoutS;
        return std::make_unique<DinoBotServo>(bottleneck_->views, *model_, options);
      });
  ASSERT_TRUE(o.run.converged) << o.run.failure_reason;
  // Measured 2.9-3.4 mm / 1.5-2.1° (grid-quantised correspondences, no outlier model): close
  // enough for coarse tasks, not for ODIL's 2 mm / 0.4°.
  EXPECT_LT(o.error_m, 0.01);
  EXPECT_LT(o.error_rad, 3.0 * kDeg);
}

TEST_F(Baselines, RoboTapEndsNearTheBottleneckFromAbove) {
  const Outcome o = MoveAndRun(
      *world_, *model_, *bottleneck_, TestBox(), AboveBottleneck,
      [&]() -> std::unique_ptr<VisualServo> {
        RoboTapServoOptions options;
        options.timeout_s = kWristTimeoutS;
        return std::make_unique<RoboTapServo>(bottleneck_->views, *model_, options);
      });
  // Measured (docs/baselines.md): without the epipolar check on the acquired pairs the IBVS
  // settled at a 5-11 px mean residual, 9.6-19.7 mm off, and stopped with "stalled"; with it,
  // it converges below its 2 px threshold (2.08 mm / 0.02° in session 9).
  ASSERT_TRUE(o.run.converged) << o.run.failure_reason;
  EXPECT_LT(o.error_m, 0.005);
  EXPECT_LT(o.error_rad, 1.0 * kDeg);
}

}  // namespace
}  // namespace odil::servo
