#pragma once
// Stage two's second wrist-camera measurement (issue 21, docs/stage2.md "Geometric
// measurement"): the same relative pose δ = X_CwCwB as WristPoseEstimator, from the object's
// shape instead of its print. The demo's masked bottleneck wrist cloud is registered to the live
// wrist cloud by point-to-plane ICP (Open3D), started from a guess (the UKF's current estimate,
// mapped through Eq. 3). A plain object gives the feature matcher nothing; its shape, at 10-30 cm
// with a D405's sub-millimetre depth noise, still fixes the pose, or some of it.
//
// The covariance comes from the registration itself: the Gauss-Newton information matrix of the
// point-to-plane residuals at the solution, H = Σ Jᵢᵀ Jᵢ, times the residual variance. A flat face
// constrains only its normal's translation and the two tilts; a cylinder leaves its axis's
// translation and rotation free. Those directions have (near-)zero information: they are
// reported as unobserved, the estimate keeps the guess's value along them, and the covariance
// gives them unobserved_std_m, so that a filter holds them at its prior instead of converging to
// an arbitrary pose.
//
// Only images, masks and intrinsics go in; never simulator ground truth.

#include <memory>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "odil/camera/rgbd_frame.h"
#include "odil/geometry/kabsch.h"
#include "odil/geometry/pose.h"

namespace odil::perception {
namespace internal {
class SilhouetteModel;  // silhouette_term.h, private to the module.
}

enum class WristGeometryStatus {
  kOk,
  kInvalidInput,  ///< Malformed live frame or guess.
  kTooFewPoints,  ///< Too few live points near the predicted object (out of view, no depth).
  kPoorFit,       ///< The registration converged to a fit worse than min_fitness / max_rmse_m.
  kUnobservable,  ///< Fewer than min_observed_dofs directions are observed.
};
const char* ToString(WristGeometryStatus status);

struct WristGeometryOptions {
  /// Voxel sizes (m) of the two ICP passes. The fine 2 mm is ~2 D405 pixels at 0.2 m: the cloud
  /// keeps the object's edges (which fix its in-plane pose) at a few thousand points.
  double coarse_voxel_m = 0.004;
  double fine_voxel_m = 0.002;
  /// Normals (the live cloud's, for point-to-plane) from neighbours within this radius.
  double normal_radius_m = 0.008;
  /// Correspondence distances of the two passes (m). The coarse 2 cm takes a guess that is off
  /// by the global prior's error (~1-2 cm, a few degrees); the fine 5 mm only the object's own
  /// surface, not the table a few mm below its edge.
  double coarse_correspondence_m = 0.02;
  double fine_correspondence_m = 0.005;
  int coarse_max_iterations = 30;
  int fine_max_iterations = 30;
  /// The live cloud is cropped to the predicted object's bounding box grown by this (m): room for
  /// the guess's error, and no far background for the ICP to slide onto.
  double crop_margin_m = 0.03;
  /// Live depth is lifted at every `live_stride`-th pixel (2: a quarter of the pixels, still
  /// denser than fine_voxel_m at the wrist camera's range).
  int live_stride = 2;
  double min_depth_m = 0.07;  ///< D405 Min-Z (as WristPoseEstimatorOptions).
  double max_depth_m = 1.0;
  /// At least this many bottleneck object points after the fine voxel grid, and this many live
  /// points in the crop.
  int min_points = 100;
  /// Accepted when at least this fraction of the bottleneck object points has a live point within
  /// fine_correspondence_m at the solution, and the RMS point-to-plane residual of those is below
  /// max_rmse_m. 0.6 allows the part of the object the live view does not see (self-occlusion
  /// after a move, the gripper in front).
  double min_fitness = 0.6;
  double max_rmse_m = 0.0025;
  /// Floor on the residual σ used for the covariance (m): the D405's noise at 0.2-0.3 m.
  double min_sigma_m = 0.001;
  /// Factor on the point count in the covariance: neighbouring points on a voxel grid share
  /// their depth noise (the D405's is spatially correlated over several pixels), so N points
  /// carry the information of fewer. σ²H⁻¹ is multiplied by this (>= 1).
  double correlation_factor = 10.0;
  /// A direction of the scaled information matrix (rotation × the object's RMS radius, so both
  /// are in metres) is observed when its 1σ is at most this (m); otherwise it is unobserved and
  /// held at the guess.
  double max_observed_std_m = 0.004;
  /// ... and when its eigenvalue per correspondence is at least this: the share of the points
  /// whose surface faces that direction (an edge of a box seen mostly from above). The normals'
  /// own noise (a few degrees at the D405's noise) gives a plane ~0.003 in-plane per point.
  double min_information_fraction = 0.02;
  /// The std given to unobserved directions (m, and m / radius for rotations): five times the
  /// global prior's 2 cm, i.e. no information, but not so large that the normals' noise, which
  /// tilts an unobserved eigenvector by ~0.5 %, leaks centimetres into the observed ones.
  double unobserved_std_m = 0.1;
  /// Refused (kPoorFit) when the observed part of the correction moves the object's centre by
  /// more than this, or turns it by more: ICP refines a guess whose error is a stage-1 prior's
  /// (1-2 cm, a few degrees); farther away it found another fit. Measured with `odil bench
  /// matchers --plain` (docs/stage2.md): without the limit, views 15 cm or 30-75° from the
  /// bottleneck gave accepted fits 5-14 cm and 30-87° off from guesses 1 cm / 3° off.
  double max_correction_m = 0.03;
  double max_correction_rad = 0.2;
  /// Below this many observed directions the measurement is refused (kUnobservable).
  int min_observed_dofs = 1;

