#pragma once
// Sub-commands of the odil program. Each Register* adds its sub-command to the parent.

#include <CLI/CLI.hpp>

#include <string>

namespace odil::trial {
struct TrialOptions;
}
namespace odil::config {
class OutputDir;
}

namespace odil::app {

void RegisterSimCommands(CLI::App& app);
/// `odil bench kinematics` (apps/odil/bench/bench_kinematics.cc).
void RegisterBenchKinematics(CLI::App& bench);
/// `odil demo`, `odil run`, `odil tasks` (apps/odil/task_commands.cc).
void RegisterTaskCommands(CLI::App& app);
/// `odil bench matchers` (apps/odil/bench/bench_matchers.cc).
void RegisterBenchMatchers(CLI::App& bench);
/// `odil bench realdata` (apps/odil/bench/bench_realdata.cc).
void RegisterBenchRealdata(CLI::App& bench);
/// `odil bench tasks`, `odil bench tasks-merge` (apps/odil/bench/bench_tasks.cc).
void RegisterBenchTasks(CLI::App& bench);
/// `odil bench stage1` (apps/odil/bench/bench_stage1.cc).
void RegisterBenchStage1(CLI::App& bench);
/// `odil bench ablate` (apps/odil/bench/bench_ablate.cc): what each effect of real hardware costs.
void RegisterBenchAblate(CLI::App& bench);
/// `odil pose` (apps/odil/pose_command.cc).
void RegisterPoseCommand(CLI::App& app);
/// `odil config show` (apps/odil/config_command.cc).
void RegisterConfigCommand(CLI::App& app);
/// `odil playback` (apps/odil/playback_command.cc).
void RegisterPlaybackCommand(CLI::App& app);
/// `odil robot frames` (apps/odil/robot_command.cc).
void RegisterRobotCommand(CLI::App& app);
/// `odil task check` (apps/odil/task_check_command.cc).
void RegisterTaskCheckCommand(CLI::App& app);

/// The `--config FILE` option every trial-running command takes (docs/config.md).
CLI::Option* AddConfigOption(CLI::App& cmd, std::string* path);
/// The configuration in `path` on top of the defaults, or the defaults if `path` is empty
/// (trial::LoadTrialConfig; throws config::ConfigError naming the file and the key).
trial::TrialOptions LoadConfigOrDefaults(const std::string& path);
/// Writes `options` (trial::DumpTrialConfig) as config.yaml into `out`'s staging folder, so that
/// a benchmark's or render's folder says what it ran with.
void WriteConfigYaml(const config::OutputDir& out, const trial::TrialOptions& options);

}  // namespace odil::app
