#pragma once
// Sub-commands of the odil program. Each Register* adds its sub-command to the parent.

#include <CLI/CLI.hpp>

namespace odil::app {

void RegisterSimCommands(CLI::App& app);
/// `odil bench kinematics` (apps/odil/bench_kinematics.cc).
void RegisterBenchKinematics(CLI::App& bench);
/// `odil demo`, `odil run`, `odil tasks` (apps/odil/task_commands.cc).
void RegisterTaskCommands(CLI::App& app);
/// `odil bench matchers` (apps/odil/bench_matchers.cc).
void RegisterBenchMatchers(CLI::App& bench);
/// `odil bench realdata` (apps/odil/bench_realdata.cc).
void RegisterBenchRealdata(CLI::App& bench);
/// `odil bench tasks`, `odil bench tasks-merge` (apps/odil/bench_tasks.cc).
void RegisterBenchTasks(CLI::App& bench);
/// `odil pose` (apps/odil/pose_command.cc).
void RegisterPoseCommand(CLI::App& app);

}  // namespace odil::app
