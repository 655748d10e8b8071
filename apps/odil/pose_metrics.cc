#include "pose_metrics.h"

#include <cmath>
#include <limits>

namespace odil::app {

RelativePoseError ComputeRelativePoseError(const geometry::Pose& X_estimate,
                                           const geometry::Pose& X_true) {
  RelativePoseError e;
  e.translation_cm = 100.0 * geometry::TranslationDistance(X_estimate, X_true);
  e.rotation_deg = geometry::RotationDistance(X_estimate, X_true) * 180.0 / M_PI;
  return e;
}

double Mean(const std::vector<double>& values) {
  if (values.empty()) return std::numeric_limits<double>::quiet_NaN();
  double sum = 0.0;
  for (double v : values) sum += v;
  return sum / static_cast<double>(values.size());
}

double SampleStdDev(const std::vector<double>& values) {
  if (values.size() < 2) return std::numeric_limits<double>::quiet_NaN();
  const double mean = Mean(values);
  double sum_sq = 0.0;
  for (double v : values) sum_sq += (v - mean) * (v - mean);
  return std::sqrt(sum_sq / static_cast<double>(values.size() - 1));
}

double CoefficientOfVariation(const std::vector<double>& values) {
  const double mean = Mean(values);
  if (values.size() < 2 || !(mean != 0.0)) return std::numeric_limits<double>::quiet_NaN();
  return SampleStdDev(values) / mean;
}

}  // namespace odil::app
