#include "odil/trial/trial_config.h"

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <functional>
#include <limits>
#include <sstream>
#include <stdexcept>
#include <utility>

#include "odil/config/yaml_node.h"
#include "odil/perception/matcher.h"

namespace odil::trial {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

/// A valid interval of a number, with open or closed ends; Any() = every finite value.
struct Range {
  double lo = -kInf;
  double hi = kInf;
  bool lo_open = false;
  bool hi_open = false;

  bool Contains(double v) const {
    if (!std::isfinite(v)) return false;
    if (lo_open ? !(v > lo) : !(v >= lo)) return false;
    if (hi_open ? !(v < hi) : !(v <= hi)) return false;
    return true;
  }
  std::string Text() const;
  /// A value just outside (for tests): the open bound itself, or 1 beyond a closed one.
  bool Outside(double* v) const {
    if (std::isfinite(lo)) {
      *v = lo_open ? lo : lo - 1.0;
      return true;
    }
    if (std::isfinite(hi)) {
      *v = hi_open ? hi : hi + 1.0;
      return true;
    }
    return false;
  }
};
Range Any() { return {}; }
Range Gt(double a) { return {a, kInf, true, false}; }   // (a, inf)
Range Ge(double a) { return {a, kInf, false, false}; }  // [a, inf)
Range Closed(double a, double b) { return {a, b, false, false}; }
Range OpenClosed(double a, double b) { return {a, b, true, false}; }
Range ClosedOpen(double a, double b) { return {a, b, false, true}; }
Range Open(double a, double b) { return {a, b, true, true}; }

/// The shortest %g form that reads back to the same double (round-trip exact dumps).
std::string FormatDouble(double v) {
  char buffer[64];
  // Whole numbers as integers ("2000", not %g's shortest "2e+03"); exact below 2^53.
  if (v == std::floor(v) && std::fabs(v) < 1e15) {
    std::snprintf(buffer, sizeof(buffer), "%.0f", v);
    return buffer;
  }
  for (int precision = 1; precision <= 17; ++precision) {
    std::snprintf(buffer, sizeof(buffer), "%.*g", precision, v);
    if (std::strtod(buffer, nullptr) == v) break;
  }
  return buffer;
}

std::string Range::Text() const {
  const bool has_lo = std::isfinite(lo), has_hi = std::isfinite(hi);
  if (!has_lo && !has_hi) return "";
  if (has_lo && !has_hi) return std::string(lo_open ? "> " : ">= ") + FormatDouble(lo);
  if (!has_lo) return std::string(hi_open ? "< " : "<= ") + FormatDouble(hi);
  return std::string(lo_open ? "(" : "[") + FormatDouble(lo) + ", " + FormatDouble(hi) +
         (hi_open ? ")" : "]");
}

std::string Quote(const std::string& s) {
  std::string q = "\"";
  for (char c : s) {
    if (c == '"' || c == '\\') q += '\\';
    q += c;
  }
  return q + "\"";
}

std::string Join(const std::vector<std::string>& items) {
  std::string s;
  for (const std::string& item : items) s += (s.empty() ? "" : ", ") + item;
  return s;
}

/// The field list's three uses: load a YAML tree into the options, dump the options as YAML,
/// list the keys. The Visit functions below call these once per field, in file order.
class Fields {
 public:
  enum class Mode { kLoad, kDump, kList };

  explicit Fields(Mode mode, config::YamlNode root = config::YamlNode(YAML::Node(), "", ""))
      : mode_(mode) {
    stack_.push_back({std::move(root), {}, ""});
  }

  /// A nested map. `validate` runs after loading it (the options' own Validate(), for the
  /// cross-field rules the per-field ranges cannot express); its message is prefixed by the
  /// file and the section's dotted key.
  void Section(const char* key, const std::function<void()>& body,
               const std::function<void()>& validate = nullptr) {
    Level& parent = stack_.back();
    parent.keys.push_back(key);
    const std::string path = parent.path.empty() ? key : parent.path + "." + key;
    config::YamlNode node = parent.node[key];
    if (mode_ == Mode::kLoad && node.raw().IsDefined() && !node.raw().IsNull() && !node.IsMap()) {
      node.Fail("expected a map of settings");
    }
    if (mode_ == Mode::kDump) out_ << Indent() << key << ":\n";
    stack_.push_back({node, {}, path});
    body();
    if (mode_ == Mode::kLoad) {
      stack_.back().node.CheckKeys(stack_.back().keys);
    }
    stack_.pop_back();
    if (mode_ == Mode::kLoad && validate) {
      // The options' Validate() names the struct field but not the file (some throw
      // ConfigError, most std::invalid_argument): prefix both with the file and the section.
      try {
        validate();
      } catch (const std::exception& e) {
        node.Fail(e.what());
      }
    }
  }

  void Number(const char* key, double& v, Range range, const char* unit = "") {
    Info(key, "number", range, unit);
    if (mode_ == Mode::kDump) Line(key, FormatDouble(v), Comment(unit, range.Text()));
    if (mode_ != Mode::kLoad) return;
    const config::YamlNode node = Child(key);
    if (!node.IsDefined()) return;
    const double value = node.AsDouble();
    if (!range.Contains(value)) OutOfRange(node, range, unit);
    v = value;
  }

  void Integer(const char* key, int& v, Range range, const char* unit = "") {
    Info(key, "integer", range, unit);
    if (mode_ == Mode::kDump) Line(key, std::to_string(v), Comment(unit, range.Text()));
    if (mode_ != Mode::kLoad) return;
    const config::YamlNode node = Child(key);
    if (!node.IsDefined()) return;
    const int value = node.AsInt();
    if (!range.Contains(value)) OutOfRange(node, range, unit);
    v = value;
  }

  void Integer64(const char* key, std::int64_t& v, Range range, const char* unit = "") {
    Info(key, "integer", range, unit);
    if (mode_ == Mode::kDump) Line(key, std::to_string(v), Comment(unit, range.Text()));
    if (mode_ != Mode::kLoad) return;
    const config::YamlNode node = Child(key);
    if (!node.IsDefined()) return;
    long long value = 0;
    if (!node.raw().IsScalar() || !YAML::convert<long long>::decode(node.raw(), value)) {
      node.Fail("expected an integer, got '" + Scalar(node) + "'");
    }
    if (!range.Contains(static_cast<double>(value))) OutOfRange(node, range, unit);
    v = value;
  }

  /// A random seed: any unsigned 64-bit integer.
  void Seed(const char* key, std::uint64_t& v) {
    Info(key, "integer", Ge(0), "");
    if (mode_ == Mode::kDump) Line(key, std::to_string(v), "# >= 0");
    if (mode_ != Mode::kLoad) return;
    const config::YamlNode node = Child(key);
    if (!node.IsDefined()) return;
    unsigned long long value = 0;
    const std::string text = Scalar(node);
    // yaml-cpp would wrap a negative number around; a seed is never negative.
    if (!node.raw().IsScalar() || text.empty() || text[0] == '-' ||
        !YAML::convert<unsigned long long>::decode(node.raw(), value)) {
      node.Fail("expected an integer >= 0, got '" + text + "'");
    }
    v = value;
  }

  /// A key that older versions had: neither dumped nor listed; a file that still sets it is
  /// refused with `why` (never silently ignored: the user meant something by it).
  void Removed(const char* key, const char* why) {
    if (mode_ != Mode::kLoad) return;
    stack_.back().keys.push_back(key);
    const config::YamlNode node = stack_.back().node[key];
    if (node.IsDefined()) node.Fail(std::string("this key was removed: ") + why);
  }

  void Flag(const char* key, bool& v) {
    Info(key, "bool", Any(), "");
    if (mode_ == Mode::kList) fields_.back().range = "true or false";
    if (mode_ == Mode::kDump) Line(key, v ? "true" : "false", "");
    if (mode_ != Mode::kLoad) return;
    const config::YamlNode node = Child(key);
    if (node.IsDefined()) v = node.AsBool();
  }

