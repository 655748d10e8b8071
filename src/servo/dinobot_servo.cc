#include "odil/servo/dinobot_servo.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>
#include <opencv2/imgproc.hpp>
#include <stdexcept>

#include "odil/geometry/check.h"
#include "odil/geometry/kabsch.h"
#include "odil/servo/pose_law.h"

namespace odil::servo {
namespace {

using geometry::Pose;

double WallMs(std::chrono::steady_clock::time_point since) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - since)
      .count();
}

void Require(bool ok, const char* what) {
  if (!ok) throw std::invalid_argument(std::string("DinoBotServoOptions.") + what);
}

cv::Mat ToGray(const cv::Mat& rgb, double scale) {
  cv::Mat gray;
  cv::cvtColor(rgb, gray, cv::COLOR_RGB2GRAY);
  if (scale == 1.0) return gray;
  cv::Mat scaled;
  cv::resize(gray, scaled, cv::Size(), scale, scale, cv::INTER_AREA);
  return scaled;
}

cv::Mat ScaleMask(const cv::Mat& mask, const cv::Size& size) {
  if (mask.size() == size) return mask;
  cv::Mat scaled;
  cv::resize(mask, scaled, size, 0.0, 0.0, cv::INTER_NEAREST);
  return scaled;
}

// A pixel of the image scaled by s back to full resolution (cv::resize's pixel-centre map).
cv::Point2f FullResolution(const cv::Point2f& px, double s) {
  return {static_cast<float>((px.x + 0.5) / s - 0.5), static_cast<float>((px.y + 0.5) / s - 0.5)};
}

}  // namespace

void DinoBotServoOptions::Validate() const {
  Require(control_period_s > 0.0 && std::isfinite(control_period_s),
          "control_period_s must be > 0");
  Require(image_scale > 0.0 && image_scale <= 1.0, "image_scale must be in (0, 1]");
  Require(grid_stride_px >= 1, "grid_stride_px must be >= 1");
  Require(descriptor_size_px > 0.0 && std::isfinite(descriptor_size_px),
          "descriptor_size_px must be > 0");
  Require(min_correspondences >= 3, "min_correspondences must be >= 3 (a rigid fit needs 3)");
  Require(num_correspondences >= min_correspondences,
          "num_correspondences must be >= min_correspondences");
  Require(step_fraction > 0.0 && step_fraction <= 1.0, "step_fraction must be in (0, 1]");
  Require(max_speed_m_s > 0.0 && std::isfinite(max_speed_m_s), "max_speed_m_s must be > 0");
  Require(max_angular_rad_s > 0.0 && std::isfinite(max_angular_rad_s),
          "max_angular_rad_s must be > 0");
  Require(converged_m > 0.0 && std::isfinite(converged_m), "converged_m must be > 0");
  Require(converged_rad > 0.0 && std::isfinite(converged_rad), "converged_rad must be > 0");
  Require(converge_window >= 1, "converge_window must be >= 1");
  Require(max_lost_steps >= 1, "max_lost_steps must be >= 1");
  Require(timeout_s > 0.0 && std::isfinite(timeout_s), "timeout_s must be > 0");
  lifting.Validate();
  ik.Validate();
}

