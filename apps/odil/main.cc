// odil: One-Shot Dual-Arm Imitation Learning. `odil --help` lists the commands.

#include <CLI/CLI.hpp>

#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <exception>

#include "commands.h"

namespace {

// Open3D's OpenMP threads busy-wait between parallel regions by default, which makes stage 1
// 15-20x slower on a 2-core machine shared with the simulator (docs/stage1.md). libgomp reads
// OMP_WAIT_POLICY when it is loaded, before main(), so the only way to set it for ourselves is
// to re-execute with it set. A user's explicit setting is kept.
void EnsurePassiveOpenMpWait(char** argv) {
  if (std::getenv("OMP_WAIT_POLICY") != nullptr) return;
  setenv("OMP_WAIT_POLICY", "PASSIVE", 1);
  execv("/proc/self/exe", argv);
  // execv only returns on failure (e.g. no /proc): run on with the busy-waiting default.
}

}  // namespace

int main(int argc, char** argv) {
  EnsurePassiveOpenMpWait(argv);
  CLI::App app{"odil: One-Shot Dual-Arm Imitation Learning (simulation and tools)", "odil"};
  app.set_version_flag("--version", std::string("odil ") + ODIL_VERSION);
  app.require_subcommand(1);
  odil::app::RegisterSimCommands(app);
  odil::app::RegisterTaskCommands(app);
  odil::app::RegisterPoseCommand(app);
  odil::app::RegisterConfigCommand(app);
  odil::app::RegisterPlaybackCommand(app);
  odil::app::RegisterRobotCommand(app);
  odil::app::RegisterTaskCheckCommand(app);
  CLI::App* bench = app.add_subcommand("bench", "Benchmarks that print the paper's tables");
  bench->require_subcommand(1);
  odil::app::RegisterBenchKinematics(*bench);
  odil::app::RegisterBenchMatchers(*bench);
  odil::app::RegisterBenchRealdata(*bench);
  odil::app::RegisterBenchTasks(*bench);
  odil::app::RegisterBenchStage1(*bench);
  odil::app::RegisterBenchAblate(*bench);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "odil: error: %s\n", e.what());
    return 1;
  }
  return 0;
}
