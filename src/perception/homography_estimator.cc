#include "odil/perception/homography_estimator.h"

#include <Eigen/SVD>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <ctime>
#include <exception>
#include <numeric>
#include <optional>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>
#include <sstream>
#include <stdexcept>

#include "odil/camera/intrinsics.h"
#include "odil/geometry/check.h"
#include "odil/geometry/kabsch.h"
#include "odil/geometry/so3.h"
#include "odil/perception/random_seed.h"
#include "odil/perception/wrist_pose_estimator.h"

namespace odil::perception {
namespace {

using Clock = std::chrono::steady_clock;

double ThreadCpuMs() {
  timespec ts;
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return 1e3 * static_cast<double>(ts.tv_sec) + 1e-6 * static_cast<double>(ts.tv_nsec);
}

double MsSince(const Clock::time_point& t0) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
}

[[noreturn]] void Throw(const char* field, const std::string& expected, double got) {
  std::ostringstream os;
  os << "HomographyEstimatorOptions." << field << ": expected " << expected << ", got " << got;
  throw std::invalid_argument(os.str());
}

bool InMask(const cv::Mat& mask, const cv::Point2f& pt) {
  const int u = static_cast<int>(std::lround(pt.x)), v = static_cast<int>(std::lround(pt.y));
  return u >= 0 && v >= 0 && u < mask.cols && v < mask.rows && mask.at<std::uint8_t>(v, u) != 0;
}

// Pixel (u, v) -> normalized [x, y] with the frame's own intrinsics.
Eigen::Vector2d Normalize(const camera::Intrinsics& K, double u, double v) {
  return Eigen::Vector2d((u - K.cx) / K.fx, (v - K.cy) / K.fy);
}

cv::Point2d ToPixel(const camera::Intrinsics& K, const Eigen::Vector3d& m) {
  return cv::Point2d(K.fx * m.x() + K.cx, K.fy * m.y() + K.cy);
}

// The depth rules of stage two (LiftKeypoint) with this estimator's fields.
WristPoseEstimatorOptions DepthRules(const HomographyEstimatorOptions& o) {
  WristPoseEstimatorOptions w;
  w.min_depth_m = o.min_depth_m;
  w.max_depth_m = o.max_depth_m;
  w.max_depth_jump_m = o.max_depth_jump_m;
  w.max_depth_jump_fraction = o.max_depth_jump_fraction;
  return w;
}

// HomographyEstimate::theta_u_depth: Kabsch on the inlier pairs lifted with both depth images,
// then once more without the pairs whose residual exceeds the bound (depth edges, keypoints
// across a rim).
void RotationFromDepth(const std::vector<Eigen::Vector3d>& p_CwB,
                       const std::vector<Eigen::Vector3d>& p_Cw,
                       const HomographyEstimatorOptions& o, HomographyEstimate* est) {
  const int n = static_cast<int>(p_CwB.size());
  if (n < o.depth_rotation_min_pairs) return;
  std::vector<int> all(static_cast<std::size_t>(n));
  std::iota(all.begin(), all.end(), 0);
  const std::optional<geometry::Pose> first = geometry::WeightedKabschSubset(p_CwB, p_Cw, {}, all);
  if (!first) return;
  std::vector<int> kept;
  for (const int i : all) {
    const double r = (*first * p_CwB[i] - p_Cw[i]).norm();
    if (r <= o.depth_rotation_max_residual_m) kept.push_back(i);
  }
  if (static_cast<int>(kept.size()) < o.depth_rotation_min_pairs) return;
  const std::optional<geometry::Pose> X_CwCwB = geometry::WeightedKabschSubset(p_CwB, p_Cw, {}, kept);
  if (!X_CwCwB) return;
  double sum_sq = 0.0;
  for (const int i : kept) sum_sq += (*X_CwCwB * p_CwB[i] - p_Cw[i]).squaredNorm();
  est->depth_rotation_ok = true;
  est->theta_u_depth = geometry::LogSO3(X_CwCwB->rotation_matrix());
  est->num_depth_pairs = static_cast<int>(kept.size());
  est->depth_rms_m = std::sqrt(sum_sq / static_cast<double>(kept.size()));
}

double AngleBetweenUnit(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  return std::acos(std::clamp(a.normalized().dot(b.normalized()), -1.0, 1.0));
}

double RotationAngle(const Eigen::Matrix3d& A, const Eigen::Matrix3d& B) {
  return geometry::LogSO3(Eigen::Matrix3d(A * B.transpose())).norm();
}

// Unit normal (oriented away from the camera) of the plane through `points` (CwB), or zero if
// fewer than 3 or (nearly) collinear.
Eigen::Vector3d FitPlaneNormal(const std::vector<Eigen::Vector3d>& points) {
  if (points.size() < 3) return Eigen::Vector3d::Zero();
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
  for (const Eigen::Vector3d& p : points) centroid += p;
  centroid /= static_cast<double>(points.size());
  Eigen::Matrix3d scatter = Eigen::Matrix3d::Zero();
  for (const Eigen::Vector3d& p : points) scatter += (p - centroid) * (p - centroid).transpose();
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(scatter, Eigen::ComputeFullU);
  const Eigen::Vector3d s = svd.singularValues();
  // Collinear points leave the plane undetermined (second spread ~ 0).
  if (!(s(0) > 0.0) || s(1) < 1e-6 * s(0)) return Eigen::Vector3d::Zero();
  Eigen::Vector3d n = svd.matrixU().col(2);
  if (n.dot(centroid) < 0.0) n = -n;
  return n;
}

}  // namespace

