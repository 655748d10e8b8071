#pragma once
// Internal to odil_perception: the hue-saturation colour bins shared by the global segmenter's
// colour histogram (segmenter.cc) and the wrist silhouette (silhouette_term.cc). Hue and
// saturation ignore most of the brightness change when a face turns to or from a light;
// achromatic points (grey, white, black: hue undefined) go to value bins instead.

#include <Eigen/Core>

namespace odil::perception::internal {

struct ColorBinning {
  int hue_bins = 16;
  int saturation_bins = 4;
  int value_bins = 4;
  double achromatic_saturation = 0.15;
  int size() const { return hue_bins * saturation_bins + value_bins; }
};

/// The bin of a colour with channels in [0, 1] (RGB order).
int ColorBin(const Eigen::Vector3d& rgb, const ColorBinning& binning);

}  // namespace odil::perception::internal
