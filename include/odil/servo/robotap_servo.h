#pragma once
// Baseline "RoboTAP" of the paper's Table II (Vecerik et al. 2024, Section IV-B), wrist camera
// only, started ~10 cm above the bottleneck as the paper did for the baselines. The original
// tracks demonstration-selected points with TAPIR and runs image-based visual servoing (IBVS)
// on them. Here:
//   * TAPIR's weights cannot be obtained. Points are acquired by matching the bottleneck's
//     features inside its mask (perception::FeatureExtractor + Matcher: SIFT, mutual NN + ratio)
//     against the live frame, then tracked frame to frame with pyramidal Lucas-Kanade
//     (Bouguet's formulation, TrackPointsPyramidalLk below: cv::calcOpticalFlowPyrLK lives in
//     opencv_video, which the servo module does not link yet; the function has the same
//     window / levels / termination parameters) with a forward-backward check standing in for TAPIR's
//     occlusion output; when fewer than reacquire_below_points survive, they are re-acquired by
//     matching again. No outlier model beyond that, as the original.
//   * IBVS is the classic point-feature law (Chaumette & Hutchinson 2006): s the normalized
//     image coordinates of the tracked points, s* those of their bottleneck keypoints,
//     v = −λ L⁺ (s − s*) with each point's interaction matrix at its live depth, a camera body
//     twist mapped to the TCP through the calibrated hand-eye (EndEffectorTwistInBase).
//   * 4-DoF (default, the paper ran RoboTAP only in its 4-DoF conditions): the least-squares
//     problem is solved over [v_R; ω_z] (TCP translation and yaw in R), and the tilt is held at
//     the demo bottleneck's, as ThreeStageServoOptions::six_dof = false.
//
// Phases in StepRecord::stage: kStage1 while servoing, then kConverged / kFailed.

#include <Eigen/Core>
#include <memory>
#include <opencv2/core.hpp>
#include <optional>
#include <string>
#include <vector>

#include "odil/kinematics/arm_model.h"
#include "odil/kinematics/differential_ik.h"
#include "odil/perception/features.h"
#include "odil/perception/matcher.h"
#include "odil/perception/wrist_pose_estimator.h"
#include "odil/servo/three_stage_servo.h"
#include "odil/servo/visual_servo.h"

namespace odil::servo {

struct RoboTapServoOptions {
  bool six_dof = false;  ///< See the header comment (4-DoF: translation + yaw, tilt held).
  double control_period_s = 0.1;  ///< The paper's 10 Hz.

  // --- Acquisition by matching (the TAPIR query points' first positions) ---
  /// Bottleneck features inside the wrist mask, live features on the whole frame. SIFT at full
  /// resolution (downscale 1): the tracked points are then the precise SIFT keypoints, and the
  /// start's 1.4x scale change keeps them in SIFT's range.
  perception::FeatureOptions features = [] {
    perception::FeatureOptions o;
    o.downscale = 1.0;
    return o;
  }();
  perception::MatcherOptions matcher;  ///< Mutual NN + Lowe ratio 0.8.
  /// Acquisition needs at least this many matches; the tracked set is re-acquired when fewer
  /// than reacquire_below_points survive tracking. IBVS needs ≥ 3 points for 6 DoF; 8 leaves a
  /// margin for the points' noise and the depth checks.
  int min_points = 8;
  int reacquire_below_points = 20;
  /// Acquired pairs off the epipolar geometry of the bottleneck and live views by more than
  /// this (pixels; a fundamental matrix by MAGSAC++, cv::findFundamentalMat) are dropped before
  /// tracking: TAPIR's tracks come from a global search and a refinement and are rarely wrong,
  /// our ratio-test matches are (a wrong pair is a residual IBVS cannot remove: the servo
  /// stalled at 5-11 px without this). 0 keeps every match.
  double acquisition_epipolar_px = 2.0;

  // --- KLT tracking (TrackPointsPyramidalLk) ---
  /// 21 px window and 3 pyramid levels (OpenCV's defaults are 21 / 3): ±~80 px per frame, far
  /// above the ~15 px a 0.12 m/s TCP moves the image per period at 0.3 m.
  int klt_window_px = 21;
  int klt_pyramid_levels = 3;
  int klt_max_iterations = 30;
  double klt_epsilon_px = 0.01;
  /// A point is lost when tracking it back to the previous frame misses its start by more
  /// than this (forward-backward check): drift and occlusion, TAPIR's "occluded" flag.
  double klt_max_forward_backward_px = 0.5;

  // --- IBVS ---
  /// λ (1/s) of v = −λ L⁺ (s − s*): ODIL's stage-3 gain (1/s, time constant 1 s).
  double gain_per_s = 1.0;
  double max_speed_m_s = 0.12;  ///< ODIL's TCP limits (ThreeStageServoOptions).
  double max_angular_rad_s = 0.6;
  /// Depth of each point: the live depth at its pixel (lifting's validity rules), else its
  /// bottleneck depth; a point with neither is left out of the law.
  perception::WristPoseEstimatorOptions lifting;

