// XFeat + LighterGlue / MNN (and SIFT, the default, for comparison) plugged into stage two
// (WristPoseEstimator) and stage three (HomographyEstimator) through their extractor/matcher
// constructors, on a ray-cast textured plane with exact depth. Needs ../shared/models (skips
// otherwise); no Node.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <opencv2/imgproc.hpp>

#include "odil/camera/intrinsics.h"
#include "odil/camera/rgbd_frame.h"
#include "odil/geometry/pose.h"
#include "odil/geometry/so3.h"
#include "odil/perception/homography_estimator.h"
#include "odil/perception/wrist_pose_estimator.h"
#include "odil/perception/xfeat_pipeline.h"

#ifndef ODIL_SOURCE_DIR
#error "ODIL_SOURCE_DIR must name the repository root (src/perception/CMakeLists.txt)"
#endif

namespace odil::perception {
namespace {

using geometry::Pose;
namespace fs = std::filesystem;

std::string ModelsDir() {
  return (fs::path(ODIL_SOURCE_DIR) / ".." / "shared" / "models").string();
}

bool HaveWeights() {
  return fs::is_regular_file(fs::path(ModelsDir()) / kXFeatBackboneFile) &&
         fs::is_regular_file(fs::path(ModelsDir()) / kLighterGlueFile);
}

// A 0.6 x 0.45 m textured plane z = kPlaneZ in the bottleneck camera frame CwB; the object
// (its mask) is the central 0.2 x 0.15 m. Texture: random blobs and strokes (seeded).
constexpr double kPlaneZ = 0.3;
constexpr double kPlaneW = 0.6, kPlaneH = 0.45;

cv::Mat PlaneTexture() {
  cv::Mat t(900, 1200, CV_8UC3, cv::Scalar(110, 120, 130));
  cv::RNG rng(7);
  for (int k = 0; k < 2500; ++k) {
    const cv::Scalar c(rng.uniform(0, 256), rng.uniform(0, 256), rng.uniform(0, 256));
    const cv::Point p(rng.uniform(0, t.cols), rng.uniform(0, t.rows));
    if (k % 3 == 0) {
      cv::line(t, p, p + cv::Point(rng.uniform(-40, 40), rng.uniform(-40, 40)), c,
               rng.uniform(1, 4), cv::LINE_AA);
    } else {
      cv::circle(t, p, rng.uniform(3, 16), c, cv::FILLED, cv::LINE_AA);
    }
  }
  cv::GaussianBlur(t, t, {3, 3}, 0.8);
  return t;
}

// Ray-casts the plane from the camera Cw with δ = X_CwCwB (p_Cw = δ p_CwB): RGB, exact depth and
// the object's mask.
struct View {
  camera::RgbdFrame frame;
  cv::Mat mask;
};
View Render(const camera::Intrinsics& K, const cv::Mat& texture, const Pose& X_CwCwB) {
  const Pose X_CwBCw = X_CwCwB.inverse();
  const Eigen::Matrix3d R = X_CwBCw.rotation_matrix();
  const Eigen::Vector3d o = X_CwBCw.translation();
  cv::Mat map_x(K.height, K.width, CV_32F), map_y(K.height, K.width, CV_32F);
  View v;
  v.frame = camera::MakeFrame(K);
  v.mask = cv::Mat::zeros(K.height, K.width, CV_8UC1);
  for (int row = 0; row < K.height; ++row) {
    for (int col = 0; col < K.width; ++col) {
      const Eigen::Vector3d ray_Cw((col - K.cx) / K.fx, (row - K.cy) / K.fy, 1.0);
      const Eigen::Vector3d ray = R * ray_Cw;
      const double t = (kPlaneZ - o.z()) / ray.z();  // Depth along Cw's axis (ray_Cw.z = 1).
      const Eigen::Vector3d p = o + t * ray;
      map_x.at<float>(row, col) = static_cast<float>((p.x() / kPlaneW + 0.5) * texture.cols - 0.5);
      map_y.at<float>(row, col) = static_cast<float>((p.y() / kPlaneH + 0.5) * texture.rows - 0.5);
      const bool on_plane = std::abs(p.x()) < kPlaneW / 2 && std::abs(p.y()) < kPlaneH / 2;
      v.frame.depth_m.at<float>(row, col) = on_plane ? static_cast<float>(t) : 0.0f;
      if (std::abs(p.x()) < 0.1 && std::abs(p.y()) < 0.075)
        v.mask.at<unsigned char>(row, col) = 255;
    }
  }
  // 2x supersampling would be more faithful; bilinear on a 2x-oversampled texture is enough here.
  cv::remap(texture, v.frame.rgb, map_x, map_y, cv::INTER_LINEAR, cv::BORDER_CONSTANT,
            cv::Scalar(0, 0, 0));
  return v;
}

struct Scene {
  camera::Intrinsics K = camera::Intrinsics::FromFovY(848, 480, 58.0 * M_PI / 180.0);
  cv::Mat texture = PlaneTexture();
  View bottleneck = Render(K, texture, Pose());
};

// δ of the live view: 2 cm / 1.2 cm / 1.5 cm and 8° about a tilted axis (stage two's range
// near the bottleneck).
Pose LiveDelta() {
  return Pose(geometry::ExpSO3(Eigen::Vector3d(0.3, -0.5, 1.0).normalized() * 8.0 * M_PI / 180.0),
              Eigen::Vector3d(0.02, -0.012, 0.015));
}

class XFeatStages : public ::testing::TestWithParam<const char*> {
 protected:
  void SetUp() override {
    if (!HaveWeights()) GTEST_SKIP() << ModelsDir() << " has no XFeat / LighterGlue weights";
  }
};

TEST_P(XFeatStages, WristPoseEstimatorRecoversDelta) {
  const Scene scene;
  const Pose delta = LiveDelta();
  const View live = Render(scene.K, scene.texture, delta);
  const bool sift = std::string(GetParam()) == "sift";  // The default pipeline, for comparison.
  WristPoseEstimator estimator =
      sift ? WristPoseEstimator(scene.bottleneck.frame, scene.bottleneck.mask)
           : WristPoseEstimator(scene.bottleneck.frame, scene.bottleneck.mask, {},
                                MakeLearnedExtractor("xfeat", ModelsDir()),
                                MakeLearnedMatcher(GetParam(), ModelsDir()));
  const WristEstimate e = estimator.Estimate(live.frame);
  ASSERT_TRUE(e.ok()) << ToString(e.status) << ": " << e.message;
  const double dt = geometry::TranslationDistance(e.X_CwCwB, delta);
  const double dr = geometry::RotationDistance(e.X_CwCwB, delta);
  std::printf("stage 2, %s: %d raw matches, %d inliers, error %.3f mm, %.3f deg\n", GetParam(),
              e.num_raw_matches, e.num_inliers, dt * 1e3, dr * 180.0 / M_PI);
  // Exact depth, so the error is the keypoints' (a 1.33 px grid, ~0.9 mm at 0.3 m, averaged over
  // the inliers). Measured 0.23 mm / 0.17° (LighterGlue), 0.21 mm / 0.09° (MNN), SIFT 0.011 mm /
  // 0.010°; bounds ~3x the learned ones.
  EXPECT_LT(dt, 1.0e-3);
  EXPECT_LT(dr, 0.5 * M_PI / 180.0);
  EXPECT_GT(e.num_inliers, 50);
}

TEST_P(XFeatStages, HomographyEstimatorRecoversRotation) {
  const Scene scene;
  const Pose delta = LiveDelta();
  const View live = Render(scene.K, scene.texture, delta);
  const bool sift = std::string(GetParam()) == "sift";
  HomographyEstimator estimator =
      sift ? HomographyEstimator(scene.bottleneck.frame, scene.bottleneck.mask)
           : HomographyEstimator(scene.bottleneck.frame, scene.bottleneck.mask, {},
                                 MakeLearnedExtractor("xfeat", ModelsDir()),
                                 MakeLearnedMatcher(GetParam(), ModelsDir()));
  const HomographyEstimate e = estimator.Estimate(live.frame);
  ASSERT_TRUE(e.ok()) << ToString(e.status) << ": " << e.message;
  const Eigen::Vector3d theta_u_true = geometry::LogSO3(delta.rotation_matrix());
  const double dr = (e.theta_u - theta_u_true).norm();
  std::printf("stage 3, %s: %d inliers, |θu error| %.3f deg, inlier rms %.2f px\n", GetParam(),
              e.num_inliers, dr * 180.0 / M_PI, e.inlier_rms_px);
  // Measured 0.51° (LighterGlue), 0.88° (MNN), against SIFT's 0.07°: XFeat's keypoints sit on
  // a 1.33 px grid without sub-pixel refinement (inlier rms ~1.2 px against SIFT's ~0.2), and
  // a homography's rotation/translation split is sensitive to that near a fronto-parallel
  // plane. Bound: 2°, to catch a broken pipeline, not to bless the accuracy.
  EXPECT_LT(dr, 2.0 * M_PI / 180.0);
  EXPECT_GT(e.num_inliers, 30);
}

INSTANTIATE_TEST_SUITE_P(Matchers, XFeatStages,
                         ::testing::Values("lighterglue", "xfeat_mnn", "sift"),
                         [](const auto& param_info) { return std::string(param_info.param); });

// The same stages built from their options alone (FeatureOptions.type = "xfeat", MatcherOptions
// .type = the parameter, weights_dir), as the servo and the CLI build them: MakeFeatureExtractor
// / MakeMatcher dispatch to the learned factories. "mnn_ratio" (the classical matcher on XFeat
// descriptors) is a valid pairing too. The budget is FeatureOptions' 500 keypoints, and
// full_frame_max_features on the whole frame.
class XFeatStagesFromOptions : public ::testing::TestWithParam<const char*> {
 protected:
  void SetUp() override {
    if (!HaveWeights()) GTEST_SKIP() << ModelsDir() << " has no XFeat / LighterGlue weights";
  }
  template <typename Options>
  Options LearnedOptions() const {
    Options o;
    o.features.type = "xfeat";
    o.features.weights_dir = ModelsDir();
    o.matcher.type = GetParam();
    o.matcher.weights_dir = ModelsDir();
    ValidateFeatureMatcherPair(o.features, o.matcher);
    return o;
  }
};

TEST_P(XFeatStagesFromOptions, WristPoseEstimatorRecoversDelta) {
  const Scene scene;
  const Pose delta = LiveDelta();
  const View live = Render(scene.K, scene.texture, delta);
  const auto options = LearnedOptions<WristPoseEstimatorOptions>();
  WristPoseEstimator estimator(scene.bottleneck.frame, scene.bottleneck.mask, options);
  const WristEstimate e = estimator.Estimate(live.frame);
  ASSERT_TRUE(e.ok()) << ToString(e.status) << ": " << e.message;
  EXPECT_LE(e.num_bottleneck_features, options.features.max_features);
  // The whole frame was searched (no ROI): its own budget applies (full_frame_max_features).
  EXPECT_LE(e.num_live_features,
            std::max(options.features.max_features, options.full_frame_max_features));
  const double dt = geometry::TranslationDistance(e.X_CwCwB, delta);
  const double dr = geometry::RotationDistance(e.X_CwCwB, delta);
  std::printf(
      "stage 2 from options, xfeat + %s: %d features, %d raw matches, %d inliers, "
      "error %.3f mm, %.3f deg\n",
      GetParam(), e.num_live_features, e.num_raw_matches, e.num_inliers, dt * 1e3,
      dr * 180.0 / M_PI);
  // As XFeatStages (same scene, 1.33 px keypoint grid), with 500 instead of 1024 keypoints over
  // the whole live frame, so fewer land on the object: measured 0.31-0.34 mm, 0.05-0.15°, 30-37
  // inliers (LighterGlue 37, XFeat MNN 36, MNN-ratio 30). RANSAC itself needs 10.
  EXPECT_LT(dt, 1.0e-3);
  EXPECT_LT(dr, 0.5 * M_PI / 180.0);
  EXPECT_GT(e.num_inliers, 15);
}

TEST_P(XFeatStagesFromOptions, HomographyEstimatorRecoversRotation) {
  const Scene scene;
  const Pose delta = LiveDelta();
  const View live = Render(scene.K, scene.texture, delta);
  HomographyEstimator estimator(scene.bottleneck.frame, scene.bottleneck.mask,
                                LearnedOptions<HomographyEstimatorOptions>());
  const HomographyEstimate e = estimator.Estimate(live.frame);
  ASSERT_TRUE(e.ok()) << ToString(e.status) << ": " << e.message;
  const Eigen::Vector3d theta_u_true = geometry::LogSO3(delta.rotation_matrix());
  const double dr = (e.theta_u - theta_u_true).norm();
  std::printf("stage 3 from options, xfeat + %s: %d inliers, |θu error| %.3f deg\n", GetParam(),
              e.num_inliers, dr * 180.0 / M_PI);
  // As XFeatStages: a bound that catches a broken pipeline, not one that blesses the accuracy.
  // Measured 0.70-0.77°, 112-129 inliers.
  EXPECT_LT(dr, 2.0 * M_PI / 180.0);
  EXPECT_GT(e.num_inliers, 50);
}

INSTANTIATE_TEST_SUITE_P(Matchers, XFeatStagesFromOptions,
                         ::testing::Values("lighterglue", "xfeat_mnn", "mnn_ratio"),
                         [](const auto& param_info) { return std::string(param_info.param); });

// LighterGlue's assignment probabilities as stage two's Kabsch weights: every weight is a
// probability above the 0.1 filter, and a confident match lies closer to the true motion than an
// unconfident one on average (the weights carry information: measured mean 3-D error 5.9 mm for
// the more confident half against 45 mm for the other, 73 lifted matches). Stage two succeeds
// within the bound with and without them; measured 0.34 mm weighted against 0.32 mm equal: once
// RANSAC has removed the outliers, the weights change little on this scene.
TEST(XFeatKabschWeights, LighterGlueScoresAreUsableWeights) {
  if (!HaveWeights()) GTEST_SKIP() << ModelsDir() << " has no XFeat / LighterGlue weights";
  const Scene scene;
  const Pose delta = LiveDelta();
  const View live = Render(scene.K, scene.texture, delta);
  FeatureOptions features;
  features.type = "xfeat";
  features.weights_dir = ModelsDir();
  MatcherOptions matcher_options;
  matcher_options.type = "lighterglue";
  matcher_options.weights_dir = ModelsDir();
  const auto extractor = MakeFeatureExtractor(features);
  const auto matcher = MakeMatcher(matcher_options);
  const FeatureSet fb = extractor->Extract(scene.bottleneck.frame.rgb, scene.bottleneck.mask);
  const FeatureSet fl = extractor->Extract(live.frame.rgb, cv::Mat());
  const std::vector<Match> matches = matcher->Match(fb, fl);
  ASSERT_GT(matches.size(), 50u);
  // Each match's 3-D error: the bottleneck keypoint lifted (exact depth) and moved by δ against
  // the live keypoint lifted: what the Kabsch fit sees.
  auto lift = [&](const camera::RgbdFrame& f, const cv::Point2f& px, Eigen::Vector3d* p) {
    const int u = static_cast<int>(std::lround(px.x)), v = static_cast<int>(std::lround(px.y));
    if (u < 0 || v < 0 || u >= f.rgb.cols || v >= f.rgb.rows) return false;
    const double z = f.depth_m.at<float>(v, u);
    if (!(z > 0.0)) return false;
    const camera::Intrinsics& K = f.intrinsics;
    *p = Eigen::Vector3d((px.x - K.cx) / K.fx * z, (px.y - K.cy) / K.fy * z, z);
    return true;
  };
  std::vector<std::pair<float, double>> score_error;
  for (const Match& m : matches) {
    EXPECT_GT(m.score, matcher_options.lighterglue_min_score);
    EXPECT_LE(m.score, 1.0f);
    Eigen::Vector3d p_b, p_l;
    if (!lift(scene.bottleneck.frame, fb.keypoints[static_cast<std::size_t>(m.index_a)].pt, &p_b) ||
        !lift(live.frame, fl.keypoints[static_cast<std::size_t>(m.index_b)].pt, &p_l)) {
      continue;
    }
    score_error.emplace_back(m.score, (delta * p_b - p_l).norm());
  }
  ASSERT_GT(score_error.size(), 50u);
  std::sort(score_error.begin(), score_error.end(),
            [](const auto& a, const auto& b) { return a.first > b.first; });
  const std::size_t half = score_error.size() / 2;
  double confident = 0.0, unconfident = 0.0;
  for (std::size_t i = 0; i < score_error.size(); ++i) {
    (i < half ? confident : unconfident) += score_error[i].second;
  }
  confident /= static_cast<double>(half);
  unconfident /= static_cast<double>(score_error.size() - half);
  std::printf(
      "LighterGlue weights: %zu lifted matches, mean 3-D error %.2f mm (more confident "
      "half) vs %.2f mm (less confident half)\n",
      score_error.size(), confident * 1e3, unconfident * 1e3);
  EXPECT_LT(confident, unconfident);

  // Stage two with and without the weights (RANSAC on in both).
  WristPoseEstimatorOptions weighted;
  weighted.features = features;
  weighted.matcher = matcher_options;
  WristPoseEstimatorOptions equal = weighted;
  equal.use_weights = false;
  const WristEstimate ew =
      WristPoseEstimator(scene.bottleneck.frame, scene.bottleneck.mask, weighted)
          .Estimate(live.frame);
  const WristEstimate ee =
      WristPoseEstimator(scene.bottleneck.frame, scene.bottleneck.mask, equal).Estimate(live.frame);
  ASSERT_TRUE(ew.ok()) << ew.message;
  ASSERT_TRUE(ee.ok()) << ee.message;
  const double dt_w = geometry::TranslationDistance(ew.X_CwCwB, delta);
  const double dt_e = geometry::TranslationDistance(ee.X_CwCwB, delta);
  std::printf("stage 2, LighterGlue weights: error %.3f mm weighted, %.3f mm equal weights\n",
              dt_w * 1e3, dt_e * 1e3);
  EXPECT_LT(dt_w, 1.0e-3);
  EXPECT_LT(dt_e, 1.0e-3);
}

// A mismatched pair (SIFT descriptors into a learned matcher) is refused: by the stage's
// options at construction (ValidateFeatureMatcherPair), and if the extractor and matcher are
// handed in as objects (which the options cannot see), by the matcher at the first estimate,
// which the stage reports as invalid input rather than a pose.
TEST(XFeatMismatchedPair, SiftIntoLearnedMatcherIsRefused) {
  if (!HaveWeights()) GTEST_SKIP() << ModelsDir() << " has no XFeat / LighterGlue weights";
  const Scene scene;
  const View live = Render(scene.K, scene.texture, LiveDelta());
  for (const char* type : {"lighterglue", "xfeat_mnn"}) {
    WristPoseEstimatorOptions o;  // SIFT features.
    o.matcher.type = type;
    o.matcher.weights_dir = ModelsDir();
    EXPECT_THROW(ValidateFeatureMatcherPair(o.features, o.matcher), std::invalid_argument);
    EXPECT_THROW(WristPoseEstimator(scene.bottleneck.frame, scene.bottleneck.mask, o),
                 std::invalid_argument)
        << type;
    const WristPoseEstimatorOptions sift;  // Consistent options; the objects disagree.
    const WristEstimate e =
        WristPoseEstimator(scene.bottleneck.frame, scene.bottleneck.mask, sift,
                           MakeFeatureExtractor(sift.features),
                           MakeLearnedMatcher(type, ModelsDir()))
            .Estimate(live.frame);
    EXPECT_EQ(e.status, WristEstimateStatus::kInvalidInput) << type;
    EXPECT_NE(e.message.find("XFeat"), std::string::npos) << e.message;
    EXPECT_TRUE(e.X_CwCwB.isApprox(Pose())) << "a refused estimate is the identity";
  }
}

}  // namespace
}  // namespace odil::perception
