#pragma once
// Stage three's wrist-camera measurement (paper Section III-E): the homography of a (virtual)
// plane of the object between the demonstration's bottleneck image I^B_Cw and the current image
// I_Cw, its decomposition (Eq. 6) and the 2.5-D visual-servoing task function e (Eq. 4) that
// servo::TwoHalfDVelocity regulates to zero. Only images, masks and intrinsics go in.
//
// Frames and direction (docs/stage3.md has the derivation):
//   CwB  the wrist camera at the demonstration bottleneck: the *desired* camera (the paper's *).
//   Cw   the wrist camera now: the *current* camera.
//   m*   normalized coordinates [x*, y*, 1] of a reference point in I^B_Cw (fixed, desired);
//   m    normalized coordinates [x, y, 1] of the same point in I_Cw (current).
// For a point Q on the plane, p_CwQ = R p_CwBQ + t with (R, t) = X_CwCwB, the same δ as stage
// two (docs/stage2.md), and n*ᵀ p_CwBQ = d* (n* the unit normal in CwB, d* > 0 the plane's
// distance from CwB). Hence Z m = (R + t n*ᵀ / d*) Z* m*, i.e. Eq. (5) ρ m = H m* with
// ρ = Z / Z* and Eq. (6) H = R + t n*ᵀ / d*: H maps the bottleneck's normalized points to the
// live image's (cv::findHomography(src = m*, dst = m)). θu = log(R) is the rotation part of
// M(δ) = M(X_CwCwB), as the paper states, so stage two's δ and stage three's θu share one sign.
//
// Pipeline:
//   1. features: bottleneck once (cached, in the dilated mask box), live every call (whole
//      frame, or the dilated box of the mask used for bi-directional filtering);
//   2. matching (MutualRatioMatcher) and mask filtering: unidirectional (bottleneck keypoint in
//      the bottleneck mask) always; bi-directional (live keypoint in a live mask) on request,
//      where the live mask is the caller's or, as in the paper, the bottleneck mask itself
//      (dilated a little), which holds once e is small;
//   3. H by MAGSAC++ (cv::USAC_MAGSAC) on normalized coordinates, scaled so its middle singular
//      value is 1 (then H = R + t n*ᵀ / d* exactly, Eq. 6) with ρ > 0;
//   4. m*: the inlier with the smallest transfer error |π(H m*) − m| (most likely on the plane)
//      whose bottleneck depth is valid; m = π(H m*) (Eq. 5); ρ = Z(m) / Z*(m*) from the two
//      depth images where both are valid, else the third component of H m* (H's scale);
//   5. decomposition (cv::decomposeHomographyMat with K = I, since H is already normalized):
//      four solutions, two after the cheirality test (cv::filterHomographyDecompByVisibleRefpoints
//      on the normalized inliers), then the one consistent with the previous frame (temporal
//      consistency; on the first frame the normal fitted to the bottleneck depth decides);
//   6. e = [ρ x − x*, ρ y − y*, ρ − 1, θu] (Eq. 4).

#include <Eigen/Core>
#include <memory>
#include <opencv2/core.hpp>
#include <optional>
#include <string>
#include <vector>

#include "odil/camera/rgbd_frame.h"
#include "odil/geometry/pose.h"
#include "odil/perception/features.h"
#include "odil/perception/matcher.h"

