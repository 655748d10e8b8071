#include "odil/perception/wrist_pose_estimator.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <ctime>
#include <exception>
#include <limits>
#include <opencv2/imgproc.hpp>
#include <optional>
#include <sstream>
#include <stdexcept>

#include "odil/camera/intrinsics.h"
#include "odil/geometry/check.h"
#include "odil/geometry/so3.h"
#include "odil/perception/random_seed.h"

namespace odil::perception {
namespace {

using Clock = std::chrono::steady_clock;

// This thread's CPU time (ms).
double ThreadCpuMs() {
  timespec ts;
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return 1e3 * static_cast<double>(ts.tv_sec) + 1e-6 * static_cast<double>(ts.tv_nsec);
}

// Measures wall and thread CPU time from construction; Stop adds both to the given fields.
class Stopwatch {
 public:
  Stopwatch() : wall_(Clock::now()), cpu_(ThreadCpuMs()) {}
  void Stop(double* wall_ms, double* cpu_ms) const {
    *wall_ms += std::chrono::duration<double, std::milli>(Clock::now() - wall_).count();
    *cpu_ms += ThreadCpuMs() - cpu_;
  }

 private:
  Clock::time_point wall_;
  double cpu_;
};

[[noreturn]] void Throw(const char* field, const std::string& expected, double got) {
  std::ostringstream os;
  os << "WristPoseEstimatorOptions." << field << ": expected " << expected << ", got " << got;
  throw std::invalid_argument(os.str());
}

bool InMask(const cv::Mat& mask, const cv::Point2f& pt) {
  const int u = static_cast<int>(std::lround(pt.x)), v = static_cast<int>(std::lround(pt.y));
  return u >= 0 && v >= 0 && u < mask.cols && v < mask.rows && mask.at<std::uint8_t>(v, u) != 0;
}

cv::Rect Grow(const cv::Rect& r, int margin, const cv::Size& size) {
  return cv::Rect(r.x - margin, r.y - margin, r.width + 2 * margin, r.height + 2 * margin) &
         cv::Rect(0, 0, size.width, size.height);
}

}  // namespace

const char* ToString(WristEstimateStatus status) {
  switch (status) {
    case WristEstimateStatus::kOk:
      return "kOk";
    case WristEstimateStatus::kInvalidInput:
      return "kInvalidInput";
    case WristEstimateStatus::kTooFewMatches:
      return "kTooFewMatches";
    case WristEstimateStatus::kTooFewValidDepth:
      return "kTooFewValidDepth";
    case WristEstimateStatus::kRansacFailed:
      return "kRansacFailed";
    case WristEstimateStatus::kDegenerate:
      return "kDegenerate";
  }
  return "unknown";
}

void WristPoseEstimatorOptions::Validate() const {
  features.Validate();
  matcher.Validate();
  // A learned matcher reads only its own extractor's descriptors: refuse a wrong pair here,
  // before the first estimate, naming both fields.
  ValidateFeatureMatcherPair(features, matcher);
  ransac.Validate();
  if (min_matches < 3) Throw("min_matches", ">= 3 (a rigid fit needs 3 points)", min_matches);
  if (full_frame_max_features < 0) {
    Throw("full_frame_max_features", ">= 0", full_frame_max_features);
  }
  if (!(std::isfinite(min_depth_m) && min_depth_m > 0.0)) {
    Throw("min_depth_m", "finite and > 0 (m)", min_depth_m);
  }
  if (!(std::isfinite(max_depth_m) && max_depth_m > min_depth_m)) {
    Throw("max_depth_m", "finite and > min_depth_m (m)", max_depth_m);
  }
  if (!(std::isfinite(max_depth_jump_m) && max_depth_jump_m >= 0.0)) {
    Throw("max_depth_jump_m", "finite and >= 0 (m)", max_depth_jump_m);
  }
  if (!(std::isfinite(max_depth_jump_fraction) && max_depth_jump_fraction >= 0.0)) {
    Throw("max_depth_jump_fraction", "finite and >= 0", max_depth_jump_fraction);
  }
  if (bottleneck_roi_margin_px < 0) {
    Throw("bottleneck_roi_margin_px", ">= 0 pixels", bottleneck_roi_margin_px);
  }
  if (live_mask_margin_px < 0) Throw("live_mask_margin_px", ">= 0 pixels", live_mask_margin_px);
  if (live_roi_margin_px < 0) Throw("live_roi_margin_px", ">= 0 pixels", live_roi_margin_px);
  if (!(std::isfinite(covariance_min_sigma_m) && covariance_min_sigma_m >= 0.0)) {
    Throw("covariance_min_sigma_m", "finite and >= 0 (m)", covariance_min_sigma_m);
  }
}

bool LiftKeypoint(const camera::RgbdFrame& frame, double u, double v,
                  const WristPoseEstimatorOptions& options, Eigen::Vector3d* p_CQ) {
  const cv::Mat& depth = frame.depth_m;
  ODIL_CHECK(depth.type() == CV_32FC1, "LiftKeypoint: depth must be CV_32FC1");
  if (!(std::isfinite(u) && std::isfinite(v))) return false;
  const int u0 = static_cast<int>(std::lround(u)), v0 = static_cast<int>(std::lround(v));
  if (u0 < 1 || v0 < 1 || u0 > depth.cols - 2 || v0 > depth.rows - 2) return false;
  float z_min = std::numeric_limits<float>::infinity(), z_max = 0.0f;
  for (int dv = -1; dv <= 1; ++dv) {
    const float* row = depth.ptr<float>(v0 + dv);
    for (int du = -1; du <= 1; ++du) {
      const float z = row[u0 + du];
      if (!(std::isfinite(z) && z > 0.0f)) return false;  // Also rejects NaN.
      z_min = std::min(z_min, z);
      z_max = std::max(z_max, z);
    }
  }
  if (z_min < options.min_depth_m || z_max > options.max_depth_m) return false;
  const double z_center = depth.at<float>(v0, u0);
  const double jump =
      std::max(options.max_depth_jump_m, options.max_depth_jump_fraction * z_center);
  if (z_max - z_min > jump) return false;

  // Bilinear in inverse depth over the pixel cell holding (u, v); its 4 corners lie in the 3x3
  // neighbourhood checked above.
  const int x0 = std::clamp(static_cast<int>(std::floor(u)), u0 - 1, u0);
  const int y0 = std::clamp(static_cast<int>(std::floor(v)), v0 - 1, v0);
  const double fx = std::clamp(u - x0, 0.0, 1.0), fy = std::clamp(v - y0, 0.0, 1.0);
  const double i00 = 1.0 / depth.at<float>(y0, x0), i01 = 1.0 / depth.at<float>(y0, x0 + 1);
  const double i10 = 1.0 / depth.at<float>(y0 + 1, x0), i11 = 1.0 / depth.at<float>(y0 + 1, x0 + 1);
  const double inv_z =
      (1.0 - fy) * ((1.0 - fx) * i00 + fx * i01) + fy * ((1.0 - fx) * i10 + fx * i11);
  const double z = 1.0 / inv_z;
  if (!(std::isfinite(z) && z > 0.0)) return false;
  *p_CQ = camera::Lift(frame.intrinsics, u, v, z);
  return true;
}

WristPoseEstimator::WristPoseEstimator(const camera::RgbdFrame& bottleneck,
                                       const cv::Mat& bottleneck_mask,
                                       const WristPoseEstimatorOptions& options)
    : WristPoseEstimator(bottleneck, bottleneck_mask, options,
                         MakeFeatureExtractor(options.features), MakeMatcher(options.matcher)) {
  if (options.full_frame_max_features > options.features.max_features) {
    FeatureOptions full_frame = options.features;
    full_frame.max_features = options.full_frame_max_features;
    full_frame_extractor_ = MakeFeatureExtractor(full_frame);
  }
}

WristPoseEstimator::WristPoseEstimator(const camera::RgbdFrame& bottleneck,
                                       const cv::Mat& bottleneck_mask,
                                       const WristPoseEstimatorOptions& options,
                                       std::unique_ptr<FeatureExtractor> extractor,
                                       std::unique_ptr<Matcher> matcher)
    : options_(options), extractor_(std::move(extractor)), matcher_(std::move(matcher)) {
  UseOneLibraryThread();  // Deterministic OpenCV (random_seed.h).
  ODIL_CHECK(extractor_ != nullptr, "WristPoseEstimator: null feature extractor");
  ODIL_CHECK(matcher_ != nullptr, "WristPoseEstimator: null matcher");
  options_.Validate();
  std::string why;
  if (!camera::ValidateFrame(bottleneck, &why)) {
    throw std::invalid_argument("WristPoseEstimator: bottleneck frame: " + why);
  }
  if (!camera::ValidateMask(bottleneck_mask, bottleneck.intrinsics, &why)) {
    throw std::invalid_argument("WristPoseEstimator: bottleneck mask: " + why);
  }
  if (cv::countNonZero(bottleneck_mask) == 0) {
    throw std::invalid_argument("WristPoseEstimator: bottleneck mask has no object pixels");
  }
  // Own deep copies: the caller may reuse its buffers.
  bottleneck_ = camera::Clone(bottleneck);
  bottleneck_mask_ = bottleneck_mask.clone();

  const Clock::time_point t0 = Clock::now();
  const cv::Rect box = DilatedBoundingBox(bottleneck_mask_, options_.bottleneck_roi_margin_px);
  bottleneck_features_ = extractor_->ExtractInRoi(bottleneck_.rgb, box, cv::Mat());
  bottleneck_features_ms_ = std::chrono::duration<double, std::milli>(Clock::now() - t0).count();

  const std::size_t n = bottleneck_features_.size();
  bottleneck_in_mask_.assign(n, false);
  bottleneck_depth_ok_.assign(n, false);
  p_CwB_.assign(n, Eigen::Vector3d::Zero());
  for (std::size_t i = 0; i < n; ++i) {
    const cv::Point2f& pt = bottleneck_features_.keypoints[i].pt;
    bottleneck_in_mask_[i] = InMask(bottleneck_mask_, pt);
    bottleneck_depth_ok_[i] = LiftKeypoint(bottleneck_, pt.x, pt.y, options_, &p_CwB_[i]);
    if (bottleneck_in_mask_[i] && bottleneck_depth_ok_[i]) ++num_usable_bottleneck_;
  }
}

WristEstimate WristPoseEstimator::Estimate(const camera::RgbdFrame& live, const cv::Mat& live_mask,
                                           const cv::Rect& live_roi) {
  const Stopwatch total;
  WristEstimate est = EstimateOnce(live, live_mask, live_roi);
  if (!est.ok() && est.status != WristEstimateStatus::kInvalidInput && !live_roi.empty() &&
      options_.retry_full_frame_on_failure) {
    const WristEstimateTiming first = est.timing;
    est = EstimateOnce(live, live_mask, cv::Rect());
    est.retried_full_frame = true;
    WristEstimateTiming& t = est.timing;
    t.features_ms += first.features_ms;
    t.matching_ms += first.matching_ms;
    t.lifting_ms += first.lifting_ms;
    t.ransac_ms += first.ransac_ms;
    t.features_cpu_ms += first.features_cpu_ms;
    t.matching_cpu_ms += first.matching_cpu_ms;
    t.lifting_cpu_ms += first.lifting_cpu_ms;
    t.ransac_cpu_ms += first.ransac_cpu_ms;
  }
  est.timing.total_ms = 0.0;
  est.timing.total_cpu_ms = 0.0;
  total.Stop(&est.timing.total_ms, &est.timing.total_cpu_ms);
  return est;
}

WristEstimate WristPoseEstimator::EstimateOnce(const camera::RgbdFrame& live,
                                               const cv::Mat& live_mask, const cv::Rect& live_roi) {
  WristEstimate est;
  est.num_bottleneck_features = static_cast<int>(bottleneck_features_.size());
  auto fail = [&est](WristEstimateStatus status, const std::string& message) {
    est.status = status;
    est.message = message;
    return est;
  };

  // Input checks: everything that could make OpenCV or Lift abort.
  std::string why;
  if (!camera::ValidateFrame(live, &why)) {
    return fail(WristEstimateStatus::kInvalidInput, "live frame: " + why);
  }
  if (live.rgb.size() != bottleneck_.rgb.size()) {
    std::ostringstream os;
    os << "live frame is " << live.rgb.cols << "x" << live.rgb.rows << ", the bottleneck "
       << bottleneck_.rgb.cols << "x" << bottleneck_.rgb.rows;
    return fail(WristEstimateStatus::kInvalidInput, os.str());
  }
  const bool bidirectional = !live_mask.empty();
  if (bidirectional) {
    if (!camera::ValidateMask(live_mask, live.intrinsics, &why)) {
      return fail(WristEstimateStatus::kInvalidInput, "live mask: " + why);
    }
    if (cv::countNonZero(live_mask) == 0) {
      return fail(WristEstimateStatus::kInvalidInput, "live mask has no object pixels");
    }
  }
  const cv::Rect image(0, 0, live.rgb.cols, live.rgb.rows);
  cv::Rect region = image;
  if (!live_roi.empty()) {
    region &= live_roi;
    if (region.empty()) {
      return fail(WristEstimateStatus::kInvalidInput, "live ROI does not overlap the image");
    }
  }
  if (bidirectional) {
    region &= DilatedBoundingBox(live_mask, options_.live_mask_margin_px);
    if (region.empty()) {
      return fail(WristEstimateStatus::kInvalidInput, "live ROI and live mask do not overlap");
    }
  }

  // 1-2. Live features and matching. OpenCV throws cv::Exception (a std::exception) on
  // conditions the checks above should exclude; never let one escape the control loop.
  FeatureSet live_features;
  std::vector<Match> matches;
  try {
    const Stopwatch t_features;
    // The whole frame: a busy background must not take the object's share of the budget.
    FeatureExtractor& extractor =
        region == image && full_frame_extractor_ ? *full_frame_extractor_ : *extractor_;
    live_features = extractor.ExtractInRoi(live.rgb, region, cv::Mat());
    t_features.Stop(&est.timing.features_ms, &est.timing.features_cpu_ms);
    est.num_live_features = static_cast<int>(live_features.size());
    const Stopwatch t_matching;
    matches = matcher_->Match(bottleneck_features_, live_features);
    t_matching.Stop(&est.timing.matching_ms, &est.timing.matching_cpu_ms);
  } catch (const std::exception& e) {
    return fail(WristEstimateStatus::kInvalidInput,
                std::string("feature extraction / matching: ") + e.what());
  }
  est.num_raw_matches = static_cast<int>(matches.size());

  // 3. Unidirectional (bottleneck mask) and bi-directional (live mask) filtering; 4. lifting.
  const Stopwatch t_lift;
  std::vector<Eigen::Vector3d> p_CwB, p_Cw;
  std::vector<double> weights;
  std::vector<cv::Point2f> px_b, px_l;
  p_CwB.reserve(matches.size());
  p_Cw.reserve(matches.size());
  for (const Match& m : matches) {
    const std::size_t ib = static_cast<std::size_t>(m.index_a);
    const std::size_t il = static_cast<std::size_t>(m.index_b);
    if (ib >= bottleneck_features_.size() || il >= live_features.size()) {
      return fail(WristEstimateStatus::kInvalidInput, "matcher returned an out-of-range index");
    }
    if (!bottleneck_in_mask_[ib]) continue;
    ++est.num_unidirectional;
    const cv::Point2f& pt_l = live_features.keypoints[il].pt;
    if (bidirectional && !InMask(live_mask, pt_l)) continue;
    ++est.num_bidirectional;
    if (!bottleneck_depth_ok_[ib]) continue;
    Eigen::Vector3d p;
    if (!LiftKeypoint(live, pt_l.x, pt_l.y, options_, &p)) continue;
    p_CwB.push_back(p_CwB_[ib]);
    p_Cw.push_back(p);
    weights.push_back(options_.use_weights ? static_cast<double>(m.score) : 1.0);
    px_b.push_back(bottleneck_features_.keypoints[ib].pt);
    px_l.push_back(pt_l);
  }
  est.num_valid_depth = static_cast<int>(p_Cw.size());
  t_lift.Stop(&est.timing.lifting_ms, &est.timing.lifting_cpu_ms);
  if (est.num_bidirectional < options_.min_matches) {
    std::ostringstream os;
    os << est.num_bidirectional << " matches on the object (" << est.num_raw_matches << " raw, "
       << est.num_unidirectional << " in the bottleneck mask), need " << options_.min_matches;
    return fail(WristEstimateStatus::kTooFewMatches, os.str());
  }
  if (est.num_valid_depth < options_.min_matches) {
    std::ostringstream os;
    os << est.num_valid_depth << " of " << est.num_bidirectional
       << " object matches have valid depth in both images, need " << options_.min_matches;
    // A depth image with no valid pixel at all is a sensor condition, not a matching problem:
    // say so (issue 23; NaN compares false, so only finite positive depths count).
    const cv::Mat valid = live.depth_m > 0.0f;
    if (cv::countNonZero(valid) == 0) {
      os << "; the live wrist depth image has no valid pixel (all 0 or NaN): the camera is "
            "closer than its minimum range to what it sees, or its depth stream failed";
    }
    return fail(WristEstimateStatus::kTooFewValidDepth, os.str());
  }

  // 5-6. Pose and covariance.
  const Stopwatch t_fit;
  std::vector<int> inliers;
  geometry::Pose delta;
  if (options_.use_ransac) {
    geometry::RansacOptions ro = options_.ransac;
    ro.use_weights = options_.use_weights;
    const geometry::RansacResult r = geometry::RansacKabsch(p_CwB, p_Cw, weights, ro);
    est.ransac_iterations = r.iterations;
    if (!r.ok()) {
      t_fit.Stop(&est.timing.ransac_ms, &est.timing.ransac_cpu_ms);
      std::ostringstream os;
      os << "RANSAC: " << geometry::ToString(r.status) << " among " << est.num_valid_depth
         << " lifted matches (need " << ro.min_inliers << " inliers within "
         << ro.inlier_threshold_m * 1e3 << " mm)";
      return fail(WristEstimateStatus::kRansacFailed, os.str());
    }
    delta = r.X_BA;
    inliers = r.inliers;
  } else {
    const std::optional<geometry::Pose> X = geometry::WeightedKabsch(p_CwB, p_Cw, weights);
    if (!X) {
      t_fit.Stop(&est.timing.ransac_ms, &est.timing.ransac_cpu_ms);
      return fail(WristEstimateStatus::kDegenerate,
                  "Kabsch: the lifted matches are degenerate (collinear)");
    }
    delta = *X;
    inliers.reserve(p_Cw.size());
    for (std::size_t i = 0; i < p_Cw.size(); ++i) inliers.push_back(static_cast<int>(i));
  }
  std::vector<Eigen::Vector3d> a, b;
  std::vector<double> w;
  a.reserve(inliers.size());
  b.reserve(inliers.size());
  w.reserve(inliers.size());
  for (const int i : inliers) {
    const std::size_t k = static_cast<std::size_t>(i);
    a.push_back(p_CwB[k]);
    b.push_back(p_Cw[k]);
    w.push_back(weights[k]);
    est.inlier_pixels_bottleneck.push_back(px_b[k]);
    est.inlier_pixels_live.push_back(px_l[k]);
  }
  const std::optional<geometry::Matrix6d> cov =
      geometry::KabschCovariance(delta, a, b, w, options_.covariance_min_sigma_m);
  t_fit.Stop(&est.timing.ransac_ms, &est.timing.ransac_cpu_ms);
  if (!cov) {
    est.inlier_pixels_bottleneck.clear();
    est.inlier_pixels_live.clear();
    return fail(WristEstimateStatus::kDegenerate, "the inliers do not determine a unique pose");
  }

  est.status = WristEstimateStatus::kOk;
  est.X_CwCwB = delta;
  est.covariance = *cov;
  est.num_inliers = static_cast<int>(inliers.size());
  est.inlier_rmse_m = geometry::WeightedRmse(delta, a, b, w);
  est.live_object_roi =
      Grow(cv::boundingRect(est.inlier_pixels_live), options_.live_roi_margin_px, live.rgb.size());
  return est;
}

geometry::Pose BottleneckFromWristEstimate(const geometry::Pose& X_RE, const geometry::Pose& X_ECw,
                                           const geometry::Pose& X_CwCwB) {
  // Eq. (3): X_RCwB = X_RE X_ECw δ is where the wrist camera must be; the EE follows rigidly.
  return X_RE * X_ECw * X_CwCwB * X_ECw.inverse();
}

geometry::Matrix6d BottleneckCovarianceFromWristEstimate(const geometry::Pose& X_RE,
                                                         const geometry::Pose& X_ECw,
                                                         const geometry::Pose& X_CwCwB,
                                                         const geometry::Matrix6d& cov_CwCwB) {
  // X_RBt = A δ B. A left perturbation δ' = (Exp(Δθ) R_δ, t_δ + Δt) gives
  // R' = Exp(R_A Δθ) R_X and t' = t_X + R_A (Δt + (Exp(Δθ) - I) R_δ t_B).
  const geometry::Pose A = X_RE * X_ECw;
  const Eigen::Matrix3d R_A = A.rotation_matrix();
  const Eigen::Vector3d b = X_CwCwB.rotation() * X_ECw.inverse().translation();
  geometry::Matrix6d J = geometry::Matrix6d::Zero();
  J.topLeftCorner<3, 3>() = R_A;
  J.topRightCorner<3, 3>() = -R_A * geometry::Skew(b);
  J.bottomRightCorner<3, 3>() = R_A;
  const geometry::Matrix6d cov = J * cov_CwCwB * J.transpose();
  return 0.5 * (cov + cov.transpose());
}

}  // namespace odil::perception
