#include "odil/servo/three_stage_servo.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <sstream>
#include <stdexcept>

#include "odil/geometry/so3.h"
#include "odil/perception/random_seed.h"

namespace odil::servo {
namespace {

using geometry::Pose;
using geometry::Vector6d;

double WallMs(std::chrono::steady_clock::time_point since) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - since)
      .count();
}

std::string Format(const char* format, double a, double b) {
  char buffer[256];
  std::snprintf(buffer, sizeof(buffer), format, a, b);
  return buffer;
}

/// Rotation about R's z in the swing-twist decomposition of q (twist first): the yaw part of a
/// rotation, well defined unless q turns z by exactly 180°.
double TwistAboutZ(const Eigen::Quaterniond& q) { return 2.0 * std::atan2(q.z(), q.w()); }

void Require(bool ok, const std::string& what) {
  if (!ok) throw std::invalid_argument("ThreeStageServoOptions." + what);
}

}  // namespace

const char* ToString(Stage stage) {
  switch (stage) {
    case Stage::kStage1: return "stage1";
    case Stage::kStage2: return "stage2";
    case Stage::kStage3: return "stage3";
    case Stage::kConverged: return "converged";
    case Stage::kFailed: return "failed";
  }
  return "?";
}

void ThreeStageServoOptions::Validate() const {
  Require(control_period_s > 0.0 && std::isfinite(control_period_s),
          "control_period_s must be > 0");
  Require(gain_translation_per_s > 0.0 && gain_translation_per_s * control_period_s <= 1.0,
          "gain_translation_per_s must be in (0, 1/control_period_s]");
  Require(gain_rotation_per_s > 0.0 && gain_rotation_per_s * control_period_s <= 1.0,
          "gain_rotation_per_s must be in (0, 1/control_period_s]");
  Require(max_speed_m_s > 0.0, "max_speed_m_s must be > 0");
  Require(max_angular_rad_s > 0.0, "max_angular_rad_s must be > 0");
  Require(max_global_failures >= 1, "max_global_failures must be >= 1");
  Require(max_stage1_reruns >= 0, "max_stage1_reruns must be >= 0");
  Require(prior_reached_m > 0.0 && prior_reached_rad > 0.0,
          "prior_reached_m / prior_reached_rad must be > 0");
  Require(stage1_settle_steps >= 0, "stage1_settle_steps must be >= 0");
  Require(stage1_stall_s >= 0.0 && stage1_progress_m > 0.0,
          "stage1_stall_s must be >= 0 and stage1_progress_m > 0");
  Require(rejected_prior_radius_m >= 0.0 && rejected_prior_rad >= 0.0,
          "rejected_prior_radius_m / rejected_prior_rad must be >= 0");
  Require(tentative_after_refusals >= 0, "tentative_after_refusals must be >= 0");
  Require(tentative_min_fitness >= 0.0 && tentative_min_fitness <= 1.0,
          "tentative_min_fitness must be in [0, 1]");
  Require(tentative_min_color_ncc >= -1.0 && tentative_min_color_ncc <= 1.0,
          "tentative_min_color_ncc must be in [-1, 1]");
  Require(tentative_color_weight >= 0.0, "tentative_color_weight must be >= 0");
  Require(stage2_min_inliers >= 3, "stage2_min_inliers must be >= 3");
  Require(stability_window >= 2, "stability_window must be >= 2");
  Require(stage2_max_spread_m > 0.0 && stage2_max_spread_rad > 0.0,
          "stage2_max_spread_m / stage2_max_spread_rad must be > 0");
  Require((prior_std.array() > 0.0).all() && prior_std.allFinite(), "prior_std must be > 0");
  Require(wrist_covariance_scale > 0.0, "wrist_covariance_scale must be > 0");
  Require(wrist_min_std_m > 0.0 && wrist_min_std_rad > 0.0,
          "wrist_min_std_m / wrist_min_std_rad must be > 0");
  Require(stage3_window >= 1, "stage3_window must be >= 1");
  Require(max_consecutive_rejections >= 1, "max_consecutive_rejections must be >= 1");
  Require(converge_window >= 1, "converge_window must be >= 1");
  Require(stage3_max_failures >= 1, "stage3_max_failures must be >= 1");
  Require(stage3_min_inlier_ratio >= 0.0 && stage3_min_inlier_ratio <= 1.0,
          "stage3_min_inlier_ratio must be in [0, 1]");
  Require(stage3_max_rotation_jump_rad > 0.0, "stage3_max_rotation_jump_rad must be > 0");
  Require(max_wrist_failures >= 1, "max_wrist_failures must be >= 1");
  Require(global_recheck_period_s >= 0.0, "global_recheck_period_s must be >= 0");
  Require(std::isfinite(global_latency_s) && global_latency_s >= 0.0 && global_latency_s <= 10.0,
          "global_latency_s must be in [0, 10]");
  Require(object_moved_m > 0.0 && object_moved_rad > 0.0,
          "object_moved_m / object_moved_rad must be > 0");
  Require(timeout_s > 0.0, "timeout_s must be > 0");
  Require(geometry_below_matches >= 0, "geometry_below_matches must be >= 0");
  Require(geometry_min_observed_dofs >= 1 && geometry_min_observed_dofs <= 6,
          "geometry_min_observed_dofs must be in [1, 6]");
  Require(geometry_covariance_scale > 0.0 && std::isfinite(geometry_covariance_scale),
          "geometry_covariance_scale must be > 0");
  geometry.Validate();
  stage3_entry.Validate();
  ukf.Validate();
  ik.Validate();
  segmenter.Validate();
  wrist.Validate();
  law.Validate();
  homography.Validate();
}

