#pragma once
// Relative-pose error metrics shared by `odil bench matchers` and `odil bench realdata`
// (docs/bench-matchers.md defines them). Only the evaluator calls these: they take the ground
// truth, which no estimator ever sees.

#include <vector>

#include "odil/geometry/pose.h"

namespace odil::app {

/// Error of an estimated relative pose against the true one, in the paper's Table I units:
/// translation |t_est - t_true| (cm) and the angle of R_est R_true⁻¹ (deg), "isotropic" errors
/// (one number each, whatever the direction).
struct RelativePoseError {
  double translation_cm = 0.0;
  double rotation_deg = 0.0;
};
RelativePoseError ComputeRelativePoseError(const geometry::Pose& X_estimate,
                                           const geometry::Pose& X_true);

/// Arithmetic mean; NaN if empty.
double Mean(const std::vector<double>& values);
/// Sample standard deviation (n - 1 in the denominator); NaN for fewer than 2 values.
double SampleStdDev(const std::vector<double>& values);
/// Coefficient of variation std / mean (sample std); NaN for fewer than 2 values or mean 0.
double CoefficientOfVariation(const std::vector<double>& values);

}  // namespace odil::app
