// XFeat's post-processing on hand-made backbone outputs, the matchers' logic, and the loaders'
// errors: none of this needs the weights (xfeat_reference_test.cc checks against the models).
#include "odil/perception/xfeat.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <stdexcept>

#include "odil/perception/lighterglue.h"
#include "odil/perception/xfeat_pipeline.h"

namespace odil::perception {
namespace {

// Maps of a rows x cols cell grid where every cell's logits favour the dustbin (no keypoint),
// reliability 0.5 and the descriptor (1, 0, 0, ...).
XFeatMaps FlatMaps(int rows, int cols) {
  XFeatMaps m;
  m.rows = rows;
  m.cols = cols;
  const std::size_t plane = static_cast<std::size_t>(rows) * cols;
  m.logits.assign(65 * plane, 0.0f);
  for (std::size_t c = 0; c < plane; ++c) m.logits[64 * plane + c] = 10.0f;  // Dustbin.
  m.reliability.assign(plane, 0.5f);
  m.descriptors.assign(64 * plane, 0.0f);
  for (std::size_t c = 0; c < plane; ++c) m.descriptors[c] = 3.0f;  // Channel 0, unnormalized.
  return m;
}

// Puts a peak of logit `value` at input pixel (x, y): cell (y / 8, x / 8), channel 8 (y % 8) +
// x % 8.
void AddPeak(XFeatMaps* m, int x, int y, float value) {
  const std::size_t plane = static_cast<std::size_t>(m->rows) * m->cols;
  const std::size_t cell = static_cast<std::size_t>(y / 8) * m->cols + x / 8;
  m->logits[static_cast<std::size_t>(8 * (y % 8) + x % 8) * plane + cell] = value;
}

double HeatAt(float peak) {
  // Softmax of one logit `peak` among 63 zeros and a dustbin of 10.
  return std::exp(peak) / (std::exp(peak) + 63.0 + std::exp(10.0));
}

TEST(XFeatKeypoints, PeakLandsOnItsPixelWithItsScore) {
  XFeatMaps maps = FlatMaps(10, 12);  // 80 x 96 input.
  AddPeak(&maps, 37, 21, 14.0f);
  const XFeatKeypoints k = ExtractXFeatKeypoints(maps, {});
  ASSERT_EQ(k.size(), 1u);
  EXPECT_EQ(k.pixels[0], cv::Point(37, 21));
  // Score = heatmap x reliability; reliability is constant 0.5 (bilinear of a constant) away
  // from the map's border.
  EXPECT_NEAR(k.scores[0], HeatAt(14.0f) * 0.5, 1e-6);
  // A constant descriptor field samples (bicubic weights sum to 1) and normalizes to e0.
  ASSERT_EQ(k.descriptors.cols, 64);
  EXPECT_NEAR(k.descriptors.at<float>(0, 0), 1.0f, 1e-6);
  EXPECT_NEAR(cv::norm(k.descriptors.row(0)), 1.0, 1e-6);
}

TEST(XFeatKeypoints, NmsThresholdTopKAndValidMask) {
  XFeatMaps maps = FlatMaps(10, 12);
  // Each peak in its own 8x8 cell, so that their heat compares as their logits do.
  AddPeak(&maps, 39, 40, 14.0f);  // Strongest (cell 5, 4).
  AddPeak(&maps, 41, 41, 13.0f);  // Within the 5x5 window of (39, 40): suppressed (cell 5, 5).
  AddPeak(&maps, 39, 37, 13.5f);  // 3 px away: outside the window, kept (cell 4, 4).
  AddPeak(&maps, 60, 20, 12.0f);  // Separate, weaker.
  AddPeak(&maps, 20, 60, 5.0f);   // Heat ~0.007 < 0.05: below the detection threshold.
  XFeatKeypoints k = ExtractXFeatKeypoints(maps, {});
  ASSERT_EQ(k.size(), 3u);
  EXPECT_EQ(k.pixels[0], cv::Point(39, 40));
  EXPECT_EQ(k.pixels[1], cv::Point(39, 37));
  EXPECT_EQ(k.pixels[2], cv::Point(60, 20));
  EXPECT_GT(k.scores[0], k.scores[1]);
  EXPECT_GT(k.scores[1], k.scores[2]);

  XFeatDetectionOptions top2;
  top2.top_k = 2;
  EXPECT_EQ(ExtractXFeatKeypoints(maps, top2).size(), 2u);

  // The valid mask removes candidates before the top-k: with (39, 40) masked out, (41, 41) would
  // appear only if the mask took part in NMS, which it must not (NMS is on the heatmap).
  cv::Mat valid(80, 96, CV_8UC1, cv::Scalar(1));
  valid.at<unsigned char>(40, 39) = 0;
  k = ExtractXFeatKeypoints(maps, top2, valid);
  ASSERT_EQ(k.size(), 2u);
  EXPECT_EQ(k.pixels[0], cv::Point(39, 37));
  EXPECT_EQ(k.pixels[1], cv::Point(60, 20));
}

TEST(XFeatKeypoints, ReliabilityScalesScoreAndCornerIsDropped) {
  XFeatMaps maps = FlatMaps(10, 12);
  AddPeak(&maps, 0, 0, 14.0f);  // The reference marks (0, 0) invalid (its padding value).
  AddPeak(&maps, 52, 36, 14.0f);
  // Reliability of the cells around (52, 36) raised: its bilinear sample is then 0.9.
  for (float& r : maps.reliability) r = 0.9f;
  const XFeatKeypoints k = ExtractXFeatKeypoints(maps, {});
  ASSERT_EQ(k.size(), 1u);
  EXPECT_EQ(k.pixels[0], cv::Point(52, 36));
  EXPECT_NEAR(k.scores[0], HeatAt(14.0f) * 0.9, 1e-6);
}

TEST(XFeatOptions, ValidateNamesField) {
  XFeatOptions o;
  o.detection.nms_kernel = 4;
  try {
    o.Validate();
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("nms_kernel"), std::string::npos);
  }
  o = {};
  o.input_scale = 0.0;
  EXPECT_THROW(o.Validate(), std::invalid_argument);
}

TEST(LearnedLoaders, MissingOrWrongWeightsNameTheFile) {
  const auto dir = std::filesystem::temp_directory_path() / "odil_xfeat_test_weights";
  std::filesystem::create_directories(dir);
  const std::string backbone = (dir / kXFeatBackboneFile).string();
  const std::string glue = (dir / kLighterGlueFile).string();
  std::filesystem::remove(backbone);
  std::filesystem::remove(glue);
  auto expect_message = [](const auto& make, const std::string& needle) {
    try {
      make();
      FAIL() << "no exception, expected one naming " << needle;
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
    }
  };
  expect_message([&] { (void)LoadXFeat(dir.string()); }, backbone);
  expect_message([&] { (void)LoadLighterGlue(dir.string()); }, glue);
  expect_message([&] { (void)MakeLearnedExtractor("superpoint", dir.string()); }, "xfeat");
  expect_message([&] { (void)MakeLearnedMatcher("superglue", dir.string()); }, "lighterglue");
  // A file of the right name that is not a model.
  for (const std::string& path : {backbone, glue}) {
    std::ofstream(path) << "not a model";
  }
  expect_message([&] { (void)LoadXFeat(dir.string()); }, backbone);
  expect_message([&] { (void)LoadLighterGlue(dir.string()); }, glue);
  std::filesystem::remove_all(dir);
}

FeatureSet UnitSet(const std::vector<std::vector<float>>& rows) {
  FeatureSet s;
  s.image_size = {100, 100};
  s.descriptors.create(static_cast<int>(rows.size()), 4, CV_32F);
  for (std::size_t i = 0; i < rows.size(); ++i) {
    cv::Mat r(1, 4, CV_32F, const_cast<float*>(rows[i].data()));
    cv::normalize(r, s.descriptors.row(static_cast<int>(i)));
    s.keypoints.emplace_back(cv::Point2f(static_cast<float>(i), 0.0f), 8.0f);
  }
  return s;
}

TEST(XFeatMnnMatcher, MutualAboveThresholdWithScores) {
  const FeatureSet a = UnitSet({{1, 0, 0, 0}, {0, 1, 0, 0}, {0, 0, 1, 0}, {0, 0, 0.9f, 0.1f}});
  // b0 = a1 exactly; b1 close to a0 (cos 0.98); b2 half-way between a2 and a3's direction but
  // a2 and a3 compete for it: only the mutual one survives; b3 unrelated (cos <= 0.71).
  const FeatureSet b =
      UnitSet({{0, 1, 0, 0}, {1, 0.2f, 0, 0}, {0, 0, 1, 0.05f}, {0.5f, 0, 0, 0.5f}});
  const XFeatMnnMatcher matcher;
  const std::vector<Match> m = matcher.Match(a, b);
  ASSERT_EQ(m.size(), 3u);
  EXPECT_EQ(m[0].index_a, 0);
  EXPECT_EQ(m[0].index_b, 1);
  EXPECT_EQ(m[1].index_a, 1);
  EXPECT_EQ(m[1].index_b, 0);
  EXPECT_NEAR(m[1].score, 1.0f, 1e-6);
  EXPECT_EQ(m[2].index_a, 2);
  EXPECT_EQ(m[2].index_b, 2);
  const double c = 1.0 / std::sqrt(1.04);  // cos(a0, b1)
  EXPECT_NEAR(m[0].score, (c - 0.82) / 0.18, 1e-5);
  // Different descriptor lengths are a caller's error.
  FeatureSet wrong = a;
  wrong.descriptors = cv::Mat::ones(4, 3, CV_32F);
  EXPECT_THROW((void)matcher.Match(wrong, b), std::invalid_argument);
  EXPECT_TRUE(matcher.Match(FeatureSet{}, b).empty());
}

TEST(LighterGlueMatcher, NormalizeKeypointsIsLightGluesConvention) {
  const std::vector<cv::KeyPoint> k = {cv::KeyPoint({0.0f, 0.0f}, 1.0f),
                                       cv::KeyPoint({848.0f, 480.0f}, 1.0f),
                                       cv::KeyPoint({424.0f, 240.0f}, 1.0f)};
  const RowMatrixXf p = LighterGlueMatcher::NormalizeKeypoints(k, {848, 480});
  EXPECT_FLOAT_EQ(p(0, 0), -1.0f);
  EXPECT_FLOAT_EQ(p(0, 1), -240.0f / 424.0f);
  EXPECT_FLOAT_EQ(p(1, 0), 1.0f);
  EXPECT_FLOAT_EQ(p(1, 1), 240.0f / 424.0f);
  EXPECT_FLOAT_EQ(p(2, 0), 0.0f);
  EXPECT_FLOAT_EQ(p(2, 1), 0.0f);
}

}  // namespace
}  // namespace odil::perception