namespace odil::perception {

enum class HomographyStatus {
  kOk,
  kBadInput,              // Malformed live frame / mask, size mismatch, or an OpenCV exception.
  kTooFewMatches,         // Fewer than min_matches matches survived the mask filtering.
  kHomographyFailed,      // MAGSAC++ found no H, fewer than min_inliers inliers, or a singular H.
  kNoReferencePoint,      // No inlier has a valid bottleneck depth (Z* for Eq. 5 / the law).
  kNoAdmissibleSolution,  // No decomposition of H passed the cheirality test.
};

/// Human-readable name, e.g. "kTooFewMatches".
const char* ToString(HomographyStatus status);

/// One solution of Eq. (6), H = R + (t / d*) n*ᵀ, in the frames of the file comment.
struct HomographyDecomposition {
  Eigen::Matrix3d R_CwCwB = Eigen::Matrix3d::Identity();     // Rotation of δ = X_CwCwB.
  Eigen::Vector3d t_CwCwB_over_d = Eigen::Vector3d::Zero();  // δ's translation / d* (unitless).
  // Unit plane normal in CwB, oriented away from the camera (n*ᵀ p = d* > 0 on the plane).
  // Zero when H is a pure rotation (t = 0: the plane is not observable).
  Eigen::Vector3d n_CwB = Eigen::Vector3d::Zero();
};

/// How Estimate chose among the admissible decompositions.
enum class DecompositionSelection {
  kNone,              // Not chosen (failure before step 5).
  kSingle,            // Only one solution survived (or H was a pure rotation).
  kTemporal,          // Closest to the previous frame's choice (the paper's rule).
  kDepthNormal,       // No previous frame: the normal closest to the bottleneck depth's plane.
  kSmallestRotation,  // No previous frame and no depth normal: the smaller rotation.
};
const char* ToString(DecompositionSelection selection);

/// Wall-clock time of each part of one Estimate call (ms), and the calling thread's CPU time of
/// the whole call.
struct HomographyTiming {
  double features_ms = 0.0;       // Live image features.
  double matching_ms = 0.0;       // Matching and mask filtering.
  double homography_ms = 0.0;     // MAGSAC++.
  double decomposition_ms = 0.0;  // m*, ρ, decomposition, cheirality, selection, e.
  double total_ms = 0.0;
  double total_cpu_ms = 0.0;
};

struct HomographyEstimate {
  HomographyStatus status = HomographyStatus::kBadInput;
  std::string message;  // Why, when status != kOk.

  // H in normalized coordinates, m ∝ H m* (bottleneck -> live), scaled so that its middle
  // singular value is 1 and ρ > 0: H = R + (t / d*) n*ᵀ (Eq. 6). Zero unless a homography was
  // found.
  Eigen::Matrix3d H_CwCwB = Eigen::Matrix3d::Zero();

  // Eq. (5). m*, m are normalized homogeneous coordinates (third component 1); the pixels are
  // full-resolution (u, v) of the bottleneck and live images.
  Eigen::Vector3d m_star = Eigen::Vector3d::Zero();
  cv::Point2d m_star_px;
  Eigen::Vector3d m = Eigen::Vector3d::Zero();
  cv::Point2d m_px;
  double reference_error_px = 0.0;  // m*'s transfer error |π(H m*) − m_matched| (px).
  double Z_star_m = 0.0;            // Depth of m* in the bottleneck image: the law's Z*.
  double Z_m = 0.0;                 // Live depth at m (0 if invalid there).
  double rho = 0.0;                 // ρ = Z / Z* used in e.
  double rho_depth = 0.0;           // Z(m) / Z*(m*) from the depth images (0 if Z invalid).
  double rho_homography = 0.0;      // Third component of H m* (H's scale).
  bool rho_from_depth = false;      // rho == rho_depth (else rho_homography).

  // Step 5: the cheirality-surviving decompositions (1 or 2) and the chosen one.
  std::vector<HomographyDecomposition> solutions;
  int chosen = -1;  // Index into solutions.
  DecompositionSelection selection = DecompositionSelection::kNone;
  HomographyDecomposition decomposition;  // solutions[chosen].
  // Normal of the plane fitted to the inliers' bottleneck 3-D points (CwB, oriented away from
  // the camera), if at least 3 non-collinear inliers have valid depth; zero otherwise.
  Eigen::Vector3d n_CwB_depth = Eigen::Vector3d::Zero();
  // δ = X_CwCwB with metric translation t = (t / d*) d*, d* = Z* n*ᵀ m* (m* on the plane).
  // A by-product for diagnostics and stage hand-over; the law uses e only.
  double d_star_m = 0.0;
  geometry::Pose X_CwCwB;

  Eigen::Vector3d theta_u = Eigen::Vector3d::Zero();  // log(R_CwCwB) (rad), never Euler angles.
  geometry::Vector6d e = geometry::Vector6d::Zero();  // Eq. (4); zero unless ok().

