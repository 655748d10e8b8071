#include "odil/sim/reality.h"

#include <cmath>
#include <cstdio>

#include "odil/config/yaml_node.h"

namespace odil::sim {
namespace {

std::string Shown(double v) {
  char text[32];
  std::snprintf(text, sizeof(text), "%g", v);
  return text;
}

// "what.field must be within [lo, hi] unit, got value".
void CheckRange(const std::string& what, const char* field, double value, double lo, double hi,
                const char* unit) {
  if (value >= lo && value <= hi) return;
  throw config::ConfigError(what + "." + field + " must be within [" + Shown(lo) + ", " +
                            Shown(hi) + "] " + unit + ", got " + Shown(value));
}

}  // namespace

void RobotRealism::Validate(const std::string& what) const {
  // Upper bounds: ten times what an uncalibrated industrial arm shows is no longer that arm.
  CheckRange(what, "joint_offset_sigma_rad", joint_offset_sigma_rad, 0.0, 0.02, "rad");
  CheckRange(what, "link_offset_sigma_m", link_offset_sigma_m, 0.0, 0.01, "m");
  CheckRange(what, "encoder_resolution_rad", encoder_resolution_rad, 0.0, 0.01, "rad");
  CheckRange(what, "reading_noise_sigma_rad", reading_noise_sigma_rad, 0.0, 0.01, "rad");
  CheckRange(what, "command_dead_time_s", command_dead_time_s, 0.0, 1.0, "s");
  CheckRange(what, "lag_time_constant_s", lag_time_constant_s, 0.0, 1.0, "s");
}

void TimingRealism::Validate(const std::string& what) const {
  CheckRange(what, "global_frame_age_s", global_frame_age_s, 0.0, 1.0, "s");
  CheckRange(what, "wrist_frame_age_s", wrist_frame_age_s, 0.0, 1.0, "s");
  CheckRange(what, "exposure_s", exposure_s, 0.0, 0.1, "s");
}

void CameraRealism::Validate(const std::string& what) const {
  CheckRange(what, "focal_error_sigma", focal_error_sigma, 0.0, 0.2, "(relative)");
  CheckRange(what, "principal_point_sigma_px", principal_point_sigma_px, 0.0, 100.0, "px");
  CheckRange(what, "exposure_gain_range", exposure_gain_range, 0.0, 0.9, "(relative)");
  CheckRange(what, "white_balance_range", white_balance_range, 0.0, 0.9, "(relative)");
}

void HandRealism::Validate(const std::string& what) const {
  // A pad is 20 x 50 mm: beyond 1 cm the object is no longer between the pads.
  CheckRange(what, "grasp_play_m", grasp_play_m, 0.0, 0.01, "m");
  CheckRange(what, "grasp_play_rad", grasp_play_rad, 0.0, 0.5, "rad");
}

void LightingRealism::Validate(const std::string& what) const {
  // The range of the Planckian-locus fit sim::PlanckianChromaticity uses.
  CheckRange(what, "light_cct_min_k", light_cct_min_k, 1667.0, 25000.0, "K");
  CheckRange(what, "light_cct_max_k", light_cct_max_k, 1667.0, 25000.0, "K");
  if (light_cct_min_k > light_cct_max_k) {
    throw config::ConfigError(what + ".light_cct_min_k (" + Shown(light_cct_min_k) +
                              " K) must not exceed light_cct_max_k (" + Shown(light_cct_max_k) +
                              " K)");
  }
}

RealityOptions RealityOptions::Ideal() {
  RealityOptions o;
  o.robot.kinematic_errors = false;
  o.robot.reading_errors = false;
  o.robot.controller_dynamics = false;
  o.timing.frame_age = false;
  o.timing.motion_blur = false;
  o.cameras.intrinsics_error = false;
  o.cameras.exposure_variation = false;
  o.hands.grasp_play = false;
  o.hands.arm_collisions = false;
  o.lighting.light_colour = false;
  return o;
}

void RealityOptions::Validate() const {
  robot.Validate("reality.robot");
  timing.Validate("reality.timing");
  cameras.Validate("reality.cameras");
  hands.Validate("reality.hands");
  lighting.Validate("reality.lighting");
}

}  // namespace odil::sim