DenseDescriptors ComputeDenseSift(const cv::Mat& gray, const cv::Mat& mask, int stride_px,
                                  double size_px) {
  ODIL_CHECK(stride_px >= 1 && size_px > 0.0, "ComputeDenseSift: stride and size must be > 0");
  ODIL_CHECK(gray.type() == CV_8UC1, "ComputeDenseSift: gray must be CV_8UC1");
  ODIL_CHECK(mask.empty() || (mask.type() == CV_8UC1 && mask.size() == gray.size()),
             "ComputeDenseSift: mask must be empty or CV_8UC1 of the image's size");
  std::vector<cv::KeyPoint> keypoints;
  for (int v = stride_px / 2; v < gray.rows; v += stride_px) {
    for (int u = stride_px / 2; u < gray.cols; u += stride_px) {
      if (!mask.empty() && mask.at<std::uint8_t>(v, u) == 0) continue;
      // octave 0 / layer 0 and angle 0: OpenCV then builds one octave of the Gaussian pyramid
      // at the input resolution (no 2x upsampling) and describes an upright patch.
      keypoints.emplace_back(cv::Point2f(static_cast<float>(u), static_cast<float>(v)),
                             static_cast<float>(size_px), 0.0f, 0.0f, 0, -1);
    }
  }
  DenseDescriptors out;
  if (keypoints.empty()) return out;
  // One instance per thread: OpenCV's SIFT keeps no state between calls but is not documented
  // as thread-safe; the servo is single-threaded.
  static thread_local cv::Ptr<cv::SIFT> sift = cv::SIFT::create();
  sift->compute(gray, keypoints, out.descriptors);
  ODIL_CHECK(static_cast<int>(keypoints.size()) == out.descriptors.rows,
             "ComputeDenseSift: SIFT dropped grid keypoints");
  out.pixels.reserve(keypoints.size());
  for (const cv::KeyPoint& k : keypoints) out.pixels.push_back(k.pt);
  return out;
}

std::vector<DescriptorPair> MutualNearestNeighbours(const cv::Mat& a, const cv::Mat& b) {
  std::vector<DescriptorPair> pairs;
  if (a.empty() || b.empty()) return pairs;
  ODIL_CHECK(a.type() == CV_32F && b.type() == CV_32F && a.cols == b.cols,
             "MutualNearestNeighbours: CV_32F descriptors of equal width expected");
  // One squared-L2 distance matrix gives both directions.
  cv::Mat d2;
  cv::batchDistance(a, b, d2, CV_32F, cv::noArray(), cv::NORM_L2SQR);
  std::vector<int> best_b(a.rows, -1), best_a(b.rows, -1);
  std::vector<float> best_b_d(a.rows, std::numeric_limits<float>::infinity());
  std::vector<float> best_a_d(b.rows, std::numeric_limits<float>::infinity());
  std::vector<bool> tie_b(a.rows, false), tie_a(b.rows, false);
  for (int i = 0; i < a.rows; ++i) {
    const float* row = d2.ptr<float>(i);
    for (int j = 0; j < b.rows; ++j) {
      const float d = row[j];
      if (d < best_b_d[i]) {
        best_b_d[i] = d, best_b[i] = j, tie_b[i] = false;
      } else if (d == best_b_d[i]) {
        tie_b[i] = true;
      }
      if (d < best_a_d[j]) {
        best_a_d[j] = d, best_a[j] = i, tie_a[j] = false;
      } else if (d == best_a_d[j]) {
        tie_a[j] = true;
      }
    }
  }
  for (int i = 0; i < a.rows; ++i) {
    const int j = best_b[i];
    if (j < 0 || tie_b[i] || tie_a[j] || best_a[j] != i) continue;
    pairs.push_back({i, j, std::sqrt(best_b_d[i])});
  }
  return pairs;
}

std::optional<Pose> AlignBestPairs(std::vector<LiftedPair>* pairs, int num_best) {
  ODIL_CHECK(pairs != nullptr && num_best >= 3, "AlignBestPairs: num_best must be >= 3");
  const int n = std::min<int>(num_best, static_cast<int>(pairs->size()));
  if (n < 3) return std::nullopt;
  std::partial_sort(pairs->begin(), pairs->begin() + n, pairs->end(),
                    [](const LiftedPair& x, const LiftedPair& y) { return x.distance < y.distance; });
  std::vector<Eigen::Vector3d> p_CwB, p_Cw;
  p_CwB.reserve(n);
  p_Cw.reserve(n);
  for (int i = 0; i < n; ++i) {
    p_CwB.push_back((*pairs)[i].p_CwB);
    p_Cw.push_back((*pairs)[i].p_Cw);
  }
  // SVD alignment with unit weights and no outlier model, as DINOBot: X_CwCwB minimises
  // Σ |p_Cw - X_CwCwB p_CwB|².
  return geometry::WeightedKabsch(p_CwB, p_Cw, std::vector<double>(n, 1.0));
}

