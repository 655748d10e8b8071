#pragma once
// The folder of `odil bench tasks` as data (docs/bench-tasks.md): bench.json (the Manifest, what
// was asked), the trials it names and their folders, and of each trial's result.json what the
// tables use. The resume, the trial processes, `odil bench tasks-merge` and the fuzz target
// tests/fuzz/fuzz_bench_folder.cc all read a folder through this file, so that every field a
// hand-edited, truncated or foreign file can get wrong is checked in one place: a bad file is a
// config::ConfigError whose message names the file and the key ("<path>: success: expected true
// or false, got \"yes\"").
//
// Free of odil::trial and odil::tasks on purpose: the benchmark's configuration stays YAML text
// here (bench_tasks.cc parses it), and condition and method names are checked against the lists
// below (bench_tasks.cc checks those against tasks::ConditionFromString and
// trial::MethodFromString). So the fuzz target compiles this file with odil::config alone.

#include <nlohmann/json.hpp>

#include <cmath>
#include <cstdint>
#include <filesystem>
#include <map>
#include <optional>
#include <string>
#include <utility>
#include <vector>

namespace odil::app {

inline constexpr const char* kManifestFormat = "odil.bench.tasks";
inline constexpr int kManifestVersion = 1;
/// Trials per task x condition x method: the range of `--trials`.
inline constexpr int kMaxTrialsPerCell = 100000;
/// Trials per benchmark (tasks x conditions x methods x trials, all shards together), and
/// shards. At about 10 s of wall time per trial per core, 10^6 trials are months of one machine,
/// beyond any real benchmark, while the list of every trial stays around 100 MB; the bound keeps
/// a corrupt or hand-edited bench.json from making a resume allocate without limit.
inline constexpr std::int64_t kMaxBenchTrials = 1000000;
/// A task's name is a folder name (trials/<task>/) and part of a log file name, whose length
/// the file system bounds (NAME_MAX, 255 bytes).
inline constexpr std::size_t kMaxTaskNameLength = 100;

/// The test conditions and methods a benchmark may name, as tasks::ConditionFromString and
/// trial::MethodFromString spell them.
const std::vector<std::string>& BenchConditionNames();
const std::vector<std::string>& BenchMethodNames();

/// Empty if `name` can be a task's folder name (1 to kMaxTaskNameLength characters, none of
/// them '/', '\\' or a control character, not "." or ".."); otherwise what is wrong with it.
std::string TaskNameProblem(const std::string& name);

struct TrialId {
  std::string task, condition, method;
  std::uint64_t seed = 0;

  /// "task/condition/method/seed", the form of the internal `--trial` option.
  std::string Key() const;
  /// trials/<task>/<condition>/<method>/seed_<seed>, relative to the benchmark folder.
  std::filesystem::path Dir() const;
  /// logs/<task>_<condition>_<method>_<seed>.log, relative to the benchmark folder.
  std::filesystem::path Log() const;
  /// The inverse of Key(); throws config::ConfigError naming `key` if it is not of that form.
  static TrialId Parse(const std::string& key);
};

/// What the folder holds (bench.json); a resumed run must ask for the same thing.
struct Manifest {
  std::vector<std::pair<std::string, std::string>> tasks;  // name, source (name or path).
  std::vector<std::string> conditions;
  std::vector<std::string> methods;
  int trials = 0;
  std::uint64_t first_seed = 1;
  int shard_index = 1;  // 1-based.
  int shard_count = 1;
  bool trial_reports = true;
  /// The benchmark's configuration as YAML (trial::DumpTrialConfig, trial identity reset: the
  /// grid sets method, condition and seed per trial). Empty when read from a folder written
  /// before configuration files: the caller substitutes the built-in defaults.
  std::string config;

  nlohmann::json ToJson() const;
  /// Reads bench.json's content, `path` naming it in errors. Throws config::ConfigError
  /// "<path>: <key>: expected ..., got ..." for a wrong format or version, a missing key, a value
  /// of the wrong type, an unknown or repeated task, condition or method, a count outside its
  /// range, more than kMaxBenchTrials trials, or seeds past 2^64 - 1.
  static Manifest FromJson(const nlohmann::json& j, const std::string& path);
  /// Reads the file; also a ConfigError if it is missing, not a regular file or not JSON.
  static Manifest Load(const std::filesystem::path& path);

  /// How many trials AllTrials lists (every shard).
  std::int64_t TrialCount() const;
  /// Whether `id` is one of AllTrials, without listing them.
  bool Contains(const TrialId& id) const;
  /// Empty if `other` asks for the same trials; otherwise what differs.
  std::string Difference(const Manifest& other) const;
  /// The first key whose value differs between two config dumps ("servo.timeout_s was 60, now
  /// 30"), or "differs".
  static std::string ConfigDifference(const std::string& a, const std::string& b);
};

/// Every trial of the manifest (all shards), in the order the scheduler runs them: task,
/// condition, seed, then method, so that every method's row of a cell fills at the same pace.
std::vector<TrialId> AllTrials(const Manifest& m);
/// The shard's deterministic slice: trial i of AllTrials belongs to shard (i mod n) + 1.
std::vector<TrialId> ShardTrials(const Manifest& m);

/// What the tables and results.json use of one trial's result.json (docs/cli.md, "result.json";
/// a crashed trial's has no servo section, bench_tasks.cc RecordCrash).
struct BenchTrialResult {
  bool success = false;
  std::string failure_stage;
  std::string failure_reason;
  double wall_s = NAN;  ///< NaN if absent or null.
  bool has_servo = false;
  double servo_error_mm = NAN;   ///< servo.final_error_mm; NaN if absent or null (non-finite).
  double servo_error_deg = NAN;  ///< servo.final_error_deg, likewise.
  nlohmann::json stages = nlohmann::json::array();         ///< servo.stages, passed through.
  nlohmann::json compute_time = nlohmann::json::object();  ///< servo.compute_time, passed through.
};

/// One trial's result.json. std::nullopt if the file is missing, not a regular file, not JSON
/// or not complete (`complete` is not true): a trial folder appears atomically, so such a trial
/// has not finished and a resume runs it again. A complete result with a field of the wrong type
/// throws config::ConfigError "<path>: <key>: expected ..., got ...".
std::optional<BenchTrialResult> ReadTrialResult(const std::filesystem::path& path);
/// ReadTrialResult of `id`'s result.json in the benchmark folder `out`.
std::optional<BenchTrialResult> DoneResult(const std::filesystem::path& out, const TrialId& id);

/// results.json's entry for one trial: task, condition, method, seed, success, failure stage and
/// reason, wall time, folder, and with a servo section its errors, stages and compute time.
nlohmann::json TrialSummaryJson(const TrialId& id, const BenchTrialResult& r);

/// The trials of one task x condition x method.
struct Cell {
  int trials = 0;
  int successes = 0;
  std::vector<double> error_mm, error_deg, wall_s;  // NaN where a trial has none.
  std::map<std::string, int> failure_stages;
  std::map<std::string, int> failure_reasons;  // "stage: reason".
  std::vector<nlohmann::json> compute_time;    // Each trial's servo.compute_time (objects).

  void Add(const BenchTrialResult& r);
};

}  // namespace odil::app
