#include "odil/servo/robotap_servo.h"

#include <Eigen/QR>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>
#include <stdexcept>

#include "odil/geometry/check.h"
#include "odil/servo/pose_law.h"
#include "odil/servo/two_half_d_law.h"

namespace odil::servo {
namespace {

using geometry::Pose;
using geometry::Vector6d;

double WallMs(std::chrono::steady_clock::time_point since) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - since)
      .count();
}

void Require(bool ok, const char* what) {
  if (!ok) throw std::invalid_argument(std::string("RoboTapServoOptions.") + what);
}

Eigen::Vector2d Normalized(const camera::Intrinsics& K, const cv::Point2f& px) {
  return {(px.x - K.cx) / K.fx, (px.y - K.cy) / K.fy};
}

}  // namespace

void RoboTapServoOptions::Validate() const {
  Require(control_period_s > 0.0 && std::isfinite(control_period_s),
          "control_period_s must be > 0");
  Require(min_points >= 3, "min_points must be >= 3 (IBVS on 6 DoF needs 3 points)");
  Require(reacquire_below_points >= min_points, "reacquire_below_points must be >= min_points");
  Require(acquisition_epipolar_px >= 0.0 && std::isfinite(acquisition_epipolar_px),
          "acquisition_epipolar_px must be >= 0");
  Require(klt_window_px >= 3 && klt_window_px % 2 == 1, "klt_window_px must be odd and >= 3");
  Require(klt_pyramid_levels >= 0, "klt_pyramid_levels must be >= 0");
  Require(klt_max_iterations >= 1, "klt_max_iterations must be >= 1");
  Require(klt_epsilon_px > 0.0 && std::isfinite(klt_epsilon_px), "klt_epsilon_px must be > 0");
  Require(klt_max_forward_backward_px > 0.0 && std::isfinite(klt_max_forward_backward_px),
          "klt_max_forward_backward_px must be > 0");
  Require(gain_per_s > 0.0 && gain_per_s * control_period_s <= 1.0,
          "gain_per_s must be in (0, 1/control_period_s]");
  Require(max_speed_m_s > 0.0 && std::isfinite(max_speed_m_s), "max_speed_m_s must be > 0");
  Require(max_angular_rad_s > 0.0 && std::isfinite(max_angular_rad_s),
          "max_angular_rad_s must be > 0");
  Require(converged_px > 0.0 && std::isfinite(converged_px), "converged_px must be > 0");
  Require(converge_window >= 1, "converge_window must be >= 1");
  Require(stall_improvement_px >= 0.0 && std::isfinite(stall_improvement_px),
          "stall_improvement_px must be >= 0");
  Require(stall_steps >= 1, "stall_steps must be >= 1");
  Require(stall_reacquisitions >= 0, "stall_reacquisitions must be >= 0");
  Require(max_lost_steps >= 1, "max_lost_steps must be >= 1");
  Require(timeout_s > 0.0 && std::isfinite(timeout_s), "timeout_s must be > 0");
  features.Validate();
  matcher.Validate();
  lifting.Validate();
  ik.Validate();
}

