#pragma once
// Runs a VisualServo (ThreeStageServo or a baseline) against the hardware interfaces (robot::Robot, robot::RgbdCamera) at
// the robot's control period until it converges, fails or is stopped. Only the interfaces are
// used, so the same loop drives the simulation and a real robot.

#include <atomic>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "odil/robot/rgbd_camera.h"
#include "odil/robot/robot.h"
#include "odil/servo/visual_servo.h"

namespace odil::servo {

/// One stage's time span in a run.
struct StageSpan {
  Stage stage = Stage::kStage1;
  double t_begin_s = 0.0;
  double t_end_s = 0.0;
};

struct ServoRunOptions {
  /// Called after every step (progress output, logging, key frames). The frames are those the
  /// step used (null if not captured that period).
  std::function<void(const StepRecord&, const camera::RgbdFrame* global,
                     const camera::RgbdFrame* wrist)>
      on_step;
  /// Set from another thread or a signal handler to stop: the robot is stopped and the run ends
  /// with failure_reason "interrupted".
  const std::atomic<bool>* stop = nullptr;
};

struct ServoRunResult {
  bool converged = false;
  std::string failure_reason;  ///< Empty when converged.
  std::optional<geometry::Pose> X_RBt;  ///< The final bottleneck estimate (converged only).
  std::vector<StepRecord> steps;
  std::vector<StageSpan> stages;
  double duration_s = 0.0;  ///< Robot time from the first to the last step.
};

/// `wrist_camera` must be eye-in-hand, on the servo arm; the other arm is held
/// at its current joints. Returns when the servo is done (or stopped).
ServoRunResult RunServo(VisualServo& servo, robot::Robot& robot,
                                  robot::RgbdCamera& global_camera,
                                  robot::RgbdCamera& wrist_camera,
                                  const ServoRunOptions& options = {});

}  // namespace odil::servo
