#pragma once
// Internal to odil_perception: the silhouette term of the wrist geometric measurement
// (wrist_geometry_estimator.h, issue 21, docs/stage2.md "Silhouette term").
//
// A plain object's shape leaves directions unobserved where its surface is flat (a sleeve lying
// on the table: its shift along the table and its turn about the normal), but its outline
// against the background still fixes them in the image. The demo's bottleneck mask gives the
// outline as 3D points (the mask's contour, lifted with the demo depth); the live frame gives the
// object's pixels by colour (back-projection of the demo object's hue-saturation histogram, as a
// ratio to the live region's own: Swain and Ballard's histogram back-projection), whose signed
// distance field is the residual of each projected contour point. Only colours go in: the
// object's colour against whatever the live background is, not the demo's background.

#include <opencv2/core.hpp>
#include <vector>

#include "odil/camera/rgbd_frame.h"
#include "odil/geometry/kabsch.h"
#include "odil/geometry/pose.h"

namespace odil::perception::internal {

struct SilhouetteModelOptions {
  int contour_step_px = 3;  ///< Every this many contour pixels becomes a point.
  double min_depth_m = 0.07;
  double max_depth_m = 1.0;
};

/// The live object silhouette in a region of interest: φ (px), positive outside the object,
/// negative inside, zero on its outline, and its gradient.
struct LiveSilhouette {
  cv::Rect roi;                      ///< In the full frame; φ and its gradients are of this size.
  cv::Mat phi_px, dphi_du, dphi_dv;  ///< CV_32F.
  int object_pixels = 0;
  bool empty() const { return phi_px.empty(); }
  /// φ and ∇φ at a full-frame pixel (bilinear); false outside the roi's interior.
  bool Sample(const Eigen::Vector2d& uv, double* phi, Eigen::Vector2d* gradient) const;
};

class SilhouetteModel {
 public:
  SilhouetteModel() = default;
  /// Takes the outline of `mask` in `bottleneck`. Contour pixels next to the image border (the
  /// frame cuts the object there) or next to a nearer surface (an occluder: the gripper in front
  /// of the object) are left out: they are not the object's outline.
  SilhouetteModel(const camera::RgbdFrame& bottleneck, const cv::Mat& mask,
                  const SilhouetteModelOptions& options);

  /// Contour points in the bottleneck camera frame (m).
  const std::vector<Eigen::Vector3d>& contour_CwB() const { return contour_CwB_; }
  /// The object's pixels in `roi` of `live` by colour, and their signed distance field. Empty if
  /// fewer than min_pixels object-coloured pixels.
  LiveSilhouette Observe(const camera::RgbdFrame& live, const cv::Rect& roi, int min_pixels) const;

 private:
  std::vector<Eigen::Vector3d> contour_CwB_;
  std::vector<double> object_histogram_;  ///< Normalised, color_bins.h's default binning.
};

/// The Gauss-Newton contribution of the silhouette at pose X (p_Cw = X p_CwB) in object-centred
/// coordinates ξ' = [δu; δθ] about c_Cw (as the geometric term's): J per contour point is
/// ∇φ · ∂π/∂p · [I, -[p - c]×], scaled by z/f so that it is in metres like a point-to-plane
/// row (an outline normal's share of the information, comparable with a surface normal's).
struct SilhouetteNormalEquations {
  geometry::Matrix6d H = geometry::Matrix6d::Zero();  ///< Σ w Jᵀ J (normalised J).
  geometry::Vector6d g = geometry::Vector6d::Zero();  ///< Σ w Jᵀ r (r in metres: φ z/f).
  int num_points = 0;          ///< Contour points that project into the live silhouette's roi.
  int num_inliers = 0;         ///< Of them, within 3 Huber widths of the outline.
  double rms_px = 0.0;         ///< RMS φ of the inliers.
  double metres_per_px = 0.0;  ///< Mean z / f of the points.
};
SilhouetteNormalEquations SilhouetteEquations(const std::vector<Eigen::Vector3d>& contour_CwB,
                                              const LiveSilhouette& live,
                                              const camera::Intrinsics& K,
                                              const geometry::Pose& X_CwCwB,
                                              const Eigen::Vector3d& c_Cw, double huber_px);

}  // namespace odil::perception::internal