  /// Free text (a path); written quoted.
  void Text(const char* key, std::string& v, const char* what) {
    Info(key, "string", Any(), "");
    if (mode_ == Mode::kDump) Line(key, Quote(v), std::string("# ") + what);
    if (mode_ != Mode::kLoad) return;
    const config::YamlNode node = Child(key);
    if (node.IsDefined()) v = node.AsString();
  }

  /// One of a few names.
  void Choice(const char* key, std::string& v, const std::vector<std::string>& choices) {
    Info(key, "choice", Any(), "");
    if (mode_ == Mode::kList) fields_.back().range = "one of: " + Join(choices);
    if (mode_ == Mode::kDump) Line(key, v, "# " + Join(choices));
    if (mode_ != Mode::kLoad) return;
    const config::YamlNode node = Child(key);
    if (!node.IsDefined()) return;
    const std::string value = node.AsString();
    for (const std::string& c : choices) {
      if (value == c) {
        v = value;
        return;
      }
    }
    node.Fail("'" + value + "' is not one of: " + Join(choices));
  }

  /// An enum written as its name.
  template <class E>
  void Enum(const char* key, E& v, const std::vector<std::pair<std::string, E>>& names) {
    std::vector<std::string> choices;
    std::string current;
    for (const auto& [name, value] : names) {
      choices.push_back(name);
      if (value == v) current = name;
    }
    Choice(key, current, choices);
    if (mode_ != Mode::kLoad) return;
    for (const auto& [name, value] : names) {
      if (name == current) v = value;
    }
  }

  void Vector6(const char* key, geometry::Vector6d& v, Range range, const char* unit) {
    Info(key, "list of 6 numbers", range, unit);
    if (mode_ == Mode::kDump) {
      std::string list = "[";
      for (int i = 0; i < 6; ++i) list += (i ? ", " : "") + FormatDouble(v[i]);
      Line(key, list + "]", Comment(unit, range.Text()));
    }
    if (mode_ != Mode::kLoad) return;
    const config::YamlNode node = Child(key);
    if (!node.IsDefined()) return;
    const geometry::Vector6d value = node.AsVector<6>();
    for (int i = 0; i < 6; ++i) {
      if (!range.Contains(value[i])) OutOfRange(node[static_cast<std::size_t>(i)], range, unit);
    }
    v = value;
  }

  std::string yaml() const { return out_.str(); }
  const std::vector<ConfigFieldInfo>& fields() const { return fields_; }

 private:
  struct Level {
    config::YamlNode node;
    std::vector<std::string> keys;  ///< Keys this level accepts (for the unknown-key check).
    std::string path;
  };

  /// The child `key` of the current map (recorded as known). An explicit empty value
  /// ("key:" with nothing after it) is an error, not a silent default.
  config::YamlNode Child(const char* key) {
    const config::YamlNode node = stack_.back().node[key];
    if (node.raw().IsDefined() && node.raw().IsNull()) node.Fail("no value given");
    return node;
  }
  static std::string Scalar(const config::YamlNode& node) {
    return node.raw().IsScalar() ? node.raw().Scalar() : "a list or map";
  }
  [[noreturn]] static void OutOfRange(const config::YamlNode& node, const Range& range,
                                      const std::string& unit) {
    node.Fail(Scalar(node) + " is out of range: expected " + range.Text() +
              (unit.empty() ? "" : " (" + unit + ")"));
  }
  void Info(const char* key, const char* type, const Range& range, const char* unit) {
    Level& level = stack_.back();
    level.keys.push_back(key);
    if (mode_ != Mode::kList) return;
    ConfigFieldInfo info;
    info.key = level.path.empty() ? key : level.path + "." + key;
    info.type = type;
    info.range = range.Text();
    info.unit = unit;
    info.has_out_of_range_example = range.Outside(&info.out_of_range_example);
    fields_.push_back(info);
  }
  static std::string Comment(const std::string& unit, const std::string& range) {
    if (unit.empty() && range.empty()) return "";
    if (unit.empty()) return "# " + range;
    if (range.empty()) return "# " + unit;
    return "# " + unit + ", " + range;
  }
  std::string Indent() const { return std::string(2 * (stack_.size() - 1), ' '); }
  void Line(const char* key, const std::string& value, const std::string& comment) {
    out_ << Indent() << key << ": " << value;
    if (!comment.empty()) out_ << "  " << comment;
    out_ << "\n";
  }