const char* ToString(HomographyStatus status) {
  switch (status) {
    case HomographyStatus::kOk:
      return "kOk";
    case HomographyStatus::kBadInput:
      return "kBadInput";
    case HomographyStatus::kTooFewMatches:
      return "kTooFewMatches";
    case HomographyStatus::kHomographyFailed:
      return "kHomographyFailed";
    case HomographyStatus::kNoReferencePoint:
      return "kNoReferencePoint";
    case HomographyStatus::kNoAdmissibleSolution:
      return "kNoAdmissibleSolution";
  }
  return "unknown";
}

const char* ToString(DecompositionSelection selection) {
  switch (selection) {
    case DecompositionSelection::kNone:
      return "kNone";
    case DecompositionSelection::kSingle:
      return "kSingle";
    case DecompositionSelection::kTemporal:
      return "kTemporal";
    case DecompositionSelection::kDepthNormal:
      return "kDepthNormal";
    case DecompositionSelection::kSmallestRotation:
      return "kSmallestRotation";
  }
  return "unknown";
}

void HomographyEstimatorOptions::Validate() const {
  features.Validate();
  matcher.Validate();
  // A learned matcher reads only its own extractor's descriptors: refuse a wrong pair here,
  // before the first estimate, naming both fields.
  ValidateFeatureMatcherPair(features, matcher);
  if (min_matches < 4) Throw("min_matches", ">= 4 (a homography needs 4 points)", min_matches);
  if (min_inliers < 4 || min_inliers > min_matches) {
    Throw("min_inliers", "in [4, min_matches]", min_inliers);
  }
  if (!(std::isfinite(reprojection_threshold_px) && reprojection_threshold_px > 0.0)) {
    Throw("reprojection_threshold_px", "finite and > 0 (px)", reprojection_threshold_px);
  }
  if (!(confidence > 0.0 && confidence < 1.0)) Throw("confidence", "in (0, 1)", confidence);
  if (max_iterations < 1) Throw("max_iterations", ">= 1", max_iterations);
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
  if (bidirectional_mask_dilation_px < 0) {
    Throw("bidirectional_mask_dilation_px", ">= 0 pixels", bidirectional_mask_dilation_px);
  }
  if (!(std::isfinite(bidirectional_max_translation_error) &&
        bidirectional_max_translation_error >= 0.0)) {
    Throw("bidirectional_max_translation_error", "finite and >= 0",
          bidirectional_max_translation_error);
  }
  if (!(std::isfinite(bidirectional_max_rotation_rad) && bidirectional_max_rotation_rad >= 0.0)) {
    Throw("bidirectional_max_rotation_rad", "finite and >= 0 (rad)",
          bidirectional_max_rotation_rad);
  }
  if (!(std::isfinite(min_translation_ratio_for_normal) &&
        min_translation_ratio_for_normal >= 0.0)) {
    Throw("min_translation_ratio_for_normal", "finite and >= 0", min_translation_ratio_for_normal);
  }
  if (depth_rotation_min_pairs < 3) {
    Throw("depth_rotation_min_pairs", ">= 3 (Kabsch needs three points)", depth_rotation_min_pairs);
  }
  if (!(std::isfinite(depth_rotation_max_residual_m) && depth_rotation_max_residual_m > 0.0)) {
    Throw("depth_rotation_max_residual_m", "finite and > 0 (m)", depth_rotation_max_residual_m);
  }
}

