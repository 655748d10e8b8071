#include "odil/report/draw.h"

#include <algorithm>
#include <cmath>
#include <opencv2/imgproc.hpp>

#include "odil/geometry/check.h"

namespace odil::report {
namespace {

cv::Mat ToRgb(const cv::Mat& image) {
  ODIL_CHECK(image.type() == CV_8UC3 || image.type() == CV_8UC1,
             "report drawing needs CV_8UC3 (RGB) or CV_8UC1 images");
  if (image.type() == CV_8UC3) return image.clone();
  cv::Mat rgb;
  cv::cvtColor(image, rgb, cv::COLOR_GRAY2RGB);
  return rgb;
}

// Distinct, saturated colours by golden-angle hue steps, so neighbouring matches differ.
cv::Scalar PairColor(std::size_t i) {
  const double hue = std::fmod(static_cast<double>(i) * 137.508, 360.0);
  cv::Mat hsv(1, 1, CV_8UC3, cv::Scalar(hue / 2.0, 220, 255));  // OpenCV 8-bit hue is 0..180.
  cv::Mat rgb;
  cv::cvtColor(hsv, rgb, cv::COLOR_HSV2RGB);
  const cv::Vec3b c = rgb.at<cv::Vec3b>(0, 0);
  return cv::Scalar(c[0], c[1], c[2]);
}

}  // namespace

cv::Mat OverlayMask(const cv::Mat& rgb, const cv::Mat& mask, const cv::Scalar& tint_rgb,
                    double alpha) {
  ODIL_CHECK(mask.type() == CV_8UC1, "OverlayMask needs a CV_8UC1 mask");
  ODIL_CHECK(mask.size() == rgb.size(), "OverlayMask: mask and image sizes differ");
  ODIL_CHECK(alpha >= 0.0 && alpha <= 1.0, "OverlayMask: alpha must be in [0, 1]");
  cv::Mat out = ToRgb(rgb);
  cv::Mat tinted;
  cv::addWeighted(out, 1.0 - alpha, cv::Mat(out.size(), CV_8UC3, tint_rgb), alpha, 0.0, tinted);
  const cv::Mat on = mask != 0;
  tinted.copyTo(out, on);
  std::vector<std::vector<cv::Point>> contours;
  cv::findContours(on, contours, cv::RETR_EXTERNAL, cv::CHAIN_APPROX_SIMPLE);
  const int thickness = std::max(1, out.rows / 360);
  cv::drawContours(out, contours, -1, tint_rgb, thickness, cv::LINE_8);  // Crisp, exact tint.
  return out;
}

cv::Mat DrawMatches(const cv::Mat& left, const cv::Mat& right,
                    const std::vector<cv::Point2f>& left_px,
                    const std::vector<cv::Point2f>& right_px, const MatchDrawOptions& options) {
  ODIL_CHECK(left_px.size() == right_px.size(), "DrawMatches: left_px and right_px differ in size");
  ODIL_CHECK(!left.empty() && !right.empty(), "DrawMatches: empty image");
  const cv::Mat a = ToRgb(left), b = ToRgb(right);
  const int gap = std::max(0, options.gap_px);
  cv::Mat out(std::max(a.rows, b.rows), a.cols + gap + b.cols, CV_8UC3, cv::Scalar(0, 0, 0));
  a.copyTo(out(cv::Rect(0, 0, a.cols, a.rows)));
  b.copyTo(out(cv::Rect(a.cols + gap, 0, b.cols, b.rows)));
  const std::size_t n = left_px.size();
  const std::size_t shown =
      std::min<std::size_t>(n, static_cast<std::size_t>(std::max(0, options.max_lines)));
  const cv::Point2f offset(static_cast<float>(a.cols + gap), 0.0f);
  const int radius = std::max(2, out.rows / 200);
  for (std::size_t k = 0; k < shown; ++k) {
    const std::size_t i = k * n / shown;  // Evenly spread over the list (it may be sorted).
    const cv::Scalar color = PairColor(i);
    const cv::Point2f p = left_px[i], q = right_px[i] + offset;
    cv::line(out, p, q, color, options.thickness_px, cv::LINE_AA);
    cv::circle(out, p, radius, color, options.thickness_px, cv::LINE_AA);
    cv::circle(out, q, radius, color, options.thickness_px, cv::LINE_AA);
  }
  return out;
}

cv::Mat DrawShifts(const cv::Mat& live, const std::vector<cv::Point2f>& live_px,
                   const std::vector<cv::Point2f>& bottleneck_px, int max_lines) {
  ODIL_CHECK(live_px.size() == bottleneck_px.size(),
             "DrawShifts: live_px and bottleneck_px differ in size");
  ODIL_CHECK(!live.empty(), "DrawShifts: empty image");
  cv::Mat out = ToRgb(live);
  const std::size_t n = live_px.size();
  const std::size_t shown =
      std::min<std::size_t>(n, static_cast<std::size_t>(std::max(0, max_lines)));
  const int thickness = std::max(1, out.rows / 160);
  for (std::size_t k = 0; k < shown; ++k) {
    const std::size_t i = k * n / shown;
    const cv::Scalar color = PairColor(i);
    cv::line(out, live_px[i], bottleneck_px[i], color, thickness, cv::LINE_AA);
    cv::circle(out, live_px[i], thickness + 1, color, cv::FILLED, cv::LINE_AA);
  }
  return out;
}

cv::Mat LabelImage(const cv::Mat& rgb, const std::vector<std::string>& lines) {
  cv::Mat out = ToRgb(rgb);
  if (lines.empty()) return out;
  // About 1/24 of the image height per line: legible in a 360 px video frame and a report.
  const double scale = std::max(0.4, out.rows / 720.0);
  const int thickness = std::max(1, static_cast<int>(std::lround(2 * scale)));
  const int font = cv::FONT_HERSHEY_SIMPLEX;
  int width = 0, line_h = 0, baseline = 0;
  for (const std::string& line : lines) {
    const cv::Size s = cv::getTextSize(line, font, scale, thickness, &baseline);
    width = std::max(width, s.width);
    line_h = std::max(line_h, s.height + baseline);
  }
  const int pad = static_cast<int>(std::lround(8 * scale));
  const int spacing = line_h + pad / 2;
  const cv::Rect box(0, 0, std::min(out.cols, width + 2 * pad),
                     std::min(out.rows, spacing * static_cast<int>(lines.size()) + pad));
  cv::Mat roi = out(box);
  cv::Mat dark(roi.size(), CV_8UC3, cv::Scalar(0, 0, 0));
  cv::addWeighted(roi, 0.4, dark, 0.6, 0.0, roi);
  for (std::size_t i = 0; i < lines.size(); ++i) {
    const cv::Point origin(pad, pad + static_cast<int>(i) * spacing + line_h - baseline);
    cv::putText(out, lines[i], origin, font, scale, cv::Scalar(255, 255, 255), thickness,
                cv::LINE_AA);
  }
  return out;
}

cv::Mat FitInto(const cv::Mat& image, int width, int height) {
  ODIL_CHECK(width > 0 && height > 0, "FitInto: the target size must be positive");
  if (image.empty()) {
    cv::Mat panel(height, width, CV_8UC3, cv::Scalar(40, 40, 40));
    const double scale = std::max(0.4, height / 720.0);
    const cv::Size s = cv::getTextSize("no frame", cv::FONT_HERSHEY_SIMPLEX, scale, 1, nullptr);
    cv::putText(panel, "no frame", cv::Point((width - s.width) / 2, (height + s.height) / 2),
                cv::FONT_HERSHEY_SIMPLEX, scale, cv::Scalar(180, 180, 180), 1, cv::LINE_AA);
    return panel;
  }
  const cv::Mat rgb = ToRgb(image);
  const double s =
      std::min(static_cast<double>(width) / rgb.cols, static_cast<double>(height) / rgb.rows);
  const int w = std::clamp(static_cast<int>(std::lround(rgb.cols * s)), 1, width);
  const int h = std::clamp(static_cast<int>(std::lround(rgb.rows * s)), 1, height);
  cv::Mat scaled;
  cv::resize(rgb, scaled, cv::Size(w, h), 0, 0, s < 1.0 ? cv::INTER_AREA : cv::INTER_LINEAR);
  cv::Mat out(height, width, CV_8UC3, cv::Scalar(0, 0, 0));
  scaled.copyTo(out(cv::Rect((width - w) / 2, (height - h) / 2, w, h)));
  return out;
}

}  // namespace odil::report
