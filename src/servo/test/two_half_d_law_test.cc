#include "odil/servo/two_half_d_law.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>
#include <stdexcept>
#include <vector>

#include "odil/geometry/pose.h"
#include "odil/geometry/so3.h"

namespace odil::servo {
namespace {

using geometry::Pose;
using geometry::Vector6d;

// An ideal scene without images: a reference point Q fixed in the world W (on the object's
// plane) and the desired camera CwB. e is computed from poses with the definition of Eq. (4)
// written differently from the law's (e_ν = (p_CwQ − p_CwBQ) / Z*, θu = log(R of X_CwCwB)), so
// the tests check the law against the geometry, not against itself.
struct Scene {
  Pose X_WCwB;           // Desired (bottleneck) camera.
  Eigen::Vector3d p_WQ;  // Reference point.
  Eigen::Vector3d p_CwBQ() const { return X_WCwB.inverse() * p_WQ; }
  double Z_star() const { return p_CwBQ().z(); }
  Eigen::Vector3d m_star() const { return p_CwBQ() / p_CwBQ().z(); }
};

Scene MakeScene() {
  Scene s;
  // Camera 25 cm above the point, slightly oblique and rolled, looking down.
  s.X_WCwB = Pose(geometry::RotX(M_PI) * geometry::RotY(0.15) * geometry::RotZ(0.3),
                  Eigen::Vector3d(0.02, -0.03, 0.25));
  s.p_WQ = Eigen::Vector3d(0.01, 0.015, 0.0);
  return s;
}

// Eq. (4) from the camera pose X_WCw.
Vector6d TaskFunction(const Scene& s, const Pose& X_WCw) {
  const Eigen::Vector3d p_CwQ = X_WCw.inverse() * s.p_WQ;
  const Pose X_CwCwB = X_WCw.inverse() * s.X_WCwB;
  Vector6d e;
  e.head<3>() = (p_CwQ - s.p_CwBQ()) / s.Z_star();
  e.tail<3>() = geometry::LogSO3(X_CwCwB.rotation());
  return e;
}

// The camera moved by the body twist V (in its own frame) for time h. First order in h, which
// is all a central difference and a small-step integration need.
Pose Move(const Pose& X_WC, const Vector6d& V, double h) {
  return X_WC * Pose(geometry::ExpSO3(V.tail<3>() * h), V.head<3>() * h);
}

Pose RandomOffset(std::mt19937_64& rng, double max_translation_m, double max_angle_rad) {
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  const Eigen::Vector3d t(u(rng), u(rng), u(rng));
  Eigen::Vector3d axis(u(rng), u(rng), u(rng));
  axis.normalize();
  return Pose(geometry::ExpSO3(axis * max_angle_rad * std::abs(u(rng))),
              t.normalized() * max_translation_m * std::abs(u(rng)));
}

// Central differences with h = 1e-6: truncation ~h² |e'''| ≈ 1e-12, rounding ~1e-16 |e| / h
// ≈ 1e-10. Measured max |L V − ė_fd| over the cases below: 7e-10. Tolerance 10x that, and far
// below a sign or factor error (O(|V|) ~ 0.1).
constexpr double kFiniteDifferenceTol = 7e-9;

TEST(TwoHalfDLaw, InteractionMatrixMatchesFiniteDifferences) {
  const Scene s = MakeScene();
  const std::uint64_t seed = 7;
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> n(0.0, 1.0);
  double worst = 0.0;
  for (int trial = 0; trial < 40; ++trial) {
    SCOPED_TRACE(::testing::Message() << "seed " << seed << " trial " << trial);
    // Current cameras up to 8 cm and 60° away (trial 0: at the goal, θ = 0).
    const Pose X_WCw = s.X_WCwB * (trial == 0 ? Pose() : RandomOffset(rng, 0.08, 1.05));
    if (!((X_WCw.inverse() * s.p_WQ).z() > 0.05)) continue;  // Q must be in view.
    const Vector6d e = TaskFunction(s, X_WCw);
    const Matrix6d L = TwoHalfDInteractionMatrix(e, s.m_star(), s.Z_star());
    for (int k = 0; k < 6; ++k) {
      Vector6d V;
      if (trial % 2 == 0) {
        V = Vector6d::Unit(k) * 0.1;  // Each column alone.
      } else {
        for (int i = 0; i < 6; ++i) V(i) = 0.1 * n(rng);
      }
      const double h = 1e-6;
      const Vector6d de_fd =
          (TaskFunction(s, Move(X_WCw, V, h)) - TaskFunction(s, Move(X_WCw, V, -h))) / (2 * h);
      const double err = (L * V - de_fd).cwiseAbs().maxCoeff();
      worst = std::max(worst, err);
      EXPECT_LT(err, kFiniteDifferenceTol) << "V = " << V.transpose();
    }
  }
  std::printf("[ 2.5-D law ] max |L V - de/dt (central differences)| = %.2e\n", worst);
}

TEST(TwoHalfDLaw, ClosedFormInverseIsTheInverse) {
  const Scene s = MakeScene();
  std::mt19937_64 rng(11);
  for (int trial = 0; trial < 20; ++trial) {
    SCOPED_TRACE(::testing::Message() << "seed 11 trial " << trial);
    const Pose X_WCw = s.X_WCwB * RandomOffset(rng, 0.08, trial < 10 ? 1e-6 : 3.0);
    const Vector6d e = TaskFunction(s, X_WCw);
    const Matrix6d L = TwoHalfDInteractionMatrix(e, s.m_star(), s.Z_star());
    const Matrix6d L_inv = TwoHalfDInteractionMatrixInverse(e, s.m_star(), s.Z_star());
    // Both are built from O(1) blocks (Z* ~ 0.25, 1/Z* ~ 4): rounding is ~1e-15.
    EXPECT_LT((L * L_inv - Matrix6d::Identity()).norm(), 1e-12);
    EXPECT_LT((L_inv * L - Matrix6d::Identity()).norm(), 1e-12);
  }
}

TEST(TwoHalfDLaw, IdealLoopDecaysExponentially) {
  // Unsaturated, exact L: ė = −λ e, so one small Euler step scales e by (1 − λ dt) + O(dt²).
  const Scene s = MakeScene();
  TwoHalfDLawOptions o;
  o.max_linear_speed_m_s = o.max_angular_speed_rad_s = 1e3;
  const Pose X_WCw = s.X_WCwB * Pose(geometry::ExpSO3(Eigen::Vector3d(0.1, -0.2, 0.3)),
                                     Eigen::Vector3d(0.02, 0.01, -0.03));
  const Vector6d e = TaskFunction(s, X_WCw);
  const TwoHalfDCommand cmd = TwoHalfDVelocity(e, s.m_star(), s.Z_star(), o);
  ASSERT_TRUE(cmd.ok()) << cmd.message;
  EXPECT_FALSE(cmd.saturated);
  // Rotation decouples exactly: ω = λ θu.
  EXPECT_LT((cmd.V_Cw.tail<3>() - o.gain_per_s * e.tail<3>()).norm(), 1e-12);
  const double dt = 1e-5;
  const Vector6d e_next = TaskFunction(s, Move(X_WCw, cmd.V_Cw, dt));
  // Second-order remainder ~ dt² |ë| ~ 1e-10 · O(1).
  EXPECT_LT((e_next - (1.0 - o.gain_per_s * dt) * e).norm(), 1e-8);
}

// Integrates the law on the ideal scene: the commanded camera twist is turned into an EE twist
// with the calibrated hand-eye, the EE executes it exactly, and the camera really sits at the
// true hand-eye. Returns the final camera pose; fails the test if the point leaves the view.
struct LoopResult {
  Pose X_WCw;
  Vector6d e;
  int steps_to_converge = -1;
  bool saturated_at_some_step = false;
};

LoopResult RunLoop(const Scene& s, const Pose& X_WCw0, const Pose& X_ECw_true,
                   const Pose& X_ECw_calibrated, double Z_star_scale, int steps, double dt) {
  const TwoHalfDLawOptions o;  // Defaults: λ = 1/s, 5 cm/s, 0.3 rad/s.
  LoopResult r;
  Pose X_WE = X_WCw0 * X_ECw_true.inverse();
  for (int k = 0; k < steps; ++k) {
    const Pose X_WCw = X_WE * X_ECw_true;
    const Eigen::Vector3d p_CwQ = X_WCw.inverse() * s.p_WQ;
    if (!(p_CwQ.z() > 0.0)) {
      ADD_FAILURE() << "the reference point went behind the camera at step " << k;
      break;
    }
    const Vector6d e = TaskFunction(s, X_WCw);
    const TwoHalfDCommand cmd = TwoHalfDVelocity(e, s.m_star(), Z_star_scale * s.Z_star(), o);
    if (!cmd.ok()) {
      ADD_FAILURE() << cmd.message;
      break;
    }
    if (cmd.converged && r.steps_to_converge < 0) r.steps_to_converge = k;
    r.saturated_at_some_step |= cmd.saturated;
    // The controller believes the camera is at X_ECw_calibrated in E.
    const Vector6d V_E = EndEffectorTwistFromCameraTwist(X_ECw_calibrated, cmd.V_Cw);
    X_WE = Move(X_WE, V_E, dt);
  }
  r.X_WCw = X_WE * X_ECw_true;
  r.e = TaskFunction(s, r.X_WCw);
  return r;
}

Pose HandEye() {
  // A wrist camera 6 cm behind and 4 cm above the TCP, looking along the approach axis.
  return Pose(geometry::RotZ(M_PI / 2) * geometry::RotX(0.2), Eigen::Vector3d(0.04, 0.0, -0.06));
}

// 20 s at 100 Hz: with λ = 1/s the error decays by e⁻²⁰ ≈ 2e-9 once unsaturated (saturation
// delays that by a few seconds for the offsets below). Measured worst final errors: 1.9e-9 m and
// 4e-8 rad with the exact hand-eye, 7.4e-9 m and 5.5e-10 rad with the errors of the second
// test. Tolerances ~10x the worst; a wrong sign or a coupling error would not converge at all.
constexpr int kSteps = 2000;
constexpr double kDt = 0.01;
constexpr double kFinalTranslationTol = 1e-7;
constexpr double kFinalRotationTol = 4e-7;

TEST(TwoHalfDLaw, ConvergesFromSeveralOffsets) {
  const Scene s = MakeScene();
  const std::uint64_t seed = 3;
  std::mt19937_64 rng(seed);
  std::vector<Pose> offsets;
  for (int i = 0; i < 6; ++i) offsets.push_back(RandomOffset(rng, 0.05, 0.5));
  offsets.push_back(Pose(geometry::RotZ(M_PI / 2), Eigen::Vector3d::Zero()));  // 90° roll.
  offsets.push_back(Pose(Eigen::Quaterniond::Identity(), Eigen::Vector3d(0, 0, -0.08)));
  double worst_t = 0.0, worst_r = 0.0;
  int slowest = 0;
  for (std::size_t i = 0; i < offsets.size(); ++i) {
    SCOPED_TRACE(::testing::Message() << "seed " << seed << " offset " << i);
    const Pose X_WCw0 = s.X_WCwB * offsets[i];
    const LoopResult r = RunLoop(s, X_WCw0, HandEye(), HandEye(), 1.0, kSteps, kDt);
    worst_t = std::max(worst_t, geometry::TranslationDistance(r.X_WCw, s.X_WCwB));
    worst_r = std::max(worst_r, geometry::RotationDistance(r.X_WCw, s.X_WCwB));
    slowest = std::max(slowest, r.steps_to_converge);
    EXPECT_LT(r.e.norm(), 1e-6);
    EXPECT_LT(geometry::TranslationDistance(r.X_WCw, s.X_WCwB), kFinalTranslationTol);
    EXPECT_LT(geometry::RotationDistance(r.X_WCw, s.X_WCwB), kFinalRotationTol);
    EXPECT_GE(r.steps_to_converge, 0);
  }
  std::printf(
      "[ 2.5-D law ] exact hand-eye: worst final error %.2e m %.2e rad, converged by "
      "%.2f s\n",
      worst_t, worst_r, slowest * kDt);
}

TEST(TwoHalfDLaw, ConvergesWithHandEyeAndDepthErrors) {
  // The paper switches to 2.5-D servoing for its tolerance to hand-eye error: the error only
  // turns the commanded twist a little, and e is measured by the real camera, so the loop still
  // drives the *real* camera to the desired view. Here: 4° and 5 mm of hand-eye error, and Ẑ*
  // off by ±25%.
  const Scene s = MakeScene();
  const Pose X_ECw_true = HandEye();
  const Pose error(
      geometry::ExpSO3(Eigen::Vector3d(1.0, -2.0, 0.5).normalized() * 4.0 * M_PI / 180.0),
      Eigen::Vector3d(0.003, -0.004, 0.0));
  const Pose X_ECw_calibrated = X_ECw_true * error;
  std::mt19937_64 rng(5);
  double worst_t = 0.0, worst_r = 0.0;
  int slowest = 0;
  for (int i = 0; i < 5; ++i) {
    for (const double z_scale : {1.0, 0.75, 1.25}) {
      SCOPED_TRACE(::testing::Message() << "seed 5 offset " << i << " Z* scale " << z_scale);
      const Pose X_WCw0 = s.X_WCwB * RandomOffset(rng, 0.05, 0.35);
      const LoopResult r = RunLoop(s, X_WCw0, X_ECw_true, X_ECw_calibrated, z_scale, kSteps, kDt);
      worst_t = std::max(worst_t, geometry::TranslationDistance(r.X_WCw, s.X_WCwB));
      worst_r = std::max(worst_r, geometry::RotationDistance(r.X_WCw, s.X_WCwB));
      slowest = std::max(slowest, r.steps_to_converge);
      EXPECT_GE(r.steps_to_converge, 0);
      EXPECT_LT(geometry::TranslationDistance(r.X_WCw, s.X_WCwB), kFinalTranslationTol);
      EXPECT_LT(geometry::RotationDistance(r.X_WCw, s.X_WCwB), kFinalRotationTol);
    }
  }
  std::printf(
      "[ 2.5-D law ] 4 deg / 5 mm hand-eye error, Z* +-25%%: worst final error %.2e m "
      "%.2e rad, converged by %.2f s\n",
      worst_t, worst_r, slowest * kDt);
}

TEST(TwoHalfDLaw, SaturationKeepsTheDirection) {
  const Scene s = MakeScene();
  TwoHalfDLawOptions o;
  const Pose X_WCw = s.X_WCwB * Pose(geometry::RotY(1.0), Eigen::Vector3d(0.1, 0.0, -0.1));
  const Vector6d e = TaskFunction(s, X_WCw);
  const TwoHalfDCommand cmd = TwoHalfDVelocity(e, s.m_star(), s.Z_star(), o);
  ASSERT_TRUE(cmd.ok());
  EXPECT_TRUE(cmd.saturated);
  EXPECT_LT(cmd.scale, 1.0);
  EXPECT_LE(cmd.V_Cw.head<3>().norm(), o.max_linear_speed_m_s * (1 + 1e-12));
  EXPECT_LE(cmd.V_Cw.tail<3>().norm(), o.max_angular_speed_rad_s * (1 + 1e-12));
  o.max_linear_speed_m_s = o.max_angular_speed_rad_s = 1e6;
  const TwoHalfDCommand free = TwoHalfDVelocity(e, s.m_star(), s.Z_star(), o);
  EXPECT_FALSE(free.saturated);
  EXPECT_LT((cmd.V_Cw - cmd.scale * free.V_Cw).norm(), 1e-12);
  EXPECT_FALSE(cmd.converged);
}

TEST(TwoHalfDLaw, InvalidInputGivesZeroTwist) {
  const Scene s = MakeScene();
  Vector6d e = Vector6d::Constant(0.01);
  const TwoHalfDCommand ok = TwoHalfDVelocity(e, s.m_star(), s.Z_star());
  EXPECT_TRUE(ok.ok());
  std::vector<TwoHalfDCommand> bad;
  bad.push_back(TwoHalfDVelocity(e, s.m_star(), 0.0));
  bad.push_back(TwoHalfDVelocity(e, s.m_star(), -0.2));
  bad.push_back(TwoHalfDVelocity(e, s.m_star(), std::nan("")));
  bad.push_back(TwoHalfDVelocity(e, Eigen::Vector3d(0.1, 0.1, 2.0), s.Z_star()));
  Vector6d e_nan = e;
  e_nan(2) = std::nan("");
  bad.push_back(TwoHalfDVelocity(e_nan, s.m_star(), s.Z_star()));
  Vector6d e_big = e;
  e_big.tail<3>() = Eigen::Vector3d(4.0, 0.0, 0.0);
  bad.push_back(TwoHalfDVelocity(e_big, s.m_star(), s.Z_star()));
  for (std::size_t i = 0; i < bad.size(); ++i) {
    SCOPED_TRACE(i);
    EXPECT_EQ(bad[i].status, TwoHalfDStatus::kInvalidInput);
    EXPECT_TRUE(bad[i].V_Cw.isZero(0.0));
    EXPECT_STRNE(bad[i].message, "");
  }
  TwoHalfDLawOptions o;
  o.gain_per_s = 0.0;
  EXPECT_THROW(o.Validate(), std::invalid_argument);
  EXPECT_NO_THROW(TwoHalfDLawOptions().Validate());
}

TEST(TwoHalfDLaw, EndEffectorTwistMatchesFiniteDifferences) {
  // Move the camera by V_Cw for a short time, let E follow rigidly, and read E's twist off the
  // pose change: body twist in E, and [v; ω] of E in R.
  const Pose X_ECw = HandEye();
  const Pose X_RE(geometry::ExpSO3(Eigen::Vector3d(0.3, -0.5, 1.2)),
                  Eigen::Vector3d(0.4, 0.1, 0.3));
  const Pose X_RCw = X_RE * X_ECw;
  std::mt19937_64 rng(13);
  std::normal_distribution<double> n(0.0, 1.0);
  for (int trial = 0; trial < 10; ++trial) {
    Vector6d V_Cw;
    for (int i = 0; i < 6; ++i) V_Cw(i) = n(rng);
    const double h = 1e-6;
    auto X_RE_at = [&](double s) { return Move(X_RCw, V_Cw, s) * X_ECw.inverse(); };
    const Pose Xp = X_RE_at(h), Xm = X_RE_at(-h);
    // In R: origin velocity and angular velocity.
    Vector6d V_RE_fd;
    V_RE_fd.head<3>() = (Xp.translation() - Xm.translation()) / (2 * h);
    V_RE_fd.tail<3>() = geometry::LogSO3(Xp.rotation() * Xm.rotation().conjugate()) / (2 * h);
    const Vector6d V_RE = EndEffectorTwistInBase(X_RE, X_ECw, V_Cw);
    EXPECT_LT((V_RE - V_RE_fd).cwiseAbs().maxCoeff(), 1e-7) << "trial " << trial;
    // In E: the same vectors rotated into E.
    const Vector6d V_E = EndEffectorTwistFromCameraTwist(X_ECw, V_Cw);
    const Eigen::Matrix3d R_ER = X_RE.rotation_matrix().transpose();
    EXPECT_LT((V_E.head<3>() - R_ER * V_RE_fd.head<3>()).cwiseAbs().maxCoeff(), 1e-7);
    EXPECT_LT((V_E.tail<3>() - R_ER * V_RE_fd.tail<3>()).cwiseAbs().maxCoeff(), 1e-7);
  }
}

}  // namespace
}  // namespace odil::servo
