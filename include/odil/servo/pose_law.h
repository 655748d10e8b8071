#pragma once
// Small pieces shared by the baseline servos (GlobalOpenLoopServo, DinoBotServo, RoboTapServo):
// the decoupled proportional pose law of stages 1-2 (paper Section III-C), the 4-DoF constraint
// (a yawed object moves the bottleneck by a pure yaw) and the TCP speed limits. They are the
// same formulas as ThreeStageServo's private PoseLaw / ConstrainToFourDof / Command (which
// predate this header and are not yet refactored onto it), so that every method in Table II
// moves the arm with the same law and limits.

#include "odil/geometry/pose.h"

namespace odil::servo {

/// V_RE = -[λ_t (t_E - t_B); λ_r θu(R_E R_Bᵀ)], the TCP twist in R ([v; ω], m/s and rad/s) that
/// drives X_RE to X_RB_target along a straight line and a rotation geodesic.
geometry::Vector6d DecoupledPoseLaw(const geometry::Pose& X_RE, const geometry::Pose& X_RB_target,
                                    double gain_translation_per_s, double gain_rotation_per_s);

/// 4-DoF control (x, y, z, yaw about R's z): keeps X_RBt's position and the yaw about R's z of
/// its rotation relative to X_RB_demo (swing-twist decomposition), with the demo's tilt.
geometry::Pose ConstrainToFourDof(const geometry::Pose& X_RBt, const geometry::Pose& X_RB_demo);

/// Scales the linear and angular parts of V separately (direction kept) to the limits.
geometry::Vector6d ClampTwist(const geometry::Vector6d& V, double max_speed_m_s,
                              double max_angular_rad_s);

}  // namespace odil::servo
