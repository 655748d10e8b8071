#pragma once
// Stage two's wrist-camera measurement (paper Section III-D): the relative pose between the
// wrist camera Cw now and at the demonstration bottleneck, from the bottleneck RGB-D image
// I^B_Cw (+ its object mask) and the current image I_Cw. Only images, masks and intrinsics go
// in; never simulator ground truth.
//
// Pipeline (docs/stage2.md has every threshold and measured timings):
//   1. features: SIFT (default) on the bottleneck image once, in the dilated bounding box of the
//      bottleneck mask (cached); on the live image every call, in the whole frame, a caller's ROI
//      (e.g. the previous estimate's live_object_roi) or the dilated box of a live mask;
//   2. matching: mutual nearest neighbours + Lowe ratio (MutualRatioMatcher), scores in (0, 1];
//   3. unidirectional filtering: drop matches whose bottleneck keypoint is outside the bottleneck
//      mask (background); bi-directional filtering when a live mask is given: also drop those
//      whose live keypoint is outside it (paper Section III-E);
//   4. lifting: both keypoints to 3-D with their own depth image, p_CwB (bottleneck camera
//      frame) and p_Cw (current camera frame), rejecting invalid, out-of-range and edge depth;
//   5. pose: RANSAC + iterative weighted Kabsch (geometry::RansacKabsch) of p_Cw ≈ δ p_CwB, or
//      one weighted / unweighted Kabsch over all pairs (the paper's Table I protocol is "without
//      RANSAC or weights": use_ransac = use_weights = false);
//   6. covariance of δ from the Kabsch Gauss-Newton normal matrix (geometry::KabschCovariance).

#include <memory>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "odil/camera/rgbd_frame.h"
#include "odil/geometry/kabsch.h"
#include "odil/geometry/pose.h"
#include "odil/geometry/ransac.h"
#include "odil/perception/features.h"
#include "odil/perception/matcher.h"

namespace odil::perception {

enum class WristEstimateStatus {
  kOk,
  kInvalidInput,      // Malformed live frame / mask / ROI, or an exception inside OpenCV.
  kTooFewMatches,     // Fewer than min_matches matches survived the mask filtering.
  kTooFewValidDepth,  // Fewer than min_matches of those had valid depth in both images.
  kRansacFailed,      // RANSAC found no consensus of ransac.min_inliers pairs.
  kDegenerate,        // Without RANSAC: the correspondences are collinear (no unique pose).
};

/// Human-readable name, e.g. "kTooFewMatches".
const char* ToString(WristEstimateStatus status);

/// Time of each part of one Estimate call (ms): wall clock, and the calling thread's CPU time
/// (the cost on an idle core; wall time also counts waiting for a core shared with other
/// processes). OpenCV may use extra threads (cv::setNumThreads), which only wall time sees.
struct WristEstimateTiming {
  double features_ms = 0.0;  // Live image: grey conversion, crop, detection and description.
  double matching_ms = 0.0;  // Descriptor matching against the cached bottleneck features.
  double lifting_ms = 0.0;   // Mask filtering and lifting both keypoints of each match to 3-D.
  double ransac_ms = 0.0;    // RANSAC + refits (or the single Kabsch fit) and the covariance.
  double total_ms = 0.0;     // The whole call, including a full-frame retry if one was made.
  double features_cpu_ms = 0.0;
  double matching_cpu_ms = 0.0;
  double lifting_cpu_ms = 0.0;
  double ransac_cpu_ms = 0.0;
  double total_cpu_ms = 0.0;
};

struct WristEstimate {
  WristEstimateStatus status = WristEstimateStatus::kInvalidInput;
  std::string message;  // Why, when status != kOk.

  // δ = X_CwCwB: the wrist camera's bottleneck pose CwB expressed in the current camera frame Cw
  // (the paper's δT^Cw_O), with p_Cw ≈ δ p_CwB for points fixed to the object. Identity unless
  // ok(). BottleneckFromWristEstimate turns it into the test bottleneck X_RBt (Eq. (3)).
  geometry::Pose X_CwCwB;
  // Covariance of δ's error as [Δt (m); Δθu (rad)] in frame Cw, the convention of
  // geometry::PoseError(estimate, truth): first-order, from the inliers' Kabsch residuals
  // (geometry::KabschCovariance), σ floored at options.covariance_min_sigma_m. It assumes
  // independent point errors, so it is optimistic for correlated depth noise; see
  // docs/stage2.md. Zero unless ok().
  geometry::Matrix6d covariance = geometry::Matrix6d::Zero();

