#include "silhouette_term.h"

#include <algorithm>
#include <cmath>
#include <opencv2/imgproc.hpp>

#include "color_bins.h"
#include "odil/camera/intrinsics.h"

namespace odil::perception::internal {
namespace {

Eigen::Vector3d Rgb01(const cv::Vec3b& rgb) {
  return Eigen::Vector3d(rgb[0], rgb[1], rgb[2]) / 255.0;
}

/// The valid depths of the 5x5 window at (u, v) on the object (`want`) or off it (!`want`):
/// their median, or with `nearest` their minimum; 0 if there is none.
double NeighbourhoodDepth(const cv::Mat& depth_m, const cv::Mat& mask, int u, int v, bool want,
                          double min_m, double max_m, bool nearest) {
  std::vector<float> z;
  for (int dv = -2; dv <= 2; ++dv) {
    for (int du = -2; du <= 2; ++du) {
      const int x = u + du, y = v + dv;
      if (x < 0 || y < 0 || x >= depth_m.cols || y >= depth_m.rows) continue;
      if ((mask.at<uchar>(y, x) != 0) != want) continue;
      const float d = depth_m.at<float>(y, x);
      if (d >= min_m && d <= max_m) z.push_back(d);
    }
  }
  if (z.empty()) return 0.0;
  if (nearest) return *std::min_element(z.begin(), z.end());
  std::nth_element(z.begin(), z.begin() + static_cast<std::ptrdiff_t>(z.size() / 2), z.end());
  return z[z.size() / 2];
}

}  // namespace

bool LiveSilhouette::Sample(const Eigen::Vector2d& uv, double* phi,
                            Eigen::Vector2d* gradient) const {
  if (empty()) return false;
  const double x = uv.x() - roi.x, y = uv.y() - roi.y;
  if (!(x >= 1.0 && y >= 1.0 && x < phi_px.cols - 2.0 && y < phi_px.rows - 2.0)) return false;
  const int x0 = static_cast<int>(x), y0 = static_cast<int>(y);
  const double ax = x - x0, ay = y - y0;
  auto bilinear = [&](const cv::Mat& m) {
    return (1 - ay) * ((1 - ax) * m.at<float>(y0, x0) + ax * m.at<float>(y0, x0 + 1)) +
           ay * ((1 - ax) * m.at<float>(y0 + 1, x0) + ax * m.at<float>(y0 + 1, x0 + 1));
  };
  *phi = bilinear(phi_px);
  *gradient = Eigen::Vector2d(bilinear(dphi_du), bilinear(dphi_dv));
  return true;
}

SilhouetteModel::SilhouetteModel(const camera::RgbdFrame& bottleneck, const cv::Mat& mask,
                                 const SilhouetteModelOptions& o) {
  const ColorBinning binning;
  object_histogram_.assign(static_cast<std::size_t>(binning.size()), 0.0);
  double total = 0.0;
  for (int v = 0; v < mask.rows; ++v) {
    for (int u = 0; u < mask.cols; ++u) {
      if (mask.at<uchar>(v, u) == 0) continue;
      object_histogram_[static_cast<std::size_t>(
          ColorBin(Rgb01(bottleneck.rgb.at<cv::Vec3b>(v, u)), binning))] += 1.0;
      total += 1.0;
    }
  }
  if (total <= 0.0) return;
  for (double& h : object_histogram_) h /= total;

  cv::Mat binary = mask != 0;
  std::vector<std::vector<cv::Point>> contours;
  cv::findContours(binary, contours, cv::RETR_EXTERNAL, cv::CHAIN_APPROX_NONE);
  const camera::Intrinsics& K = bottleneck.intrinsics;
  constexpr int kBorderPx = 3;
  // An outside neighbour this much nearer than the object hides it: an occlusion boundary.
  constexpr double kOccluderM = 0.01;
  for (const std::vector<cv::Point>& contour : contours) {
    for (std::size_t i = 0; i < contour.size(); i += static_cast<std::size_t>(o.contour_step_px)) {
      const cv::Point& p = contour[i];
      if (p.x < kBorderPx || p.y < kBorderPx || p.x >= K.width - kBorderPx ||
          p.y >= K.height - kBorderPx) {
        continue;
      }
      const double z = NeighbourhoodDepth(bottleneck.depth_m, binary, p.x, p.y, true, o.min_depth_m,
                                          o.max_depth_m, false);
      if (z <= 0.0) continue;
      const double outside = NeighbourhoodDepth(bottleneck.depth_m, binary, p.x, p.y, false,
                                                o.min_depth_m, o.max_depth_m, true);
      if (outside > 0.0 && outside < z - kOccluderM) continue;
      contour_CwB_.push_back(camera::Lift(K, p.x, p.y, z));
    }
  }
}

LiveSilhouette SilhouetteModel::Observe(const camera::RgbdFrame& live, const cv::Rect& roi_in,
                                        int min_pixels) const {
  LiveSilhouette out;
  const cv::Rect roi = roi_in & cv::Rect(0, 0, live.rgb.cols, live.rgb.rows);
  if (object_histogram_.empty() || roi.width < 8 || roi.height < 8) return out;
  const ColorBinning binning;
  cv::Mat bins(roi.size(), CV_32S);
  std::vector<double> own(static_cast<std::size_t>(binning.size()), 0.0);
  for (int v = 0; v < roi.height; ++v) {
    const cv::Vec3b* row = live.rgb.ptr<cv::Vec3b>(roi.y + v) + roi.x;
    for (int u = 0; u < roi.width; ++u) {
      const int b = ColorBin(Rgb01(row[u]), binning);
      bins.at<int>(v, u) = b;
      own[static_cast<std::size_t>(b)] += 1.0;
    }
  }
  const double n = static_cast<double>(roi.area());
  for (double& h : own) h /= n;
  // A pixel is the object's when its bin holds a real share of the demo object's colours and the
  // ratio weight min(1, p_object / p_region) is at least ½: the object's own bins weigh ~1
  // whatever share of the region it fills, the background's ~0.
  constexpr double kMinObjectShare = 0.01;
  constexpr double kMinWeight = 0.5;
  cv::Mat object(roi.size(), CV_8U, cv::Scalar(0));
  for (int v = 0; v < roi.height; ++v) {
    for (int u = 0; u < roi.width; ++u) {
      const std::size_t b = static_cast<std::size_t>(bins.at<int>(v, u));
      const double p = object_histogram_[b];
      if (p >= kMinObjectShare && p >= kMinWeight * own[b]) object.at<uchar>(v, u) = 255;
    }
  }
  // Speckle out (sensor noise flips single pixels' bins), small holes closed.
  cv::morphologyEx(object, object, cv::MORPH_OPEN,
                   cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(3, 3)));
  cv::morphologyEx(object, object, cv::MORPH_CLOSE,
                   cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(5, 5)));
  out.object_pixels = cv::countNonZero(object);
  if (out.object_pixels < min_pixels || out.object_pixels == roi.area()) return out;
  cv::Mat outside_px, inside_px;
  cv::distanceTransform(~object, outside_px, cv::DIST_L2, cv::DIST_MASK_PRECISE);
  cv::distanceTransform(object, inside_px, cv::DIST_L2, cv::DIST_MASK_PRECISE);
  // φ is ~+1 on the first background pixel and ~-1 on the last object pixel: the outline lies
  // half a pixel from each, so ±0.5 centres it.
  cv::Mat phi = outside_px - inside_px;
  for (int v = 0; v < phi.rows; ++v) {
    float* row = phi.ptr<float>(v);
    for (int u = 0; u < phi.cols; ++u) row[u] += row[u] > 0.0f ? -0.5f : 0.5f;
  }
  out.roi = roi;
  out.phi_px = phi;
  cv::Sobel(phi, out.dphi_du, CV_32F, 1, 0, 3, 1.0 / 8.0);
  cv::Sobel(phi, out.dphi_dv, CV_32F, 0, 1, 3, 1.0 / 8.0);
  return out;
}

