#include "odil/servo/pixel_pairs.h"

#include <cmath>
#include <stdexcept>
#include <string>

#include "odil/camera/intrinsics.h"

namespace odil::servo {

PixelPairs RegistrationPixelPairs(const camera::RgbdFrame& demo, const cv::Mat& demo_mask,
                                  const geometry::Pose& dX_CgO,
                                  const camera::Intrinsics& live_intrinsics, int max_pairs) {
  std::string why;
  if (!camera::ValidateMask(demo_mask, demo.intrinsics, &why)) {
    throw std::invalid_argument("RegistrationPixelPairs: demo mask: " + why);
  }
  if (demo.depth_m.type() != CV_32FC1 || demo.depth_m.size() != demo_mask.size()) {
    throw std::invalid_argument(
        "RegistrationPixelPairs: the demo depth is not CV_32FC1 of the "
        "mask's size");
  }
  if (max_pairs < 1) throw std::invalid_argument("RegistrationPixelPairs: max_pairs must be >= 1");
  // An even grid whose step gives about max_pairs cells over the mask's pixel count: a mask of
  // n pixels and step s has ~n / s^2 grid points on it.
  const int masked = cv::countNonZero(demo_mask);
  PixelPairs pairs;
  if (masked == 0) return pairs;
  const int step = std::max(1, static_cast<int>(std::ceil(std::sqrt(
                                   static_cast<double>(masked) / static_cast<double>(max_pairs)))));
  for (int v = step / 2; v < demo_mask.rows; v += step) {
    for (int u = step / 2; u < demo_mask.cols; u += step) {
      if (demo_mask.at<std::uint8_t>(v, u) == 0) continue;
      const float z = demo.depth_m.at<float>(v, u);
      if (!(std::isfinite(z) && z > 0.0f)) continue;
      const Eigen::Vector3d p_live_Cg = dX_CgO * camera::Lift(demo.intrinsics, u, v, z);
      if (p_live_Cg.z() <= 0.0) continue;
      const Eigen::Vector2d uv = camera::Project(live_intrinsics, p_live_Cg);
      if (!camera::InImage(live_intrinsics, uv)) continue;
      pairs.bottleneck_px.emplace_back(static_cast<float>(u), static_cast<float>(v));
      pairs.live_px.emplace_back(static_cast<float>(uv.x()), static_cast<float>(uv.y()));
      if (static_cast<int>(pairs.size()) >= max_pairs) return pairs;
    }
  }
  return pairs;
}

PixelPairs SubsamplePairs(const std::vector<cv::Point2f>& bottleneck_px,
                          const std::vector<cv::Point2f>& live_px, int max_pairs) {
  if (bottleneck_px.size() != live_px.size()) {
    throw std::invalid_argument("SubsamplePairs: bottleneck_px has " +
                                std::to_string(bottleneck_px.size()) + " pixels, live_px " +
                                std::to_string(live_px.size()));
  }
  if (max_pairs < 1) throw std::invalid_argument("SubsamplePairs: max_pairs must be >= 1");
  const std::size_t n = bottleneck_px.size();
  const std::size_t kept = std::min(n, static_cast<std::size_t>(max_pairs));
  PixelPairs pairs;
  pairs.bottleneck_px.reserve(kept);
  pairs.live_px.reserve(kept);
  for (std::size_t k = 0; k < kept; ++k) {
    const std::size_t i = k * n / kept;
    pairs.bottleneck_px.push_back(bottleneck_px[i]);
    pairs.live_px.push_back(live_px[i]);
  }
  return pairs;
}

}  // namespace odil::servo