  // Diagnostics, filled as far as the pipeline got.
  int num_bottleneck_features = 0;  // Cached bottleneck keypoints (whole detection box).
  int num_live_features = 0;
  int num_raw_matches = 0;     // Matcher output.
  int num_unidirectional = 0;  // ... with the bottleneck keypoint inside the bottleneck mask.
  int num_bidirectional = 0;   // ... and the live keypoint inside the live mask (if given).
  int num_valid_depth = 0;     // ... with valid, in-range, non-edge depth in both images.
  int num_inliers = 0;         // RANSAC inliers (every valid pair without RANSAC).
  double inlier_rmse_m = 0.0;  // RMS 3-D residual over the inliers (weighted if weights).
  int ransac_iterations = 0;
  bool retried_full_frame = false;  // The live ROI failed and the full frame was used instead.
  // Inlier keypoints (full-resolution pixels), parallel: bottleneck image, live image.
  std::vector<cv::Point2f> inlier_pixels_bottleneck, inlier_pixels_live;
  // Bounding box of the live inliers grown by options.live_roi_margin_px: the ROI to pass to the
  // next Estimate call (empty unless ok()).
  cv::Rect live_object_roi;
  WristEstimateTiming timing;

  bool ok() const { return status == WristEstimateStatus::kOk; }
};

struct WristPoseEstimatorOptions {
  FeatureOptions features;  // Detector for both images (SIFT by default).
  MatcherOptions matcher;   // Mutual NN + ratio test by default.

  // RANSAC (5 mm inlier threshold, see geometry::RansacOptions) and weighted Kabsch: the
  // paper's stage-two estimator. Table I of the paper was measured with both off.
  bool use_ransac = true;
  bool use_weights = true;  // Kabsch weights = match scores; false = all 1.
  geometry::RansacOptions ransac = [] {
    geometry::RansacOptions o;
    o.min_inliers = 10;  // See min_matches.
    return o;
  }();

  // At least this many matches must survive the mask filtering, and again have valid depth
  // (3 fix a rigid pose; 10 leaves room for RANSAC to tell a consensus from chance agreement
  // of a few wrong matches, and averages the depth noise down by ~3x).
  int min_matches = 10;

  // Depth validity at a keypoint (both images): the 3x3 pixel neighbourhood of the nearest
  // pixel must be all valid (> 0, finite), within [min_depth_m, max_depth_m], and span at most
  // max(max_depth_jump_m, max_depth_jump_fraction * z) between its nearest and farthest pixel.
  // Keypoints sit on texture and silhouettes, i.e. often on depth edges, where a D4xx mixes
  // foreground and background (the "flying pixels" of docs/camera.md) and a 1-pixel keypoint
  // error would pick the wrong surface.
  double min_depth_m = 0.07;  // D405 Min-Z at 848x480 (datasheet); nearer returns are invalid.
  double max_depth_m = 1.0;   // D405 σ_Z ~ 1 cm at 1 m: farther points only add noise.
  // A smooth surface at 70° incidence spans ~4 mm over 3 pixels at 0.3 m (fx ~ 430 px), plus
  // ~3σ of D405 noise (σ_Z ~ 1 mm at 0.3 m, growing as z²): 1 cm keeps those and rejects a
  // box edge against its table. The fraction lets the threshold grow with distance.
  double max_depth_jump_m = 0.01;
  double max_depth_jump_fraction = 0.03;

  // Bottleneck features are detected in the bottleneck mask's bounding box grown by this margin
  // (px), not only inside the mask: background near the object then matches background instead
  // of being forced onto object features, and is removed by the unidirectional filter.
  int bottleneck_roi_margin_px = 32;
  // With a live mask (bi-directional filtering) the live image is processed only in the mask's
  // bounding box grown by this margin (px).
  int live_mask_margin_px = 32;
  // WristEstimate::live_object_roi is the live inliers' bounding box grown by this margin (px):
  // room for the object to move between calls (at 30 Hz, 48 px is ~12 cm/s at 0.3 m) and for
  // inliers not on the box's outline.
  int live_roi_margin_px = 48;
  // If a call with a live ROI fails, retry once on the whole frame (the object may have left the
  // ROI): costs a second extraction only in that case.
  bool retry_full_frame_on_failure = true;
  // Cap on the live features when the whole frame is searched (no live ROI and no live mask:
  // stage 1, or after the object was lost), instead of features.max_features. The detector keeps
  // its strongest responses, and a high-contrast background (4dof+'s backdrops and table prints)
  // then takes the whole budget: on place_in_cooker 6dof+ seed 1, with 500 the wrist camera made
  // 0 inliers of 2-8 matches all the way to a right prior (6.9 mm off) and stage 1 gave up; with
  // 2000, 28 inliers at 3.2 s and the trial succeeded. The matching costs more only on these
  // frames (wrist step 21 -> 31 ms median there). <= features.max_features: no separate cap. Only
  // the constructor that builds its extractor from `features` applies it.
  int full_frame_max_features = 2000;

  // Floor on the per-point σ in the covariance (m): D405 depth noise at 0.3 m is ~1 mm, so a
  // smaller fitted σ (noiseless simulation, lucky frame) is not believed.
  double covariance_min_sigma_m = 0.001;

  /// Throws std::invalid_argument naming the bad field (nested structs' own Validate included).
  void Validate() const;
};

class WristPoseEstimator {
 public:
  /// Computes and caches the bottleneck features (and their 3-D points) once. `bottleneck` is the
  /// demonstration's wrist-camera RGB-D image I^B_Cw, `bottleneck_mask` its CV_8UC1 object mask.
  /// Throws std::invalid_argument (this is load-time input: demo files) for invalid options, an
  /// invalid frame (camera::ValidateFrame), a mask of the wrong type or size, or a mask with no
  /// object pixels. A bottleneck with too few features is not an error here: every Estimate then
  /// reports kTooFewMatches.
  WristPoseEstimator(const camera::RgbdFrame& bottleneck, const cv::Mat& bottleneck_mask,
                     const WristPoseEstimatorOptions& options = {});

