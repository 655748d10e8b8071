#pragma once
// The interface every visual servo controller implements (ODIL's ThreeStageServo and the
// baselines), so that one runner, one evaluator and one benchmark drive them all.

#include <deque>
#include <optional>
#include <string>

#include "odil/camera/rgbd_frame.h"
#include "odil/geometry/pose.h"
#include "odil/robot/types.h"
#include "odil/servo/pixel_pairs.h"

namespace odil::servo {

enum class Stage { kStage1, kStage2, kStage3, kConverged, kFailed };
const char* ToString(Stage stage);

/// Frames for one Step; either may be null when not captured this period (see Wants*).
struct StepInputs {
  double t_s = 0.0;
  robot::JointState joint_state;
  const camera::RgbdFrame* global = nullptr;
  geometry::Pose X_RCg;  ///< Calibrated, current.
  const camera::RgbdFrame* wrist = nullptr;
  geometry::Pose X_ECw;  ///< Calibrated, current.
  /// The joints when the wrist frame was taken: a frame shows the past (its stamp_s is behind
  /// t_s by the camera's latency, docs/reality-gap.md), so a wrist estimate is lifted into R
  /// from where the camera was then. RunServo interpolates its recent readings at the frame's
  /// stamp; equal to joint_state when there is no frame or no history.
  robot::JointState wrist_joint_state;
};

/// The readings of `history` (oldest first, at increasing stamps) interpolated linearly at
/// stamp_s; clamped to the first / last reading outside their span. `history` must not be
/// empty.
robot::JointState JointStateAt(const std::deque<robot::JointState>& history, double stamp_s);

/// What one Step decided and saw (for logs, reports and the evaluator's timeline).
struct StepRecord {
  double t_s = 0.0;
  /// Controllers with fewer stages use kStage1.. as their own phases (documented per class).
  Stage stage = Stage::kStage1;
  std::string event;  ///< Non-empty when something happened (transition, re-run, refusal...).
  robot::ArmJoints q_target_rad = robot::ArmJoints::Zero();
  geometry::Vector6d V_RE = geometry::Vector6d::Zero();  ///< Commanded TCP twist in R.
  /// The current bottleneck estimate X̂_RBt (prior, posterior or, in stage 3, the TCP itself).
  std::optional<geometry::Pose> X_RBt_estimate;
  double error_translation_m = 0.0;  ///< The controller's own error measure (see each class).
  double error_rotation_rad = 0.0;
  int wrist_matches = 0;
  int wrist_inliers = 0;
  /// The wrist camera's geometric measurement (ODIL, issue 21): the directions it observed
  /// (0-6), -1 when it was not tried or refused, and its fitness (0 when not tried).
  int geometry_dofs = -1;
  double geometry_fitness = 0.0;
  /// What this step matched, for reports (a few dozen pairs, SubsamplePairs): the wrist
  /// camera's inliers against the bottleneck image, and the global camera's registration as
  /// correspondences (RegistrationPixelPairs). Empty when that camera's frame was not matched or
  /// the controller has no such pairs.
  PixelPairs wrist_pairs;
  PixelPairs global_pairs;
  bool used_global = false;
  bool used_wrist = false;
  double compute_ms = 0.0;  ///< Wall time of this Step (perception + control).
  double global_ms = 0.0;
  double wrist_ms = 0.0;
};

class VisualServo {
 public:
  virtual ~VisualServo() = default;
  /// Short name for tables and reports ("odil", "fgr_icp", "dinobot", "robotap").
  virtual std::string name() const = 0;
  /// Whether the next Step needs a global / wrist frame (render only what is used).
  virtual bool WantsGlobalFrame(double t_s) const = 0;
  virtual bool WantsWristFrame() const = 0;
  /// One control period. The caller commands record.q_target_rad to the servo arm.
  virtual StepRecord Step(const StepInputs& inputs) = 0;
  virtual Stage stage() const = 0;
  bool done() const { return stage() == Stage::kConverged || stage() == Stage::kFailed; }
  /// Why the servo failed (kFailed), empty otherwise.
  virtual const std::string& failure_reason() const = 0;
  /// The final test-bottleneck estimate X_RBt (converged only).
  virtual std::optional<geometry::Pose> X_RBt() const = 0;
};

}  // namespace odil::servo