void TrackPointsPyramidalLk(const cv::Mat& previous, const cv::Mat& current,
                            const std::vector<cv::Point2f>& points, int window_px, int levels,
                            int max_iterations, double epsilon_px,
                            std::vector<cv::Point2f>* tracked, std::vector<bool>* ok) {
  ODIL_CHECK(previous.type() == CV_8UC1 && current.type() == CV_8UC1 &&
                 previous.size() == current.size(),
             "TrackPointsPyramidalLk: two CV_8UC1 images of one size expected");
  ODIL_CHECK(window_px >= 3 && window_px % 2 == 1 && levels >= 0 && max_iterations >= 1,
             "TrackPointsPyramidalLk: bad window, levels or iterations");
  ODIL_CHECK(tracked != nullptr && ok != nullptr, "TrackPointsPyramidalLk: null output");
  std::vector<cv::Mat> I_pyramid, J_pyramid;
  cv::Mat I32, J32;
  previous.convertTo(I32, CV_32F);
  current.convertTo(J32, CV_32F);
  cv::buildPyramid(I32, I_pyramid, levels);
  cv::buildPyramid(J32, J_pyramid, levels);
  std::vector<cv::Mat> Ix_pyramid(I_pyramid.size()), Iy_pyramid(I_pyramid.size());
  for (std::size_t l = 0; l < I_pyramid.size(); ++l) {
    // Scharr's derivative kernel sums to 32 per pixel of offset.
    cv::Scharr(I_pyramid[l], Ix_pyramid[l], CV_32F, 1, 0, 1.0 / 32.0);
    cv::Scharr(I_pyramid[l], Iy_pyramid[l], CV_32F, 0, 1, 1.0 / 32.0);
  }
  const cv::Size window(window_px, window_px);
  tracked->assign(points.size(), cv::Point2f());
  ok->assign(points.size(), false);
  cv::Mat I_patch, Ix_patch, Iy_patch, J_patch;
  for (std::size_t i = 0; i < points.size(); ++i) {
    const cv::Point2f& p = points[i];
    bool good = p.x >= 0.0f && p.y >= 0.0f && p.x <= previous.cols - 1 && p.y <= previous.rows - 1;
    cv::Point2f guess(0.0f, 0.0f);  // Displacement at the current level, in its pixels.
    for (int l = levels; l >= 0 && good; --l) {
      const float scale = 1.0f / static_cast<float>(1 << l);
      const cv::Point2f p_l = p * scale;
      cv::getRectSubPix(I_pyramid[l], window, p_l, I_patch, CV_32F);
      cv::getRectSubPix(Ix_pyramid[l], window, p_l, Ix_patch, CV_32F);
      cv::getRectSubPix(Iy_pyramid[l], window, p_l, Iy_patch, CV_32F);
      const double gxx = Ix_patch.dot(Ix_patch), gxy = Ix_patch.dot(Iy_patch),
                   gyy = Iy_patch.dot(Iy_patch);
      const double det = gxx * gyy - gxy * gxy;
      // The smaller eigenvalue per pixel of the window: no texture, no track (OpenCV's
      // minEigThreshold default is 1e-4 on gradients normalised to [0, 1]).
      const double min_eig = 0.5 * (gxx + gyy - std::sqrt((gxx - gyy) * (gxx - gyy) + 4 * gxy * gxy));
      if (min_eig / (window.area() * 255.0 * 255.0) < 1e-4 || det <= 0.0) {
        good = false;
        break;
      }
      cv::Point2f d(0.0f, 0.0f);
      bool converged = false;
      for (int it = 0; it < max_iterations; ++it) {
        const cv::Point2f q = p_l + guess + d;
        if (q.x < 0.0f || q.y < 0.0f || q.x > I_pyramid[l].cols - 1 ||
            q.y > I_pyramid[l].rows - 1) {
          break;
        }
        cv::getRectSubPix(J_pyramid[l], window, q, J_patch, CV_32F);
        const cv::Mat diff = I_patch - J_patch;
        const double bx = diff.dot(Ix_patch), by = diff.dot(Iy_patch);
        const cv::Point2f delta(static_cast<float>((gyy * bx - gxy * by) / det),
                                static_cast<float>((gxx * by - gxy * bx) / det));
        d += delta;
        if (std::hypot(delta.x, delta.y) < epsilon_px) {
          converged = true;
          break;
        }
      }
      // Not converging at a coarse level is tolerated (the finer level continues from there),
      // at full resolution it is a lost point.
      if (l == 0 && !converged) good = false;
      guess = l > 0 ? (guess + d) * 2.0f : guess + d;
    }
    const cv::Point2f result = p + guess;
    good = good && result.x >= 0.0f && result.y >= 0.0f && result.x <= current.cols - 1 &&
           result.y <= current.rows - 1;
    (*tracked)[i] = result;
    (*ok)[i] = good;
  }
}

Eigen::Matrix<double, 2, 6> PointInteractionMatrix(double x, double y, double Z_m) {
  ODIL_CHECK(Z_m > 0.0 && std::isfinite(Z_m), "PointInteractionMatrix: Z_m must be > 0");
  Eigen::Matrix<double, 2, 6> L;
  L << -1.0 / Z_m, 0.0, x / Z_m, x * y, -(1.0 + x * x), y,  //
      0.0, -1.0 / Z_m, y / Z_m, 1.0 + y * y, -x * y, -x;
  return L;
}