geometry::Vector6d TwoHalfDTaskFunction(double rho, const Eigen::Vector3d& m,
                                        const Eigen::Vector3d& m_star,
                                        const Eigen::Vector3d& theta_u) {
  geometry::Vector6d e;
  // Eq. (4): ρ m − m* = (p_CwQ − p_CwBQ) / Z*, whose third component is ρ − 1.
  e.head<3>() = rho * m - m_star;
  e.tail<3>() = theta_u;
  return e;
}

bool BidirectionalFilteringApplies(const geometry::Vector6d& e,
                                   const HomographyEstimatorOptions& options) {
  return e.allFinite() && e.head<3>().norm() < options.bidirectional_max_translation_error &&
         e.tail<3>().norm() < options.bidirectional_max_rotation_rad;
}

std::vector<HomographyDecomposition> DecomposeHomography(const Eigen::Matrix3d& H_CwCwB,
                                                         const std::vector<Eigen::Vector2d>& m_star,
                                                         const std::vector<Eigen::Vector2d>& m) {
  std::vector<HomographyDecomposition> out;
  if (!H_CwCwB.allFinite() || m_star.size() != m.size()) return out;
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(H_CwCwB);
  const Eigen::Vector3d s = svd.singularValues();
  if (!(s(0) > 0.0) || s(2) < 1e-9 * s(0)) return out;
  try {
    cv::Matx33d H;
    for (int r = 0; r < 3; ++r) {
      for (int c = 0; c < 3; ++c) H(r, c) = H_CwCwB(r, c) / s(1);
    }
    // H is already in normalized coordinates, so K = I (OpenCV computes K⁻¹ H K).
    std::vector<cv::Mat> rotations, translations, normals;
    const int n_solutions =
        cv::decomposeHomographyMat(H, cv::Matx33d::eye(), rotations, translations, normals);
    auto to_eigen = [&](int k) {
      HomographyDecomposition d;
      for (int r = 0; r < 3; ++r) {
        for (int c = 0; c < 3; ++c) d.R_CwCwB(r, c) = rotations[k].at<double>(r, c);
        d.t_CwCwB_over_d(r) = translations[k].at<double>(r);
        d.n_CwB(r) = normals[k].at<double>(r);
      }
      return d;
    };
    if (n_solutions == 1) {
      // OpenCV's shortcut for |HᵀH − I| < 1e-3: a pure rotation with t = n = 0, which its
      // visibility filter would reject (nᵀm = 0). Near convergence this is the common case.
      HomographyDecomposition d = to_eigen(0);
      d.R_CwCwB = geometry::ProjectToRotation(d.R_CwCwB);
      out.push_back(d);
      return out;
    }
    if (m_star.empty()) return out;
    std::vector<cv::Point2f> before, after;
    before.reserve(m_star.size());
    after.reserve(m.size());
    for (std::size_t i = 0; i < m.size(); ++i) {
      before.emplace_back(static_cast<float>(m_star[i].x()), static_cast<float>(m_star[i].y()));
      after.emplace_back(static_cast<float>(m[i].x()), static_cast<float>(m[i].y()));
    }
    // Cheirality: every reference point in front of both cameras, n*ᵀ m* > 0 and (R n*)ᵀ m > 0
    // (Benhimane & Malis 2007; the paper keeps the two solutions that pass).
    std::vector<int> admissible;
    cv::filterHomographyDecompByVisibleRefpoints(rotations, normals, before, after, admissible);
    for (const int k : admissible) {
      HomographyDecomposition d = to_eigen(k);
      d.R_CwCwB = geometry::ProjectToRotation(d.R_CwCwB);
      d.n_CwB.normalize();
      out.push_back(d);
    }
  } catch (const std::exception&) {
    out.clear();
  }
  return out;
}

