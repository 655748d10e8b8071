#pragma once
// Rotation helpers on SO(3): the exponential and logarithm maps between rotation vectors θu
// (axis u scaled by angle θ, rad) and rotation matrices / quaternions. These are the only
// rotation parameterisations used in odil's state, filters and control laws; Euler angles are
// never stored (they wrap at ±π).

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace odil::geometry {

/// exp: rotation vector θu (rad) -> unit quaternion. Exact near θ = 0 (Taylor terms).
Eigen::Quaterniond ExpSO3(const Eigen::Vector3d& theta_u);

/// log: unit quaternion -> rotation vector θu with θ in [0, π]. At θ = π the two antipodal
/// vectors ±πu are the same rotation; the one with the quaternion's sign convention w >= 0 is
/// returned. The input need not be normalised (it is, internally).
Eigen::Vector3d LogSO3(const Eigen::Quaterniond& q);

/// log of a rotation matrix (projected to the nearest rotation first).
Eigen::Vector3d LogSO3(const Eigen::Matrix3d& R);

/// Angle (rad, in [0, π]) of the relative rotation between a and b: |log(a⁻¹ b)|.
double AngleBetween(const Eigen::Quaterniond& a, const Eigen::Quaterniond& b);

/// Skew-symmetric matrix [v]x such that [v]x w = v × w.
Eigen::Matrix3d Skew(const Eigen::Vector3d& v);

/// Nearest rotation matrix (Frobenius norm) to M via SVD; det = +1.
Eigen::Matrix3d ProjectToRotation(const Eigen::Matrix3d& M);

/// Rotation about a coordinate axis by angle (rad).
Eigen::Quaterniond RotX(double angle);
Eigen::Quaterniond RotY(double angle);
Eigen::Quaterniond RotZ(double angle);

/// Fixed-axis roll, pitch, yaw (rad) of R = RotZ(yaw) RotY(pitch) RotX(roll), the convention of
/// the task and robot files' `rpy`; pitch in [-π/2, π/2], roll and yaw in (-π, π]. At pitch
/// ±π/2 (gimbal lock) roll is 0 and yaw carries the whole turn about z.
Eigen::Vector3d RollPitchYaw(const Eigen::Matrix3d& R);

/// Wraps an angle (rad) to (-π, π].
double WrapAngle(double angle);

}  // namespace odil::geometry