DinoBotServo::DinoBotServo(BottleneckViews views, const kinematics::ArmModel& servo_arm_model,
                           DinoBotServoOptions options)
    : views_(std::move(views)),
      model_(servo_arm_model),
      options_(std::move(options)),
      ik_(servo_arm_model, [&] {
        kinematics::DifferentialIkOptions ik = options_.ik;
        ik.mode = kinematics::IkMode::k6Dof;  // 4-DoF still servoes the tilt (held).
        return ik;
      }()) {
  options_.Validate();
  if (servo_arm_model.arm() != views_.servo_arm) {
    throw std::invalid_argument("DinoBotServo: the arm model is not the servo arm's");
  }
  std::string why;
  if (!camera::ValidateFrame(views_.wrist_frame, &why)) {
    throw std::invalid_argument("DinoBotServo: bottleneck wrist frame: " + why);
  }
  if (!camera::ValidateMask(views_.wrist_mask, views_.wrist_frame.intrinsics, &why)) {
    throw std::invalid_argument("DinoBotServo: bottleneck wrist mask: " + why);
  }
  const cv::Mat gray = ToGray(views_.wrist_frame.rgb, options_.image_scale);
  const DenseDescriptors dense =
      ComputeDenseSift(gray, ScaleMask(views_.wrist_mask, gray.size()), options_.grid_stride_px,
                       options_.descriptor_size_px);
  std::vector<int> rows;
  for (std::size_t i = 0; i < dense.pixels.size(); ++i) {
    Eigen::Vector3d p;
    const cv::Point2f px = FullResolution(dense.pixels[i], options_.image_scale);
    if (perception::LiftKeypoint(views_.wrist_frame, px.x, px.y, options_.lifting, &p)) {
      rows.push_back(static_cast<int>(i));
      p_CwB_.push_back(p);
      bottleneck_px_.push_back(px);
    }
  }
  if (static_cast<int>(rows.size()) < options_.min_correspondences) {
    throw std::invalid_argument("DinoBotServo: only " + std::to_string(rows.size()) +
                                " bottleneck grid cells inside the wrist mask have valid depth " +
                                "(needs min_correspondences " +
                                std::to_string(options_.min_correspondences) + ")");
  }
  bottleneck_descriptors_.create(static_cast<int>(rows.size()), dense.descriptors.cols, CV_32F);
  for (std::size_t k = 0; k < rows.size(); ++k) {
    dense.descriptors.row(rows[k]).copyTo(bottleneck_descriptors_.row(static_cast<int>(k)));
  }
}