int SelectDecomposition(const std::vector<HomographyDecomposition>& solutions,
                        const std::optional<HomographyDecomposition>& previous,
                        const Eigen::Vector3d& n_depth, double min_translation_ratio_for_normal,
                        DecompositionSelection* selection) {
  ODIL_CHECK(!solutions.empty(), "SelectDecomposition: no solutions");
  auto set = [selection](DecompositionSelection s) {
    if (selection != nullptr) *selection = s;
  };
  if (solutions.size() == 1) {
    set(DecompositionSelection::kSingle);
    return 0;
  }
  auto argmin = [&solutions](auto&& score) {
    int best = 0;
    double best_score = score(solutions[0]);
    for (std::size_t i = 1; i < solutions.size(); ++i) {
      const double s = score(solutions[i]);
      if (s < best_score) {
        best_score = s;
        best = static_cast<int>(i);
      }
    }
    return best;
  };
  if (previous) {
    const bool previous_normal_known = previous->n_CwB.norm() > 0.5;
    set(DecompositionSelection::kTemporal);
    return argmin([&](const HomographyDecomposition& d) {
      double score = RotationAngle(d.R_CwCwB, previous->R_CwCwB);
      // n* is fixed in CwB for the true solution, so it should not move between frames; it is
      // only meaningful when the translation makes the plane observable.
      if (previous_normal_known && d.n_CwB.norm() > 0.5 &&
          d.t_CwCwB_over_d.norm() >= min_translation_ratio_for_normal) {
        score += AngleBetweenUnit(d.n_CwB, previous->n_CwB);
      }
      return score;
    });
  }
  if (n_depth.norm() > 0.5) {
    set(DecompositionSelection::kDepthNormal);
    return argmin(
        [&](const HomographyDecomposition& d) { return AngleBetweenUnit(d.n_CwB, n_depth); });
  }
  set(DecompositionSelection::kSmallestRotation);
  return argmin([](const HomographyDecomposition& d) {
    return RotationAngle(d.R_CwCwB, Eigen::Matrix3d::Identity());
  });
}

HomographyEstimator::HomographyEstimator(const camera::RgbdFrame& bottleneck,
                                         const cv::Mat& bottleneck_mask,
                                         const HomographyEstimatorOptions& options)
    : HomographyEstimator(bottleneck, bottleneck_mask, options,
                          MakeFeatureExtractor(options.features), MakeMatcher(options.matcher)) {}

HomographyEstimator::HomographyEstimator(const camera::RgbdFrame& bottleneck,
                                         const cv::Mat& bottleneck_mask,
                                         const HomographyEstimatorOptions& options,
                                         std::unique_ptr<FeatureExtractor> extractor,
                                         std::unique_ptr<Matcher> matcher)
    : options_(options), extractor_(std::move(extractor)), matcher_(std::move(matcher)) {
  UseOneLibraryThread();  // Deterministic OpenCV (random_seed.h).
  ODIL_CHECK(extractor_ != nullptr, "HomographyEstimator: null feature extractor");
  ODIL_CHECK(matcher_ != nullptr, "HomographyEstimator: null matcher");
  options_.Validate();
  std::string why;
  if (!camera::ValidateFrame(bottleneck, &why)) {
    throw std::invalid_argument("HomographyEstimator: bottleneck frame: " + why);
  }
  if (!camera::ValidateMask(bottleneck_mask, bottleneck.intrinsics, &why)) {
    throw std::invalid_argument("HomographyEstimator: bottleneck mask: " + why);
  }
  if (cv::countNonZero(bottleneck_mask) == 0) {
    throw std::invalid_argument("HomographyEstimator: bottleneck mask has no object pixels");
  }
  bottleneck_ = camera::Clone(bottleneck);
  bottleneck_mask_ = bottleneck_mask.clone();
  if (options_.bidirectional_mask_dilation_px > 0) {
    const int k = 2 * options_.bidirectional_mask_dilation_px + 1;
    cv::dilate(bottleneck_mask_, bottleneck_mask_dilated_,
               cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(k, k)));
  } else {
    bottleneck_mask_dilated_ = bottleneck_mask_.clone();
  }
  const cv::Rect box = DilatedBoundingBox(bottleneck_mask_, options_.bottleneck_roi_margin_px);
  bottleneck_features_ = extractor_->ExtractInRoi(bottleneck_.rgb, box, cv::Mat());
  bottleneck_in_mask_.assign(bottleneck_features_.size(), false);
  for (std::size_t i = 0; i < bottleneck_features_.size(); ++i) {
    bottleneck_in_mask_[i] = InMask(bottleneck_mask_, bottleneck_features_.keypoints[i].pt);
  }
}