  // Diagnostics, filled as far as the pipeline got.
  bool bidirectional = false;       // A live mask was applied.
  bool retried_full_frame = false;  // The search region failed; this is the whole frame's result.
  int num_bottleneck_features = 0;
  int num_live_features = 0;
  int num_raw_matches = 0;
  int num_unidirectional = 0;  // ... bottleneck keypoint in the bottleneck mask.
  int num_bidirectional = 0;   // ... and live keypoint in the live mask (if applied).
  int num_inliers = 0;         // MAGSAC++ inliers.
  double inlier_rms_px = 0.0;  // RMS transfer error over the inliers (px, live image).
  std::vector<cv::Point2f> inlier_pixels_bottleneck, inlier_pixels_live;

  // The rotation of the inliers lifted to 3-D with both depth images (bottleneck keypoint in
  // CwB, its live match in Cw; Kabsch, refitted without pairs off by more than
  // depth_rotation_max_residual_m): log(R_CwCwB) like theta_u, but from depth, so its components
  // about the camera's x and y axes do not trade off against translation as H's do on a narrow
  // object (docs/stage3.md, "Tilt from depth"). Zero with depth_rotation_ok false when fewer than
  // depth_rotation_min_pairs pairs have valid depth on both sides or they are degenerate.
  bool depth_rotation_ok = false;
  Eigen::Vector3d theta_u_depth = Eigen::Vector3d::Zero();
  int num_depth_pairs = 0;       // Pairs kept in the final fit.
  double depth_rms_m = 0.0;      // Their RMS 3-D residual.
  HomographyTiming timing;

  bool ok() const { return status == HomographyStatus::kOk; }
};

struct HomographyEstimatorOptions {
  FeatureOptions features;  // SIFT at 0.5 by default, as stage two (the paper: SuperPoint).
  MatcherOptions matcher;   // Mutual NN + ratio (the paper: LightGlue).

  // Matches left after the mask filters. 4 fix a homography; 15 let MAGSAC++ tell a plane from
  // the chance agreement of a few wrong matches.
  int min_matches = 15;
  // MAGSAC++ inliers needed to accept H (same reasoning).
  int min_inliers = 12;
  // MAGSAC++'s maximum noise scale (px in the live image; divided by the focal length because H
  // is fitted in normalized coordinates). SIFT keypoints at downscale 0.5 are good to ~0.5 px,
  // so 2 px keeps them while points ~1 cm off the plane at 0.25 m (parallax ≳ 5 px after a few
  // cm of motion) fall out.
  double reprojection_threshold_px = 2.0;
  double confidence = 0.999;  // MAGSAC++ confidence that an all-inlier sample was drawn.
  int max_iterations = 2000;  // MAGSAC++ iterations cap (~1 ms per 100 at 500 matches).
  // Refit H by least squares (DLT + Levenberg-Marquardt) on MAGSAC++'s inliers; docs/stage3.md
  // has the measured effect on θu and n.
  bool refine_on_inliers = true;

  // Depth validity at m* and m: the rules of WristPoseEstimatorOptions (3x3 neighbourhood all
  // valid, in range, no depth edge), same defaults for the same D405 (docs/stage2.md).
  double min_depth_m = 0.07;
  double max_depth_m = 1.0;
  double max_depth_jump_m = 0.01;
  double max_depth_jump_fraction = 0.03;

