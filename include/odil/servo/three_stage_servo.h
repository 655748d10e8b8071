#pragma once
// The three-stage visual servo (3-VS, paper Sections III-B to III-E) as a state machine that
// runs once per control period (10 Hz in the paper) on what a real robot provides: joint states,
// RGB-D frames of the global (eye-to-hand) and wrist (eye-in-hand) cameras, their *calibrated*
// extrinsics, and the demonstration's bottleneck images, masks and X_RB. Never ground truth.
//
//   stage 1  prior X̂_RBt from the global camera (segmentation + FGR/ICP, Eq. 2); decoupled
//            proportional control on e = x^E - x̂^B'. Meanwhile the wrist camera is tried every
//            step; leave when its confident matches exceed a threshold and the moving spread of
//            its bottleneck estimates (Eq. 3) is small.
//   stage 2  UKF fusing the prior with sequential wrist estimates (Eq. 3); the same law on the
//            posterior; leave when the posterior relative pose δ̄T^Cw_O stays small.
//   stage 3  2.5-D visual servoing on the homography task function (Eq. 4), v = -λ L̂⁻¹ e,
//            converted from the camera to the TCP through the calibrated hand-eye; bi-directional
//            filtering near convergence; converged when e stays below thresholds.
//
// Plain objects (issue 21): where the wrist camera's features are too few, its depth is
// registered to the bottleneck's (perception::WristGeometryEstimator): in stage 1 to verify the
// prior, in stage 2 as a second UKF measurement model, in stage 3 in place of the homography.
//
// Robustness (Section IV-B): stage 1 is re-run when the wrist camera does not find the object
// after reaching the prior; the global camera is re-checked at a low rate and a moved object
// sends the servo back to stage 1; when matches vanish (occlusion) the arm holds still and the
// servo falls back a stage if they do not return; a timeout fails with a reason.
//
// Every gain and threshold is in ThreeStageServoOptions (docs/servo.md gives the reasons).

#include <deque>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "odil/camera/rgbd_frame.h"
#include "odil/estimation/bottleneck_ukf.h"
#include "odil/estimation/delayed_measurement_ukf.h"
#include "odil/geometry/pose.h"
#include "odil/kinematics/arm_model.h"
#include "odil/kinematics/differential_ik.h"
#include "odil/perception/global_registration.h"
#include "odil/perception/homography_estimator.h"
#include "odil/perception/segmenter.h"
#include "odil/perception/wrist_geometry_estimator.h"
#include "odil/perception/wrist_pose_estimator.h"
#include "odil/robot/types.h"
#include "odil/servo/global_worker.h"
#include "odil/servo/two_half_d_law.h"
#include "odil/servo/visual_servo.h"

namespace odil::servo {

/// What the controller knows from the demonstration (all of it recorded, none ground truth).
struct BottleneckViews {
  robot::Arm servo_arm = robot::Arm::kRight;
  geometry::Pose X_RB;  ///< The demo bottleneck: the servo arm's TCP pose at capture (FK).
  camera::RgbdFrame global_frame;
  cv::Mat global_mask;
  geometry::Pose X_RCg;  ///< Calibrated global camera pose in R at demo time.
  camera::RgbdFrame wrist_frame;
  cv::Mat wrist_mask;
  geometry::Pose X_ECw;  ///< Calibrated hand-eye of the wrist camera at demo time.
};

struct ThreeStageServoOptions {
  /// 4-DoF (x, y, z, yaw about R's z; the tilt of the TCP is held at the demo bottleneck's, which
  /// is what a yawed object implies) or full 6-DoF control and estimation. In 4-DoF, stage 3
  /// uses only the yaw component of the homography's θu (docs/servo.md, "4-DoF and 6-DoF").
  bool six_dof = false;
  double control_period_s = 0.1;  ///< The paper's 10 Hz.

