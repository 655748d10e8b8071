#include "odil/perception/features.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <numeric>
#include <opencv2/imgproc.hpp>
#include <sstream>
#include <stdexcept>

#include "odil/config/user_path.h"
#include "odil/perception/xfeat.h"
#include "odil/perception/xfeat_pipeline.h"

namespace odil::perception {
namespace {

// OpenCV's SIFT keypoint bias (pixels of the image it is given), see SiftExtractor.
constexpr float kSiftBiasPx = 0.25f;

[[noreturn]] void Throw(const char* field, const std::string& expected, double got) {
  std::ostringstream os;
  os << "FeatureOptions." << field << ": expected " << expected << ", got " << got;
  throw std::invalid_argument(os.str());
}

void CheckInputs(const cv::Mat& rgb, const cv::Mat& mask) {
  if (rgb.empty() || (rgb.type() != CV_8UC3 && rgb.type() != CV_8UC1)) {
    throw std::invalid_argument(
        "FeatureExtractor: image must be a non-empty CV_8UC3 (RGB) or CV_8UC1 image");
  }
  if (!mask.empty() && (mask.type() != CV_8UC1 || mask.size() != rgb.size())) {
    throw std::invalid_argument(
        "FeatureExtractor: mask must be empty or CV_8UC1 of the image size");
  }
}

// Keeps the `n` strongest keypoints (and their descriptor rows), ties broken by index so the
// result does not depend on the sort implementation.
void RetainStrongest(std::vector<cv::KeyPoint>& keypoints, cv::Mat& descriptors, int n) {
  if (static_cast<int>(keypoints.size()) <= n) return;
  std::vector<int> order(keypoints.size());
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(), [&](int a, int b) {
    return keypoints[static_cast<std::size_t>(a)].response >
           keypoints[static_cast<std::size_t>(b)].response;
  });
  order.resize(static_cast<std::size_t>(n));
  std::sort(order.begin(), order.end());  // Keep the detector's order among the survivors.
  std::vector<cv::KeyPoint> kept;
  kept.reserve(order.size());
  cv::Mat kept_desc(n, descriptors.cols, descriptors.type());
  for (int i = 0; i < n; ++i) {
    kept.push_back(keypoints[static_cast<std::size_t>(order[static_cast<std::size_t>(i)])]);
    descriptors.row(order[static_cast<std::size_t>(i)]).copyTo(kept_desc.row(i));
  }
  keypoints = std::move(kept);
  descriptors = kept_desc;
}

}  // namespace

int FeatureSet::norm_type() const {
  return descriptors.depth() == CV_8U ? cv::NORM_HAMMING : cv::NORM_L2;
}

void FeatureOptions::Validate() const {
  if (type != "sift" && type != "orb" && type != "akaze" && type != "xfeat") {
    throw std::invalid_argument(
        "FeatureOptions.type: expected \"sift\", \"orb\", \"akaze\" or \"xfeat\", got \"" + type +
        "\"");
  }
  if (type == "xfeat") {
    // Checked here, not only by the loader, so that a stage's options fail at load time with
    // the field to fix rather than when the estimator is built.
    if (weights_dir.empty()) {
      throw std::invalid_argument(
          "FeatureOptions.weights_dir: type \"xfeat\" needs the directory holding " +
          std::string(kXFeatBackboneFile) + " (the user's weights; none are shipped)");
    }
    const std::filesystem::path file = std::filesystem::path(weights_dir) / kXFeatBackboneFile;
    // The non-throwing check: a name too long for the system is an answer, not an exception.
    const std::string problem = config::RegularFileProblem(file);
    if (!problem.empty()) {
      throw std::invalid_argument(
          "FeatureOptions.weights_dir: " + config::ShownText(file.string()) + " " + problem +
          " (type \"xfeat\")");
    }
  }
  if (!(xfeat_input_scale > 0.0 && xfeat_input_scale <= 4.0)) {
    Throw("xfeat_input_scale", "in (0, 4]", xfeat_input_scale);
  }
  if (!(xfeat_detection_threshold >= 0.0 && xfeat_detection_threshold < 1.0)) {
    Throw("xfeat_detection_threshold", "in [0, 1)", xfeat_detection_threshold);
  }
  if (max_features < 1) Throw("max_features", ">= 1", max_features);
  if (!(downscale > 0.0 && downscale <= 1.0)) Throw("downscale", "in (0, 1]", downscale);
  if (context_margin_px < 0) Throw("context_margin_px", ">= 0 pixels", context_margin_px);
  if (sift_octave_layers < 1) Throw("sift_octave_layers", ">= 1", sift_octave_layers);
  if (!(sift_contrast_threshold > 0.0)) {
    Throw("sift_contrast_threshold", "> 0", sift_contrast_threshold);
  }
  if (!(sift_edge_threshold > 0.0)) Throw("sift_edge_threshold", "> 0", sift_edge_threshold);
  if (!(sift_sigma > 0.0)) Throw("sift_sigma", "> 0", sift_sigma);
  if (!(orb_scale_factor > 1.0)) Throw("orb_scale_factor", "> 1", orb_scale_factor);
  if (orb_levels < 1) Throw("orb_levels", ">= 1", orb_levels);
  if (orb_fast_threshold < 1) Throw("orb_fast_threshold", ">= 1", orb_fast_threshold);
  if (!(akaze_threshold > 0.0)) Throw("akaze_threshold", "> 0", akaze_threshold);
  if (akaze_octaves < 1) Throw("akaze_octaves", ">= 1", akaze_octaves);
  if (akaze_octave_layers < 1) Throw("akaze_octave_layers", ">= 1", akaze_octave_layers);
}

