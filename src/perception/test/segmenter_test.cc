// Segmenters on analytically rendered RGB-D frames (synthetic_scene.h): boxes on a table plane,
// seen from above.

#include "odil/perception/segmenter.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cstdio>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <stdexcept>
#include <string>

#include "odil/geometry/pose.h"
#include "synthetic_scene.h"

namespace odil::perception {
namespace {

using geometry::Pose;
using namespace test;  // NOLINT(build/namespaces): the synthetic scene of synthetic_scene.h.

// A box of colour `c` standing on the table at (x, y), turned by `yaw`, with the checker texture.
SynthBox ColoredBox(const cv::Vec3b& c, const Eigen::Vector3d& half, double x, double y,
                    double yaw) {
  SynthBox b;
  b.half = half;
  b.pattern = FaceTexture::kChecker;
  b.X_WB = Pose(Eigen::Quaterniond(Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ())),
                Eigen::Vector3d(x, y, half.z()));
  for (std::size_t f = 0; f < 6; ++f) {
    // Slightly different shades per face so the faces are distinguishable.
    const int k = static_cast<int>(f) * 8;
    b.faces[f] = cv::Vec3b(cv::saturate_cast<uchar>(c[0] + k), cv::saturate_cast<uchar>(c[1] - k),
                           cv::saturate_cast<uchar>(c[2] + k / 2));
  }
  return b;
}

const Eigen::Vector3d kTaskHalf(0.06, 0.04, 0.03);
const cv::Vec3b kTaskColor(200, 40, 50);   // Red box: the task object.
const cv::Vec3b kOtherColor(40, 160, 60);  // Green box of the same size: a colour distractor.

// IoU of the segmented mask with the rendered label: the refinement at full resolution leaves
// a ~1 px fringe on a ~100 px object (measured 0.961).
constexpr double kMinIoU = 0.9;

class ClusterSegmenterTest : public ::testing::Test {
 protected:
  void SetUp() override {
    SynthScene demo = BaseScene();
    demo.boxes = {ColoredBox(kTaskColor, kTaskHalf, 0.0, 0.0, 0.3)};
    cv::Mat labels;
    demo_frame_ = Render(demo, &labels);
    demo_mask_ = LabelMask(labels, 0);
  }
  camera::RgbdFrame demo_frame_;
  cv::Mat demo_mask_;
};

TEST_F(ClusterSegmenterTest, DemoSignatureMeasuresTheBox) {
  ClusterSegmenter seg(demo_frame_, demo_mask_);
  const ObjectSignature& s = seg.demo_signature();
  // Height and footprint from points seen at ~0.9 m: within a few mm (quantiles trim 2 %).
  constexpr double kSizeTolerance = 0.01;
  EXPECT_NEAR(s.height_m, 2 * kTaskHalf.z(), kSizeTolerance);
  EXPECT_NEAR(s.major_extent_m, 2 * kTaskHalf.x(), kSizeTolerance);
  EXPECT_NEAR(s.minor_extent_m, 2 * kTaskHalf.y(), kSizeTolerance);
  EXPECT_EQ(s.fpfh_histogram.size(), 33u);
  double sum = 0.0;
  for (double x : s.color_histogram) sum += x;
  EXPECT_NEAR(sum, 1.0, 1e-9);
}

TEST_F(ClusterSegmenterTest, PicksTheTaskObjectAmongDistractors) {
  SynthScene live = BaseScene();
  live.boxes = {
      ColoredBox(kOtherColor, kTaskHalf, -0.15, 0.18, 0.0),                   // same size, green
      ColoredBox(kTaskColor, kTaskHalf * 1.6, -0.12, -0.2, 0.5),              // same colour, big
      ColoredBox(kTaskColor, kTaskHalf, 0.1, 0.05, 0.3 + 0.9),                // the task object
      ColoredBox(cv::Vec3b(230, 230, 230), Eigen::Vector3d(0.2, 0.02, 0.01),  // a flat bar
                 0.25, -0.2, 0.2)};
  cv::Mat labels;
  const camera::RgbdFrame frame = Render(live, &labels, 2);
  ClusterSegmenter seg(demo_frame_, demo_mask_);
  const SegmentationResult r = seg.Segment(frame);
  ASSERT_TRUE(r.ok()) << r.message;
  const double iou = IoU(r.mask, LabelMask(labels, 2));
  std::printf("task box among distractors: IoU %.3f, score %.3f, runner-up %.3f\n", iou, r.score,
              r.runner_up_score);
  EXPECT_EQ(r.num_clusters, 4);
  EXPECT_GT(iou, kMinIoU);
  // The task object wins clearly: colour alone separates it from the green box, size from the
  // big red one (measured score 0.986, runner-up 0.728: the big red box).
  constexpr double kMinMargin = 0.15;
  EXPECT_GT(r.score - r.runner_up_score, kMinMargin);
  EXPECT_GT(r.timings.total_ms, 0.0);
}

// A cluster outside the size gate whose colours match the demo object's (the task object
// merged with its support, or half hidden) is carried as a colour-rescue alternative after the
// gated candidates, for registration to check; without the rescue it is dropped.
TEST_F(ClusterSegmenterTest, ColourRescueCarriesAMatchingClusterOutsideTheSizeGate) {
  SynthScene live = BaseScene();
  live.boxes = {ColoredBox(cv::Vec3b(170, 70, 60), kTaskHalf, 0.1, 0.12, 0.3),  // look-alike
                ColoredBox(kTaskColor, kTaskHalf * 2.5, -0.12, -0.15, 0.5)};     // too big
  cv::Mat labels;
  const camera::RgbdFrame frame = Render(live, &labels, 4);
  ClusterSegmenter seg(demo_frame_, demo_mask_);
  const SegmentationResult r = seg.Segment(frame);
  ASSERT_TRUE(r.ok()) << r.message;
  EXPECT_GT(IoU(r.mask, LabelMask(labels, 0)), kMinIoU) << "the look-alike is the best";
  ASSERT_EQ(r.alternatives.size(), 1u);
  const SegmentationAlternative& rescue = r.alternatives.front();
  EXPECT_TRUE(rescue.color_rescue);
  const ClusterCandidate& c = r.candidates[static_cast<std::size_t>(rescue.candidate)];
  EXPECT_EQ(c.rejected_by, "size");
  EXPECT_GE(c.color_similarity, seg.options().color_rescue_min_similarity);
  EXPECT_GT(IoU(rescue.mask, LabelMask(labels, 1)), kMinIoU);
  std::printf("colour rescue: best (look-alike) score %.3f; rescued cluster colour %.3f\n",
              r.score, c.color_similarity);

  ClusterSegmenterOptions no_rescue;
  no_rescue.color_rescue_min_similarity = 0.0;
  const SegmentationResult without = ClusterSegmenter(demo_frame_, demo_mask_, no_rescue).Segment(frame);
  ASSERT_TRUE(without.ok()) << without.message;
  EXPECT_TRUE(without.alternatives.empty());
}

// With no gated candidate reaching min_score (a plain object: its look-alike has another
// colour), a cluster of the demo object's colours that the size gate refused for being too
// small (the object half hidden) becomes the best, flagged, for registration to verify. One
// that is too big does not (what hides an object makes it smaller):
// OnlyOtherObjectsIsNoMatchingCluster.
TEST_F(ClusterSegmenterTest, ColourRescueIsTheBestWhenNothingPassesAndItIsNotTooBig) {
  SynthScene live = BaseScene();
  const Eigen::Vector3d half_hidden(kTaskHalf.x() * 0.3, kTaskHalf.y(), kTaskHalf.z());
  live.boxes = {ColoredBox(kOtherColor, kTaskHalf, 0.1, 0.12, 0.3),  // right size, other colour
                ColoredBox(kTaskColor, half_hidden, -0.12, -0.15, 0.5)};
  cv::Mat labels;
  const camera::RgbdFrame frame = Render(live, &labels, 4);
  ClusterSegmenter seg(demo_frame_, demo_mask_);
  const SegmentationResult r = seg.Segment(frame);
  ASSERT_TRUE(r.ok()) << r.message;
  EXPECT_TRUE(r.best_color_rescue);
  ASSERT_GE(r.best_candidate, 0);
  const ClusterCandidate& c = r.candidates[static_cast<std::size_t>(r.best_candidate)];
  EXPECT_EQ(c.rejected_by, "size");
  EXPECT_GT(IoU(r.mask, LabelMask(labels, 1)), kMinIoU);
  EXPECT_NE(r.message.find("taken for its colour"), std::string::npos) << r.message;
  EXPECT_NE(r.message.find("min_score"), std::string::npos) << r.message;

  ClusterSegmenterOptions no_rescue;
  no_rescue.color_rescue_min_similarity = 0.0;
  const SegmentationResult without =
      ClusterSegmenter(demo_frame_, demo_mask_, no_rescue).Segment(frame);
  EXPECT_EQ(without.status, SegmentationStatus::kNoMatchingCluster) << without.message;
  EXPECT_FALSE(without.best_color_rescue);
}

TEST_F(ClusterSegmenterTest, AmbiguousWhenTwoCopiesAreVisible) {
  SynthScene live = BaseScene();
  live.boxes = {ColoredBox(kTaskColor, kTaskHalf, 0.1, 0.12, 0.3),
                ColoredBox(kTaskColor, kTaskHalf, -0.1, -0.12, 0.3)};
  const camera::RgbdFrame frame = Render(live, nullptr, 3);
  ClusterSegmenterOptions o;
  o.min_score_margin = 0.1;
  ClusterSegmenter seg(demo_frame_, demo_mask_, o);
  const SegmentationResult r = seg.Segment(frame);
  EXPECT_EQ(r.status, SegmentationStatus::kAmbiguous) << r.message;
  EXPECT_GT(r.runner_up_score, 0.8);
  // Without a margin the caller gets the best copy and reads the runner-up score itself.
  ClusterSegmenter permissive(demo_frame_, demo_mask_);
  const SegmentationResult p = permissive.Segment(frame);
  EXPECT_TRUE(p.ok()) << p.message;
  EXPECT_GT(p.runner_up_score, 0.8);
}

TEST_F(ClusterSegmenterTest, SplitsTheTaskObjectFromATouchingObjectByColour) {
  // The task box 2 mm from a longer green box: one cluster above the table, 2.7x the demo
  // object's length, which the size gate refuses; split_by_color recovers the red part.
  SynthScene live = BaseScene();
  live.boxes = {ColoredBox(kTaskColor, kTaskHalf, 0.0, 0.0, 0.0),
                ColoredBox(kOtherColor, Eigen::Vector3d(0.1, 0.05, 0.025), 0.06 + 0.1 + 0.002,
                           0.0, 0.0)};
  cv::Mat labels;
  const camera::RgbdFrame frame = Render(live, &labels, 4);
  ClusterSegmenterOptions off;
  off.split_by_color = false;
  const SegmentationResult merged = ClusterSegmenter(demo_frame_, demo_mask_, off).Segment(frame);
  ASSERT_EQ(merged.num_clusters, 1) << "the two boxes must touch for this test";
  EXPECT_FALSE(merged.ok()) << "without the split the merged cluster was accepted";
  const SegmentationResult r = ClusterSegmenter(demo_frame_, demo_mask_).Segment(frame);
  ASSERT_TRUE(r.ok()) << r.message;
  const ClusterCandidate& best = r.candidates[static_cast<std::size_t>(r.best_candidate)];
  EXPECT_EQ(best.parent, 0);
  EXPECT_DOUBLE_EQ(best.support_tilt_rad, 0.0);
  const double iou = IoU(r.mask, LabelMask(labels, 0));
  std::printf("task box split by colour from a touching box: IoU %.3f, score %.3f\n", iou,
              r.score);
  EXPECT_GT(iou, kMinIoU);
}

TEST_F(ClusterSegmenterTest, AColourSplitOfTheTaskObjectAloneAddsNothing) {
  // Every colour bin of the task box alone weighs ~1: no part is split off it, even when it is
  // larger than the demo's (a candidate that equals its parent would only be scored twice).
  SynthScene live = BaseScene();
  live.boxes = {ColoredBox(kTaskColor, kTaskHalf * 1.5, 0.0, 0.0, 0.2)};
  const SegmentationResult r =
      ClusterSegmenter(demo_frame_, demo_mask_).Segment(Render(live, nullptr, 5));
  ASSERT_EQ(r.num_clusters, 1);
  for (const ClusterCandidate& c : r.candidates) EXPECT_EQ(c.parent, -1);
}

TEST_F(ClusterSegmenterTest, EmptyTableIsObjectNotVisible) {
  SynthScene live = BaseScene();
  const SegmentationResult r =
      ClusterSegmenter(demo_frame_, demo_mask_).Segment(Render(live, nullptr));
  EXPECT_EQ(r.status, SegmentationStatus::kObjectNotVisible) << r.message;
  EXPECT_TRUE(r.mask.empty());
}

TEST_F(ClusterSegmenterTest, OnlyOtherObjectsIsNoMatchingCluster) {
  SynthScene live = BaseScene();
  live.boxes = {ColoredBox(kOtherColor, kTaskHalf * 1.4, -0.1, 0.1, 0.0),
                ColoredBox(kTaskColor, kTaskHalf * 2.5, 0.1, -0.15, 0.0)};  // Size-gated.
  const SegmentationResult r =
      ClusterSegmenter(demo_frame_, demo_mask_).Segment(Render(live, nullptr));
  EXPECT_EQ(r.status, SegmentationStatus::kNoMatchingCluster) << r.message;
  EXPECT_TRUE(r.mask.empty());
  ASSERT_EQ(r.candidates.size(), 2u);
  EXPECT_EQ(r.candidates[0].rejected_by, "size");  // The big one is the larger cluster.
  EXPECT_FALSE(r.best_color_rescue);  // Coloured like the task object, but too big for it.
}

TEST_F(ClusterSegmenterTest, BadFramesAreInvalidInput) {
  ClusterSegmenter seg(demo_frame_, demo_mask_);
  camera::RgbdFrame wrong_type = camera::Clone(demo_frame_);
  demo_frame_.depth_m.convertTo(wrong_type.depth_m, CV_16UC1, 1000.0);  // Millimetres.
  EXPECT_EQ(seg.Segment(wrong_type).status, SegmentationStatus::kInvalidInput);

  camera::Intrinsics small = TestIntrinsics().Scaled(0.5);
  const SegmentationResult other_size = seg.Segment(camera::MakeFrame(small));
  EXPECT_EQ(other_size.status, SegmentationStatus::kInvalidInput);
  EXPECT_NE(other_size.message.find("demo frame was 640x480"), std::string::npos)
      << other_size.message;

  // All depth invalid: no table.
  EXPECT_EQ(seg.Segment(camera::MakeFrame(TestIntrinsics())).status,
            SegmentationStatus::kNoTablePlane);
}

TEST_F(ClusterSegmenterTest, BadDemoThrows) {
  EXPECT_THROW(ClusterSegmenter(demo_frame_, cv::Mat()), std::invalid_argument);
  const cv::Mat empty = cv::Mat::zeros(demo_mask_.size(), CV_8UC1);
  EXPECT_THROW(ClusterSegmenter(demo_frame_, empty), std::invalid_argument);
  // A mask on the table only: nothing above it.
  cv::Mat table = cv::Mat::zeros(demo_mask_.size(), CV_8UC1);
  table(cv::Rect(0, 400, 100, 60)).setTo(255);
  EXPECT_THROW(ClusterSegmenter(demo_frame_, table), std::invalid_argument);
  cv::Mat wrong_size;
  cv::resize(demo_mask_, wrong_size, cv::Size(320, 240));
  EXPECT_THROW(ClusterSegmenter(demo_frame_, wrong_size), std::invalid_argument);
}

TEST(ClusterSegmenterOptions, ValidateNamesTheField) {
  ClusterSegmenterOptions o;
  EXPECT_NO_THROW(o.Validate());
  o.stride_px = 0;
  try {
    o.Validate();
    FAIL() << "no throw";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("ClusterSegmenterOptions.stride_px"), std::string::npos);
  }
  o = ClusterSegmenterOptions();
  o.close_kernel_px = 4;
  EXPECT_THROW(o.Validate(), std::invalid_argument);
  o = ClusterSegmenterOptions();
  o.max_size_ratio = 0.5;
  EXPECT_THROW(o.Validate(), std::invalid_argument);
  o = ClusterSegmenterOptions();
  o.weight_color = o.weight_size = o.weight_shape = 0.0;
  EXPECT_THROW(o.Validate(), std::invalid_argument);
}

