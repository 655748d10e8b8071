#include "odil/servo/servo_runner.h"

#include <stdexcept>

namespace odil::servo {

robot::JointState JointStateAt(const std::deque<robot::JointState>& history, double stamp_s) {
  if (history.empty()) throw std::invalid_argument("JointStateAt: no readings");
  if (stamp_s <= history.front().stamp_s) return history.front();
  if (stamp_s >= history.back().stamp_s) return history.back();
  std::size_t i = 1;
  while (history[i].stamp_s < stamp_s) ++i;
  const robot::JointState& a = history[i - 1];
  const robot::JointState& b = history[i];
  const double s = (stamp_s - a.stamp_s) / (b.stamp_s - a.stamp_s);
  robot::JointState out = a;
  for (int arm = 0; arm < robot::kNumArms; ++arm) {
    out.position_rad[arm] = a.position_rad[arm] + s * (b.position_rad[arm] - a.position_rad[arm]);
    out.velocity_rad_s[arm] =
        a.velocity_rad_s[arm] + s * (b.velocity_rad_s[arm] - a.velocity_rad_s[arm]);
    out.gripper_opening_m[arm] =
        a.gripper_opening_m[arm] + s * (b.gripper_opening_m[arm] - a.gripper_opening_m[arm]);
  }
  out.stamp_s = stamp_s;
  return out;
}

ServoRunResult RunServo(VisualServo& servo, robot::Robot& robot,
                                  robot::RgbdCamera& global_camera,
                                  robot::RgbdCamera& wrist_camera,
                                  const ServoRunOptions& options) {
  if (global_camera.mount() != robot::CameraMount::kEyeToHand) {
    throw std::invalid_argument("RunServo: '" + global_camera.name() +
                                "' is not an eye-to-hand camera");
  }
  if (wrist_camera.mount() != robot::CameraMount::kEyeInHand) {
    throw std::invalid_argument("RunServo: '" + wrist_camera.name() +
                                "' is not an eye-in-hand camera");
  }
  ServoRunResult result;
  const robot::JointState start = robot.ReadJointState();
  const robot::Arm arm = wrist_camera.arm();
  const robot::Arm other = robot::Other(arm);
  robot.CommandJointTargets(other, start.q(other));  // Hold the other arm where it is.

  camera::RgbdFrame global_frame, wrist_frame;
  // Two seconds of readings at 10 Hz, twice the largest frame age the world allows
  // (reality.timing, [0, 1] s): a frame is lifted with the reading of its own capture. (A
  // history of 10 readings lifted 1 s old frames with a state 0.1 s too new.)
  constexpr std::size_t kReadingHistory = 20;
  std::deque<robot::JointState> readings;
  while (!servo.done()) {
    if (options.stop != nullptr && options.stop->load()) {
      robot.Stop();
      result.failure_reason = "interrupted";
      break;
    }
    StepInputs in;
    in.joint_state = robot.ReadJointState();
    in.t_s = in.joint_state.stamp_s;
    in.wrist_joint_state = in.joint_state;
    readings.push_back(in.joint_state);
    if (readings.size() > kReadingHistory) readings.pop_front();
    if (servo.WantsGlobalFrame(in.t_s)) {
      const robot::GrabStatus grabbed = global_camera.Grab(&global_frame);
      if (grabbed.ok) in.global = &global_frame;
    }
    in.X_RCg = global_camera.calibrated_extrinsics();
    if (servo.WantsWristFrame()) {
      const robot::GrabStatus grabbed = wrist_camera.Grab(&wrist_frame);
      if (grabbed.ok) {
        in.wrist = &wrist_frame;
        in.wrist_joint_state = JointStateAt(readings, wrist_frame.stamp_s);
      }
    }
    in.X_ECw = wrist_camera.calibrated_extrinsics();
    StepRecord record = servo.Step(in);
    robot.CommandJointTargets(arm, record.q_target_rad);
    if (result.stages.empty() || result.stages.back().stage != record.stage) {
      if (!result.stages.empty()) result.stages.back().t_end_s = record.t_s;
      result.stages.push_back({record.stage, record.t_s, record.t_s});
    }
    if (options.on_step) options.on_step(record, in.global, in.wrist);
    result.steps.push_back(std::move(record));
    if (!servo.done()) robot.WaitForNextPeriod();
  }
  if (!result.steps.empty()) {
    result.duration_s = result.steps.back().t_s - result.steps.front().t_s;
    result.stages.back().t_end_s = result.steps.back().t_s;
  }
  result.converged = servo.stage() == Stage::kConverged;
  if (result.converged) {
    result.X_RBt = servo.X_RBt();
  } else if (result.failure_reason.empty()) {
    result.failure_reason = servo.failure_reason();
  }
  return result;
}

}  // namespace odil::servo
