// The learned extractor and matchers chosen through FeatureOptions / MatcherOptions (issue 8):
// validation names the field (weights_dir, type, the xfeat_/lighterglue_ parameters), the
// option mapping onto XFeatOptions / LighterGlueOptions / XFeatMnnOptions, the feature/matcher
// pairing rule, and MakeFeatureExtractor / MakeMatcher dispatching to the learned factories
// (those tests need ../shared/models and skip with a message otherwise).
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <opencv2/imgproc.hpp>
#include <string>

#include "odil/perception/features.h"
#include "odil/perception/homography_estimator.h"
#include "odil/perception/matcher.h"
#include "odil/perception/wrist_pose_estimator.h"
#include "odil/perception/xfeat_pipeline.h"

#ifndef ODIL_SOURCE_DIR
#error "ODIL_SOURCE_DIR must name the repository root (src/perception/CMakeLists.txt)"
#endif

namespace odil::perception {
namespace {

namespace fs = std::filesystem;

std::string ModelsDir() {
  return (fs::path(ODIL_SOURCE_DIR) / ".." / "shared" / "models").string();
}

bool HaveWeights() {
  return fs::is_regular_file(fs::path(ModelsDir()) / kXFeatBackboneFile) &&
         fs::is_regular_file(fs::path(ModelsDir()) / kLighterGlueFile);
}

// Runs `f`, which must throw std::invalid_argument whose message contains every needle.
template <typename F>
void ExpectInvalid(const F& f, std::initializer_list<std::string> needles) {
  try {
    f();
    ADD_FAILURE() << "no exception; expected one naming " << *needles.begin();
  } catch (const std::invalid_argument& e) {
    for (const std::string& n : needles) {
      EXPECT_NE(std::string(e.what()).find(n), std::string::npos)
          << "'" << n << "' not in " << e.what();
    }
  }
}

// A directory that exists but holds no weights.
std::string EmptyDir() {
  const fs::path dir = fs::temp_directory_path() / "odil_learned_options_test_empty";
  fs::create_directories(dir);
  fs::remove(dir / kXFeatBackboneFile);
  fs::remove(dir / kLighterGlueFile);
  return dir.string();
}

TEST(LearnedFeatureOptions, XFeatNeedsWeightsDir) {
  FeatureOptions o;
  o.type = "xfeat";
  ExpectInvalid([&] { o.Validate(); }, {"FeatureOptions.weights_dir", kXFeatBackboneFile});
  o.weights_dir = EmptyDir();
  ExpectInvalid([&] { o.Validate(); },
                {"FeatureOptions.weights_dir",
                 (fs::path(o.weights_dir) / kXFeatBackboneFile).string(), "does not exist"});
  // A name too long for the system is a message naming the field, not a filesystem_error.
  o.weights_dir = std::string(900, 'w');
  ExpectInvalid([&] { o.Validate(); },
                {"FeatureOptions.weights_dir", "(928 characters)", "cannot be inspected"});
  o.weights_dir = EmptyDir();
  // The factory reports the same, before touching any file.
  ExpectInvalid([&] { (void)MakeFeatureExtractor(o); }, {"FeatureOptions.weights_dir"});
  // A classical type ignores weights_dir, even a bad one.
  o.type = "sift";
  EXPECT_NO_THROW(o.Validate());
}

TEST(LearnedFeatureOptions, UnknownTypeListsXFeat) {
  FeatureOptions o;
  o.type = "superpoint";
  ExpectInvalid([&] { o.Validate(); }, {"FeatureOptions.type", "\"xfeat\"", "superpoint"});
}

TEST(LearnedFeatureOptions, XFeatParametersAreValidated) {
  FeatureOptions o;
  o.xfeat_input_scale = 0.0;
  ExpectInvalid([&] { o.Validate(); }, {"FeatureOptions.xfeat_input_scale"});
  o = {};
  o.xfeat_detection_threshold = 1.0;
  ExpectInvalid([&] { o.Validate(); }, {"FeatureOptions.xfeat_detection_threshold"});
}

TEST(LearnedFeatureOptions, MapsOntoXFeatOptions) {
  FeatureOptions o;
  o.type = "xfeat";
  o.max_features = 321;
  o.xfeat_detection_threshold = 0.07;
  o.xfeat_input_scale = 0.75;
  o.context_margin_px = 16;
  XFeatOptions x = XFeatOptionsFrom(o);
  EXPECT_EQ(x.detection.top_k, 321);
  EXPECT_DOUBLE_EQ(x.detection.detection_threshold, 0.07);
  EXPECT_DOUBLE_EQ(x.input_scale, 0.75);
  // The backbone's 24-pixel reach at the network's scale is 32 image pixels at 0.75: the
  // default XFeatOptions margin, which the measured accuracy in docs/learned-matcher.md used.
  EXPECT_EQ(x.context_margin_px, XFeatOptions{}.context_margin_px);
  EXPECT_EQ(x.context_margin_px, 32);
  o.xfeat_input_scale = 0.5;
  EXPECT_EQ(XFeatOptionsFrom(o).context_margin_px, 48);
  o.context_margin_px = 60;  // A larger user margin wins.
  EXPECT_EQ(XFeatOptionsFrom(o).context_margin_px, 60);
  EXPECT_NO_THROW(XFeatOptionsFrom(o).Validate());
}

TEST(LearnedMatcherOptions, LighterGlueNeedsWeightsDir) {
  MatcherOptions o;
  o.type = "lighterglue";
  ExpectInvalid([&] { o.Validate(); }, {"MatcherOptions.weights_dir", kLighterGlueFile});
  o.weights_dir = EmptyDir();
  ExpectInvalid([&] { o.Validate(); },
                {"MatcherOptions.weights_dir",
                 (fs::path(o.weights_dir) / kLighterGlueFile).string(), "does not exist"});
  o.weights_dir = std::string(900, 'w');
  ExpectInvalid([&] { o.Validate(); },
                {"MatcherOptions.weights_dir", "characters)", "cannot be inspected"});
  o.weights_dir = EmptyDir();
  ExpectInvalid([&] { (void)MakeMatcher(o); }, {"MatcherOptions.weights_dir"});
}

TEST(LearnedMatcherOptions, XFeatMnnNeedsNoWeights) {
  MatcherOptions o;
  o.type = "xfeat_mnn";
  EXPECT_NO_THROW(o.Validate());
  const std::unique_ptr<Matcher> m = MakeMatcher(o);
  EXPECT_EQ(m->name(), "xfeat_mnn");
}

TEST(LearnedMatcherOptions, ParametersAreValidatedAndMapped) {
  MatcherOptions o;
  o.type = "sift_glue";
  ExpectInvalid([&] { o.Validate(); }, {"MatcherOptions.type", "\"lighterglue\"", "sift_glue"});
  o = {};
  o.lighterglue_min_score = 1.0;
  ExpectInvalid([&] { o.Validate(); }, {"MatcherOptions.lighterglue_min_score"});
  o = {};
  o.xfeat_mnn_min_cossim = 1.5;
  ExpectInvalid([&] { o.Validate(); }, {"MatcherOptions.xfeat_mnn_min_cossim"});
  o = {};
  o.lighterglue_min_score = 0.25;
  o.xfeat_mnn_min_cossim = 0.9;
  EXPECT_DOUBLE_EQ(LighterGlueOptionsFrom(o).min_score, 0.25);
  EXPECT_DOUBLE_EQ(XFeatMnnOptionsFrom(o).min_cossim, 0.9);
}

TEST(LearnedMatcherOptions, MutualRatioMatcherRefusesLearnedType) {
  MatcherOptions o;
  o.type = "xfeat_mnn";
  ExpectInvalid([&] { MutualRatioMatcher m(o); }, {"MatcherOptions.type", "xfeat_mnn"});
}

TEST(FeatureMatcherPair, LearnedMatchersNeedXFeatFeatures) {
  FeatureOptions f;
  MatcherOptions m;
  for (const char* detector : {"sift", "orb", "akaze"}) {
    f.type = detector;
    for (const char* matcher : {"lighterglue", "xfeat_mnn"}) {
      m.type = matcher;
      ExpectInvalid([&] { ValidateFeatureMatcherPair(f, m); },
                    {"MatcherOptions.type", "FeatureOptions.type", detector, matcher});
    }
    m.type = "mnn_ratio";
    EXPECT_NO_THROW(ValidateFeatureMatcherPair(f, m)) << detector;
  }
  f.type = "xfeat";
  for (const char* matcher : {"lighterglue", "xfeat_mnn", "mnn_ratio"}) {
    m.type = matcher;
    EXPECT_NO_THROW(ValidateFeatureMatcherPair(f, m)) << matcher;
  }
}

// Stages two and three refuse a wrong pair when their options are validated (at construction),
// not at the first estimate.
TEST(FeatureMatcherPair, StageOptionsRefuseAWrongPair) {
  WristPoseEstimatorOptions wrist;
  wrist.features.type = "sift";
  wrist.matcher.type = "xfeat_mnn";
  ExpectInvalid([&] { wrist.Validate(); }, {"MatcherOptions.type", "FeatureOptions.type"});
  HomographyEstimatorOptions homography;
  homography.features.type = "orb";
  homography.matcher.type = "xfeat_mnn";
  ExpectInvalid([&] { homography.Validate(); }, {"MatcherOptions.type", "FeatureOptions.type"});
  homography.matcher.type = "mnn_ratio";
  EXPECT_NO_THROW(homography.Validate());
}

// Descriptors of the wrong kind fail loudly at Match time (what a stage reports as invalid
// input if its options skipped ValidateFeatureMatcherPair), for both learned matchers.
TEST(FeatureMatcherPair, XFeatMnnRefusesOtherDescriptors) {
  FeatureSet sift_like;
  for (int i = 0; i < 4; ++i) sift_like.keypoints.emplace_back(10.0f * i, 5.0f, 4.0f);
  sift_like.descriptors = cv::Mat(4, 128, CV_32F, cv::Scalar(100.0f));
  sift_like.image_size = {64, 64};
  const std::unique_ptr<Matcher> mnn = MakeLearnedMatcher("xfeat_mnn", "");
  ExpectInvalid([&] { (void)mnn->Match(sift_like, sift_like); }, {"xfeat_mnn", "N x 64"});
  // Empty sets stay "no matches", never an error (Matcher's contract).
  EXPECT_TRUE(mnn->Match(FeatureSet(), sift_like).empty());
}

// A deterministic textured image (blobs and strokes), RGB.
cv::Mat TexturedImage(int width, int height) {
  cv::Mat img(height, width, CV_8UC3, cv::Scalar(120, 110, 100));
  cv::RNG rng(11);
  for (int k = 0; k < 900; ++k) {
    const cv::Scalar c(rng.uniform(0, 256), rng.uniform(0, 256), rng.uniform(0, 256));
    const cv::Point p(rng.uniform(0, width), rng.uniform(0, height));
    if (k % 3 == 0) {
      cv::line(img, p, p + cv::Point(rng.uniform(-30, 30), rng.uniform(-30, 30)), c,
               rng.uniform(1, 4), cv::LINE_AA);
    } else {
      cv::circle(img, p, rng.uniform(3, 12), c, cv::FILLED, cv::LINE_AA);
    }
  }
  return img;
}

class LearnedFactories : public ::testing::Test {
 protected:
  void SetUp() override {
    if (!HaveWeights()) GTEST_SKIP() << ModelsDir() << " has no XFeat / LighterGlue weights";
  }
};

TEST_F(LearnedFactories, MakeFeatureExtractorBuildsXFeatWithTheBudget) {
  FeatureOptions o;
  o.type = "xfeat";
  o.weights_dir = ModelsDir();
  o.max_features = 200;
  const std::unique_ptr<FeatureExtractor> x = MakeFeatureExtractor(o);
  EXPECT_EQ(x->name(), "xfeat");
  const cv::Mat img = TexturedImage(848, 480);
  const FeatureSet f = x->Extract(img, cv::Mat());
  // A textured frame has far more than 200 XFeat keypoints (~1000 at the default top_k), so the
  // budget is what limits the set.
  EXPECT_EQ(f.size(), 200u);
  EXPECT_EQ(f.descriptors.rows, 200);
  EXPECT_EQ(f.descriptors.cols, 64);
  EXPECT_EQ(f.descriptors.type(), CV_32F);
  EXPECT_EQ(f.image_size, img.size());
}

TEST_F(LearnedFactories, MakeMatcherBuildsLighterGlueWithItsThreshold) {
  MatcherOptions o;
  o.type = "lighterglue";
  o.weights_dir = ModelsDir();
  const std::unique_ptr<Matcher> m = MakeMatcher(o);
  EXPECT_EQ(m->name(), "lighterglue");
  FeatureOptions f;
  f.type = "xfeat";
  f.weights_dir = ModelsDir();
  const std::unique_ptr<FeatureExtractor> x = MakeFeatureExtractor(f);
  const cv::Mat a = TexturedImage(848, 480);
  // b: a turned by 5° about the image centre, so the matches have a known geometry.
  const cv::Mat H = cv::getRotationMatrix2D(cv::Point2f(423.5f, 239.5f), 5.0, 1.0);
  cv::Mat b;
  cv::warpAffine(a, b, H, a.size(), cv::INTER_LINEAR, cv::BORDER_REFLECT);
  const FeatureSet fa = x->Extract(a, cv::Mat()), fb = x->Extract(b, cv::Mat());
  const std::vector<Match> matches = m->Match(fa, fb);
  ASSERT_GT(matches.size(), 100u);
  int correct = 0;
  for (const Match& mt : matches) {
    // The scores are the Kabsch weights: probabilities above the threshold, at most 1.
    EXPECT_GT(mt.score, o.lighterglue_min_score);
    EXPECT_LE(mt.score, 1.0f);
    const cv::Point2f pa = fa.keypoints[static_cast<std::size_t>(mt.index_a)].pt;
    const cv::Point2f pb = fb.keypoints[static_cast<std::size_t>(mt.index_b)].pt;
    const double u = H.at<double>(0, 0) * pa.x + H.at<double>(0, 1) * pa.y + H.at<double>(0, 2);
    const double v = H.at<double>(1, 0) * pa.x + H.at<double>(1, 1) * pa.y + H.at<double>(1, 2);
    correct += std::hypot(u - pb.x, v - pb.y) < 4.0;
  }
  // Measured 212 / 269 (79%) within 4 px with the 500-keypoint budget (docs/learned-matcher.md:
  // 87% at 1024 keypoints on another pair). A broken wiring (wrong options, keypoints not
  // normalized by the image size) leaves few or none right; the bound is well below the measured
  // rate and far above that.
  EXPECT_GT(correct, static_cast<int>(0.6 * static_cast<double>(matches.size())))
      << correct << " / " << matches.size();
}

}  // namespace
}  // namespace odil::perception