  // Bottleneck features are detected in the bottleneck mask's box grown by this (px); see
  // WristPoseEstimatorOptions::bottleneck_roi_margin_px.
  int bottleneck_roi_margin_px = 32;
  // With bi-directional filtering the live image is searched only in the live mask's box grown
  // by this (px).
  int live_mask_margin_px = 32;
  // Without it, the live image is searched in the bottleneck mask's box grown by this (px):
  // stage three starts once the object overlaps its bottleneck image (paper Section III-D's
  // transition), so the feature budget (features.max_features) is spent on and near the object
  // instead of the whole frame (measured: ~70 instead of ~42 inliers, docs/stage3.md). Equal to
  // bottleneck_roi_margin_px, the live crop is the bottleneck's crop, so at the bottleneck both
  // images are detected on the same pixel grid and e is exactly 0 (with 96 px, resampling left
  // |e| = 1.5e-3 there). Negative = whole frame. If the region gives too few matches or no
  // homography, the whole frame is tried once (HomographyEstimate::retried_full_frame).
  int live_search_margin_px = 32;
  // When bi-directional filtering uses the bottleneck mask on the live image (no live mask
  // given), the mask is dilated by this (px): at the default switch-over thresholds below the
  // object's image is still up to ~f (|e_ν| + |θu| r / Z*) ≈ 430 (0.01 + 0.035 · 0.3) ≈ 9 px
  // off (r: image-plane radius of the object, normalized), so 12 px keeps its border features.
  int bidirectional_mask_dilation_px = 12;
  // Thresholds on e for BidirectionalFilteringApplies (paper: "when the error e falls below a
  // threshold"): |e_ν| = |Δp| / Z* < 0.01 (2.5 mm at Z* = 0.25 m) and |θu| < 2°.
  double bidirectional_max_translation_error = 0.01;
  double bidirectional_max_rotation_rad = 0.035;

  // Prefer ρ from the depth images (the paper) over H's scale when both depths are valid.
  bool rho_from_depth = true;
  // Temporal consistency: the plane normal is only compared (and remembered) when |t / d*| is at
  // least this, because as t -> 0 the normal becomes unobservable (H -> R) and the decomposed
  // normals are noise: the normal's error is about σ_H / |t / d*|, with σ_H ~ 1e-4 for ~70
  // inliers at 0.3 px (f ~ 433 px), i.e. ~1° at 0.005, while the two solutions' normals were
  // measured ≥ 8° apart down to |t / d*| = 0.015 on the test's approach. Below it the rotations
  // decide, and the two solutions' rotations differ by only O(|t / d*|) there anyway.
  // 0.005 = 1.25 mm at d* = 0.25 m.
  double min_translation_ratio_for_normal = 0.005;

  // HomographyEstimate::theta_u_depth: pairs needed, and the 3-D residual beyond which a pair
  // (a depth edge, a keypoint on the far side of a rim) is dropped before the refit. 4 mm is
  // several times the wrist camera's σ_Z at 0.2-0.3 m (0.4-0.9 mm, docs/camera.md) plus the
  // lateral error of a keypoint (0.5 px ≈ 0.2 mm there).
  int depth_rotation_min_pairs = 8;
  double depth_rotation_max_residual_m = 0.004;

  /// Throws std::invalid_argument naming the bad field (nested structs' own Validate included).
  void Validate() const;
};

class HomographyEstimator {
 public:
  /// Computes and caches the bottleneck features once. `bottleneck` is I^B_Cw, `bottleneck_mask`
  /// its CV_8UC1 object mask. Throws std::invalid_argument (load-time input) for invalid options,
  /// an invalid frame, a mask of the wrong type or size, or a mask with no object pixels.
  HomographyEstimator(const camera::RgbdFrame& bottleneck, const cv::Mat& bottleneck_mask,
                      const HomographyEstimatorOptions& options = {});
  /// As above with a caller's extractor and matcher (e.g. SuperPoint + LightGlue). Checked:
  /// both non-null.
  HomographyEstimator(const camera::RgbdFrame& bottleneck, const cv::Mat& bottleneck_mask,
                      const HomographyEstimatorOptions& options,
                      std::unique_ptr<FeatureExtractor> extractor,
                      std::unique_ptr<Matcher> matcher);

  /// Estimates H, the decomposition and e from the live wrist frame. `bidirectional` applies a
  /// live mask too: `live_mask` if non-empty (CV_8UC1 of the frame's size, not all zero), else
  /// the bottleneck mask dilated by bidirectional_mask_dilation_px (the paper's assumption once
  /// e is small, see BidirectionalFilteringApplies). A non-empty live_mask with bidirectional =
  /// false is ignored. Never throws and never returns a made-up pose: on failure e is zero and
  /// status / message say why. On success the chosen decomposition becomes the reference for
  /// the next call's temporal consistency. Not thread-safe.
  [[nodiscard]] HomographyEstimate Estimate(const camera::RgbdFrame& live,
                                            const cv::Mat& live_mask = cv::Mat(),
                                            bool bidirectional = false);