  // --- Stage 1/2 law: V = -[λ_t (t_E - t_B); λ_r θu(R_E R_Bᵀ)] (decoupled proportional) ---
  double gain_translation_per_s = 0.8;
  double gain_rotation_per_s = 0.8;
  double max_speed_m_s = 0.12;     ///< TCP speed limit (per-step step size = this · period).
  double max_angular_rad_s = 0.6;  ///< TCP angular speed limit.

  // --- Stage 1 ---
  /// A refused segmentation/registration (GlobalRegistrationOptions' thresholds) is retried on
  /// the next frame; after this many refusals in a row the servo fails ("object not visible").
  int max_global_failures = 5;
  /// Stage 1 re-runs (fresh prior) when the wrist camera has not found the object at the prior.
  int max_stage1_reruns = 3;
  /// The prior is "reached" when the TCP is this close to it; if the wrist camera has not found
  /// the object by then (after stage1_settle_steps more), stage 1 is re-run.
  double prior_reached_m = 0.01;
  double prior_reached_rad = 0.05;
  int stage1_settle_steps = 10;
  /// Stage 1 also gives up on a prior the TCP makes no progress towards: when its distance to
  /// the prior has not dropped by stage1_progress_m below its smallest value for
  /// stage1_stall_s (an arm blocked by contact or at a joint limit), the prior is rejected and
  /// stage 1 re-run as if the wrist camera had not seen the object there. 0 disables.
  double stage1_stall_s = 4.0;
  double stage1_progress_m = 0.01;
  /// Stage 1 proposes, the wrist camera verifies (docs/servo.md, "Tentative priors"). A prior
  /// the wrist camera did not confirm at the prior is not proposed again: a new one within
  /// rejected_prior_radius_m and rejected_prior_rad of it is skipped, so that a re-run takes the
  /// next candidate instead of the same look-alike or flip.
  double rejected_prior_radius_m = 0.02;
  double rejected_prior_rad = 0.17;
  /// After this many refused global frames in a row (every candidate below a gate of
  /// GlobalRegistrationOptions), the best refused registration with fitness >=
  /// tentative_min_fitness, NCC >= tentative_min_color_ncc and RMSE within max_inlier_rmse_m
  /// is taken as a tentative prior, ranked by fitness + tentative_color_weight · NCC; the wrist
  /// camera confirms it (stage 2) or rejects it (re-run). 0 disables. The gates are set for an
  /// open-loop prior; a tentative one costs one approach when it is wrong.
  int tentative_after_refusals = 2;
  double tentative_min_fitness = 0.25;
  double tentative_min_color_ncc = 0.0;
  double tentative_color_weight = 2.0;
  /// Stage 1 -> 2: at least this many wrist inliers in each of the last `stability_window`
  /// estimates, whose bottleneck estimates (Eq. 3) spread by at most these (std about their mean).
  int stage2_min_inliers = 15;
  int stability_window = 4;
  double stage2_max_spread_m = 0.006;
  double stage2_max_spread_rad = 0.035;

