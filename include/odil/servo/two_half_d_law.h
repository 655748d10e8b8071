#pragma once
// Stage three's control law (paper Section III-E): 2.5-D visual servoing (Malis, Chaumette &
// Boudet 1999) in the variant of Malis & Chaumette 2002 (the paper's [999646]) whose translation
// error is e_ν = ρ m − m* = (p_CwQ − p_CwBQ) / Z*: its interaction matrix depends on the scene
// only through Z*, which the wrist camera's depth gives, and on nothing calibrated but K. The
// task function e = [ρ m − m*, θu] (Eq. 4) comes from perception::HomographyEstimator.
//
// Frames (docs/stage3.md): Cw the current wrist camera, CwB the desired one (the demonstration
// bottleneck), θu = log(R_CwCwB), the rotation of δ = X_CwCwB. The object is static during
// stage three, so the camera's twist relative to it is its twist relative to R:
// V_Cw = [v; ω] (m/s, rad/s), the velocity of Cw's origin and Cw's angular velocity, both
// expressed in Cw (a body twist: X_RCw(t + dt) = X_RCw(t) · exp(V_Cw dt)).
//
//   ė = L V_Cw,   L = [ −I / Z*   [ρ m]×            ]     (e_ν rows: ṗ = −v − ω × p, p = Z* ρ m)
//                     [  0        −J_l⁻¹(θu)        ]     (θu rows: Ṙ_CwCwB = −[ω]× R_CwCwB)
//
// with J_l⁻¹ the inverse left Jacobian of SO(3). The law V_Cw = −λ L̂⁻¹ e makes ė = −λ e when
// L̂ = L, so e_ν and θu decay exponentially and decoupled: ω = λ θu exactly (θu is an
// eigenvector of J_l(θu)), and the reference point moves on a straight line in the camera
// frame. L̂ uses the measured ρ m (= e_ν + m*) and θu and the sensor's Ẑ*; an error in Ẑ* only
// scales the translational gain (the robustness Malis & Chaumette 2002 analyse).

#include <Eigen/Core>

#include "odil/geometry/pose.h"

namespace odil::servo {

using Matrix6d = Eigen::Matrix<double, 6, 6>;

struct TwoHalfDLawOptions {
  // λ (1/s): e decays as exp(−λ t) when unsaturated. 1/s gives a 1 s time constant; at the
  // 10 Hz joint servo λ·Δt = 0.1, far below the discrete-time stability limit of 2, and one
  // frame of camera latency (33 ms) costs only ~3% phase margin-wise.
  double gain_per_s = 1.0;
  // Saturation: the twist is scaled uniformly (its direction kept, so the decoupling holds)
  // until |v| and |ω| are within these. Stage three starts within a few cm / degrees of the
  // bottleneck; 5 cm/s and 0.3 rad/s (17°/s) bound what a wrong match could command.
  double max_linear_speed_m_s = 0.05;
  double max_angular_speed_rad_s = 0.3;
  // Converged when |e_ν| < converged_translation (|Δp| / Z*: 0.002 is 0.5 mm at Z* = 0.25 m)
  // and |θu| < converged_rotation_rad (0.2°): about the stage's noise floor with a D405.
  double converged_translation = 0.002;
  double converged_rotation_rad = 0.0035;

  /// Throws std::invalid_argument naming the field unless every value is finite and > 0.
  void Validate() const;
};

/// The interaction matrix L of e = [ρ m − m*, θu] (Eq. 4) for a camera body twist [v; ω] in
/// Cw, evaluated at the measured e (ρ m = e.head<3>() + m_star, θu = e.tail<3>()), the
/// reference point m_star = [x*, y*, 1] (normalized, CwB) and its depth Z_star_m > 0 (m).
/// Checked: Z_star_m > 0 and finite, |θu| < 2π (L_ω is singular at 2π).
Matrix6d TwoHalfDInteractionMatrix(const geometry::Vector6d& e, const Eigen::Vector3d& m_star,
                                   double Z_star_m);

/// L⁻¹ in closed form: [ −Z* I,  Z* [ρ m]× L_ω⁻¹ ; 0, L_ω⁻¹ ] with L_ω⁻¹ = −J_l(θu). Same
/// arguments and checks as TwoHalfDInteractionMatrix.
Matrix6d TwoHalfDInteractionMatrixInverse(const geometry::Vector6d& e,
                                          const Eigen::Vector3d& m_star, double Z_star_m);

enum class TwoHalfDStatus {
  kOk,
  kInvalidInput,  // Non-finite e or m*, m*'s third component not 1, Z* not positive, |θu| ≥ π
                  // beyond rounding: V_Cw = 0.
};

struct TwoHalfDCommand {
  TwoHalfDStatus status = TwoHalfDStatus::kInvalidInput;
  geometry::Vector6d V_Cw = geometry::Vector6d::Zero();  // Camera body twist [v; ω] in Cw.
  double scale = 1.0;        // Uniform saturation factor applied, in (0, 1].
  bool saturated = false;    // scale < 1.
  bool converged = false;    // e within the convergence thresholds (V_Cw is still computed).
  const char* message = "";  // Why, for kInvalidInput (static string; no allocation).

  bool ok() const { return status == TwoHalfDStatus::kOk; }
};

/// The 2.5-D law V_Cw = −λ L̂⁻¹ e, saturated. `Z_star_m` is the desired depth of the reference
/// point (HomographyEstimate::Z_star_m, from the bottleneck depth image). Never throws and
/// allocates nothing; invalid input gives kInvalidInput and a zero twist.
[[nodiscard]] TwoHalfDCommand TwoHalfDVelocity(const geometry::Vector6d& e,
                                               const Eigen::Vector3d& m_star, double Z_star_m,
                                               const TwoHalfDLawOptions& options = {});

/// The end-effector twist that moves the wrist camera with body twist V_Cw, given the (calibrated)
/// hand-eye X_ECw: V_E = Ad(X_ECw) V_Cw = [R v + t × (R ω); R ω] (R, t of X_ECw), the body
/// twist of E expressed in E.
geometry::Vector6d EndEffectorTwistFromCameraTwist(const geometry::Pose& X_ECw,
                                                   const geometry::Vector6d& V_Cw);

/// As above, expressed in the robot base R for kinematics::DifferentialIk: V_RE = [R_RE v_E;
/// R_RE ω_E], the velocity of E's origin and E's angular velocity, both in R.
geometry::Vector6d EndEffectorTwistInBase(const geometry::Pose& X_RE, const geometry::Pose& X_ECw,
                                          const geometry::Vector6d& V_Cw);

}  // namespace odil::servo