cv::Rect DilatedBoundingBox(const cv::Mat& mask, int margin_px) {
  if (mask.empty()) return cv::Rect();
  const cv::Rect box = cv::boundingRect(mask);
  if (box.empty()) return cv::Rect();
  const cv::Rect grown(box.x - margin_px, box.y - margin_px, box.width + 2 * margin_px,
                       box.height + 2 * margin_px);
  return grown & cv::Rect(0, 0, mask.cols, mask.rows);
}

FeatureSet FeatureExtractor::ExtractInRoi(const cv::Mat& rgb, const cv::Rect& roi,
                                          const cv::Mat& mask) {
  CheckInputs(rgb, mask);
  if (roi.empty()) return Extract(rgb, mask);
  cv::Mat roi_mask = cv::Mat::zeros(rgb.size(), CV_8UC1);
  roi_mask(roi & cv::Rect(0, 0, rgb.cols, rgb.rows)).setTo(255);
  if (!mask.empty()) cv::bitwise_and(roi_mask, mask, roi_mask);
  return Extract(rgb, roi_mask);
}

OpenCvFeatureExtractor::OpenCvFeatureExtractor(const FeatureOptions& options) : options_(options) {
  options_.Validate();
}

FeatureSet OpenCvFeatureExtractor::Extract(const cv::Mat& rgb, const cv::Mat& mask) {
  return ExtractInRoi(rgb, cv::Rect(), mask);
}

FeatureSet OpenCvFeatureExtractor::ExtractInRoi(const cv::Mat& rgb, const cv::Rect& roi,
                                                const cv::Mat& mask) {
  CheckInputs(rgb, mask);
  FeatureSet set;
  set.image_size = rgb.size();
  set.descriptors = cv::Mat(0, 0, CV_32F);

  // `region`: where keypoints may be; `crop`: what the detector sees (region plus context).
  const cv::Rect image(0, 0, rgb.cols, rgb.rows);
  cv::Rect region = roi.empty() ? image : (roi & image);
  if (!mask.empty()) region &= cv::boundingRect(mask);
  if (region.empty()) return set;
  const double s = options_.downscale;
  const int margin =
      std::max(options_.context_margin_px, static_cast<int>(std::ceil(DetectorBorderPx() / s)));
  const cv::Rect crop = cv::Rect(region.x - margin, region.y - margin, region.width + 2 * margin,
                                 region.height + 2 * margin) &
                        image;

  cv::Mat gray;
  if (rgb.channels() == 3) {
    cv::cvtColor(rgb(crop), gray, cv::COLOR_RGB2GRAY);
  } else {
    gray = rgb(crop);
  }
  cv::Mat crop_mask = mask.empty() ? cv::Mat() : mask(crop);
  if (s < 1.0) {
    // An explicit size makes cv::resize's scale exactly size ratio, which the mapping back below
    // inverts.
    const cv::Size small_size(std::max(1, static_cast<int>(std::lround(crop.width * s))),
                              std::max(1, static_cast<int>(std::lround(crop.height * s))));
    cv::Mat small;
    cv::resize(gray, small, small_size, 0.0, 0.0, cv::INTER_AREA);
    gray = small;
    if (!crop_mask.empty()) {
      cv::Mat small_mask;
      cv::resize(crop_mask, small_mask, gray.size(), 0, 0, cv::INTER_NEAREST);
      crop_mask = small_mask;
    }
  }
  if (gray.empty()) return set;

  std::vector<cv::KeyPoint> keypoints;
  cv::Mat descriptors;
  DetectAndCompute(gray, crop_mask, keypoints, descriptors);
  if (keypoints.empty() || descriptors.empty()) return set;

  // Back to full-resolution image coordinates: cv::resize maps u' = (u + 0.5) s - 0.5.
  const double sx = static_cast<double>(gray.cols) / crop.width;
  const double sy = static_cast<double>(gray.rows) / crop.height;
  std::vector<cv::KeyPoint> mapped;
  mapped.reserve(keypoints.size());
  std::vector<int> keep;
  keep.reserve(keypoints.size());
  for (std::size_t i = 0; i < keypoints.size(); ++i) {
    cv::KeyPoint kp = keypoints[i];
    kp.pt.x = static_cast<float>((kp.pt.x + 0.5) / sx - 0.5 + crop.x);
    kp.pt.y = static_cast<float>((kp.pt.y + 0.5) / sy - 0.5 + crop.y);
    kp.size = static_cast<float>(kp.size / std::sqrt(sx * sy));
    // Only keypoints in the region proper (the downscaled mask is approximate at its border:
    // re-check at full resolution).
    const int u = static_cast<int>(std::lround(kp.pt.x));
    const int v = static_cast<int>(std::lround(kp.pt.y));
    if (!region.contains(cv::Point(u, v))) continue;
    if (!mask.empty() && mask.at<std::uint8_t>(v, u) == 0) continue;
    mapped.push_back(kp);
    keep.push_back(static_cast<int>(i));
  }
  if (keep.size() != keypoints.size()) {
    cv::Mat kept(static_cast<int>(keep.size()), descriptors.cols, descriptors.type());
    for (std::size_t i = 0; i < keep.size(); ++i) {
      descriptors.row(keep[i]).copyTo(kept.row(static_cast<int>(i)));
    }
    descriptors = kept;
  }
  RetainStrongest(mapped, descriptors, options_.max_features);
  set.keypoints = std::move(mapped);
  set.descriptors = descriptors;
  return set;
}

