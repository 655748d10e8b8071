#pragma once
// Recording what a controller saw and did through the hardware interfaces (robot::Robot,
// robot::RgbdCamera), so that the same perception and control code can be run again offline on
// exactly the same inputs (include/odil/playback/playback.h): regression tests of perception
// without the simulator, and the debugging of a run that went wrong on a real robot.
//
// A recording is a folder (docs/playback.md):
//   recording.json   manifest: format "odil.recording", version, the cameras (name, mount, arm,
//                    intrinsics, calibrated extrinsics), the control period, and per control
//                    period the joint state read, the joint and gripper commands sent and the
//                    frames grabbed; plus free-form `source` and `outcome` objects of the caller
//   frames/<camera>_<period>.png          RGB (lossless)
//   frames/<camera>_<period>_depth.tiff   depth in metres, 32-bit float (bit-exact)
// The manifest is written last through a temporary name, so a folder without recording.json is
// an interrupted recording and the loader says so.
//
// Usage:
//   playback::Recorder recorder(dir, robot.control_period_s());
//   playback::RecordingRobot rec_robot(robot, &recorder);
//   playback::RecordingCamera rec_global(global, &recorder), rec_wrist(wrist, &recorder);
//   ... drive rec_robot / rec_global / rec_wrist exactly as the real ones ...
//   recorder.Finish(source_json, outcome_json);

#include <nlohmann/json.hpp>

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "odil/camera/rgbd_frame.h"
#include "odil/robot/rgbd_camera.h"
#include "odil/robot/robot.h"

namespace odil::playback {

/// Incremented whenever the layout changes; the loader refuses other versions.
constexpr int kRecordingFormatVersion = 1;

// What LoadRecording and LoadFrame accept at most. A recording is a user's file (possibly
// damaged, hand-edited or foreign), so every size it declares is bounded before anything of
// that size is allocated; each limit is far above what a real run records.
/// recording.json's size. A servo period takes about 1.5 KB (two joint commands, the joint
/// state and two frame references), so this holds ~170,000 periods, 4.7 h at 10 Hz.
constexpr std::uintmax_t kMaxManifestBytes = std::uintmax_t{256} << 20;
/// Nesting of arrays and objects in recording.json (ours is 5 deep; `source` and `outcome` are
/// the caller's and shallow). Copying or printing a JSON value recurses once per level, so an
/// input of 100,000 '[' would overflow the stack after it parsed.
constexpr int kMaxManifestNesting = 64;
constexpr std::size_t kMaxCameras = 16;
/// 10^6 periods: 28 h at 10 Hz.
constexpr std::size_t kMaxPeriods = 1000000;
/// Joint commands, gripper commands and frames per period, each (the runner sends at most one
/// joint command per arm and grabs one frame per camera).
constexpr std::size_t kMaxPerPeriod = 64;
/// A camera's image: at most 8192 px per side and 2^25 (33.5 million) px in all (8K UHD,
/// 7680 x 4320, fits), so a frame takes at most 235 MB (8-bit RGB + float depth).
constexpr int kMaxImageSidePx = 8192;
constexpr std::int64_t kMaxImagePixels = std::int64_t{1} << 25;
/// A file name in the manifest (relative to the folder).
constexpr std::size_t kMaxFileNameLength = 1024;

/// What the controller was told about a camera (never the true extrinsics).
struct CameraInfo {
  std::string name;
  robot::CameraMount mount = robot::CameraMount::kEyeToHand;
  robot::Arm arm = robot::Arm::kRight;  ///< Eye-in-hand cameras only.
  camera::Intrinsics intrinsics;
  geometry::Pose X_calibrated;  ///< X_RC (eye-to-hand) or X_EC (eye-in-hand).
};

struct JointCommand {
  robot::Arm arm = robot::Arm::kLeft;
  robot::ArmJoints q_target_rad = robot::ArmJoints::Zero();
};

struct GripperCommand {
  robot::Arm arm = robot::Arm::kLeft;
  double opening_m = 0.0;
  double max_force_n = 0.0;
};

/// A frame grabbed in one period: which camera and the files holding it.
struct FrameRef {
  int camera = 0;        ///< Index into Recording::cameras.
  std::string rgb_file;  ///< Relative to the recording folder.
  std::string depth_file;
  double stamp_s = 0.0;
};

/// One control period: from one WaitForNextPeriod to the next.
struct Period {
  bool has_joint_state = false;   ///< False if the controller did not read it this period.
  robot::JointState joint_state;  ///< The first read of the period (the state is held within).
  std::vector<JointCommand> joint_commands;  ///< In the order sent.
  std::vector<GripperCommand> gripper_commands;
  std::vector<FrameRef> frames;  ///< In the order grabbed.
  bool stop = false;             ///< Robot::Stop() was called in this period.
};

struct Recording {
  int format_version = kRecordingFormatVersion;
  std::string created_by;
  double control_period_s = 0.0;
  std::vector<CameraInfo> cameras;
  std::vector<Period> periods;
  nlohmann::json source;   ///< The caller's description (task, method, seed, demo, ...).
  nlohmann::json outcome;  ///< The caller's result of the recorded run.
  /// Index of the camera named `name`, or -1.
  int CameraIndex(const std::string& name) const;
};

/// Collects a recording and writes it into `dir`, which must not exist or be empty (a user's
/// data is never overwritten): frames as they are grabbed, the manifest in Finish(). Throws
/// config::ConfigError naming the path when it cannot write.
class Recorder {
 public:
  Recorder(const std::filesystem::path& dir, double control_period_s);
  Recorder(const Recorder&) = delete;
  Recorder& operator=(const Recorder&) = delete;