ThreeStageServo::ThreeStageServo(BottleneckViews views, const kinematics::ArmModel& model,
                                 ThreeStageServoOptions options)
    : views_(std::move(views)),
      model_(model),
      options_(std::move(options)),
      ik_(model,
          [&] {
            kinematics::DifferentialIkOptions ik = options_.ik;
            // 4-DoF control still servoes the tilt, to the demo bottleneck's (see
            // ConstrainToFourDof), so the differential IK always tracks the full twist.
            ik.mode = kinematics::IkMode::k6Dof;
            return ik;
          }()),
      ukf_([&] {
        estimation::DelayedMeasurementUkfOptions ukf;
        ukf.filter = options_.ukf;
        // Long enough for a global result (its latency after hand-over) plus the wrist frames'
        // largest age; an invalid latency is named by Validate below.
        const double latency_s = options_.global_latency_s;
        ukf.history_s = 2.0 + (std::isfinite(latency_s) ? std::clamp(latency_s, 0.0, 10.0) : 0.0);
        return ukf;
      }()) {
  options_.Validate();
  if (model.arm() != views_.servo_arm) {
    throw std::invalid_argument("ThreeStageServo: the arm model is not the servo arm's");
  }
  segmenter_ = std::make_unique<perception::ClusterSegmenter>(
      views_.global_frame, views_.global_mask, options_.segmenter);
  registration_ = std::make_unique<perception::GlobalRegistration>(
      views_.global_frame, views_.global_mask, options_.registration);
  wrist_ = std::make_unique<perception::WristPoseEstimator>(views_.wrist_frame,
                                                            views_.wrist_mask, options_.wrist);
  homography_ = std::make_unique<perception::HomographyEstimator>(
      views_.wrist_frame, views_.wrist_mask, options_.homography);
  if (options_.use_geometry && options_.geometry_below_matches > 0) {
    geometry_ = std::make_unique<perception::WristGeometryEstimator>(
        views_.wrist_frame, views_.wrist_mask, options_.geometry);
  }
  // The worker uses only the segmenter and the registration, which nothing else calls once
  // the servo runs. The loop's geometric measurement calls Open3D meanwhile, on data of its
  // own and without drawing from Open3D's process-wide random engine (which the worker's calls
  // seed, random_seed.h), so the two do not interfere.
  global_worker_ = std::make_unique<GlobalWorker>(
      [segmenter = segmenter_.get(),
       registration = registration_.get()](const camera::RgbdFrame& frame) {
        perception::UseOneLibraryThread();  // This thread's OpenMP setting.
        GlobalObservation observation;
        observation.segmentation = segmenter->Segment(frame);
        if (observation.segmentation.ok()) {
          observation.candidates =
              perception::RegisterEachCandidate(*registration, frame, observation.segmentation);
        }
        return observation;
      },
      options_.global_when_ready ? GlobalDelivery::kWhenReady : GlobalDelivery::kModelled,
      options_.global_latency_s);
}

ThreeStageServo::~ThreeStageServo() = default;

bool ThreeStageServo::WantsGlobalFrame(double t_s) const {
  switch (stage_) {
    case Stage::kStage1:
      return !X_RBt_prior_.has_value() && !global_worker_->busy();
    case Stage::kStage2:
    case Stage::kStage3:
      return options_.global_recheck_period_s > 0.0 && !global_worker_->busy() &&
             t_s - last_global_check_t_s_ >= options_.global_recheck_period_s - 1e-9;
    default:
      return false;
  }
}

bool ThreeStageServo::WantsWristFrame() const { return !done(); }

StepRecord ThreeStageServo::Step(const StepInputs& in) {
  const auto start = std::chrono::steady_clock::now();
  StepRecord record;
  record.t_s = in.t_s;
  const robot::ArmJoints& q = in.joint_state.q(views_.servo_arm);
  record.q_target_rad = q;  // Hold still unless a stage commands motion.
  if (t_start_s_ < 0.0) t_start_s_ = in.t_s;
  if (!done() && in.t_s - t_start_s_ > options_.timeout_s) {
    Fail(Format("timeout: not converged after %.1f s (limit %.1f s)", in.t_s - t_start_s_,
                options_.timeout_s) +
             " in " + ToString(stage_) + " (" + WristSummary() + ")",
         &record);
  }
  const Pose X_RE = model_.TcpPose(q);
  std::optional<GlobalObservation> global;
  if (!done()) global = GlobalPerception(in, &record);
  const double waited_ms = global ? global->waited_ms : 0.0;
  const bool over_latency = global && global->over_latency;
  const double global_compute_ms = global ? global->compute_ms : 0.0;
  switch (stage_) {
    case Stage::kStage1:
      Stage1(in, &global, X_RE, &record);
      break;
    case Stage::kStage2: Stage2(in, X_RE, &record); break;
    case Stage::kStage3: Stage3(in, X_RE, &record); break;
    default: break;
  }
  // A result that stage 1 did not take is a re-check.
  if ((stage_ == Stage::kStage2 || stage_ == Stage::kStage3) && global) {
    CheckObjectMoved(*global, &record);
  }
  if (over_latency) {
    // The model the trial's timing rests on did not hold on this machine: say so in the log
    // (the decision above used the modelled delivery all the same).
    record.event += (record.event.empty() ? "" : "; ") +
                    Format("global perception took %.0f ms, above the modelled latency (%.0f ms)",
                           global_compute_ms, 1e3 * options_.global_latency_s);
  }
  record.stage = stage_;
  last_step_t_s_ = in.t_s;
  // What the step would take on a robot that runs in real time: its own work, plus the part of
  // the worker's compute time beyond the modelled latency (the periods since hand-over pass in
  // real time there, not in the few milliseconds the simulation takes for them). So with
  // global_latency_s 0 the registration counts in full, as in a loop that runs it itself.
  const double beyond_latency_ms =
      options_.global_when_ready
          ? 0.0
          : std::max(0.0, global_compute_ms - 1e3 * options_.global_latency_s);
  record.compute_ms = std::max(0.0, WallMs(start) - waited_ms) + beyond_latency_ms;
  return record;
}

std::optional<GlobalObservation> ThreeStageServo::GlobalPerception(const StepInputs& in,
                                                                   StepRecord* record) {
  if (in.global != nullptr && !global_worker_->busy()) {
    global_worker_->Submit(*in.global, in.X_RCg, in.t_s);
    last_global_check_t_s_ = in.t_s;
  }
  std::optional<GlobalObservation> observation = global_worker_->Poll(in.t_s);
  if (observation) {
    record->used_global = true;
    record->global_ms = observation->compute_ms;  // The worker's time, not the loop's.
  }
  return observation;
}

// --- Stage 1 ---------------------------------------------------------------------------------