  /// As above with a caller's extractor and matcher (e.g. a learned matcher, issue 8) in place of
  /// the ones options.features / options.matcher would make. Checked: both non-null.
  WristPoseEstimator(const camera::RgbdFrame& bottleneck, const cv::Mat& bottleneck_mask,
                     const WristPoseEstimatorOptions& options,
                     std::unique_ptr<FeatureExtractor> extractor, std::unique_ptr<Matcher> matcher);

  /// Estimates δ = X_CwCwB from the live wrist-camera frame. `live_mask`: empty = none, else the
  /// live object mask (CV_8UC1 of the frame's size) for bi-directional filtering. `live_roi`:
  /// empty = whole frame, else only this rectangle of the live image is searched (pass the
  /// previous estimate's live_object_roi; see retry_full_frame_on_failure). Never throws and
  /// never returns a made-up pose: malformed input gives kInvalidInput with a message.
  /// Not thread-safe (the extractor has state).
  [[nodiscard]] WristEstimate Estimate(const camera::RgbdFrame& live,
                                       const cv::Mat& live_mask = cv::Mat(),
                                       const cv::Rect& live_roi = cv::Rect());

  const WristPoseEstimatorOptions& options() const { return options_; }
  /// The cached bottleneck features (whole detection box, before mask filtering).
  const FeatureSet& bottleneck_features() const { return bottleneck_features_; }
  /// Number of cached bottleneck keypoints inside the mask with valid depth: an upper bound on
  /// the usable correspondences.
  int num_usable_bottleneck_features() const { return num_usable_bottleneck_; }
  /// Time the one-off bottleneck extraction took (ms).
  double bottleneck_features_ms() const { return bottleneck_features_ms_; }

 private:
  WristEstimate EstimateOnce(const camera::RgbdFrame& live, const cv::Mat& live_mask,
                             const cv::Rect& live_roi);

  WristPoseEstimatorOptions options_;
  std::unique_ptr<FeatureExtractor> extractor_;
  /// extractor_ with full_frame_max_features, or null (then extractor_ is used).
  std::unique_ptr<FeatureExtractor> full_frame_extractor_;
  std::unique_ptr<Matcher> matcher_;
  camera::RgbdFrame bottleneck_;
  cv::Mat bottleneck_mask_;
  FeatureSet bottleneck_features_;
  // Per bottleneck keypoint: inside the mask, depth valid, and its point p_CwB.
  std::vector<bool> bottleneck_in_mask_, bottleneck_depth_ok_;
  std::vector<Eigen::Vector3d> p_CwB_;
  int num_usable_bottleneck_ = 0;
  double bottleneck_features_ms_ = 0.0;
};

/// Paper Eq. (3): the test bottleneck (EE pose in the robot frame R) implied by a wrist-camera
/// estimate, X_RBt = X_RE * X_ECw * δ * X_ECw⁻¹, with X_RE the current end-effector pose, X_ECw
/// the (calibrated, hence imprecise) hand-eye transform and δ = X_CwCwB from Estimate.
geometry::Pose BottleneckFromWristEstimate(const geometry::Pose& X_RE, const geometry::Pose& X_ECw,
                                           const geometry::Pose& X_CwCwB);

/// The covariance of Eq. (3)'s X_RBt implied by WristEstimate::covariance (δ's, in Cw), in the
/// convention of the bottleneck UKF's state (docs/ukf.md): [Δt; Δθ] = PoseError(X_RBt_est,
/// X_RBt_true), both in R. First order: with A = X_RE X_ECw and b = R_δ t_{X_ECw⁻¹}, the error
/// maps by J = [R_A, -R_A [b]x; 0, R_A], so the result is J Σ Jᵀ. X_RE and X_ECw are treated as
/// exact (add their uncertainty separately if the filter models it).
geometry::Matrix6d BottleneckCovarianceFromWristEstimate(const geometry::Pose& X_RE,
                                                         const geometry::Pose& X_ECw,
                                                         const geometry::Pose& X_CwCwB,
                                                         const geometry::Matrix6d& cov_CwCwB);

/// The 3-D point p_CQ seen at keypoint (u, v) (full-resolution pixels) of `frame`, if its depth
/// is valid by the rules of WristPoseEstimatorOptions (3x3 neighbourhood valid, in range, no
/// edge); depth is the bilinear interpolation of inverse depth over the 4 pixels around (u, v),
/// exact on planes (1/z is affine in (u, v) there). Returns false otherwise. Checked: depth_m is
/// CV_32FC1.
[[nodiscard]] bool LiftKeypoint(const camera::RgbdFrame& frame, double u, double v,
                                const WristPoseEstimatorOptions& options, Eigen::Vector3d* p_CQ);

}  // namespace odil::perception