  // --- Stage 2 (UKF) ---
  estimation::BottleneckUkfOptions ukf;
  /// Prior covariance of the global estimate (std per axis, [m m m rad rad rad]). Stage 1 in
  /// simulation errs by up to ~4 mm / 1.3° plus the global camera's calibration error (10 mm /
  /// 2° by default): 2 cm / 4° covers both at ~2σ.
  geometry::Vector6d prior_std = (geometry::Vector6d() << 0.02, 0.02, 0.02, 0.07, 0.07, 0.07)
                                     .finished();
  /// Stages 2-3: a global re-check that agrees with the prior (within object_moved_m / _rad) is
  /// fused into the UKF as a measurement with covariance diag(prior_std²), at its frame's capture
  /// time (a delayed-measurement update: estimation::DelayedMeasurementUkf, docs/ukf.md). It
  /// arrives global_latency_s after hand-over; wrist measurements stamped since are fused again
  /// after it. Off by default: the global camera's calibration error is common to the prior and
  /// every re-check, and fusing them made the servo's final error slightly worse in the
  /// realistic world (docs/results/issue22-delayed-global/). Off, the global camera enters the
  /// filter only as its initial prior.
  bool fuse_global_rechecks = false;
  /// Wrist measurement covariance: the estimator's (match statistics) scaled by this, floored.
  double wrist_covariance_scale = 4.0;
  double wrist_min_std_m = 0.002;
  double wrist_min_std_rad = 0.005;
  /// Stage 2 -> 3: the posterior relative pose δ̄ (current wrist camera vs its bottleneck pose),
  /// its std and the last innovation within these (BottleneckUkf::CheckRelativePose) for
  /// stage3_window consecutive steps.
  estimation::RelativePoseThresholds stage3_entry;
  int stage3_window = 3;
  /// Stage 2: this many gate rejections in a row mean the prior and the (stable) wrist camera
  /// disagree; the filter restarts from the wrist estimate (the global prior was wrong).
  int max_consecutive_rejections = 5;

  // --- Stage 3 (2.5-D) ---
  /// Gain, saturation and the convergence thresholds on e.
  TwoHalfDLawOptions law = [] {
    // Converged at |e_ν| < 0.004 (1 mm at Z* = 25 cm) and |θu| < 0.35°, on the mean of
    // converge_window frames: single homographies of the small task objects scatter by ~0.5° in
    // θu and ~0.003 in e_ν (measured in simulation on lift_rack), so the law's own 0.002 / 0.2°
    // were below the noise floor and stage 3 idled at ~1 mm until the timeout.
    TwoHalfDLawOptions o;
    o.converged_translation = 0.004;
    o.converged_rotation_rad = 0.006;
    return o;
  }();
  // Bi-directional filtering (bottleneck mask applied to the live image) starts once e is
  // below homography.bidirectional_max_* (perception::BidirectionalFilteringApplies).
  /// Converged when the mean of e over the last converge_window valid frames meets the law's
  /// thresholds: single frames scatter by ~0.5° in θu (SIFT keypoint noise on the D405 images),
  /// the mean of 10 by ~0.15°.
  int converge_window = 10;
  /// A homography is not used (counted as a failed frame; the arm holds) when fewer than this
  /// fraction of the mask-filtered matches are inliers, or when its θu differs from the last
  /// used frame's by more than stage3_max_rotation_jump_rad: the object is static and the arm
  /// turns at most law.max_angular_speed_rad_s · period (0.03 rad) per step, so a larger jump
  /// is a homography fitted to the wrong plane or to mismatches (seen in simulation: ~30 of 90
  /// inliers and θu off by 0.3-1 rad on a box showing two faces).
  double stage3_min_inlier_ratio = 0.5;
  double stage3_max_rotation_jump_rad = 0.06;
  /// 6-DoF: stage 3's rotation about the camera's x and y axes (the tilt) is measured from the
  /// homography inliers lifted with both depth images (HomographyEstimate::theta_u_depth), and
  /// only the rotation about the optical axis from H. On a narrow object those two components
  /// of H trade off against translation to second order (a 1° roll of the 26 mm sharpener at
  /// 0.2 m changes its image by < 0.1 px), so with them the law random-walked along that valley:
  /// insert_pencil 6dof+ converged 2-8 mm / 1.4-3.3° off (docs/stage3.md, "Tilt from depth").
  /// A frame without enough depth pairs falls back to H's θu. 4-DoF is unaffected.
  bool stage3_tilt_from_depth = true;
  /// Stage 3 falls back to stage 2 after this many consecutive failed homographies (occlusion:
  /// the arm holds still meanwhile).
  int stage3_max_failures = 15;

