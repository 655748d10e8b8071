#pragma once
// The playback backend: a robot::Robot and robot::RgbdCamera that serve a recording
// (include/odil/playback/recording.h) period by period, so that a controller runs offline on
// exactly the inputs it had live, and a comparison of what it commands now with what was
// commanded then. A deterministic controller given the same inputs must command the same
// targets; a difference means its perception or control changed (a regression, or a
// deliberate change to be reviewed).
//
// The robot does not move: joint states are the recorded ones whatever is commanded, so the
// comparison is meaningful only up to the first period where the commands differ (after it the
// controller would have seen other images live). ComparePlayback reports that period.

#include <atomic>
#include <filesystem>
#include <string>
#include <vector>

#include "odil/playback/recording.h"

namespace odil::playback {

/// Serves recorded joint states; records what is commanded. When the recording is exhausted
/// (WaitForNextPeriod past the last period) `ended()` becomes true; pass `ended_flag()` as a
/// servo::ServoRunOptions::stop so that the run stops there.
class PlaybackRobot : public robot::Robot {
 public:
  explicit PlaybackRobot(const Recording& recording);
  robot::JointState ReadJointState() override;
  void CommandJointTargets(robot::Arm arm, const robot::ArmJoints& q_target_rad) override;
  void CommandGripper(robot::Arm arm, double opening_m, double max_force_n) override;
  void WaitForNextPeriod() override;
  double control_period_s() const override { return recording_.control_period_s; }
  void Stop() override;

  /// The current period index (0-based).
  int period() const { return period_; }
  bool ended() const { return ended_.load(); }
  const std::atomic<bool>* ended_flag() const { return &ended_; }
  /// What the controller commanded in each period of this playback.
  const std::vector<Period>& issued() const { return issued_; }
  /// Periods in which the controller read the joint state but none was recorded.
  int missing_joint_states() const { return missing_joint_states_; }

 private:
  const Recording& recording_;
  int period_ = 0;
  std::atomic<bool> ended_{false};
  std::vector<Period> issued_;
  int missing_joint_states_ = 0;
};

/// Serves the frames recorded for one camera at the robot's current period. A grab in a period
/// with no recorded frame of this camera fails (as a dropped frame would) and is counted.
class PlaybackCamera : public robot::RgbdCamera {
 public:
  /// Throws config::ConfigError if the recording has no camera named `name`.
  PlaybackCamera(const std::filesystem::path& dir, const Recording& recording,
                 const std::string& name, const PlaybackRobot& clock);
  const std::string& name() const override { return info_.name; }
  robot::CameraMount mount() const override { return info_.mount; }
  robot::Arm arm() const override { return info_.arm; }
  camera::Intrinsics intrinsics() const override { return info_.intrinsics; }
  geometry::Pose calibrated_extrinsics() const override { return info_.X_calibrated; }
  [[nodiscard]] robot::GrabStatus Grab(camera::RgbdFrame* frame) override;

  int grabs() const { return grabs_; }
  /// Grabs in periods where this camera had recorded no frame.
  int missing() const { return missing_; }
  /// Periods where a frame was recorded but the controller did not ask for it.
  int Unused() const;

 private:
  std::filesystem::path dir_;
  const Recording& recording_;
  const PlaybackRobot& clock_;
  int index_ = 0;
  CameraInfo info_;
  std::vector<bool> used_;
  int grabs_ = 0;
  int missing_ = 0;
};

/// How closely a playback reproduced the recording.
struct PlaybackComparison {
  int periods_recorded = 0;
  int periods_played = 0;
  int joint_commands_compared = 0;
  /// Largest |q_now - q_recorded| over every compared joint command (rad).
  double max_joint_deviation_rad = 0.0;
  /// First period whose commands differ by more than the tolerance, or differ in number, arm or
  /// gripper values; -1 if none.
  int first_divergent_period = -1;
  std::string divergence;  ///< What differed there (empty if nothing).
  bool reproduced() const { return first_divergent_period < 0; }
};

/// Compares the commands `robot` received with the recorded ones, period by period.
PlaybackComparison ComparePlayback(const Recording& recording, const PlaybackRobot& robot,
                                   double tolerance_rad);

}  // namespace odil::playback