  /// Forgets the previous frame's decomposition (call when stage three is (re)entered).
  void Reset();
  /// The previous successful frame's chosen decomposition, if any since the last Reset.
  const std::optional<HomographyDecomposition>& previous() const { return previous_; }

  const HomographyEstimatorOptions& options() const { return options_; }
  const FeatureSet& bottleneck_features() const { return bottleneck_features_; }

 private:
  HomographyEstimate EstimateOnce(const camera::RgbdFrame& live, const cv::Mat& mask_live,
                                  const cv::Rect& region);

  HomographyEstimatorOptions options_;
  std::unique_ptr<FeatureExtractor> extractor_;
  std::unique_ptr<Matcher> matcher_;
  camera::RgbdFrame bottleneck_;
  cv::Mat bottleneck_mask_;
  cv::Mat bottleneck_mask_dilated_;  // For bi-directional filtering without a live mask.
  FeatureSet bottleneck_features_;
  std::vector<bool> bottleneck_in_mask_;
  // Previous chosen decomposition; its normal is the last one that was observable.
  std::optional<HomographyDecomposition> previous_;
};

/// The cheirality-surviving decompositions of a normalized homography H (m ∝ H m*; any scale
/// and sign): H is scaled by its middle singular value and decomposed by
/// cv::decomposeHomographyMat with K = I; solutions that put any reference point behind either
/// camera are dropped by cv::filterHomographyDecompByVisibleRefpoints on the normalized points
/// (m_star[i] in CwB, m[i] in Cw; (x, y) = the first two components of [x, y, 1]). If H is a
/// pure rotation (OpenCV then returns one solution with t = n = 0, which its visibility filter
/// would reject) that single solution is returned as is. Empty if H is not finite or singular,
/// or no solution survives. Throws nothing (OpenCV exceptions give an empty result).
std::vector<HomographyDecomposition> DecomposeHomography(const Eigen::Matrix3d& H_CwCwB,
                                                         const std::vector<Eigen::Vector2d>& m_star,
                                                         const std::vector<Eigen::Vector2d>& m);

/// Which of `solutions` (non-empty) to use, and why (paper: "temporal consistency"):
///   * one solution: it (kSingle);
///   * with `previous`: the smallest angle(R_i, R_prev) + angle(n_i, n_prev), the normal term
///     counted only when both |t_i / d*| and the previous normal are observable
///     (|t / d*| >= min_translation_ratio_for_normal, previous normal non-zero): n* lives in the
///     fixed frame CwB, so the true solution keeps it while the other one's normal moves;
///   * else with a non-zero `n_depth` (CwB): the smallest angle(n_i, n_depth);
///   * else the smallest rotation angle (stage three starts near the bottleneck).
/// Returns the index; writes the rule used to `selection` if not null.
int SelectDecomposition(const std::vector<HomographyDecomposition>& solutions,
                        const std::optional<HomographyDecomposition>& previous,
                        const Eigen::Vector3d& n_depth, double min_translation_ratio_for_normal,
                        DecompositionSelection* selection = nullptr);

/// Eq. (4): e = [ρ m − m*, θu] = [ρ x − x*, ρ y − y*, ρ − 1, θu] for normalized m, m* (third
/// components 1). The paper lists ρ − 1 separately; it is ρ m − m*'s third component, so e is
/// 6-D.
geometry::Vector6d TwoHalfDTaskFunction(double rho, const Eigen::Vector3d& m,
                                        const Eigen::Vector3d& m_star,
                                        const Eigen::Vector3d& theta_u);

/// True when e is small enough for bi-directional filtering (paper Section III-E): |e_ν| (the
/// first three components) below bidirectional_max_translation_error and |θu| below
/// bidirectional_max_rotation_rad.
bool BidirectionalFilteringApplies(const geometry::Vector6d& e,
                                   const HomographyEstimatorOptions& options);

}  // namespace odil::perception
