// libFuzzer target for the YAML configuration (`--config FILE`, docs/config.md),
// trial::ParseTrialConfig (src/trial/trial_config.cc). Run it with scripts/fuzz.sh; findings
// and what a user gets for each bad input are in docs/bad-inputs.md.
//
// The input is the text of one configuration file. Nothing is written; no world is built.
//
// The property checked: ParseTrialConfig either returns options or throws config::ConfigError;
// any other exception, a crash, a sanitizer report, a leak or a hang is a finding. Options that
// load must also dump (DumpTrialConfig, what `odil config show` prints and every run writes as
// config.yaml) to a file that loads again and dumps to the same text: a run's config.yaml must
// repeat the run exactly.

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <string>
#include <typeinfo>

#include "odil/config/yaml_node.h"
#include "odil/trial/trial_config.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const bool verbose = std::getenv("ODIL_FUZZ_VERBOSE") != nullptr;
  const std::string text(reinterpret_cast<const char*>(data), size);
  std::string dumped;
  try {
    dumped = odil::trial::DumpTrialConfig(odil::trial::ParseTrialConfig(text, "fuzz.yaml"));
  } catch (const odil::config::ConfigError& e) {
    if (verbose) std::fprintf(stderr, "fuzz_trial_config: refused: %s\n", e.what());
    return 0;  // The expected way to refuse a bad configuration.
  } catch (const std::exception& e) {
    std::fprintf(stderr, "fuzz_trial_config: threw %s instead of config::ConfigError: %s\n",
                 typeid(e).name(), e.what());
    std::abort();
  }
  try {
    const std::string again =
        odil::trial::DumpTrialConfig(odil::trial::ParseTrialConfig(dumped, "config.yaml"));
    if (again != dumped) {
      std::fprintf(stderr, "fuzz_trial_config: dump + load + dump changed the text\n");
      std::abort();
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "fuzz_trial_config: options that load dump to a file that does not: %s\n",
                 e.what());
    std::abort();
  }
  if (verbose) std::fprintf(stderr, "fuzz_trial_config: loaded, dumped and loaded again\n");
  return 0;
}
