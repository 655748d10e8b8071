#include "odil/servo/two_half_d_law.h"

#include <cmath>
#include <sstream>
#include <stdexcept>

#include "odil/geometry/check.h"
#include "odil/geometry/so3.h"

namespace odil::servo {
namespace {

// Below this angle (rad) the Jacobians' coefficients use their Taylor series: the closed forms
// divide by θ² and θ³ and lose all precision near 0.
constexpr double kSmallAngle = 1e-4;

// Left Jacobian of SO(3): J_l(φ) = I + (1 − cos θ)/θ² [φ]× + (θ − sin θ)/θ³ [φ]×².
Eigen::Matrix3d LeftJacobian(const Eigen::Vector3d& phi) {
  const double theta = phi.norm();
  const Eigen::Matrix3d S = geometry::Skew(phi);
  double a, b;
  if (theta < kSmallAngle) {
    a = 0.5 - theta * theta / 24.0;
    b = 1.0 / 6.0 - theta * theta / 120.0;
  } else {
    a = (1.0 - std::cos(theta)) / (theta * theta);
    b = (theta - std::sin(theta)) / (theta * theta * theta);
  }
  return Eigen::Matrix3d::Identity() + a * S + b * S * S;
}

// Its inverse: J_l⁻¹(φ) = I − ½ [φ]× + (1/θ² − (1 + cos θ)/(2 θ sin θ)) [φ]×².
Eigen::Matrix3d LeftJacobianInverse(const Eigen::Vector3d& phi) {
  const double theta = phi.norm();
  const Eigen::Matrix3d S = geometry::Skew(phi);
  double c;
  if (theta < kSmallAngle) {
    c = 1.0 / 12.0 + theta * theta / 720.0;
  } else {
    c = 1.0 / (theta * theta) - (1.0 + std::cos(theta)) / (2.0 * theta * std::sin(theta));
  }
  return Eigen::Matrix3d::Identity() - 0.5 * S + c * S * S;
}

void CheckArguments(const geometry::Vector6d& e, double Z_star_m) {
  ODIL_CHECK(std::isfinite(Z_star_m) && Z_star_m > 0.0, "2.5-D law: Z* must be finite and > 0");
  ODIL_CHECK(e.allFinite(), "2.5-D law: e must be finite");
  // J_l⁻¹ has a pole at θ = 2π; log() gives θ ≤ π.
  ODIL_CHECK(e.tail<3>().norm() < 2.0 * M_PI - 1e-6, "2.5-D law: |θu| must be < 2π");
}

[[noreturn]] void Throw(const char* field, double got) {
  std::ostringstream os;
  os << "TwoHalfDLawOptions." << field << ": expected finite and > 0, got " << got;
  throw std::invalid_argument(os.str());
}

}  // namespace

void TwoHalfDLawOptions::Validate() const {
  auto check = [](const char* field, double v) {
    if (!(std::isfinite(v) && v > 0.0)) Throw(field, v);
  };
  check("gain_per_s", gain_per_s);
  check("max_linear_speed_m_s", max_linear_speed_m_s);
  check("max_angular_speed_rad_s", max_angular_speed_rad_s);
  check("converged_translation", converged_translation);
  check("converged_rotation_rad", converged_rotation_rad);
}

Matrix6d TwoHalfDInteractionMatrix(const geometry::Vector6d& e, const Eigen::Vector3d& m_star,
                                   double Z_star_m) {
  CheckArguments(e, Z_star_m);
  const Eigen::Vector3d rho_m = e.head<3>() + m_star;
  Matrix6d L = Matrix6d::Zero();
  // e_ν = p_Cw / Z* − m*, and a static point moves as ṗ = −v − ω × p = −v + [p]× ω.
  L.topLeftCorner<3, 3>() = -Eigen::Matrix3d::Identity() / Z_star_m;
  L.topRightCorner<3, 3>() = geometry::Skew(rho_m);
  // θu = log(R_CwCwB); the camera turning by ω (in Cw) left-multiplies R_CwCwB by exp(−ω dt).
  L.bottomRightCorner<3, 3>() = -LeftJacobianInverse(e.tail<3>());
  return L;
}

Matrix6d TwoHalfDInteractionMatrixInverse(const geometry::Vector6d& e,
                                          const Eigen::Vector3d& m_star, double Z_star_m) {
  CheckArguments(e, Z_star_m);
  const Eigen::Vector3d rho_m = e.head<3>() + m_star;
  const Eigen::Matrix3d Lw_inv = -LeftJacobian(e.tail<3>());
  Matrix6d L_inv = Matrix6d::Zero();
  L_inv.topLeftCorner<3, 3>() = -Z_star_m * Eigen::Matrix3d::Identity();
  L_inv.topRightCorner<3, 3>() = Z_star_m * geometry::Skew(rho_m) * Lw_inv;
  L_inv.bottomRightCorner<3, 3>() = Lw_inv;
  return L_inv;
}

TwoHalfDCommand TwoHalfDVelocity(const geometry::Vector6d& e, const Eigen::Vector3d& m_star,
                                 double Z_star_m, const TwoHalfDLawOptions& options) {
  TwoHalfDCommand cmd;
  if (!e.allFinite() || !m_star.allFinite()) {
    cmd.message = "e or m* is not finite";
    return cmd;
  }
  if (std::abs(m_star.z() - 1.0) > 1e-9) {
    cmd.message = "m* must be normalized homogeneous coordinates [x*, y*, 1]";
    return cmd;
  }
  if (!(std::isfinite(Z_star_m) && Z_star_m > 0.0)) {
    cmd.message = "Z* must be finite and > 0";
    return cmd;
  }
  // θu comes from log(), so θ ≤ π; more means e was not built by Eq. (4).
  if (e.tail<3>().norm() > M_PI + 1e-9) {
    cmd.message = "|θu| exceeds π";
    return cmd;
  }
  cmd.status = TwoHalfDStatus::kOk;
  cmd.V_Cw = -options.gain_per_s * TwoHalfDInteractionMatrixInverse(e, m_star, Z_star_m) * e;
  const double v = cmd.V_Cw.head<3>().norm(), w = cmd.V_Cw.tail<3>().norm();
  double scale = 1.0;
  if (v > options.max_linear_speed_m_s) scale = std::min(scale, options.max_linear_speed_m_s / v);
  if (w > options.max_angular_speed_rad_s) {
    scale = std::min(scale, options.max_angular_speed_rad_s / w);
  }
  cmd.V_Cw *= scale;
  cmd.scale = scale;
  cmd.saturated = scale < 1.0;
  cmd.converged = e.head<3>().norm() < options.converged_translation &&
                  e.tail<3>().norm() < options.converged_rotation_rad;
  return cmd;
}

geometry::Vector6d EndEffectorTwistFromCameraTwist(const geometry::Pose& X_ECw,
                                                   const geometry::Vector6d& V_Cw) {
  // Adjoint of X_ECw: E and Cw are rigidly attached, so they share ω, and E's origin moves with
  // Cw's origin velocity plus ω × (p_E − p_Cw) = ω × (−t_ECw).
  const Eigen::Matrix3d R_ECw = X_ECw.rotation_matrix();
  const Eigen::Vector3d w_E = R_ECw * V_Cw.tail<3>();
  geometry::Vector6d V_E;
  V_E.head<3>() = R_ECw * V_Cw.head<3>() + X_ECw.translation().cross(w_E);
  V_E.tail<3>() = w_E;
  return V_E;
}

geometry::Vector6d EndEffectorTwistInBase(const geometry::Pose& X_RE, const geometry::Pose& X_ECw,
                                          const geometry::Vector6d& V_Cw) {
  const geometry::Vector6d V_E = EndEffectorTwistFromCameraTwist(X_ECw, V_Cw);
  const Eigen::Matrix3d R_RE = X_RE.rotation_matrix();
  geometry::Vector6d V_RE;
  V_RE.head<3>() = R_RE * V_E.head<3>();
  V_RE.tail<3>() = R_RE * V_E.tail<3>();
  return V_RE;
}

}  // namespace odil::servo
