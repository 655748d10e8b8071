#include "odil/report/draw.h"

#include <gtest/gtest.h>

#include <opencv2/imgproc.hpp>

namespace odil::report {
namespace {

cv::Mat Grey(int rows, int cols, int value) {
  return cv::Mat(rows, cols, CV_8UC3, cv::Scalar(value, value, value));
}

TEST(OverlayMask, TintsOnlyTheMaskedPixels) {
  const cv::Mat rgb = Grey(120, 160, 100);
  cv::Mat mask = cv::Mat::zeros(rgb.size(), CV_8UC1);
  mask(cv::Rect(40, 30, 60, 50)).setTo(255);
  const cv::Scalar tint(255, 0, 200);
  const cv::Mat out = OverlayMask(rgb, mask, tint, 0.5);
  ASSERT_EQ(out.size(), rgb.size());
  ASSERT_EQ(out.type(), CV_8UC3);
  // Inside, away from the outline: half way to the tint.
  const cv::Vec3b inside = out.at<cv::Vec3b>(55, 70);
  EXPECT_NEAR(inside[0], (100 + 255) / 2, 1);
  EXPECT_NEAR(inside[1], 100 / 2, 1);
  EXPECT_NEAR(inside[2], (100 + 200) / 2, 1);
  // Far outside (beyond the outline's anti-aliasing): untouched.
  cv::Mat far_mask = cv::Mat::ones(rgb.size(), CV_8UC1) * 255;
  far_mask(cv::Rect(36, 26, 68, 58)).setTo(0);
  EXPECT_EQ(cv::norm(out, rgb, cv::NORM_INF, far_mask), 0.0);
  // The outline is the solid tint.
  EXPECT_EQ(out.at<cv::Vec3b>(30, 70), cv::Vec3b(255, 0, 200));
  // The input is not modified.
  EXPECT_EQ(rgb.at<cv::Vec3b>(55, 70), cv::Vec3b(100, 100, 100));
}

// Issue 23's key-frame strips: a dot where the point is now, a line to where it was.
TEST(DrawShifts, DrawsADotAtTheLivePixelAndALineToTheBottleneckPixel) {
  const cv::Mat live = Grey(160, 200, 0);
  const cv::Mat out = DrawShifts(live, {cv::Point2f(30, 80)}, {cv::Point2f(170, 80)});
  ASSERT_EQ(out.size(), live.size());
  ASSERT_EQ(out.type(), CV_8UC3);
  auto lit = [&](int x, int y) { return cv::norm(out.at<cv::Vec3b>(y, x)) > 100.0; };
  EXPECT_TRUE(lit(30, 80));   // The dot.
  EXPECT_TRUE(lit(100, 80));  // On the line.
  EXPECT_TRUE(lit(170, 80));  // Its end.
  EXPECT_FALSE(lit(100, 20));
  EXPECT_FALSE(lit(10, 80));  // Beyond the dot's radius (rows / 160 + 1 = 2 px).
  EXPECT_EQ(cv::countNonZero(live.reshape(1)), 0);  // The input is not modified.
  // The dot is bigger than the line is thick: the live end is told from the bottleneck end.
  const cv::Mat out_big =
      DrawShifts(Grey(480, 640, 0), {cv::Point2f(100, 240)}, {cv::Point2f(500, 240)});
  auto lit_big = [&](int x, int y) { return cv::norm(out_big.at<cv::Vec3b>(y, x)) > 100.0; };
  EXPECT_TRUE(lit_big(100, 243));   // 3 px below the dot's centre: inside the dot (r = 4).
  EXPECT_FALSE(lit_big(300, 243));  // 3 px below the line: outside it (3 px thick).
}

TEST(DrawShifts, DrawsAtMostMaxLinesPairs) {
  std::vector<cv::Point2f> live_px, bottleneck_px;
  for (int i = 0; i < 10; ++i) {
    live_px.emplace_back(10.0f + 20.0f * i, 20.0f);
    bottleneck_px.emplace_back(10.0f + 20.0f * i, 20.0f);
  }
  const cv::Mat out = DrawShifts(Grey(40, 220, 0), live_px, bottleneck_px, 5);
  int dots = 0;
  for (const cv::Point2f& p : live_px) dots += cv::norm(out.at<cv::Vec3b>(20, p.x)) > 100.0;
  EXPECT_EQ(dots, 5);
}

TEST(DrawMatches, PlacesImagesSideBySideAndJoinsPairs) {
  const cv::Mat left = Grey(100, 120, 0), right = Grey(80, 90, 0);
  MatchDrawOptions options;
  options.gap_px = 10;
  options.thickness_px = 1;
  const cv::Mat out = DrawMatches(left, right, {{20.0f, 50.0f}}, {{60.0f, 50.0f}}, options);
  ASSERT_EQ(out.rows, 100);
  ASSERT_EQ(out.cols, 120 + 10 + 90);
  // The line runs from x=20 in the left image to x=120+10+60=190 along row 50: every column
  // between the endpoint circles is lit on that row, and rows well away from it are not.
  for (int x = 30; x <= 180; x += 10) {
    EXPECT_GT(cv::norm(out.at<cv::Vec3b>(50, x)), 100.0) << "x " << x;
    EXPECT_EQ(cv::norm(out.at<cv::Vec3b>(20, x)), 0.0) << "x " << x;
  }
}

TEST(DrawMatches, SubsamplesToMaxLines) {
  const cv::Mat img = Grey(200, 200, 0);
  std::vector<cv::Point2f> a, b;
  for (int i = 0; i < 100; ++i) {
    a.emplace_back(100.0f, static_cast<float>(2 * i + 1));
    b.emplace_back(100.0f, static_cast<float>(2 * i + 1));
  }
  MatchDrawOptions options;
  options.gap_px = 0;
  options.max_lines = 10;
  const cv::Mat out = DrawMatches(img, img, a, b, options);
  // Horizontal lines at the drawn pairs' rows only: count the lit rows in the gap column.
  int lit_rows = 0;
  for (int y = 0; y < out.rows; ++y) {
    if (cv::norm(out.at<cv::Vec3b>(y, 200)) > 100.0) ++lit_rows;
  }
  EXPECT_GE(lit_rows, 10);
  EXPECT_LE(lit_rows, 20);  // Anti-aliasing may light the neighbouring row of each line.
}

TEST(LabelImage, DrawsInTheTopLeftCornerOnly) {
  const cv::Mat rgb = Grey(360, 640, 200);
  const cv::Mat out = LabelImage(rgb, {"stage 2", "t = 3.1 s"});
  ASSERT_EQ(out.size(), rgb.size());
  EXPECT_GT(cv::norm(out(cv::Rect(0, 0, 120, 60)), rgb(cv::Rect(0, 0, 120, 60)), cv::NORM_INF),
            50.0);
  EXPECT_EQ(
      cv::norm(out(cv::Rect(320, 180, 320, 180)), rgb(cv::Rect(320, 180, 320, 180)), cv::NORM_INF),
      0.0);
}

TEST(FitInto, KeepsAspectAndCentres) {
  const cv::Mat wide = Grey(100, 400, 255);
  const cv::Mat out = FitInto(wide, 200, 200);
  ASSERT_EQ(out.size(), cv::Size(200, 200));
  // 400x100 scaled by 0.5 is 200x50, centred: rows 75..124 white, the rest black.
  EXPECT_EQ(out.at<cv::Vec3b>(100, 100), cv::Vec3b(255, 255, 255));
  EXPECT_EQ(out.at<cv::Vec3b>(70, 100), cv::Vec3b(0, 0, 0));
  EXPECT_EQ(out.at<cv::Vec3b>(130, 100), cv::Vec3b(0, 0, 0));
  const cv::Mat none = FitInto(cv::Mat(), 64, 48);
  EXPECT_EQ(none.size(), cv::Size(64, 48));
  EXPECT_EQ(none.type(), CV_8UC3);
}

}  // namespace
}  // namespace odil::report
