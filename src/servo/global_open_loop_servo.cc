#include "odil/servo/global_open_loop_servo.h"

#include <chrono>
#include <cmath>
#include <cstdio>
#include <stdexcept>

#include "odil/servo/pose_law.h"

namespace odil::servo {
namespace {

using geometry::Pose;

double WallMs(std::chrono::steady_clock::time_point since) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - since)
      .count();
}

void Require(bool ok, const char* what) {
  if (!ok) throw std::invalid_argument(std::string("GlobalOpenLoopServoOptions.") + what);
}

}  // namespace

void GlobalOpenLoopServoOptions::Validate() const {
  Require(control_period_s > 0.0 && std::isfinite(control_period_s),
          "control_period_s must be > 0");
  Require(gain_translation_per_s > 0.0 && gain_translation_per_s * control_period_s <= 1.0,
          "gain_translation_per_s must be in (0, 1/control_period_s]");
  Require(gain_rotation_per_s > 0.0 && gain_rotation_per_s * control_period_s <= 1.0,
          "gain_rotation_per_s must be in (0, 1/control_period_s]");
  Require(max_speed_m_s > 0.0 && std::isfinite(max_speed_m_s), "max_speed_m_s must be > 0");
  Require(max_angular_rad_s > 0.0 && std::isfinite(max_angular_rad_s),
          "max_angular_rad_s must be > 0");
  Require(converged_m > 0.0 && std::isfinite(converged_m), "converged_m must be > 0");
  Require(converged_rad > 0.0 && std::isfinite(converged_rad), "converged_rad must be > 0");
  Require(max_global_failures >= 1, "max_global_failures must be >= 1");
  Require(timeout_s > 0.0 && std::isfinite(timeout_s), "timeout_s must be > 0");
  ik.Validate();
  segmenter.Validate();
  registration.Validate();
}

GlobalOpenLoopServo::GlobalOpenLoopServo(BottleneckViews views,
                                         const kinematics::ArmModel& servo_arm_model,
                                         GlobalOpenLoopServoOptions options)
    : views_(std::move(views)),
      model_(servo_arm_model),
      options_(std::move(options)),
      ik_(servo_arm_model, [&] {
        // 4-DoF control still servoes the tilt (to the demo bottleneck's), so the differential
        // IK tracks the full twist, as ThreeStageServo's.
        kinematics::DifferentialIkOptions ik = options_.ik;
        ik.mode = kinematics::IkMode::k6Dof;
        return ik;
      }()) {
  options_.Validate();
  if (servo_arm_model.arm() != views_.servo_arm) {
    throw std::invalid_argument("GlobalOpenLoopServo: the arm model is not the servo arm's");
  }
  segmenter_ = std::make_unique<perception::ClusterSegmenter>(
      views_.global_frame, views_.global_mask, options_.segmenter);
  registration_ = std::make_unique<perception::GlobalRegistration>(
      views_.global_frame, views_.global_mask, options_.registration);
}

GlobalOpenLoopServo::~GlobalOpenLoopServo() = default;

bool GlobalOpenLoopServo::WantsGlobalFrame(double /*t_s*/) const {
  return stage_ == Stage::kStage1 && !X_RBt_prior_.has_value();
}

std::optional<Pose> GlobalOpenLoopServo::X_RBt() const {
  if (stage_ != Stage::kConverged) return std::nullopt;
  return X_RBt_prior_;
}

StepRecord GlobalOpenLoopServo::Step(const StepInputs& in) {
  const auto start = std::chrono::steady_clock::now();
  StepRecord record;
  record.t_s = in.t_s;
  const robot::ArmJoints& q = in.joint_state.q(views_.servo_arm);
  record.q_target_rad = q;  // Hold still unless commanded below.
  if (t_start_s_ < 0.0) t_start_s_ = in.t_s;
  if (!done() && in.t_s - t_start_s_ > options_.timeout_s) {
    char why[160];
    std::snprintf(why, sizeof(why), "timeout: not at the global prior after %.1f s (limit %.1f s)",
                  in.t_s - t_start_s_, options_.timeout_s);
    Fail(why, &record);
  }
  if (stage_ == Stage::kStage1) {
    if (!X_RBt_prior_) {
      if (in.global != nullptr) {
        X_RBt_prior_ = GlobalPrior(in, &record);
        if (X_RBt_prior_) {
          global_failures_ = 0;
          record.event = "prior from the global camera (open loop from here)";
        } else if (++global_failures_ >= options_.max_global_failures) {
          Fail("global camera: the task object was not found in " +
                   std::to_string(global_failures_) + " frames in a row (" + record.event + ")",
               &record);
        }
      }
    }
    if (X_RBt_prior_) {
      const Pose X_RE = model_.TcpPose(q);
      const Pose& X_RBt = *X_RBt_prior_;
      record.X_RBt_estimate = X_RBt;
      record.error_translation_m = geometry::TranslationDistance(X_RE, X_RBt);
      record.error_rotation_rad = geometry::RotationDistance(X_RE, X_RBt);
      if (record.error_translation_m < options_.converged_m &&
          record.error_rotation_rad < options_.converged_rad) {
        stage_ = Stage::kConverged;
        record.event = "converged: at the global prior";
      } else {
        const geometry::Vector6d V_RE =
            ClampTwist(DecoupledPoseLaw(X_RE, X_RBt, options_.gain_translation_per_s,
                                        options_.gain_rotation_per_s),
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

std::optional<Pose> GlobalOpenLoopServo::GlobalPrior(const StepInputs& in, StepRecord* record) {
  const auto start = std::chrono::steady_clock::now();
  record->used_global = true;
  const perception::SegmentationResult segmentation = segmenter_->Segment(*in.global);
  if (!segmentation.ok()) {
    record->event = "global segmentation refused: " + segmentation.message;
    record->global_ms = WallMs(start);
    return std::nullopt;
  }
  const perception::RegistrationResult registration =
      registration_->Register(*in.global, segmentation.mask);
  record->global_ms = WallMs(start);
  if (!registration.ok()) {
    record->event = "global registration refused: " + registration.message;
    return std::nullopt;
  }
  record->global_pairs = RegistrationPixelPairs(views_.global_frame, views_.global_mask,
                                                registration.dX_CgO, in.global->intrinsics);
  // Eq. (2), then the same 4-DoF constraint as ODIL's stage 1.
  const Pose X_RBt =
      perception::BottleneckPriorFromGlobal(in.X_RCg, registration.dX_CgO, views_.X_RB);
  return options_.six_dof ? X_RBt : ConstrainToFourDof(X_RBt, views_.X_RB);
}

void GlobalOpenLoopServo::Fail(const std::string& why, StepRecord* record) {
  stage_ = Stage::kFailed;
  failure_reason_ = why;
  record->event = "failed: " + why;  // q_target stays the measured q: hold still.
}

}  // namespace odil::servo