void ThreeStageServo::Stage1(const StepInputs& in, std::optional<GlobalObservation>* global,
                             const Pose& X_RE, StepRecord* record) {
  if (!X_RBt_prior_) {
    if (!global->has_value()) return;  // Hold still until the global camera's result is due.
    const GlobalObservation observation = std::move(**global);
    global->reset();  // Taken: not a re-check.
    const bool allow_tentative = options_.tentative_after_refusals > 0 &&
                                 global_failures_ >= options_.tentative_after_refusals;
    X_RBt_prior_ = GlobalPrior(observation, record, allow_tentative);
    if (!X_RBt_prior_) {
      if (++global_failures_ >= options_.max_global_failures) {
        // Where the wrist camera turned priors down, its reason is the real one (a plain
        // object: no features to confirm a right prior with, issue 21).
        Fail("global camera: the task object was not found in " + std::to_string(global_failures_) +
                 " frames in a row (" + record->event + ")" +
                 (rejected_priors_.empty()
                      ? std::string()
                      : "; the wrist camera rejected " + std::to_string(rejected_priors_.size()) +
                            " prior(s): " + WristSummary()),
             record);
      }
      return;
    }
    global_failures_ = 0;
    steps_at_prior_ = 0;
    stage1_best_error_m_ = std::numeric_limits<double>::infinity();
    stage1_best_t_s_ = in.t_s;
    wrist_window_.clear();
    if (!prior_tentative_) record->event = "stage 1: prior from the global camera";
  }
  record->X_RBt_estimate = *X_RBt_prior_;

  // The wrist camera is tried on every step; stage 2 starts once it is stable (Section III-C).
  if (in.wrist != nullptr) {
    const auto estimate = WristEstimate(in, record);
    const Pose X_RE_frame = model_.TcpPose(in.wrist_joint_state.q(views_.servo_arm));
    std::optional<Pose> sample;
    if (estimate && estimate->num_inliers >= options_.stage2_min_inliers) {
      sample = perception::BottleneckFromWristEstimate(X_RE_frame, in.X_ECw, estimate->X_CwCwB);
    } else if (WantsGeometry() && NearPrior(X_RE)) {
      // Too few features to verify the prior (a plain object): does the object's shape agree
      // with it? The registration starts from the prior, so a right prior is confirmed and
      // refined, a wrong one finds no surface to fit (issue 21). Only near the prior, as the
      // paper verifies it there: on the way, a printed object seen small and far has too few
      // matches too (8-13 at 30 cm on insert_pencil), and its features, not its shape, should
      // start stage 2 once it is close.
      const auto geometric = GeometryEstimate(in, *X_RBt_prior_, record);
      if (geometric && geometric->observed_dofs >= options_.geometry_min_observed_dofs) {
        sample = perception::BottleneckFromWristEstimate(X_RE_frame, in.X_ECw, geometric->X_CwCwB);
      }
    }
    if (sample) {
      wrist_window_.push_back(
          {ConstrainToFourDof(*sample), estimate ? estimate->num_inliers : 0, WristStamp(in)});
      while (static_cast<int>(wrist_window_.size()) > options_.stability_window) {
        wrist_window_.pop_front();
      }
    } else {
      wrist_window_.clear();  // "Stable" means consecutive confident estimates.
    }
    if (static_cast<int>(wrist_window_.size()) == options_.stability_window) {
      // Spread: RMS distance of the window's estimates from the latest one.
      double sum_m2 = 0.0, sum_rad2 = 0.0;
      for (const WristSample& s : wrist_window_) {
        sum_m2 += std::pow(geometry::TranslationDistance(s.X_RBt, wrist_window_.back().X_RBt), 2);
        sum_rad2 += std::pow(geometry::RotationDistance(s.X_RBt, wrist_window_.back().X_RBt), 2);
      }
      const double n = static_cast<double>(wrist_window_.size() - 1);
      if (std::sqrt(sum_m2 / n) <= options_.stage2_max_spread_m &&
          std::sqrt(sum_rad2 / n) <= options_.stage2_max_spread_rad) {
        EnterStage2(record);
        // This frame's features are measured already: fused once, by the stage-2 step.
        if (stage_ == Stage::kStage2) Stage2OnEstimate(in, X_RE, estimate, record);
        return;
      }
    }
  }

  const Pose& X_RBt = *X_RBt_prior_;
  record->error_translation_m = geometry::TranslationDistance(X_RE, X_RBt);
  record->error_rotation_rad = geometry::RotationDistance(X_RE, X_RBt);
  // Progress in one number: 1 rad of rotation counts as 10 cm (the wrist camera's distance
  // to the object), so that a slow turn at a reached position is progress too.
  constexpr double kMetresPerRad = 0.1;
  const double error_m =
      record->error_translation_m + kMetresPerRad * record->error_rotation_rad;
  if (error_m <= stage1_best_error_m_ - options_.stage1_progress_m) {
    stage1_best_error_m_ = error_m;
    stage1_best_t_s_ = in.t_s;
  }
  const bool at_prior = record->error_translation_m < options_.prior_reached_m &&
                        record->error_rotation_rad < options_.prior_reached_rad;
  // Within 2 progress steps of the prior the wrist camera already has the object in view.
  const bool stalled = !at_prior && options_.stage1_stall_s > 0.0 &&
                       error_m > 2.0 * options_.stage1_progress_m &&
                       in.t_s - stage1_best_t_s_ > options_.stage1_stall_s;
  if (stalled || (at_prior && ++steps_at_prior_ > options_.stage1_settle_steps)) {
    // At the prior and still no stable wrist view: the prior is wrong or the object is out of
    // the wrist camera's view. Re-run stage 1 (Section IV-B) from a fresh global frame. A prior
    // the TCP cannot get to is given up the same way.
    rejected_priors_.push_back(X_RBt);
    const std::string what = stalled ? Format("the TCP made no progress towards the prior "
                                              "for %.1f s (%.0f mm from it)",
                                              options_.stage1_stall_s,
                                              1e3 * record->error_translation_m)
                                     : std::string("the wrist camera does not see the object "
                                                   "at the prior");
    if (stage1_reruns_ >= options_.max_stage1_reruns) {
      Fail("wrist camera: the task object was not found from the global prior after " +
               std::to_string(stage1_reruns_ + 1) + " runs of stage 1 (the last prior " +
               (prior_tentative_ ? "tentative" : "accepted by the gates") + ": " + what + "; " +
               WristSummary() + ")",
           record);
      return;
    }
    ++stage1_reruns_;
    EnterStage1(what + ": re-running stage 1", record);
    return;
  }
  Command(in.joint_state.q(views_.servo_arm), PoseLaw(X_RE, X_RBt), record);
}