void HomographyEstimator::Reset() { previous_.reset(); }

HomographyEstimate HomographyEstimator::Estimate(const camera::RgbdFrame& live,
                                                 const cv::Mat& live_mask, bool bidirectional) {
  const Clock::time_point t_total = Clock::now();
  const double cpu_total = ThreadCpuMs();
  auto fail = [&](const std::string& message) {
    HomographyEstimate est;
    est.num_bottleneck_features = static_cast<int>(bottleneck_features_.size());
    est.status = HomographyStatus::kBadInput;
    est.message = message;
    est.timing.total_ms = MsSince(t_total);
    est.timing.total_cpu_ms = ThreadCpuMs() - cpu_total;
    return est;
  };
  // Input checks: everything that could make OpenCV or LiftKeypoint abort.
  std::string why;
  if (!camera::ValidateFrame(live, &why)) return fail("live frame: " + why);
  if (live.rgb.size() != bottleneck_.rgb.size()) {
    std::ostringstream os;
    os << "live frame is " << live.rgb.cols << "x" << live.rgb.rows << ", the bottleneck "
       << bottleneck_.rgb.cols << "x" << bottleneck_.rgb.rows;
    return fail(os.str());
  }
  cv::Mat mask_live;  // Empty = no bi-directional filtering.
  if (bidirectional) {
    if (!live_mask.empty()) {
      if (!camera::ValidateMask(live_mask, live.intrinsics, &why)) return fail("live mask: " + why);
      if (cv::countNonZero(live_mask) == 0) return fail("live mask has no object pixels");
      mask_live = live_mask;
    } else {
      // Paper Section III-E: once e is small the bottleneck mask also holds for the live image.
      mask_live = bottleneck_mask_dilated_;
    }
  }
  const cv::Rect image(0, 0, live.rgb.cols, live.rgb.rows);
  cv::Rect region = image;
  if (!mask_live.empty()) {
    region = DilatedBoundingBox(mask_live, options_.live_mask_margin_px);
  } else if (options_.live_search_margin_px >= 0) {
    region = DilatedBoundingBox(bottleneck_mask_, options_.live_search_margin_px);
  }
  HomographyEstimate est = EstimateOnce(live, mask_live, region);
  if ((est.status == HomographyStatus::kTooFewMatches ||
       est.status == HomographyStatus::kHomographyFailed) &&
      region != image) {
    const HomographyTiming first = est.timing;
    est = EstimateOnce(live, mask_live, image);
    est.retried_full_frame = true;
    est.timing.features_ms += first.features_ms;
    est.timing.matching_ms += first.matching_ms;
    est.timing.homography_ms += first.homography_ms;
    est.timing.decomposition_ms += first.decomposition_ms;
  }
  est.timing.total_ms = MsSince(t_total);
  est.timing.total_cpu_ms = ThreadCpuMs() - cpu_total;
  return est;
}

