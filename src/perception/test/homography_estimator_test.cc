#include "odil/perception/homography_estimator.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <opencv2/imgproc.hpp>
#include <random>
#include <stdexcept>
#include <vector>

#include "odil/camera/intrinsics.h"
#include "odil/geometry/so3.h"

namespace odil::perception {
namespace {

using geometry::Pose;

// ---------------------------------------------------------------------------------------------
// Decomposition on synthetic homographies (no images): H = R + t nᵀ / d from known δ = X_CwCwB
// and a plane n*ᵀ p = d* in CwB, and normalized points on that plane seen by both cameras.

struct PlaneMotion {
  Pose X_CwCwB;           // δ.
  Eigen::Vector3d n_CwB;  // Unit normal, n·p = d > 0 on the plane.
  double d_m = 0.25;      // Plane distance from CwB.
  Eigen::Matrix3d H() const {
    return X_CwCwB.rotation_matrix() + X_CwCwB.translation() * n_CwB.transpose() / d_m;
  }
};

// Normalized points of the plane visible in both cameras (in front of both).
void PlanePoints(const PlaneMotion& pm, std::mt19937_64& rng, std::vector<Eigen::Vector2d>* m_star,
                 std::vector<Eigen::Vector2d>* m) {
  std::uniform_real_distribution<double> u(-0.4, 0.4);
  m_star->clear();
  m->clear();
  while (m_star->size() < 60) {
    const Eigen::Vector3d ray(u(rng), u(rng), 1.0);
    const double s = pm.d_m / pm.n_CwB.dot(ray);
    if (!(s > 0.0)) continue;
    const Eigen::Vector3d p_CwB = s * ray;
    const Eigen::Vector3d p_Cw = pm.X_CwCwB * p_CwB;
    if (!(p_Cw.z() > 0.01)) continue;
    m_star->push_back(ray.head<2>());
    m->push_back(p_Cw.head<2>() / p_Cw.z());
  }
}

Eigen::Vector3d RandomUnit(std::mt19937_64& rng) {
  std::normal_distribution<double> n(0.0, 1.0);
  return Eigen::Vector3d(n(rng), n(rng), n(rng)).normalized();
}

// Distance between a decomposition and the truth: rotation angle + |Δ(t/d)| + normal angle.
double DistanceToTruth(const HomographyDecomposition& d, const PlaneMotion& pm) {
  const Eigen::Matrix3d R = pm.X_CwCwB.rotation_matrix();
  return geometry::LogSO3(Eigen::Matrix3d(d.R_CwCwB * R.transpose())).norm() +
         (d.t_CwCwB_over_d - pm.X_CwCwB.translation() / pm.d_m).norm() +
         std::acos(std::clamp(d.n_CwB.dot(pm.n_CwB), -1.0, 1.0));
}

const double kNormalGate = HomographyEstimatorOptions().min_translation_ratio_for_normal;

// Exact H in double precision: OpenCV's decomposition (SVD + closed form) is good to ~1e-12
// here, the visibility filter takes float points. Measured worst DistanceToTruth over the cases
// below: ~3e-7 (the acos of a dot product near 1 amplifies 1e-14 to ~1e-7). Tolerance 10x.
constexpr double kExactDecompositionTol = 3e-6;

PlaneMotion RandomMotion(std::mt19937_64& rng) {
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  PlaneMotion pm;
  // Normals within ~50° of the optical axis (the camera looks at the object), motions of a few
  // cm and up to ~35°: stage three's range and beyond.
  Eigen::Vector3d n = Eigen::Vector3d(0.6 * u(rng), 0.6 * u(rng), 1.0).normalized();
  pm.n_CwB = n;
  pm.d_m = 0.2 + 0.1 * std::abs(u(rng));
  const Eigen::Vector3d t = 0.08 * Eigen::Vector3d(u(rng), u(rng), u(rng));
  pm.X_CwCwB = Pose(geometry::ExpSO3(RandomUnit(rng) * 0.6 * std::abs(u(rng))), t);
  return pm;
}

TEST(HomographyDecomposition, BothAdmissibleSolutionsAndTheTruthOnSyntheticPlanes) {
  const std::uint64_t seed = 17;
  std::mt19937_64 rng(seed);
  double worst = 0.0;
  int num_two = 0;
  const int kTrials = 30;
  for (int trial = 0; trial < kTrials; ++trial) {
    SCOPED_TRACE(::testing::Message() << "seed " << seed << " trial " << trial);
    const PlaneMotion pm = RandomMotion(rng);
    std::vector<Eigen::Vector2d> m_star, m;
    PlanePoints(pm, rng, &m_star, &m);
    // Any scale and sign: findHomography's H is only defined up to them.
    const double scale = (trial % 2 == 0 ? 1.0 : -1.0) * (0.3 + trial * 0.1);
    const std::vector<HomographyDecomposition> sols =
        DecomposeHomography(scale * pm.H(), m_star, m);
    // The paper: two admissible solutions after the cheirality test. With points over a wide
    // field of view the test sometimes rejects the second one as well.
    ASSERT_GE(sols.size(), 1u);
    ASSERT_LE(sols.size(), 2u);
    double d_true = DistanceToTruth(sols[0], pm);
    if (sols.size() == 2) {
      ++num_two;
      const double d1 = DistanceToTruth(sols[1], pm);
      // The other solution is a different motion (not a duplicate of the truth) ...
      EXPECT_GT(std::max(d_true, d1), 1e-3);
      d_true = std::min(d_true, d1);
    }
    worst = std::max(worst, d_true);
    EXPECT_LT(d_true, kExactDecompositionTol);
    // ... that explains the same H: both are exact factorizations of Eq. (6).
    for (const HomographyDecomposition& d : sols) {
      const Eigen::Matrix3d H = d.R_CwCwB + d.t_CwCwB_over_d * d.n_CwB.transpose();
      EXPECT_LT((H - pm.H() / Eigen::JacobiSVD<Eigen::Matrix3d>(pm.H()).singularValues()(1)).norm(),
                1e-9);
      EXPECT_NEAR(d.n_CwB.norm(), 1.0, 1e-12);
      EXPECT_NEAR(d.R_CwCwB.determinant(), 1.0, 1e-12);
      // Cheirality: every point in front of both cameras.
      for (std::size_t i = 0; i < m.size(); ++i) {
        EXPECT_GT(d.n_CwB.dot(Eigen::Vector3d(m_star[i].x(), m_star[i].y(), 1.0)), 0.0);
      }
    }
  }
  std::printf(
      "[ stage3   ] decomposition: worst distance of the true solution %.1e, %d of %d "
      "cases with 2 admissible solutions\n",
      worst, num_two, kTrials);
  // Two survivors is the common case (the spurious one then needs temporal selection).
  EXPECT_GE(num_two, kTrials / 2);
}

TEST(HomographyDecomposition, PureRotationGivesOneSolution) {
  // t = 0 (the camera only turned): OpenCV returns one solution with n = 0, which its own
  // visibility filter would reject; DecomposeHomography keeps it.
  std::mt19937_64 rng(19);
  PlaneMotion pm;
  pm.n_CwB = Eigen::Vector3d(0.1, -0.2, 1.0).normalized();
  pm.X_CwCwB = Pose(geometry::ExpSO3(Eigen::Vector3d(0.05, -0.1, 0.2)), Eigen::Vector3d::Zero());
  std::vector<Eigen::Vector2d> m_star, m;
  PlanePoints(pm, rng, &m_star, &m);
  const std::vector<HomographyDecomposition> sols = DecomposeHomography(2.0 * pm.H(), m_star, m);
  ASSERT_EQ(sols.size(), 1u);
  EXPECT_LT((sols[0].R_CwCwB - pm.X_CwCwB.rotation_matrix()).norm(), 1e-9);
  EXPECT_LT(sols[0].t_CwCwB_over_d.norm(), 1e-12);
  DecompositionSelection sel = DecompositionSelection::kNone;
  EXPECT_EQ(SelectDecomposition(sols, std::nullopt, Eigen::Vector3d::Zero(), kNormalGate, &sel), 0);
  EXPECT_EQ(sel, DecompositionSelection::kSingle);
}

TEST(HomographyDecomposition, DegenerateInputGivesNoSolution) {
  std::vector<Eigen::Vector2d> pts(10, Eigen::Vector2d(0.1, 0.1));
  EXPECT_TRUE(DecomposeHomography(Eigen::Matrix3d::Zero(), pts, pts).empty());
  Eigen::Matrix3d rank2 = Eigen::Matrix3d::Identity();
  rank2(2, 2) = 0.0;
  EXPECT_TRUE(DecomposeHomography(rank2, pts, pts).empty());
  Eigen::Matrix3d nan = Eigen::Matrix3d::Identity();
  nan(0, 1) = std::nan("");
  EXPECT_TRUE(DecomposeHomography(nan, pts, pts).empty());
  EXPECT_TRUE(DecomposeHomography(Eigen::Matrix3d::Identity(), pts, {}).empty());
}

// A curved approach to the bottleneck: δ(s) from a 8 cm / 30° offset at s = 0 to the identity
// at s = 1, the translation direction turning on the way.
PlaneMotion ApproachStep(double s) {
  PlaneMotion pm;
  pm.n_CwB = Eigen::Vector3d(0.25, -0.35, 1.0).normalized();
  pm.d_m = 0.25;
  const double a = 1.0 - s;
  const Eigen::Vector3d t(0.06 * a * std::cos(2.0 * s), 0.05 * a * std::sin(3.0 * s + 0.5),
                          -0.03 * a);
  pm.X_CwCwB = Pose(
      geometry::ExpSO3(a * Eigen::Vector3d(0.2, -0.35, 0.3) + a * s * Eigen::Vector3d(0.3, 0, 0)),
      t);
  return pm;
}

TEST(HomographyDecomposition, TemporalSelectionPicksTheTrueSolution) {
  std::mt19937_64 rng(23);
  const int kSteps = 30;
  auto true_index = [](const std::vector<HomographyDecomposition>& sols, const PlaneMotion& pm) {
    return DistanceToTruth(sols[0], pm) < DistanceToTruth(sols[1], pm) ? 0 : 1;
  };
  // First frame: no previous; the depth-fitted normal (here the truth tilted by ~3°, as a noisy
  // fit would be) decides.
  PlaneMotion pm0 = ApproachStep(0.0);
  std::vector<Eigen::Vector2d> m_star, m;
  PlanePoints(pm0, rng, &m_star, &m);
  std::vector<HomographyDecomposition> sols = DecomposeHomography(pm0.H(), m_star, m);
  ASSERT_EQ(sols.size(), 2u);
  const Eigen::Vector3d n_depth = (pm0.n_CwB + Eigen::Vector3d(0.05, 0.0, 0.0)).normalized();
  DecompositionSelection sel = DecompositionSelection::kNone;
  int chosen = SelectDecomposition(sols, std::nullopt, n_depth, kNormalGate, &sel);
  EXPECT_EQ(sel, DecompositionSelection::kDepthNormal);
  EXPECT_EQ(chosen, true_index(sols, pm0));
  std::optional<HomographyDecomposition> previous = sols[static_cast<std::size_t>(chosen)];
  // The wrong solution of the first frame, for the negative control.
  const std::optional<HomographyDecomposition> wrong = sols[static_cast<std::size_t>(1 - chosen)];
  for (int k = 1; k <= kSteps; ++k) {
    const double s = static_cast<double>(k) / (kSteps + 5);  // Stops short of t = 0.
    SCOPED_TRACE(::testing::Message() << "seed 23 step " << k << " s " << s);
    const PlaneMotion pm = ApproachStep(s);
    PlanePoints(pm, rng, &m_star, &m);
    sols = DecomposeHomography(pm.H(), m_star, m);
    ASSERT_EQ(sols.size(), 2u);
    chosen = SelectDecomposition(sols, previous, Eigen::Vector3d::Zero(), kNormalGate, &sel);
    EXPECT_EQ(sel, DecompositionSelection::kTemporal);
    EXPECT_EQ(chosen, true_index(sols, pm));
    EXPECT_LT(DistanceToTruth(sols[static_cast<std::size_t>(chosen)], pm), kExactDecompositionTol);
    previous = sols[static_cast<std::size_t>(chosen)];
    if (k == 1) {
      // Negative control: given the first frame's wrong solution as the previous one, the rule
      // follows it (it really uses the previous frame, not some property of the truth).
      EXPECT_NE(SelectDecomposition(sols, wrong, Eigen::Vector3d::Zero(), kNormalGate),
                true_index(sols, pm));
    }
  }
}

// ---------------------------------------------------------------------------------------------
// Rendered views of a textured plane (the object's face) with exact depth: the live image is the
// texture warped by a known homography (cv::warpPerspective), 2x supersampled.

constexpr int kWidth = 848;  // D405 at the paper's resolution.
constexpr int kHeight = 480;

const camera::Intrinsics& WristIntrinsics() {
  static const camera::Intrinsics K =
      camera::Intrinsics::FromFovY(kWidth, kHeight, 58.0 * M_PI / 180.0);
  return K;
}

// Multi-scale random texture with blobs and bars, blurred ~1.5 texels against aliasing.
cv::Mat MakeTexture(int size, std::uint64_t seed) {
  cv::RNG rng(seed);
  cv::Mat acc(size, size, CV_32FC3, cv::Scalar::all(0));
  for (const int scale : {5, 11, 23, 47}) {
    cv::Mat small(size / scale + 2, size / scale + 2, CV_32FC3);
    rng.fill(small, cv::RNG::UNIFORM, 0.0, 1.0);
    cv::Mat up;
    cv::resize(small, up, acc.size(), 0, 0, cv::INTER_CUBIC);
    acc += up * (scale / 47.0);
  }
  cv::Mat img;
  cv::normalize(acc, img, 0, 255, cv::NORM_MINMAX, CV_8UC3);
  for (int i = 0; i < size * size / 1200; ++i) {
    const cv::Point c(rng.uniform(0, size), rng.uniform(0, size));
    const int r = rng.uniform(3, 20);
    const cv::Scalar color(rng.uniform(0, 255), rng.uniform(0, 255), rng.uniform(0, 255));
    if (i % 2 == 0) {
      cv::circle(img, c, r, color, cv::FILLED, cv::LINE_AA);
    } else {
      cv::rectangle(img, cv::Rect(c.x - r, c.y - r / 2, 2 * r, r), color, cv::FILLED, cv::LINE_AA);
    }
  }
  cv::GaussianBlur(img, img, cv::Size(0, 0), 1.5);
  return img;
}

// World W: the table plane z = 0, textured over 50 x 50 cm; the object is its central
// 16 x 12 cm (the mask), the rest is background on the same plane.
struct PlaneScene {
  double texel_m = 0.5e-3;
  cv::Mat texture = MakeTexture(1000, 7);
  double object_half_x_m = 0.08, object_half_y_m = 0.06;
};

const PlaneScene& Scene() {
  static const PlaneScene s;
  return s;
}

struct Render {
  camera::RgbdFrame frame;
  cv::Mat mask;
};

// Camera at X_WC (optical frame) above the plane.
Render RenderPlane(const PlaneScene& s, const Pose& X_WC) {
  const camera::Intrinsics& K = WristIntrinsics();
  const Pose X_CW = X_WC.inverse();
  const Eigen::Matrix3d R_CW = X_CW.rotation_matrix();
  // Texel (i, j) -> W point ((i - c) texel, (j - c) texel, 0) -> pixel: K [r1 r2 t] A.
  const double c = 0.5 * (s.texture.cols - 1);
  Eigen::Matrix3d A;
  A << s.texel_m, 0, -c * s.texel_m, 0, s.texel_m, -c * s.texel_m, 0, 0, 1;
  Eigen::Matrix3d P;
  P.col(0) = R_CW.col(0);
  P.col(1) = R_CW.col(1);
  P.col(2) = X_CW.translation();
  const camera::Intrinsics K2 = K.Scaled(2.0);
  const Eigen::Matrix3d H2 = K2.K() * P * A;
  cv::Matx33d H2cv;
  for (int r = 0; r < 3; ++r) {
    for (int q = 0; q < 3; ++q) H2cv(r, q) = H2(r, q);
  }
  cv::Mat big;
  cv::warpPerspective(s.texture, big, H2cv, cv::Size(K2.width, K2.height), cv::INTER_LINEAR,
                      cv::BORDER_CONSTANT, cv::Scalar::all(0));
  Render r;
  r.frame = camera::MakeFrame(K);
  cv::resize(big, r.frame.rgb, r.frame.rgb.size(), 0, 0, cv::INTER_AREA);
  r.mask = cv::Mat::zeros(K.height, K.width, CV_8UC1);
  // Depth: the ray's z where it meets the plane, n_C · p = h (n_C = R_CW (−e_z), h = camera
  // height).
  const Eigen::Vector3d n_C = -R_CW.col(2);
  const double h = X_WC.translation().z();
  const double half_extent = c * s.texel_m;
  for (int v = 0; v < K.height; ++v) {
    for (int u = 0; u < K.width; ++u) {
      const Eigen::Vector3d ray((u - K.cx) / K.fx, (v - K.cy) / K.fy, 1.0);
      const double denom = n_C.dot(ray);
      if (!(denom > 1e-9)) continue;
      const double Z = h / denom;
      const Eigen::Vector3d p_W = X_WC * (Z * ray);
      if (std::abs(p_W.x()) > half_extent || std::abs(p_W.y()) > half_extent) continue;
      r.frame.depth_m.at<float>(v, u) = static_cast<float>(Z);
      if (std::abs(p_W.x()) < s.object_half_x_m && std::abs(p_W.y()) < s.object_half_y_m) {
        r.mask.at<std::uint8_t>(v, u) = 255;
      }
    }
  }
  return r;
}

Pose LookAt(const Eigen::Vector3d& eye, const Eigen::Vector3d& target, double roll) {
  const Eigen::Vector3d z = (target - eye).normalized();
  const Eigen::Vector3d up = -Eigen::Vector3d::UnitY();
  const Eigen::Vector3d y = (up - up.dot(z) * z).normalized();
  Eigen::Matrix3d R;
  R.col(0) = y.cross(z);
  R.col(1) = y;
  R.col(2) = z;
  return Pose(Eigen::Quaterniond(R) * geometry::RotZ(roll), eye);
}

Pose BottleneckCamera() {
  return LookAt(Eigen::Vector3d(0.02, -0.05, 0.25), Eigen::Vector3d(0.0, 0.0, 0.0), 0.1);
}

const Render& BottleneckRender() {
  static const Render r = RenderPlane(Scene(), BottleneckCamera());
  return r;
}

// The true e (Eq. 4) for the estimator's m*: lift m* onto the true plane in CwB, move it to Cw.
struct Truth {
  geometry::Vector6d e;
  double rho = 0.0;
  Eigen::Vector3d n_CwB;
  Pose X_CwCwB;
};

Truth TrueTaskFunction(const Pose& X_WCw, const Eigen::Vector3d& m_star) {
  const Pose X_WCwB = BottleneckCamera();
  Truth t;
  t.X_CwCwB = X_WCw.inverse() * X_WCwB;
  t.n_CwB = -X_WCwB.rotation_matrix().transpose().col(2);
  const double d_star = X_WCwB.translation().z();
  const Eigen::Vector3d p_CwB = d_star / t.n_CwB.dot(m_star) * m_star;
  const Eigen::Vector3d p_Cw = t.X_CwCwB * p_CwB;
  t.rho = p_Cw.z() / p_CwB.z();
  t.e.head<3>() = (p_Cw - p_CwB) / p_CwB.z();
  t.e.tail<3>() = geometry::LogSO3(t.X_CwCwB.rotation());
  return t;
}

struct View {
  const char* name;
  Pose X_WCw;
};

std::vector<View> Views() {
  return {
      {"2 cm, 5 deg",
       LookAt(Eigen::Vector3d(0.035, -0.06, 0.255), Eigen::Vector3d(0.005, 0, 0), 0.15)},
      {"4 cm, 12 deg",
       LookAt(Eigen::Vector3d(-0.01, -0.08, 0.24), Eigen::Vector3d(-0.01, 0.01, 0), -0.05)},
      {"6 cm, 25 deg roll",
       LookAt(Eigen::Vector3d(0.06, -0.03, 0.27), Eigen::Vector3d(0.01, 0.0, 0.0), 0.45)},
  };
}

// Noise-free renders; errors come from keypoint localisation (0.3-0.4 px RMS at downscale 0.5)
// only, which the decomposition amplifies (a 16 x 12 cm object at 25 cm spans only ~0.6 in
// normalized coordinates, so rotation and translation are hard to tell apart). Measured worst
// over Views() and the approach below: |e − e_true| 5.6e-3, θu 0.33°, normal 3.4° (at
// |t/d| = 0.04, where the normal is least observable; ≤ 1.6° otherwise), metric δ 1.4 mm. The
// error is statistical (keypoint noise), so the tolerances are ~2x the worst case, as in
// stage two's noisy tests; the wrong decomposition is off by ≥ 2° in R and ~60° in n.
constexpr double kTaskFunctionTol = 0.012;
constexpr double kThetaUTolRad = 0.7 * M_PI / 180.0;
constexpr double kNormalTolRad = 7.0 * M_PI / 180.0;
constexpr double kDeltaTranslationTolM = 3e-3;
// theta_u_depth on exact depth: only the keypoints' lateral error (~0.2 mm at 0.25 m) remains.
// Measured worst: 0.028° on the wide object, 0.086° on the narrow one (H: 0.31° and 1.24°).
constexpr double kDepthThetaUTolRad = 0.2 * M_PI / 180.0;

TEST(HomographyEstimator, RecoversTaskFunctionOnRenderedPlane) {
  const Render& b = BottleneckRender();
  HomographyEstimator est(b.frame, b.mask);
  for (const View& view : Views()) {
    SCOPED_TRACE(view.name);
    est.Reset();  // Each view on its own: the first-frame rule (depth normal) decides.
    const Render live = RenderPlane(Scene(), view.X_WCw);
    const HomographyEstimate h = est.Estimate(live.frame);
    ASSERT_TRUE(h.ok()) << ToString(h.status) << ": " << h.message;
    const Truth t = TrueTaskFunction(view.X_WCw, h.m_star);
    std::printf(
        "[ stage3   ] %-18s |e| %.3f: |e - e_true| %.1e, theta err %.3f deg, n err %.2f deg, "
        "rho %.4f (true %.4f, H %.4f), delta err %.2f mm, %d/%d inliers, rms %.2f px, "
        "m* err %.3f px, %d solutions, %s, %.0f ms\n",
        view.name, t.e.norm(), (h.e - t.e).norm(), (h.theta_u - t.e.tail<3>()).norm() * 180 / M_PI,
        std::acos(std::clamp(h.decomposition.n_CwB.dot(t.n_CwB), -1.0, 1.0)) * 180 / M_PI, h.rho,
        t.rho, h.rho_homography, 1e3 * geometry::TranslationDistance(h.X_CwCwB, t.X_CwCwB),
        h.num_inliers, h.num_bidirectional, h.inlier_rms_px, h.reference_error_px,
        static_cast<int>(h.solutions.size()), ToString(h.selection), h.timing.total_ms);
    EXPECT_LT((h.e - t.e).norm(), kTaskFunctionTol);
    EXPECT_LT((h.theta_u - t.e.tail<3>()).norm(), kThetaUTolRad);
    // θu is the rotation of M(δ): the same sign as stage two's δ.
    EXPECT_LT((h.theta_u - geometry::LogSO3(t.X_CwCwB.rotation())).norm(), kThetaUTolRad);
    EXPECT_LT(std::acos(std::clamp(h.decomposition.n_CwB.dot(t.n_CwB), -1.0, 1.0)), kNormalTolRad);
    EXPECT_LT(geometry::TranslationDistance(h.X_CwCwB, t.X_CwCwB), kDeltaTranslationTolM);
    // Two survivors need the first-frame rule; one is taken as is.
    EXPECT_EQ(h.selection, h.solutions.size() == 2 ? DecompositionSelection::kDepthNormal
                                                   : DecompositionSelection::kSingle);
    EXPECT_TRUE(h.rho_from_depth);
    // Exact depth: both ρ estimates agree with the truth (depth is exact on planes; H's scale to
    // the keypoint noise).
    EXPECT_NEAR(h.rho_depth, t.rho, 1e-4);
    EXPECT_NEAR(h.rho_homography, t.rho, 5e-3);
    // m* really is the best inlier: its transfer error is no larger than the RMS.
    EXPECT_LE(h.reference_error_px, h.inlier_rms_px);
    EXPECT_GE(h.num_inliers, 50);
    EXPECT_LE(h.num_inliers, h.num_bidirectional);
    EXPECT_LE(h.num_bidirectional, h.num_unidirectional);
    EXPECT_LE(h.num_unidirectional, h.num_raw_matches);
    // m is where H sends m* (Eq. 5), and the pixels match the normalized coordinates.
    const Eigen::Vector3d hm = h.H_CwCwB * h.m_star;
    EXPECT_LT((hm / hm.z() - h.m).norm(), 1e-12);
    const camera::Intrinsics& K = WristIntrinsics();
    EXPECT_NEAR(h.m_px.x, K.fx * h.m.x() + K.cx, 1e-9);
    EXPECT_NEAR(h.m_star_px.y, K.fy * h.m_star.y() + K.cy, 1e-9);
  }
}

// theta_u_depth: the inliers lifted with both (exact) depth images give the rotation to the
// keypoints' lateral noise. On a narrow strip (4 cm; insert_pencil's sharpener is 26 mm, too
// few texture features on this plane) H's rotation about the strip's long axis trades off
// against translation, and the depth rotation is still accurate.
TEST(HomographyEstimator, RotationFromDepthOnAWideAndANarrowObject) {
  PlaneScene narrow;
  narrow.object_half_x_m = 0.08;
  narrow.object_half_y_m = 0.02;
  const Render b_narrow = RenderPlane(narrow, BottleneckCamera());
  for (const bool is_narrow : {false, true}) {
    const PlaneScene& scene = is_narrow ? narrow : Scene();
    const Render& b = is_narrow ? b_narrow : BottleneckRender();
    HomographyEstimator est(b.frame, b.mask);
    double worst_depth_rad = 0.0, worst_h_rad = 0.0;
    for (const View& view : Views()) {
      SCOPED_TRACE(::testing::Message() << (is_narrow ? "narrow " : "wide ") << view.name);
      est.Reset();
      const HomographyEstimate h = est.Estimate(RenderPlane(scene, view.X_WCw).frame);
      ASSERT_TRUE(h.ok()) << ToString(h.status) << ": " << h.message;
      const Eigen::Vector3d theta_u_true =
          geometry::LogSO3((view.X_WCw.inverse() * BottleneckCamera()).rotation());
      const double depth_err_rad = (h.theta_u_depth - theta_u_true).norm();
      const double h_err_rad = (h.theta_u - theta_u_true).norm();
      std::printf("[ stage3   ] %s %-18s theta err: H %.3f deg, depth %.3f deg (%d pairs, rms %.2f mm)\n",
                  is_narrow ? "narrow" : "wide  ", view.name, h_err_rad * 180 / M_PI,
                  depth_err_rad * 180 / M_PI, h.num_depth_pairs, 1e3 * h.depth_rms_m);
      ASSERT_TRUE(h.depth_rotation_ok);
      EXPECT_GE(h.num_depth_pairs, est.options().depth_rotation_min_pairs);
      EXPECT_LE(h.num_depth_pairs, h.num_inliers);
      worst_depth_rad = std::max(worst_depth_rad, depth_err_rad);
      worst_h_rad = std::max(worst_h_rad, h_err_rad);
    }
    EXPECT_LT(worst_depth_rad, kDepthThetaUTolRad);
    // What the servo option is for: on the narrow strip H's rotation is the worse by far.
    if (is_narrow) {
      EXPECT_GT(worst_h_rad, 3.0 * worst_depth_rad);
    }
  }
}

TEST(HomographyEstimator, TemporalConsistencyAlongAnApproach) {
  // A camera approaching the bottleneck in 6 frames; after the first, the previous frame decides
  // (kTemporal), and the normal stays the true one throughout.
  const Render& b = BottleneckRender();
  HomographyEstimator est(b.frame, b.mask);
  const Pose X_WCwB = BottleneckCamera();
  const Pose X_WCw0 =
      LookAt(Eigen::Vector3d(0.07, -0.02, 0.28), Eigen::Vector3d(0.02, 0.01, 0), 0.4);
  const int kFrames = 6;
  int num_two = 0;
  for (int k = 0; k < kFrames; ++k) {
    const double s = static_cast<double>(k) / kFrames;  // Ends 1/6 of the way short.
    SCOPED_TRACE(::testing::Message() << "frame " << k);
    const Pose X_WCw = geometry::Interpolate(X_WCw0, X_WCwB, s);
    const HomographyEstimate h = est.Estimate(RenderPlane(Scene(), X_WCw).frame);
    ASSERT_TRUE(h.ok()) << ToString(h.status) << ": " << h.message;
    const Truth t = TrueTaskFunction(X_WCw, h.m_star);
    for (const HomographyDecomposition& d : h.solutions) {
      std::printf(
          "[ stage3   ] frame %d: |t/d| %.4f n err %.2f deg R err %.3f deg%s\n", k,
          d.t_CwCwB_over_d.norm(),
          std::acos(std::clamp(d.n_CwB.dot(t.n_CwB), -1.0, 1.0)) * 180 / M_PI,
          geometry::LogSO3(Eigen::Matrix3d(d.R_CwCwB * t.X_CwCwB.rotation_matrix().transpose()))
                  .norm() *
              180 / M_PI,
          &d == &h.solutions[static_cast<std::size_t>(h.chosen)] ? " (chosen)" : "");
    }
    if (h.solutions.size() == 2) {
      EXPECT_EQ(h.selection,
                k == 0 ? DecompositionSelection::kDepthNormal : DecompositionSelection::kTemporal);
      ++num_two;
    }
    EXPECT_LT(std::acos(std::clamp(h.decomposition.n_CwB.dot(t.n_CwB), -1.0, 1.0)), kNormalTolRad);
    EXPECT_LT((h.e - t.e).norm(), kTaskFunctionTol);
    ASSERT_TRUE(est.previous().has_value());
    EXPECT_LT((est.previous()->R_CwCwB - h.decomposition.R_CwCwB).norm(), 1e-12);
  }
  EXPECT_GE(num_two, kFrames / 2);  // Mostly a real choice, not a single survivor.
  est.Reset();
  EXPECT_FALSE(est.previous().has_value());
}

TEST(HomographyEstimator, AtTheBottleneckTheErrorVanishes) {
  const Render& b = BottleneckRender();
  HomographyEstimator est(b.frame, b.mask);
  const HomographyEstimate h = est.Estimate(b.frame);
  ASSERT_TRUE(h.ok()) << ToString(h.status) << ": " << h.message;
  // The same image: keypoints coincide, so H = I up to rounding and e ≈ 0.
  EXPECT_LT((h.H_CwCwB - Eigen::Matrix3d::Identity()).norm(), 1e-6);
  EXPECT_LT(h.e.norm(), 1e-6);
  EXPECT_NEAR(h.rho, 1.0, 1e-6);
  EXPECT_TRUE(BidirectionalFilteringApplies(h.e, est.options()));
  // H = R: a single (pure rotation) solution.
  EXPECT_EQ(h.selection, DecompositionSelection::kSingle);
}

TEST(HomographyEstimator, BidirectionalFilteringKeepsOnlyMaskedMatches) {
  const Render& b = BottleneckRender();
  HomographyEstimator est(b.frame, b.mask);
  const View view = Views()[0];
  const Render live = RenderPlane(Scene(), view.X_WCw);
  const HomographyEstimate uni = est.Estimate(live.frame);
  ASSERT_TRUE(uni.ok()) << uni.message;
  EXPECT_FALSE(uni.bidirectional);
  EXPECT_EQ(uni.num_bidirectional, uni.num_unidirectional);

  // The paper's variant: the bottleneck mask (dilated) applied to the live image.
  est.Reset();
  const HomographyEstimate bi = est.Estimate(live.frame, cv::Mat(), true);
  ASSERT_TRUE(bi.ok()) << bi.message;
  EXPECT_TRUE(bi.bidirectional);
  cv::Mat dilated;
  const int k = 2 * est.options().bidirectional_mask_dilation_px + 1;
  cv::dilate(b.mask, dilated, cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(k, k)));
  for (const cv::Point2f& p : bi.inlier_pixels_live) {
    ASSERT_NE(dilated.at<std::uint8_t>(cvRound(p.y), cvRound(p.x)), 0) << p;
  }
  EXPECT_LT((bi.e - TrueTaskFunction(view.X_WCw, bi.m_star).e).norm(), kTaskFunctionTol);