bool ThreeStageServo::NearPrior(const Pose& X_RE) const {
  return X_RBt_prior_ &&
         geometry::TranslationDistance(X_RE, *X_RBt_prior_) < 2.0 * options_.prior_reached_m &&
         geometry::RotationDistance(X_RE, *X_RBt_prior_) < 2.0 * options_.prior_reached_rad;
}

bool ThreeStageServo::NearRejectedPrior(const Pose& X_RBt) const {
  for (const Pose& X_RBr : rejected_priors_) {
    if (geometry::TranslationDistance(X_RBt, X_RBr) <= options_.rejected_prior_radius_m &&
        geometry::RotationDistance(X_RBt, X_RBr) <= options_.rejected_prior_rad) {
      return true;
    }
  }
  return false;
}

std::optional<Pose> ThreeStageServo::GlobalPrior(const GlobalObservation& observation,
                                                 StepRecord* record, bool allow_tentative) {
  const perception::SegmentationResult& segmentation = observation.segmentation;
  if (!segmentation.ok()) {
    record->event = "global segmentation refused: " + segmentation.message;
    return std::nullopt;
  }
  // The best candidate and the segmenter's alternatives, verified by registration (a look-alike
  // distractor can outscore the task object in the segmenter; docs/stage1.md).
  const std::vector<perception::CandidateRegistration>& all = observation.candidates;
  const perception::GlobalRegistrationOptions& ro = registration_->options();
  // Eq. (2) with the calibration at hand-over, then the 4-DoF constraint: a yawed object moves
  // the bottleneck by a yaw.
  auto prior_of = [&](const perception::RegistrationResult& r) {
    return ConstrainToFourDof(
        perception::BottleneckPriorFromGlobal(observation.X_RCg, r.dX_CgO, views_.X_RB));
  };
  // The accepted result with the best selection score whose prior was not rejected before.
  std::optional<Pose> best_prior;
  const perception::RegistrationResult* best_result = nullptr;
  double best_score = -std::numeric_limits<double>::infinity();
  int skipped = 0;
  for (const perception::CandidateRegistration& c : all) {
    if (!c.result.ok()) continue;
    const Pose X_RBt = prior_of(c.result);
    if (NearRejectedPrior(X_RBt)) {
      ++skipped;
      continue;
    }
    const double score = perception::CandidateSelectionScore(ro, c.result);
    if (score > best_score) {
      best_score = score;
      best_prior = X_RBt;
      best_result = &c.result;
    }
  }
  if (best_prior) {
    prior_tentative_ = false;
    record->global_pairs = RegistrationPixelPairs(views_.global_frame, views_.global_mask,
                                                  best_result->dX_CgO, observation.intrinsics);
    return best_prior;
  }
  // Every candidate refused by the gates (or already rejected by the wrist camera): the best
  // refused pose may still be right (a tilted or half-hidden object, a print seen at a grazing
  // angle lowers fitness and NCC); the wrist camera decides (Section IV-B's re-run of stage 1).
  std::string why;
  for (const perception::CandidateRegistration& c : all) {
    if (c.result.ok()) continue;
    why += why.empty() ? "" : "; ";
    if (c.alternative >= 0) {
      why += "candidate " +
             std::to_string(
                 segmentation.alternatives[static_cast<std::size_t>(c.alternative)].candidate) +
             ": ";
    }
    why += c.result.message;
  }
  if (skipped > 0) {
    why += (why.empty() ? "" : "; ") + std::to_string(skipped) +
           " accepted prior(s) already rejected by the wrist camera";
  }
  if (allow_tentative) {
    const perception::CandidateRegistration* pick = nullptr;
    std::optional<Pose> pick_prior;
    double pick_rank = -std::numeric_limits<double>::infinity();
    for (const perception::CandidateRegistration& c : all) {
      const perception::RegistrationResult& r = c.result;
      const bool has_pose = r.status == perception::RegistrationStatus::kLowFitness ||
                            r.status == perception::RegistrationStatus::kHighRmse ||
                            r.status == perception::RegistrationStatus::kColorMismatch;
      if (!has_pose || r.fitness < options_.tentative_min_fitness ||
          r.color_ncc < options_.tentative_min_color_ncc ||
          r.inlier_rmse_m > ro.max_inlier_rmse_m) {
        continue;
      }
      const Pose X_RBt = prior_of(r);
      if (NearRejectedPrior(X_RBt)) continue;
      const double rank = r.fitness + options_.tentative_color_weight * r.color_ncc;
      if (rank > pick_rank) {
        pick_rank = rank;
        pick = &c;
        pick_prior = X_RBt;
      }
    }
    if (pick != nullptr) {
      prior_tentative_ = true;
      record->global_pairs = RegistrationPixelPairs(views_.global_frame, views_.global_mask,
                                                    pick->result.dX_CgO, observation.intrinsics);
      record->event = Format("stage 1: tentative prior (fitness %.2f, NCC %.2f; refused: ",
                             pick->result.fitness, pick->result.color_ncc) +
                      why + "), for the wrist camera to verify";
      return pick_prior;
    }
  }
  record->event = "global registration refused: " +
                  (why.empty() ? std::string("no candidate mask") : why);
  return std::nullopt;
}

std::optional<perception::WristEstimate> ThreeStageServo::WristEstimate(const StepInputs& in,
                                                                         StepRecord* record) {
  const auto start = std::chrono::steady_clock::now();
  record->used_wrist = true;
  perception::WristEstimate estimate = wrist_->Estimate(*in.wrist, cv::Mat(), wrist_roi_);
  record->wrist_ms += WallMs(start);
  record->wrist_matches = estimate.num_unidirectional;
  record->wrist_inliers = estimate.num_inliers;
  record->wrist_pairs =
      SubsamplePairs(estimate.inlier_pixels_bottleneck, estimate.inlier_pixels_live);
  last_wrist_matches_ = estimate.num_unidirectional;
  last_features_ = "the wrist camera found " + std::to_string(estimate.num_unidirectional) +
                   " feature matches on the task object, " + std::to_string(estimate.num_inliers) +
                   " of them inliers (stage 2 needs " +
                   std::to_string(options_.stage2_min_inliers) + ")";
  if (!estimate.ok()) {
    wrist_roi_ = cv::Rect();
    return std::nullopt;
  }
  wrist_roi_ = estimate.live_object_roi;
  return estimate;
}