  Mode mode_;
  std::vector<Level> stack_;
  std::ostringstream out_;
  std::vector<ConfigFieldInfo> fields_;
};

// --- The field lists: one per options struct, keys = the structs' field names ---------------
// Ranges repeat the structs' Validate() for single fields (so the message names the key);
// cross-field rules stay in Validate(), run by Section() after loading.

void Visit(Fields& f, sim::CalibrationError& o) {
  f.Number("translation_m", o.translation_m, ClosedOpen(0.0, 0.5), "m");
  f.Number("rotation_rad", o.rotation_rad, ClosedOpen(0.0, M_PI / 2), "rad");
}

void Visit(Fields& f, sim::RenderOptions& o) {
  f.Flag("shadows", o.shadows);
  f.Flag("reflections", o.reflections);
  f.Flag("skybox", o.skybox);
  f.Integer("msaa_samples", o.msaa_samples, Closed(0, 16));
  f.Integer("offscreen_width", o.offscreen_width, Closed(0, sim::kMaxOffscreenPx), "px");
  f.Integer("offscreen_height", o.offscreen_height, Closed(0, sim::kMaxOffscreenPx), "px");
  f.Integer("max_scene_geoms", o.max_scene_geoms, Closed(1, sim::kMaxSceneGeoms));
}

void Visit(Fields& f, sim::MjcfOptions& o) {
  // 0.1 ms: a 60 s trial is then 600 000 steps; 1e-7 s made a run that never ended (issue 23).
  f.Number("timestep_s", o.timestep_s, Closed(1e-4, 0.01), "s");
  f.Number("kp_proximal", o.kp_proximal, Gt(0.0), "N m/rad");
  f.Number("kd_proximal", o.kd_proximal, Ge(0.0), "N m s/rad");
  f.Number("kp_distal", o.kp_distal, Gt(0.0), "N m/rad");
  f.Number("kd_distal", o.kd_distal, Ge(0.0), "N m s/rad");
  f.Number("armature", o.armature, Ge(0.0), "kg m^2");
  f.Integer("nconmax", o.nconmax, Closed(0, 1000000), "contacts, 0 = sized for the scene");
  f.Integer("njmax", o.njmax, Closed(0, 6000000), "constraint rows, 0 = sized for the scene");
}

// Camera models (docs/camera.md). Ranges: the noise models' Validate() for single fields, plus an
// upper bound where a larger value is no camera (a 1 m stereo baseline, a 100 px smoothing
// kernel); max_range_m > min_range_m and the quantisation's step count stay in Validate().
void Visit(Fields& f, camera::DepthNoiseModel& o) {
  f.Flag("enabled", o.enabled);
  f.Number("baseline_m", o.baseline_m, OpenClosed(0.0, 1.0), "m");
  f.Number("subpixel_sigma_px", o.subpixel_sigma_px, Closed(0.0, 5.0),
           "px, 0 = no disparity noise");
  f.Number("correlated_fraction", o.correlated_fraction, Closed(0.0, 1.0),
           "share of the disparity variance");
  f.Number("correlation_length_px", o.correlation_length_px, Closed(0.5, 64.0), "px");
  f.Number("min_range_m", o.min_range_m, Closed(0.0, 100.0), "m");
  f.Number("max_range_m", o.max_range_m, OpenClosed(0.0, 100.0), "m, above min_range_m");
  f.Number("quantization_m", o.quantization_m, Closed(0.0, 0.1), "m, 0 = none");
  f.Flag("occlusion_shadow", o.occlusion_shadow);
  f.Flag("left_invalid_band", o.left_invalid_band);
  f.Number("edge_jump_px", o.edge_jump_px, OpenClosed(0.0, 1000.0), "px of disparity");
  f.Integer("edge_width_px", o.edge_width_px, Closed(0, 32), "px");
  f.Number("edge_dropout_prob", o.edge_dropout_prob, Closed(0.0, 1.0), "probability, 0 = none");
  f.Number("hole_density_per_mpx", o.hole_density_per_mpx, Closed(0.0, 100000.0),
           "holes per megapixel, 0 = none");
  f.Integer("hole_max_radius_px", o.hole_max_radius_px, Closed(1, 100), "px");
}

void Visit(Fields& f, camera::RgbNoiseModel& o) {
  f.Flag("enabled", o.enabled);
  f.Number("read_sigma", o.read_sigma, Closed(0.0, 255.0), "8-bit grey levels, 0 = none");
  f.Number("shot_gain", o.shot_gain, Closed(0.0, 255.0),
           "8-bit grey levels (variance per level), 0 = none");
}

void Visit(Fields& f, sim::CameraModel& o) {
  using M = sim::CameraModel;
  f.Integer("width", o.width, Closed(M::kMinImageSize, M::kMaxImageSize), "px");
  f.Integer("height", o.height, Closed(M::kMinImageSize, M::kMaxImageSize), "px");
  f.Number("fovy_deg", o.fovy_deg, Open(M::kMinFovyDeg, M::kMaxFovyDeg),
           "deg, vertical field of view");
  f.Section(
      "depth_noise", [&] { Visit(f, o.depth_noise); }, [&] { o.depth_noise.Validate(); });
  f.Section(
      "rgb_noise", [&] { Visit(f, o.rgb_noise); }, [&] { o.rgb_noise.Validate(); });
}

// The effects of real hardware (docs/reality-gap.md gives each value's source).
void Visit(Fields& f, sim::RealityOptions& o) {
  f.Seed("robot_seed", o.robot_seed);
  f.Section("robot", [&] {
    sim::RobotRealism& r = o.robot;
    f.Flag("kinematic_errors", r.kinematic_errors);
    f.Number("joint_offset_sigma_rad", r.joint_offset_sigma_rad, Closed(0.0, 0.02), "rad");
    f.Number("link_offset_sigma_m", r.link_offset_sigma_m, Closed(0.0, 0.01), "m");
    f.Flag("reading_errors", r.reading_errors);
    f.Number("encoder_resolution_rad", r.encoder_resolution_rad, Closed(0.0, 0.01),
             "rad, 0 = exact");
    f.Number("reading_noise_sigma_rad", r.reading_noise_sigma_rad, Closed(0.0, 0.01), "rad");
    f.Flag("controller_dynamics", r.controller_dynamics);
    f.Number("command_dead_time_s", r.command_dead_time_s, Closed(0.0, 1.0), "s");
    f.Number("lag_time_constant_s", r.lag_time_constant_s, Closed(0.0, 1.0), "s");
  });
  f.Section("timing", [&] {
    sim::TimingRealism& t = o.timing;
    f.Flag("frame_age", t.frame_age);
    f.Number("global_frame_age_s", t.global_frame_age_s, Closed(0.0, 1.0), "s");
    f.Number("wrist_frame_age_s", t.wrist_frame_age_s, Closed(0.0, 1.0), "s");
    f.Flag("motion_blur", t.motion_blur);
    f.Number("exposure_s", t.exposure_s, Closed(0.0, 0.1), "s");
  });
  f.Section("cameras", [&] {
    sim::CameraRealism& c = o.cameras;
    f.Flag("intrinsics_error", c.intrinsics_error);
    f.Number("focal_error_sigma", c.focal_error_sigma, Closed(0.0, 0.2), "relative");
    f.Number("principal_point_sigma_px", c.principal_point_sigma_px, Closed(0.0, 100.0), "px");
    f.Flag("exposure_variation", c.exposure_variation);
    f.Number("exposure_gain_range", c.exposure_gain_range, Closed(0.0, 0.9), "relative");
    f.Number("white_balance_range", c.white_balance_range, Closed(0.0, 0.9), "relative");
  });
  f.Section("hands", [&] {
    sim::HandRealism& h = o.hands;
    f.Flag("grasp_play", h.grasp_play);
    f.Number("grasp_play_m", h.grasp_play_m, Closed(0.0, 0.01), "m, ± uniform");
    f.Number("grasp_play_rad", h.grasp_play_rad, Closed(0.0, 0.5), "rad, ± uniform");
    f.Flag("arm_collisions", h.arm_collisions);
  });
  f.Section("lighting", [&] {
    sim::LightingRealism& l = o.lighting;
    f.Flag("light_colour", l.light_colour);
    f.Number("light_cct_min_k", l.light_cct_min_k, Closed(1667.0, 25000.0), "K");
    f.Number("light_cct_max_k", l.light_cct_max_k, Closed(1667.0, 25000.0), "K");
  });
}

void Visit(Fields& f, sim::WorldOptions& o) {
  f.Number("control_period_s", o.control_period_s, Closed(0.005, 1.0), "s");
  f.Flag("sensor_noise", o.sensor_noise);
  f.Flag("plain_task_objects", o.plain_task_objects);
  f.Section(
      "reality", [&] { Visit(f, o.reality); }, [&] { o.reality.Validate(); });
  f.Section("wrist_calibration_error", [&] { Visit(f, o.wrist_calibration_error); });
  f.Section("global_calibration_error", [&] { Visit(f, o.global_calibration_error); });
  f.Section(
      "render", [&] { Visit(f, o.render); }, [&] { o.render.Validate(); });
  f.Section("mjcf", [&] { Visit(f, o.mjcf); });
  // The models the scene (global camera: d415) and the robot description (wrist: d405) name.
  // Size and field of view are single-field ranges; the noise sections run their Validate().
  f.Section("cameras", [&] {
    f.Section("d415", [&] { Visit(f, o.cameras.d415); });
    f.Section("d405", [&] { Visit(f, o.cameras.d405); });
  });
}

void Visit(Fields& f, estimation::BottleneckUkfOptions& o) {
  f.Number("alpha", o.alpha, OpenClosed(0.0, 10.0));
  f.Number("beta", o.beta, Ge(0.0));
  f.Number("kappa", o.kappa, Any());
  f.Number("max_sigma_point_rotation_rad", o.max_sigma_point_rotation_rad, Open(0.0, M_PI), "rad");
  f.Integer("mean_max_iterations", o.mean_max_iterations, Ge(1));
  f.Number("mean_tolerance_rad", o.mean_tolerance_rad, Open(0.0, 1e-3), "rad");
  f.Vector6("process_noise_std", o.process_noise_std, Ge(0.0), "[m m m rad rad rad] per sqrt(s)");
  f.Vector6("default_measurement_std", o.default_measurement_std, Gt(0.0), "[m m m rad rad rad]");
  f.Number("measurement_covariance_scale", o.measurement_covariance_scale, Gt(0.0));
  f.Flag("gating_enabled", o.gating_enabled);
  f.Number("gate_probability", o.gate_probability, Open(0.0, 1.0));
  f.Enum<estimation::NoiseAdaptation>("noise_adaptation", o.noise_adaptation,
                                      {{"none", estimation::NoiseAdaptation::kNone},
                                       {"sage_husa", estimation::NoiseAdaptation::kSageHusa}});
  f.Number("adaptation_forgetting_factor", o.adaptation_forgetting_factor, Open(0.0, 1.0));
  f.Number("adaptation_min_scale", o.adaptation_min_scale, OpenClosed(0.0, 1.0));
  f.Number("adaptation_max_scale", o.adaptation_max_scale, Ge(1.0));
  f.Number("symmetry_tolerance", o.symmetry_tolerance, ClosedOpen(0.0, 1e-3));
}

void Visit(Fields& f, estimation::RelativePoseThresholds& o) {
  f.Number("max_translation_m", o.max_translation_m, Gt(0.0), "m");
  f.Number("max_rotation_rad", o.max_rotation_rad, Gt(0.0), "rad");
  f.Number("max_translation_std_m", o.max_translation_std_m, Gt(0.0), "m");
  f.Number("max_rotation_std_rad", o.max_rotation_std_rad, Gt(0.0), "rad");
  f.Number("max_innovation_translation_m", o.max_innovation_translation_m, Gt(0.0), "m");
  f.Number("max_innovation_rotation_rad", o.max_innovation_rotation_rad, Gt(0.0), "rad");
}

void Visit(Fields& f, servo::TwoHalfDLawOptions& o) {
  f.Number("gain_per_s", o.gain_per_s, Gt(0.0), "1/s");
  f.Number("max_linear_speed_m_s", o.max_linear_speed_m_s, Gt(0.0), "m/s");
  f.Number("max_angular_speed_rad_s", o.max_angular_speed_rad_s, Gt(0.0), "rad/s");
  f.Number("converged_translation", o.converged_translation, Gt(0.0), "normalized (|dp| / Z*)");
  f.Number("converged_rotation_rad", o.converged_rotation_rad, Gt(0.0), "rad");
}

/// `with_mode`: ThreeStageServo overrides the mode (always 6-DoF), so its file has no such key.
void Visit(Fields& f, kinematics::DifferentialIkOptions& o, bool with_mode) {
  if (with_mode) {
    f.Enum<kinematics::IkMode>(
        "mode", o.mode, {{"6dof", kinematics::IkMode::k6Dof}, {"4dof", kinematics::IkMode::k4Dof}});
  }
  f.Number("rotation_weight_m", o.rotation_weight_m, Open(0.0, 10.0), "m/rad");
  f.Number("manipulability_ratio", o.manipulability_ratio, ClosedOpen(0.0, 1.0));
  f.Number("max_damping_m", o.max_damping_m, ClosedOpen(0.0, 1.0), "m");
  f.Number("velocity_limit_fraction", o.velocity_limit_fraction, OpenClosed(0.0, 1.0));
  f.Number("joint_limit_margin_rad", o.joint_limit_margin_rad, ClosedOpen(0.0, 1.0), "rad");
  f.Number("joint_limit_gain", o.joint_limit_gain, ClosedOpen(0.0, 1000.0), "1/s");
}

void Visit(Fields& f, perception::ClusterSegmenterOptions& o) {
  f.Integer("stride_px", o.stride_px, Ge(1), "px");
  f.Number("min_depth_m", o.min_depth_m, Ge(0.0), "m");
  f.Number("max_depth_m", o.max_depth_m, Gt(0.0), "m");
  f.Number("plane_distance_m", o.plane_distance_m, Gt(0.0), "m");
  f.Integer("plane_ransac_iterations", o.plane_ransac_iterations, Ge(1));
  f.Integer("plane_fit_max_points", o.plane_fit_max_points, Ge(3));
  f.Number("min_plane_inlier_fraction", o.min_plane_inlier_fraction, Closed(0.0, 1.0));
  f.Number("min_height_m", o.min_height_m, Ge(0.0), "m");
  f.Number("max_height_m", o.max_height_m, Gt(0.0), "m");
  f.Number("cluster_eps_m", o.cluster_eps_m, Gt(0.0), "m");
  f.Integer("cluster_window_cells", o.cluster_window_cells, Ge(1), "lift cells");
  f.Integer("min_cluster_points", o.min_cluster_points, Ge(3));
  f.Integer("max_clusters", o.max_clusters, Ge(1));
  f.Integer("hue_bins", o.hue_bins, Ge(1));
  f.Integer("saturation_bins", o.saturation_bins, Ge(1));
  f.Integer("value_bins", o.value_bins, Ge(1));
  f.Number("achromatic_saturation", o.achromatic_saturation, ClosedOpen(0.0, 1.0));
  f.Number("shape_voxel_m", o.shape_voxel_m, Gt(0.0), "m");
  f.Number("normal_radius_m", o.normal_radius_m, Gt(0.0), "m");
  f.Number("fpfh_radius_m", o.fpfh_radius_m, Gt(0.0), "m");
  f.Number("weight_color", o.weight_color, Ge(0.0));
  f.Number("weight_size", o.weight_size, Ge(0.0));
  f.Number("weight_shape", o.weight_shape, Ge(0.0));
  f.Number("size_sigma", o.size_sigma, Gt(0.0));
  f.Number("max_size_ratio", o.max_size_ratio, Gt(1.0));
  f.Number("min_score", o.min_score, Closed(0.0, 1.0));
  f.Number("min_score_margin", o.min_score_margin, Closed(0.0, 1.0));
  f.Number("mask_depth_tolerance_m", o.mask_depth_tolerance_m, Gt(0.0), "m");
  f.Number("mask_min_height_m", o.mask_min_height_m, Ge(0.0), "m");
  f.Integer("close_kernel_px", o.close_kernel_px, Ge(0), "px, 0, 1 or odd");
  f.Flag("split_supports", o.split_supports);
  f.Integer("max_support_planes", o.max_support_planes, Ge(0));
  f.Number("support_max_tilt_rad", o.support_max_tilt_rad, ClosedOpen(0.0, M_PI / 2), "rad");
  f.Integer("min_support_points", o.min_support_points, Ge(3));
  f.Number("split_min_size_ratio", o.split_min_size_ratio, Ge(1.0));
  f.Flag("split_by_color", o.split_by_color);
  f.Number("color_split_min_weight", o.color_split_min_weight, OpenClosed(0.0, 1.0));
  f.Integer("max_alternatives", o.max_alternatives, Ge(0));
  f.Number("color_rescue_min_similarity", o.color_rescue_min_similarity, Closed(0.0, 1.0));
  f.Integer("max_color_rescues", o.max_color_rescues, Ge(0));
}

void Visit(Fields& f, perception::GlobalRegistrationOptions& o) {
  f.Integer("stride_px", o.stride_px, Ge(1), "px");
  f.Number("min_depth_m", o.min_depth_m, Ge(0.0), "m");
  f.Number("max_depth_m", o.max_depth_m, Gt(0.0), "m");
  f.Number("voxel_m", o.voxel_m, Gt(0.0), "m");
  f.Number("coarse_voxel_m", o.coarse_voxel_m, Gt(0.0), "m");
  f.Integer("outlier_neighbors", o.outlier_neighbors, Ge(0));
  f.Number("outlier_std_ratio", o.outlier_std_ratio, Gt(0.0));
  f.Integer("min_points", o.min_points, Ge(3));
  f.Number("normal_radius_m", o.normal_radius_m, Gt(0.0), "m");
  f.Number("fpfh_radius_m", o.fpfh_radius_m, Gt(0.0), "m");
  f.Integer("fpfh_max_neighbors", o.fpfh_max_neighbors, Ge(3));
  f.Flag("use_fgr", o.use_fgr);
  f.Number("fgr_max_correspondence_m", o.fgr_max_correspondence_m, Gt(0.0), "m");
  f.Integer("fgr_iterations", o.fgr_iterations, Ge(1));
  f.Flag("use_ransac", o.use_ransac);
  f.Number("ransac_max_correspondence_m", o.ransac_max_correspondence_m, Gt(0.0), "m");
  f.Integer("ransac_max_iterations", o.ransac_max_iterations, Ge(1));
  f.Number("ransac_confidence", o.ransac_confidence, OpenClosed(0.0, 1.0));
  f.Number("ransac_edge_similarity", o.ransac_edge_similarity, Open(0.0, 1.0));
  f.Integer("yaw_hypotheses", o.yaw_hypotheses, Ge(1));
  f.Integer("table_yaw_hypotheses", o.table_yaw_hypotheses, Ge(0));
  f.Number("icp_coarse_correspondence_m", o.icp_coarse_correspondence_m, Gt(0.0), "m");
  f.Integer("icp_coarse_max_iterations", o.icp_coarse_max_iterations, Ge(1));
  f.Number("duplicate_translation_m", o.duplicate_translation_m, Gt(0.0), "m");
  f.Number("duplicate_rotation_rad", o.duplicate_rotation_rad, Gt(0.0), "rad");
  f.Number("icp_fine_correspondence_m", o.icp_fine_correspondence_m, Gt(0.0), "m");
  f.Integer("icp_refine_max_iterations", o.icp_refine_max_iterations, Ge(1));
  f.Number("refine_score_window", o.refine_score_window, Ge(0.0));
  f.Integer("max_refined_hypotheses", o.max_refined_hypotheses, Ge(1));
  f.Flag("colored_icp", o.colored_icp);
  f.Number("colored_icp_lambda_geometric", o.colored_icp_lambda_geometric, Closed(0.0, 1.0));
  f.Integer("icp_max_iterations", o.icp_max_iterations, Ge(1));
  f.Number("icp_relative_tolerance", o.icp_relative_tolerance, Gt(0.0));
  f.Number("icp_runaway_fitness_drop", o.icp_runaway_fitness_drop, Closed(0.0, 1.0));
  f.Flag("select_by_color", o.select_by_color);
  f.Number("color_weight", o.color_weight, Ge(0.0));
  f.Number("candidate_color_weight", o.candidate_color_weight, Ge(0.0));
  f.Number("score_tie", o.score_tie, Ge(0.0));
  f.Number("min_fitness", o.min_fitness, Closed(0.0, 1.0));
  f.Number("max_inlier_rmse_m", o.max_inlier_rmse_m, Gt(0.0), "m");
  f.Number("min_color_ncc", o.min_color_ncc, Closed(-1.0, 1.0));
  f.Flag("occlusion_aware_fitness", o.occlusion_aware_fitness);
  f.Number("depth_agreement_m", o.depth_agreement_m, Gt(0.0), "m");
  f.Number("min_depth_agreement", o.min_depth_agreement, Closed(0.0, 1.0));
  f.Number("min_visible_fraction", o.min_visible_fraction, Closed(0.0, 1.0));
  f.Number("min_fitness_occluded", o.min_fitness_occluded, Closed(0.0, 1.0));
  f.Number("distinct_rotation_rad", o.distinct_rotation_rad, OpenClosed(0.0, M_PI), "rad");
  f.Integer("support_yaw_hypotheses", o.support_yaw_hypotheses, Ge(0));
  f.Flag("slide_hypotheses", o.slide_hypotheses);
  f.Number("slide_min_m", o.slide_min_m, Ge(0.0), "m");
  f.Integer("support_ring_px", o.support_ring_px, Ge(1), "px");
  f.Integer("support_planes", o.support_planes, Ge(0));
  f.Integer("support_min_points", o.support_min_points, Ge(3));
  // Their order (min <= max) is checked by GlobalRegistrationOptions::Validate().
  f.Number("support_min_tilt_rad", o.support_min_tilt_rad, ClosedOpen(0.0, M_PI / 2), "rad");
  f.Number("support_max_tilt_rad", o.support_max_tilt_rad, ClosedOpen(0.0, M_PI / 2), "rad");
}

const std::vector<std::string> kFeatureTypes = {"sift", "orb", "akaze", "xfeat"};
const std::vector<std::string> kMatcherTypes = {"mnn_ratio", "xfeat_mnn", "lighterglue"};

void Visit(Fields& f, perception::FeatureOptions& o) {
  f.Choice("type", o.type, kFeatureTypes);
  f.Text("weights_dir", o.weights_dir, "folder of xfeat_backbone_640x640.onnx (type xfeat)");
  f.Integer("max_features", o.max_features, Ge(1));
  f.Number("downscale", o.downscale, OpenClosed(0.0, 1.0));
  f.Integer("context_margin_px", o.context_margin_px, Ge(0), "px");
  f.Integer("sift_octave_layers", o.sift_octave_layers, Ge(1));
  f.Number("sift_contrast_threshold", o.sift_contrast_threshold, Gt(0.0));
  f.Number("sift_edge_threshold", o.sift_edge_threshold, Gt(0.0));
  f.Number("sift_sigma", o.sift_sigma, Gt(0.0), "px");
  f.Number("orb_scale_factor", o.orb_scale_factor, Gt(1.0));
  f.Integer("orb_levels", o.orb_levels, Ge(1));
  f.Integer("orb_fast_threshold", o.orb_fast_threshold, Ge(1), "grey levels");
  f.Number("akaze_threshold", o.akaze_threshold, Gt(0.0));
  f.Integer("akaze_octaves", o.akaze_octaves, Ge(1));
  f.Integer("akaze_octave_layers", o.akaze_octave_layers, Ge(1));
  f.Number("xfeat_input_scale", o.xfeat_input_scale, OpenClosed(0.0, 4.0));
  f.Number("xfeat_detection_threshold", o.xfeat_detection_threshold, ClosedOpen(0.0, 1.0));
}

void Visit(Fields& f, perception::MatcherOptions& o) {
  f.Choice("type", o.type, kMatcherTypes);
  f.Text("weights_dir", o.weights_dir, "folder of lighterglue_L3.onnx (type lighterglue)");
  f.Number("lighterglue_min_score", o.lighterglue_min_score, ClosedOpen(0.0, 1.0));
  f.Number("xfeat_mnn_min_cossim", o.xfeat_mnn_min_cossim, ClosedOpen(-1.0, 1.0));
  f.Number("ratio", o.ratio, OpenClosed(0.0, 1.0));
  f.Flag("mutual", o.mutual);
  f.Integer64("brute_force_max_pairs", o.brute_force_max_pairs, Ge(0));
  f.Integer("flann_trees", o.flann_trees, Ge(1));
  f.Integer("flann_checks", o.flann_checks, Ge(1));
  f.Integer("lsh_tables", o.lsh_tables, Ge(1));
  f.Integer("lsh_key_size", o.lsh_key_size, Closed(1, 32), "bits");
  f.Integer("lsh_multi_probe_level", o.lsh_multi_probe_level, Ge(0));
}

void Visit(Fields& f, geometry::RansacOptions& o) {
  f.Number("inlier_threshold_m", o.inlier_threshold_m, Gt(0.0), "m");
  f.Number("confidence", o.confidence, Open(0.0, 1.0));
  f.Integer("max_iterations", o.max_iterations, Ge(1));
  f.Integer("min_iterations", o.min_iterations, Ge(0));
  f.Integer("max_refinements", o.max_refinements, Ge(0));
  f.Integer("min_inliers", o.min_inliers, Ge(3));
  f.Flag("use_weights", o.use_weights);
  f.Seed("seed", o.seed);
}

/// Features + matcher sections shared by stage 2 and stage 3.
void VisitFeaturesAndMatcher(Fields& f, perception::FeatureOptions& features,
                             perception::MatcherOptions& matcher) {
  f.Section(
      "features", [&] { Visit(f, features); }, [&] { features.Validate(); });
  f.Section(
      "matcher", [&] { Visit(f, matcher); },
      [&] {
        matcher.Validate();
        perception::ValidateFeatureMatcherPair(features, matcher);
      });
}

void Visit(Fields& f, perception::WristGeometryOptions& o) {
  f.Number("coarse_voxel_m", o.coarse_voxel_m, OpenClosed(0.0, 0.05), "m");
  f.Number("fine_voxel_m", o.fine_voxel_m, OpenClosed(0.0, 0.05), "m");
  f.Number("normal_radius_m", o.normal_radius_m, Gt(0.0), "m");
  f.Number("coarse_correspondence_m", o.coarse_correspondence_m, Gt(0.0), "m");
  f.Number("fine_correspondence_m", o.fine_correspondence_m, Gt(0.0), "m");
  f.Integer("coarse_max_iterations", o.coarse_max_iterations, Ge(1));
  f.Integer("fine_max_iterations", o.fine_max_iterations, Ge(1));
  f.Number("crop_margin_m", o.crop_margin_m, Ge(0.0), "m");
  f.Integer("live_stride", o.live_stride, Closed(1.0, 16.0), "px");
  f.Number("min_depth_m", o.min_depth_m, Ge(0.0), "m");
  f.Number("max_depth_m", o.max_depth_m, Gt(0.0), "m");
  f.Integer("min_points", o.min_points, Ge(6), "points");
  f.Number("min_fitness", o.min_fitness, OpenClosed(0.0, 1.0));
  f.Number("max_rmse_m", o.max_rmse_m, Gt(0.0), "m");
  f.Number("min_sigma_m", o.min_sigma_m, Gt(0.0), "m");
  f.Number("correlation_factor", o.correlation_factor, Ge(1.0));
  f.Number("max_observed_std_m", o.max_observed_std_m, Gt(0.0), "m");
  f.Number("min_information_fraction", o.min_information_fraction, ClosedOpen(0.0, 1.0));
  f.Number("unobserved_std_m", o.unobserved_std_m, Gt(0.0), "m");
  f.Number("max_correction_m", o.max_correction_m, Gt(0.0), "m");
  f.Number("max_correction_rad", o.max_correction_rad, Gt(0.0), "rad");
  f.Integer("min_observed_dofs", o.min_observed_dofs, Closed(1.0, 6.0), "directions");
  f.Flag("use_silhouette", o.use_silhouette);
  f.Integer("silhouette_contour_step_px", o.silhouette_contour_step_px, Closed(1.0, 64.0), "px");
  f.Integer("silhouette_margin_px", o.silhouette_margin_px, Closed(0.0, 1000.0), "px");
  f.Integer("silhouette_min_points", o.silhouette_min_points, Ge(6), "points");
  f.Number("silhouette_sigma_px", o.silhouette_sigma_px, Gt(0.0), "px");
  f.Number("silhouette_correlation_factor", o.silhouette_correlation_factor, Ge(1.0));
  f.Number("silhouette_huber_px", o.silhouette_huber_px, Gt(0.0), "px");
  f.Integer("silhouette_iterations", o.silhouette_iterations, Closed(1.0, 100.0));
  f.Number("silhouette_min_inlier_fraction", o.silhouette_min_inlier_fraction, Closed(0.0, 1.0));
  f.Number("silhouette_max_rms_px", o.silhouette_max_rms_px, Gt(0.0), "px");
}

void Visit(Fields& f, perception::WristPoseEstimatorOptions& o) {
  VisitFeaturesAndMatcher(f, o.features, o.matcher);
  f.Flag("use_ransac", o.use_ransac);
  f.Flag("use_weights", o.use_weights);
  f.Section(
      "ransac", [&] { Visit(f, o.ransac); }, [&] { o.ransac.Validate(); });
  f.Integer("min_matches", o.min_matches, Ge(3));
  f.Number("min_depth_m", o.min_depth_m, Gt(0.0), "m");
  f.Number("max_depth_m", o.max_depth_m, Gt(0.0), "m");
  f.Number("max_depth_jump_m", o.max_depth_jump_m, Ge(0.0), "m");
  f.Number("max_depth_jump_fraction", o.max_depth_jump_fraction, Ge(0.0));
  f.Integer("bottleneck_roi_margin_px", o.bottleneck_roi_margin_px, Ge(0), "px");
  f.Integer("live_mask_margin_px", o.live_mask_margin_px, Ge(0), "px");
  f.Integer("live_roi_margin_px", o.live_roi_margin_px, Ge(0), "px");
  f.Flag("retry_full_frame_on_failure", o.retry_full_frame_on_failure);
  f.Integer("full_frame_max_features", o.full_frame_max_features, Ge(0));
  f.Number("covariance_min_sigma_m", o.covariance_min_sigma_m, Ge(0.0), "m");
}

void Visit(Fields& f, perception::HomographyEstimatorOptions& o) {
  VisitFeaturesAndMatcher(f, o.features, o.matcher);
  f.Integer("min_matches", o.min_matches, Ge(4));
  f.Integer("min_inliers", o.min_inliers, Ge(4));
  f.Number("reprojection_threshold_px", o.reprojection_threshold_px, Gt(0.0), "px");
  f.Number("confidence", o.confidence, Open(0.0, 1.0));
  f.Integer("max_iterations", o.max_iterations, Ge(1));
  f.Flag("refine_on_inliers", o.refine_on_inliers);
  f.Number("min_depth_m", o.min_depth_m, Gt(0.0), "m");
  f.Number("max_depth_m", o.max_depth_m, Gt(0.0), "m");
  f.Number("max_depth_jump_m", o.max_depth_jump_m, Ge(0.0), "m");
  f.Number("max_depth_jump_fraction", o.max_depth_jump_fraction, Ge(0.0));
  f.Integer("bottleneck_roi_margin_px", o.bottleneck_roi_margin_px, Ge(0), "px");
  f.Integer("live_mask_margin_px", o.live_mask_margin_px, Ge(0), "px");
  // Negative = search the whole frame (the struct's documented meaning).
  f.Integer("live_search_margin_px", o.live_search_margin_px, Any(), "px, < 0 = whole frame");
  f.Integer("bidirectional_mask_dilation_px", o.bidirectional_mask_dilation_px, Ge(0), "px");
  f.Number("bidirectional_max_translation_error", o.bidirectional_max_translation_error, Ge(0.0),
           "normalized");
  f.Number("bidirectional_max_rotation_rad", o.bidirectional_max_rotation_rad, Ge(0.0), "rad");
  f.Flag("rho_from_depth", o.rho_from_depth);
  f.Integer("depth_rotation_min_pairs", o.depth_rotation_min_pairs, Ge(3));
  f.Number("depth_rotation_max_residual_m", o.depth_rotation_max_residual_m, Gt(0.0), "m");
  f.Number("min_translation_ratio_for_normal", o.min_translation_ratio_for_normal, Ge(0.0));
}

void Visit(Fields& f, servo::ThreeStageServoOptions& o) {
  f.Number("gain_translation_per_s", o.gain_translation_per_s, Gt(0.0), "1/s");
  f.Number("gain_rotation_per_s", o.gain_rotation_per_s, Gt(0.0), "1/s");
  f.Number("max_speed_m_s", o.max_speed_m_s, Gt(0.0), "m/s");
  f.Number("max_angular_rad_s", o.max_angular_rad_s, Gt(0.0), "rad/s");
  f.Integer("max_global_failures", o.max_global_failures, Ge(1));
  f.Integer("max_stage1_reruns", o.max_stage1_reruns, Ge(0));
  f.Number("prior_reached_m", o.prior_reached_m, Gt(0.0), "m");
  f.Number("prior_reached_rad", o.prior_reached_rad, Gt(0.0), "rad");
  f.Integer("stage1_settle_steps", o.stage1_settle_steps, Ge(0), "steps");
  f.Number("stage1_stall_s", o.stage1_stall_s, Ge(0.0), "s");
  f.Number("stage1_progress_m", o.stage1_progress_m, Gt(0.0), "m");
  f.Number("rejected_prior_radius_m", o.rejected_prior_radius_m, Ge(0.0), "m");
  f.Number("rejected_prior_rad", o.rejected_prior_rad, Ge(0.0), "rad");
  f.Integer("tentative_after_refusals", o.tentative_after_refusals, Ge(0), "frames");
  f.Number("tentative_min_fitness", o.tentative_min_fitness, Closed(0.0, 1.0));
  f.Number("tentative_min_color_ncc", o.tentative_min_color_ncc, Closed(-1.0, 1.0));
  f.Number("tentative_color_weight", o.tentative_color_weight, Ge(0.0));
  f.Integer("stage2_min_inliers", o.stage2_min_inliers, Ge(3));
  f.Integer("stability_window", o.stability_window, Ge(2), "steps");
  f.Number("stage2_max_spread_m", o.stage2_max_spread_m, Gt(0.0), "m");
  f.Number("stage2_max_spread_rad", o.stage2_max_spread_rad, Gt(0.0), "rad");
  f.Section(
      "ukf", [&] { Visit(f, o.ukf); }, [&] { o.ukf.Validate(); });
  f.Vector6("prior_std", o.prior_std, Gt(0.0), "[m m m rad rad rad]");
  f.Number("wrist_covariance_scale", o.wrist_covariance_scale, Gt(0.0));
  f.Number("wrist_min_std_m", o.wrist_min_std_m, Gt(0.0), "m");
  f.Number("wrist_min_std_rad", o.wrist_min_std_rad, Gt(0.0), "rad");
  f.Section(
      "stage3_entry", [&] { Visit(f, o.stage3_entry); }, [&] { o.stage3_entry.Validate(); });
  f.Integer("stage3_window", o.stage3_window, Ge(1), "steps");
  f.Integer("max_consecutive_rejections", o.max_consecutive_rejections, Ge(1));
  f.Section(
      "law", [&] { Visit(f, o.law); }, [&] { o.law.Validate(); });
  f.Integer("converge_window", o.converge_window, Ge(1), "frames");
  f.Number("stage3_min_inlier_ratio", o.stage3_min_inlier_ratio, Closed(0.0, 1.0));
  f.Number("stage3_max_rotation_jump_rad", o.stage3_max_rotation_jump_rad, Gt(0.0), "rad");
  f.Flag("stage3_tilt_from_depth", o.stage3_tilt_from_depth);
  f.Integer("stage3_max_failures", o.stage3_max_failures, Ge(1), "steps");
  f.Flag("use_geometry", o.use_geometry);
  f.Integer("geometry_below_matches", o.geometry_below_matches, Ge(0), "matches, 0 = never");
  f.Integer("geometry_min_observed_dofs", o.geometry_min_observed_dofs, Closed(1.0, 6.0),
            "directions");
  f.Number("geometry_covariance_scale", o.geometry_covariance_scale, Gt(0.0));
  f.Section(
      "geometry", [&] { Visit(f, o.geometry); }, [&] { o.geometry.Validate(); });
  f.Integer("max_wrist_failures", o.max_wrist_failures, Ge(1), "steps");
  f.Number("global_recheck_period_s", o.global_recheck_period_s, Ge(0.0), "s, 0 = never");
  f.Number("global_latency_s", o.global_latency_s, Closed(0.0, 10.0),
           "s of loop time from hand-over to use, 0 = in the loop");
  f.Flag("global_when_ready", o.global_when_ready);
  f.Flag("fuse_global_rechecks", o.fuse_global_rechecks);
  f.Number("object_moved_m", o.object_moved_m, Gt(0.0), "m");
  f.Number("object_moved_rad", o.object_moved_rad, Gt(0.0), "rad");
  f.Number("timeout_s", o.timeout_s, Gt(0.0), "s");
  f.Section(
      "ik", [&] { Visit(f, o.ik, /*with_mode=*/false); }, [&] { o.ik.Validate(); });
  f.Section(
      "segmenter", [&] { Visit(f, o.segmenter); }, [&] { o.segmenter.Validate(); });
  f.Section(
      "registration", [&] { Visit(f, o.registration); }, [&] { o.registration.Validate(); });
  f.Section(
      "wrist", [&] { Visit(f, o.wrist); }, [&] { o.wrist.Validate(); });
  f.Section(
      "homography", [&] { Visit(f, o.homography); }, [&] { o.homography.Validate(); });
}

// --- The baselines (docs/baselines.md). six_dof and control_period_s are not keys: the trial
// sets them from the condition and world.control_period_s, as for the servo section. ---

void Visit(Fields& f, servo::GlobalOpenLoopServoOptions& o) {
  f.Number("gain_translation_per_s", o.gain_translation_per_s, Gt(0.0), "1/s");
  f.Number("gain_rotation_per_s", o.gain_rotation_per_s, Gt(0.0), "1/s");
  f.Number("max_speed_m_s", o.max_speed_m_s, Gt(0.0), "m/s");
  f.Number("max_angular_rad_s", o.max_angular_rad_s, Gt(0.0), "rad/s");
  f.Number("converged_m", o.converged_m, Gt(0.0), "m");
  f.Number("converged_rad", o.converged_rad, Gt(0.0), "rad");
  f.Integer("max_global_failures", o.max_global_failures, Ge(1));
  f.Number("timeout_s", o.timeout_s, Gt(0.0), "s");
  f.Section(
      "ik", [&] { Visit(f, o.ik, /*with_mode=*/false); }, [&] { o.ik.Validate(); });
  f.Section(
      "segmenter", [&] { Visit(f, o.segmenter); }, [&] { o.segmenter.Validate(); });
  f.Section(
      "registration", [&] { Visit(f, o.registration); }, [&] { o.registration.Validate(); });
}

void Visit(Fields& f, servo::DinoBotServoOptions& o) {
  f.Number("image_scale", o.image_scale, OpenClosed(0.0, 1.0));
  f.Integer("grid_stride_px", o.grid_stride_px, Ge(1), "px");
  f.Number("descriptor_size_px", o.descriptor_size_px, Gt(0.0), "px");
  f.Integer("num_correspondences", o.num_correspondences, Ge(3));
  f.Integer("min_correspondences", o.min_correspondences, Ge(3));
  f.Section(
      "lifting", [&] { Visit(f, o.lifting); }, [&] { o.lifting.Validate(); });
  f.Number("step_fraction", o.step_fraction, OpenClosed(0.0, 1.0));
  f.Number("max_speed_m_s", o.max_speed_m_s, Gt(0.0), "m/s");
  f.Number("max_angular_rad_s", o.max_angular_rad_s, Gt(0.0), "rad/s");
  f.Number("converged_m", o.converged_m, Gt(0.0), "m");
  f.Number("converged_rad", o.converged_rad, Gt(0.0), "rad");
  f.Integer("converge_window", o.converge_window, Ge(1), "steps");
  f.Integer("max_lost_steps", o.max_lost_steps, Ge(1), "steps");
  f.Number("timeout_s", o.timeout_s, Gt(0.0), "s");
  f.Section(
      "ik", [&] { Visit(f, o.ik, /*with_mode=*/false); }, [&] { o.ik.Validate(); });
}

void Visit(Fields& f, servo::RoboTapServoOptions& o) {
  VisitFeaturesAndMatcher(f, o.features, o.matcher);
  f.Integer("min_points", o.min_points, Ge(3));
  f.Integer("reacquire_below_points", o.reacquire_below_points, Ge(3));
  f.Number("acquisition_epipolar_px", o.acquisition_epipolar_px, Ge(0.0), "px");
  f.Integer("klt_window_px", o.klt_window_px, Ge(3), "px");
  f.Integer("klt_pyramid_levels", o.klt_pyramid_levels, Ge(0));
  f.Integer("klt_max_iterations", o.klt_max_iterations, Ge(1));
  f.Number("klt_epsilon_px", o.klt_epsilon_px, Gt(0.0), "px");
  f.Number("klt_max_forward_backward_px", o.klt_max_forward_backward_px, Gt(0.0), "px");
  f.Number("gain_per_s", o.gain_per_s, Gt(0.0), "1/s");
  f.Number("max_speed_m_s", o.max_speed_m_s, Gt(0.0), "m/s");
  f.Number("max_angular_rad_s", o.max_angular_rad_s, Gt(0.0), "rad/s");
  f.Section(
      "lifting", [&] { Visit(f, o.lifting); }, [&] { o.lifting.Validate(); });
  f.Number("converged_px", o.converged_px, Gt(0.0), "px");
  f.Integer("converge_window", o.converge_window, Ge(1), "steps");
  f.Number("stall_improvement_px", o.stall_improvement_px, Ge(0.0), "px");
  f.Integer("stall_steps", o.stall_steps, Ge(1), "steps");
  f.Integer("stall_reacquisitions", o.stall_reacquisitions, Ge(0));
  f.Integer("max_lost_steps", o.max_lost_steps, Ge(1), "steps");
  f.Number("timeout_s", o.timeout_s, Gt(0.0), "s");
  f.Section(
      "ik", [&] { Visit(f, o.ik, /*with_mode=*/false); }, [&] { o.ik.Validate(); });
}

void Visit(Fields& f, kinematics::IkOptions& o) {
  f.Removed("timeout_s", "the IK's budget counts work, not time: use max_iterations");
  f.Removed("budget_clock", "the IK's budget counts work, not time: use max_iterations");
  f.Integer("max_iterations", o.max_iterations, Ge(1), "Newton iterations + SLSQP evaluations");
  f.Number("position_tolerance_m", o.position_tolerance_m, Open(0.0, 0.1), "m");
  f.Number("rotation_tolerance_rad", o.rotation_tolerance_rad, Open(0.0, 1.0), "rad");
  f.Integer("max_restarts", o.max_restarts, Ge(0));
  f.Seed("seed", o.seed);
  f.Enum<kinematics::IkMode>(
      "mode", o.mode, {{"6dof", kinematics::IkMode::k6Dof}, {"4dof", kinematics::IkMode::k4Dof}});
  f.Number("rotation_weight_m", o.rotation_weight_m, Open(0.0, 10.0), "m/rad");
  f.Integer("newton_max_iterations", o.newton_max_iterations, Ge(1));
  f.Integer("seed_newton_max_iterations", o.seed_newton_max_iterations, Ge(1));
  f.Integer("sqp_max_evaluations", o.sqp_max_evaluations, Ge(0), "0 = no SQP");
  f.Number("sqp_handoff_error_m", o.sqp_handoff_error_m, Ge(0.0), "m");
  f.Integer("polish_iterations", o.polish_iterations, Ge(0));
}

void Visit(Fields& f, planning::TotgOptions& o) {
  f.Number("max_deviation", o.max_deviation, Ge(0.0), "rad");
  f.Number("time_step", o.time_step, Gt(0.0), "s");
  f.Number("sample_period", o.sample_period, Gt(0.0), "s");
  f.Number("waypoint_tolerance", o.waypoint_tolerance, Ge(0.0), "rad");
  f.Number("min_blend_radius", o.min_blend_radius, Gt(0.0), "rad");
  f.Number("arc_step", o.arc_step, OpenClosed(0.0, 1.0));
  f.Number("acceleration_tolerance", o.acceleration_tolerance, Closed(0.0, 0.1));
  f.Number("bound_change", o.bound_change, Gt(0.0));
}

void Visit(Fields& f, planning::PlannerOptions& o) {
  f.Removed("timeout_s", "the planner's budget counts iterations, not time: use max_iterations");
  f.Integer("max_iterations", o.max_iterations, Closed(1, 1000000), "RRTConnect iterations");
  f.Number("check_resolution_rad", o.check_resolution_rad, OpenClosed(0.0, 0.1), "rad");
  f.Integer("ik_attempts", o.ik_attempts, Closed(1, 100));
  f.Section(
      "ik", [&] { Visit(f, o.ik); }, [&] { o.ik.Validate(); });
  f.Section(
      "totg", [&] { Visit(f, o.totg); }, [&] { o.totg.Validate(); });
  f.Number("velocity_scale", o.velocity_scale, OpenClosed(0.0, 1.0));
  f.Number("acceleration_scale", o.acceleration_scale, OpenClosed(0.0, 1.0));
  f.Seed("seed", o.seed);
}

void Visit(Fields& f, coordination::AdaptOptions& o) {
  f.Number("sample_period_s", o.sample_period_s, OpenClosed(0.0, 1.0), "s");
  f.Section(
      "ik", [&] { Visit(f, o.ik); }, [&] { o.ik.Validate(); });
  f.Number("continuation_tolerance_m", o.continuation_tolerance_m, Open(0.0, 0.01), "m");
  f.Number("continuation_tolerance_rad", o.continuation_tolerance_rad, Open(0.0, 0.1), "rad");
  f.Number("branch_step_ratio", o.branch_step_ratio, Ge(1.0));
  f.Number("max_joint_step_rad", o.max_joint_step_rad, Gt(0.0), "rad");
  f.Number("redundancy_pull", o.redundancy_pull, Closed(0.0, 1.0));
  // Its bound (<= max_joint_step_rad) is checked by AdaptOptions::Validate().
  f.Number("redundancy_pull_max_rad", o.redundancy_pull_max_rad, Ge(0.0), "rad");
  f.Integer("max_step_subdivision", o.max_step_subdivision, Closed(1, 64));
  f.Integer("first_waypoint_branches", o.first_waypoint_branches, Closed(0, 1000));
  f.Number("max_unreachable_approach_s", o.max_unreachable_approach_s, Ge(0.0), "s");
  f.Flag("plan_refused_first_line", o.plan_refused_first_line);
  f.Number("linear_step_m", o.linear_step_m, Gt(0.0), "m");
  f.Number("linear_step_rad", o.linear_step_rad, Gt(0.0), "rad");
  f.Number("act_velocity_scale", o.act_velocity_scale, OpenClosed(0.0, 1.0));
  f.Number("at_pose_tolerance_m", o.at_pose_tolerance_m, Ge(0.0), "m");
  f.Number("at_pose_tolerance_rad", o.at_pose_tolerance_rad, Ge(0.0), "rad");
  f.Number("arm_clearance_m", o.arm_clearance_m, Closed(0.0, 0.2), "m, 0: no avoidance");
  f.Flag("check_arm_collisions", o.check_arm_collisions);
  f.Section(
      "planner", [&] { Visit(f, o.planner); }, [&] { o.planner.Validate(); });
}

void Visit(Fields& f, TrialOptions& o) {
  f.Section("trial", [&] {
    f.Enum<Method>("method", o.method,
                   {{"odil", Method::kOdil},
                    {"fgr_icp", Method::kFgrIcp},
                    {"dinobot", Method::kDinoBot},
                    {"robotap", Method::kRoboTap}});
    f.Enum<tasks::Condition>("condition", o.condition,
                             {{"4dof", tasks::Condition::k4Dof},
                              {"4dof+", tasks::Condition::k4DofPlus},
                              {"6dof+", tasks::Condition::k6DofPlus}});
    f.Seed("seed", o.seed);
    f.Number("baseline_start_height_m", o.baseline_start_height_m, Ge(0.0), "m");
    f.Number("baseline_start_xy_m", o.baseline_start_xy_m, Closed(0.0, 0.2), "m, ± uniform");
    f.Number("baseline_start_tilt_rad", o.baseline_start_tilt_rad, Closed(0.0, M_PI / 4), "rad");
    f.Number("baseline_start_yaw_rad", o.baseline_start_yaw_rad, Closed(0.0, M_PI / 2),
             "rad, ± uniform");
  });
  f.Section(
      "world", [&] { Visit(f, o.world); }, [&] { o.world.Validate(); });
  f.Section(
      "servo",
      [&] {
        // The servo steps at the robot's rate (one key, world.control_period_s); set
        // before the servo's Validate, whose gain bounds depend on it.
        o.servo.control_period_s = o.world.control_period_s;
        Visit(f, o.servo);
      },
      [&] { o.servo.Validate(); });
  f.Section("baselines", [&] {
    // Each steps at the robot's rate too; set before its Validate (gain bounds).
    o.fgr_icp.control_period_s = o.dinobot.control_period_s = o.robotap.control_period_s =
        o.world.control_period_s;
    f.Section(
        "fgr_icp", [&] { Visit(f, o.fgr_icp); }, [&] { o.fgr_icp.Validate(); });
    f.Section(
        "dinobot", [&] { Visit(f, o.dinobot); }, [&] { o.dinobot.Validate(); });
    f.Section(
        "robotap", [&] { Visit(f, o.robotap); }, [&] { o.robotap.Validate(); });
  });
  f.Section(
      "adapt", [&] { Visit(f, o.adapt); }, [&] { o.adapt.Validate(); });
}

TrialOptions Load(const config::YamlNode& root) {
  if (root.raw().IsDefined() && !root.raw().IsNull() && !root.IsMap()) {
    root.Fail("expected a map with the sections " + Join(TrialConfigSections()));
  }
  // Sections first: a misspelt section name explains any error inside it.
  root.CheckKeys(TrialConfigSections());
  TrialOptions options = DefaultTrialConfig();
  Fields fields(Fields::Mode::kLoad, root);
  Visit(fields, options);
  return options;
}

}  // namespace

TrialOptions DefaultTrialConfig() {
  TrialOptions options;
  options.seed = 1;
  return options;
}

TrialOptions LoadTrialConfig(const std::string& yaml_path) {
  return Load(config::YamlNode::LoadFile(yaml_path));
}

TrialOptions ParseTrialConfig(const std::string& yaml_text, const std::string& source) {
  return Load(config::YamlNode::Parse(yaml_text, source));
}

std::string DumpTrialConfig(const TrialOptions& options) {
  TrialOptions copy = options;
  Fields fields(Fields::Mode::kDump);
  Visit(fields, copy);
  return "# odil configuration (docs/config.md). Units and valid ranges are in the comments;\n"
         "# absent keys take their defaults (`odil config show` prints them all).\n" +
         fields.yaml();
}

std::vector<ConfigFieldInfo> ListTrialConfigFields() {
  TrialOptions options = DefaultTrialConfig();
  Fields fields(Fields::Mode::kList);
  Visit(fields, options);
  return fields.fields();
}

std::vector<std::string> TrialConfigSections() {
  return {"trial", "world", "servo", "baselines", "adapt"};
}

}  // namespace odil::trial
