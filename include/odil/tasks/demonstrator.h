#pragma once
// The scripted demonstrator: the stand-in for the human who teaches the task kinesthetically
// (paper Section III). It may use ground truth (object poses) to act, as a human would use their
// eyes, but what it records is only what a real demonstration yields:
//   - the servo arm moved to the bottleneck X_RB = X_RO * X_OB (the task's declaration);
//   - global and wrist RGB-D bottleneck images with the task object's mask, and the calibrated
//     (believed) camera extrinsics;
//   - X_RB from forward kinematics of the measured joint state at the bottleneck (not the
//     simulator's TCP pose);
//   - from the bottleneck on, each control period: the measured joint positions of both arms and
//     the gripper commands;
//   - the demo cut into primitives (per arm, the script's labels) under the task's paradigm,
//     with the key poses (FK of the measured joints) of stabilize and rearrange primitives.
//
// The script runs at the world's control period: each move is a Cartesian line (minimum-jerk
// timing) solved by IK seeded from the previous target, so the joint path stays on one branch.

#include <atomic>
#include <cstdint>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "odil/demo/demonstration.h"
#include "odil/sim/world.h"
#include "odil/tasks/task_spec.h"

namespace odil::tasks {

struct DemonstratorOptions {
  /// Free-motion speed to the bottleneck (m/s): a human moves the arm there calmly.
  double bottleneck_speed_m_s = 0.1;
  /// Time at the bottleneck before the images are taken (s): the servo settles to well below
  /// a millimetre (docs/robot.md: 2 mrad within 1 s).
  double bottleneck_settle_s = 0.5;
  /// A joint target that moves a joint further than this within one control period (rad) means
  /// IK jumped branches: the script is refused rather than executed with a flailing arm.
  double max_joint_step_rad = 0.3;
  std::uint64_t seed = 0;  ///< Written in `created_by` (the world's own seed drives noise).
  /// Set (e.g. by a Ctrl-C handler) to stop the demonstration at the next control period: the
  /// result is then kInterrupted. Not owned; may be null.
  const std::atomic<bool>* stop = nullptr;

  // --- Scripted mistakes, for tests of the success predicates -----------------------------
  /// This arm's gripper never closes (its gripper commands keep the opening they had).
  std::optional<robot::Arm> gripper_never_closes;
  /// Added (in R) to every object-relative target of `offset_arm`: a mis-estimated object pose.
  Eigen::Vector3d target_offset_m = Eigen::Vector3d::Zero();
  robot::Arm offset_arm = robot::Arm::kRight;

  void Validate() const;  ///< Throws std::invalid_argument naming the field.
};

enum class DemonstratorStatus {
  kSuccess,
  kIkFailure,    ///< A scripted target is out of reach (or IK jumped branches).
  kInterrupted,  ///< `stop` was set: nothing was recorded to keep.
};

struct DemonstratorResult {
  DemonstratorStatus status = DemonstratorStatus::kIkFailure;
  std::string message;  ///< Empty on success.
  demo::Demonstration demonstration;
  /// Start and end time (s, on the demo clock) of each script phase, for reports.
  std::vector<std::pair<double, double>> phase_windows_s;
  bool ok() const { return status == DemonstratorStatus::kSuccess; }
};

/// Moves `arm`'s TCP from where it is (the measured joints; the arm at rest) to X_RE_target (in
/// R) along a Cartesian line at `speed_m_s` with the demonstrator's IK, then waits settle_s;
/// the other arm holds its current target. Set-up and baselines (e.g. starting the EE near the
/// bottleneck). Returns false with a message if the target cannot be reached.
[[nodiscard]] bool MoveTcpLinear(sim::World& world, robot::Arm arm,
                                 const geometry::Pose& X_RE_target, double speed_m_s,
                                 double settle_s, std::string* message = nullptr);

/// Runs the task's demonstration in `world` (prepared by MakeWorld, objects at their demo
/// poses): bottleneck, captures, then the script. The world is left at the end of the script.
[[nodiscard]] DemonstratorResult RecordDemonstration(sim::World& world, const TaskSpec& task,
                                                     const DemonstratorOptions& options = {});

}  // namespace odil::tasks