StepRecord DinoBotServo::Step(const StepInputs& in) {
  const auto start = std::chrono::steady_clock::now();
  StepRecord record;
  record.t_s = in.t_s;
  const robot::ArmJoints& q = in.joint_state.q(views_.servo_arm);
  record.q_target_rad = q;  // Hold still unless commanded below.
  if (t_start_s_ < 0.0) t_start_s_ = in.t_s;
  if (!done() && in.t_s - t_start_s_ > options_.timeout_s) {
    char why[128];
    std::snprintf(why, sizeof(why), "timeout: not converged after %.1f s (limit %.1f s)",
                  in.t_s - t_start_s_, options_.timeout_s);
    Fail(why, &record);
  }
  if (stage_ == Stage::kStage1 && in.wrist != nullptr) {
    record.used_wrist = true;
    const camera::RgbdFrame& live = *in.wrist;
    const DenseDescriptors dense =
        ComputeDenseSift(ToGray(live.rgb, options_.image_scale), cv::Mat(),
                         options_.grid_stride_px, options_.descriptor_size_px);
    const std::vector<DescriptorPair> mnn =
        MutualNearestNeighbours(bottleneck_descriptors_, dense.descriptors);
    std::vector<LiftedPair> lifted;
    lifted.reserve(mnn.size());
    std::vector<cv::Point2f> matched_bottleneck_px, matched_live_px;
    for (const DescriptorPair& m : mnn) {
      Eigen::Vector3d p_Cw;
      const cv::Point2f px = FullResolution(dense.pixels[m.index_b], options_.image_scale);
      if (perception::LiftKeypoint(live, px.x, px.y, options_.lifting, &p_Cw)) {
        lifted.push_back({p_CwB_[m.index_a], p_Cw, m.distance});
        matched_bottleneck_px.push_back(bottleneck_px_[m.index_a]);
        matched_live_px.push_back(px);
      }
    }
    record.wrist_pairs = SubsamplePairs(matched_bottleneck_px, matched_live_px);
    record.wrist_matches = static_cast<int>(mnn.size());
    record.wrist_inliers = std::min<int>(options_.num_correspondences, lifted.size());
    std::optional<Pose> X_CwCwB;
    if (static_cast<int>(lifted.size()) >= options_.min_correspondences) {
      X_CwCwB = AlignBestPairs(&lifted, options_.num_correspondences);
    }
    record.wrist_ms = WallMs(start);
    if (!X_CwCwB) {
      // Lost (occlusion, object out of view): hold still and wait, fail if it lasts.
      small_steps_ = 0;
      if (++lost_steps_ >= options_.max_lost_steps) {
        Fail("wrist camera: fewer than " + std::to_string(options_.min_correspondences) +
                 " usable correspondences in " + std::to_string(lost_steps_) +
                 " frames in a row (object lost)",
             &record);
      } else if (lost_steps_ == 1) {
        record.event = "too few correspondences (" + std::to_string(lifted.size()) +
                       "): holding still";
      }
    } else {
      lost_steps_ = 0;
      const Pose X_RE = model_.TcpPose(q);
      // Eq. (3): where the TCP must go for the wrist camera to see what it saw at the bottleneck,
      // from where the camera was when the frame was taken (StepInputs::wrist_joint_state).
      Pose X_RBt = perception::BottleneckFromWristEstimate(
          model_.TcpPose(in.wrist_joint_state.q(views_.servo_arm)), in.X_ECw, *X_CwCwB);
      if (!options_.six_dof) X_RBt = ConstrainToFourDof(X_RBt, views_.X_RB);
      record.X_RBt_estimate = X_RBt;
      record.error_translation_m = geometry::TranslationDistance(X_RE, X_RBt);
      record.error_rotation_rad = geometry::RotationDistance(X_RE, X_RBt);
      const bool small = record.error_translation_m < options_.converged_m &&
                         record.error_rotation_rad < options_.converged_rad;
      small_steps_ = small ? small_steps_ + 1 : 0;
      if (small_steps_ >= options_.converge_window) {
        stage_ = Stage::kConverged;
        X_RBt_final_ = X_RE;
        record.event = "converged: estimated transform small";
      } else {
        // Move step_fraction of the estimated transform this period.
        const double gain_per_s = options_.step_fraction / options_.control_period_s;
        const geometry::Vector6d V_RE =
            ClampTwist(DecoupledPoseLaw(X_RE, X_RBt, gain_per_s, gain_per_s),
                       options_.max_speed_m_s, options_.max_angular_rad_s);
        const kinematics::DifferentialIkResult ik =
            ik_.Compute(q, V_RE, options_.control_period_s);
        if (ik.ok()) {
          record.V_RE = V_RE;
          record.q_target_rad = ik.q_next_rad;
        } else {
          record.event = std::string("differential IK refused the command: ") + ik.message;
        }
      }
    }
  }
  record.stage = stage_;
  record.compute_ms = WallMs(start);
  return record;
}

void DinoBotServo::Fail(const std::string& why, StepRecord* record) {
  stage_ = Stage::kFailed;
  failure_reason_ = why;
  record->event = "failed: " + why;
}

}  // namespace odil::servo
