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
// repeat the run exactly. That round trip parses the whole 28 KB dump, four times the work of a
// typical input, so it runs for one accepted input in kRoundTripEvery, chosen by a hash of the
// input's bytes: the same input always gets the same checks (a finding replays). With
// ODIL_FUZZ_ROUND_TRIP_ALL=1 (set by the ctest test fuzz.replay.fuzz_trial_config) every input
// is checked; cli.config checks the round trip of the defaults and of a partial file.

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <string>
#include <typeinfo>

#include "odil/config/yaml_node.h"
#include "odil/trial/trial_config.h"

namespace {

constexpr std::uint64_t kRoundTripEvery = 8;

// FNV-1a: a fixed function of the bytes, the same on every machine and run.
std::uint64_t Hash(const std::string& bytes) {
  std::uint64_t h = 14695981039346656037ull;
  for (const char c : bytes) {
    h ^= static_cast<unsigned char>(c);
    h *= 1099511628211ull;
  }
  return h;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const bool verbose = std::getenv("ODIL_FUZZ_VERBOSE") != nullptr;
  static const bool round_trip_all = std::getenv("ODIL_FUZZ_ROUND_TRIP_ALL") != nullptr;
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
  if (!round_trip_all && Hash(text) % kRoundTripEvery != 0) return 0;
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
