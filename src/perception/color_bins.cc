#include "color_bins.h"

#include <algorithm>
#include <cmath>

namespace odil::perception::internal {

int ColorBin(const Eigen::Vector3d& rgb, const ColorBinning& o) {
  const double r = rgb[0], g = rgb[1], b = rgb[2];
  const double v = std::max({r, g, b});
  const double c = v - std::min({r, g, b});
  const double s = v > 0.0 ? c / v : 0.0;
  // Dark pixels have a meaningless saturation too (noise over a small v).
  constexpr double kDarkValue = 0.12;
  if (s < o.achromatic_saturation || v < kDarkValue) {
    const int vb = std::min(o.value_bins - 1, static_cast<int>(v * o.value_bins));
    return o.hue_bins * o.saturation_bins + vb;
  }
  double h;  // [0, 6)
  if (v == r) {
    h = std::fmod((g - b) / c + 6.0, 6.0);
  } else if (v == g) {
    h = (b - r) / c + 2.0;
  } else {
    h = (r - g) / c + 4.0;
  }
  const int hb = std::min(o.hue_bins - 1, static_cast<int>(h / 6.0 * o.hue_bins));
  const double s_rel = (s - o.achromatic_saturation) / (1.0 - o.achromatic_saturation);
  const int sb = std::min(o.saturation_bins - 1, static_cast<int>(s_rel * o.saturation_bins));
  return hb * o.saturation_bins + sb;
}

}  // namespace odil::perception::internal