HomographyEstimate HomographyEstimator::EstimateOnce(const camera::RgbdFrame& live,
                                                     const cv::Mat& mask_live,
                                                     const cv::Rect& region) {
  HomographyEstimate est;
  est.num_bottleneck_features = static_cast<int>(bottleneck_features_.size());
  auto finish = [&](HomographyStatus status, const std::string& message) {
    est.status = status;
    est.message = message;
    if (status != HomographyStatus::kOk) est.e.setZero();
    return est;
  };
  est.bidirectional = !mask_live.empty();

  // 1-2. Features, matching, mask filtering.
  FeatureSet live_features;
  std::vector<Match> matches;
  try {
    Clock::time_point t0 = Clock::now();
    live_features = extractor_->ExtractInRoi(live.rgb, region, cv::Mat());
    est.timing.features_ms = MsSince(t0);
    est.num_live_features = static_cast<int>(live_features.size());
    t0 = Clock::now();
    matches = matcher_->Match(bottleneck_features_, live_features);
    est.timing.matching_ms = MsSince(t0);
  } catch (const std::exception& e) {
    return finish(HomographyStatus::kBadInput,
                  std::string("feature extraction / matching: ") + e.what());
  }
  est.num_raw_matches = static_cast<int>(matches.size());
  const camera::Intrinsics& K_b = bottleneck_.intrinsics;
  const camera::Intrinsics& K_l = live.intrinsics;
  std::vector<cv::Point2f> px_b, px_l;
  std::vector<cv::Point2d> n_b, n_l;  // Normalized coordinates.
  for (const Match& mt : matches) {
    const std::size_t ib = static_cast<std::size_t>(mt.index_a);
    const std::size_t il = static_cast<std::size_t>(mt.index_b);
    if (ib >= bottleneck_features_.size() || il >= live_features.size()) {
      return finish(HomographyStatus::kBadInput, "matcher returned an out-of-range index");
    }
    if (!bottleneck_in_mask_[ib]) continue;
    ++est.num_unidirectional;
    const cv::Point2f& pl = live_features.keypoints[il].pt;
    if (est.bidirectional && !InMask(mask_live, pl)) continue;
    ++est.num_bidirectional;
    const cv::Point2f& pb = bottleneck_features_.keypoints[ib].pt;
    px_b.push_back(pb);
    px_l.push_back(pl);
    const Eigen::Vector2d qb = Normalize(K_b, pb.x, pb.y), ql = Normalize(K_l, pl.x, pl.y);
    n_b.emplace_back(qb.x(), qb.y());
    n_l.emplace_back(ql.x(), ql.y());
  }
  if (est.num_bidirectional < options_.min_matches) {
    std::ostringstream os;
    os << est.num_bidirectional << " matches on the object (" << est.num_raw_matches << " raw, "
       << est.num_unidirectional << " in the bottleneck mask), need " << options_.min_matches;
    return finish(HomographyStatus::kTooFewMatches, os.str());
  }

  // 3. MAGSAC++ on normalized coordinates: the threshold is the live image's pixels / focal.
  const Clock::time_point t_h = Clock::now();
  const double f_live = std::sqrt(K_l.fx * K_l.fy);
  cv::Mat H_cv, inlier_mask;
  try {
    H_cv =
        cv::findHomography(n_b, n_l, cv::USAC_MAGSAC, options_.reprojection_threshold_px / f_live,
                           inlier_mask, options_.max_iterations, options_.confidence);
  } catch (const std::exception& e) {
    est.timing.homography_ms = MsSince(t_h);
    return finish(HomographyStatus::kHomographyFailed, std::string("MAGSAC++: ") + e.what());
  }
  if (H_cv.empty() || H_cv.rows != 3 || H_cv.cols != 3) {
    est.timing.homography_ms = MsSince(t_h);
    return finish(HomographyStatus::kHomographyFailed,
                  "MAGSAC++ found no homography among " + std::to_string(n_b.size()) + " matches");
  }
  if (options_.refine_on_inliers) {
    // Least squares (DLT + Levenberg-Marquardt on the live-image transfer error) over the
    // MAGSAC++ inliers: MAGSAC++'s own model is a σ-weighted fit that down-weights good points
    // too, and the decomposition (Eq. 6) amplifies H's error into R and n.
    std::vector<cv::Point2d> in_src, in_dst;
    for (int i = 0; i < inlier_mask.rows * inlier_mask.cols; ++i) {
      if (inlier_mask.at<std::uint8_t>(i) == 0) continue;
      in_src.push_back(n_b[static_cast<std::size_t>(i)]);
      in_dst.push_back(n_l[static_cast<std::size_t>(i)]);
    }
    if (static_cast<int>(in_src.size()) >= options_.min_inliers) {
      try {
        const cv::Mat H_ls = cv::findHomography(in_src, in_dst, 0);
        if (!H_ls.empty() && cv::checkRange(H_ls)) H_cv = H_ls;
      } catch (const std::exception&) {
        // Keep MAGSAC++'s model.
      }
    }
  }
  est.timing.homography_ms = MsSince(t_h);
  const Clock::time_point t_d = Clock::now();
  Eigen::Matrix3d H;
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) H(r, c) = H_cv.at<double>(r, c);
  }
  const Eigen::Vector3d sv = Eigen::JacobiSVD<Eigen::Matrix3d>(H).singularValues();
  if (!H.allFinite() || !(sv(0) > 0.0) || sv(2) < 1e-9 * sv(0)) {
    return finish(HomographyStatus::kHomographyFailed, "MAGSAC++ returned a singular homography");
  }
  // Eq. (6)'s scale: H = R + t n*ᵀ/d* has middle singular value 1 (Malis & Vargas 2007).
  H /= sv(1);
  std::vector<int> inliers;
  for (int i = 0; i < inlier_mask.rows * inlier_mask.cols; ++i) {
    if (inlier_mask.at<std::uint8_t>(i) != 0) inliers.push_back(i);
  }
  // Sign: ρ = (H m*)_z = Z / Z* > 0 for points in front of both cameras.
  int negative = 0;
  for (const int i : inliers) {
    const cv::Point2d& q = n_b[static_cast<std::size_t>(i)];
    if ((H.row(2) * Eigen::Vector3d(q.x, q.y, 1.0))(0) < 0.0) ++negative;
  }
  if (2 * negative > static_cast<int>(inliers.size())) H = -H;
  est.H_CwCwB = H;
  est.num_inliers = static_cast<int>(inliers.size());
  if (est.num_inliers < options_.min_inliers) {
    std::ostringstream os;
    os << "MAGSAC++: " << est.num_inliers << " inliers among " << n_b.size() << " matches, need "
       << options_.min_inliers;
    return finish(HomographyStatus::kHomographyFailed, os.str());
  }

  // 4. Transfer errors (px); m* = the inlier with the smallest one and a valid bottleneck depth.
  const WristPoseEstimatorOptions depth_rules = DepthRules(options_);
  std::vector<double> err_px(inliers.size());
  double sum_sq = 0.0;
  std::vector<Eigen::Vector2d> in_b, in_l;
  std::vector<Eigen::Vector3d> p_CwB_inliers;
  std::vector<Eigen::Vector3d> p_CwB_pairs, p_Cw_pairs;  // Both depths valid.
  for (std::size_t k = 0; k < inliers.size(); ++k) {
    const std::size_t i = static_cast<std::size_t>(inliers[k]);
    const Eigen::Vector3d hm = H * Eigen::Vector3d(n_b[i].x, n_b[i].y, 1.0);
    const double dx = K_l.fx * (hm.x() / hm.z() - n_l[i].x);
    const double dy = K_l.fy * (hm.y() / hm.z() - n_l[i].y);
    err_px[k] = std::hypot(dx, dy);
    sum_sq += dx * dx + dy * dy;
    in_b.emplace_back(n_b[i].x, n_b[i].y);
    in_l.emplace_back(n_l[i].x, n_l[i].y);
    est.inlier_pixels_bottleneck.push_back(px_b[i]);
    est.inlier_pixels_live.push_back(px_l[i]);
    Eigen::Vector3d p;
    if (LiftKeypoint(bottleneck_, px_b[i].x, px_b[i].y, depth_rules, &p)) {
      p_CwB_inliers.push_back(p);
      Eigen::Vector3d p_live;
      if (LiftKeypoint(live, px_l[i].x, px_l[i].y, depth_rules, &p_live)) {
        p_CwB_pairs.push_back(p);
        p_Cw_pairs.push_back(p_live);
      }
    }
  }
  est.inlier_rms_px = std::sqrt(sum_sq / static_cast<double>(inliers.size()));
  est.n_CwB_depth = FitPlaneNormal(p_CwB_inliers);
  RotationFromDepth(p_CwB_pairs, p_Cw_pairs, options_, &est);

  std::vector<std::size_t> order(inliers.size());
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(),
                   [&err_px](std::size_t a, std::size_t b) { return err_px[a] < err_px[b]; });
  // Prefer the best inlier whose m also has live depth (ρ from depth, Eq. 5); fall back to the
  // best with bottleneck depth only (ρ from H's scale).
  int chosen_ref = -1;
  double Z_star = 0.0, Z = 0.0;
  bool have_live_depth = false;
  for (const std::size_t k : order) {
    const std::size_t i = static_cast<std::size_t>(inliers[k]);
    Eigen::Vector3d p_b;
    if (!LiftKeypoint(bottleneck_, px_b[i].x, px_b[i].y, depth_rules, &p_b)) continue;
    const Eigen::Vector3d hm = H * Eigen::Vector3d(n_b[i].x, n_b[i].y, 1.0);
    const cv::Point2d uv = ToPixel(K_l, hm / hm.z());
    Eigen::Vector3d p_l;
    const bool live_ok = hm.z() > 0.0 && LiftKeypoint(live, uv.x, uv.y, depth_rules, &p_l);
    if (chosen_ref < 0 || (live_ok && !have_live_depth)) {
      chosen_ref = static_cast<int>(k);
      Z_star = p_b.z();
      Z = live_ok ? p_l.z() : 0.0;
      have_live_depth = live_ok;
    }
    if (have_live_depth || !options_.rho_from_depth) break;
  }
  if (chosen_ref < 0) {
    est.timing.decomposition_ms = MsSince(t_d);
    return finish(HomographyStatus::kNoReferencePoint,
                  "none of the " + std::to_string(est.num_inliers) +
                      " inliers has a valid bottleneck depth (Z* of Eq. 5)");
  }
  {
    const std::size_t k = static_cast<std::size_t>(chosen_ref);
    const std::size_t i = static_cast<std::size_t>(inliers[k]);
    est.m_star = Eigen::Vector3d(n_b[i].x, n_b[i].y, 1.0);
    est.m_star_px = cv::Point2d(px_b[i].x, px_b[i].y);
    const Eigen::Vector3d hm = H * est.m_star;
    // Eq. (5): ρ m = H m*; with H at Eq. (6)'s scale the third component is ρ itself.
    est.rho_homography = hm.z();
    est.m = hm / hm.z();
    est.m_px = ToPixel(K_l, est.m);
    est.reference_error_px = err_px[k];
    est.Z_star_m = Z_star;
    est.Z_m = Z;
    est.rho_depth = have_live_depth ? Z / Z_star : 0.0;
    est.rho_from_depth = options_.rho_from_depth && have_live_depth;
    est.rho = est.rho_from_depth ? est.rho_depth : est.rho_homography;
  }

  // 5. Decomposition, cheirality, temporal consistency.
  est.solutions = DecomposeHomography(H, in_b, in_l);
  if (est.solutions.empty()) {
    est.timing.decomposition_ms = MsSince(t_d);
    return finish(HomographyStatus::kNoAdmissibleSolution, "no decomposition of H puts all " +
                                                               std::to_string(est.num_inliers) +
                                                               " inliers in front of both cameras");
  }
  est.chosen = SelectDecomposition(est.solutions, previous_, est.n_CwB_depth,
                                   options_.min_translation_ratio_for_normal, &est.selection);
  est.decomposition = est.solutions[static_cast<std::size_t>(est.chosen)];
  const HomographyDecomposition& d = est.decomposition;
  est.theta_u = geometry::LogSO3(d.R_CwCwB);
  // The plane normal for d* = n*ᵀ p* (p* = Z* m*): the decomposition's, else (pure rotation)
  // the remembered or the depth-fitted one. t = 0 then, so only d_star_m's report depends on it.
  Eigen::Vector3d n_for_d = d.n_CwB;
  if (n_for_d.norm() < 0.5 && previous_ && previous_->n_CwB.norm() > 0.5)
    n_for_d = previous_->n_CwB;
  if (n_for_d.norm() < 0.5) n_for_d = est.n_CwB_depth;
  est.d_star_m = n_for_d.norm() > 0.5 ? est.Z_star_m * n_for_d.dot(est.m_star) : 0.0;
  est.X_CwCwB = geometry::Pose(d.R_CwCwB, d.t_CwCwB_over_d * est.d_star_m);

  // 6. Eq. (4).
  est.e = TwoHalfDTaskFunction(est.rho, est.m, est.m_star, est.theta_u);

  // Remember the choice; keep the last observable normal when this one is not.
  HomographyDecomposition remembered = d;
  const bool normal_observable =
      d.n_CwB.norm() > 0.5 && d.t_CwCwB_over_d.norm() >= options_.min_translation_ratio_for_normal;
  if (!normal_observable) {
    remembered.n_CwB = previous_ ? previous_->n_CwB : Eigen::Vector3d::Zero();
  }
  previous_ = remembered;
  est.timing.decomposition_ms = MsSince(t_d);
  return finish(HomographyStatus::kOk, "");
}

}  // namespace odil::perception
