#include "odil/geometry/so3.h"

#include <Eigen/SVD>
#include <cmath>

namespace odil::geometry {

Eigen::Quaterniond ExpSO3(const Eigen::Vector3d& theta_u) {
  const double theta = theta_u.norm();
  const double half = 0.5 * theta;
  // sin(θ/2)/θ, with its Taylor series where θ is too small for the division to be accurate.
  const double k = theta < 1e-8 ? 0.5 - theta * theta / 48.0 : std::sin(half) / theta;
  Eigen::Quaterniond q(std::cos(half), k * theta_u.x(), k * theta_u.y(), k * theta_u.z());
  q.normalize();
  return q;
}

Eigen::Vector3d LogSO3(const Eigen::Quaterniond& q_in) {
  Eigen::Quaterniond q = q_in.normalized();
  if (q.w() < 0.0) q.coeffs() = -q.coeffs();  // Same rotation, θ in [0, π].
  const Eigen::Vector3d v = q.vec();
  const double s = v.norm();
  // atan2 is accurate at both ends of [0, π], unlike acos(w) near θ = 0.
  const double theta = 2.0 * std::atan2(s, q.w());
  if (s < 1e-12) return 2.0 * v / q.w();  // θ ≈ 2 s / w for tiny angles.
  return (theta / s) * v;
}

Eigen::Vector3d LogSO3(const Eigen::Matrix3d& R) {
  return LogSO3(Eigen::Quaterniond(ProjectToRotation(R)));
}

double AngleBetween(const Eigen::Quaterniond& a, const Eigen::Quaterniond& b) {
  return LogSO3(a.conjugate() * b).norm();
}

Eigen::Matrix3d Skew(const Eigen::Vector3d& v) {
  Eigen::Matrix3d S;
  S << 0.0, -v.z(), v.y(), v.z(), 0.0, -v.x(), -v.y(), v.x(), 0.0;
  return S;
}

Eigen::Matrix3d ProjectToRotation(const Eigen::Matrix3d& M) {
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(M, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d D = Eigen::Matrix3d::Identity();
  D(2, 2) = (svd.matrixU() * svd.matrixV().transpose()).determinant() < 0.0 ? -1.0 : 1.0;
  return svd.matrixU() * D * svd.matrixV().transpose();
}

Eigen::Quaterniond RotX(double angle) {
  return Eigen::Quaterniond(Eigen::AngleAxisd(angle, Eigen::Vector3d::UnitX()));
}
Eigen::Quaterniond RotY(double angle) {
  return Eigen::Quaterniond(Eigen::AngleAxisd(angle, Eigen::Vector3d::UnitY()));
}
Eigen::Quaterniond RotZ(double angle) {
  return Eigen::Quaterniond(Eigen::AngleAxisd(angle, Eigen::Vector3d::UnitZ()));
}

Eigen::Vector3d RollPitchYaw(const Eigen::Matrix3d& R) {
  // Row 2 of Rz Ry Rx is (-sin p, cos p sin r, cos p cos r); column 0 is cos p (cos y, sin y, .).
  // atan2 of sine and cosine keeps pitch accurate near ±π/2, where asin loses half the digits.
  const double cos_pitch = std::hypot(R(0, 0), R(1, 0));
  const double pitch = std::atan2(-R(2, 0), cos_pitch);
  constexpr double kGimbalLock = 1e-12;
  if (cos_pitch < kGimbalLock) {
    // cos p = 0: R = Rz(y -+ r) Ry(±π/2), so only y -+ r is defined; take r = 0.
    return {0.0, pitch, std::atan2(-R(0, 1), R(1, 1))};
  }
  return {std::atan2(R(2, 1), R(2, 2)), pitch, std::atan2(R(1, 0), R(0, 0))};
}

double WrapAngle(double angle) {
  double a = std::remainder(angle, 2.0 * M_PI);  // In [-π, π].
  if (a <= -M_PI) a += 2.0 * M_PI;
  return a;
}

}  // namespace odil::geometry