  /// Writes recording.json. Afterwards nothing more is recorded.
  void Finish(const nlohmann::json& source, const nlohmann::json& outcome);
  bool finished() const { return finished_; }
  const Recording& recording() const { return recording_; }
  const std::filesystem::path& dir() const { return dir_; }

  // Called by the decorators below.
  int AddCamera(const robot::RgbdCamera& camera);
  void OnJointState(const robot::JointState& state);
  void OnJointCommand(robot::Arm arm, const robot::ArmJoints& q_target_rad);
  void OnGripperCommand(robot::Arm arm, double opening_m, double max_force_n);
  void OnFrame(int camera, const camera::RgbdFrame& frame);
  void OnStop();
  void OnNextPeriod();

 private:
  Period& current();
  std::filesystem::path dir_;
  Recording recording_;
  bool finished_ = false;
};

/// A robot::Robot that forwards everything to `inner` and records it.
class RecordingRobot : public robot::Robot {
 public:
  RecordingRobot(robot::Robot& inner, Recorder* recorder);
  robot::JointState ReadJointState() override;
  void CommandJointTargets(robot::Arm arm, const robot::ArmJoints& q_target_rad) override;
  void CommandGripper(robot::Arm arm, double opening_m, double max_force_n) override;
  void WaitForNextPeriod() override;
  double control_period_s() const override { return inner_.control_period_s(); }
  void Stop() override;

 private:
  robot::Robot& inner_;
  Recorder* recorder_;
};

/// A robot::RgbdCamera that forwards to `inner` and records every frame grabbed.
class RecordingCamera : public robot::RgbdCamera {
 public:
  RecordingCamera(robot::RgbdCamera& inner, Recorder* recorder);
  const std::string& name() const override { return inner_.name(); }
  robot::CameraMount mount() const override { return inner_.mount(); }
  robot::Arm arm() const override { return inner_.arm(); }
  camera::Intrinsics intrinsics() const override { return inner_.intrinsics(); }
  geometry::Pose calibrated_extrinsics() const override { return inner_.calibrated_extrinsics(); }
  [[nodiscard]] robot::GrabStatus Grab(camera::RgbdFrame* frame) override;

 private:
  robot::RgbdCamera& inner_;
  Recorder* recorder_;
  int index_ = 0;
};

/// Loads and validates a recording's manifest (frames are read on demand by LoadFrame). Throws
/// config::ConfigError naming the file and field that is missing or wrong ("recording.json:
/// periods[3].joint_state.left.q_rad: expected 7 numbers, got 6"), and never another exception
/// for anything in the folder: a folder without recording.json is reported as an interrupted or
/// unfinished recording; a manifest beyond the limits above (size, nesting, cameras, periods,
/// items per period, image size) is refused before it is read further; every number must be
/// finite and every integer fit its field; every frame must name an existing camera and two
/// regular files inside the folder (relative, no '..', no control characters).
Recording LoadRecording(const std::filesystem::path& dir);

/// Reads one recorded frame; throws config::ConfigError naming the file if it is missing,
/// unreadable, not what the recorder writes (RGB: an 8-bit colour PNG; depth: a 32-bit float,
/// single-channel, untiled TIFF) or of another size than the camera's intrinsics (both sizes
/// are checked from the files' headers before the pixels are decoded), or if a depth pixel is
/// NaN, infinite or negative (invalid depth is 0). `ref` must come from `recording` (as loaded
/// by LoadRecording, which checked its camera index): another camera index is a programmer's
/// error and aborts.
camera::RgbdFrame LoadFrame(const std::filesystem::path& dir, const Recording& recording,
                            const FrameRef& ref);

}  // namespace odil::playback