bool ThreeStageServo::WantsGeometry() const {
  return geometry_ != nullptr && last_wrist_matches_ < options_.geometry_below_matches;
}

std::optional<perception::WristGeometryEstimate> ThreeStageServo::GeometryEstimate(
    const StepInputs& in, const Pose& X_RBt_guess, StepRecord* record) {
  const auto start = std::chrono::steady_clock::now();
  const Pose X_RE_frame = model_.TcpPose(in.wrist_joint_state.q(views_.servo_arm));
  perception::WristGeometryEstimate estimate = geometry_->Estimate(
      *in.wrist, perception::WristDeltaFromBottleneck(X_RE_frame, in.X_ECw, X_RBt_guess));
  record->wrist_ms += WallMs(start);
  record->geometry_fitness = estimate.fitness;
  record->geometry_dofs = estimate.ok() ? estimate.observed_dofs : -1;
  last_geometry_ = "the geometric measurement: " + estimate.message;
  if (estimate.ok() && !estimate.unobserved.empty()) {
    last_geometry_ += " (unobserved, held at the estimate: " + estimate.unobserved + ")";
  }
  if (!estimate.ok()) return std::nullopt;
  return estimate;
}

std::string ThreeStageServo::WristSummary() const {
  if (last_features_.empty()) return "the wrist camera has not been read";
  return last_features_ + (last_geometry_.empty() ? "" : "; " + last_geometry_);
}

// --- Stage 2 ---------------------------------------------------------------------------------

void ThreeStageServo::EnterStage2(StepRecord* record) {
  stage_ = Stage::kStage2;
  wrist_failures_ = 0;
  stage3_small_steps_ = 0;
  const geometry::Matrix6d P_prior = options_.prior_std.array().square().matrix().asDiagonal();
  // The bottleneck is static, so the prior holds from the window's first frame on.
  const double t_init_s = wrist_window_.empty() ? last_step_t_s_ : wrist_window_.front().stamp_s;
  const auto init = ukf_.Initialize(t_init_s, *X_RBt_prior_, P_prior);
  if (!init.ok()) {
    Fail(std::string("UKF refused the global prior: ") + init.message, record);
    return;
  }
  // The window's earlier estimates are the first measurements, with the filter's default
  // covariance. The last one is this frame's; fusing it here too would count it twice.
  const geometry::Matrix6d R_window =
      options_.ukf.default_measurement_std.array().square().matrix().asDiagonal();
  const int earlier = static_cast<int>(wrist_window_.size()) - 1;
  int rejected = 0;
  for (int i = 0; i < earlier; ++i) {
    const WristSample& s = wrist_window_[i];
    if (!ukf_.Update(s.stamp_s, s.X_RBt, R_window).accepted()) ++rejected;
  }
  record->event = "stage 2: wrist camera stable";
  if (earlier > 0 && rejected == earlier) {
    // The stable, confident wrist estimates contradict the prior beyond the gate: the global
    // estimate was wrong (a flip, a calibration error). Restart the filter on the wrist camera.
    // On the last of them: this frame's is fused by the step that follows.
    const WristSample& last_earlier = wrist_window_[earlier - 1];
    const auto restart = ukf_.Initialize(last_earlier.stamp_s, last_earlier.X_RBt, P_prior * 0.25);
    (void)restart;
    record->event += "; global prior contradicted by the wrist camera, filter restarted on it";
  }
}

void ThreeStageServo::Stage2(const StepInputs& in, const Pose& X_RE, StepRecord* record) {
  std::optional<perception::WristEstimate> estimate;
  if (in.wrist != nullptr) estimate = WristEstimate(in, record);
  Stage2OnEstimate(in, X_RE, estimate, record);
}

void ThreeStageServo::Stage2OnEstimate(const StepInputs& in, const Pose& X_RE,
                                       const std::optional<perception::WristEstimate>& estimate,
                                       StepRecord* record) {
  (void)ukf_.AdvanceTo(in.t_s);
  if (in.wrist != nullptr) {
    if (estimate) {
      (void)FuseWrist(in, estimate->X_CwCwB, estimate->covariance, options_.wrist_covariance_scale,
                      record);
    }
    // The second measurement model (issue 21): the object's shape, where its print gives too
    // few features. It starts from the posterior that the features (if any) just updated, and
    // its covariance holds what the shape does not fix at the filter's value.
    std::optional<perception::WristGeometryEstimate> geometric;
    if (WantsGeometry()) {
      geometric = GeometryEstimate(in, ukf_.robot_from_test_bottleneck(), record);
      if (geometric) {
        (void)FuseWrist(in, geometric->X_CwCwB, geometric->covariance,
                        options_.geometry_covariance_scale, record);
      }
    }
    if (!estimate && !geometric && ++wrist_failures_ >= options_.max_wrist_failures) {
      EnterStage1("wrist camera lost the task object in stage 2 (" + WristSummary() + ")", record);
      return;
    }
  }
  const Pose X_RBt = ConstrainToFourDof(ukf_.robot_from_test_bottleneck());
  record->X_RBt_estimate = X_RBt;
  record->error_translation_m = geometry::TranslationDistance(X_RE, X_RBt);
  record->error_rotation_rad = geometry::RotationDistance(X_RE, X_RBt);
  const estimation::RelativePoseCheck check =
      ukf_.filter().CheckRelativePose(X_RE, in.X_ECw, options_.stage3_entry);
  stage3_small_steps_ = check.small ? stage3_small_steps_ + 1 : 0;
  if (stage3_small_steps_ >= options_.stage3_window) {
    EnterStage3(record);
    return;  // Hold this step; stage 3 starts from the next frame.
  }
  Command(in.joint_state.q(views_.servo_arm), PoseLaw(X_RE, X_RBt), record);
}

