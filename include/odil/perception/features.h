#pragma once
// Local image features (keypoints + descriptors) for the wrist camera's stage-two matching
// (paper Section III-D: "sparse deep matching with SIFTGPU and LightGlue"). SIFT is the default:
// the paper's Table I found SIFT the most accurate detector for this setting because learned
// features are not rotation invariant. ORB and AKAZE are cheaper binary alternatives.
//
// Speed (issue goal: a stage-two estimate at 848x480 in under 33 ms on one core; full-frame SIFT
// alone costs more than that) comes from three levers, all in the caller's hands:
//   * a region of interest: only the pixels around the object are processed (ExtractInRoi, or a
//     mask whose dilated bounding box becomes the crop);
//   * FeatureOptions::downscale (default 0.5): detect on a resized image, keypoints mapped back
//     to full resolution (OpenCV's SIFT doubles its input first, so 0.5 costs about a quarter of
//     the pyramid and still finds features down to the sensor's pixel scale);
//   * computing the bottleneck image's features once (WristPoseEstimator caches them).
// docs/stage2.md lists measured timings.

#include <memory>
#include <opencv2/core.hpp>
#include <opencv2/features2d.hpp>
#include <string>
#include <vector>

namespace odil::perception {

/// Keypoints and their descriptors for one image.
struct FeatureSet {
  // Keypoints in the input image's full-resolution pixel coordinates ((u, v) = (column, row),
  // pixel centres at integers, as camera::Intrinsics), whatever crop or downscale was used;
  // size is the diameter of the meaningful neighbourhood in full-resolution pixels.
  std::vector<cv::KeyPoint> keypoints;
  // One row per keypoint: CV_32F for SIFT (compared with L2), CV_8U for the binary ORB and
  // AKAZE (MLDB) descriptors (compared with Hamming).
  cv::Mat descriptors;
  cv::Size image_size;  // Size of the image the features came from.

  std::size_t size() const { return keypoints.size(); }
  bool empty() const { return keypoints.empty(); }
  /// cv::NORM_L2 for float descriptors, cv::NORM_HAMMING for binary ones.
  int norm_type() const;
};

struct FeatureOptions {
  // Detector/descriptor (MakeFeatureExtractor): "sift", "orb", "akaze", or the learned "xfeat"
  // (XFeatExtractor, docs/learned-matcher.md; needs weights_dir). XFeat's descriptors pair with
  // the matchers "xfeat_mnn", "lighterglue" and "mnn_ratio"; SIFT/ORB/AKAZE's only with
  // "mnn_ratio" (ValidateFeatureMatcherPair in matcher.h).
  std::string type = "sift";
  // The user's directory holding the learned models' ONNX files (for "xfeat":
  // xfeat_backbone_640x640.onnx). Required for "xfeat", ignored otherwise. Weights are never
  // part of the repository nor downloaded (the CLI's --weights-dir).
  std::string weights_dir;
  // Keep at most this many keypoints, the strongest by detector response (XFeat: its top-k by
  // score). Matching cost grows with the product of the two sets' sizes (~3 ms for 500 x 500
  // SIFT on one core, ~11 ms for 1000 x 1000; LighterGlue ~0.1 s at 512 x 512 and ~0.4 s at
  // 1024 x 1024), and a few hundred good matches already pin a rigid pose down far below the
  // depth noise, so 500 is the default, for every type (a like-for-like budget in comparisons).
  int max_features = 500;
  // Detect on the image resized by this factor in (0, 1]; keypoints are mapped back to full
  // resolution. OpenCV's SIFT doubles its input first, so at 0.5 its finest scale is still the
  // sensor's pixel (σ = 1.6 px) and only the sub-pixel scales, where sensor noise dominates, are
  // lost; the 2x2 averaging also halves the noise. Measured on D405-noisy 848x480 frames
  // (docs/stage2.md): ~3x less CPU than 1.0 in a ROI (11 vs ~30 ms) and ~13x on the full frame
  // (23 vs ~300 ms: sensor noise makes full-resolution SIFT find far more candidate extrema),
  // at the same pose accuracy. Use 1.0 for objects that are small in the image.
  double downscale = 0.5;
  // Context (full-resolution pixels) kept around the region that may hold keypoints (the ROI
  // and/or the mask's bounding box) when cropping: keypoints near the region's edge then see the
  // pixels their descriptor needs, and detectors that ignore a border band (ORB: 31 px, at the
  // detection scale) do not lose the region's edge. The crop margin is the larger of this and
  // the detector's own border divided by `downscale` (XFeat: its backbone's ~24 px receptive
  // reach at the network's scale, divided by xfeat_input_scale). 16 px covers SIFT's window for
  // features up to ~4 px scale.
  int context_margin_px = 16;

