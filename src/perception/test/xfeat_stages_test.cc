// XFeat + LighterGlue / MNN (and SIFT, the default, for comparison) plugged into stage two
// (WristPoseEstimator) and stage three (HomographyEstimator) through their extractor/matcher
// constructors, on a ray-cast textured plane with exact depth. Needs ../shared/models (skips
// otherwise); no Node.
#include <gtest/gtest.h>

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

}  // namespace
}  // namespace odil::perception
