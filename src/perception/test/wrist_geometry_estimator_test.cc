// WristGeometryEstimator on ray-cast plain boxes (synthetic_scene.h): the shape alone recovers
// a known camera motion; a flat patch is reported as observing 3 directions and keeps the guess
// along the other 3; bad input gives statuses.

#include "odil/perception/wrist_geometry_estimator.h"

#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <cmath>

#include "odil/geometry/so3.h"
#include "synthetic_scene.h"

namespace odil::perception {
namespace {

using geometry::Pose;
using test::LookAt;
using test::SynthBox;

// A plain (one colour, texture 0) 6 x 4 x 3 cm box on the table at the origin.
SynthBox PlainBox() {
  SynthBox b;
  b.half = Eigen::Vector3d(0.03, 0.02, 0.015);
  b.X_WB = Pose(geometry::RotZ(0.3), Eigen::Vector3d(0.0, 0.0, 0.015));
  b.faces.fill(cv::Vec3b(60, 90, 200));
  b.texture = 0;
  return b;
}

// A wrist camera 22 cm from the box, looking down at ~50°, so that the top and two sides show.
Pose BottleneckCamera() {
  return LookAt(Eigen::Vector3d(0.12, 0.08, 0.17), Eigen::Vector3d(0.0, 0.0, 0.01));
}

// The camera moved by a small motion in its own frame.
Pose Moved(const Pose& X_WC, const Eigen::Vector3d& t_C, const Eigen::Vector3d& theta_u_C) {
  return X_WC * Pose(geometry::ExpSO3(theta_u_C), t_C);
}

double Degrees(double rad) { return rad * 180.0 / M_PI; }

// The plain box seen from the bottleneck and after a camera motion of 1.8 cm / 4.3°, the true
// δ = X_CwCwB, and a guess off by 8 mm / 2.5°, the size of a stage-1 prior's error.
struct MovedBox {
  test::View bottleneck, live;
  Pose truth, guess;
};
MovedBox MovedBoxScene() {
  const SynthBox box = PlainBox();
  MovedBox m;
  m.bottleneck = test::RenderView({box}, 0, 1, BottleneckCamera());
  const Pose X_WCw = Moved(BottleneckCamera(), Eigen::Vector3d(0.012, -0.008, 0.01),
                           Eigen::Vector3d(0.03, -0.04, 0.06));
  m.live = test::RenderView({box}, 0, 2, X_WCw);
  m.truth = X_WCw.inverse() * BottleneckCamera();
  m.guess = Pose(geometry::ExpSO3(Eigen::Vector3d(0.0, 0.03, -0.03)) * m.truth.rotation(),
                 m.truth.translation() + Eigen::Vector3d(0.006, -0.004, 0.003));
  return m;
}

TEST(WristGeometryEstimator, ShapeAloneRecoversTheCameraMotion) {
  const MovedBox scene = MovedBoxScene();
  const test::View& bottleneck = scene.bottleneck;
  const test::View& live = scene.live;
  const Pose& truth = scene.truth;
  const Pose& guess = scene.guess;
  const WristGeometryEstimator estimator(bottleneck.frame, bottleneck.mask);
  const WristGeometryEstimate e = estimator.Estimate(live.frame, guess);
  ASSERT_TRUE(e.ok()) << e.message;
  std::printf("  %s, %d bottleneck and %d live points, %.1f ms\n", e.message.c_str(),
              e.num_bottleneck_points, e.num_live_points, e.total_ms);
  EXPECT_EQ(e.observed_dofs, 6) << e.unobserved;
  EXPECT_GT(e.fitness, 0.8);
  EXPECT_LT(e.rmse_m, 0.0015);
  // At the object (the error of δ's translation also mixes in the rotation's lever arm).
  const Eigen::Vector3d c_CwB = bottleneck.X_CO.translation();
  EXPECT_LT((e.X_CwCwB * c_CwB - truth * c_CwB).norm(), 0.001);
  EXPECT_LT(Degrees(geometry::RotationDistance(e.X_CwCwB, truth)), 0.5);
  // The guess was 7.8 mm off at the object: the registration did the work.
  EXPECT_GT((guess * c_CwB - truth * c_CwB).norm(), 0.007);
  // The covariance is positive definite and claims sub-millimetre precision.
  const Eigen::SelfAdjointEigenSolver<geometry::Matrix6d> eig(e.covariance);
  EXPECT_GT(eig.eigenvalues().minCoeff(), 0.0);
  EXPECT_LT(std::sqrt(e.covariance.topLeftCorner<3, 3>().trace()), 0.01);
}

TEST(WristGeometryEstimator, FlatPatchObservesThreeDirectionsAndKeepsTheGuessInPlane) {
  // A large box seen from straight above, its mask shrunk to the inside of the top face: a plane
  // fixes its normal's translation and the two tilts, nothing else.
  SynthBox slab = PlainBox();
  slab.half = Eigen::Vector3d(0.2, 0.2, 0.015);
  slab.X_WB = Pose(Eigen::Matrix3d::Identity(), Eigen::Vector3d(0.0, 0.0, 0.015));
  const Pose X_WCb = LookAt(Eigen::Vector3d(0.0, 0.001, 0.25), Eigen::Vector3d::Zero());
  test::View bottleneck = test::RenderView({slab}, 0, 1, X_WCb);
  cv::Mat inner = cv::Mat::zeros(bottleneck.mask.size(), CV_8UC1);
  inner(cv::Rect(220, 140, 200, 200)).setTo(255);
  bottleneck.mask &= inner;
  const Pose X_WCw = Moved(X_WCb, Eigen::Vector3d(0.004, 0.003, 0.006), Eigen::Vector3d::Zero());
  const test::View live = test::RenderView({slab}, 0, 2, X_WCw);
  const Pose truth = X_WCw.inverse() * X_WCb;
  // The guess is 5 mm off in the plane (along Cw's x) and 4 mm off along the normal.
  const Pose guess(truth.rotation(), truth.translation() + Eigen::Vector3d(0.005, 0.0, 0.004));
  const WristGeometryEstimator estimator(bottleneck.frame, bottleneck.mask);
  const WristGeometryEstimate e = estimator.Estimate(live.frame, guess);
  ASSERT_TRUE(e.ok()) << e.message;
  EXPECT_EQ(e.observed_dofs, 3) << e.unobserved;
  // The two shifts in the plane and the turn about its normal (Cw's z: the camera looks down).
  ASSERT_EQ(e.unobserved_translations.size(), 2u) << e.unobserved;
  ASSERT_EQ(e.unobserved_rotations.size(), 1u) << e.unobserved;
  EXPECT_GT(std::abs(e.unobserved_rotations[0].z()), 0.99) << e.unobserved;
  for (const Eigen::Vector3d& a : e.unobserved_translations) EXPECT_LT(std::abs(a.z()), 0.05);
  const Eigen::Vector3d error = e.X_CwCwB.translation() - truth.translation();
  EXPECT_LT(std::abs(error.z()), 0.001) << "the normal's offset is observed";
  EXPECT_NEAR(error.x(), 0.005, 0.001) << "the in-plane offset is held at the guess";
  // The covariance says which is which.
  EXPECT_LT(std::sqrt(e.covariance(2, 2)), 0.002);
  EXPECT_GT(std::sqrt(e.covariance(0, 0)), 0.05);  // unobserved_std_m
}

TEST(WristGeometryEstimator, ABarSeenFromAboveLeavesItsLengthUnobserved) {
  // A 2.6 x 11 x 3 cm bar (the sharpener's size) from 20 cm straight above: its side faces are
  // hidden, and the ends' depth edges give nearest-neighbour ICP no pull along the bar. That
  // direction is reported, and held at the guess; the others are measured. (The shape alone:
  // the outline fixes the length, ABarsOutlineFixesItsLength.)
  SynthBox bar = PlainBox();
  bar.half = Eigen::Vector3d(0.013, 0.055, 0.015);
  const Pose X_WC = LookAt(Eigen::Vector3d(0.03, 0.0, 0.2), Eigen::Vector3d::Zero());
  const test::View bottleneck = test::RenderView({bar}, 0, 1, X_WC);
  WristGeometryOptions shape_only;
  shape_only.use_silhouette = false;
  const WristGeometryEstimator estimator(bottleneck.frame, bottleneck.mask, shape_only);
  const Eigen::Vector3d c = bottleneck.X_CO.translation();
  const Eigen::Vector3d along_C =
      (X_WC.rotation().inverse() * (bar.X_WB.rotation() * Eigen::Vector3d::UnitY())).normalized();
  for (std::uint64_t seed = 2; seed < 6; ++seed) {
    SCOPED_TRACE(seed);
    const test::View live = test::RenderView({bar}, 0, seed, X_WC);  // Same pose, new noise.
    const Eigen::Vector3d offset_C(0.004 * std::sin(seed), 0.004 * std::cos(seed), 0.002);
    const Pose guess(Eigen::Quaterniond::Identity(), offset_C);
    const WristGeometryEstimate e = estimator.Estimate(live.frame, guess);
    ASSERT_TRUE(e.ok()) << e.message;
    EXPECT_EQ(e.observed_dofs, 5) << e.unobserved;
    ASSERT_EQ(e.unobserved_translations.size(), 1u) << e.unobserved;
    EXPECT_TRUE(e.unobserved_rotations.empty()) << e.unobserved;
    EXPECT_GT(std::abs(e.unobserved_translations[0].dot(along_C)), 0.95) << e.unobserved;
    const Eigen::Vector3d error = e.X_CwCwB * c - c;  // The truth is the identity.
    EXPECT_NEAR(error.dot(along_C), offset_C.dot(along_C), 0.0005) << "held at the guess";
    EXPECT_LT((error - error.dot(along_C) * along_C).norm(), 0.001) << "the rest is measured";
  }
}

// The same bar with the silhouette term: its outline against the table ends the bar, so the
// length is observed and measured, from a guess 4-5 mm off along it, to within 1 mm (the
// outline's pixels are ~0.3 mm at 20 cm). A flat sleeve on the table (uncover_scissor with plain
// objects) is this case.
TEST(WristGeometryEstimator, ABarsOutlineFixesItsLength) {
  SynthBox bar = PlainBox();
  bar.half = Eigen::Vector3d(0.013, 0.055, 0.015);
  const Pose X_WC = LookAt(Eigen::Vector3d(0.03, 0.0, 0.2), Eigen::Vector3d::Zero());
  const test::View bottleneck = test::RenderView({bar}, 0, 1, X_WC);
  const WristGeometryEstimator estimator(bottleneck.frame, bottleneck.mask);
  const Eigen::Vector3d c = bottleneck.X_CO.translation();
  const Eigen::Vector3d along_C =
      (X_WC.rotation().inverse() * (bar.X_WB.rotation() * Eigen::Vector3d::UnitY())).normalized();
  for (std::uint64_t seed = 2; seed < 6; ++seed) {
    SCOPED_TRACE(seed);
    // The camera moved 6 mm along the bar and turned 2° about its axis; the guess is the
    // bottleneck pose plus the bar test's offsets.
    const Pose X_WCw = Moved(X_WC, 0.006 * along_C, Eigen::Vector3d(0.0, 0.0, 0.035));
    const test::View live = test::RenderView({bar}, 0, seed, X_WCw);
    const Pose truth = X_WCw.inverse() * X_WC;
    const Eigen::Vector3d offset_C =
        0.004 * along_C + Eigen::Vector3d(0.002 * std::sin(seed), 0.002 * std::cos(seed), 0.002);
    const Pose guess(Eigen::Quaterniond::Identity(), offset_C);
    const WristGeometryEstimate e = estimator.Estimate(live.frame, guess);
    ASSERT_TRUE(e.ok()) << e.message;
    const Eigen::Vector3d rot_err = geometry::PoseError(e.X_CwCwB, truth).tail<3>();
    std::printf("  %s; rot err %.3f %.3f %.3f deg\n", e.message.c_str(), Degrees(rot_err.x()),
                Degrees(rot_err.y()), Degrees(rot_err.z()));
    EXPECT_EQ(e.observed_dofs, 6) << e.unobserved;
    EXPECT_GT(e.silhouette_points, 50);
    EXPECT_LT(e.silhouette_rms_px, 1.5);
    EXPECT_LT((e.X_CwCwB * c - truth * c).norm(), 0.001);
    EXPECT_LT(Degrees(geometry::RotationDistance(e.X_CwCwB, truth)), 0.5);
    // The guess was off along the bar by more than the tolerance: the outline did the work.
    EXPECT_GT(std::abs((guess * c - truth * c).dot(along_C)), 0.003);
    // ... and says so in the covariance: the length's σ is millimetric, not unobserved_std_m.
    EXPECT_LT(std::sqrt(along_C.dot(e.covariance.topLeftCorner<3, 3>() * along_C)), 0.01);
  }
}

// A correction larger than max_correction_m is another fit, not a refinement: refused. The same
// scene as ShapeAloneRecoversTheCameraMotion, whose guess is 7.8 mm off at the object: accepted
// with the default 3 cm, refused with a 5 mm limit.
TEST(WristGeometryEstimator, AFitFarFromTheGuessIsRefused) {
  const MovedBox scene = MovedBoxScene();
  const test::View& bottleneck = scene.bottleneck;
  const test::View& live = scene.live;
  const Pose& guess = scene.guess;
  EXPECT_TRUE(
      WristGeometryEstimator(bottleneck.frame, bottleneck.mask).Estimate(live.frame, guess).ok());
  WristGeometryOptions strict;
  strict.max_correction_m = 0.005;
  const WristGeometryEstimate e =
      WristGeometryEstimator(bottleneck.frame, bottleneck.mask, strict).Estimate(live.frame, guess);
  EXPECT_EQ(e.status, WristGeometryStatus::kPoorFit) << e.message;
  EXPECT_NE(e.message.find("from the guess"), std::string::npos) << e.message;
  EXPECT_TRUE(e.X_CwCwB.translation().isZero()) << "no made-up pose";
}

TEST(WristGeometryEstimator, BadInputGivesStatuses) {
  const SynthBox box = PlainBox();
  const test::View bottleneck = test::RenderView({box}, 0, 1, BottleneckCamera());
  const WristGeometryEstimator estimator(bottleneck.frame, bottleneck.mask);
  // A guess that puts the object 50 cm to the side: nothing there to register.
  const Pose away(Eigen::Quaterniond::Identity(), Eigen::Vector3d(0.5, 0.0, 0.0));
  const WristGeometryEstimate far = estimator.Estimate(bottleneck.frame, away);
  EXPECT_EQ(far.status, WristGeometryStatus::kTooFewPoints) << far.message;
  EXPECT_NE(far.message.find("out of view"), std::string::npos) << far.message;
  const Pose nan(Eigen::Quaterniond::Identity(), Eigen::Vector3d(NAN, 0.0, 0.0));
  EXPECT_EQ(estimator.Estimate(bottleneck.frame, nan).status, WristGeometryStatus::kInvalidInput);
  camera::RgbdFrame broken = bottleneck.frame;
  broken.depth_m = cv::Mat();
  EXPECT_EQ(estimator.Estimate(broken, Pose::Identity()).status,
            WristGeometryStatus::kInvalidInput);
  // A live view of another shape where the object should be: refused as a poor fit.
  SynthBox other = box;
  other.half = Eigen::Vector3d(0.012, 0.05, 0.03);
  const test::View wrong = test::RenderView({other}, 0, 2, BottleneckCamera());
  const WristGeometryEstimate poor = estimator.Estimate(wrong.frame, Pose::Identity());
  EXPECT_EQ(poor.status, WristGeometryStatus::kPoorFit) << poor.message;
  // An empty bottleneck mask is a load-time error.
  EXPECT_THROW(
      WristGeometryEstimator(bottleneck.frame, cv::Mat::zeros(bottleneck.mask.size(), CV_8UC1)),
      std::invalid_argument);
}

TEST(WristGeometryEstimator, DeltaFromBottleneckInvertsEquation3) {
  const Pose X_RE(geometry::ExpSO3(Eigen::Vector3d(0.1, -0.2, 0.3)),
                  Eigen::Vector3d(0.4, 0.1, 0.2));
  const Pose X_ECw(geometry::ExpSO3(Eigen::Vector3d(0.0, 0.1, 1.5)),
                   Eigen::Vector3d(0.07, 0.0, 0.02));
  const Pose delta(geometry::ExpSO3(Eigen::Vector3d(0.02, 0.03, -0.05)),
                   Eigen::Vector3d(0.01, -0.02, 0.005));
  const Pose X_RBt = X_RE * X_ECw * delta * X_ECw.inverse();  // Eq. (3).
  const Pose back = WristDeltaFromBottleneck(X_RE, X_ECw, X_RBt);
  EXPECT_LT(geometry::TranslationDistance(back, delta), 1e-12);
  EXPECT_LT(geometry::RotationDistance(back, delta), 1e-12);
}

}  // namespace
}  // namespace odil::perception