  // A caller's live mask that covers only the left half of the object: matches on the right
  // half are dropped.
  cv::Mat half = live.mask.clone();
  const cv::Rect box = cv::boundingRect(live.mask);
  half(cv::Rect(box.x + box.width / 2, 0, kWidth - box.x - box.width / 2, kHeight)).setTo(0);
  est.Reset();
  const HomographyEstimate part = est.Estimate(live.frame, half, true);
  ASSERT_TRUE(part.ok()) << part.message;
  EXPECT_LT(part.num_bidirectional, part.num_unidirectional);
  for (const cv::Point2f& p : part.inlier_pixels_live) {
    ASSERT_NE(half.at<std::uint8_t>(cvRound(p.y), cvRound(p.x)), 0) << p;
  }
  // A live mask without bidirectional is ignored.
  est.Reset();
  const HomographyEstimate ignored = est.Estimate(live.frame, half, false);
  EXPECT_FALSE(ignored.bidirectional);
  EXPECT_EQ(ignored.num_bidirectional, ignored.num_unidirectional);
}

TEST(HomographyEstimator, BadInputGivesAStatusNotAPose) {
  const Render& b = BottleneckRender();
  HomographyEstimator est(b.frame, b.mask);
  const Render live = RenderPlane(Scene(), Views()[0].X_WCw);
  auto expect_failure = [&](const HomographyEstimate& h, HomographyStatus status) {
    EXPECT_EQ(h.status, status) << ToString(h.status) << ": " << h.message;
    EXPECT_FALSE(h.ok());
    EXPECT_FALSE(h.message.empty());
    EXPECT_TRUE(h.e.isZero(0.0));
  };
  {
    SCOPED_TRACE("different image size");
    camera::RgbdFrame small = camera::MakeFrame(
        camera::Intrinsics::FromFovY(kWidth / 2, kHeight / 2, 58.0 * M_PI / 180.0));
    cv::resize(live.frame.rgb, small.rgb, small.rgb.size());
    cv::resize(live.frame.depth_m, small.depth_m, small.depth_m.size(), 0, 0, cv::INTER_NEAREST);
    expect_failure(est.Estimate(small), HomographyStatus::kBadInput);
  }
  {
    SCOPED_TRACE("depth of the wrong type");
    camera::RgbdFrame f = camera::Clone(live.frame);
    f.depth_m.convertTo(f.depth_m, CV_16UC1, 1000.0);
    expect_failure(est.Estimate(f), HomographyStatus::kBadInput);
  }
  {
    SCOPED_TRACE("empty rgb");
    camera::RgbdFrame f = camera::Clone(live.frame);
    f.rgb = cv::Mat();
    expect_failure(est.Estimate(f), HomographyStatus::kBadInput);
  }
  {
    SCOPED_TRACE("all-zero live mask");
    expect_failure(est.Estimate(live.frame, cv::Mat::zeros(kHeight, kWidth, CV_8UC1), true),
                   HomographyStatus::kBadInput);
  }
  {
    SCOPED_TRACE("live mask of the wrong type");
    expect_failure(est.Estimate(live.frame, cv::Mat::ones(kHeight, kWidth, CV_32FC1), true),
                   HomographyStatus::kBadInput);
  }
  {
    SCOPED_TRACE("too few matches: a featureless image");
    camera::RgbdFrame f = camera::Clone(live.frame);
    f.rgb.setTo(cv::Scalar::all(128));
    expect_failure(est.Estimate(f), HomographyStatus::kTooFewMatches);
  }
  {
    SCOPED_TRACE("too few matches: the object is not in the view");
    camera::RgbdFrame f = camera::Clone(live.frame);
    f.rgb = MakeTexture(kWidth, 99)(cv::Rect(0, 0, kWidth, kHeight)).clone();
    const HomographyEstimate h = est.Estimate(f);
    EXPECT_FALSE(h.ok());
    EXPECT_TRUE(h.status == HomographyStatus::kTooFewMatches ||
                h.status == HomographyStatus::kHomographyFailed)
        << ToString(h.status);
    EXPECT_TRUE(h.e.isZero(0.0));
  }
  {
    SCOPED_TRACE("no bottleneck depth: no Z*");
    camera::RgbdFrame nodepth = camera::Clone(b.frame);
    nodepth.depth_m.setTo(0.0f);
    HomographyEstimator est2(nodepth, b.mask);
    expect_failure(est2.Estimate(live.frame), HomographyStatus::kNoReferencePoint);
  }
  // A failure leaves the temporal reference untouched.
  EXPECT_FALSE(est.previous().has_value());

  // Load-time input throws.
  EXPECT_THROW(HomographyEstimator(b.frame, cv::Mat::zeros(kHeight, kWidth, CV_8UC1)),
               std::invalid_argument);
  EXPECT_THROW(HomographyEstimator(b.frame, cv::Mat()), std::invalid_argument);
  HomographyEstimatorOptions bad;
  bad.min_inliers = 2;
  EXPECT_THROW(HomographyEstimator(b.frame, b.mask, bad), std::invalid_argument);
  bad = HomographyEstimatorOptions();
  bad.reprojection_threshold_px = -1.0;
  EXPECT_THROW(bad.Validate(), std::invalid_argument);
  EXPECT_NO_THROW(HomographyEstimatorOptions().Validate());
}

TEST(HomographyEstimator, IsDeterministic) {
  const Render& b = BottleneckRender();
  HomographyEstimator est(b.frame, b.mask);
  const Render live = RenderPlane(Scene(), Views()[1].X_WCw);
  const HomographyEstimate h1 = est.Estimate(live.frame);
  est.Reset();
  const HomographyEstimate h2 = est.Estimate(live.frame);
  ASSERT_TRUE(h1.ok() && h2.ok());
  EXPECT_EQ(h1.H_CwCwB, h2.H_CwCwB);
  EXPECT_EQ(h1.e, h2.e);
  EXPECT_EQ(h1.num_inliers, h2.num_inliers);
}

TEST(HomographyEstimator, BidirectionalThresholds) {
  HomographyEstimatorOptions o;
  geometry::Vector6d e = geometry::Vector6d::Zero();
  EXPECT_TRUE(BidirectionalFilteringApplies(e, o));
  e(0) = 1.01 * o.bidirectional_max_translation_error;
  EXPECT_FALSE(BidirectionalFilteringApplies(e, o));
  e(0) = 0.0;
  e(5) = 1.01 * o.bidirectional_max_rotation_rad;
  EXPECT_FALSE(BidirectionalFilteringApplies(e, o));
  e(5) = std::nan("");
  EXPECT_FALSE(BidirectionalFilteringApplies(e, o));
  // Eq. (4) layout.
  const geometry::Vector6d t =
      TwoHalfDTaskFunction(1.1, Eigen::Vector3d(0.2, -0.1, 1.0), Eigen::Vector3d(0.15, -0.12, 1.0),
                           Eigen::Vector3d(0.01, 0.02, 0.03));
  EXPECT_NEAR(t(0), 1.1 * 0.2 - 0.15, 1e-15);
  EXPECT_NEAR(t(1), 1.1 * -0.1 + 0.12, 1e-15);
  EXPECT_NEAR(t(2), 0.1, 1e-15);  // ρ − 1.
  EXPECT_EQ(t(5), 0.03);
}

}  // namespace
}  // namespace odil::perception