  // --- Convergence and failure ---
  /// Converged when the mean pixel error |p − p*| of the tracked points is below this for
  /// converge_window consecutive frames: 2 px at fx ≈ 430 px and 0.25 m is ~1.2 mm (1 px, until
  /// session 9, was below what the 4-DoF law reaches with the tilt held under the hand-eye
  /// calibration error: lift_rack and uncover_scissor seed 1 settled at 1.36-1.38 px, 0.4-0.7
  /// mm from the bottleneck, and "stalled").
  double converged_px = 2.0;
  int converge_window = 3;
  /// IBVS with mismatched or drifted points settles where the least-squares residual is
  /// smallest, above converged_px: when the mean pixel error has not improved by
  /// stall_improvement_px for stall_steps frames (3 s), the points are re-acquired
  /// (stall_reacquisitions times), then the servo fails with "stalled" instead of waiting for
  /// the timeout. Measured in simulation before the epipolar check: it settled at 5-11 px,
  /// 1-2 cm off.
  double stall_improvement_px = 0.05;
  int stall_steps = 30;
  /// A stall first re-acquires the points by matching (fresh pairs replace drifted tracks) up
  /// to this many times; then it fails.
  int stall_reacquisitions = 2;
  /// Frames in a row with fewer than min_points usable points (arm holding still) before
  /// failing with "lost".
  int max_lost_steps = 30;
  double timeout_s = 60.0;

  kinematics::DifferentialIkOptions ik;

  /// Throws std::invalid_argument naming the bad field ("RoboTapServoOptions.<field>").
  void Validate() const;
};

/// Pyramidal Lucas-Kanade (Bouguet 2000): tracks each of `points` (pixels of `previous`) into
/// `current` (both CV_8UC1 of one size) by Gauss-Newton on the window_px x window_px patch,
/// coarse to fine over `levels` pyramid levels above full resolution, at most max_iterations
/// per level, stopping when the update is below epsilon_px. `tracked` gets one position per
/// point and `ok` false where the patch's gradient matrix is singular (no texture), the
/// iteration left the image or did not converge. Checked: image types and sizes, window odd >= 3.
void TrackPointsPyramidalLk(const cv::Mat& previous, const cv::Mat& current,
                            const std::vector<cv::Point2f>& points, int window_px, int levels,
                            int max_iterations, double epsilon_px,
                            std::vector<cv::Point2f>* tracked, std::vector<bool>* ok);

/// The interaction matrix of a normalized image point s = (x, y) = (X/Z, Y/Z) of a static point
/// at depth Z_m > 0 for the camera body twist [v; ω] (in the camera frame): ṡ = L [v; ω],
///   L = [ −1/Z   0    x/Z   xy      −(1+x²)   y ]
///       [  0    −1/Z  y/Z   1+y²    −xy      −x ]
/// (Chaumette & Hutchinson 2006, Eq. 11). Checked: Z_m > 0 and finite.
Eigen::Matrix<double, 2, 6> PointInteractionMatrix(double x, double y, double Z_m);

/// One IBVS point: current and desired normalized coordinates and the depth for L.
struct IbvsPoint {
  Eigen::Vector2d s;
  Eigen::Vector2d s_star;
  double Z_m = 0.0;
};

/// The IBVS twist u = −λ (L G)⁺ (s − s*) over the stacked points, where G (6 x k) maps the
/// controlled velocity u to the camera body twist (identity for full 6-DoF camera control).
/// The pseudo-inverse is a complete orthogonal decomposition (minimum norm for rank-deficient
/// stacks). Returns nullopt for fewer points than k / 2 (rounded up) or non-finite input.
[[nodiscard]] std::optional<Eigen::VectorXd> IbvsVelocity(const std::vector<IbvsPoint>& points,
                                                          const Eigen::MatrixXd& G,
                                                          double gain_per_s);

class RoboTapServo final : public VisualServo {
 public:
  /// Extracts the bottleneck features inside the wrist mask. Throws std::invalid_argument for
  /// invalid options, a model of another arm, a malformed wrist frame or mask, or fewer than
  /// min_points bottleneck features.
  RoboTapServo(BottleneckViews views, const kinematics::ArmModel& servo_arm_model,
               RoboTapServoOptions options = {});
  ~RoboTapServo() override;

  std::string name() const override { return "robotap"; }
  bool WantsGlobalFrame(double) const override { return false; }
  bool WantsWristFrame() const override { return !done(); }
  StepRecord Step(const StepInputs& inputs) override;
  Stage stage() const override { return stage_; }
  const std::string& failure_reason() const override { return failure_reason_; }
  /// The TCP pose at convergence.
  std::optional<geometry::Pose> X_RBt() const override { return X_RBt_final_; }
  const RoboTapServoOptions& options() const { return options_; }
  /// Times the tracked set was (re-)acquired by matching.
  int acquisitions() const { return acquisitions_; }

 private:
  /// Matches the bottleneck features against `live`; replaces the tracked set. False if fewer
  /// than min_points matches.
  bool Acquire(const camera::RgbdFrame& live, const cv::Mat& gray);
  /// KLT from the previous frame; drops lost points.
  void Track(const cv::Mat& gray);
  void Fail(const std::string& why, StepRecord* record);

  BottleneckViews views_;
  kinematics::ArmModel model_;
  RoboTapServoOptions options_;
  kinematics::DifferentialIk ik_;
  std::unique_ptr<perception::FeatureExtractor> extractor_;
  std::unique_ptr<perception::Matcher> matcher_;
  perception::FeatureSet bottleneck_features_;
  std::vector<double> bottleneck_depth_m_;  ///< Per bottleneck feature, 0 if invalid.

  // Tracked points: live pixel and the index of its bottleneck feature (the desired pixel).
  std::vector<cv::Point2f> live_px_;
  std::vector<int> target_;
  cv::Mat previous_gray_;

  Stage stage_ = Stage::kStage1;
  std::string failure_reason_;
  std::optional<geometry::Pose> X_RBt_final_;
  double t_start_s_ = -1.0;
  int small_steps_ = 0;
  int lost_steps_ = 0;
  int acquisitions_ = 0;
  double best_mean_px_ = 1e9;
  int steps_without_progress_ = 0;
  int stall_reacquisitions_done_ = 0;
  bool reacquire_next_ = false;
};

}  // namespace odil::servo
