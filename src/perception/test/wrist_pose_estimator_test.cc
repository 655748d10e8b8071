#include "odil/perception/wrist_pose_estimator.h"

#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <cmath>
#include <cstdio>
#include <limits>
#include <opencv2/core/utility.hpp>
#include <opencv2/imgproc.hpp>
#include <random>
#include <stdexcept>

#include "odil/camera/depth_noise.h"
#include "odil/camera/intrinsics.h"
#include "odil/geometry/so3.h"

namespace odil::perception {
namespace {

using geometry::Pose;

// ---------------------------------------------------------------------------------------------
// A synthetic tabletop made in the test (no simulator): a textured box (the object O) on a
// textured table, rendered by ray casting at every pixel, so the RGB image is the exact
// plane-induced warp of each face's texture and the depth is analytic. World frame W: table
// z = 0, box centred on the z axis. The table's texture can be displaced in the live view
// (the object moved on the table since the demonstration), which makes background matches
// wrong for the object's pose, as they are in the paper's setting.

constexpr int kWidth = 848;  // D405 at the paper's resolution.
constexpr int kHeight = 480;

const camera::Intrinsics& WristIntrinsics() {
  // D405 colour: ~58° vertical field of view (fx ~ 433 px).
  static const camera::Intrinsics K =
      camera::Intrinsics::FromFovY(kWidth, kHeight, 58.0 * M_PI / 180.0);
  return K;
}

// Random multi-scale texture: smooth noise at several scales plus blurred discs and squares,
// RGB, `texel_m` metres per texel. Blurred by ~1.5 texels so the renderer's bilinear sampling
// with 2x supersampling does not alias.
cv::Mat MakeTexture(cv::Size size, std::uint64_t seed) {
  cv::RNG rng(seed);
  cv::Mat acc(size, CV_32FC3, cv::Scalar::all(0));
  for (const int scale : {6, 12, 24, 48}) {
    cv::Mat small(size.height / scale + 2, size.width / scale + 2, CV_32FC3);
    rng.fill(small, cv::RNG::UNIFORM, 0.0, 1.0);
    cv::Mat up;
    cv::resize(small, up, size, 0, 0, cv::INTER_CUBIC);
    acc += up * (scale / 48.0);
  }
  cv::Mat img;
  cv::normalize(acc, img, 0, 255, cv::NORM_MINMAX, CV_8UC3);
  const int n_shapes = size.area() / 1500;
  for (int i = 0; i < n_shapes; ++i) {
    const cv::Point c(rng.uniform(0, size.width), rng.uniform(0, size.height));
    const int r = rng.uniform(4, 24);
    const cv::Scalar color(rng.uniform(0, 255), rng.uniform(0, 255), rng.uniform(0, 255));
    if (i % 2 == 0) {
      cv::circle(img, c, r, color, cv::FILLED, cv::LINE_AA);
    } else {
      cv::rectangle(img, cv::Rect(c.x - r, c.y - r, 2 * r, r + 3), color, cv::FILLED, cv::LINE_AA);
    }
  }
  cv::GaussianBlur(img, img, cv::Size(0, 0), 1.5);
  return img;
}

struct Scene {
  Eigen::Vector3d box_half = {0.08, 0.06, 0.03};  // 16 x 12 x 6 cm box, centre at z = 0.03.
  // Box atlas: 0.25 mm per texel; every face has its own region (origin in texels).
  double box_texel_m = 0.25e-3;
  cv::Mat box_texture = MakeTexture(cv::Size(1400, 850), 101);
  // Table texture: 1 mm per texel, centred on the origin.
  double table_texel_m = 1e-3;
  cv::Mat table_texture = MakeTexture(cv::Size(1400, 1400), 202);
  // Displacement of the table texture (rotation about z, translation), applied as p' = T p.
  double table_angle = 0.0;
  Eigen::Vector2d table_shift = Eigen::Vector2d::Zero();
};

// The scene's texture is shared (built once): textures take ~0.3 s to make.
const Scene& DefaultScene() {
  static const Scene scene;
  return scene;
}

struct Render {
  camera::RgbdFrame frame;
  cv::Mat object_mask;  // Pixels whose centre ray hits the box.
};

// Ray (origin o, direction d, both in W) against the scene. Returns depth scale t (point o + t d),
// 0 for a miss, and the texture map coordinates (atlas, x, y) of the hit.
struct Hit {
  double t = 0.0;
  bool box = false;
  double tex_x = 0.0, tex_y = 0.0;  // Texels in the relevant texture.
};

Hit CastRay(const Scene& s, const Eigen::Vector3d& o, const Eigen::Vector3d& d) {
  Hit hit;
  // Box: slab test.
  const Eigen::Vector3d lo(-s.box_half.x(), -s.box_half.y(), 0.0);
  const Eigen::Vector3d hi(s.box_half.x(), s.box_half.y(), 2.0 * s.box_half.z());
  double t_near = -1e18, t_far = 1e18;
  int face_axis = -1;
  bool face_max = false;
  bool miss = false;
  for (int k = 0; k < 3; ++k) {
    if (std::abs(d[k]) < 1e-12) {
      if (o[k] < lo[k] || o[k] > hi[k]) miss = true;
      continue;
    }
    double t1 = (lo[k] - o[k]) / d[k], t2 = (hi[k] - o[k]) / d[k];
    const bool enter_max = t2 < t1;  // Entering through the max face when moving towards -k.
    if (enter_max) std::swap(t1, t2);
    if (t1 > t_near) {
      t_near = t1;
      face_axis = k;
      face_max = enter_max;
    }
    t_far = std::min(t_far, t2);
  }
  if (!miss && t_near <= t_far && t_near > 0.0 && face_axis >= 0) {
    const Eigen::Vector3d p = o + t_near * d;
    // Face-local 2-D coordinates (m, from the face's min corner) and the face's atlas origin.
    double a = 0.0, b = 0.0;
    cv::Point2d origin;
    if (face_axis == 2) {  // Top (the bottom is on the table, never visible).
      a = p.x() - lo.x();
      b = p.y() - lo.y();
      origin = {0, 0};
    } else if (face_axis == 0) {
      a = p.y() - lo.y();
      b = p.z() - lo.z();
      origin = face_max ? cv::Point2d(700, 0) : cv::Point2d(700, 260);
    } else {
      a = p.x() - lo.x();
      b = p.z() - lo.z();
      origin = face_max ? cv::Point2d(0, 550) : cv::Point2d(700, 600);
    }
    hit.t = t_near;
    hit.box = true;
    hit.tex_x = origin.x + a / s.box_texel_m;
    hit.tex_y = origin.y + b / s.box_texel_m;
    return hit;
  }
  // Table plane z = 0.
  if (d.z() < -1e-12 && o.z() > 0.0) {
    hit.t = -o.z() / d.z();
    const Eigen::Vector3d p = o + hit.t * d;
    const double c = std::cos(s.table_angle), sn = std::sin(s.table_angle);
    const Eigen::Vector2d q(c * p.x() - sn * p.y() + s.table_shift.x(),
                            sn * p.x() + c * p.y() + s.table_shift.y());
    hit.tex_x = q.x() / s.table_texel_m + 0.5 * s.table_texture.cols;
    hit.tex_y = q.y() / s.table_texel_m + 0.5 * s.table_texture.rows;
  }
  return hit;
}

// Renders the camera at X_WC (optical frame). RGB is 2x supersampled then area-averaged;
// depth is analytic at pixel centres (0 where a ray misses everything).
Render RenderView(const Scene& s, const Pose& X_WC) {
  const camera::Intrinsics& K = WristIntrinsics();
  const Eigen::Matrix3d R = X_WC.rotation_matrix();
  const Eigen::Vector3d o = X_WC.translation();
  Render r;
  r.frame = camera::MakeFrame(K);
  r.object_mask = cv::Mat::zeros(K.height, K.width, CV_8UC1);
  for (int v = 0; v < K.height; ++v) {
    for (int u = 0; u < K.width; ++u) {
      const Eigen::Vector3d d = R * Eigen::Vector3d((u - K.cx) / K.fx, (v - K.cy) / K.fy, 1.0);
      const Hit h = CastRay(s, o, d);
      r.frame.depth_m.at<float>(v, u) = static_cast<float>(h.t);  // d has unit z in C.
      if (h.box) r.object_mask.at<std::uint8_t>(v, u) = 255;
    }
  }
  const camera::Intrinsics K2 = K.Scaled(2.0);
  cv::Mat box_x(K2.height, K2.width, CV_32FC1, cv::Scalar(-1)), box_y = box_x.clone();
  cv::Mat tab_x = box_x.clone(), tab_y = box_x.clone();
  cv::Mat is_box(K2.height, K2.width, CV_8UC1, cv::Scalar(0));
  for (int v = 0; v < K2.height; ++v) {
    for (int u = 0; u < K2.width; ++u) {
      const Eigen::Vector3d d = R * Eigen::Vector3d((u - K2.cx) / K2.fx, (v - K2.cy) / K2.fy, 1.0);
      const Hit h = CastRay(s, o, d);
      if (h.t <= 0.0) continue;
      if (h.box) {
        box_x.at<float>(v, u) = static_cast<float>(h.tex_x);
        box_y.at<float>(v, u) = static_cast<float>(h.tex_y);
        is_box.at<std::uint8_t>(v, u) = 255;
      } else {
        tab_x.at<float>(v, u) = static_cast<float>(h.tex_x);
        tab_y.at<float>(v, u) = static_cast<float>(h.tex_y);
      }
    }
  }
  cv::Mat box_rgb, tab_rgb;
  cv::remap(s.box_texture, box_rgb, box_x, box_y, cv::INTER_LINEAR, cv::BORDER_REFLECT);
  cv::remap(s.table_texture, tab_rgb, tab_x, tab_y, cv::INTER_LINEAR, cv::BORDER_REFLECT);
  tab_rgb.setTo(cv::Scalar::all(0), tab_x < 0);  // Sky: black.
  box_rgb.copyTo(tab_rgb, is_box);
  cv::resize(tab_rgb, r.frame.rgb, cv::Size(K.width, K.height), 0, 0, cv::INTER_AREA);
  return r;
}

// Camera optical frame at `eye` looking at `target` (x right, y down, z forward), rolled by
// `roll` about its optical axis. Image "up" is +y of W before the roll.
Pose LookAt(const Eigen::Vector3d& eye, const Eigen::Vector3d& target, double roll = 0.0) {
  const Eigen::Vector3d z = (target - eye).normalized();
  Eigen::Vector3d down = -Eigen::Vector3d::UnitY();
  Eigen::Vector3d y = (down - down.dot(z) * z).normalized();
  const Eigen::Vector3d x = y.cross(z);
  Eigen::Matrix3d R;
  R.col(0) = x;
  R.col(1) = y;
  R.col(2) = z;
  return Pose(Eigen::Quaterniond(R) * geometry::RotZ(roll), eye);
}

// The demonstration's bottleneck: 25 cm above the box top, slightly oblique.
Pose BottleneckCamera() {
  return LookAt(Eigen::Vector3d(0.03, -0.06, 0.31), Eigen::Vector3d(0.0, 0.0, 0.06), 0.1);
}

// Ground truth δ = X_CwCwB = X_WCw⁻¹ X_WCwB.
Pose TrueDelta(const Pose& X_WCwB, const Pose& X_WCw) { return X_WCw.inverse() * X_WCwB; }

struct Fixture {
  Render bottleneck;
  explicit Fixture(const Scene& s = DefaultScene())
      : bottleneck(RenderView(s, BottleneckCamera())) {}
};

const Fixture& SharedFixture() {
  static const Fixture f;
  return f;
}

// Live viewpoints, in the order of the paper's "close region" (3-6 cm, 15-45°) and beyond.
struct Viewpoint {
  const char* name;
  Eigen::Vector3d eye;
  Eigen::Vector3d target;
  double roll;
};

std::vector<Viewpoint> Viewpoints() {
  return {
      {"at the bottleneck", Eigen::Vector3d(0.03, -0.06, 0.31), Eigen::Vector3d(0, 0, 0.06), 0.1},
      {"3 cm, 10 deg", Eigen::Vector3d(0.05, -0.08, 0.32), Eigen::Vector3d(0.01, 0.0, 0.06), 0.25},
      {"6 cm, 20 deg", Eigen::Vector3d(-0.02, -0.10, 0.29), Eigen::Vector3d(-0.01, 0.01, 0.05),
       -0.25},
      {"roll 45 deg", Eigen::Vector3d(0.03, -0.06, 0.31), Eigen::Vector3d(0, 0, 0.06),
       0.1 + M_PI / 4},
      {"10 cm, 30 deg oblique", Eigen::Vector3d(0.10, -0.14, 0.28), Eigen::Vector3d(0.0, 0.0, 0.04),
       0.4},
  };
}

// Noise-free renders of Viewpoints(), made once (each takes ~0.2 s).
const std::vector<Render>& LiveRenders() {
  static const std::vector<Render> renders = [] {
    std::vector<Render> r;
    for (const Viewpoint& vp : Viewpoints()) {
      r.push_back(RenderView(DefaultScene(), LookAt(vp.eye, vp.target, vp.roll)));
    }
    return r;
  }();
  return renders;
}

// Errors of an estimate against the truth.
double TransErr(const Pose& est, const Pose& truth) {
  return geometry::TranslationDistance(est, truth);
}
double RotErrDeg(const Pose& est, const Pose& truth) {
  return geometry::RotationDistance(est, truth) * 180.0 / M_PI;
}

// Noise-free depth: errors come from keypoint localisation only. Measured with RANSAC over every
// noise-free case below: at most 0.032 mm and 0.014°. Tolerances ~10x (the brief's target was
// < 2 mm, < 0.3°).
constexpr double kNoiseFreeTransTol = 0.3e-3;
constexpr double kNoiseFreeRotTolDeg = 0.15;

TEST(WristPoseEstimator, RecoversRelativePoseNoiseFree) {
  const Fixture& f = SharedFixture();
  const std::vector<Viewpoint> vps = Viewpoints();
  for (const double downscale : {1.0, 0.5}) {
    WristPoseEstimatorOptions o;
    o.features.downscale = downscale;
    WristPoseEstimator est(f.bottleneck.frame, f.bottleneck.object_mask, o);
    EXPECT_GT(est.num_usable_bottleneck_features(), 100);
    for (std::size_t k = 0; k < vps.size(); ++k) {
      const Viewpoint& vp = vps[k];
      SCOPED_TRACE(::testing::Message() << vp.name << ", downscale " << downscale);
      const Pose X_WCw = LookAt(vp.eye, vp.target, vp.roll);
      const WristEstimate e = est.Estimate(LiveRenders()[k].frame);
      ASSERT_TRUE(e.ok()) << ToString(e.status) << ": " << e.message;
      const Pose truth = TrueDelta(BottleneckCamera(), X_WCw);
      std::printf(
          "[ stage2   ] ds %.1f %-22s |t| %.3f m rot %4.1f deg: err %.3f mm %.3f deg, raw %d "
          "uni %d depth %d inl %d rmse %.2f mm\n",
          downscale, vp.name, truth.translation().norm(),
          geometry::RotationDistance(truth, Pose()) * 180 / M_PI, 1e3 * TransErr(e.X_CwCwB, truth),
          RotErrDeg(e.X_CwCwB, truth), e.num_raw_matches, e.num_unidirectional, e.num_valid_depth,
          e.num_inliers, 1e3 * e.inlier_rmse_m);
      EXPECT_LT(TransErr(e.X_CwCwB, truth), kNoiseFreeTransTol);
      EXPECT_LT(RotErrDeg(e.X_CwCwB, truth), kNoiseFreeRotTolDeg);
      EXPECT_GE(e.num_inliers, 50);
      // Diagnostics are a funnel.
      EXPECT_LE(e.num_unidirectional, e.num_raw_matches);
      EXPECT_LE(e.num_bidirectional, e.num_unidirectional);
      EXPECT_LE(e.num_valid_depth, e.num_bidirectional);
      EXPECT_LE(e.num_inliers, e.num_valid_depth);
      EXPECT_EQ(e.inlier_pixels_live.size(), static_cast<std::size_t>(e.num_inliers));
      // The covariance is symmetric positive definite.
      const Eigen::SelfAdjointEigenSolver<geometry::Matrix6d> eig(e.covariance);
      EXPECT_GT(eig.eigenvalues().minCoeff(), 0.0);
      EXPECT_LT((e.covariance - e.covariance.transpose()).norm(), 1e-15);
    }
  }
}

// D405 depth + RGB noise (camera::DepthNoiseModel::D405): σ_Z ~ 1 mm at 0.3 m, correlated, with
// edge dropout and holes. Measured over 5 seeds x the first 3 viewpoints: at most 2.1 mm and
// 0.46° (mean 0.9 mm, 0.19°). The tolerances are ~2x the worst case: the error is statistical
// (it scales with σ_Z / sqrt(inliers)), so a 10x margin would hide a real regression.
constexpr double kNoisyTransTol = 4e-3;
constexpr double kNoisyRotTolDeg = 1.0;

TEST(WristPoseEstimator, DegradesGracefullyWithSensorNoise) {
  const Fixture& f = SharedFixture();
  const std::vector<Viewpoint> vps = Viewpoints();
  for (std::uint64_t seed = 1; seed <= 5; ++seed) {
    std::mt19937_64 rng(seed);
    camera::RgbdFrame bottleneck = camera::Clone(f.bottleneck.frame);
    camera::ApplyDepthNoise(bottleneck.depth_m, bottleneck.intrinsics,
                            camera::DepthNoiseModel::D405(), rng);
    camera::ApplyRgbNoise(bottleneck.rgb, camera::RgbNoiseModel::D405(), rng);
    WristPoseEstimator est(bottleneck, f.bottleneck.object_mask);
    for (std::size_t k = 0; k < 3; ++k) {
      SCOPED_TRACE(::testing::Message() << "seed " << seed << " " << vps[k].name);
      const Pose X_WCw = LookAt(vps[k].eye, vps[k].target, vps[k].roll);
      Render live = RenderView(DefaultScene(), X_WCw);
      camera::ApplyDepthNoise(live.frame.depth_m, live.frame.intrinsics,
                              camera::DepthNoiseModel::D405(), rng);
      camera::ApplyRgbNoise(live.frame.rgb, camera::RgbNoiseModel::D405(), rng);
      const WristEstimate e = est.Estimate(live.frame);
      ASSERT_TRUE(e.ok()) << ToString(e.status) << ": " << e.message;
      const Pose truth = TrueDelta(BottleneckCamera(), X_WCw);
      const geometry::Vector6d err = geometry::PoseError(e.X_CwCwB, truth);
      // Normalised estimation error squared: how well the covariance describes the error.
      const double nees = err.dot(e.covariance.ldlt().solve(err));
      std::printf(
          "[ stage2   ] noisy seed %d %-18s err %.3f mm %.3f deg inl %d rmse %.2f mm "
          "sigma_t %.2f mm NEES %.1f\n",
          static_cast<int>(seed), vps[k].name, 1e3 * TransErr(e.X_CwCwB, truth),
          RotErrDeg(e.X_CwCwB, truth), e.num_inliers, 1e3 * e.inlier_rmse_m,
          1e3 * std::sqrt(e.covariance.topLeftCorner<3, 3>().trace()), nees);
      EXPECT_LT(TransErr(e.X_CwCwB, truth), kNoisyTransTol);
      EXPECT_LT(RotErrDeg(e.X_CwCwB, truth), kNoisyRotTolDeg);
    }
  }
}

TEST(WristPoseEstimator, UnidirectionalFilteringDropsBackgroundMatches) {
  // The object moved on the table: the table's texture is displaced in the live view, so table
  // matches are consistent with each other but wrong for the object.
  const Fixture& f = SharedFixture();
  Scene moved = DefaultScene();
  moved.table_angle = 0.3;
  moved.table_shift = Eigen::Vector2d(0.04, -0.03);
  const Viewpoint vp = Viewpoints()[1];
  const Pose X_WCw = LookAt(vp.eye, vp.target, vp.roll);
  const Render live = RenderView(moved, X_WCw);
  const Pose truth = TrueDelta(BottleneckCamera(), X_WCw);

  WristPoseEstimator est(f.bottleneck.frame, f.bottleneck.object_mask);
  const WristEstimate e = est.Estimate(live.frame);
  ASSERT_TRUE(e.ok()) << e.message;
  EXPECT_LT(e.num_unidirectional, e.num_raw_matches);  // Some matches were on the table ...
  for (const auto& px : e.inlier_pixels_bottleneck) {  // ... and none of those survive.
    ASSERT_NE(f.bottleneck.object_mask.at<std::uint8_t>(static_cast<int>(std::lround(px.y)),
                                                        static_cast<int>(std::lround(px.x))),
              0);
  }
  EXPECT_LT(TransErr(e.X_CwCwB, truth), kNoiseFreeTransTol);
  EXPECT_LT(RotErrDeg(e.X_CwCwB, truth), kNoiseFreeRotTolDeg);

  // Control: the filter matters. With a mask covering the whole image and no RANSAC, the table
  // matches pull the fit off by centimetres.
  WristPoseEstimatorOptions o;
  o.use_ransac = false;
  WristPoseEstimator unfiltered(
      f.bottleneck.frame, cv::Mat(f.bottleneck.object_mask.size(), CV_8UC1, cv::Scalar(255)), o);
  const WristEstimate bad = unfiltered.Estimate(live.frame);
  ASSERT_TRUE(bad.ok()) << bad.message;
  EXPECT_GT(TransErr(bad.X_CwCwB, truth), 0.01);
  WristPoseEstimator filtered(f.bottleneck.frame, f.bottleneck.object_mask, o);
  const WristEstimate good = filtered.Estimate(live.frame);
  ASSERT_TRUE(good.ok()) << good.message;
  std::printf("[ stage2   ] moved table, no RANSAC: unfiltered err %.2f mm, filtered %.2f mm\n",
              1e3 * TransErr(bad.X_CwCwB, truth), 1e3 * TransErr(good.X_CwCwB, truth));
  // Without RANSAC the few object-mask matches whose live keypoint landed on the moved table
  // still bias the fit (measured 0.76 mm); 3 mm is ~4x that and far below the unfiltered error.
  constexpr double kNoRansacTransTol = 3e-3;
  EXPECT_LT(TransErr(good.X_CwCwB, truth), kNoRansacTransTol);
}

TEST(WristPoseEstimator, BidirectionalFilteringUsesTheLiveMask) {
  const Fixture& f = SharedFixture();
  const Viewpoint vp = Viewpoints()[1];
  const Pose X_WCw = LookAt(vp.eye, vp.target, vp.roll);
  const Render live = RenderView(DefaultScene(), X_WCw);
  WristPoseEstimator est(f.bottleneck.frame, f.bottleneck.object_mask);
  const WristEstimate full = est.Estimate(live.frame, live.object_mask);
  ASSERT_TRUE(full.ok()) << full.message;
  // Keep only the left half of the object in the live mask: matches on the right half go.
  cv::Mat half = live.object_mask.clone();
  const cv::Rect box = cv::boundingRect(half);
  half(cv::Rect(box.x + box.width / 2, 0, kWidth - box.x - box.width / 2, kHeight)).setTo(0);
  const WristEstimate e = est.Estimate(live.frame, half);
  ASSERT_TRUE(e.ok()) << e.message;
  EXPECT_LT(e.num_bidirectional, e.num_unidirectional);
  EXPECT_LT(e.num_inliers, full.num_inliers);
  for (const auto& px : e.inlier_pixels_live) {
    ASSERT_NE(half.at<std::uint8_t>(static_cast<int>(std::lround(px.y)),
                                    static_cast<int>(std::lround(px.x))),
              0);
  }
  const Pose truth = TrueDelta(BottleneckCamera(), X_WCw);
  EXPECT_LT(TransErr(e.X_CwCwB, truth), kNoiseFreeTransTol);
}

TEST(WristPoseEstimator, PaperTableIProtocolWithoutRansacOrWeights) {
  // Table I estimates "without RANSAC or weights": one Kabsch over all lifted matches, so a
  // single wrong match biases it. At downscale 1.0 this view happens to have none (measured
  // 0.008 mm); at the default 0.5 one bottleneck box keypoint matches the table 26 cm away and
  // the fit is off by 5.7 mm / 1.7°, which RANSAC removes (RecoversRelativePoseNoiseFree).
  const Fixture& f = SharedFixture();
  WristPoseEstimatorOptions o;
  o.use_ransac = false;
  o.use_weights = false;
  o.features.downscale = 1.0;
  WristPoseEstimator est(f.bottleneck.frame, f.bottleneck.object_mask, o);
  const Viewpoint vp = Viewpoints()[1];
  const Pose X_WCw = LookAt(vp.eye, vp.target, vp.roll);
  const WristEstimate e = est.Estimate(RenderView(DefaultScene(), X_WCw).frame);
  ASSERT_TRUE(e.ok()) << e.message;
  EXPECT_EQ(e.num_inliers, e.num_valid_depth);
  EXPECT_EQ(e.ransac_iterations, 0);
  const Pose truth = TrueDelta(BottleneckCamera(), X_WCw);
  EXPECT_LT(TransErr(e.X_CwCwB, truth), kNoiseFreeTransTol);
  EXPECT_LT(RotErrDeg(e.X_CwCwB, truth), kNoiseFreeRotTolDeg);
}

TEST(WristPoseEstimator, LiveRoiFromThePreviousEstimate) {
  const Fixture& f = SharedFixture();
  WristPoseEstimator est(f.bottleneck.frame, f.bottleneck.object_mask);
  const std::vector<Viewpoint> vps = Viewpoints();
  const Pose X1 = LookAt(vps[1].eye, vps[1].target, vps[1].roll);
  const WristEstimate first = est.Estimate(RenderView(DefaultScene(), X1).frame);
  ASSERT_TRUE(first.ok()) << first.message;
  ASSERT_FALSE(first.live_object_roi.empty());
  // A nearby next frame, searched only in the previous ROI.
  const Pose X2 = X1 * Pose(geometry::RotY(0.03), Eigen::Vector3d(0.005, 0.0, 0.0));
  const Render live2 = RenderView(DefaultScene(), X2);
  const WristEstimate second = est.Estimate(live2.frame, cv::Mat(), first.live_object_roi);
  ASSERT_TRUE(second.ok()) << second.message;
  EXPECT_FALSE(second.retried_full_frame);
  EXPECT_LT(TransErr(second.X_CwCwB, TrueDelta(BottleneckCamera(), X2)), kNoiseFreeTransTol);
  // A ROI that misses the object: the estimator falls back to the full frame.
  const WristEstimate miss = est.Estimate(live2.frame, cv::Mat(), cv::Rect(0, 0, 60, 60));
  ASSERT_TRUE(miss.ok()) << miss.message;
  EXPECT_TRUE(miss.retried_full_frame);
  WristPoseEstimatorOptions no_retry;
  no_retry.retry_full_frame_on_failure = false;
  WristPoseEstimator strict(f.bottleneck.frame, f.bottleneck.object_mask, no_retry);
  EXPECT_EQ(strict.Estimate(live2.frame, cv::Mat(), cv::Rect(0, 0, 60, 60)).status,
            WristEstimateStatus::kTooFewMatches);
}

TEST(WristPoseEstimator, FullFrameSearchHasItsOwnFeatureBudget) {
  // Without a ROI or live mask the detector's strongest responses anywhere in the frame are
  // kept: with a small budget the textured table takes much of it. full_frame_max_features
  // gives the whole-frame search a larger budget; inside a ROI the usual cap holds.
  const Fixture& f = SharedFixture();
  const Viewpoint vp = Viewpoints()[1];
  const Pose X_WCw = LookAt(vp.eye, vp.target, vp.roll);
  const Render live = RenderView(DefaultScene(), X_WCw);
  WristPoseEstimatorOptions tight;
  tight.features.max_features = 60;
  tight.full_frame_max_features = 0;  // Off: the 60 strongest in the whole frame.
  WristPoseEstimatorOptions wide = tight;
  wide.full_frame_max_features = 600;
  WristPoseEstimator capped(f.bottleneck.frame, f.bottleneck.object_mask, tight);
  WristPoseEstimator budgeted(f.bottleneck.frame, f.bottleneck.object_mask, wide);
  const WristEstimate a = capped.Estimate(live.frame);
  const WristEstimate b = budgeted.Estimate(live.frame);
  EXPECT_LE(a.num_live_features, 60);
  EXPECT_GT(b.num_live_features, 60);
  EXPECT_LE(b.num_live_features, 600);
  ASSERT_TRUE(b.ok()) << b.message;
  EXPECT_GT(b.num_inliers, a.num_inliers);
  std::printf("[ stage2   ] whole frame, budget 60: %d features, %d inliers; 600: %d, %d\n",
              a.num_live_features, a.num_inliers, b.num_live_features, b.num_inliers);
  // In the previous estimate's ROI the usual cap applies.
  const WristEstimate in_roi = budgeted.Estimate(live.frame, cv::Mat(), b.live_object_roi);
  ASSERT_FALSE(in_roi.retried_full_frame) << in_roi.message;
  EXPECT_LE(in_roi.num_live_features, 60);
  WristPoseEstimatorOptions bad;
  bad.full_frame_max_features = -1;
  EXPECT_THROW(bad.Validate(), std::invalid_argument);
}

TEST(WristPoseEstimator, BadInputGivesStatusesNotCrashes) {
  const Fixture& f = SharedFixture();
  WristPoseEstimator est(f.bottleneck.frame, f.bottleneck.object_mask);
  const camera::RgbdFrame& good = f.bottleneck.frame;
  auto status = [&](const camera::RgbdFrame& live, const cv::Mat& mask = cv::Mat()) {
    const WristEstimate e = est.Estimate(live, mask);
    EXPECT_FALSE(e.message.empty());
    EXPECT_TRUE(e.X_CwCwB.isApprox(Pose(), 0.0, 0.0));  // No made-up pose.
    return e.status;
  };
  // Different image size.
  camera::RgbdFrame small = camera::MakeFrame(WristIntrinsics().Scaled(0.5));
  EXPECT_EQ(status(small), WristEstimateStatus::kInvalidInput);
  // Depth of the wrong type (16-bit millimetres, as a RealSense delivers it raw).
  camera::RgbdFrame u16 = camera::Clone(good);
  good.depth_m.convertTo(u16.depth_m, CV_16UC1, 1000.0);
  EXPECT_EQ(status(u16), WristEstimateStatus::kInvalidInput);
  // BGR-or-grey confusion: a single-channel colour image.
  camera::RgbdFrame grey = camera::Clone(good);
  cv::cvtColor(good.rgb, grey.rgb, cv::COLOR_RGB2GRAY);
  EXPECT_EQ(status(grey), WristEstimateStatus::kInvalidInput);
  // Empty frame.
  EXPECT_EQ(status(camera::RgbdFrame{}), WristEstimateStatus::kInvalidInput);
  // Live masks: all zero, wrong size, wrong type.
  EXPECT_EQ(status(good, cv::Mat::zeros(good.rgb.size(), CV_8UC1)),
            WristEstimateStatus::kInvalidInput);
  EXPECT_EQ(status(good, cv::Mat::ones(10, 10, CV_8UC1)), WristEstimateStatus::kInvalidInput);
  EXPECT_EQ(status(good, cv::Mat::ones(good.rgb.size(), CV_32FC1)),
            WristEstimateStatus::kInvalidInput);
  // An unrelated, featureless view: too few matches.
  camera::RgbdFrame blank = camera::Clone(good);
  blank.rgb.setTo(cv::Scalar::all(90));
  EXPECT_EQ(status(blank), WristEstimateStatus::kTooFewMatches);
  // The right image with no valid depth (e.g. too close to the object for the sensor).
  camera::RgbdFrame no_depth = camera::Clone(good);
  no_depth.depth_m.setTo(0.0f);
  EXPECT_EQ(status(no_depth), WristEstimateStatus::kTooFewValidDepth);
  {
    WristPoseEstimator e(f.bottleneck.frame, f.bottleneck.object_mask);
    const std::string message = e.Estimate(no_depth).message;
    EXPECT_NE(message.find("the live wrist depth image has no valid pixel"), std::string::npos)
        << message;
    // With some depth, the message stays about the matches.
    EXPECT_EQ(e.Estimate(good).message.find("no valid pixel"), std::string::npos);
  }
  camera::RgbdFrame nan_depth = camera::Clone(good);
  nan_depth.depth_m.setTo(std::numeric_limits<float>::quiet_NaN());
  EXPECT_EQ(status(nan_depth), WristEstimateStatus::kTooFewValidDepth);
  // RANSAC that cannot reach its consensus size.
  WristPoseEstimatorOptions o;
  o.ransac.min_inliers = 100000;
  WristPoseEstimator greedy(f.bottleneck.frame, f.bottleneck.object_mask, o);
  EXPECT_EQ(greedy.Estimate(good).status, WristEstimateStatus::kRansacFailed);
}

TEST(WristPoseEstimator, ConstructorRejectsBadBottleneck) {
  const Fixture& f = SharedFixture();
  const camera::RgbdFrame& b = f.bottleneck.frame;
  EXPECT_THROW(WristPoseEstimator(b, cv::Mat::zeros(b.rgb.size(), CV_8UC1)), std::invalid_argument);
  EXPECT_THROW(WristPoseEstimator(b, cv::Mat()), std::invalid_argument);
  EXPECT_THROW(WristPoseEstimator(camera::RgbdFrame{}, f.bottleneck.object_mask),
               std::invalid_argument);
  WristPoseEstimatorOptions o;
  o.max_depth_m = 0.01;
  try {
    WristPoseEstimator e(b, f.bottleneck.object_mask, o);
    FAIL() << "expected a throw";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("WristPoseEstimatorOptions.max_depth_m"),
              std::string::npos);
  }
  o = WristPoseEstimatorOptions{};
  o.features.type = "nope";
  EXPECT_THROW(WristPoseEstimator(b, f.bottleneck.object_mask, o), std::invalid_argument);
}

TEST(LiftKeypoint, RejectsEdgesAndInterpolatesPlanesExactly) {
  // A tilted plane z = 0.3 + 0.1 x in the camera frame (x in metres), with a step on the right.
  const camera::Intrinsics K = WristIntrinsics();
  camera::RgbdFrame f = camera::MakeFrame(K);
  const double a = 0.1, z0 = 0.3;
  for (int v = 0; v < K.height; ++v) {
    for (int u = 0; u < K.width; ++u) {
      // On the plane n·p = z0 with p = z (x_n, y_n, 1): z = z0 / (1 - a x_n).
      const double xn = (u - K.cx) / K.fx;
      f.depth_m.at<float>(v, u) = static_cast<float>(u < 600 ? z0 / (1.0 - a * xn) : 0.5);
    }
  }
  WristPoseEstimatorOptions o;
  Eigen::Vector3d p;
  ASSERT_TRUE(LiftKeypoint(f, 300.37, 200.81, o, &p));
  // The lifted point lies on the plane (float depth storage: ~1e-8 m relative).
  constexpr double kPlaneTol = 1e-6;
  EXPECT_NEAR(p.z(), z0 + a * p.x(), kPlaneTol);
  EXPECT_NEAR(p.x() / p.z(), (300.37 - K.cx) / K.fx, 1e-12);
  EXPECT_FALSE(LiftKeypoint(f, 599.6, 200.0, o, &p));  // Step edge within 3x3.
  EXPECT_FALSE(LiftKeypoint(f, 0.2, 200.0, o, &p));    // Image border.
  f.depth_m.at<float>(100, 101) = 0.0f;
  EXPECT_FALSE(LiftKeypoint(f, 100.0, 100.0, o, &p));  // Invalid neighbour.
  o.max_depth_m = 0.2;
  EXPECT_FALSE(LiftKeypoint(f, 300.0, 300.0, o, &p));  // Out of range.
}

TEST(BottleneckFromWristEstimate, IsEquationThree) {
  // If the camera's bottleneck pose in R is X_RCwB, δ = X_CwR X_RCwB with X_RCw = X_RE X_ECw,
  // and the EE must go to X_RCwB X_ECw⁻¹.
  const Pose X_RE(geometry::ExpSO3(Eigen::Vector3d(0.1, 0.2, -0.3)),
                  Eigen::Vector3d(0.4, 0.1, 0.3));
  const Pose X_ECw(geometry::ExpSO3(Eigen::Vector3d(0.0, 0.1, 1.5)),
                   Eigen::Vector3d(0.05, 0.0, 0.02));
  const Pose X_RCwB(geometry::ExpSO3(Eigen::Vector3d(-0.2, 0.3, 0.1)),
                    Eigen::Vector3d(0.5, -0.1, 0.35));
  const Pose delta = (X_RE * X_ECw).inverse() * X_RCwB;
  const Pose X_RBt = BottleneckFromWristEstimate(X_RE, X_ECw, delta);
  EXPECT_TRUE(X_RBt.isApprox(X_RCwB * X_ECw.inverse(), 1e-12, 1e-12));
  // At the bottleneck (δ = identity) the EE stays where it is.
  EXPECT_TRUE(BottleneckFromWristEstimate(X_RE, X_ECw, Pose()).isApprox(X_RE, 1e-12, 1e-12));
}

TEST(BottleneckCovarianceFromWristEstimate, MatchesFiniteDifferencesOfEquationThree) {
  // Perturb δ along each tangent direction (left, in Cw) to get the finite-difference Jacobian
  // J_fd of Eq. (3)'s X_RBt error (PoseError, in R); the map must return J_fd Σ J_fdᵀ for any Σ.
  const Pose X_RE(geometry::ExpSO3(Eigen::Vector3d(0.3, -0.2, 0.5)),
                  Eigen::Vector3d(0.4, 0.1, 0.3));
  const Pose X_ECw(geometry::ExpSO3(Eigen::Vector3d(0.1, 0.1, 1.5)),
                   Eigen::Vector3d(0.05, -0.03, 0.02));
  const Pose delta(geometry::ExpSO3(Eigen::Vector3d(-0.2, 0.3, 0.1)),
                   Eigen::Vector3d(0.03, -0.05, 0.04));
  const Pose X0 = BottleneckFromWristEstimate(X_RE, X_ECw, delta);
  constexpr double kStep = 1e-6;
  geometry::Matrix6d J_fd;
  for (int i = 0; i < 6; ++i) {
    geometry::Vector6d xi = geometry::Vector6d::Zero();
    xi(i) = kStep;
    const Pose perturbed(geometry::ExpSO3(xi.tail<3>()) * delta.rotation(),
                         delta.translation() + xi.head<3>());
    J_fd.col(i) =
        geometry::PoseError(BottleneckFromWristEstimate(X_RE, X_ECw, perturbed), X0) / kStep;
  }
  std::mt19937_64 rng(8);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  geometry::Matrix6d L;
  for (int i = 0; i < 36; ++i) L(i) = u(rng);
  const geometry::Matrix6d sigma = L * L.transpose();
  const geometry::Matrix6d cov = BottleneckCovarianceFromWristEstimate(X_RE, X_ECw, delta, sigma);
  // Forward differences: O(kStep) = 1e-6 relative error on entries of order 1-10.
  constexpr double kFdTol = 1e-4;
  EXPECT_LT((cov - J_fd * sigma * J_fd.transpose()).cwiseAbs().maxCoeff(), kFdTol);
}

TEST(WristPoseEstimator, PrintsTimingAt848x480) {
  // No timed assertions: prints the per-part cost for docs/stage2.md, on D405-noisy frames. One
  // OpenCV thread, so CPU time is the cost on one idle core (wall time also counts waiting for a
  // shared core). Run alone for stable numbers:
  //   perception_test --gtest_filter='*PrintsTiming*'
  const int threads = cv::getNumThreads();
  cv::setNumThreads(1);
  const Fixture& f = SharedFixture();
  const std::vector<Viewpoint> vps = Viewpoints();
  std::mt19937_64 rng(7);
  auto noisy = [&rng](const camera::RgbdFrame& frame) {
    camera::RgbdFrame n = camera::Clone(frame);
    camera::ApplyDepthNoise(n.depth_m, n.intrinsics, camera::DepthNoiseModel::D405(), rng);
    camera::ApplyRgbNoise(n.rgb, camera::RgbNoiseModel::D405(), rng);
    return n;
  };
  const camera::RgbdFrame bottleneck = noisy(f.bottleneck.frame);
  std::vector<camera::RgbdFrame> frames;
  std::vector<Pose> truths;
  for (std::size_t k = 1; k <= 2; ++k) {
    frames.push_back(noisy(LiveRenders()[k].frame));
    truths.push_back(TrueDelta(BottleneckCamera(), LookAt(vps[k].eye, vps[k].target, vps[k].roll)));
  }
  struct Variant {
    const char* name;
    const char* type;
    double downscale;
    bool roi;
    int max_features;
  };
  constexpr int kRuns = 10;
  std::printf("[ stage2   ] %-27s %6s | %6s %6s %5s %6s %6s | %6s | %4s %4s %6s %5s\n",
              "848x480, 1 thread, cpu ms", "bneck", "feat", "match", "lift", "ransac", "total",
              "wall", "feat", "inl", "err mm", "deg");
  for (const Variant& v : {Variant{"sift 0.5, full (default)", "sift", 0.5, false, 500},
                           Variant{"sift 0.5, ROI (default)", "sift", 0.5, true, 500},
                           Variant{"sift 0.5, ROI, 300 features", "sift", 0.5, true, 300},
                           Variant{"sift 1.0, full frame", "sift", 1.0, false, 500},
                           Variant{"sift 1.0, ROI", "sift", 1.0, true, 500},
                           Variant{"sift 1.0, ROI, 1000 features", "sift", 1.0, true, 1000},
                           Variant{"orb 1.0, ROI", "orb", 1.0, true, 500},
                           Variant{"akaze 1.0, ROI", "akaze", 1.0, true, 500}}) {
    WristPoseEstimatorOptions o;
    o.features.type = v.type;
    o.features.downscale = v.downscale;
    o.features.max_features = v.max_features;
    WristPoseEstimator est(bottleneck, f.bottleneck.object_mask, o);
    WristEstimateTiming sum;
    double err_t = 0.0, err_r = 0.0;
    int inliers = 0, features = 0, ok = 0;
    cv::Rect roi;
    for (int i = 0; i < kRuns + 1; ++i) {
      const std::size_t k = static_cast<std::size_t>(i % 2);
      const WristEstimate e = est.Estimate(frames[k], cv::Mat(), v.roi ? roi : cv::Rect());
      if (e.ok()) roi = e.live_object_roi;
      if (i == 0) continue;  // Warm-up (and the ROI variants' first, full-frame call).
      if (!e.ok()) continue;
      ++ok;
      inliers += e.num_inliers;
      features += e.num_live_features;
      err_t += TransErr(e.X_CwCwB, truths[k]);
      err_r += RotErrDeg(e.X_CwCwB, truths[k]);
      const WristEstimateTiming& t = e.timing;
      sum.features_cpu_ms += t.features_cpu_ms;
      sum.matching_cpu_ms += t.matching_cpu_ms;
      sum.lifting_cpu_ms += t.lifting_cpu_ms;
      sum.ransac_cpu_ms += t.ransac_cpu_ms;
      sum.total_cpu_ms += t.total_cpu_ms;
      sum.total_ms += t.total_ms;
    }
    ASSERT_EQ(ok, kRuns) << v.name;
    std::printf(
        "[ stage2   ] %-27s %6.1f | %6.1f %6.1f %5.2f %6.2f %6.1f | %6.1f | %4d %4d %6.2f %5.2f\n",
        v.name, est.bottleneck_features_ms(), sum.features_cpu_ms / kRuns,
        sum.matching_cpu_ms / kRuns, sum.lifting_cpu_ms / kRuns, sum.ransac_cpu_ms / kRuns,
        sum.total_cpu_ms / kRuns, sum.total_ms / kRuns, features / kRuns, inliers / kRuns,
        1e3 * err_t / kRuns, err_r / kRuns);
  }
  cv::setNumThreads(threads);
}

}  // namespace
}  // namespace odil::perception