  // --- Silhouette term (docs/stage2.md "Silhouette term") ---
  /// The object's outline in the live image, found by its colours, fixes what its shape leaves
  /// free (a flat sleeve's shift along the table and its turn). Its residual is the signed
  /// distance (px) from each projected demo outline point to the live outline, solved jointly
  /// with the point-to-plane residuals by Gauss-Newton from the ICP's solution; its information
  /// adds to theirs, and a direction counts as observed if either term's per-point share
  /// reaches min_information_fraction.
  bool use_silhouette = true;
  /// Every this many pixels of the demo mask's outer contour becomes an outline point.
  int silhouette_contour_step_px = 3;
  /// The live outline is searched in the predicted object's image box grown by this (px).
  int silhouette_margin_px = 30;
  /// Below this many outline points (demo or projected into the live region), or object-coloured
  /// live pixels, the term is not used.
  int silhouette_min_points = 30;
  /// Floor on the outline residual's σ (px), and the factor for neighbouring outline points
  /// sharing their error (the colour boundary moves as a whole with shading; the outline's depth
  /// is the demo's at the mask's edge, a few mm off on a side face seen at a slant): as
  /// correlation_factor. With these, 300 outline points weigh about a third of 2000 surface
  /// points, so the shape keeps what it observes (its tilt) and the outline decides the rest.
  double silhouette_sigma_px = 2.0;
  double silhouette_correlation_factor = 10.0;
  /// Huber width of the outline residual (px): a part of the outline hidden by the gripper or
  /// another object pulls with a bounded force.
  double silhouette_huber_px = 2.0;
  int silhouette_iterations = 15;
  /// The outline is refused (the measurement falls back to the shape alone) unless this share of
  /// its points ends within 3 Huber widths of the live outline with at most this RMS.
  double silhouette_min_inlier_fraction = 0.6;
  double silhouette_max_rms_px = 3.0;

  /// Throws std::invalid_argument naming the bad field.
  void Validate() const;
};

struct WristGeometryEstimate {
  WristGeometryStatus status = WristGeometryStatus::kInvalidInput;
  std::string message;  ///< Why, when status != kOk; a summary otherwise.

