// odil playback: run a recorded trial's controller again, offline, on the frames and joint
// states it had live (`odil run --record`), and check that it commands the same targets
// (docs/playback.md). No simulator is involved: the recording is the robot and the cameras.

#include <nlohmann/json.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <stdexcept>

#include "commands.h"
#include "odil/config/output_dir.h"
#include "odil/config/yaml_node.h"
#include "odil/demo/demonstration.h"
#include "odil/perception/random_seed.h"
#include "odil/playback/playback.h"
#include "odil/robot/description.h"
#include "odil/servo/servo_runner.h"
#include "odil/trial/trial.h"
#include "odil/trial/trial_config.h"
#include "run_output.h"

namespace odil::app {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

struct PlaybackArgs {
  std::string recording;
  std::string demo;
  std::string out;
  double tolerance_rad = 1e-9;
  bool force = false;
  bool quiet = false;
};

/// The recording's eye-to-hand (global) or eye-in-hand (wrist) camera's name.
std::string CameraByMount(const playback::Recording& recording, robot::CameraMount mount,
                          const std::string& dir) {
  for (const playback::CameraInfo& c : recording.cameras) {
    if (c.mount == mount) return c.name;
  }
  throw config::ConfigError(
      dir + "/recording.json: cameras: no " +
      (mount == robot::CameraMount::kEyeToHand ? "eye-to-hand (global)" : "eye-in-hand (wrist)") +
      " camera");
}

std::string SourceString(const playback::Recording& recording, const char* key,
                         const std::string& dir) {
  const auto it = recording.source.find(key);
  if (it == recording.source.end() || !it->is_string() || it->get<std::string>().empty()) {
    throw config::ConfigError(dir + "/recording.json: source." + key + ": missing" +
                              (std::string(key) == "demo" ? " (give the demo with --demo)" : ""));
  }
  return it->get<std::string>();
}

/// source.<key> if it is a string, else `fallback`, for what is only printed. json::value() would
/// throw a type_error for a key of another type (`"task": 5` in a hand-edited recording).
std::string SourceStringOr(const playback::Recording& recording, const char* key,
                           const std::string& fallback) {
  const auto it = recording.source.find(key);
  return it != recording.source.end() && it->is_string() ? it->get<std::string>() : fallback;
}

/// How the recorded servo ended (the recording's `outcome`, written by trial::RunTrial).
struct LiveOutcome {
  bool converged = false;
  std::optional<geometry::Pose> X_RBt;
};

/// Reads and checks `outcome` before anything runs: a hand-edited or foreign recording gets an
/// error naming the field, not a JSON library exception after the playback.
LiveOutcome ReadLiveOutcome(const playback::Recording& recording, const std::string& dir) {
  const std::string where = dir + "/recording.json: outcome";
  const json& o = recording.outcome;
  LiveOutcome live;
  if (!o.is_object()) throw config::ConfigError(where + ": expected an object");
  if (o.contains("converged")) {
    if (!o["converged"].is_boolean()) {
      throw config::ConfigError(where + ".converged: expected true or false");
    }
    live.converged = o["converged"].get<bool>();
  }
  if (!o.contains("X_RBt")) return live;
  const json& x = o["X_RBt"];
  auto numbers = [&](const char* key, std::size_t n) {
    const bool ok = x.is_object() && x.contains(key) && x[key].is_array() && x[key].size() == n &&
                    std::all_of(x[key].begin(), x[key].end(), [](const json& v) {
                      return v.is_number() && std::isfinite(v.get<double>());
                    });
    if (!ok) {
      throw config::ConfigError(where + ".X_RBt." + key + ": expected " + std::to_string(n) +
                                " finite numbers");
    }
    return x[key];
  };
  const json& t = numbers("xyz", 3);
  const json& q = numbers("quat_xyzw", 4);
  const Eigen::Quaterniond rotation(q[3].get<double>(), q[0].get<double>(), q[1].get<double>(),
                                    q[2].get<double>());
  if (std::abs(rotation.norm() - 1.0) > 1e-9) {
    throw config::ConfigError(where + ".X_RBt.quat_xyzw: not a unit quaternion");
  }
  live.X_RBt = geometry::Pose(
      rotation, Eigen::Vector3d(t[0].get<double>(), t[1].get<double>(), t[2].get<double>()));
  return live;
}

/// Position (m) and angle (rad) between the live and the replayed final bottleneck estimate.
std::pair<double, double> EstimateDifference(const LiveOutcome& live,
                                             const std::optional<geometry::Pose>& now) {
  if (!now || !live.X_RBt) return {NAN, NAN};
  return {geometry::TranslationDistance(*live.X_RBt, *now),
          geometry::RotationDistance(*live.X_RBt, *now)};
}

void RunPlayback(const PlaybackArgs& args) {
  const auto start = std::chrono::steady_clock::now();
  const fs::path dir(args.recording);
  if (!(std::isfinite(args.tolerance_rad) && args.tolerance_rad >= 0.0)) {
    throw std::invalid_argument("--tolerance-rad must be a finite number >= 0");
  }
  std::unique_ptr<config::OutputDir> out;
  if (!args.out.empty()) {
    out = std::make_unique<config::OutputDir>(
        args.out, args.force, std::vector<std::filesystem::path>{args.recording, args.demo});
  }
  const playback::Recording recording = playback::LoadRecording(dir);
  const LiveOutcome live = ReadLiveOutcome(recording, dir.string());
  const std::string demo_path =
      args.demo.empty() ? SourceString(recording, "demo", dir.string()) : args.demo;
  const demo::Demonstration demo = demo::LoadDemonstration(demo_path);
  const fs::path config_path = dir / SourceString(recording, "config", dir.string());
  const trial::TrialOptions options = trial::LoadTrialConfig(config_path.string());
  const kinematics::ArmModel model =
      kinematics::ArmModel::FromDescription(robot::DefaultRobotDescription(), demo.servo_arm);
  std::unique_ptr<servo::VisualServo> servo =
      trial::MakeServo(trial::ViewsFromDemo(demo), model, options);

  playback::PlaybackRobot robot(recording);
  playback::PlaybackCamera global(
      dir, recording, CameraByMount(recording, robot::CameraMount::kEyeToHand, dir.string()),
      robot);
  playback::PlaybackCamera wrist(
      dir, recording, CameraByMount(recording, robot::CameraMount::kEyeInHand, dir.string()),
      robot);
  if (wrist.arm() != demo.servo_arm) {
    throw config::ConfigError(dir.string() + ": the recording's wrist camera is on the " +
                              robot::ToString(wrist.arm()) + " arm, the demo servoes the " +
                              robot::ToString(demo.servo_arm));
  }
  if (!args.quiet) {
    std::fprintf(stderr, "playback: %zu periods of %s (%s, %s, %s, seed %s) through %s\n",
                 recording.periods.size(), dir.string().c_str(),
                 SourceStringOr(recording, "task", "?").c_str(), trial::ToString(options.method),
                 tasks::ToString(options.condition), std::to_string(options.seed).c_str(),
                 servo->name().c_str());
  }
  servo::ServoRunOptions run_options;
  run_options.stop = robot.ended_flag();
  perception::UseOneLibraryThread();  // as trial::RunTrial does
  const servo::ServoRunResult result = servo::RunServo(*servo, robot, global, wrist, run_options);
  const playback::PlaybackComparison c =
      playback::ComparePlayback(recording, robot, args.tolerance_rad);
  const auto [dt_m, dr_rad] = EstimateDifference(live, result.X_RBt);
  const double wall_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();

  json report = {{"format", "odil.playback"},
                 {"version", 1},
                 {"recording", fs::absolute(dir).string()},
                 {"demo", demo_path},
                 {"tolerance_rad", args.tolerance_rad},
                 {"reproduced", c.reproduced()},
                 {"periods_recorded", c.periods_recorded},
                 {"periods_played", c.periods_played},
                 {"joint_commands_compared", c.joint_commands_compared},
                 {"max_joint_deviation_rad", c.max_joint_deviation_rad},
                 {"first_divergent_period", c.first_divergent_period},
                 {"divergence", c.divergence},
                 {"live", recording.outcome},
                 {"playback",
                  {{"converged", result.converged},
                   {"failure_reason", result.failure_reason},
                   {"steps", result.steps.size()}}},
                 {"frames_missing", global.missing() + wrist.missing()},
                 {"frames_unused", global.Unused() + wrist.Unused()},
                 {"wall_s", wall_s}};
  if (std::isfinite(dt_m)) {
    report["X_RBt_difference_m"] = dt_m;
    report["X_RBt_difference_rad"] = dr_rad;
  }
  if (out) {
    WriteJsonFile(out->staging() / "playback.json", report);
    out->Commit();
  }

  std::printf(
      "playback of %s: %d of %d periods, %d joint commands compared, largest deviation "
      "%.3g rad; frames missing %d, unused %d; %.1f s\n",
      dir.string().c_str(), c.periods_played, c.periods_recorded, c.joint_commands_compared,
      c.max_joint_deviation_rad, global.missing() + wrist.missing(),
      global.Unused() + wrist.Unused(), wall_s);
  std::printf("  servo: live %s, playback %s%s\n", live.converged ? "converged" : "failed",
              result.converged ? "converged" : ("failed: " + result.failure_reason).c_str(),
              std::isfinite(dt_m)
                  ? (", final estimates differ by " + std::to_string(dt_m * 1e3).substr(0, 6) +
                     " mm / " + std::to_string(dr_rad * 180.0 / M_PI).substr(0, 6) + " deg")
                        .c_str()
                  : "");
  if (!args.out.empty()) std::printf("  report: %s/playback.json\n", args.out.c_str());
  if (!c.reproduced()) {
    const double t_s =
        c.first_divergent_period >= 0 && recording.periods[c.first_divergent_period].has_joint_state
            ? recording.periods[c.first_divergent_period].joint_state.stamp_s
            : NAN;
    throw std::runtime_error("playback diverged from the recording at period " +
                             std::to_string(c.first_divergent_period) +
                             " (t = " + std::to_string(t_s).substr(0, 6) + " s): " + c.divergence);
  }
  std::printf("  REPRODUCED: every command within %.3g rad of the recorded one\n",
              args.tolerance_rad);
}

}  // namespace

void RegisterPlaybackCommand(CLI::App& app) {
  auto args = std::make_shared<PlaybackArgs>();
  CLI::App* cmd = app.add_subcommand(
      "playback",
      "Run a recorded trial's controller again offline (`odil run --record`) and check that it "
      "commands what it commanded live");
  cmd->add_option("--recording", args->recording, "Recording folder (RUN/recording)")->required();
  cmd->add_option("--demo", args->demo, "Demo folder (default: the one the recording names)");
  cmd->add_option("--tolerance-rad", args->tolerance_rad,
                  "Largest joint-target difference accepted (rad, default 1e-9)");
  cmd->add_option("--out", args->out, "Write playback.json into this new folder");
  cmd->add_flag("--force", args->force, "Replace an existing --out folder");
  cmd->add_flag("--quiet", args->quiet, "No progress line");
  cmd->callback([args] { RunPlayback(*args); });
}

}  // namespace odil::app
