#pragma once
// XFeat keypoints and descriptors (Potje et al., "XFeat: Accelerated Features for Lightweight
// Image Matching", CVPR 2024) behind the FeatureExtractor interface, for stage two and three
// (issue 8). The convolutional backbone runs through OpenCV DNN from the user's
// xfeat_backbone_640x640.onnx; everything after it (the keypoint head's cell softmax, NMS,
// scoring, top-k, descriptor sampling) is ours, following the paper and the authors' inference
// code, and is checked against the authors' end-to-end ONNX export (docs/learned-matcher.md).
//
// The backbone's outputs for an H x W input (H, W multiples of 8; the file is fixed at 640x640):
//   * descriptors M: 64 x H/8 x W/8 dense features (unnormalized);
//   * keypoint logits K: 65 x H/8 x W/8; per 8x8 cell, a softmax over 64 positions + 1
//     "dustbin" (no keypoint in this cell). Dropping the dustbin and laying the 64 probabilities
//     out as the cell's 8x8 pixels (channel 8a + b -> row a, column b) gives a full-resolution
//     keypoint heatmap;
//   * reliability R: 1 x H/8 x W/8 in (0, 1) (a sigmoid), how matchable each cell's descriptor is.
// Keypoints are the heatmap's 5x5 local maxima above 0.05, scored by heatmap (nearest) x
// reliability (bilinear) at the keypoint, the top_k best kept; descriptors are M sampled
// bicubically at the keypoint and L2-normalized. Sampling positions use the convention of the
// reference (grid_sample, align_corners = false, coordinates normalized by W - 1 and H - 1).
//
// Not rotation invariant (a learned CNN feature), unlike SIFT: see the paper's Table I and
// docs/learned-matcher.md for where SIFT stays better.

#include <memory>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "odil/perception/features.h"

namespace odil::perception {

/// File names the loaders look for in the user's weights directory.
inline constexpr const char* kXFeatBackboneFile = "xfeat_backbone_640x640.onnx";

/// Raw backbone outputs for one image (row-major C x rows x cols, as the network's NCHW blobs).
struct XFeatMaps {
  int rows = 0, cols = 0;          // Cell grid: input size / 8.
  std::vector<float> descriptors;  // 64 x rows x cols.
  std::vector<float> logits;       // 65 x rows x cols.
  std::vector<float> reliability;  // rows x cols.
  int input_rows() const { return 8 * rows; }
  int input_cols() const { return 8 * cols; }
  /// Checked: the three arrays have the sizes above.
  void CheckSizes() const;
};

struct XFeatDetectionOptions {
  // Keep at most this many keypoints, the highest scores. XFeat's default is 4096 for whole
  // images; stage two needs a few hundred on the object, and LighterGlue's cost grows with the
  // product of the two sets' sizes (~0.4 s CPU at 1024 x 1024, docs/learned-matcher.md). 1024 is
  // what the authors' end-to-end export keeps; lower it for speed.
  int top_k = 1024;
  // Heatmap probability a local maximum must exceed: the authors' 0.05 (a uniform cell would
  // give 1/65 ~ 0.015 per position).
  double detection_threshold = 0.05;
  // Non-maximum suppression window (pixels of the network input, odd): the authors' 5.
  int nms_kernel = 5;

