#include "bench_folder.h"

#include <algorithm>
#include <fstream>
#include <limits>
#include <set>
#include <sstream>

#include "odil/config/yaml_node.h"

namespace odil::app {
namespace {

namespace fs = std::filesystem;
using config::ConfigError;
using nlohmann::json;

// A value as a message shows it: scalars as JSON, containers by kind only (dumping a deeply
// nested value would recurse once per level), long strings cut.
std::string Describe(const json& v) {
  if (v.is_object()) return "an object";
  if (v.is_array()) return "an array";
  std::string text = v.dump(-1, ' ', false, json::error_handler_t::replace);
  if (text.size() > 80) text = text.substr(0, 77) + "...";
  return text;
}

// Typed access to the keys of one JSON object, every error naming the file and the dotted key.
class Fields {
 public:
  Fields(const json& object, std::string path, std::string prefix)
      : object_(object), path_(std::move(path)), prefix_(std::move(prefix)) {}

  // "key" or "servo.key": the key as a message names it.
  std::string Name(const std::string& key) const {
    return prefix_.empty() ? key : prefix_ + "." + key;
  }
  [[noreturn]] void Fail(const std::string& key, const std::string& what) const {
    throw ConfigError(path_ + ": " + Name(key) + ": " + what);
  }
  [[noreturn]] void Expected(const std::string& key, const std::string& expected,
                             const json& got) const {
    Fail(key, "expected " + expected + ", got " + Describe(got));
  }
  // nullptr if absent.
  const json* Find(const std::string& key) const {
    const auto it = object_.find(key);
    return it == object_.end() ? nullptr : &*it;
  }
  const json& Required(const std::string& key) const {
    const json* v = Find(key);
    if (v == nullptr) Fail(key, "missing");
    return *v;
  }
  bool Bool(const std::string& key, bool fallback) const {
    const json* v = Find(key);
    if (v == nullptr) return fallback;
    if (!v->is_boolean()) Expected(key, "true or false", *v);
    return v->get<bool>();
  }
  std::string String(const std::string& key, const std::string& fallback) const {
    const json* v = Find(key);
    if (v == nullptr) return fallback;
    if (!v->is_string()) Expected(key, "a string", *v);
    return v->get<std::string>();
  }
  // NaN if absent or null: a writer stores a non-finite number as null.
  double NumberOrNull(const std::string& key) const {
    const json* v = Find(key);
    if (v == nullptr || v->is_null()) return NAN;
    if (!v->is_number()) Expected(key, "a number or null", *v);
    return v->get<double>();
  }
  // An integer in [lo, hi]; a float such as 2.5 or 1e3 is refused rather than truncated.
  std::int64_t Integer(const std::string& key, std::int64_t lo, std::int64_t hi) const {
    const json& v = Required(key);
    const std::string range = "an integer from " + std::to_string(lo) + " to " + std::to_string(hi);
    if (v.is_number_unsigned()) {
      if (v.get<std::uint64_t>() > static_cast<std::uint64_t>(hi)) Expected(key, range, v);
      const auto value = static_cast<std::int64_t>(v.get<std::uint64_t>());
      if (value < lo) Expected(key, range, v);
      return value;
    }
    if (!v.is_number_integer()) Expected(key, range, v);
    const std::int64_t value = v.get<std::int64_t>();
    if (value < lo || value > hi) Expected(key, range, v);
    return value;
  }
  std::uint64_t Unsigned(const std::string& key) const {
    const json& v = Required(key);
    if (!v.is_number_unsigned()) Expected(key, "an integer from 0 to 18446744073709551615", v);
    return v.get<std::uint64_t>();
  }
  Fields Object(const std::string& key) const {
    const json& v = Required(key);
    if (!v.is_object()) Expected(key, "an object", v);
    return Fields(v, path_, Name(key));
  }
  const json& Array(const std::string& key) const {
    const json& v = Required(key);
    if (!v.is_array()) Expected(key, "an array", v);
    return v;
  }
  // A list of names, each one of `allowed`, none twice, at least one.
  std::vector<std::string> Names(const std::string& key,
                                 const std::vector<std::string>& allowed) const {
    const json& list = Array(key);
    std::string choices;
    for (const std::string& name : allowed) choices += (choices.empty() ? "" : ", ") + name;
    if (list.empty()) Fail(key, "expected at least one of " + choices + ", got none");
    std::vector<std::string> names;
    for (std::size_t i = 0; i < list.size(); ++i) {
      const std::string item = key + "[" + std::to_string(i) + "]";
      if (!list[i].is_string()) Expected(item, "one of " + choices, list[i]);
      const std::string name = list[i].get<std::string>();
      if (std::find(allowed.begin(), allowed.end(), name) == allowed.end()) {
        Expected(item, "one of " + choices, list[i]);
      }
      if (std::find(names.begin(), names.end(), name) != names.end()) {
        Fail(item, "'" + name + "' given twice");
      }
      names.push_back(name);
    }
    return names;
  }

