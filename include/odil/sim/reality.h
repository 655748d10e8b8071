#pragma once
// What separates the simulated world from an ideal one: the effects real hardware brings
// (issue 20, docs/reality-gap.md gives each value's source and what it costs). All are on by
// default; RealityOptions::Ideal() switches every one off (the ablation baseline).
//
// Two kinds of randomness, kept apart on purpose:
//   - the lab: the robot's kinematic errors and the cameras' factory-calibration errors belong
//     to one robot instance and its cameras, drawn from `robot_seed` alone, so a demonstration
//     and every trial run on the same imperfect robot (as one lab's YuMi would);
//   - the session: exposure, white balance and reading noise, drawn from the world's seed, so
//     they differ between the demo and each trial.

#include <cstdint>
#include <string>

namespace odil::sim {

/// The controller's kinematic model is not the robot: per-joint zero offsets and link origin
/// errors of an arm without kinematic calibration, joint readings with quantisation and noise,
/// and a joint controller with dead time and lag.
struct RobotRealism {
  /// Joint zero offsets (encoder reads q_true + δ) and link origin errors (each arm body's
  /// origin in its parent moved by a random vector), fixed per robot_seed.
  bool kinematic_errors = true;
  double joint_offset_sigma_rad = 5e-4;  ///< σ of each joint's zero offset.
  double link_offset_sigma_m = 2e-4;     ///< σ of each component of each link origin error.

  /// Encoder quantisation and read noise on every joint position reading.
  bool reading_errors = true;
  double encoder_resolution_rad = 1e-5;  ///< Readings are multiples of this (0 = exact).
  double reading_noise_sigma_rad = 1e-5;

  /// A position target takes effect after a dead time and is then followed through a first
  /// order low-pass (the EGM reference filter).
  bool controller_dynamics = true;
  double command_dead_time_s = 0.04;
  double lag_time_constant_s = 0.008;

  void Validate(const std::string& what) const;
};

/// Frames have an age (event to delivery) and blur from the camera's motion while exposed.
struct TimingRealism {
  /// A frame grabbed at t shows the world at t - age; its stamp_s says so.
  bool frame_age = true;
  double global_frame_age_s = 0.1;
  double wrist_frame_age_s = 0.07;
  /// Linear motion blur from the camera's motion relative to the scene during the exposure.
  bool motion_blur = true;
  double exposure_s = 0.0085;

  void Validate(const std::string& what) const;
};

/// The camera the controller believes in is not the camera that takes the image.
struct CameraRealism {
  /// The intrinsics given to the controller (and written into a demo) are the true ones with a
  /// factory-calibration error, fixed per camera per robot_seed.
  bool intrinsics_error = true;
  double focal_error_sigma = 0.01;        ///< Relative σ of fx and fy (one common factor).
  double principal_point_sigma_px = 3.0;  ///< σ of cx and cy (px).
  /// Auto-exposure and white balance: per session (world seed) and camera, the image is scaled
  /// by a brightness gain within 1 ± exposure_gain_range and the red and blue channels by
  /// 1 ± white_balance_range relative to green.
  bool exposure_variation = true;
  double exposure_gain_range = 0.15;
  double white_balance_range = 0.05;

  void Validate(const std::string& what) const;
};

/// Hands and arms: an object handed to the robot at set-up sits where a person put it, and the
/// arms are solid to each other.
struct HandRealism {
  /// An object grasped at set-up (the task's initial_grasps: pencil, block) is placed at a
  /// per-session pose within the pads' play: a uniform offset within ±grasp_play_m along the
  /// pad's length and width (not across the pads, which centre it) and a uniform turn within
  /// ±grasp_play_rad about the closing axis (flat pads do not constrain it). The values are
  /// how well a person lines an object up with the pads' straight edges by eye (docs/
  /// reality-gap.md).
  bool grasp_play = true;
  double grasp_play_m = 0.001;
  double grasp_play_rad = 1.0 * 3.14159265358979323846 / 180.0;
  /// The two arms' links, grippers and cameras collide with each other in the physics (within
  /// one arm they do not: adjacent capsules overlap by construction). The first contact between
  /// the arms is kept (World::arm_collision) and fails a trial with its own cause.
  bool arm_collisions = true;

  void Validate(const std::string& what) const;
};

/// Lights of different colours (a window's daylight and a warm lamp): in 4dof+ / 6dof+ each
/// scene light gets its own correlated colour temperature (LightSpec::colour_draw places it in
/// [light_cct_min_k, light_cct_max_k], uniform in mired), and the lights' mean colour cast is
/// then removed, as the camera's auto white balance would (what that leaves is
/// CameraRealism::white_balance_range). What no white balance removes is the lights' differences:
/// a face lit by one light has another hue than a face lit by the other. sim/light_colour.h.
struct LightingRealism {
  bool light_colour = true;
  double light_cct_min_k = 4000.0;
  double light_cct_max_k = 6500.0;

  void Validate(const std::string& what) const;
};

struct RealityOptions {
  /// The robot instance and its cameras (the lab), see the top of this file. A demo records
  /// it; a trial with another robot_seed runs on another robot.
  std::uint64_t robot_seed = 1;
  RobotRealism robot;
  TimingRealism timing;
  CameraRealism cameras;
  HandRealism hands;
  LightingRealism lighting;

  /// Every effect off: the ideal world of earlier versions (the ablation baseline).
  static RealityOptions Ideal();
  void Validate() const;  ///< Throws config::ConfigError naming the field ("reality.robot...").
};

}  // namespace odil::sim