  /// Throws std::invalid_argument naming the bad field.
  void Validate() const;
};

/// Keypoints in the network input's pixel grid.
struct XFeatKeypoints {
  std::vector<cv::Point> pixels;  // (x, y) = (column, row) of the network input.
  std::vector<float> scores;      // Heatmap x reliability, > 0, descending.
  cv::Mat descriptors;            // N x 64 CV_32F, unit L2 norm.
  std::size_t size() const { return pixels.size(); }
};

/// XFeat's keypoint extraction from backbone outputs (the authors' detectAndCompute after the
/// network). `valid`: empty, or CV_8UC1 of the network input's size; keypoints where it is zero
/// are dropped *before* the top-k, so the budget goes to the region of interest (with an empty
/// mask this is exactly the reference's behaviour). Checked: maps sizes, valid's type and size.
XFeatKeypoints ExtractXFeatKeypoints(const XFeatMaps& maps, const XFeatDetectionOptions& options,
                                     const cv::Mat& valid = cv::Mat());

struct XFeatOptions {
  XFeatDetectionOptions detection;
  // The image (or its crop) is resized by this factor before the network. Learned features are
  // not scale invariant, so the factor is fixed rather than fitted to each crop: the bottleneck
  // crop and the live image are then seen at the same scale. 0.75 puts an 848x480 wrist frame
  // (636x360) inside the network's 640x640 input, near the ~VGA resolution XFeat was trained at.
  // A crop whose scaled size would exceed the input is shrunk further to fit (stated in
  // docs/learned-matcher.md: scale then differs between images).
  double input_scale = 0.75;
  // Context (full-resolution pixels) kept around the ROI / mask bounding box when cropping: the
  // backbone's receptive field reaches ~3 cells (24 px at the network's scale) past a keypoint.
  int context_margin_px = 32;

  /// Throws std::invalid_argument naming the bad field.
  void Validate() const;
};

/// Timing of the last Extract call (ms, wall clock), for benchmarks.
struct XFeatTiming {
  double preprocess_ms = 0.0;  // Crop, resize, pad, tensor.
  double network_ms = 0.0;     // OpenCV DNN forward.
  double detection_ms = 0.0;   // ExtractXFeatKeypoints + mapping back.
};

/// XFeat as a FeatureExtractor. The image's crop (ROI / mask box + context) is resized by
/// input_scale, placed at the top-left of the 640x640 network input and the rest filled by
/// reflecting the image (a constant fill would put a strong edge, and spurious keypoints, at the
/// crop's border and bias the network's instance normalization); keypoints are kept only inside
/// the crop (and ROI / mask) and mapped back to full-resolution pixels with the pixel-centre
/// convention of features.h: u = (x + 0.5) / s - 0.5 + crop offset. KeyPoint::size is one cell
/// (8 / s px), response the score; descriptors N x 64 CV_32F (compare with L2 or dot product).
/// Not thread-safe (the DNN network has state).
class XFeatExtractor final : public FeatureExtractor {
 public:
  /// Loads `<weights_dir>/xfeat_backbone_640x640.onnx`. Throws std::invalid_argument naming the
  /// file if it is missing, not an ONNX model, or not the XFeat backbone (wrong input or outputs),
  /// or for invalid options.
  explicit XFeatExtractor(const std::string& weights_dir, const XFeatOptions& options = {});
  ~XFeatExtractor() override;

  std::string name() const override { return "xfeat"; }
  FeatureSet Extract(const cv::Mat& rgb, const cv::Mat& mask) override;
  FeatureSet ExtractInRoi(const cv::Mat& rgb, const cv::Rect& roi, const cv::Mat& mask) override;

  /// Runs the backbone on a network input tensor (1 x 3 x 640 x 640 CV_32F, values in [0, 1]).
  XFeatMaps RunBackbone(const cv::Mat& input_blob);
  /// The network input tensor for an image (CV_8UC3 RGB or CV_8UC1) that fits the input at
  /// `scale`: resized, placed top-left, reflected into the rest. Exposed for the reference test.
  cv::Mat MakeInputBlob(const cv::Mat& image, double scale) const;

  const XFeatOptions& options() const { return options_; }
  const XFeatTiming& last_timing() const { return timing_; }
  static constexpr int kInputSize = 640;  // The ONNX file's fixed input (pixels, square).

 private:
  struct Net;
  XFeatOptions options_;
  std::unique_ptr<Net> net_;
  XFeatTiming timing_;
};

/// Loads XFeat from the user's weights directory (see XFeatExtractor's constructor).
std::unique_ptr<XFeatExtractor> LoadXFeat(const std::string& weights_dir,
                                          const XFeatOptions& options = {});

}  // namespace odil::perception