bool ThreeStageServo::FuseWrist(const StepInputs& in, const Pose& X_CwCwB,
                                const geometry::Matrix6d& cov_CwCwB, double scale,
                                StepRecord* record) {
  // Lifted from where the camera was when the frame was taken (StepInputs).
  const Pose X_RE_frame = model_.TcpPose(in.wrist_joint_state.q(views_.servo_arm));
  const Pose z =
      ConstrainToFourDof(perception::BottleneckFromWristEstimate(X_RE_frame, in.X_ECw, X_CwCwB));
  geometry::Matrix6d R = scale * perception::BottleneckCovarianceFromWristEstimate(
                                     X_RE_frame, in.X_ECw, X_CwCwB, cov_CwCwB);
  for (int i = 0; i < 3; ++i) {
    R(i, i) = std::max(R(i, i), options_.wrist_min_std_m * options_.wrist_min_std_m);
    R(i + 3, i + 3) =
        std::max(R(i + 3, i + 3), options_.wrist_min_std_rad * options_.wrist_min_std_rad);
  }
  // At the frame's capture time: a global result fused meanwhile may be stamped later.
  const double stamp_s = WristStamp(in);
  const auto update = ukf_.Update(stamp_s, z, R);
  if (update.accepted()) {
    wrist_failures_ = 0;
    return true;
  }
  if (ukf_.filter().consecutive_rejections() >= options_.max_consecutive_rejections) {
    const auto restart = ukf_.Initialize(stamp_s, z, R * 4.0);
    (void)restart;
    record->event = "stage " + std::string(stage_ == Stage::kStage3 ? "3" : "2") +
                    ": wrist estimates keep contradicting the filter; restarted on them";
  }
  return false;
}

// --- Stage 3 ---------------------------------------------------------------------------------

void ThreeStageServo::EnterStage3(StepRecord* record) {
  stage_ = Stage::kStage3;
  stage3_failures_ = 0;
  stage3_errors_.clear();
  last_raw_theta_u_.reset();
  bidirectional_ = false;
  stage3_geometry_ = false;
  homography_->Reset();
  record->event = "stage 3: posterior relative pose small";
}

void ThreeStageServo::Stage3(const StepInputs& in, const Pose& X_RE, StepRecord* record) {
  record->X_RBt_estimate = X_RE;
  if (in.wrist == nullptr) return;
  const auto start = std::chrono::steady_clock::now();
  record->used_wrist = true;
  // Bi-directional filtering uses the bottleneck mask on the live image (the estimator dilates
  // it), as the paper assumes once e is small.
  if (stage3_geometry_) {
    Stage3Geometry(in, X_RE, record);
    return;
  }
  const perception::HomographyEstimate h =
      homography_->Estimate(*in.wrist, cv::Mat(), bidirectional_);
  record->wrist_ms += WallMs(start);
  if (geometry_ != nullptr && h.num_unidirectional < options_.geometry_below_matches) {
    // Too few features on the object for a homography (a plain object): finish on its shape.
    stage3_geometry_ = true;
    stage3_errors_.clear();
    last_features_ = "the wrist camera found " + std::to_string(h.num_unidirectional) +
                     " feature matches on the task object in stage 3 (the homography uses " +
                     std::to_string(options_.geometry_below_matches) + ")";
    record->event = "stage 3: " + std::to_string(h.num_unidirectional) +
                    " feature matches, too few for the homography; on the wrist depth";
    Stage3Geometry(in, X_RE, record);
    return;
  }
  record->wrist_matches = h.num_unidirectional;
  record->wrist_inliers = h.num_inliers;
  record->wrist_pairs = SubsamplePairs(h.inlier_pixels_bottleneck, h.inlier_pixels_live);
  std::string refusal;
  if (!h.ok()) {
    refusal = h.message;
  } else if (h.num_inliers < options_.stage3_min_inlier_ratio * h.num_unidirectional) {
    refusal = "only " + std::to_string(h.num_inliers) + " of " +
              std::to_string(h.num_unidirectional) + " matches are homography inliers";
  } else if (!stage3_errors_.empty()) {
    // Consistent with the last used frame, or with the previous raw estimate (so that one wrong
    // frame that was used cannot lock out every correct one after it).
    const double jump_used = (h.e.tail<3>() - stage3_errors_.back().tail<3>()).norm();
    const double jump_raw = last_raw_theta_u_
                                ? (h.e.tail<3>() - *last_raw_theta_u_).norm()
                                : std::numeric_limits<double>::infinity();
    if (std::min(jump_used, jump_raw) > options_.stage3_max_rotation_jump_rad) {
      refusal = Format("θu jumped by %.3f rad (limit %.3f)", std::min(jump_used, jump_raw),
                       options_.stage3_max_rotation_jump_rad);
    }
  }
  if (h.ok()) last_raw_theta_u_ = h.e.tail<3>();
  if (!refusal.empty()) {
    // Occlusion, a bad frame or a wrong plane: hold still and wait (Section IV-B: the
    // controller "occasionally recovered from these situations over time"); fall back to
    // stage 2 if it lasts.
    if (++stage3_failures_ >= options_.stage3_max_failures) {
      stage_ = Stage::kStage2;
      stage3_small_steps_ = 0;
      wrist_failures_ = 0;
      record->event = "stage 3: no usable homography for " + std::to_string(stage3_failures_) +
                      " frames (" + refusal + "); back to stage 2";
    }
    return;
  }
  stage3_failures_ = 0;
  Vector6d e = h.e;
  if (!options_.six_dof) {
    // 4-DoF (x, y, z, yaw; the paper's 4-DoF conditions): the tilt is known and held, so the
    // only rotation left to servo is the yaw about R's z. Keep θu's component along R's z
    // expressed in Cw (the same in CwB: both cameras have the demo tilt) and drop its roll and
    // pitch: they are measurement error, and the worst-conditioned part of H on a narrow
    // object (on insert_pencil's 26 mm wide sharpener the full |θu| stayed at 0.6-2.6° per frame
    // through 55 s of stage 3, the true error ~0.5°). Kept, they (a) held |θu| above the
    // convergence threshold until the timeout and (b) biased the translation, since the 2.5-D
    // law's v compensates for a rotation (Z*[ρm]× L_ω⁻¹ θu) that the tilt-holding law never
    // makes. docs/servo.md has the measurements.
    const Pose X_RCw = X_RE * in.X_ECw;
    const Eigen::Vector3d z_R_in_Cw = X_RCw.rotation().inverse() * Eigen::Vector3d::UnitZ();
    const Eigen::Vector3d theta_u = e.tail<3>();
    e.tail<3>() = theta_u.dot(z_R_in_Cw) * z_R_in_Cw;
  } else if (options_.stage3_tilt_from_depth) {
    // 6-DoF: θu about the optical axis from H (well conditioned in the image), about the
    // camera's x and y from the 3-D inliers (Kabsch with both depth images): on a narrow object
    // H's tilt trades off against translation and the law drifted along that valley (the
    // option's comment has the numbers). For small rotations the axis components add.
    if (h.depth_rotation_ok) {
      const Eigen::Vector3d z_Cw = Eigen::Vector3d::UnitZ();
      const Eigen::Vector3d& tilt = h.theta_u_depth;
      e.tail<3>() = e.tail<3>().dot(z_Cw) * z_Cw + (tilt - tilt.dot(z_Cw) * z_Cw);
    } else if (record->event.empty()) {
      record->event = "stage 3: too few depth pairs (" + std::to_string(h.num_depth_pairs) +
                      "); tilt from the homography";
    }
  }
  const bool converged = Stage3Converged(e);
  record->error_translation_m = e.head<3>().norm();  // |ρm - m*| incl. ρ - 1 (normalized).
  record->error_rotation_rad = e.tail<3>().norm();
  if (!bidirectional_ && perception::BidirectionalFilteringApplies(e, options_.homography)) {
    bidirectional_ = true;
    record->event = "stage 3: bi-directional filtering on";
  }
  if (converged) {
    stage_ = Stage::kConverged;
    X_RBt_final_ = X_RE;
    record->event = "converged";
    return;
  }
  // v = -λ L̂⁻¹ e in the camera frame (Z* from the bottleneck depth), then the TCP twist in R
  // through the calibrated hand-eye and FK.
  const TwoHalfDCommand command = TwoHalfDVelocity(e, h.m_star, h.Z_star_m, options_.law);
  if (!command.ok()) {
    record->event = std::string("stage 3: 2.5-D law refused e: ") + command.message;
    return;
  }
  Vector6d V_RE = EndEffectorTwistInBase(X_RE, in.X_ECw, command.V_Cw);
  if (!options_.six_dof) {
    // 4-DoF: the 2.5-D law's translation and yaw; the tilt is held at the demo bottleneck's.
    const Vector6d V_tilt = PoseLaw(X_RE, ConstrainToFourDof(X_RE));
    V_RE(3) = V_tilt(3);
    V_RE(4) = V_tilt(4);
  }
  Command(in.joint_state.q(views_.servo_arm), V_RE, record);
}