  // --- The wrist camera's geometric measurement (issue 21, docs/servo.md "Plain objects") ---
  /// Register the bottleneck wrist cloud to the live one (perception::WristGeometryEstimator)
  /// where the features are too few: stage 1's verification of the prior, stage 2's
  /// measurement (a second model for the UKF), stage 3 on geometry.
  bool use_geometry = true;
  /// Features where the object has print, shape where it has not: the geometric measurement is
  /// made in a step whose feature measurement found fewer than this many matches on the task
  /// object (a plain object: 0-7; a printed one: dozens), and in stage 3 when the homography has
  /// fewer. Matches, not inliers: a printed object far away or half hidden has many matches but
  /// few inliers, and its features are the better measurement once they agree. 0: never.
  int geometry_below_matches = 15;
  /// Stage 1 -> 2 on geometry (tried within twice prior_reached_m / _rad of the prior) needs at
  /// least this many observed directions (4-DoF: 4).
  int geometry_min_observed_dofs = 4;
  /// Factor on the geometric covariance for the UKF (as wrist_covariance_scale for features).
  double geometry_covariance_scale = 1.0;
  perception::WristGeometryOptions geometry;

  // --- Robustness ---
  /// Stage 2/3: steps without a usable wrist estimate before falling back to stage 1.
  int max_wrist_failures = 30;
  /// Re-check the global camera every this many seconds in stages 2-3 (0 = never): an object
  /// that moved by more than these sends the servo back to stage 1 (after two agreeing checks).
  double global_recheck_period_s = 2.0;
  double object_moved_m = 0.03;
  double object_moved_rad = 0.17;
  /// The global camera's segmentation and registration run on a worker thread (GlobalWorker,
  /// issue 22): the loop keeps its period, and uses a result global_latency_s of loop time
  /// after it handed the frame over (deterministic: the delivery step is a function of the
  /// loop's clock). Chosen above the measured compute time (docs/servo.md, "The global camera
  /// off the loop"); 0 = in the loop, the result in the step that read the frame.
  double global_latency_s = 0.4;
  /// A real robot: use the result as soon as the worker has it (not deterministic; the
  /// simulation keeps this off).
  bool global_when_ready = false;
  double timeout_s = 60.0;

  kinematics::DifferentialIkOptions ik;
  perception::ClusterSegmenterOptions segmenter;
  perception::GlobalRegistrationOptions registration;
  perception::WristPoseEstimatorOptions wrist;
  /// ρ from H's scale, not from the depth images (the paper's Eq. 5 uses depth): on the small
  /// task objects of the simulated tasks, the reference point m* often sits near a depth edge
  /// and ρ_depth was off by ~3 % (measured on insert_pencil: e's ρ - 1 jumped to 0.03 while the
  /// homography's own ρ agreed with the approach), which the law turns into millimetres.
  perception::HomographyEstimatorOptions homography = [] {
    perception::HomographyEstimatorOptions o;
    o.rho_from_depth = false;
    return o;
  }();

  /// Throws std::invalid_argument naming the bad field.
  void Validate() const;
};

class ThreeStageServo final : public VisualServo {
 public:
  /// Builds the demo-side estimators once (segmenter, registration, wrist and homography
  /// estimators with cached bottleneck features). Throws std::invalid_argument for bad options or
  /// demo views that the estimators refuse (e.g. an empty mask).
  ThreeStageServo(BottleneckViews views, const kinematics::ArmModel& servo_arm_model,
                  ThreeStageServoOptions options = {});
  ~ThreeStageServo();

  std::string name() const override { return "odil"; }
  bool WantsGlobalFrame(double t_s) const override;
  bool WantsWristFrame() const override;
  StepRecord Step(const StepInputs& inputs) override;
  Stage stage() const override { return stage_; }
  const std::string& failure_reason() const override { return failure_reason_; }
  /// The TCP pose at convergence (Section III-B: the optimal bottleneck is the EE pose that
  /// aligns the wrist images).
  std::optional<geometry::Pose> X_RBt() const override { return X_RBt_final_; }
  /// The stage-2/3 filter with its kept measurements (read by the closed-loop tests).
  const estimation::DelayedMeasurementUkf& ukf() const { return ukf_; }
  const ThreeStageServoOptions& options() const { return options_; }

