#pragma once
// One recorded demonstration (paper Section III): what a real kinesthetic demonstration yields,
// and nothing more. The on-disk format is documented in docs/demo-format.md.

#include <opencv2/core.hpp>

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "odil/camera/rgbd_frame.h"
#include "odil/config/output_dir.h"
#include "odil/coordination/task_plan.h"
#include "odil/geometry/pose.h"
#include "odil/robot/types.h"

namespace odil::demo {

/// Incremented whenever the on-disk layout changes; loaders refuse other versions.
constexpr int kFormatVersion = 1;

/// A camera's bottleneck capture: the RGB-D frame and the task object's mask.
struct BottleneckView {
  std::string camera;         ///< Camera name ("global", "wrist").
  camera::RgbdFrame frame;    ///< rgb CV_8UC3 (RGB order), depth_m CV_32F, intrinsics.
  cv::Mat mask;               ///< CV_8UC1, 255 on the task object, same size as the frame.
  /// Calibrated (believed, not true) extrinsics at capture time: X_RC for the eye-to-hand
  /// camera, X_EC for the eye-in-hand camera.
  geometry::Pose X_extrinsics;
};

struct Demonstration {
  int format_version = kFormatVersion;
  std::string task;         ///< Task name, e.g. "lift_rack".
  std::string created_by;   ///< e.g. "odil 0.1.0 sim demonstrator, seed 3".
  /// The simulated robot instance and cameras the demo was recorded on
  /// (sim::World::LabDescription(): robot_seed and the fixed errors); "" for a demo from real
  /// hardware or an older odil. A trial must run on the same lab (trial::RunTrial checks).
  std::string sim_lab;
  robot::Arm servo_arm = robot::Arm::kRight;
  /// Joint state of both arms when the bottleneck images were captured.
  robot::JointState bottleneck_state;
  /// The servo arm's TCP pose at the bottleneck, X_RB (forward kinematics of bottleneck_state).
  geometry::Pose X_RB;
  BottleneckView global;
  BottleneckView wrist;
  /// The demonstrated motion of both arms, starting at the bottleneck (t = 0).
  coordination::JointTrajectory trajectory;
  /// The demo cut into primitives under its paradigm (as the task declares it).
  coordination::TaskPlan plan;
  /// The folder LoadDemonstration read it from, for messages about fields that disagree with
  /// each other (trial::RunTrial); empty for a demo made in memory. Not saved.
  std::filesystem::path loaded_from;
};

/// Writes `demo` as a folder at `dir` (staged and moved into place; an existing non-empty `dir`
/// is refused unless `force`). Throws config::ConfigError on failure, leaving no partial folder.
/// `inputs`: files the command read (task file, config): a `dir` holding one is never replaced.
void SaveDemonstration(const Demonstration& demo, const std::filesystem::path& dir, bool force,
                       const std::vector<std::filesystem::path>& inputs = {});

/// Writes `demo`'s files into `out`'s staging folder, without committing it: for a command
/// that locks its output folder before it demonstrates, and adds files of its own beside the
/// demo (`odil demo` writes config.yaml). Same checks and errors as SaveDemonstration.
void WriteDemonstration(const Demonstration& demo, const config::OutputDir& out);

/// Loads and validates a demo folder. Throws config::ConfigError naming the file and field that
/// is missing or wrong (unknown format version, image size mismatch, bad trajectory, ...).
Demonstration LoadDemonstration(const std::filesystem::path& dir);

}  // namespace odil::demo