std::optional<Eigen::VectorXd> IbvsVelocity(const std::vector<IbvsPoint>& points,
                                            const Eigen::MatrixXd& G, double gain_per_s) {
  const int k = static_cast<int>(G.cols());
  if (G.rows() != 6 || k < 1 || !G.allFinite() || !std::isfinite(gain_per_s)) return std::nullopt;
  const int n = static_cast<int>(points.size());
  if (2 * n < k) return std::nullopt;
  Eigen::MatrixXd J(2 * n, k);
  Eigen::VectorXd e(2 * n);
  for (int i = 0; i < n; ++i) {
    const IbvsPoint& p = points[i];
    if (!p.s.allFinite() || !p.s_star.allFinite() || !(p.Z_m > 0.0) || !std::isfinite(p.Z_m)) {
      return std::nullopt;
    }
    J.middleRows<2>(2 * i) = PointInteractionMatrix(p.s.x(), p.s.y(), p.Z_m) * G;
    e.segment<2>(2 * i) = p.s - p.s_star;
  }
  // v = −λ J⁺ e (least squares; minimum norm if the points leave a direction unobservable).
  return Eigen::VectorXd(-gain_per_s * J.completeOrthogonalDecomposition().solve(e));
}

RoboTapServo::RoboTapServo(BottleneckViews views, const kinematics::ArmModel& servo_arm_model,
                           RoboTapServoOptions options)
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
    throw std::invalid_argument("RoboTapServo: the arm model is not the servo arm's");
  }
  std::string why;
  if (!camera::ValidateFrame(views_.wrist_frame, &why)) {
    throw std::invalid_argument("RoboTapServo: bottleneck wrist frame: " + why);
  }
  if (!camera::ValidateMask(views_.wrist_mask, views_.wrist_frame.intrinsics, &why)) {
    throw std::invalid_argument("RoboTapServo: bottleneck wrist mask: " + why);
  }
  extractor_ = perception::MakeFeatureExtractor(options_.features);
  matcher_ = perception::MakeMatcher(options_.matcher);
  // The demo-selected points: features on the object only (RoboTAP's "active" points).
  bottleneck_features_ = extractor_->Extract(views_.wrist_frame.rgb, views_.wrist_mask);
  if (static_cast<int>(bottleneck_features_.size()) < options_.min_points) {
    throw std::invalid_argument("RoboTapServo: only " +
                                std::to_string(bottleneck_features_.size()) +
                                " bottleneck features inside the wrist mask (needs min_points " +
                                std::to_string(options_.min_points) + ")");
  }
  bottleneck_depth_m_.assign(bottleneck_features_.size(), 0.0);
  for (std::size_t i = 0; i < bottleneck_features_.size(); ++i) {
    Eigen::Vector3d p;
    const cv::Point2f& px = bottleneck_features_.keypoints[i].pt;
    if (perception::LiftKeypoint(views_.wrist_frame, px.x, px.y, options_.lifting, &p)) {
      bottleneck_depth_m_[i] = p.z();
    }
  }
}

RoboTapServo::~RoboTapServo() = default;

bool RoboTapServo::Acquire(const camera::RgbdFrame& live, const cv::Mat& gray) {
  ++acquisitions_;
  const perception::FeatureSet features = extractor_->Extract(gray, cv::Mat());
  const std::vector<perception::Match> matches = matcher_->Match(bottleneck_features_, features);
  (void)live;
  live_px_.clear();
  target_.clear();
  for (const perception::Match& m : matches) {
    live_px_.push_back(features.keypoints[m.index_b].pt);
    target_.push_back(m.index_a);
  }
  // The epipolar check needs 8 pairs for a fundamental matrix; fewer are kept as they are (and
  // are below min_points anyway unless min_points < 8).
  if (options_.acquisition_epipolar_px > 0.0 && live_px_.size() >= 8) {
    std::vector<cv::Point2f> star_px;
    star_px.reserve(target_.size());
    for (int i : target_) star_px.push_back(bottleneck_features_.keypoints[i].pt);
    cv::Mat inliers;
    const cv::Mat F = cv::findFundamentalMat(star_px, live_px_, cv::USAC_MAGSAC,
                                             options_.acquisition_epipolar_px, 0.999, 10000,
                                             inliers);
    if (!F.empty() && inliers.total() == live_px_.size()) {
      std::size_t kept = 0;
      for (std::size_t i = 0; i < live_px_.size(); ++i) {
        if (inliers.at<uchar>(static_cast<int>(i)) == 0) continue;
        live_px_[kept] = live_px_[i];
        target_[kept] = target_[i];
        ++kept;
      }
      live_px_.resize(kept);
      target_.resize(kept);
    }
  }
  return static_cast<int>(live_px_.size()) >= options_.min_points;
}

