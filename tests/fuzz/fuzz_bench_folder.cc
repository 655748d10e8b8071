// libFuzzer target for the reader of `odil bench tasks` folders (apps/odil/bench/bench_folder.cc;
// the folder is docs/bench-tasks.md): bench.json, which a resume, the trial processes and
// `odil bench tasks-merge` read, and the trials' result.json files, which the tables read. Run it
// with scripts/fuzz.sh; what a user gets for each bad input is in docs/bad-inputs.md.
//
// How the bytes become a benchmark folder. The input is bench.json followed by result.json
// files, each introduced by a marker line:
//
//   <bench.json text>
//   #@file trials/lift_rack/4dof/odil/seed_1/result.json
//   <that result.json's text>
//   #@file trials/lift_rack/4dof/fgr_icp/seed_1/result.json
//   ...
//
// Everything before the first line that starts with "#@file " is bench.json. Each marker names
// a file relative to the folder, up to the end of its line; only names of the form
// trials/<task>/<condition>/<method>/seed_<digits>/result.json with safe components (no '/',
// "." or "..", see TaskNameProblem) are written, others are ignored, so an input cannot write
// outside the folder. A section runs to the next marker or the end. A plain bench.json is
// therefore an input as is (the seed corpus, tests/fuzz/corpus/fuzz_bench_folder/, has real ones).
//
// What is done with the folder, as the commands do:
// - every result.json of the input is read (ReadTrialResult), whether the manifest names it or
//   not, and aggregated into a Cell and a results.json entry as BuildTables does;
// - bench.json is read (Manifest::Load); a manifest that loads must write and read back to the
//   same manifest (ToJson / FromJson / Difference), and its config is diffed against a changed
//   copy (ConfigDifference, what a resume with another --config prints);
// - the trials it names are listed (AllTrials, ShardTrials) when there are at most
//   kMaxListedTrials of them, with their count checked against TrialCount and each one against
//   Contains; the result of every listed trial and of every input trial the manifest names is
//   read through DoneResult. The reader itself refuses more than kMaxBenchTrials (10^6) trials,
//   the bound that keeps a resume from allocating without limit; listing even that many per
//   input would only slow the fuzzer, hence the smaller cap here.
// The tables themselves (BenchTable, in odil::report's company) are not built: linking them
// would instrument most of the project in the fuzz build; their input is the Cell.
//
// The property checked: the reader returns or throws config::ConfigError; any other exception,
// a crash, a sanitizer report, a leak or a hang is a finding (std::abort with a message).
//
// Files live in a per-process temporary folder (mkdtemp under $TMPDIR), removed at exit. With
// ODIL_FUZZ_VERBOSE=1 the harness prints each input's outcome, e.g.
// `ODIL_FUZZ_VERBOSE=1 build-fuzz/tests/fuzz/fuzz_bench_folder
// tests/fuzz/corpus/fuzz_bench_folder/*`.

#include <unistd.h>

#include <algorithm>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <filesystem>
#include <fstream>
#include <map>
#include <optional>
#include <set>
#include <string>
#include <typeinfo>
#include <utility>
#include <vector>

#include "bench_folder.h"
#include "fuzz_support.h"
#include "odil/config/yaml_node.h"