 private:
  struct WristSample {
    geometry::Pose X_RBt;
    int inliers = 0;
    double stamp_s = 0.0;  ///< The frame's capture time.
  };

  /// Takes (resets) *global when it uses it as the prior.
  void Stage1(const StepInputs& in, std::optional<GlobalObservation>* global,
              const geometry::Pose& X_RE, StepRecord* record);
  void Stage2(const StepInputs& in, const geometry::Pose& X_RE, StepRecord* record);
  /// Stage 2 on this frame's feature estimate, already made (nullopt: it failed).
  void Stage2OnEstimate(const StepInputs& in, const geometry::Pose& X_RE,
                        const std::optional<perception::WristEstimate>& estimate,
                        StepRecord* record);
  void Stage3(const StepInputs& in, const geometry::Pose& X_RE, StepRecord* record);
  /// Eq. 2 on a delivered observation (segmentation + registration, GlobalWorker); nullopt
  /// (and record->event) when refused. Priors near rejected_priors_ are skipped; with
  /// allow_tentative, a refused registration may be returned as a tentative prior (sets
  /// prior_tentative_).
  std::optional<geometry::Pose> GlobalPrior(const GlobalObservation& observation,
                                            StepRecord* record, bool allow_tentative);
  /// Hands this step's global frame to the worker, and takes the result that is due.
  std::optional<GlobalObservation> GlobalPerception(const StepInputs& in, StepRecord* record);
  bool NearRejectedPrior(const geometry::Pose& X_RBt) const;
  /// The TCP within twice prior_reached_m / prior_reached_rad of the prior.
  bool NearPrior(const geometry::Pose& X_RE) const;
  /// One wrist estimate → Eq. 3 sample; nullopt on failure.
  std::optional<perception::WristEstimate> WristEstimate(const StepInputs& in, StepRecord* record);
  /// Whether the last feature measurement found too few matches (geometry_below_matches), so
  /// that the geometric measurement is made.
  bool WantsGeometry() const;
  /// The geometric measurement from the guess X_RBt_guess (the prior or the UKF's mean) → δ;
  /// nullopt on failure (last_geometry_ says why).
  std::optional<perception::WristGeometryEstimate> GeometryEstimate(
      const StepInputs& in, const geometry::Pose& X_RBt_guess, StepRecord* record);
  /// One UKF measurement update with a wrist δ = X_CwCwB and its covariance (in Cw): Eq. 3's
  /// X_RBt from where the camera was at the frame, R scaled and floored (wrist_min_std_*); after
  /// max_consecutive_rejections the filter restarts on it. True if the gate accepted it.
  bool FuseWrist(const StepInputs& in, const geometry::Pose& X_CwCwB,
                 const geometry::Matrix6d& cov_CwCwB, double scale, StepRecord* record);
  /// What the wrist camera's last measurements said, for failure messages ("the wrist camera
  /// found 3 features on the task object (needs 15) and the geometric measurement ...").
  std::string WristSummary() const;
  /// Stage 3 on the wrist depth: the pose law on the registration's bottleneck, converged on
  /// its error at the object, under the homography's thresholds.
  void Stage3Geometry(const StepInputs& in, const geometry::Pose& X_RE, StepRecord* record);
  /// Adds e to the last converge_window used frames; true when their mean meets the law's
  /// convergence thresholds (Section III-E: "converged when e stays below thresholds").
  bool Stage3Converged(const geometry::Vector6d& e);
  /// The decoupled law towards X_RB_target (4-DoF: target tilt from the demo bottleneck).
  geometry::Vector6d PoseLaw(const geometry::Pose& X_RE, const geometry::Pose& X_RB_target) const;
  /// Applies the speed limits, then differential IK for one period.
  void Command(const robot::ArmJoints& q, geometry::Vector6d V_RE, StepRecord* record);
  /// In 4-DoF mode, keep only yaw about R's z of the rotation change from the demo bottleneck.
  geometry::Pose ConstrainToFourDof(const geometry::Pose& X_RBt) const;
  void EnterStage1(const std::string& why, StepRecord* record);
  /// Starts the UKF at the prior and fuses the stability window but its last sample, which is
  /// this frame's: the stage-2 step that follows fuses it, once, with its own covariance.
  void EnterStage2(StepRecord* record);
  void EnterStage3(StepRecord* record);
  void Fail(const std::string& why, StepRecord* record);
  bool CheckObjectMoved(const GlobalObservation& observation, StepRecord* record);
  /// A re-check that agrees with the prior, fused at its frame's stamp (fuse_global_rechecks).
  void FuseGlobal(const GlobalObservation& observation, const geometry::Pose& X_RBt,
                  StepRecord* record);
  /// The wrist frame's capture time on the loop's clock (never after the step's time).
  static double WristStamp(const StepInputs& in);