  // SIFT (Lowe 2004; OpenCV's defaults, which are Lowe's values except the contrast threshold):
  int sift_octave_layers = 3;             // Scales per octave.
  double sift_contrast_threshold = 0.04;  // Rejects low-contrast extrema (OpenCV default).
  double sift_edge_threshold = 10.0;      // Rejects edge-like extrema (Lowe's r = 10).
  double sift_sigma = 1.6;                // Base blur (Lowe).

  // ORB (Rublee et al. 2011; OpenCV defaults):
  double orb_scale_factor = 1.2;  // Pyramid decimation ratio.
  int orb_levels = 8;             // Pyramid levels.
  int orb_fast_threshold = 20;    // FAST corner threshold (8-bit grey levels).

  // AKAZE (Alcantarilla et al. 2013; OpenCV defaults):
  double akaze_threshold = 0.001;  // Detector response threshold.
  int akaze_octaves = 4;
  int akaze_octave_layers = 4;

  // XFeat (Potje et al. 2024; XFeatOptions, whose defaults these are). `downscale` does not apply:
  // a learned detector is not scale invariant, so both images go through the network at this
  // one fixed scale; 0.75 fits a whole 848x480 frame into the 640x640 input.
  double xfeat_input_scale = 0.75;
  double xfeat_detection_threshold = 0.05;  // Heatmap probability of a keypoint (authors' 0.05).

  /// Throws std::invalid_argument naming the bad field (e.g. "FeatureOptions.downscale: ..."),
  /// including FeatureOptions.weights_dir when "xfeat" has no directory or the file is missing.
  void Validate() const;
};

/// A keypoint detector + descriptor. Not thread-safe (OpenCV detectors keep state); use one
/// instance per thread.
class FeatureExtractor {
 public:
  virtual ~FeatureExtractor() = default;

  /// "sift", "orb", "akaze", ...
  virtual std::string name() const = 0;

  /// Features of `rgb` (CV_8UC3 in RGB order, or CV_8UC1 grey). `mask`: empty = whole image,
  /// else CV_8UC1 of rgb's size; keypoints are kept only where it is nonzero (and the image is
  /// cropped to its bounding box plus some context first, which is where the speed-up comes
  /// from). An all-zero mask gives an empty set. Throws std::invalid_argument for a wrong image
  /// or mask type or size.
  virtual FeatureSet Extract(const cv::Mat& rgb, const cv::Mat& mask) = 0;

  /// As Extract, but keypoints only inside `roi` (clipped to the image; an empty rectangle means
  /// the whole image), and only pixels in or near it are processed. The default implementation
  /// masks `roi` and calls Extract.
  virtual FeatureSet ExtractInRoi(const cv::Mat& rgb, const cv::Rect& roi, const cv::Mat& mask);
};

/// Shared implementation for OpenCV's cv::Feature2D detectors: converts to grey, crops to the
/// ROI (and the mask's bounding box) plus context, resizes by options.downscale, runs the
/// detector, maps keypoints back to full resolution, drops those outside the ROI / mask and
/// keeps the max_features strongest. Without a mask the detector's own cap (SIFT's and ORB's
/// nfeatures) is applied before the ROI filter, so the context band shares the budget.
class OpenCvFeatureExtractor : public FeatureExtractor {
 public:
  FeatureSet Extract(const cv::Mat& rgb, const cv::Mat& mask) override;
  FeatureSet ExtractInRoi(const cv::Mat& rgb, const cv::Rect& roi, const cv::Mat& mask) override;
  const FeatureOptions& options() const { return options_; }