namespace {

namespace fs = std::filesystem;
using odil::app::BenchTrialResult;
using odil::app::Manifest;
using odil::app::TrialId;

constexpr char kTarget[] = "fuzz_bench_folder";
// Trials listed per input (see the header comment); every trial costs a stat of its result.json.
constexpr std::int64_t kMaxListedTrials = 256;

// The result files now in the folder, by name (RunOne rewrites only what changed).
std::map<std::string, std::string>* g_on_disk = nullptr;

using odil::fuzz::Verbose;

void Note(const std::string& what) {
  if (Verbose()) std::fprintf(stderr, "fuzz_bench_folder: %s\n", what.c_str());
}

[[noreturn]] void Finding(const std::string& what) { odil::fuzz::Finding(kTarget, what); }

void WriteBytes(const fs::path& path, const std::string& bytes) {
  odil::fuzz::WriteBytes(kTarget, path, bytes);
}

// The trial a section's name denotes, if it has the one accepted form (header comment).
std::optional<TrialId> TrialOfSection(const std::string& name) {
  std::vector<std::string> parts;
  std::size_t begin = 0;
  for (std::size_t slash = name.find('/');; slash = name.find('/', begin)) {
    parts.push_back(name.substr(begin, slash == std::string::npos ? slash : slash - begin));
    if (slash == std::string::npos) break;
    begin = slash + 1;
  }
  if (parts.size() != 6 || parts[0] != "trials" || parts[5] != "result.json") return std::nullopt;
  for (int i = 1; i <= 3; ++i) {
    if (!odil::app::TaskNameProblem(parts[static_cast<std::size_t>(i)]).empty()) {
      return std::nullopt;
    }
  }
  const std::string& seed_dir = parts[4];
  const std::string digits = seed_dir.rfind("seed_", 0) == 0 ? seed_dir.substr(5) : "";
  if (digits.empty() || digits.size() > 19 ||
      digits.find_first_not_of("0123456789") != std::string::npos) {
    return std::nullopt;  // 19 digits always fit a uint64_t.
  }
  return TrialId{parts[1], parts[2], parts[3], std::stoull(digits)};
}

// What BuildTables does with one result: its cell and its results.json entry, which must dump.
void Aggregate(const TrialId& id, const BenchTrialResult& r,
               std::map<std::string, odil::app::Cell>* cells) {
  (*cells)[id.task + "/" + id.condition + "/" + id.method].Add(r);
  (void)odil::app::TrialSummaryJson(id, r).dump();
}

// Reads a result through the reader; a refusal is a ConfigError, which ends only this result.
void ReadResult(const fs::path& folder, const TrialId& id,
                std::map<std::string, odil::app::Cell>* cells) {
  try {
    if (const std::optional<BenchTrialResult> r = odil::app::DoneResult(folder, id)) {
      Aggregate(id, *r, cells);
      Note("result " + id.Key() + ": read");
    }
  } catch (const odil::config::ConfigError& e) {
    Note(std::string("result refused: ") + e.what());
  }
}

// What a loaded manifest promises the commands (bench_folder.h): bounded work, names that are
// safe folder names from the known lists, seeds that do not wrap. Accepting anything else is a
// finding even though nothing crashed here: the resume or the merge would pay for it.
void CheckValidated(const Manifest& m) {
  if (m.tasks.empty() || m.conditions.empty() || m.methods.empty()) {
    Finding("a manifest with an empty task, condition or method list loaded");
  }
  if (m.trials < 1 || m.trials > odil::app::kMaxTrialsPerCell) {
    Finding("a manifest with trials " + std::to_string(m.trials) + " loaded");
  }
  if (m.TrialCount() > odil::app::kMaxBenchTrials) {
    Finding("a manifest of " + std::to_string(m.TrialCount()) + " trials loaded");
  }
  if (m.shard_count < 1 || m.shard_count > odil::app::kMaxBenchTrials || m.shard_index < 1 ||
      m.shard_index > m.shard_count) {
    Finding("a manifest with shard " + std::to_string(m.shard_index) + "/" +
            std::to_string(m.shard_count) + " loaded");
  }
  if (m.first_seed + static_cast<std::uint64_t>(m.trials - 1) < m.first_seed) {
    Finding("a manifest whose seeds wrap around loaded");
  }
  std::set<std::string> tasks;
  for (const auto& [name, source] : m.tasks) {
    if (!odil::app::TaskNameProblem(name).empty() || !tasks.insert(name).second) {
      Finding("a manifest with the task name '" + name + "' loaded");
    }
  }
  auto check_names = [](const std::vector<std::string>& names,
                        const std::vector<std::string>& allowed, const char* what) {
    std::set<std::string> seen;
    for (const std::string& name : names) {
      if (std::find(allowed.begin(), allowed.end(), name) == allowed.end() ||
          !seen.insert(name).second) {
        Finding(std::string("a manifest with the ") + what + " '" + name + "' loaded");
      }
    }
  };
  check_names(m.conditions, odil::app::BenchConditionNames(), "condition");
  check_names(m.methods, odil::app::BenchMethodNames(), "method");
}

void CheckManifest(const fs::path& folder, const std::vector<TrialId>& input_trials) {
  Manifest m;
  try {
    m = Manifest::Load(folder / "bench.json");
  } catch (const odil::config::ConfigError& e) {
    Note(std::string("manifest refused: ") + e.what());
    return;
  }
  CheckValidated(m);
  // What a resume writes back (PrepareFolder, RunMerge) must read back as the same benchmark.
  Manifest again;
  try {
    again = Manifest::FromJson(m.ToJson(), "round trip");
  } catch (const odil::config::ConfigError& e) {
    Finding(std::string("a manifest that loads does not read back: ") + e.what());
  }
  if (!m.Difference(again).empty() || again.ToJson() != m.ToJson()) {
    Finding("a manifest changed on a round trip: " + m.Difference(again));
  }
  (void)m.ToJson().dump();
  // A resume with another --config: the first differing key.
  Manifest changed = m;
  changed.config += m.config.empty() ? "x: 1" : "\n" + m.config.substr(0, m.config.size() / 2);
  (void)m.Difference(changed);
  (void)Manifest::ConfigDifference(changed.config, m.config);

  std::map<std::string, odil::app::Cell> cells;
  std::set<std::string> read;
  if (m.TrialCount() <= kMaxListedTrials) {
    const std::vector<TrialId> all = odil::app::AllTrials(m);
    if (static_cast<std::int64_t>(all.size()) != m.TrialCount()) {
      Finding("AllTrials lists " + std::to_string(all.size()) + " trials, TrialCount says " +
              std::to_string(m.TrialCount()));
    }
    const std::vector<TrialId> mine = odil::app::ShardTrials(m);
    const std::size_t expected_in_shard =
        all.size() / static_cast<std::size_t>(m.shard_count) +
        (static_cast<std::size_t>(m.shard_index) <=
                 all.size() % static_cast<std::size_t>(m.shard_count)
             ? 1
             : 0);
    if (mine.size() != expected_in_shard) Finding("the shard holds the wrong number of trials");
    for (const TrialId& id : all) {
      if (!m.Contains(id)) Finding("AllTrials lists " + id.Key() + ", which Contains refuses");
      if (read.insert(id.Key()).second) ReadResult(folder, id, &cells);
    }
  }
  for (const TrialId& id : input_trials) {
    if (m.Contains(id) && read.insert(id.Key()).second) ReadResult(folder, id, &cells);
  }
  Note("manifest read: " + std::to_string(m.TrialCount()) + " trials, " +
       std::to_string(read.size()) + " looked up, " + std::to_string(cells.size()) +
       " cells with results");
}

void RunOne(const std::string& input) {
  std::map<std::string, std::string> sections;
  const std::string manifest_text = odil::fuzz::SplitSections(input, &sections);
  const fs::path folder = odil::fuzz::TempFolder(kTarget) / "bench";
  std::map<std::string, std::string> files;  // The input's result files by name.
  std::vector<TrialId> input_trials;
  for (const auto& [name, bytes] : sections) {
    if (const std::optional<TrialId> id = TrialOfSection(name)) {
      files[name] = bytes;
      input_trials.push_back(*id);
    }
  }
  // Most mutations change contents, not names: then only the changed files are written, which
  // keeps the file system's share of an execution small. New names start the folder over.
  std::error_code ec;
  if (g_on_disk == nullptr || g_on_disk->size() != files.size() ||
      !std::equal(files.begin(), files.end(), g_on_disk->begin(),
                  [](const auto& a, const auto& b) { return a.first == b.first; })) {
    fs::remove_all(folder, ec);
    fs::create_directories(folder, ec);
    if (ec) Finding("cannot create " + folder.string() + ": " + ec.message());
    delete g_on_disk;
    g_on_disk = new std::map<std::string, std::string>;
    for (const auto& [name, bytes] : files) {
      const fs::path path = folder / name;
      fs::create_directories(path.parent_path(), ec);
      if (ec) Finding("cannot create " + path.parent_path().string() + ": " + ec.message());
      WriteBytes(path, bytes);
    }
  } else {
    for (const auto& [name, bytes] : files) {
      if (g_on_disk->at(name) != bytes) WriteBytes(folder / name, bytes);
    }
  }
  *g_on_disk = files;
  WriteBytes(folder / "bench.json", manifest_text);

  // Every input result on its own, as `tasks-merge` would meet it whatever the manifest says.
  std::map<std::string, odil::app::Cell> cells;
  for (const auto& [name, bytes] : sections) {
    if (const std::optional<TrialId> id = TrialOfSection(name)) {
      try {
        if (const std::optional<BenchTrialResult> r = odil::app::ReadTrialResult(folder / name)) {
          Aggregate(*id, *r, &cells);
        }
      } catch (const odil::config::ConfigError& e) {
        Note(std::string("result refused: ") + e.what());
      }
    }
  }
  CheckManifest(folder, input_trials);
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  try {
    RunOne(std::string(reinterpret_cast<const char*>(data), size));
  } catch (const odil::config::ConfigError& e) {
    Note(std::string("refused: ") + e.what());  // The documented way to refuse a bad folder.
  } catch (const std::exception& e) {
    Finding(std::string("the bench folder reader threw ") + typeid(e).name() +
            " instead of config::ConfigError: " + e.what());
  }
  return 0;
}
