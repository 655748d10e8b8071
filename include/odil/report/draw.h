#pragma once
// Drawing helpers for report images and video frames (OpenCV). Images are CV_8UC3 in RGB order
// (odil's convention, camera/image_io.h); colours are given as RGB too. Inputs are never
// modified: each function returns a new image. Bad inputs (wrong type, mismatched sizes) are
// programmer bugs and abort through ODIL_CHECK.

#include <opencv2/core.hpp>
#include <string>
#include <vector>

namespace odil::report {

/// `rgb` with the nonzero pixels of `mask` (CV_8UC1, same size) blended towards `tint_rgb` by
/// `alpha` (0..1) and the mask's outline drawn solid, so the segmented object stands out while
/// its texture stays visible.
cv::Mat OverlayMask(const cv::Mat& rgb, const cv::Mat& mask,
                    const cv::Scalar& tint_rgb = cv::Scalar(255, 0, 200), double alpha = 0.35);

struct MatchDrawOptions {
  /// Draw at most this many pairs (evenly subsampled): hundreds of lines hide the images.
  int max_lines = 150;
  int thickness_px = 1;
  /// Pixels between the two images.
  int gap_px = 8;
};

/// `left` and `right` side by side (top-aligned; the shorter one padded with black), with a line
/// from left_px[i] to right_px[i] (pixels of each image) for every pair, each pair in its own
/// colour. left_px and right_px must have the same length. Grey (CV_8UC1) inputs are converted.
cv::Mat DrawMatches(const cv::Mat& left, const cv::Mat& right,
                    const std::vector<cv::Point2f>& left_px,
                    const std::vector<cv::Point2f>& right_px, const MatchDrawOptions& options = {});

/// `live` with, for each pair, a dot where a matched point is in this image (live_px[i]) and a
/// line to where it was in the bottleneck image of the same camera (bottleneck_px[i]): what is
/// left to servo away on the wrist camera, the object's motion on the global one. At
/// convergence the lines shrink to dots. Drawn rows / 160 px thick, so that they stay visible
/// in a strip scaled to a third; at most max_lines pairs, evenly subsampled. The lists must
/// have the same length; a grey (CV_8UC1) image is converted.
cv::Mat DrawShifts(const cv::Mat& live, const std::vector<cv::Point2f>& live_px,
                   const std::vector<cv::Point2f>& bottleneck_px, int max_lines = 80);

/// `rgb` with `lines` of text (e.g. the stage name and the time) in the top-left corner on a
/// dark translucent box, scaled with the image height so it stays readable after downscaling.
/// ASCII only (OpenCV's Hershey fonts).
cv::Mat LabelImage(const cv::Mat& rgb, const std::vector<std::string>& lines);

/// `image` scaled to fit inside width x height keeping its aspect ratio, centred on black
/// (letterbox). An empty image gives a dark grey panel reading "no frame".
cv::Mat FitInto(const cv::Mat& image, int width, int height);

}  // namespace odil::report