TEST(GivenMaskSegmenter, ReturnsTheMaskOrAStatus) {
  const camera::Intrinsics K = TestIntrinsics();
  const camera::RgbdFrame frame = camera::MakeFrame(K);
  cv::Mat mask = cv::Mat::zeros(K.height, K.width, CV_8UC1);
  mask(cv::Rect(10, 20, 30, 40)).setTo(255);
  GivenMaskSegmenter seg(mask);
  const SegmentationResult r = seg.Segment(frame);
  ASSERT_TRUE(r.ok()) << r.message;
  EXPECT_EQ(cv::countNonZero(r.mask != mask), 0);
  EXPECT_EQ(r.score, 1.0);

  seg.set_mask(cv::Mat::zeros(K.height, K.width, CV_8UC1));
  EXPECT_EQ(seg.Segment(frame).status, SegmentationStatus::kObjectNotVisible);
  seg.set_mask(cv::Mat::zeros(K.height / 2, K.width, CV_8UC1));
  EXPECT_EQ(seg.Segment(frame).status, SegmentationStatus::kInvalidInput);
  seg.set_mask(cv::Mat());
  EXPECT_EQ(seg.Segment(frame).status, SegmentationStatus::kInvalidInput);
  seg.set_mask(mask);
  camera::RgbdFrame bad = camera::Clone(frame);
  bad.depth_m = cv::Mat::zeros(K.height, K.width, CV_64FC1);
  EXPECT_EQ(seg.Segment(bad).status, SegmentationStatus::kInvalidInput);
}

}  // namespace
}  // namespace odil::perception
