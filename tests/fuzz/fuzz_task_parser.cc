// libFuzzer target for the task-file parser, odil::tasks::ParseTask (src/tasks/task_spec.cc; the
// format is docs/tasks.md). Run it with scripts/fuzz.sh; findings and what a user gets for each
// bad input are in docs/bad-inputs.md.
//
// The input is the text of one task file, parsed as if it were
// docs/examples/lift_tray/<input>.yaml: relative paths resolve beside it (objects/tray.yaml,
// the example's own object) and then in the assets folder (objects/rack.yaml, scenes/...), so
// the built-in task files (assets/tasks/*.yaml) and the example both parse as seeds and the
// object and scene files they name are really loaded (sim::LoadObject, sim::LoadScene). Nothing
// is written; no world is built (ParseTask only reads).
//
// The property checked: ParseTask either returns a task or throws config::ConfigError; any other
// exception, a crash, a sanitizer report, a leak or a hang is a finding. With ODIL_FUZZ_VERBOSE=1
// the harness prints each input's outcome (the ConfigError's message).

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <string>
#include <typeinfo>

#include "odil/config/yaml_node.h"
#include "odil/tasks/task_spec.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const std::string source =
      std::string(ODIL_SOURCE_DIR) + "/docs/examples/lift_tray/fuzz_input.yaml";
  static const bool verbose = std::getenv("ODIL_FUZZ_VERBOSE") != nullptr;
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    const odil::tasks::TaskSpec task = odil::tasks::ParseTask(text, source);
    if (verbose) std::fprintf(stderr, "fuzz_task_parser: parsed task '%s'\n", task.name.c_str());
  } catch (const odil::config::ConfigError& e) {
    // The expected way to refuse a bad task file.
    if (verbose) std::fprintf(stderr, "fuzz_task_parser: refused: %s\n", e.what());
  } catch (const std::exception& e) {
    std::fprintf(stderr,
                 "fuzz_task_parser: ParseTask threw %s instead of config::ConfigError: %s\n",
                 typeid(e).name(), e.what());
    std::abort();
  }
  return 0;
}
