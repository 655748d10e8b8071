#include "odil/sim/light_colour.h"

#include <algorithm>

namespace odil::sim {

namespace {

/// MuJoCo's lights multiply the textures' sRGB-encoded values, not linear ones: a light of
/// linear colour c shows in the image as c to the power 1 / 2.2 (the sRGB transfer curve's
/// usual approximation), which is the colour to give MuJoCo. Camera white-balance gains act
/// on that encoded image alike.
Eigen::Vector3d DisplayColour(const Eigen::Vector3d& linear_rgb) {
  return linear_rgb.cwiseMax(0.0).array().pow(1.0 / 2.2).matrix();
}

}  // namespace

Eigen::Vector2d PlanckianChromaticity(double cct_k) {
  const double t = std::clamp(cct_k, 1667.0, 25000.0);
  const double u = 1e3 / t;  // The fit's variable is 10^3 / T.
  const double x = t <= 4000.0
                       ? -0.2661239 * u * u * u - 0.2343589 * u * u + 0.8776956 * u + 0.179910
                       : -3.0258469 * u * u * u + 2.1070379 * u * u + 0.2226347 * u + 0.240390;
  double y;
  if (t <= 2222.0) {
    y = -1.1063814 * x * x * x - 1.34811020 * x * x + 2.18555832 * x - 0.20219683;
  } else if (t <= 4000.0) {
    y = -0.9549476 * x * x * x - 1.37418593 * x * x + 2.09137015 * x - 0.16748867;
  } else {
    y = 3.0817580 * x * x * x - 5.87338670 * x * x + 3.75112997 * x - 0.37001483;
  }
  return {x, y};
}

Eigen::Vector3d LinearSrgbOfChromaticity(const Eigen::Vector2d& xy) {
  const Eigen::Vector3d XYZ(xy.x() / xy.y(), 1.0, (1.0 - xy.x() - xy.y()) / xy.y());
  Eigen::Matrix3d xyz_to_rgb;
  xyz_to_rgb << 3.2406, -1.5372, -0.4986,  //
      -0.9689, 1.8758, 0.0415,             //
      0.0557, -0.2040, 1.0570;
  return xyz_to_rgb * XYZ;
}

double LightCctK(const LightingRealism& lighting, double colour_draw) {
  const double cool_mired = 1e6 / lighting.light_cct_max_k;
  const double warm_mired = 1e6 / lighting.light_cct_min_k;
  return 1e6 / (cool_mired + std::clamp(colour_draw, 0.0, 1.0) * (warm_mired - cool_mired));
}

void TintLights(const LightingRealism& lighting, std::vector<LightSpec>* lights) {
  const Eigen::Vector3d kLuminance(0.2126, 0.7152, 0.0722);  // Rec. 709 / sRGB weights.
  std::vector<Eigen::Vector3d> colour(lights->size(), Eigen::Vector3d::Ones());
  Eigen::Vector3d weighted_sum = Eigen::Vector3d::Zero();
  double weight_sum = 0.0;
  for (std::size_t i = 0; i < lights->size(); ++i) {
    const LightSpec& l = (*lights)[i];
    if (l.colour_draw < 0.0) continue;
    colour[i] = DisplayColour(
        LinearSrgbOfChromaticity(PlanckianChromaticity(LightCctK(lighting, l.colour_draw))));
    const double w = kLuminance.dot(l.diffuse);
    weighted_sum += w * colour[i];
    weight_sum += w;
  }
  if (weight_sum <= 0.0) return;  // No drawn light, or only dark ones: nothing to balance.
  const Eigen::Vector3d mean = weighted_sum / weight_sum;
  for (std::size_t i = 0; i < lights->size(); ++i) {
    LightSpec& l = (*lights)[i];
    if (l.colour_draw < 0.0) continue;
    const Eigen::Vector3d factor = colour[i].cwiseQuotient(mean);
    l.diffuse = l.diffuse.cwiseProduct(factor);
    l.ambient = l.ambient.cwiseProduct(factor);
  }
}

}  // namespace odil::sim