void ThreeStageServo::Stage3Geometry(const StepInputs& in, const Pose& X_RE, StepRecord* record) {
  // The registration is noisier frame to frame than a homography (a few mm in the plane of a
  // top-down view, where only the silhouette's depth edges fix it) and can jump to another fit
  // of a symmetric shape, so it goes through the filter as in stage 2: averaged, gated, and
  // with what the shape does not fix held at the filter's value (the global prior's).
  (void)ukf_.AdvanceTo(in.t_s);
  const auto geometric = GeometryEstimate(in, ukf_.robot_from_test_bottleneck(), record);
  const bool fused = geometric && FuseWrist(in, geometric->X_CwCwB, geometric->covariance,
                                            options_.geometry_covariance_scale, record);
  if (!fused) {
    if (++stage3_failures_ >= options_.stage3_max_failures) {
      stage_ = Stage::kStage2;
      stage3_small_steps_ = 0;
      wrist_failures_ = 0;
      record->event = "stage 3: no usable registration for " + std::to_string(stage3_failures_) +
                      " frames (" +
                      (geometric ? std::string("rejected by the filter's gate") : last_geometry_) +
                      "); back to stage 2";
    }
    return;
  }
  stage3_failures_ = 0;
  const Pose X_RBt = ConstrainToFourDof(ukf_.robot_from_test_bottleneck());
  record->X_RBt_estimate = X_RBt;
  // The error in the homography's units, so that the same thresholds apply: the TCP's way to
  // the posterior bottleneck (in the TCP frame, over the object's depth at the bottleneck, as
  // e_ν's ρm - m* is a displacement over Z*) and its turn. Taken from the 4-DoF-constrained
  // bottleneck, it holds only what the law controls: a tilt error of the registration (held,
  // not servoed, in 4-DoF) would otherwise stay in e for ever.
  const double Z_star_m = geometry_->centroid_in_bottleneck_camera().z();
  const Pose X_EBt = X_RE.inverse() * X_RBt;
  Vector6d e;
  e.head<3>() = X_EBt.translation() / Z_star_m;
  e.tail<3>() = geometry::LogSO3(X_EBt.rotation());
  record->error_translation_m = e.head<3>().norm();
  record->error_rotation_rad = e.tail<3>().norm();
  if (Stage3Converged(e)) {
    stage_ = Stage::kConverged;
    X_RBt_final_ = X_RE;
    record->event =
        "converged (on the wrist depth" +
        (geometric->unobserved.empty()
             ? std::string(")")
             : "; not observed by the shape, held at the filter's prior: " + geometric->unobserved +
                   ")");
    return;
  }
  Command(in.joint_state.q(views_.servo_arm), PoseLaw(X_RE, X_RBt), record);
}

bool ThreeStageServo::Stage3Converged(const Vector6d& e) {
  stage3_errors_.push_back(e);
  while (static_cast<int>(stage3_errors_.size()) > options_.converge_window) {
    stage3_errors_.pop_front();
  }
  if (static_cast<int>(stage3_errors_.size()) < options_.converge_window) return false;
  Vector6d mean = Vector6d::Zero();
  for (const Vector6d& past : stage3_errors_) mean += past;
  mean /= static_cast<double>(stage3_errors_.size());
  return mean.head<3>().norm() < options_.law.converged_translation &&
         mean.tail<3>().norm() < options_.law.converged_rotation_rad;
}

