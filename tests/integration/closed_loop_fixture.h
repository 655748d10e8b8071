#pragma once
// Shared pieces of the closed-loop servo tests on the simulated world (default scene, its
// textured box as the task object): capture a demo bottleneck, move the box, start the arm
// somewhere, run a servo::VisualServo through the interfaces (SimRobot, SimCamera: noisy
// frames, calibrated extrinsics with the default calibration error) and measure the true TCP
// against the true test bottleneck. Ground truth is read only to set up and to check.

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

namespace odil::servo::closed_loop {

using geometry::Pose;
inline constexpr robot::Arm kServoArm = robot::Arm::kRight;
inline constexpr int kGlobal = 0;
inline constexpr int kWrist = 1;

// What a demonstration gives the servo, captured in `world` with the right arm at the
// bottleneck: ~22 cm above and in front of the box, looking at it.
struct Bottleneck {
  BottleneckViews views;
  Pose X_RO_demo;
  robot::ArmJoints q;
};

inline robot::ArmJoints SolveIk(const kinematics::ArmModel& model, const Pose& X_RE,
                                const robot::ArmJoints& seed) {
  kinematics::IkOptions options;
  options.max_iterations = 500000;  // Set-up: generous (near-seed solves take a few).
  const kinematics::IkResult ik = kinematics::IkSolver(model).Solve(X_RE, seed, options);
  EXPECT_TRUE(ik.ok()) << "IK failed for the TCP pose at " << X_RE.translation().transpose()
                       << ": " << ik.message;
  return ik.q;
}

inline void SettleArm(sim::World& world, const robot::ArmJoints& q) {
  world.ResetArm(kServoArm, q);
  world.SetArmTarget(kServoArm, q);
  world.Advance(0.3);
}

inline Bottleneck CaptureBottleneck(sim::World& world, const kinematics::ArmModel& model) {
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
  Pose X_RBt_true;  ///< The true test bottleneck (where the box's move puts the demo's).
};

// The box's pose after sliding it by (dx, dy) and turning it about its own vertical axis.
inline Pose MovedBox(const Pose& X_RO, double dx_m, double dy_m, double yaw_rad) {
  return Pose(X_RO.rotation() * geometry::RotZ(yaw_rad),
              X_RO.translation() + Eigen::Vector3d(dx_m, dy_m, 0.0));
}

// Places the box (settled) and returns its pose as it came to rest.
inline Pose PlaceBox(sim::World& world, const Pose& X_RO) {
  world.SetObjectPose("box", X_RO);
  world.Advance(0.2);
  return world.ObjectPose("box");
}

inline void PrintRun(const ServoRunResult& run) {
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

// Moves the box to `X_RO_test_requested`, puts the arm at start_pose(X_RBt_true) (a TCP pose in
// R, from the true test bottleneck X_RBt = X_RO_test X_RO_demo⁻¹ X_RB), builds the servo with
// make_servo() and runs it. `during(record)` may change the world mid-run and return the box's
// new pose (then the true bottleneck follows it). Errors of the true TCP against the true test
// bottleneck.
inline Outcome MoveAndRun(
    sim::World& world, const kinematics::ArmModel& model, const Bottleneck& b,
    const Pose& X_RO_test_requested, const std::function<Pose(const Pose&)>& start_pose,
    const std::function<std::unique_ptr<VisualServo>()>& make_servo,
    const std::function<std::optional<Pose>(const StepRecord&)>& during = nullptr) {
  SettleArm(world, model.home());  // Out of the way, so that the box lands on free table.
  Pose X_RO_test = PlaceBox(world, X_RO_test_requested);
  SettleArm(world,
            SolveIk(model, start_pose(X_RO_test * b.X_RO_demo.inverse() * b.views.X_RB), b.q));

  const std::unique_ptr<VisualServo> servo = make_servo();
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
  outcome.run = RunServo(*servo, robot, global, wrist, run_options);
  outcome.X_RBt_true = X_RO_test * b.X_RO_demo.inverse() * b.views.X_RB;
  const Pose X_RE_true = world.TcpPoseInRobot(kServoArm);
  outcome.error_m = geometry::TranslationDistance(X_RE_true, outcome.X_RBt_true);
  outcome.error_rad = geometry::RotationDistance(X_RE_true, outcome.X_RBt_true);
  PrintRun(outcome.run);
  std::printf("  %s %s after %.1f s: error %.2f mm / %.3f deg\n", servo->name().c_str(),
              outcome.run.converged ? "converged" : "FAILED", outcome.run.duration_s,
              1e3 * outcome.error_m, outcome.error_rad * 180.0 / M_PI);
  return outcome;
}

// ODIL's ThreeStageServo from the TCP offset `start_offset` (in the TCP frame) of the true test
// bottleneck.
inline Outcome MoveAndServo(
    sim::World& world, const kinematics::ArmModel& model, const Bottleneck& b,
    const Pose& X_RO_test_requested, const Pose& start_offset,
    const ThreeStageServoOptions& options,
    const std::function<std::optional<Pose>(const StepRecord&)>& during = nullptr) {
  return MoveAndRun(
      world, model, b, X_RO_test_requested,
      [&](const Pose& X_RBt) { return X_RBt * start_offset; },
      [&]() -> std::unique_ptr<VisualServo> {
        return std::make_unique<ThreeStageServo>(b.views, model, options);
      },
      during);
}

}  // namespace odil::servo::closed_loop