 protected:
  /// Throws std::invalid_argument if options are invalid.
  explicit OpenCvFeatureExtractor(const FeatureOptions& options);
  /// Detects and describes on the prepared grey image; `mask` is empty or of gray's size.
  virtual void DetectAndCompute(const cv::Mat& gray, const cv::Mat& mask,
                                std::vector<cv::KeyPoint>& keypoints, cv::Mat& descriptors) = 0;
  /// Width (pixels of the image given to DetectAndCompute) of the band along the image border
  /// in which the detector finds no keypoints.
  virtual int DetectorBorderPx() const = 0;

 private:
  FeatureOptions options_;
};

class SiftExtractor final : public OpenCvFeatureExtractor {
 public:
  explicit SiftExtractor(const FeatureOptions& options = {});
  std::string name() const override { return "sift"; }

 private:
  void DetectAndCompute(const cv::Mat& gray, const cv::Mat& mask,
                        std::vector<cv::KeyPoint>& keypoints, cv::Mat& descriptors) override;
  // OpenCV's SIFT_IMG_BORDER is 5 px; measured nearest keypoint to the border: 5.8 px.
  int DetectorBorderPx() const override { return 8; }
  // OpenCV's SIFT keeps its nfeatures strongest keypoints *before* applying the mask, so with a
  // mask it could return far fewer than max_features; the unlimited instance is used then.
  cv::Ptr<cv::SIFT> sift_limited_, sift_unlimited_;
};

class OrbExtractor final : public OpenCvFeatureExtractor {
 public:
  explicit OrbExtractor(const FeatureOptions& options = {});
  std::string name() const override { return "orb"; }

 private:
  void DetectAndCompute(const cv::Mat& gray, const cv::Mat& mask,
                        std::vector<cv::KeyPoint>& keypoints, cv::Mat& descriptors) override;
  // ORB's edgeThreshold (= patchSize = 31); measured nearest keypoint: 31.0 px.
  int DetectorBorderPx() const override { return 31; }
  cv::Ptr<cv::ORB> orb_;
};

class AkazeExtractor final : public OpenCvFeatureExtractor {
 public:
  explicit AkazeExtractor(const FeatureOptions& options = {});
  std::string name() const override { return "akaze"; }

 private:
  void DetectAndCompute(const cv::Mat& gray, const cv::Mat& mask,
                        std::vector<cv::KeyPoint>& keypoints, cv::Mat& descriptors) override;
  // AKAZE drops keypoints whose descriptor window leaves the image; measured nearest: 28.5 px.
  int DetectorBorderPx() const override { return 30; }
  cv::Ptr<cv::AKAZE> akaze_;
};

/// The extractor options.type names ("xfeat": LoadXFeat(options.weights_dir,
/// XFeatOptionsFrom(options)), xfeat_pipeline.h). Throws std::invalid_argument for an unknown
/// type (listing the known ones), invalid options, or a missing / wrong weights file (naming it).
std::unique_ptr<FeatureExtractor> MakeFeatureExtractor(const FeatureOptions& options = {});

/// The bounding box of the nonzero pixels of a CV_8UC1 mask grown by margin_px on every side and
/// clipped to the image; an empty rectangle if the mask is empty or all zero.
cv::Rect DilatedBoundingBox(const cv::Mat& mask, int margin_px);

}  // namespace odil::perception