// --- Shared pieces ---------------------------------------------------------------------------

Vector6d ThreeStageServo::PoseLaw(const Pose& X_RE, const Pose& X_RB_target) const {
  // e = x^E - x̂^B' with the rotation part taken on SO(3): θu of R_E R_Bᵀ (expressed in R), so
  // that dR_E/dt = [ω]x R_E with ω = -λ θu drives R_E R_Bᵀ to I along a geodesic.
  Vector6d V;
  V.head<3>() = -options_.gain_translation_per_s *
                (X_RE.translation() - X_RB_target.translation());
  V.tail<3>() = -options_.gain_rotation_per_s *
                geometry::LogSO3(X_RE.rotation() * X_RB_target.rotation().inverse());
  return V;
}

void ThreeStageServo::Command(const robot::ArmJoints& q, Vector6d V_RE, StepRecord* record) {
  const double speed = V_RE.head<3>().norm();
  if (speed > options_.max_speed_m_s) V_RE.head<3>() *= options_.max_speed_m_s / speed;
  const double angular = V_RE.tail<3>().norm();
  if (angular > options_.max_angular_rad_s) V_RE.tail<3>() *= options_.max_angular_rad_s / angular;
  const kinematics::DifferentialIkResult ik = ik_.Compute(q, V_RE, options_.control_period_s);
  if (!ik.ok()) {
    record->event = std::string("differential IK refused the command: ") + ik.message;
    return;
  }
  record->V_RE = V_RE;
  record->q_target_rad = ik.q_next_rad;
}

Pose ThreeStageServo::ConstrainToFourDof(const Pose& X_RBt) const {
  if (options_.six_dof) return X_RBt;
  // A yaw of the object about the vertical moves the bottleneck by the same yaw (about a
  // vertical axis through the object): keep the estimate's position and its yaw relative to the
  // demo bottleneck, and the demo bottleneck's tilt.
  const Eigen::Quaterniond change = X_RBt.rotation() * views_.X_RB.rotation().inverse();
  const double yaw = TwistAboutZ(change.normalized());
  return Pose(geometry::RotZ(yaw) * views_.X_RB.rotation(), X_RBt.translation());
}

void ThreeStageServo::EnterStage1(const std::string& why, StepRecord* record) {
  stage_ = Stage::kStage1;
  X_RBt_prior_.reset();
  wrist_window_.clear();
  wrist_roi_ = cv::Rect();
  steps_at_prior_ = 0;
  // The stall clock restarts with the next step (CheckObjectMoved sets the prior directly).
  stage1_best_error_m_ = std::numeric_limits<double>::infinity();
  moved_votes_ = 0;
  record->event = "stage 1: " + why;
}

void ThreeStageServo::Fail(const std::string& why, StepRecord* record) {
  stage_ = Stage::kFailed;
  failure_reason_ = why;
  record->event = "failed: " + why;  // record->q_target_rad stays the measured q: hold still.
}

bool ThreeStageServo::CheckObjectMoved(const GlobalObservation& observation, StepRecord* record) {
  if (!X_RBt_prior_ || options_.global_recheck_period_s <= 0.0) return false;
  std::string saved_event = record->event;
  const std::optional<Pose> fresh = GlobalPrior(observation, record, /*allow_tentative=*/false);
  record->event = saved_event;  // A refused re-check (the arm occludes the object) is normal.
  if (!fresh) return false;
  const auto differ = [this](const Pose& a, const Pose& b) {
    return geometry::TranslationDistance(a, b) > options_.object_moved_m ||
           geometry::RotationDistance(a, b) > options_.object_moved_rad;
  };
  if (!differ(*fresh, *X_RBt_prior_)) {
    moved_votes_ = 0;
    FuseGlobal(observation, *fresh, record);
    return false;
  }
  // The re-checks must agree with each other too: an object whose pose the global camera
  // cannot fix (a plain pan with its handle hidden is a disc: every registration finds another
  // yaw) otherwise "moves" at every re-check and stage 2 never finishes.
  const bool agrees = moved_votes_ > 0 && !differ(*fresh, moved_to_);
  moved_votes_ = agrees ? moved_votes_ + 1 : 1;
  moved_to_ = *fresh;
  if (moved_votes_ < 2) return false;
  // Two agreeing re-checks: the object moved (Section III-C). Start over from the new prior.
  EnterStage1("the global camera saw the object move", record);
  X_RBt_prior_ = fresh;
  record->X_RBt_estimate = fresh;
  return true;
}

void ThreeStageServo::FuseGlobal(const GlobalObservation& observation, const Pose& X_RBt,
                                 StepRecord* record) {
  if (!options_.fuse_global_rechecks || !ukf_.initialized()) return;
  // The global camera's own uncertainty, the one its prior started the filter with. Its
  // calibration error is common to the prior and every re-check, so repeated re-checks do not
  // average it away; against the wrist camera's millimetres they weigh little once it sees the
  // object, and hold the filter where it does not (a plain object, issue 21).
  const geometry::Matrix6d R = options_.prior_std.array().square().matrix().asDiagonal();
  const double stamp_s = std::min(observation.frame_stamp_s, record->t_s);
  const estimation::StampedUpdateResult fused = ukf_.Update(stamp_s, X_RBt, R);
  std::string note;
  if (fused.too_old) {
    note = Format(
        "global re-check not fused: its frame (%.2f s) is older than the filter's "
        "history (from %.2f s)",
        stamp_s, ukf_.oldest_stamp_s());
  } else if (!fused.accepted()) {
    note = std::string("global re-check not fused: ") + estimation::ToString(fused.update.status) +
           Format(" (NIS %.1f, gate %.1f)", fused.update.nis, fused.update.gate_threshold);
  } else if (fused.changed_verdicts > 0) {
    note = "global re-check fused at its frame's time; " + std::to_string(fused.changed_verdicts) +
           " later wrist measurement(s) judged anew";
  }
  if (!note.empty()) record->event += (record->event.empty() ? "" : "; ") + note;
}

double ThreeStageServo::WristStamp(const StepInputs& in) {
  if (in.wrist == nullptr || !std::isfinite(in.wrist->stamp_s)) return in.t_s;
  return std::min(in.wrist->stamp_s, in.t_s);
}

}  // namespace odil::servo