void RoboTapServo::Track(const cv::Mat& gray) {
  if (previous_gray_.empty() || live_px_.empty()) return;
  std::vector<cv::Point2f> forward, backward;
  std::vector<bool> ok_f, ok_b;
  TrackPointsPyramidalLk(previous_gray_, gray, live_px_, options_.klt_window_px,
                         options_.klt_pyramid_levels, options_.klt_max_iterations,
                         options_.klt_epsilon_px, &forward, &ok_f);
  TrackPointsPyramidalLk(gray, previous_gray_, forward, options_.klt_window_px,
                         options_.klt_pyramid_levels, options_.klt_max_iterations,
                         options_.klt_epsilon_px, &backward, &ok_b);
  std::size_t kept = 0;
  for (std::size_t i = 0; i < live_px_.size(); ++i) {
    const cv::Point2f fb = backward[i] - live_px_[i];
    if (!ok_f[i] || !ok_b[i] || std::hypot(fb.x, fb.y) > options_.klt_max_forward_backward_px) {
      continue;
    }
    live_px_[kept] = forward[i];
    target_[kept] = target_[i];
    ++kept;
  }
  live_px_.resize(kept);
  target_.resize(kept);
}

StepRecord RoboTapServo::Step(const StepInputs& in) {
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
  if (stage_ != Stage::kStage1 || in.wrist == nullptr) {
    record.stage = stage_;
    record.compute_ms = WallMs(start);
    return record;
  }
  record.used_wrist = true;
  const camera::RgbdFrame& live = *in.wrist;
  const std::size_t acquisitions_before = static_cast<std::size_t>(acquisitions_);
  cv::Mat gray;
  cv::cvtColor(live.rgb, gray, cv::COLOR_RGB2GRAY);
  Track(gray);
  const bool forced = reacquire_next_;
  reacquire_next_ = false;
  if (forced || static_cast<int>(live_px_.size()) < options_.reacquire_below_points) {
    const std::size_t before = live_px_.size();
    const bool first = acquisitions_ == 0;
    const std::vector<cv::Point2f> kept_px = live_px_;
    const std::vector<int> kept_target = target_;
    if (!Acquire(live, gray) && forced) {
      // A stall's re-acquisition that finds too few pairs keeps the tracks it had.
      live_px_ = kept_px;
      target_ = kept_target;
      record.event = "re-acquisition after a stall found too few matches; tracks kept";
    } else if (static_cast<int>(live_px_.size()) < options_.min_points &&
               static_cast<int>(before) >= options_.min_points) {
      // Matching failed this frame but enough tracks remained: they were replaced, so say so.
      record.event = "re-acquisition found too few matches";
    } else {
      record.event = std::string(first ? "acquired " : "re-acquired ") +
                     std::to_string(live_px_.size()) + " points by matching (" +
                     std::to_string(before) + " tracked)";
    }
  }
  previous_gray_ = gray;
  // A new point set has a new error: progress is measured from it.
  if (static_cast<std::size_t>(acquisitions_) != acquisitions_before) {
    best_mean_px_ = 1e9;
    steps_without_progress_ = 0;
  }

  // IBVS features: s, s* and the depth for L.
  const camera::Intrinsics& K = live.intrinsics;
  const camera::Intrinsics& K_star = views_.wrist_frame.intrinsics;
  std::vector<IbvsPoint> points;
  points.reserve(live_px_.size());
  double sum_px = 0.0;
  for (std::size_t i = 0; i < live_px_.size(); ++i) {
    const cv::Point2f& px_star = bottleneck_features_.keypoints[target_[i]].pt;
    sum_px += std::hypot(live_px_[i].x - px_star.x, live_px_[i].y - px_star.y);
    Eigen::Vector3d p_Cw;
    double Z_m = bottleneck_depth_m_[target_[i]];
    if (perception::LiftKeypoint(live, live_px_[i].x, live_px_[i].y, options_.lifting, &p_Cw)) {
      Z_m = p_Cw.z();
    }
    if (Z_m <= 0.0) continue;
    points.push_back({Normalized(K, live_px_[i]), Normalized(K_star, px_star), Z_m});
  }
  record.wrist_matches = static_cast<int>(live_px_.size());
  record.wrist_inliers = static_cast<int>(points.size());
  {
    std::vector<cv::Point2f> target_px;
    target_px.reserve(live_px_.size());
    for (const int i : target_) target_px.push_back(bottleneck_features_.keypoints[i].pt);
    record.wrist_pairs = SubsamplePairs(target_px, live_px_);
  }
  const double mean_px = live_px_.empty() ? 0.0 : sum_px / static_cast<double>(live_px_.size());
  // The controller's error in metres: the mean |s − s*| scaled by the mean depth (the lateral
  // offset it corresponds to); convergence itself is judged in pixels.
  double sum_s = 0.0, sum_Z_m = 0.0;
  for (const IbvsPoint& p : points) {
    sum_s += (p.s - p.s_star).norm();
    sum_Z_m += p.Z_m;
  }

  const Pose X_RE = model_.TcpPose(q);
  // u = [v_R; ω_z] (4-DoF) or V_RE (6-DoF); V_RE = S u, and the camera twist is A⁻¹ V_RE with
  // A the (linear) camera-twist → TCP-twist map through the calibrated hand-eye.
  const int k = options_.six_dof ? 6 : 4;
  Eigen::MatrixXd S = Eigen::MatrixXd::Zero(6, k);
  if (options_.six_dof) {
    S.setIdentity();
  } else {
    S(0, 0) = S(1, 1) = S(2, 2) = S(5, 3) = 1.0;
  }
  Eigen::Matrix<double, 6, 6> A;
  for (int c = 0; c < 6; ++c) {
    A.col(c) = EndEffectorTwistInBase(X_RE, in.X_ECw, Vector6d::Unit(c));
  }
  std::optional<Eigen::VectorXd> u;
  if (static_cast<int>(points.size()) >= options_.min_points) {
    u = IbvsVelocity(points, A.inverse() * S, options_.gain_per_s);
  }
  record.wrist_ms = WallMs(start);
  if (!u) {
    small_steps_ = 0;
    if (++lost_steps_ >= options_.max_lost_steps) {
      Fail("wrist camera: fewer than " + std::to_string(options_.min_points) +
               " tracked points in " + std::to_string(lost_steps_) +
               " frames in a row (object lost)",
           &record);
    } else if (record.event.empty() && lost_steps_ == 1) {
      record.event = "too few tracked points (" + std::to_string(points.size()) +
                     "): holding still";
    }
    record.stage = stage_;
    record.compute_ms = WallMs(start);
    return record;
  }
  lost_steps_ = 0;
  record.error_translation_m = sum_s * sum_Z_m / std::pow(static_cast<double>(points.size()), 2);
  small_steps_ = mean_px < options_.converged_px ? small_steps_ + 1 : 0;
  if (small_steps_ >= options_.converge_window) {
    stage_ = Stage::kConverged;
    X_RBt_final_ = X_RE;
    record.event = "converged: mean pixel error small";
    record.stage = stage_;
    record.compute_ms = WallMs(start);
    return record;
  }
  if (mean_px < best_mean_px_ - options_.stall_improvement_px) {
    best_mean_px_ = mean_px;
    steps_without_progress_ = 0;
  } else if (++steps_without_progress_ >= options_.stall_steps &&
             stall_reacquisitions_done_ < options_.stall_reacquisitions) {
    ++stall_reacquisitions_done_;
    reacquire_next_ = true;
    char why[160];
    std::snprintf(why, sizeof(why),
                  "IBVS stalled at %.2f px: re-acquiring the points (%d of %d)", mean_px,
                  stall_reacquisitions_done_, options_.stall_reacquisitions);
    record.event = why;
  } else if (steps_without_progress_ >= options_.stall_steps) {
    char why[200];
    std::snprintf(why, sizeof(why),
                  "IBVS stalled: mean pixel error %.2f px (converged below %.2f px) has not "
                  "improved for %d frames; the tracked points disagree (mismatches, drift)",
                  mean_px, options_.converged_px, steps_without_progress_);
    Fail(why, &record);
    record.stage = stage_;
    record.compute_ms = WallMs(start);
    return record;
  }
  Vector6d V_RE = S * (*u);
  if (!options_.six_dof) {
    // Hold the demo bottleneck's tilt (roll/pitch rates of the P-law towards it).
    const Vector6d V_tilt = DecoupledPoseLaw(X_RE, ConstrainToFourDof(X_RE, views_.X_RB),
                                             options_.gain_per_s, options_.gain_per_s);
    V_RE(3) = V_tilt(3);
    V_RE(4) = V_tilt(4);
  }
  V_RE = ClampTwist(V_RE, options_.max_speed_m_s, options_.max_angular_rad_s);
  const kinematics::DifferentialIkResult ik = ik_.Compute(q, V_RE, options_.control_period_s);
  if (ik.ok()) {
    record.V_RE = V_RE;
    record.q_target_rad = ik.q_next_rad;
  } else {
    record.event = std::string("differential IK refused the command: ") + ik.message;
  }
  record.stage = stage_;
  record.compute_ms = WallMs(start);
  return record;
}

void RoboTapServo::Fail(const std::string& why, StepRecord* record) {
  stage_ = Stage::kFailed;
  failure_reason_ = why;
  record->event = "failed: " + why;
}

}  // namespace odil::servo
