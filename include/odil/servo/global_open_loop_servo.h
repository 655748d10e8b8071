#pragma once
// Baseline "FGR+ICP" of the paper's Table II (Section IV-B): the global camera's open-loop
// estimate only. Stage one of 3-VS once (segmentation of the live global image, partial point
// cloud registration FPFH + FGR + ICP, Eq. 2), then the same decoupled proportional law as
// ODIL's stages 1-2 drives the TCP to that prior without ever looking again; the result is the
// prior itself. The paper uses it "as an open-loop baseline, using only the initial estimate
// from the global camera for VS" (in place of Vitiello et al. 2023, which it reports performs
// similarly). What differs from the paper's: the segmenter is perception::ClusterSegmenter, not
// GroundedSAM (whose weights are not available here), as in ODIL's own stage one.
//
// Phases in StepRecord::stage: kStage1 while registering and moving, then kConverged / kFailed.
// Parameters and measured results: docs/baselines.md.

#include <memory>
#include <optional>
#include <string>

#include "odil/kinematics/arm_model.h"
#include "odil/kinematics/differential_ik.h"
#include "odil/perception/global_registration.h"
#include "odil/perception/segmenter.h"
#include "odil/servo/three_stage_servo.h"
#include "odil/servo/visual_servo.h"

namespace odil::servo {

struct GlobalOpenLoopServoOptions {
  /// 4-DoF (x, y, z, yaw; the demo bottleneck's tilt held, as ThreeStageServoOptions::six_dof =
  /// false) or 6-DoF: the prior is constrained the same way as ODIL's.
  bool six_dof = false;
  double control_period_s = 0.1;  ///< The paper's 10 Hz.
  /// The decoupled P-law and speed limits: ODIL's stage-1 values (ThreeStageServoOptions), so
  /// the two methods move the arm identically towards the same kind of estimate.
  double gain_translation_per_s = 0.8;
  double gain_rotation_per_s = 0.8;
  double max_speed_m_s = 0.12;
  double max_angular_rad_s = 0.6;
  /// Converged when the TCP is this close to the prior (by FK of the measured joints). The law
  /// is exponential (time constant 1/0.8 s), so 0.5 mm / 0.1° is reached ~1.5 s after 2 mm and
  /// makes the tracking error negligible next to the prior's own error (several mm, the global
  /// camera's calibration and registration errors): what is measured is the estimate.
  double converged_m = 0.0005;
  double converged_rad = 0.0017;
  /// A refused segmentation / registration is retried on the next global frame; after this many
  /// refusals in a row the servo fails, naming the last reason (as ODIL's stage 1).
  int max_global_failures = 5;
  double timeout_s = 60.0;  ///< Robot time until failing with "timeout".

  kinematics::DifferentialIkOptions ik;
  perception::ClusterSegmenterOptions segmenter;
  perception::GlobalRegistrationOptions registration;

  /// Throws std::invalid_argument naming the bad field ("GlobalOpenLoopServoOptions.<field>").
  void Validate() const;
};

class GlobalOpenLoopServo final : public VisualServo {
 public:
  /// Uses the views' global frame, mask, X_RB (the wrist images are not used). Throws
  /// std::invalid_argument for invalid options, a model of another arm, or demo views that the
  /// segmenter / registration refuse.
  GlobalOpenLoopServo(BottleneckViews views, const kinematics::ArmModel& servo_arm_model,
                      GlobalOpenLoopServoOptions options = {});
  ~GlobalOpenLoopServo() override;

  std::string name() const override { return "fgr_icp"; }
  bool WantsGlobalFrame(double t_s) const override;
  bool WantsWristFrame() const override { return false; }
  StepRecord Step(const StepInputs& inputs) override;
  Stage stage() const override { return stage_; }
  const std::string& failure_reason() const override { return failure_reason_; }
  /// The global prior (converged only): an open-loop method has nothing better.
  std::optional<geometry::Pose> X_RBt() const override;
  /// The prior once registered (also before convergence), for reports.
  const std::optional<geometry::Pose>& prior() const { return X_RBt_prior_; }
  const GlobalOpenLoopServoOptions& options() const { return options_; }

 private:
  std::optional<geometry::Pose> GlobalPrior(const StepInputs& in, StepRecord* record);
  void Fail(const std::string& why, StepRecord* record);

  BottleneckViews views_;
  kinematics::ArmModel model_;
  GlobalOpenLoopServoOptions options_;
  kinematics::DifferentialIk ik_;
  std::unique_ptr<perception::ClusterSegmenter> segmenter_;
  std::unique_ptr<perception::GlobalRegistration> registration_;

  Stage stage_ = Stage::kStage1;
  std::string failure_reason_;
  std::optional<geometry::Pose> X_RBt_prior_;
  int global_failures_ = 0;
  double t_start_s_ = -1.0;
};

}  // namespace odil::servo
