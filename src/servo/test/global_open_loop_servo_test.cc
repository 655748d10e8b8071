#include "odil/servo/global_open_loop_servo.h"

#include <gtest/gtest.h>

#include <stdexcept>
#include <string>

#include "odil/geometry/pose.h"
#include "odil/geometry/so3.h"
#include "odil/servo/pose_law.h"

namespace odil::servo {
namespace {

using geometry::Pose;

TEST(GlobalOpenLoopServoOptions, ValidateNamesTheField) {
  EXPECT_NO_THROW(GlobalOpenLoopServoOptions{}.Validate());
  const auto message = [](const GlobalOpenLoopServoOptions& o) {
    try {
      o.Validate();
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  GlobalOpenLoopServoOptions o;
  o.gain_translation_per_s = 11.0;  // > 1 / period: overshoots every step.
  EXPECT_NE(message(o).find("GlobalOpenLoopServoOptions.gain_translation_per_s"),
            std::string::npos);
  o = {};
  o.max_global_failures = 0;
  EXPECT_NE(message(o).find("max_global_failures"), std::string::npos);
  o = {};
  o.converged_m = -1.0;
  EXPECT_NE(message(o).find("converged_m"), std::string::npos);
}

TEST(PoseLaw, DrivesThePoseToTheTargetAlongTheGeodesic) {
  const Pose target(geometry::RotZ(0.4) * geometry::RotX(0.2), Eigen::Vector3d(0.3, -0.1, 0.2));
  Pose X_RE(geometry::RotY(-0.3), Eigen::Vector3d(0.1, 0.1, 0.4));
  constexpr double kDt = 0.01;
  for (int k = 0; k < 2000; ++k) {
    const geometry::Vector6d V = DecoupledPoseLaw(X_RE, target, 1.0, 1.0);
    // ω in R: R_E(t + dt) = exp(ω dt) R_E.
    X_RE = Pose(geometry::ExpSO3(V.tail<3>() * kDt) * X_RE.rotation(),
                X_RE.translation() + V.head<3>() * kDt);
  }
  // exp(-20) ≈ 2e-9 of the initial error remains.
  EXPECT_LT(geometry::TranslationDistance(X_RE, target), 1e-7);
  EXPECT_LT(geometry::RotationDistance(X_RE, target), 1e-7);
}

TEST(PoseLaw, FourDofKeepsPositionAndYawWithTheDemoTilt) {
  const Pose X_RB_demo(geometry::RotY(2.5) * geometry::RotX(0.3), Eigen::Vector3d(0.4, 0, 0.3));
  // A yaw of 0.5 rad about R's z plus a spurious tilt of 0.05 rad.
  const Pose estimate(geometry::RotX(0.05) * geometry::RotZ(0.5) * X_RB_demo.rotation(),
                      Eigen::Vector3d(0.45, 0.02, 0.31));
  const Pose constrained = ConstrainToFourDof(estimate, X_RB_demo);
  EXPECT_EQ(constrained.translation(), estimate.translation());
  const Pose expected(geometry::RotZ(0.5) * X_RB_demo.rotation(), estimate.translation());
  // The tilt's swing-twist coupling changes the yaw by ~tilt² (here ~1e-3 rad).
  EXPECT_LT(geometry::RotationDistance(constrained, expected), 3e-3);
  // Exactly a yaw: R's z-axis maps as in the demo.
  const Eigen::Vector3d z_demo = X_RB_demo.rotation().inverse() * Eigen::Vector3d::UnitZ();
  const Eigen::Vector3d z_out = constrained.rotation().inverse() * Eigen::Vector3d::UnitZ();
  EXPECT_LT((z_demo - z_out).norm(), 1e-12);
}

TEST(PoseLaw, ClampTwistKeepsDirections) {
  geometry::Vector6d V;
  V << 0.3, 0.4, 0.0, 0.0, 0.0, 2.0;
  const geometry::Vector6d clamped = ClampTwist(V, 0.1, 0.5);
  EXPECT_NEAR(clamped.head<3>().norm(), 0.1, 1e-12);
  EXPECT_NEAR(clamped.tail<3>().norm(), 0.5, 1e-12);
  EXPECT_LT((clamped.head<3>().normalized() - V.head<3>().normalized()).norm(), 1e-12);
  EXPECT_EQ(ClampTwist(V * 0.01, 0.1, 0.5), V * 0.01);
}

}  // namespace
}  // namespace odil::servo