 private:
  const json& object_;
  std::string path_;
  std::string prefix_;
};

std::optional<json> ParseJsonFile(const fs::path& path) {
  // A directory opens as a stream on Linux and a long name fails to; ask first, without throwing.
  std::error_code ec;
  if (!fs::is_regular_file(path, ec)) return std::nullopt;
  std::ifstream in(path, std::ios::binary);
  if (!in) return std::nullopt;
  json j = json::parse(in, nullptr, /*allow_exceptions=*/false);
  if (j.is_discarded()) return std::nullopt;
  return j;
}

// Whether `text` is well-formed UTF-8 (RFC 3629: no overlong forms, no surrogates, at most
// U+10FFFF). JSON strings must be: nlohmann's dump() throws on anything else.
bool IsUtf8(const std::string& text) {
  std::size_t i = 0;
  while (i < text.size()) {
    const auto b = static_cast<unsigned char>(text[i]);
    std::size_t n = 0;
    std::uint32_t code = 0, min = 0;
    if (b < 0x80) {
      ++i;
      continue;
    } else if ((b & 0xe0) == 0xc0) {
      n = 1, code = b & 0x1fu, min = 0x80;
    } else if ((b & 0xf0) == 0xe0) {
      n = 2, code = b & 0x0fu, min = 0x800;
    } else if ((b & 0xf8) == 0xf0) {
      n = 3, code = b & 0x07u, min = 0x10000;
    } else {
      return false;
    }
    if (i + n >= text.size()) return false;  // A truncated sequence.
    for (std::size_t k = 1; k <= n; ++k) {
      const auto c = static_cast<unsigned char>(text[i + k]);
      if ((c & 0xc0) != 0x80) return false;
      code = (code << 6) | (c & 0x3fu);
    }
    if (code < min || code > 0x10ffff || (code >= 0xd800 && code <= 0xdfff)) return false;
    i += n + 1;
  }
  return true;
}

}  // namespace

const std::vector<std::string>& BenchConditionNames() {
  static const std::vector<std::string> names = {"4dof", "4dof+", "6dof+"};
  return names;
}

const std::vector<std::string>& BenchMethodNames() {
  static const std::vector<std::string> names = {"odil", "fgr_icp", "dinobot", "robotap"};
  return names;
}

std::string TaskNameProblem(const std::string& name) {
  if (name.empty()) return "a task name cannot be empty";
  if (name.size() > kMaxTaskNameLength) {
    return "a task name has at most " + std::to_string(kMaxTaskNameLength) + " characters, got " +
           std::to_string(name.size());
  }
  if (name == "." || name == "..") return "a task name cannot be '" + name + "'";
  if (!IsUtf8(name)) return "a task name must be UTF-8 text (bench.json is JSON)";
  for (const char c : name) {
    const auto u = static_cast<unsigned char>(c);
    if (c == '/' || c == '\\' || u < 0x20 || u == 0x7f) {
      return "a task name is a folder name: no '/', '\\' or control characters";
    }
  }
  return "";
}

// --- TrialId ---------------------------------------------------------------------------------

std::string TrialId::Key() const {
  return task + "/" + condition + "/" + method + "/" + std::to_string(seed);
}

fs::path TrialId::Dir() const {
  return fs::path("trials") / task / condition / method / ("seed_" + std::to_string(seed));
}

fs::path TrialId::Log() const {
  return fs::path("logs") /
         (task + "_" + condition + "_" + method + "_" + std::to_string(seed) + ".log");
}

TrialId TrialId::Parse(const std::string& key) {
  std::vector<std::string> parts;
  std::stringstream ss(key);
  for (std::string p; std::getline(ss, p, '/');) parts.push_back(p);
  const bool digits =
      parts.size() == 4 && !parts[3].empty() && parts[3].size() <= 20 &&
      std::all_of(parts[3].begin(), parts[3].end(), [](char c) { return c >= '0' && c <= '9'; });
  if (!digits || (parts[3].size() == 20 && parts[3] > "18446744073709551615")) {
    throw ConfigError("--trial " + key + ": expected TASK/CONDITION/METHOD/SEED");
  }
  return {parts[0], parts[1], parts[2], std::stoull(parts[3])};
}

// --- Manifest --------------------------------------------------------------------------------

json Manifest::ToJson() const {
  json t = json::array();
  for (const auto& [name, source] : tasks) t.push_back({{"name", name}, {"source", source}});
  return {{"format", kManifestFormat},
          {"version", kManifestVersion},
          {"tasks", t},
          {"conditions", conditions},
          {"methods", methods},
          {"trials", trials},
          {"first_seed", first_seed},
          {"shard", {{"index", shard_index}, {"count", shard_count}}},
          {"trial_reports", trial_reports},
          {"config", config}};
}

Manifest Manifest::FromJson(const json& j, const std::string& path) {
  if (!j.is_object()) {
    throw ConfigError(path + ": not an odil bench tasks manifest (a JSON object with format '" +
                      std::string(kManifestFormat) + "' expected, got " + Describe(j) + ")");
  }
  const Fields root(j, path, "");
  const json* format = root.Find("format");
  if (format == nullptr || !format->is_string() || format->get<std::string>() != kManifestFormat) {
    throw ConfigError(path + ": not an odil bench tasks manifest (format '" +
                      std::string(kManifestFormat) + "' expected, got " +
                      (format == nullptr ? std::string("none") : Describe(*format)) + ")");
  }
  const json& version_value = root.Required("version");
  if (!version_value.is_number_integer()) root.Expected("version", "an integer", version_value);
  const json* version = &version_value;
  if (*version != json(kManifestVersion)) {
    throw ConfigError(path + ": version: manifest version " + Describe(*version) +
                      " is not supported (this odil reads version " +
                      std::to_string(kManifestVersion) + ")");
  }
  Manifest m;
  const json& tasks = root.Array("tasks");
  if (tasks.empty()) root.Fail("tasks", "expected at least one task, got none");
  if (static_cast<std::int64_t>(tasks.size()) > kMaxBenchTrials) {
    root.Fail("tasks", "expected at most " + std::to_string(kMaxBenchTrials) + " tasks, got " +
                           std::to_string(tasks.size()));
  }
  std::set<std::string> task_names;
  for (std::size_t i = 0; i < tasks.size(); ++i) {
    const std::string item = "tasks[" + std::to_string(i) + "]";
    if (!tasks[i].is_object()) root.Expected(item, "an object {name, source}", tasks[i]);
    const Fields task(tasks[i], path, item);
    task.Required("name");
    task.Required("source");
    std::string name = task.String("name", "");
    std::string source = task.String("source", "");
    if (const std::string problem = TaskNameProblem(name); !problem.empty()) {
      task.Fail("name", problem + " (got " + Describe(tasks[i]["name"]) + ")");
    }
    if (!task_names.insert(name).second) task.Fail("name", "task '" + name + "' given twice");
    if (source.empty()) task.Fail("source", "expected a task name or task file, got \"\"");
    m.tasks.emplace_back(std::move(name), std::move(source));
  }
  m.conditions = root.Names("conditions", BenchConditionNames());
  m.methods = root.Names("methods", BenchMethodNames());
  m.trials = static_cast<int>(root.Integer("trials", 1, kMaxTrialsPerCell));
  m.first_seed = root.Unsigned("first_seed");
  // Seed first_seed + trials - 1 must not wrap around to a seed of another cell row.
  if (m.first_seed >
      std::numeric_limits<std::uint64_t>::max() - static_cast<std::uint64_t>(m.trials - 1)) {
    root.Fail("first_seed", "expected at most " +
                                std::to_string(std::numeric_limits<std::uint64_t>::max() -
                                               static_cast<std::uint64_t>(m.trials - 1)) +
                                " with " + std::to_string(m.trials) + " trials per cell, got " +
                                std::to_string(m.first_seed));
  }
  if (m.TrialCount() > kMaxBenchTrials) {
    root.Fail("trials", "the benchmark has " + std::to_string(m.TrialCount()) + " trials (" +
                            std::to_string(m.tasks.size()) + " tasks x " +
                            std::to_string(m.conditions.size()) + " conditions x " +
                            std::to_string(m.methods.size()) + " methods x " +
                            std::to_string(m.trials) + "), expected at most " +
                            std::to_string(kMaxBenchTrials));
  }
  const Fields shard = root.Object("shard");
  m.shard_count = static_cast<int>(shard.Integer("count", 1, kMaxBenchTrials));
  m.shard_index = static_cast<int>(shard.Integer("index", 1, m.shard_count));
  m.trial_reports = root.Bool("trial_reports", true);
  m.config = root.String("config", "");
  return m;
}

Manifest Manifest::Load(const fs::path& path) {
  const std::optional<json> j = ParseJsonFile(path);
  if (!j) {
    std::error_code ec;
    const bool is_file = fs::is_regular_file(path, ec);
    throw ConfigError(path.string() + (is_file ? ": unreadable or not JSON"
                                               : ": missing or not a file (not an `odil bench "
                                                 "tasks` folder)"));
  }
  return FromJson(*j, path.string());
}

std::int64_t Manifest::TrialCount() const {
  // Each factor is bounded by FromJson (tasks <= 10^6, 3 conditions, 4 methods, trials <= 10^5),
  // so the product fits; a hand-built Manifest is the CLI's, bounded likewise.
  return static_cast<std::int64_t>(tasks.size()) * static_cast<std::int64_t>(conditions.size()) *
         static_cast<std::int64_t>(methods.size()) * trials;
}

bool Manifest::Contains(const TrialId& id) const {
  const bool task =
      std::any_of(tasks.begin(), tasks.end(), [&](const auto& t) { return t.first == id.task; });
  return task &&
         std::find(conditions.begin(), conditions.end(), id.condition) != conditions.end() &&
         std::find(methods.begin(), methods.end(), id.method) != methods.end() &&
         id.seed >= first_seed && id.seed - first_seed < static_cast<std::uint64_t>(trials);
}

std::string Manifest::Difference(const Manifest& other) const {
  const json a = ToJson(), b = other.ToJson();
  for (const char* key : {"tasks", "conditions", "methods", "trials", "first_seed", "shard"}) {
    if (a.at(key) != b.at(key)) {
      return std::string(key) + " was " + a.at(key).dump() + ", now " + b.at(key).dump();
    }
  }
  if (config != other.config) return "config " + ConfigDifference(config, other.config);
  return "";
}

std::string Manifest::ConfigDifference(const std::string& a, const std::string& b) {
  std::istringstream sa(a), sb(b);
  std::vector<std::string> path;  // Section keys by indentation level.
  for (std::string la, lb; std::getline(sa, la);) {
    if (!std::getline(sb, lb)) lb.clear();
    const std::size_t indent = la.find_first_not_of(' ');
    const std::size_t colon = la.find(':');
    if (indent == std::string::npos || la[indent] == '#' || colon == std::string::npos) continue;
    path.resize(indent / 2);
    const std::string key = la.substr(indent, colon - indent);
    if (la != lb) {
      auto value = [](const std::string& line) {
        const std::size_t c = line.find(':');
        std::string v = c == std::string::npos ? line : line.substr(c + 1);
        v = v.substr(0, v.find("  #"));
        v.erase(0, v.find_first_not_of(' '));
        return v;
      };
      std::string dotted;
      for (const std::string& p : path) dotted += p + ".";
      return dotted + key + " was " + value(la) + ", now " + value(lb);
    }
    path.push_back(key);
  }
  return "differs";
}

std::vector<TrialId> AllTrials(const Manifest& m) {
  std::vector<TrialId> ids;
  ids.reserve(static_cast<std::size_t>(std::max<std::int64_t>(0, m.TrialCount())));
  for (const auto& [task, source] : m.tasks) {
    for (const std::string& condition : m.conditions) {
      for (int k = 0; k < m.trials; ++k) {
        for (const std::string& method : m.methods) {
          ids.push_back({task, condition, method, m.first_seed + static_cast<std::uint64_t>(k)});
        }
      }
    }
  }
  return ids;
}

std::vector<TrialId> ShardTrials(const Manifest& m) {
  const std::vector<TrialId> all = AllTrials(m);
  std::vector<TrialId> mine;
  for (std::size_t i = 0; i < all.size(); ++i) {
    if (static_cast<int>(i % static_cast<std::size_t>(m.shard_count)) + 1 == m.shard_index) {
      mine.push_back(all[i]);
    }
  }
  return mine;
}

// --- One trial's result -------------------------------------------------------------------------

std::optional<BenchTrialResult> ReadTrialResult(const fs::path& path) {
  const std::optional<json> j = ParseJsonFile(path);
  if (!j || !j->is_object()) return std::nullopt;
  const auto complete = j->find("complete");
  if (complete == j->end() || *complete != json(true)) return std::nullopt;
  const Fields root(*j, path.string(), "");
  BenchTrialResult r;
  r.success = root.Bool("success", false);
  r.failure_stage = root.String("failure_stage", "");
  r.failure_reason = root.String("failure_reason", "");
  r.wall_s = root.NumberOrNull("wall_s");
  const json* servo = root.Find("servo");
  if (servo != nullptr && !servo->is_null()) {
    const Fields s = root.Object("servo");
    r.has_servo = true;
    r.servo_error_mm = s.NumberOrNull("final_error_mm");
    r.servo_error_deg = s.NumberOrNull("final_error_deg");
    // Passed through to results.json, which promises an array and an object.
    if (s.Find("stages") != nullptr) r.stages = s.Array("stages");
    if (s.Find("compute_time") != nullptr) {
      (void)s.Object("compute_time");
      r.compute_time = *s.Find("compute_time");
    }
  }
  return r;
}

std::optional<BenchTrialResult> DoneResult(const fs::path& out, const TrialId& id) {
  return ReadTrialResult(out / id.Dir() / "result.json");
}

json TrialSummaryJson(const TrialId& id, const BenchTrialResult& r) {
  auto number_or_null = [](double v) { return std::isfinite(v) ? json(v) : json(); };
  json t = {{"task", id.task},
            {"condition", id.condition},
            {"method", id.method},
            {"seed", id.seed},
            {"success", r.success},
            {"failure_stage", r.failure_stage},
            {"failure_reason", r.failure_reason},
            {"wall_s", number_or_null(r.wall_s)},
            {"folder", id.Dir().string()}};
  if (r.has_servo) {
    t["servo_error_mm"] = number_or_null(r.servo_error_mm);
    t["servo_error_deg"] = number_or_null(r.servo_error_deg);
    t["stages"] = r.stages;
    t["compute_time"] = r.compute_time;
  }
  return t;
}

void Cell::Add(const BenchTrialResult& r) {
  ++trials;
  successes += r.success ? 1 : 0;
  if (r.has_servo) {
    error_mm.push_back(r.servo_error_mm);
    error_deg.push_back(r.servo_error_deg);
    if (r.compute_time.is_object() && !r.compute_time.empty()) {
      compute_time.push_back(r.compute_time);
    }
  }
  wall_s.push_back(r.wall_s);
  if (!r.success) {
    const std::string stage = r.failure_stage.empty() ? "?" : r.failure_stage;
    ++failure_stages[stage];
    ++failure_reasons[stage + ": " + r.failure_reason];
  }
}

}  // namespace odil::app
