#pragma once
// Light colours from colour temperatures, for the realistic world's mixed lighting
// (sim::LightingRealism, docs/reality-gap.md "Light colour").

#include <Eigen/Core>
#include <vector>

#include "odil/sim/reality.h"
#include "odil/sim/scene.h"

namespace odil::sim {

/// CIE 1931 (x, y) chromaticity of a black body at `cct_k` (1667-25000 K): the cubic fit of
/// the Planckian locus by Kim et al. (2002, "Design of advanced color temperature control
/// system for HDTV applications", J. Korean Phys. Soc. 41(6)), within ~1e-3 of the locus.
Eigen::Vector2d PlanckianChromaticity(double cct_k);

/// Linear sRGB (IEC 61966-2-1 primaries, D65 white) of the chromaticity (x, y) at luminance
/// Y = 1.
Eigen::Vector3d LinearSrgbOfChromaticity(const Eigen::Vector2d& xy);

/// The colour temperature (K) a light's colour_draw in [0, 1] stands for: uniform in mired
/// (1e6 / K, the scale on which equal steps look equally different), 0 the coolest
/// (light_cct_max_k) and 1 the warmest (light_cct_min_k).
double LightCctK(const LightingRealism& lighting, double colour_draw);

/// Gives each light with a colour_draw >= 0 the colour of its temperature (its linear sRGB to
/// the power 1 / 2.2: MuJoCo lights multiply sRGB-encoded texture values), then removes the
/// drawn lights' mean colour cast (their linear sRGB weighted by each light's diffuse
/// luminance), as the camera's auto white balance does: each drawn light's diffuse and
/// ambient are multiplied per channel by its colour over the mean. So grey lights' total
/// diffuse is unchanged and only their differences remain. Lights without a draw keep theirs.
void TintLights(const LightingRealism& lighting, std::vector<LightSpec>* lights);

}  // namespace odil::sim
