#include "odil/geometry/so3.h"

#include <gtest/gtest.h>

#include <random>

namespace odil::geometry {
namespace {

// Round trips are exact up to double rounding; 1e-12 leaves ~1000x margin.
constexpr double kRoundTripTol = 1e-12;

TEST(So3, ExpLogRoundTripRandom) {
  const unsigned seed = 7;
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::uniform_real_distribution<double> angle(0.0, M_PI - 1e-6);
  for (int i = 0; i < 1000; ++i) {
    Eigen::Vector3d axis(u(rng), u(rng), u(rng));
    axis.normalize();
    const Eigen::Vector3d theta_u = angle(rng) * axis;
    const Eigen::Vector3d back = LogSO3(ExpSO3(theta_u));
    ASSERT_LT((back - theta_u).norm(), 1e-10) << "seed " << seed << " i " << i;
  }
}

TEST(So3, ExpMatchesEigenAngleAxis) {
  const Eigen::Vector3d theta_u(0.3, -1.2, 0.7);
  const Eigen::Quaterniond expected(Eigen::AngleAxisd(theta_u.norm(), theta_u.normalized()));
  EXPECT_LT(AngleBetween(ExpSO3(theta_u), expected), kRoundTripTol);
}

TEST(So3, TinyAnglesAreAccurate) {
  const Eigen::Vector3d theta_u(1e-10, -2e-10, 3e-10);
  EXPECT_LT((LogSO3(ExpSO3(theta_u)) - theta_u).norm(), 1e-20);
  EXPECT_EQ(LogSO3(Eigen::Quaterniond::Identity()).norm(), 0.0);
}

TEST(So3, AngleNearPiHasMagnitudePi) {
  const Eigen::Vector3d axis = Eigen::Vector3d(1, 2, -1).normalized();
  const Eigen::Vector3d v = LogSO3(ExpSO3((M_PI - 1e-9) * axis));
  EXPECT_NEAR(v.norm(), M_PI - 1e-9, 1e-8);
  // Slightly beyond π, log wraps to the shorter rotation about the opposite axis.
  const Eigen::Vector3d w = LogSO3(ExpSO3((M_PI + 0.1) * axis));
  EXPECT_NEAR(w.norm(), M_PI - 0.1, 1e-9);
  EXPECT_LT((w.normalized() + axis).norm(), 1e-9);
}

TEST(So3, LogOfNegatedQuaternionIsSameRotation) {
  const Eigen::Quaterniond q = ExpSO3(Eigen::Vector3d(0.4, 0.1, -0.2));
  Eigen::Quaterniond neg;
  neg.coeffs() = -q.coeffs();
  EXPECT_LT((LogSO3(q) - LogSO3(neg)).norm(), kRoundTripTol);
}

TEST(So3, SkewIsCrossProduct) {
  const Eigen::Vector3d a(1, -2, 3), b(0.5, 4, -1);
  EXPECT_LT((Skew(a) * b - a.cross(b)).norm(), kRoundTripTol);
}

TEST(So3, ProjectToRotationGivesProperRotation) {
  Eigen::Matrix3d M = ExpSO3(Eigen::Vector3d(0.2, 0.3, 0.4)).toRotationMatrix();
  M(0, 1) += 1e-3;  // Slightly non-orthonormal.
  const Eigen::Matrix3d R = ProjectToRotation(M);
  EXPECT_LT((R.transpose() * R - Eigen::Matrix3d::Identity()).norm(), 1e-12);
  EXPECT_NEAR(R.determinant(), 1.0, 1e-12);
  EXPECT_LT((R - M).norm(), 2e-3);
  // A reflection is mapped to a rotation, never kept.
  EXPECT_NEAR(ProjectToRotation(-Eigen::Matrix3d::Identity()).determinant(), 1.0, 1e-12);
}

TEST(So3, WrapAngle) {
  EXPECT_NEAR(WrapAngle(3 * M_PI), M_PI, 1e-12);
  EXPECT_NEAR(WrapAngle(-M_PI), M_PI, 1e-12);
  EXPECT_NEAR(WrapAngle(0.5 - 4 * M_PI), 0.5, 1e-12);
  EXPECT_NEAR(WrapAngle(-0.5), -0.5, 1e-15);
}

// Round trip against the composition the robot and task files use, over a grid that includes
// the gimbal lock, and a known rotation.
TEST(SO3, RollPitchYawInvertsTheFixedAxisComposition) {
  for (double roll = -3.0; roll <= 3.0; roll += 0.75) {
    for (double pitch = -M_PI / 2; pitch <= M_PI / 2 + 1e-9; pitch += M_PI / 8) {
      for (double yaw = -3.0; yaw <= 3.0; yaw += 0.75) {
        const Eigen::Matrix3d R = (RotZ(yaw) * RotY(pitch) * RotX(roll)).toRotationMatrix();
        const Eigen::Vector3d rpy = RollPitchYaw(R);
        const Eigen::Matrix3d back =
            (RotZ(rpy.z()) * RotY(rpy.y()) * RotX(rpy.x())).toRotationMatrix();
        EXPECT_LT((back - R).norm(), 1e-9) << roll << " " << pitch << " " << yaw;
        if (std::abs(std::abs(pitch) - M_PI / 2) > 1e-6) {
          EXPECT_NEAR(rpy.x(), roll, 1e-9);
          EXPECT_NEAR(rpy.y(), pitch, 1e-9);
          EXPECT_NEAR(rpy.z(), yaw, 1e-9);
        }
      }
    }
  }
  // The TCP pointing down, closing along R's y: rpy_deg [180, 0, -90] as in the task files.
  const Eigen::Vector3d rpy =
      RollPitchYaw((RotZ(-M_PI / 2) * RotY(0.0) * RotX(M_PI)).toRotationMatrix());
  EXPECT_NEAR(std::abs(rpy.x()), M_PI, 1e-12);
  EXPECT_NEAR(rpy.y(), 0.0, 1e-12);
  EXPECT_NEAR(rpy.z(), -M_PI / 2, 1e-12);
}

}  // namespace
}  // namespace odil::geometry