  BottleneckViews views_;
  kinematics::ArmModel model_;
  ThreeStageServoOptions options_;
  kinematics::DifferentialIk ik_;
  std::unique_ptr<perception::ClusterSegmenter> segmenter_;
  std::unique_ptr<perception::GlobalRegistration> registration_;
  std::unique_ptr<perception::WristPoseEstimator> wrist_;
  std::unique_ptr<perception::HomographyEstimator> homography_;
  std::unique_ptr<perception::WristGeometryEstimator> geometry_;  ///< Null unless use_geometry.
  /// Stages 2-3's filter; measurements are fused at their frames' capture times.
  estimation::DelayedMeasurementUkf ukf_;

  Stage stage_ = Stage::kStage1;
  std::string failure_reason_;
  std::optional<geometry::Pose> X_RBt_prior_;
  std::optional<geometry::Pose> X_RBt_final_;
  int global_failures_ = 0;
  int stage1_reruns_ = 0;
  double stage1_best_error_m_ = 0.0;  ///< Smallest TCP-prior distance since the prior was set.
  double stage1_best_t_s_ = 0.0;      ///< When it was last improved by stage1_progress_m.
  /// Priors the wrist camera did not confirm (ConstrainToFourDof'd), oldest first.
  std::vector<geometry::Pose> rejected_priors_;
  bool prior_tentative_ = false;
  double t_start_s_ = -1.0;
  int steps_at_prior_ = 0;
  std::deque<WristSample> wrist_window_;
  cv::Rect wrist_roi_;
  int wrist_failures_ = 0;
  int stage3_small_steps_ = 0;
  int stage3_failures_ = 0;
  std::deque<geometry::Vector6d> stage3_errors_;  ///< e of the last used frames.
  std::optional<Eigen::Vector3d> last_raw_theta_u_;  ///< θu of the last homography, used or not.
  bool bidirectional_ = false;
  bool stage3_geometry_ = false;  ///< Stage 3 runs on the wrist depth (too few matches).
  std::string last_features_;  ///< The last feature measurement's outcome, for messages.
  int last_wrist_matches_ = 0;  ///< Its matches on the task object.
  std::string last_geometry_;  ///< The last geometric measurement's, "" if none was made.
  double last_step_t_s_ = -1.0;
  double last_global_check_t_s_ = -1e9;
  int moved_votes_ = 0;      ///< Consecutive re-checks away from the prior and agreeing.
  geometry::Pose moved_to_;  ///< The last of them.
  /// Last, so that it is destroyed first: it waits for a running job that uses segmenter_ and
  /// registration_.
  std::unique_ptr<GlobalWorker> global_worker_;
};

}  // namespace odil::servo
