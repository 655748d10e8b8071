#include "odil/playback/playback.h"

#include <cstdio>

#include "odil/config/yaml_node.h"

namespace odil::playback {

PlaybackRobot::PlaybackRobot(const Recording& recording) : recording_(recording) {
  if (recording_.periods.empty()) {
    throw config::ConfigError("playback: the recording has no control periods");
  }
  issued_.emplace_back();
}

robot::JointState PlaybackRobot::ReadJointState() {
  const Period& p = recording_.periods[period_];
  if (!issued_.back().has_joint_state) {
    issued_.back().has_joint_state = true;
    issued_.back().joint_state = p.joint_state;
    if (!p.has_joint_state) ++missing_joint_states_;
  }
  if (p.has_joint_state) return p.joint_state;
  // Nothing was read live in this period: the last state read before it is the best answer.
  for (int k = period_ - 1; k >= 0; --k) {
    if (recording_.periods[k].has_joint_state) return recording_.periods[k].joint_state;
  }
  robot::JointState none;
  none.stamp_s = period_ * recording_.control_period_s;
  return none;
}

void PlaybackRobot::CommandJointTargets(robot::Arm arm, const robot::ArmJoints& q_target_rad) {
  issued_.back().joint_commands.push_back({arm, q_target_rad});
}

void PlaybackRobot::CommandGripper(robot::Arm arm, double opening_m, double max_force_n) {
  issued_.back().gripper_commands.push_back({arm, opening_m, max_force_n});
}

void PlaybackRobot::WaitForNextPeriod() {
  if (period_ + 1 >= static_cast<int>(recording_.periods.size())) {
    ended_.store(true);
    return;
  }
  ++period_;
  issued_.emplace_back();
}

void PlaybackRobot::Stop() {
  // The stop that ends a playback past the recording's last period is the playback's own.
  if (!ended_.load()) issued_.back().stop = true;
}

PlaybackCamera::PlaybackCamera(const std::filesystem::path& dir, const Recording& recording,
                               const std::string& name, const PlaybackRobot& clock)
    : dir_(dir), recording_(recording), clock_(clock) {
  index_ = recording_.CameraIndex(name);
  if (index_ < 0) {
    std::string known;
    for (const CameraInfo& c : recording_.cameras) known += (known.empty() ? "" : ", ") + c.name;
    throw config::ConfigError(dir.string() + ": the recording has no camera '" + name +
                              "' (it has: " + known + ")");
  }
  info_ = recording_.cameras[index_];
  used_.assign(recording_.periods.size(), false);
}

robot::GrabStatus PlaybackCamera::Grab(camera::RgbdFrame* frame) {
  ++grabs_;
  const int k = clock_.period();
  // The last frame of this camera in the period: a controller grabbing twice in one period
  // gets the second of the live ones both times (never seen in our runner).
  const FrameRef* ref = nullptr;
  for (const FrameRef& f : recording_.periods[k].frames) {
    if (f.camera == index_) ref = &f;
  }
  if (ref == nullptr) {
    ++missing_;
    return {false,
            "playback: no " + info_.name + " frame was recorded in period " + std::to_string(k)};
  }
  used_[k] = true;
  *frame = LoadFrame(dir_, recording_, *ref);
  return {true, ""};
}

int PlaybackCamera::Unused() const {
  int unused = 0;
  for (std::size_t k = 0; k < recording_.periods.size(); ++k) {
    if (used_[k]) continue;
    for (const FrameRef& f : recording_.periods[k].frames) {
      if (f.camera == index_) {
        ++unused;
        break;
      }
    }
  }
  return unused;
}

namespace {

std::string Describe(const JointCommand& c) { return std::string(robot::ToString(c.arm)) + " arm"; }

/// Empty if the two periods' commands agree within tolerance; else what differs. Updates the
/// largest joint deviation and the count of compared commands.
std::string CompareCommands(const Period& live, const Period& now, double tolerance_rad,
                            PlaybackComparison* c) {
  if (live.joint_commands.size() != now.joint_commands.size()) {
    return std::to_string(now.joint_commands.size()) + " joint commands instead of " +
           std::to_string(live.joint_commands.size());
  }
  std::string what;
  for (std::size_t i = 0; i < live.joint_commands.size(); ++i) {
    const JointCommand& a = live.joint_commands[i];
    const JointCommand& b = now.joint_commands[i];
    if (a.arm != b.arm) {
      return "joint command " + std::to_string(i) + " went to the " + Describe(b) +
             " instead of the " + Describe(a);
    }
    ++c->joint_commands_compared;
    const double deviation = (a.q_target_rad - b.q_target_rad).cwiseAbs().maxCoeff();
    c->max_joint_deviation_rad = std::max(c->max_joint_deviation_rad, deviation);
    if (what.empty() && !(deviation <= tolerance_rad)) {
      char text[160];
      std::snprintf(text, sizeof(text), "%s joint target differs by %.3g rad (tolerance %.3g)",
                    Describe(a).c_str(), deviation, tolerance_rad);
      what = text;
    }
  }
  if (!what.empty()) return what;
  if (live.gripper_commands.size() != now.gripper_commands.size()) {
    return std::to_string(now.gripper_commands.size()) + " gripper commands instead of " +
           std::to_string(live.gripper_commands.size());
  }
  for (std::size_t i = 0; i < live.gripper_commands.size(); ++i) {
    const GripperCommand& a = live.gripper_commands[i];
    const GripperCommand& b = now.gripper_commands[i];
    if (a.arm != b.arm || a.opening_m != b.opening_m || a.max_force_n != b.max_force_n) {
      return "gripper command " + std::to_string(i) + " differs";
    }
  }
  if (live.stop != now.stop) return now.stop ? "stopped the robot" : "did not stop the robot";
  return "";
}

}  // namespace

PlaybackComparison ComparePlayback(const Recording& recording, const PlaybackRobot& robot,
                                   double tolerance_rad) {
  PlaybackComparison c;
  c.periods_recorded = static_cast<int>(recording.periods.size());
  const std::vector<Period>& issued = robot.issued();
  c.periods_played = static_cast<int>(issued.size());
  const int n = std::min(c.periods_recorded, c.periods_played);
  for (int k = 0; k < n; ++k) {
    const std::string what = CompareCommands(recording.periods[k], issued[k], tolerance_rad, &c);
    if (!what.empty() && c.first_divergent_period < 0) {
      c.first_divergent_period = k;
      c.divergence = what;
    }
  }
  if (c.first_divergent_period < 0 && robot.ended()) {
    c.first_divergent_period = n - 1;
    c.divergence = "the controller was still running at the recording's end";
  } else if (c.first_divergent_period < 0 && c.periods_played < c.periods_recorded) {
    c.first_divergent_period = n - 1;
    c.divergence = "the controller finished after " + std::to_string(c.periods_played) +
                   " periods; the recording has " + std::to_string(c.periods_recorded);
  }
  return c;
}

}  // namespace odil::playback
