#include "odil/servo/pixel_pairs.h"

#include <gtest/gtest.h>

#include <stdexcept>

#include "odil/camera/intrinsics.h"

namespace odil::servo {
namespace {

// A fronto-parallel plane at z = 0.5 m filling a 64 x 48 image, masked in a 20 x 10 block.
struct PlaneScene {
  camera::RgbdFrame frame;
  cv::Mat mask;
  PlaneScene() {
    frame = camera::MakeFrame(camera::Intrinsics::FromFovY(64, 48, 1.0));
    frame.depth_m.setTo(0.5);
    mask = cv::Mat::zeros(48, 64, CV_8UC1);
    mask(cv::Rect(20, 15, 20, 10)).setTo(255);
  }
};

TEST(RegistrationPixelPairs, IdentityPairsEachPixelWithItself) {
  const PlaneScene s;
  const PixelPairs pairs =
      RegistrationPixelPairs(s.frame, s.mask, geometry::Pose(), s.frame.intrinsics, 50);
  ASSERT_FALSE(pairs.empty());
  EXPECT_LE(pairs.size(), 50u);
  EXPECT_GE(pairs.size(), 25u);  // An even grid over 200 pixels gives about 50.
  for (std::size_t i = 0; i < pairs.size(); ++i) {
    EXPECT_NEAR(pairs.live_px[i].x, pairs.bottleneck_px[i].x, 1e-3);
    EXPECT_NEAR(pairs.live_px[i].y, pairs.bottleneck_px[i].y, 1e-3);
    EXPECT_NE(s.mask.at<std::uint8_t>(static_cast<int>(pairs.bottleneck_px[i].y),
                                      static_cast<int>(pairs.bottleneck_px[i].x)),
              0);
  }
}

// A move of t along the camera's x at depth z shifts every pixel by fx t / z.
TEST(RegistrationPixelPairs, ATranslationShiftsByFocalLengthTimesMoveOverDepth) {
  const PlaneScene s;
  const double t_m = 0.01;
  const PixelPairs pairs = RegistrationPixelPairs(
      s.frame, s.mask, geometry::Pose::FromTranslation({t_m, 0.0, 0.0}), s.frame.intrinsics);
  ASSERT_FALSE(pairs.empty());
  const double shift_px = s.frame.intrinsics.fx * t_m / 0.5;
  for (std::size_t i = 0; i < pairs.size(); ++i) {
    EXPECT_NEAR(pairs.live_px[i].x - pairs.bottleneck_px[i].x, shift_px, 1e-3);
    EXPECT_NEAR(pairs.live_px[i].y, pairs.bottleneck_px[i].y, 1e-3);
  }
}

TEST(RegistrationPixelPairs, LeavesOutInvalidDepthAndPointsOffTheImage) {
  PlaneScene s;
  s.frame.depth_m(cv::Rect(20, 15, 20, 10)).setTo(0.0);
  EXPECT_TRUE(
      RegistrationPixelPairs(s.frame, s.mask, geometry::Pose(), s.frame.intrinsics).empty());
  const PlaneScene far;
  EXPECT_TRUE(RegistrationPixelPairs(far.frame, far.mask,
                                     geometry::Pose::FromTranslation({1.0, 0.0, 0.0}),
                                     far.frame.intrinsics)
                  .empty());
  EXPECT_TRUE(RegistrationPixelPairs(far.frame, far.mask,
                                     geometry::Pose::FromTranslation({0.0, 0.0, -1.0}),
                                     far.frame.intrinsics)
                  .empty());
}

TEST(RegistrationPixelPairs, RefusesAMaskOfAnotherSize) {
  const PlaneScene s;
  EXPECT_THROW(RegistrationPixelPairs(s.frame, cv::Mat::zeros(10, 10, CV_8UC1), geometry::Pose(),
                                      s.frame.intrinsics),
               std::invalid_argument);
  EXPECT_THROW(RegistrationPixelPairs(s.frame, s.mask, geometry::Pose(), s.frame.intrinsics, 0),
               std::invalid_argument);
}

TEST(SubsamplePairs, KeepsAtMostMaxPairsSpreadOverTheLists) {
  std::vector<cv::Point2f> a, b;
  for (int i = 0; i < 100; ++i) {
    a.emplace_back(static_cast<float>(i), 0.0f);
    b.emplace_back(static_cast<float>(i), 1.0f);
  }
  const PixelPairs kept = SubsamplePairs(a, b, 10);
  ASSERT_EQ(kept.size(), 10u);
  for (std::size_t k = 0; k < kept.size(); ++k) {
    EXPECT_EQ(kept.bottleneck_px[k].x, 10.0f * static_cast<float>(k));
    EXPECT_EQ(kept.live_px[k].x, kept.bottleneck_px[k].x);  // Pairs stay together.
  }
  EXPECT_EQ(SubsamplePairs(a, b, 1000).size(), 100u);
  EXPECT_TRUE(SubsamplePairs({}, {}).empty());
  b.pop_back();
  EXPECT_THROW(SubsamplePairs(a, b), std::invalid_argument);
}

}  // namespace
}  // namespace odil::servo