SilhouetteNormalEquations SilhouetteEquations(const std::vector<Eigen::Vector3d>& contour_CwB,
                                              const LiveSilhouette& live,
                                              const camera::Intrinsics& K,
                                              const geometry::Pose& X_CwCwB,
                                              const Eigen::Vector3d& c_Cw, double huber_px) {
  SilhouetteNormalEquations out;
  double sum_r2 = 0.0, sum_mpp = 0.0;
  for (const Eigen::Vector3d& b : contour_CwB) {
    const Eigen::Vector3d p = X_CwCwB * b;
    if (p.z() <= 1e-3) continue;
    const Eigen::Vector2d uv = camera::Project(K, p);
    double phi = 0.0;
    Eigen::Vector2d grad;
    if (!live.Sample(uv, &phi, &grad)) continue;
    ++out.num_points;
    const double metres_per_px = p.z() / (0.5 * (K.fx + K.fy));
    sum_mpp += metres_per_px;
    // ∂π/∂p for π = (fx x/z + cx, fy y/z + cy).
    Eigen::Matrix<double, 2, 3> dpi;
    dpi << K.fx / p.z(), 0.0, -K.fx * p.x() / (p.z() * p.z()), 0.0, K.fy / p.z(),
        -K.fy * p.y() / (p.z() * p.z());
    const Eigen::RowVector3d dphi_dp = grad.transpose() * dpi;
    geometry::Vector6d J;
    J.head<3>() = dphi_dp.transpose();
    J.tail<3>() = (p - c_Cw).cross(dphi_dp.transpose());  // (∂φ/∂p)(δθ × (p - c)).
    J *= metres_per_px;
    const double r_m = phi * metres_per_px;
    const double a = std::abs(phi);
    const double w = a <= huber_px ? 1.0 : huber_px / a;  // Huber's IRLS weight.
    out.H += w * J * J.transpose();
    out.g += w * J * r_m;
    if (a <= 3.0 * huber_px) {
      ++out.num_inliers;
      sum_r2 += phi * phi;
    }
  }
  if (out.num_inliers > 0) out.rms_px = std::sqrt(sum_r2 / out.num_inliers);
  if (out.num_points > 0) out.metres_per_px = sum_mpp / out.num_points;
  return out;
}

}  // namespace odil::perception::internal
