#pragma once
// The YAML configuration of a trial (docs/config.md): every option of trial::TrialOptions -- the
// simulated world (rates, sensor noise, calibration error, rendering, physics), the 3-VS
// controller (gains, thresholds, UKF, 2.5-D law, differential IK, segmentation, registration,
// features and matcher, homography) and the trajectory adaptation -- plus the trial's identity
// (method, condition, seed), which command-line flags may override.
//
// One field list per options struct (src/trial/trial_config.cc) names each field's YAML key
// (the struct field's own name), its unit and its valid range, and is used three ways: to load
// (absent keys keep their defaults; unknown keys, wrong types and out-of-range values throw
// config::ConfigError naming the file and the dotted key), to dump (complete YAML, every key,
// doubles in the shortest form that reads back to the same bits, so that
// Dump(Load(Dump(x))) == Dump(x)) and to list the keys (tests, docs).
//
// Not configuration, so not in the file: TrialOptions::stop (a pointer), keep_frames (the CLI's
// --video), record_dir and record_demo_path (the CLI's --record), world.seed (replaced by the
// trial seed), servo.six_dof (set by the condition),
// servo.control_period_s (always world.control_period_s: the servo runs at the robot's rate),
// servo.ik.mode (ThreeStageServo always tracks the full twist), world.mjcf.cameras,
// world.mjcf.offscreen_samples and world.mjcf.arm_collisions (filled by sim::World from the
// camera models, world.render.msaa_samples and world.reality.hands).

#include <string>
#include <vector>

#include "odil/trial/trial.h"

namespace odil::trial {

/// The configuration used when no file is given: TrialOptions{} except seed = 1 (`odil run`'s
/// default), because seed 0 is the demonstration's world seed and a test trial drawing the
/// demo's calibration-error directions would see the hand-eye error cancel.
TrialOptions DefaultTrialConfig();

/// Reads a config file on top of DefaultTrialConfig(). Throws config::ConfigError
/// "<path>: <dotted.key> (line N): <what>" for a missing file, invalid YAML, an unknown key, a
/// value of the wrong type or out of range, and for values the options' own Validate() refuses
/// (then the message names the section and the field).
TrialOptions LoadTrialConfig(const std::string& yaml_path);
/// The same for YAML text; `source` names it in errors.
TrialOptions ParseTrialConfig(const std::string& yaml_text, const std::string& source);

/// Complete YAML (every key, with its unit and range as a comment) of `options`.
/// servo.control_period_s is not written (it is world.control_period_s on load).
std::string DumpTrialConfig(const TrialOptions& options);

/// One key of the file, for tests and documentation.
struct ConfigFieldInfo {
  std::string key;    ///< Dotted: "servo.law.gain_per_s".
  std::string type;   ///< "number", "integer", "bool", "string", "choice", "list of 6 numbers".
  std::string range;  ///< Human-readable: "> 0", "[0, 1]", "one of: odil, fgr_icp, ..."; "" = any.
  std::string unit;   ///< "m", "rad", "1/s", ...; "" when dimensionless.
  /// For numbers and integers with a bound: a value just outside it (for tests); NaN if none.
  double out_of_range_example = 0.0;
  bool has_out_of_range_example = false;
};
std::vector<ConfigFieldInfo> ListTrialConfigFields();

/// Top-level sections of the file, in order: trial, world, servo, adapt.
std::vector<std::string> TrialConfigSections();

}  // namespace odil::trial
