// The trial configuration file (docs/config.md): defaults without a file, exact round trips,
// and every unknown key, wrong type and out-of-range value refused with the dotted key named.

#include "odil/trial/trial_config.h"

#include <gtest/gtest.h>
#include <yaml-cpp/yaml.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "odil/config/yaml_node.h"

namespace odil::trial {
namespace {

constexpr const char* kSource = "test.yaml";

/// Every scalar of a YAML tree by dotted key; a list becomes "[a, b, ...]".
void Flatten(const YAML::Node& node, const std::string& prefix,
             std::map<std::string, std::string>* out) {
  if (node.IsMap()) {
    for (const auto& kv : node) {
      const std::string key = kv.first.as<std::string>();
      Flatten(kv.second, prefix.empty() ? key : prefix + "." + key, out);
    }
  } else if (node.IsSequence()) {
    std::string list = "[";
    for (std::size_t i = 0; i < node.size(); ++i) list += (i ? ", " : "") + node[i].Scalar();
    (*out)[prefix] = list + "]";
  } else {
    (*out)[prefix] = node.Scalar();
  }
}
std::map<std::string, std::string> FlatDump(const TrialOptions& options) {
  std::map<std::string, std::string> flat;
  Flatten(YAML::Load(DumpTrialConfig(options)), "", &flat);
  return flat;
}

/// YAML text that sets one dotted key to `value` (nested maps).
std::string SetKey(const std::string& dotted, const std::string& value) {
  std::string text, indent;
  std::stringstream parts(dotted);
  std::vector<std::string> keys;
  for (std::string k; std::getline(parts, k, '.');) keys.push_back(k);
  for (std::size_t i = 0; i < keys.size(); ++i) {
    text += indent + keys[i] + ":" + (i + 1 == keys.size() ? " " + value : "") + "\n";
    indent += "  ";
  }
  return text;
}

/// The ConfigError message of parsing `text`, or "" if it loads.
std::string ErrorOf(const std::string& text) {
  try {
    (void)ParseTrialConfig(text, kSource);
  } catch (const config::ConfigError& e) {
    return e.what();
  }
  return "";
}

std::string Format(double v) {
  char buffer[64];
  std::snprintf(buffer, sizeof(buffer), "%.17g", v);
  return buffer;
}

TEST(TrialConfig, NoFileGivesTheStructDefaults) {
  // Parsing nothing (and an empty map) gives exactly DefaultTrialConfig(), field for field.
  const std::string reference = DumpTrialConfig(DefaultTrialConfig());
  EXPECT_EQ(DumpTrialConfig(ParseTrialConfig("", kSource)), reference);
  EXPECT_EQ(DumpTrialConfig(ParseTrialConfig("{}", kSource)), reference);
  EXPECT_EQ(DumpTrialConfig(ParseTrialConfig("servo: {}\nworld:\n", kSource)), reference);

  // The dump holds the structs' own defaults, read back by yaml-cpp (not by our loader), for a
  // sample that covers each kind of default: plain in-class values, values set by a lambda in
  // the enclosing struct, a function's defaults (adapt.ik), vectors, enums and strings.
  const TrialOptions d;
  const YAML::Node y = YAML::Load(reference);
  EXPECT_EQ(y["trial"]["seed"].as<std::uint64_t>(), 1u);  // The one documented exception.
  EXPECT_EQ(y["trial"]["method"].as<std::string>(), "odil");
  EXPECT_EQ(y["trial"]["condition"].as<std::string>(), "4dof");
  EXPECT_EQ(y["world"]["control_period_s"].as<double>(), d.world.control_period_s);
  EXPECT_EQ(y["world"]["wrist_calibration_error"]["rotation_rad"].as<double>(),
            d.world.wrist_calibration_error.rotation_rad);
  EXPECT_EQ(y["world"]["render"]["msaa_samples"].as<int>(), d.world.render.msaa_samples);
  EXPECT_EQ(y["servo"]["law"]["converged_translation"].as<double>(),
            d.servo.law.converged_translation);
  EXPECT_EQ(y["servo"]["homography"]["rho_from_depth"].as<bool>(),
            d.servo.homography.rho_from_depth);
  EXPECT_EQ(y["servo"]["wrist"]["ransac"]["min_inliers"].as<int>(),
            d.servo.wrist.ransac.min_inliers);
  EXPECT_EQ(y["servo"]["wrist"]["features"]["type"].as<std::string>(), d.servo.wrist.features.type);
  EXPECT_EQ(y["servo"]["wrist"]["matcher"]["type"].as<std::string>(), d.servo.wrist.matcher.type);
  EXPECT_EQ(y["servo"]["ukf"]["noise_adaptation"].as<std::string>(), "none");
  for (int i = 0; i < 6; ++i) {
    EXPECT_EQ(y["servo"]["prior_std"][i].as<double>(), d.servo.prior_std[i]) << i;
  }
  EXPECT_EQ(y["adapt"]["ik"]["max_iterations"].as<int>(), d.adapt.ik.max_iterations);
  EXPECT_FALSE(y["adapt"]["ik"]["timeout_s"].IsDefined());  // Removed: budgets count work.
  EXPECT_EQ(y["adapt"]["planner"]["max_iterations"].as<int>(), d.adapt.planner.max_iterations);
  EXPECT_EQ(y["adapt"]["ik"]["position_tolerance_m"].as<double>(), d.adapt.ik.position_tolerance_m);
  EXPECT_EQ(y["adapt"]["planner"]["totg"]["max_deviation"].as<double>(),
            d.adapt.planner.totg.max_deviation);
}

TEST(TrialConfig, FieldListMatchesTheDump) {
  // Every dumped key is a listed field and vice versa (one field list serves both).
  std::set<std::string> listed;
  for (const ConfigFieldInfo& f : ListTrialConfigFields()) {
    EXPECT_TRUE(listed.insert(f.key).second) << "listed twice: " << f.key;
  }
  std::set<std::string> dumped;
  for (const auto& [key, value] : FlatDump(DefaultTrialConfig())) dumped.insert(key);
  EXPECT_EQ(listed, dumped);
  EXPECT_GT(listed.size(), 200u);  // The whole option tree, not a sample.
}

TEST(TrialConfig, RoundTripIsExact) {
  TrialOptions o = DefaultTrialConfig();
  o.method = Method::kRoboTap;
  o.condition = tasks::Condition::k6DofPlus;
  o.seed = std::numeric_limits<std::uint64_t>::max();
  o.world.control_period_s = 0.05;
  o.world.sensor_noise = false;
  o.world.global_calibration_error.translation_m = 0.1 + 0.2;  // Not exactly 0.3.
  o.world.render.shadows = true;
  o.servo.gain_translation_per_s = 1.0 / 3.0;
  o.servo.prior_std << 0.01, 0.02, 0.03, 1e-3, 2e-3, M_PI / 100;
  o.servo.ukf.noise_adaptation = estimation::NoiseAdaptation::kSageHusa;
  o.servo.wrist.features.type = "orb";
  o.servo.wrist.features.weights_dir = "/models with \"quotes\" and \\ backslash";
  o.servo.wrist.matcher.brute_force_max_pairs = 123456789012345;
  o.servo.homography.live_search_margin_px = -1;
  o.servo.registration.icp_relative_tolerance = 1.2345678901234567e-7;
  o.adapt.ik.mode = kinematics::IkMode::k4Dof;
  o.adapt.ik.max_iterations = 1234;
  o.adapt.planner.max_iterations = 567;
  o.adapt.planner.seed = 42;

  const std::string dumped = DumpTrialConfig(o);
  const TrialOptions loaded = ParseTrialConfig(dumped, kSource);
  EXPECT_EQ(DumpTrialConfig(loaded), dumped);
  // The values themselves, bit for bit (not only their dump).
  EXPECT_EQ(loaded.method, o.method);
  EXPECT_EQ(loaded.condition, o.condition);
  EXPECT_EQ(loaded.seed, o.seed);
  EXPECT_EQ(loaded.world.control_period_s, 0.05);
  EXPECT_EQ(loaded.servo.control_period_s, 0.05);  // The servo runs at the robot's rate.
  EXPECT_FALSE(loaded.world.sensor_noise);
  EXPECT_EQ(loaded.world.global_calibration_error.translation_m, 0.1 + 0.2);
  EXPECT_TRUE(loaded.world.render.shadows);
  EXPECT_EQ(loaded.servo.gain_translation_per_s, 1.0 / 3.0);
  EXPECT_EQ(loaded.servo.prior_std, o.servo.prior_std);
  EXPECT_EQ(loaded.servo.ukf.noise_adaptation, estimation::NoiseAdaptation::kSageHusa);
  EXPECT_EQ(loaded.servo.wrist.features.type, "orb");
  EXPECT_EQ(loaded.servo.wrist.features.weights_dir, o.servo.wrist.features.weights_dir);
  EXPECT_EQ(loaded.servo.wrist.matcher.brute_force_max_pairs, 123456789012345);
  EXPECT_EQ(loaded.servo.homography.live_search_margin_px, -1);
  EXPECT_EQ(loaded.servo.registration.icp_relative_tolerance, 1.2345678901234567e-7);
  EXPECT_EQ(loaded.adapt.ik.mode, kinematics::IkMode::k4Dof);
  EXPECT_EQ(loaded.adapt.ik.max_iterations, 1234);
  EXPECT_EQ(loaded.adapt.planner.max_iterations, 567);
  EXPECT_EQ(loaded.adapt.planner.seed, 42u);
}

/// An in-range value other than `field`'s default (as YAML text), or "" if none is found.
std::string OtherValue(const ConfigFieldInfo& field, const std::string& current) {
  if (field.type == "bool") return current == "true" ? "false" : "true";
  if (field.type == "string") return "\"/some/other dir\"";
  if (field.type == "integer") {
    const long long v = std::stoll(current);
    return std::to_string(v == std::numeric_limits<long long>::max() ? v - 1 : v + 1);
  }
  if (field.type == "number") {
    const double v = std::stod(current);
    return Format(v == 0.0 ? 0.01 : v * 1.01);
  }
  if (field.type == "list of 6 numbers") {
    const YAML::Node list = YAML::Load(current);
    std::string out = "[";
    for (std::size_t i = 0; i < list.size(); ++i) {
      const double v = list[i].as<double>();
      out += (i ? ", " : "") + Format(v == 0.0 ? 0.01 : v * 1.01);
    }
    return out + "]";
  }
  return "";
}

TEST(TrialConfig, EveryKeySetsExactlyItsOwnField) {
  // For each key: set it to another valid value; the dump then differs from the defaults' in
  // that key only, with that value. A key bound to the wrong field, two keys bound to one field,
  // or a value the loader drops or overrides would fail here.
  const std::map<std::string, std::string> defaults = FlatDump(DefaultTrialConfig());
  int checked = 0;
  for (const ConfigFieldInfo& field : ListTrialConfigFields()) {
    const std::string current = defaults.at(field.key);
    std::vector<std::string> candidates;
    if (field.type == "choice") {
      const std::string list = field.range.substr(std::string("one of: ").size());
      std::stringstream parts(list);
      for (std::string c; std::getline(parts, c, ',');) {
        c.erase(0, c.find_first_not_of(' '));
        if (c != current) candidates.push_back(c);
      }
    } else {
      candidates.push_back(OtherValue(field, current));
      if (field.type == "number") candidates.push_back(Format(std::stod(current) * 0.99));
      if (field.type == "integer") {
        // -1 and +2 too: some integers must be odd (segmenter.close_kernel_px).
        candidates.push_back(std::to_string(std::stoll(current) - 1));
        candidates.push_back(std::to_string(std::stoll(current) + 2));
      }
    }
    bool loaded_one = false;
    for (const std::string& value : candidates) {
      TrialOptions options;
      try {
        options = ParseTrialConfig(SetKey(field.key, value), kSource);
      } catch (const config::ConfigError&) {
        continue;  // E.g. 1.01 x a bound, or a matcher the default features refuse.
      }
      loaded_one = true;
      const std::map<std::string, std::string> now = FlatDump(options);
      for (const auto& [key, text] : now) {
        if (key == field.key) {
          EXPECT_NE(text, current) << field.key << " = " << value << " was not applied";
          const YAML::Node want = YAML::Load(value), got = YAML::Load(text);
          if (field.type == "number") {
            EXPECT_EQ(got.as<double>(), want.as<double>()) << key;
          }
        } else {
          EXPECT_EQ(text, defaults.at(key)) << "setting " << field.key << " changed " << key;
        }
      }
      ++checked;
      break;
    }
    // Only the feature/matcher type choices may have no alternative that loads on its own (a
    // learned type needs weights_dir, and the other matchers need XFeat features).
    const bool pairing_choice =
        field.key.size() > 5 && field.key.substr(field.key.size() - 5) == ".type";
    EXPECT_TRUE(loaded_one || pairing_choice) << field.key << ": no other value loads";
  }
  EXPECT_GT(checked, 200);
}

/// The sections of the file (dotted), root excluded.
std::set<std::string> Sections() {
  std::set<std::string> sections;
  for (const ConfigFieldInfo& f : ListTrialConfigFields()) {
    for (std::size_t dot = f.key.find('.'); dot != std::string::npos;
         dot = f.key.find('.', dot + 1)) {
      sections.insert(f.key.substr(0, dot));
    }
  }
  return sections;
}

TEST(TrialConfig, UnknownKeysAreRefusedWithTheirKey) {
  std::string err = ErrorOf("servos:\n  timeout_s: 3\n");
  EXPECT_NE(err.find(kSource), std::string::npos) << err;
  EXPECT_NE(err.find("unknown key 'servos'"), std::string::npos) << err;
  // The brief's example: the paper's λ is gain_per_s here; a guessed name is refused, named.
  err = ErrorOf("servo:\n  law:\n    lambda: 1\n");
  EXPECT_NE(err.find("servo.law.lambda"), std::string::npos) << err;
  EXPECT_NE(err.find("line 3"), std::string::npos) << err;
  const std::set<std::string> sections = Sections();
  EXPECT_GT(sections.size(), 20u);
  for (const std::string& section : sections) {
    const std::string key = section + ".no_such_option";
    err = ErrorOf(SetKey(key, "1"));
    EXPECT_NE(err.find(key), std::string::npos) << key << ": " << err;
    EXPECT_NE(err.find("unknown key"), std::string::npos) << key << ": " << err;
  }
}

TEST(TrialConfig, RemovedTimeBudgetsAreRefusedNamingTheReplacement) {
  // A config written before the budgets counted work (ik.timeout_s, planner.timeout_s) must not
  // load as if its time budget meant nothing: the error names the key and the new one.
  for (const char* key :
       {"adapt.ik.timeout_s", "adapt.ik.budget_clock", "adapt.planner.timeout_s"}) {
    const std::string err = ErrorOf(SetKey(key, "0.005"));
    EXPECT_NE(err.find(key), std::string::npos) << key << ": " << err;
    EXPECT_NE(err.find("was removed"), std::string::npos) << key << ": " << err;
    EXPECT_NE(err.find("max_iterations"), std::string::npos) << key << ": " << err;
  }
}

TEST(TrialConfig, OutOfRangeValuesAreRefusedWithTheirKey) {
  std::string err = ErrorOf("servo:\n  law:\n    gain_per_s: -1\n");
  EXPECT_EQ(err, std::string(kSource) +
                     ": servo.law.gain_per_s (line 3): -1 is out of range: expected > 0 (1/s)");
  int checked = 0;
  for (const ConfigFieldInfo& field : ListTrialConfigFields()) {
    if (!field.has_out_of_range_example) continue;
    std::string value = Format(field.out_of_range_example);
    if (field.type == "integer") value = std::to_string(std::llround(field.out_of_range_example));
    if (field.type == "list of 6 numbers") value = "[1, 1, 1, 1, 1, " + value + "]";
    err = ErrorOf(SetKey(field.key, value));
    EXPECT_NE(err.find(field.key), std::string::npos) << field.key << " = " << value << ": " << err;
    EXPECT_TRUE(err.find("out of range") != std::string::npos ||
                err.find(">= 0") != std::string::npos)  // Seeds: "expected an integer >= 0".
        << field.key << " = " << value << ": " << err;
    ++checked;
  }
  EXPECT_GT(checked, 150);
}

TEST(TrialConfig, WrongTypesAreRefusedWithTheirKey) {
  int checked = 0;
  for (const ConfigFieldInfo& field : ListTrialConfigFields()) {
    std::vector<std::string> wrong = {"[1, 2]", "{a: 1}"};
    if (field.type != "string" && field.type != "list of 6 numbers") wrong.push_back("abc");
    if (field.type == "integer") wrong.push_back("1.5");
    if (field.type == "list of 6 numbers") wrong.push_back("[1, 2, 3]");
    for (const std::string& value : wrong) {
      const std::string err = ErrorOf(SetKey(field.key, value));
      EXPECT_NE(err.find(field.key), std::string::npos)
          << field.key << " = " << value << ": " << err;
      ++checked;
    }
  }
  EXPECT_GT(checked, 400);
  // A key with no value is not silently the default.
  EXPECT_NE(ErrorOf("servo:\n  timeout_s:\n").find("servo.timeout_s"), std::string::npos);
  // A section that is not a map, and a file that is not a map.
  EXPECT_NE(ErrorOf("servo: 3\n").find("servo"), std::string::npos);
  EXPECT_NE(ErrorOf("- 1\n- 2\n").find("expected a map"), std::string::npos);
}

TEST(TrialConfig, CrossFieldRulesNameTheSection) {
  // Rules between fields stay in the structs' Validate(); the message gets the file and the
  // section's key in front of Validate's own field name.
  std::string err = ErrorOf("servo:\n  gain_translation_per_s: 20\n");  // 20 x 0.1 s > 1.
  EXPECT_NE(err.find(std::string(kSource) + ": servo"), std::string::npos) << err;
  EXPECT_NE(err.find("gain_translation_per_s"), std::string::npos) << err;
  err = ErrorOf("world:\n  mjcf:\n    timestep_s: 0.5\n");  // Longer than the control period.
  EXPECT_NE(err.find(std::string(kSource) + ": world"), std::string::npos) << err;
  err = ErrorOf("servo:\n  registration:\n    voxel_m: 0.02\n");  // Above coarse_voxel_m.
  EXPECT_NE(err.find("servo.registration"), std::string::npos) << err;
  EXPECT_NE(err.find("coarse_voxel_m"), std::string::npos) << err;
  err = ErrorOf("servo:\n  wrist:\n    matcher:\n      type: lighterglue\n");  // No weights.
  EXPECT_NE(err.find("servo.wrist.matcher"), std::string::npos) << err;
  EXPECT_NE(err.find("weights_dir"), std::string::npos) << err;
}

// --- Camera models (world.cameras, docs/camera.md) --------------------------------------------

TEST(TrialConfig, CameraModelsAreKeysWithThePresetDefaults) {
  const std::map<std::string, std::string> flat = FlatDump(DefaultTrialConfig());
  const std::vector<std::string> fields = {
      "width", "height", "fovy_deg", "depth_noise.enabled", "depth_noise.baseline_m",
      "depth_noise.subpixel_sigma_px", "depth_noise.correlated_fraction",
      "depth_noise.correlation_length_px", "depth_noise.min_range_m", "depth_noise.max_range_m",
      "depth_noise.quantization_m", "depth_noise.occlusion_shadow",
      "depth_noise.left_invalid_band", "depth_noise.edge_jump_px", "depth_noise.edge_width_px",
      "depth_noise.edge_dropout_prob", "depth_noise.hole_density_per_mpx",
      "depth_noise.hole_max_radius_px", "rgb_noise.enabled", "rgb_noise.read_sigma",
      "rgb_noise.shot_gain"};
  for (const char* model : {"d415", "d405"}) {
    for (const std::string& field : fields) {
      const std::string key = std::string("world.cameras.") + model + "." + field;
      EXPECT_EQ(flat.count(key), 1u) << key << " is not in the dump";
    }
  }
  EXPECT_EQ(flat.at("world.cameras.d415.width"), "1280");
  EXPECT_EQ(flat.at("world.cameras.d415.height"), "720");
  EXPECT_EQ(flat.at("world.cameras.d405.width"), "848");
  EXPECT_EQ(flat.at("world.cameras.d405.height"), "480");
  EXPECT_EQ(flat.at("world.cameras.d405.fovy_deg"), "58");
  EXPECT_EQ(flat.at("world.cameras.d405.depth_noise.baseline_m"), "0.018");
  EXPECT_EQ(flat.at("world.cameras.d415.depth_noise.baseline_m"), "0.055");
  // The dump's comments carry the unit and the range.
  const std::string dump = DumpTrialConfig(DefaultTrialConfig());
  EXPECT_NE(dump.find("      width: 848  # px, [16, 8192]\n"), std::string::npos) << dump;
  EXPECT_NE(dump.find("fovy_deg: 58  # deg, vertical field of view, (1, 179)"), std::string::npos);
}

// The brief's example: a smaller wrist camera from the file reaches the rendered frames.
TEST(TrialConfig, CameraModelFromTheFileReachesTheFrames) {
  const TrialOptions o = ParseTrialConfig(
      "world:\n  sensor_noise: false\n  cameras:\n    d405:\n      width: 424\n"
      "      height: 240\n      fovy_deg: 60\n",
      kSource);
  EXPECT_EQ(o.world.cameras.d405.width, 424);
  EXPECT_EQ(o.world.cameras.d405.height, 240);
  EXPECT_EQ(o.world.cameras.d405.fovy_deg, 60.0);
  EXPECT_EQ(o.world.cameras.d415.width, 1280);  // The other model keeps its preset.
  sim::World world(robot::DefaultRobotDescription(), sim::LoadScene("default"), o.world);
  const camera::RgbdFrame frame = world.CaptureCamera(1, false).frame;
  EXPECT_EQ(frame.rgb.cols, 424);
  EXPECT_EQ(frame.rgb.rows, 240);
  EXPECT_EQ(frame.depth_m.cols, 424);
  EXPECT_EQ(frame.depth_m.rows, 240);
  const camera::Intrinsics K = camera::Intrinsics::FromFovY(424, 240, 60.0 * M_PI / 180.0);
  EXPECT_EQ(frame.intrinsics.width, 424);
  EXPECT_EQ(frame.intrinsics.height, 240);
  // Rendered with K; the frame reports K with the camera's factory error (reality.cameras).
  const camera::Intrinsics rendered = world.true_camera_intrinsics(1);
  EXPECT_DOUBLE_EQ(rendered.fy, K.fy);
  EXPECT_DOUBLE_EQ(rendered.fx, K.fx);
  EXPECT_DOUBLE_EQ(rendered.cx, 211.5);
  EXPECT_DOUBLE_EQ(rendered.cy, 119.5);
  EXPECT_EQ(frame.intrinsics.fx, world.camera_intrinsics(1).fx);
  EXPECT_EQ(frame.intrinsics.cx, world.camera_intrinsics(1).cx);
  EXPECT_EQ(world.camera_intrinsics(0).width, 1280);
}

TEST(TrialConfig, BadCameraValuesNameTheKey) {
  std::string err = ErrorOf("world:\n  cameras:\n    d405:\n      width: -1\n");
  EXPECT_EQ(err, std::string(kSource) +
                     ": world.cameras.d405.width (line 4): -1 is out of range: "
                     "expected [16, 8192] (px)");
  err = ErrorOf("world:\n  cameras:\n    d415:\n      fovy_deg: 180\n");
  EXPECT_NE(err.find("world.cameras.d415.fovy_deg"), std::string::npos) << err;
  err = ErrorOf("world:\n  cameras:\n    d405:\n      rgb_noise:\n        read_sigma: -2\n");
  EXPECT_NE(err.find("world.cameras.d405.rgb_noise.read_sigma"), std::string::npos) << err;
  err = ErrorOf("world:\n  cameras:\n    d405:\n      resolution: [424, 240]\n");
  EXPECT_NE(err.find("world.cameras.d405.resolution"), std::string::npos) << err;
  EXPECT_NE(err.find("unknown key"), std::string::npos) << err;
  err = ErrorOf("world:\n  cameras:\n    d435:\n      width: 640\n");  // No such model.
  EXPECT_NE(err.find("world.cameras.d435"), std::string::npos) << err;
  EXPECT_NE(err.find("allowed: d415, d405"), std::string::npos) << err;
  // A rule between fields: the noise model's Validate(), under the section's key.
  err = ErrorOf("world:\n  cameras:\n    d405:\n      depth_noise:\n        max_range_m: 0.05\n");
  EXPECT_NE(err.find("world.cameras.d405.depth_noise"), std::string::npos) << err;
  EXPECT_NE(err.find("max_range_m"), std::string::npos) << err;
}

TEST(TrialConfig, FileErrorsNameTheFile) {
  const std::filesystem::path dir = std::filesystem::temp_directory_path() / "odil_trial_config";
  std::filesystem::create_directories(dir);
  const std::string missing = (dir / "missing.yaml").string();
  try {
    (void)LoadTrialConfig(missing);
    ADD_FAILURE() << "a missing file loaded";
  } catch (const config::ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find(missing), std::string::npos) << e.what();
  }
  const std::string bad = (dir / "bad.yaml").string();
  std::ofstream(bad) << "servo:\n  law: [1, 2\n";
  try {
    (void)LoadTrialConfig(bad);
    ADD_FAILURE() << "invalid YAML loaded";
  } catch (const config::ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find(bad + ": invalid YAML"), std::string::npos) << e.what();
  }
  // A dumped file loads back from disk.
  const std::string good = (dir / "good.yaml").string();
  std::ofstream(good) << DumpTrialConfig(DefaultTrialConfig());
  EXPECT_EQ(DumpTrialConfig(LoadTrialConfig(good)), DumpTrialConfig(DefaultTrialConfig()));
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace odil::trial
