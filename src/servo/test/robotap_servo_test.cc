#include "odil/servo/robotap_servo.h"

#include <gtest/gtest.h>

#include <cmath>
#include <opencv2/imgproc.hpp>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

#include "odil/geometry/pose.h"
#include "odil/geometry/so3.h"

namespace odil::servo {
namespace {

using geometry::Pose;
using geometry::Vector6d;

// The camera moved by the body twist V (in its own frame) for time h.
Pose Move(const Pose& X_WC, const Vector6d& V, double h) {
  return X_WC * Pose(geometry::ExpSO3(V.tail<3>() * h), V.head<3>() * h);
}

Eigen::Vector2d NormalizedProjection(const Pose& X_WC, const Eigen::Vector3d& p_WQ) {
  const Eigen::Vector3d p_CQ = X_WC.inverse() * p_WQ;
  return p_CQ.head<2>() / p_CQ.z();
}

TEST(PointInteractionMatrix, MatchesFiniteDifferencesOfTheProjection) {
  const std::uint64_t seed = 5;
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  // Central differences of a smooth map: error O(h²) ~ 1e-10 at h = 1e-5; 1e-7 leaves 1000x.
  constexpr double kTolerance = 1e-7;
  constexpr double kStep = 1e-5;
  for (int trial = 0; trial < 50; ++trial) {
    const Pose X_WC(geometry::ExpSO3(Eigen::Vector3d(u(rng), u(rng), u(rng))),
                    Eigen::Vector3d(u(rng), u(rng), u(rng)));
    // A point 0.1-0.6 m in front of the camera, up to ±40° off axis.
    const double Z = 0.35 + 0.25 * u(rng);
    const Eigen::Vector3d p_CQ(0.8 * Z * u(rng), 0.8 * Z * u(rng), Z);
    const Eigen::Vector3d p_WQ = X_WC * p_CQ;
    const Eigen::Vector2d s = NormalizedProjection(X_WC, p_WQ);
    const Eigen::Matrix<double, 2, 6> L = PointInteractionMatrix(s.x(), s.y(), Z);
    for (int c = 0; c < 6; ++c) {
      const Vector6d V = Vector6d::Unit(c);
      const Eigen::Vector2d numeric = (NormalizedProjection(Move(X_WC, V, kStep), p_WQ) -
                                       NormalizedProjection(Move(X_WC, V, -kStep), p_WQ)) /
                                      (2.0 * kStep);
      EXPECT_LT((L.col(c) - numeric).norm(), kTolerance)
          << "seed " << seed << " trial " << trial << " column " << c;
    }
  }
}

// Points on a tilted plane ~0.3 m in front of the desired camera.
std::vector<Eigen::Vector3d> ScenePoints() {
  std::vector<Eigen::Vector3d> p_W;
  for (int i = 0; i < 5; ++i) {
    for (int j = 0; j < 4; ++j) {
      p_W.emplace_back(-0.06 + 0.03 * i, -0.045 + 0.03 * j, 0.3 + 0.05 * (i - j) * 0.03);
    }
  }
  return p_W;
}

std::vector<IbvsPoint> Features(const Pose& X_WC, const Pose& X_WC_star,
                                const std::vector<Eigen::Vector3d>& p_W) {
  std::vector<IbvsPoint> points;
  for (const Eigen::Vector3d& p : p_W) {
    points.push_back({NormalizedProjection(X_WC, p), NormalizedProjection(X_WC_star, p),
                      (X_WC.inverse() * p).z()});
  }
  return points;
}

TEST(IbvsVelocity, ThreePointsGiveTheExactExponentialDecay) {
  // With 3 points L is 6x6 and (generically) invertible: L v = −λ e exactly.
  const std::vector<Eigen::Vector3d> p_W = {{0.05, 0.0, 0.3}, {-0.04, 0.03, 0.32},
                                            {0.0, -0.05, 0.28}};
  const Pose X_WC_star = Pose::Identity();
  const Pose X_WC(geometry::RotZ(0.1), Eigen::Vector3d(0.01, -0.02, -0.05));
  const std::vector<IbvsPoint> points = Features(X_WC, X_WC_star, p_W);
  const auto v = IbvsVelocity(points, Eigen::MatrixXd::Identity(6, 6), 0.7);
  ASSERT_TRUE(v.has_value());
  for (const IbvsPoint& p : points) {
    const Eigen::Vector2d sdot = PointInteractionMatrix(p.s.x(), p.s.y(), p.Z_m) * *v;
    EXPECT_LT((sdot + 0.7 * (p.s - p.s_star)).norm(), 1e-9);
  }
}

TEST(IbvsVelocity, FourDofLawBringsTheCameraBackToTheDesiredPose) {
  // A kinematic camera integrated with the law restricted to translation + rotation about the
  // camera's z (G selects those columns): the camera offset by 8 cm, 10 cm back and 20° of yaw
  // must return to the desired pose.
  const std::vector<Eigen::Vector3d> p_W = ScenePoints();
  const Pose X_WC_star = Pose::Identity();
  Pose X_WC(geometry::RotZ(20.0 * M_PI / 180.0), Eigen::Vector3d(0.05, -0.06, -0.10));
  Eigen::MatrixXd G = Eigen::MatrixXd::Zero(6, 4);
  G(0, 0) = G(1, 1) = G(2, 2) = G(5, 3) = 1.0;
  constexpr double kDt = 0.1;
  for (int k = 0; k < 200; ++k) {
    const auto u = IbvsVelocity(Features(X_WC, X_WC_star, p_W), G, 1.0);
    ASSERT_TRUE(u.has_value());
    X_WC = Move(X_WC, G * *u, kDt);
  }
  // λ dt = 0.1 per step: after 200 steps the error has decayed by ~0.9^200 ≈ 7e-10.
  EXPECT_LT(geometry::TranslationDistance(X_WC, X_WC_star), 1e-6);
  EXPECT_LT(geometry::RotationDistance(X_WC, X_WC_star), 1e-6);
}

TEST(IbvsVelocity, RefusesTooFewOrInvalidPoints) {
  const std::vector<IbvsPoint> one = {{Eigen::Vector2d(0.1, 0.0), Eigen::Vector2d::Zero(), 0.3},
                                      {Eigen::Vector2d(0.0, 0.1), Eigen::Vector2d::Zero(), 0.3}};
  EXPECT_FALSE(IbvsVelocity(one, Eigen::MatrixXd::Identity(6, 6), 1.0).has_value());
  std::vector<IbvsPoint> bad = Features(Pose::Identity(), Pose::Identity(), ScenePoints());
  bad[3].Z_m = 0.0;
  EXPECT_FALSE(IbvsVelocity(bad, Eigen::MatrixXd::Identity(6, 6), 1.0).has_value());
}

cv::Mat TexturedImage(std::mt19937_64& rng) {
  cv::Mat noise(240, 320, CV_8UC1);
  cv::randu(noise, 0, 255);
  cv::Mat image;
  cv::GaussianBlur(noise, image, cv::Size(0, 0), 2.0);  // Blobs a few px wide, LK-trackable.
  cv::normalize(image, image, 0, 255, cv::NORM_MINMAX);
  (void)rng;
  return image;
}

TEST(TrackPointsPyramidalLk, RecoversASubpixelShift) {
  std::mt19937_64 rng(3);
  cv::setRNGSeed(3);
  const cv::Mat previous = TexturedImage(rng);
  // Shift by (6.3, -4.6) px with bilinear interpolation: current(x) = previous(x - shift).
  const cv::Point2f shift(6.3f, -4.6f);
  const cv::Mat M = (cv::Mat_<double>(2, 3) << 1, 0, shift.x, 0, 1, shift.y);
  cv::Mat current;
  cv::warpAffine(previous, current, M, previous.size(), cv::INTER_LINEAR, cv::BORDER_REFLECT);
  std::vector<cv::Point2f> points;
  for (int v = 60; v <= 180; v += 30) {
    for (int u = 60; u <= 260; u += 40) points.emplace_back(u, v);
  }
  std::vector<cv::Point2f> tracked;
  std::vector<bool> ok;
  TrackPointsPyramidalLk(previous, current, points, 21, 3, 30, 0.01, &tracked, &ok);
  // Bilinear resampling blurs the shifted image slightly; measured residuals ~0.01-0.03 px.
  constexpr double kTolerancePx = 0.1;
  for (std::size_t i = 0; i < points.size(); ++i) {
    ASSERT_TRUE(ok[i]) << "point " << i;
    const cv::Point2f error = tracked[i] - (points[i] + shift);
    EXPECT_LT(std::hypot(error.x, error.y), kTolerancePx) << "point " << i;
  }
}

TEST(TrackPointsPyramidalLk, LosesPointsWithoutTexture) {
  const cv::Mat flat(120, 160, CV_8UC1, cv::Scalar(128));
  std::vector<cv::Point2f> tracked;
  std::vector<bool> ok;
  TrackPointsPyramidalLk(flat, flat, {cv::Point2f(80, 60)}, 21, 2, 30, 0.01, &tracked, &ok);
  ASSERT_EQ(ok.size(), 1u);
  EXPECT_FALSE(ok[0]);
}

TEST(RoboTapServoOptions, ValidateNamesTheField) {
  EXPECT_NO_THROW(RoboTapServoOptions{}.Validate());
  const auto message = [](const RoboTapServoOptions& o) {
    try {
      o.Validate();
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  RoboTapServoOptions o;
  o.klt_window_px = 20;
  EXPECT_NE(message(o).find("RoboTapServoOptions.klt_window_px"), std::string::npos);
  o = {};
  o.reacquire_below_points = o.min_points - 1;
  EXPECT_NE(message(o).find("reacquire_below_points"), std::string::npos);
  o = {};
  o.gain_per_s = 20.0;  // λ·period > 1 overshoots every step.
  EXPECT_NE(message(o).find("gain_per_s"), std::string::npos);
  o = {};
  o.converged_px = 0.0;
  EXPECT_NE(message(o).find("converged_px"), std::string::npos);
  o = {};
  o.features.downscale = 0.0;  // Nested options are validated too.
  EXPECT_THROW(o.Validate(), std::invalid_argument);
}

}  // namespace
}  // namespace odil::servo
