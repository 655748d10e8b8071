#include "odil/servo/pose_law.h"

#include <cmath>

#include "odil/geometry/so3.h"

namespace odil::servo {

geometry::Vector6d DecoupledPoseLaw(const geometry::Pose& X_RE, const geometry::Pose& X_RB_target,
                                    double gain_translation_per_s, double gain_rotation_per_s) {
  // The rotation error is taken on SO(3) (θu of R_E R_Bᵀ in R): dR_E/dt = [ω]x R_E with
  // ω = -λ θu follows the geodesic, where a difference of two axis-angle charts would wrap.
  geometry::Vector6d V;
  V.head<3>() = -gain_translation_per_s * (X_RE.translation() - X_RB_target.translation());
  V.tail<3>() =
      -gain_rotation_per_s * geometry::LogSO3(X_RE.rotation() * X_RB_target.rotation().inverse());
  return V;
}

geometry::Pose ConstrainToFourDof(const geometry::Pose& X_RBt, const geometry::Pose& X_RB_demo) {
  const Eigen::Quaterniond change =
      (X_RBt.rotation() * X_RB_demo.rotation().inverse()).normalized();
  // Twist about z of the swing-twist decomposition: well defined unless z is turned by 180°.
  const double yaw_rad = 2.0 * std::atan2(change.z(), change.w());
  return geometry::Pose(geometry::RotZ(yaw_rad) * X_RB_demo.rotation(), X_RBt.translation());
}

geometry::Vector6d ClampTwist(const geometry::Vector6d& V, double max_speed_m_s,
                              double max_angular_rad_s) {
  geometry::Vector6d out = V;
  const double speed = out.head<3>().norm();
  if (speed > max_speed_m_s) out.head<3>() *= max_speed_m_s / speed;
  const double angular = out.tail<3>().norm();
  if (angular > max_angular_rad_s) out.tail<3>() *= max_angular_rad_s / angular;
  return out;
}

}  // namespace odil::servo
