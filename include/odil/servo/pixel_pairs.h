#pragma once
// What a servo step matched, as pixel pairs of one camera: where a point is in the
// demonstration's bottleneck image and where the step puts it in the live frame. For reports
// (the key-frame strips draw them, docs/report.md); no controller decision reads them.

#include <opencv2/core.hpp>
#include <vector>

#include "odil/camera/rgbd_frame.h"
#include "odil/geometry/pose.h"

namespace odil::servo {

struct PixelPairs {
  std::vector<cv::Point2f> bottleneck_px;
  std::vector<cv::Point2f> live_px;  ///< Same length as bottleneck_px.
  bool empty() const { return bottleneck_px.empty(); }
  std::size_t size() const { return bottleneck_px.size(); }
};

/// The correspondences a global registration implies, for a fixed (eye-to-hand) camera: up to
/// max_pairs masked pixels of the demo frame with valid depth, on an even grid over the mask,
/// lifted into Cg, moved by dX_CgO (p_live_Cg = dX_CgO * p_demo_Cg, RegistrationResult) and
/// projected with live_intrinsics. Points that land behind the camera or off the live image are
/// left out. Empty when the mask selects no pixel with depth. Throws std::invalid_argument if
/// the mask is not CV_8UC1 of the demo frame's size or max_pairs < 1.
PixelPairs RegistrationPixelPairs(const camera::RgbdFrame& demo, const cv::Mat& demo_mask,
                                  const geometry::Pose& dX_CgO,
                                  const camera::Intrinsics& live_intrinsics, int max_pairs = 80);

/// At most max_pairs of the pairs (bottleneck_px[i], live_px[i]), evenly spread over the lists
/// (a report needs a few dozen; the estimators keep hundreds). Throws std::invalid_argument if
/// the lists differ in length or max_pairs < 1.
PixelPairs SubsamplePairs(const std::vector<cv::Point2f>& bottleneck_px,
                          const std::vector<cv::Point2f>& live_px, int max_pairs = 80);

}  // namespace odil::servo