SiftExtractor::SiftExtractor(const FeatureOptions& options) : OpenCvFeatureExtractor(options) {
  const FeatureOptions& o = this->options();
  sift_limited_ = cv::SIFT::create(o.max_features, o.sift_octave_layers, o.sift_contrast_threshold,
                                   o.sift_edge_threshold, o.sift_sigma);
  sift_unlimited_ = cv::SIFT::create(0, o.sift_octave_layers, o.sift_contrast_threshold,
                                     o.sift_edge_threshold, o.sift_sigma);
}

void SiftExtractor::DetectAndCompute(const cv::Mat& gray, const cv::Mat& mask,
                                     std::vector<cv::KeyPoint>& keypoints, cv::Mat& descriptors) {
  if (mask.empty()) {
    sift_limited_->detectAndCompute(gray, mask, keypoints, descriptors);
  } else {
    sift_unlimited_->detectAndCompute(gray, mask, keypoints, descriptors);
  }
  // OpenCV's SIFT doubles the image with INTER_LINEAR (pixel 2k of the doubled image sits at
  // k - 0.25 of the input) but maps keypoints back as x / 2, so every keypoint is reported
  // +0.25 px right of and below where it is (opencv/opencv#23123; measured +0.250 / +0.251 px on
  // Gaussian blobs with OpenCV 4.6, see features_test). Stage two lifts these pixels with depth,
  // so undo it; the blob test fails if a future OpenCV fixes the bias itself.
  for (cv::KeyPoint& kp : keypoints) {
    kp.pt.x -= kSiftBiasPx;
    kp.pt.y -= kSiftBiasPx;
  }
}

OrbExtractor::OrbExtractor(const FeatureOptions& options) : OpenCvFeatureExtractor(options) {
  const FeatureOptions& o = this->options();
  orb_ = cv::ORB::create(o.max_features, static_cast<float>(o.orb_scale_factor), o.orb_levels,
                         /*edgeThreshold=*/31, /*firstLevel=*/0, /*WTA_K=*/2, cv::ORB::HARRIS_SCORE,
                         /*patchSize=*/31, o.orb_fast_threshold);
}

void OrbExtractor::DetectAndCompute(const cv::Mat& gray, const cv::Mat& mask,
                                    std::vector<cv::KeyPoint>& keypoints, cv::Mat& descriptors) {
  orb_->detectAndCompute(gray, mask, keypoints, descriptors);  // An empty mask means none.
}

AkazeExtractor::AkazeExtractor(const FeatureOptions& options) : OpenCvFeatureExtractor(options) {
  const FeatureOptions& o = this->options();
  akaze_ =
      cv::AKAZE::create(cv::AKAZE::DESCRIPTOR_MLDB, 0, 3, static_cast<float>(o.akaze_threshold),
                        o.akaze_octaves, o.akaze_octave_layers);
}

void AkazeExtractor::DetectAndCompute(const cv::Mat& gray, const cv::Mat& mask,
                                      std::vector<cv::KeyPoint>& keypoints, cv::Mat& descriptors) {
  akaze_->detectAndCompute(gray, mask, keypoints, descriptors);
}

std::unique_ptr<FeatureExtractor> MakeFeatureExtractor(const FeatureOptions& options) {
  options.Validate();
  if (options.type == "sift") return std::make_unique<SiftExtractor>(options);
  if (options.type == "orb") return std::make_unique<OrbExtractor>(options);
  if (options.type == "xfeat") return LoadXFeat(options.weights_dir, XFeatOptionsFrom(options));
  return std::make_unique<AkazeExtractor>(options);  // Validate() admits only "akaze" here.
}

}  // namespace odil::perception