  /// δ = X_CwCwB, as WristEstimate::X_CwCwB (p_Cw ≈ δ p_CwB); the guess along unobserved
  /// directions. Identity unless ok().
  geometry::Pose X_CwCwB;
  /// Covariance of δ's error as [Δt (m); Δθu (rad)] in Cw (geometry::PoseError's convention, as
  /// WristEstimate::covariance); unobserved directions get unobserved_std_m. Zero unless ok().
  geometry::Matrix6d covariance = geometry::Matrix6d::Zero();

  int num_bottleneck_points = 0;  ///< Object points registered (fine voxel grid).
  int num_live_points = 0;        ///< Live points in the crop (fine voxel grid).
  int num_correspondences = 0;    ///< Bottleneck points with a live point at the solution.
  double fitness = 0.0;           ///< num_correspondences / num_bottleneck_points.
  double rmse_m = 0.0;            ///< RMS point-to-plane residual over the correspondences.
  /// Directions with information (0-6), and a description of the unobserved ones, e.g.
  /// "translation along (0.00, 0.99, 0.10); rotation about (0.01, 0.99, 0.10)".
  int observed_dofs = 0;
  std::string unobserved;
  /// The same as axes in Cw (unit): the translations and the rotations (about the object's
  /// centre) that the unobserved directions contain.
  std::vector<Eigen::Vector3d> unobserved_translations, unobserved_rotations;
  /// Outline points used (0: the silhouette term was not used) and their RMS residual (px).
  int silhouette_points = 0;
  double silhouette_rms_px = 0.0;
  double total_ms = 0.0;

  bool ok() const { return status == WristGeometryStatus::kOk; }
};

class WristGeometryEstimator {
 public:
  /// Lifts and caches the bottleneck object cloud (masked, on the fine voxel grid). Throws
  /// std::invalid_argument (load-time input: demo files) for invalid options, an invalid frame,
  /// a mask of the wrong type or size, or a mask with no valid depth. An object with fewer than
  /// min_points points is not an error here: every Estimate then reports kTooFewPoints.
  WristGeometryEstimator(const camera::RgbdFrame& bottleneck, const cv::Mat& bottleneck_mask,
                         const WristGeometryOptions& options = {});

  /// Registers the bottleneck cloud to `live`, starting from `X_CwCwB_guess`. Never throws;
  /// never returns a made-up pose.
  [[nodiscard]] WristGeometryEstimate Estimate(const camera::RgbdFrame& live,
                                               const geometry::Pose& X_CwCwB_guess) const;

  const WristGeometryOptions& options() const { return options_; }
  int num_bottleneck_points() const { return static_cast<int>(p_CwB_.size()); }
  /// RMS distance of the bottleneck points from their centroid (m): the length that makes a
  /// rotation comparable with a translation in the observability test.
  double object_radius_m() const { return radius_m_; }
  /// The bottleneck object points' centroid in the bottleneck camera frame CwB (m).
  const Eigen::Vector3d& centroid_in_bottleneck_camera() const { return centroid_CwB_; }

 private:
  WristGeometryOptions options_;
  std::vector<Eigen::Vector3d> p_CwB_;         ///< Fine grid.
  std::vector<Eigen::Vector3d> p_CwB_coarse_;  ///< Coarse grid.
  Eigen::Vector3d centroid_CwB_ = Eigen::Vector3d::Zero();
  double radius_m_ = 0.0;
  /// The outline and colours of the object (shared: the estimator is copyable and const).
  std::shared_ptr<const internal::SilhouetteModel> silhouette_;
};

/// The guess for Estimate from a bottleneck estimate: the inverse of Eq. (3),
/// δ = (X_RE X_ECw)⁻¹ X_RBt X_ECw.
geometry::Pose WristDeltaFromBottleneck(const geometry::Pose& X_RE, const geometry::Pose& X_ECw,
                                        const geometry::Pose& X_RBt);

}  // namespace odil::perception
