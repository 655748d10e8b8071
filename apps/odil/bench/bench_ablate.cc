// odil bench ablate: what each effect of real hardware costs (issue 20, docs/reality-gap.md).
// The realistic world, the ideal world, and the realistic world with one effect switched off at
// a time, each an `odil bench tasks` run of its own (same tasks, conditions, methods and seeds;
// its own demonstrations, recorded in that world) in OUT/<variant>/; then one table: effect ->
// success and servo error with and without it, per method.
//
// Each variant's benchmark is a child process (`odil bench tasks`, which runs its trials in
// processes of their own), one after the other; re-running the same command resumes each.

#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>

#include <nlohmann/json.hpp>

#include <atomic>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "bench_report.h"
#include "cli_checks.h"
#include "cli_lists.h"
#include "commands.h"
#include "odil/report/html_report.h"
#include "odil/trial/trial_config.h"
#include "progress_line.h"
#include "run_output.h"

extern char** environ;

namespace odil::app {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

constexpr const char* kAblateFormat = "odil.bench.ablate";

/// One effect of the realistic world and how to switch it off (docs/reality-gap.md).
struct Effect {
  const char* name;
  const char* what;
  std::function<void(trial::TrialOptions&)> switch_off;
};

const std::vector<Effect>& Effects() {
  static const std::vector<Effect> effects = {
      {"kinematic_errors", "joint zero offsets, link errors",
       [](trial::TrialOptions& o) { o.world.reality.robot.kinematic_errors = false; }},
      {"reading_errors", "encoder quantisation, read noise",
       [](trial::TrialOptions& o) { o.world.reality.robot.reading_errors = false; }},
      {"controller_dynamics", "command dead time, reference lag",
       [](trial::TrialOptions& o) { o.world.reality.robot.controller_dynamics = false; }},
      {"frame_age", "frames show the past",
       [](trial::TrialOptions& o) { o.world.reality.timing.frame_age = false; }},
      {"motion_blur", "blur from camera motion",
       [](trial::TrialOptions& o) { o.world.reality.timing.motion_blur = false; }},
      {"intrinsics_error", "factory intrinsics error",
       [](trial::TrialOptions& o) { o.world.reality.cameras.intrinsics_error = false; }},
      {"exposure_variation", "auto-exposure, white balance",
       [](trial::TrialOptions& o) { o.world.reality.cameras.exposure_variation = false; }},
      {"grasp_play", "handed objects within the pads' play",
       [](trial::TrialOptions& o) { o.world.reality.hands.grasp_play = false; }},
      {"arm_collisions", "the arms are solid to each other",
       [](trial::TrialOptions& o) { o.world.reality.hands.arm_collisions = false; }},
      {"light_colour", "lights of different colours (4dof+, 6dof+)",
       [](trial::TrialOptions& o) { o.world.reality.lighting.light_colour = false; }},
      {"calibration_error", "hand-eye calibration error",
       [](trial::TrialOptions& o) {
         o.world.wrist_calibration_error = {};
         o.world.global_calibration_error = {};
       }},
      {"sensor_noise", "depth and RGB noise",
       [](trial::TrialOptions& o) { o.world.sensor_noise = false; }},
      {"baseline_start", "baselines placed by hand",
       [](trial::TrialOptions& o) {
         o.baseline_start_xy_m = o.baseline_start_tilt_rad = o.baseline_start_yaw_rad = 0.0;
       }},
  };
  return effects;
}

std::string EffectNames() {
  std::string s;
  for (const Effect& e : Effects()) s += (s.empty() ? "" : ", ") + std::string(e.name);
  return s;
}

struct BenchAblateArgs {
  bool quick = false;
  int trials = 0;  // 0: 5, or 1 with --quick.
  std::vector<std::string> tasks, conditions, methods, effects;
  std::uint64_t first_seed = 1;
  int jobs = 0;
  std::string out;
  std::string config;
  bool force = false;
  bool quiet = false;
};

struct Variant {
  std::string name;   // Folder: "realistic", "ideal", "without_frame_age", ...
  std::string label;  // Row label.
  trial::TrialOptions options;
};

std::vector<Variant> Variants(const BenchAblateArgs& args, const trial::TrialOptions& base) {
  std::vector<const Effect*> chosen;
  for (const std::string& name : SplitList(args.effects)) {
    const Effect* found = nullptr;
    for (const Effect& e : Effects()) found = name == e.name ? &e : found;
    if (found == nullptr) {
      throw std::runtime_error("--effects: unknown effect '" + name + "' (known: " + EffectNames() +
                               ")");
    }
    chosen.push_back(found);
  }
  if (chosen.empty()) {
    for (const Effect& e : Effects()) chosen.push_back(&e);
  }
  std::vector<Variant> variants = {{"realistic", "all effects (realistic world)", base}};
  Variant ideal{"ideal", "no effect (ideal world)", base};
  for (const Effect& e : Effects()) e.switch_off(ideal.options);
  for (const Effect* e : chosen) {
    Variant v{std::string("without_") + e->name,
              std::string("without ") + e->name + " (" + e->what + ")", base};
    e->switch_off(v.options);
    variants.push_back(v);
  }
  variants.push_back(ideal);
  return variants;
}

// The running `bench tasks` child, for the handler below (0: none).
std::atomic<pid_t> g_child_pid{0};
std::atomic<bool> g_ablate_stopped{false};
// A SIGINT or SIGTERM sent to this process alone is passed on to the child, which stops its
// trials and ends, resumable; a terminal's Ctrl-C reaches the child itself as well.
extern "C" void OnAblateInterrupt(int) {
  const int saved_errno = errno;
  g_ablate_stopped.store(true);
  const pid_t pid = g_child_pid.load();
  if (pid > 0) kill(pid, SIGTERM);
  errno = saved_errno;
}

// Runs `odil bench tasks ARGS` and waits; returns its exit status (128 + signal if killed).
// A stop asked for meanwhile is passed on to it.
int RunChild(const std::vector<std::string>& args) {
  const std::string exe = fs::read_symlink("/proc/self/exe").string();
  std::vector<char*> argv;
  for (const std::string& a : args) argv.push_back(const_cast<char*>(a.c_str()));
  argv.push_back(nullptr);
  struct sigaction action {};
  action.sa_handler = OnAblateInterrupt;
  sigemptyset(&action.sa_mask);
  struct sigaction previous_int {
  }, previous_term{};
  sigaction(SIGINT, &action, &previous_int);
  sigaction(SIGTERM, &action, &previous_term);
  pid_t pid = 0;
  if (posix_spawn(&pid, exe.c_str(), nullptr, nullptr, argv.data(), environ) != 0) {
    sigaction(SIGINT, &previous_int, nullptr);
    sigaction(SIGTERM, &previous_term, nullptr);
    throw std::runtime_error("cannot start " + exe);
  }
  g_child_pid.store(pid);
  if (g_ablate_stopped.load()) kill(pid, SIGTERM);  // A stop that came before it started.
  // Forgotten before it is reaped (its pid cannot be reused until then), so the handler never
  // signals a stranger.
  siginfo_t ended{};
  while (waitid(P_PID, static_cast<id_t>(pid), &ended, WEXITED | WNOWAIT) < 0 && errno == EINTR) {
  }
  g_child_pid.store(0);
  int status = 0;
  while (waitpid(pid, &status, 0) < 0 && errno == EINTR) {
  }
  sigaction(SIGINT, &previous_int, nullptr);
  sigaction(SIGTERM, &previous_term, nullptr);
  if (WIFSIGNALED(status)) return 128 + WTERMSIG(status);
  return WEXITSTATUS(status);
}

struct MethodScore {
  double success_pct = NAN;
  double error_median_mm = NAN;
  int trials = 0;
};

// o[key] if it is a string, else "".
std::string StringAt(const json& o, const char* key) {
  const auto it = o.find(key);
  if (it == o.end() || !it->is_string()) return "";
  return *it->get_ptr<const std::string*>();
}

// The "Per method" table of a bench tasks folder's results.json, by method label.
std::map<std::string, MethodScore> ReadScores(const fs::path& results) {
  std::ifstream in(results);
  if (!in)
    throw std::runtime_error(results.string() +
                             ": missing (the variant's benchmark did not finish)");
  const json j = json::parse(in, nullptr, /*allow_exceptions=*/false);
  std::map<std::string, MethodScore> scores;
  if (!j.is_object() || !j.contains("tables"))
    throw std::runtime_error(results.string() + ": not a results file");
  for (const json& table : j["tables"]) {
    if (StringAt(table, "title") != "Per method") continue;
    for (const json& row : table["rows"]) {
      MethodScore s;
      const auto number = [&](const char* key) {
        return row.contains(key) && row[key].is_number() ? row[key].get<double>() : NAN;
      };
      s.success_pct = number("success (mean of cells)");
      s.error_median_mm = number("servo error median");
      s.trials = static_cast<int>(std::isfinite(number("trials")) ? number("trials") : 0);
      scores[StringAt(row, "method")] = s;
    }
  }
  return scores;
}

void RunBenchAblate(const BenchAblateArgs& args) {
  const trial::TrialOptions base = LoadConfigOrDefaults(args.config);
  const std::vector<Variant> variants = Variants(args, base);
  const std::vector<std::string> methods =
      args.methods.empty() ? std::vector<std::string>{"odil", "dinobot"} : SplitList(args.methods);
  const fs::path out(args.out);
  std::error_code ec;
  // OUT holds the variants' benchmarks; only an ablation folder (or a new one) is written to,
  // so a user's other data is never touched, whatever --force says.
  if (fs::exists(out, ec)) {
    if (!fs::is_directory(out, ec))
      throw std::runtime_error(args.out + ": exists and is not a folder");
    if (!fs::is_empty(out, ec) && !fs::exists(out / "ablate.json", ec)) {
      throw std::runtime_error(
          args.out + ": a folder that is not an `odil bench ablate` folder; choose another --out");
    }
  }
  fs::create_directories(out / "configs", ec);
  if (ec) throw std::runtime_error(args.out + ": cannot create: " + ec.message());
  WriteJsonFile(out / "ablate.json", {{"format", kAblateFormat}, {"version", 1}});

  std::vector<std::string> argv = {"odil", "bench", "ablate", "--out", args.out};
  if (args.quick) argv.push_back("--quick");
  if (args.trials > 0) argv.insert(argv.end(), {"--trials", std::to_string(args.trials)});
  if (!args.tasks.empty()) argv.insert(argv.end(), {"--tasks", JoinList(SplitList(args.tasks))});
  if (!args.conditions.empty())
    argv.insert(argv.end(), {"--conditions", JoinList(SplitList(args.conditions))});
  if (!args.methods.empty())
    argv.insert(argv.end(), {"--methods", JoinList(SplitList(args.methods))});
  if (!args.effects.empty())
    argv.insert(argv.end(), {"--effects", JoinList(SplitList(args.effects))});
  argv.insert(argv.end(), {"--first-seed", std::to_string(args.first_seed)});
  if (!args.config.empty()) argv.insert(argv.end(), {"--config", args.config});
  const std::string command = ShellJoin(argv);
  std::printf("%s\n", command.c_str());
  std::fflush(stdout);
  const ProgressLine log(args.quiet ? ProgressLine::kQuiet : ProgressLine::kNormal,
                         "[bench ablate] ");
  const int trials = args.trials > 0 ? args.trials : (args.quick ? 1 : 5);
  std::map<std::string, std::map<std::string, MethodScore>> scores;
  for (std::size_t i = 0; i < variants.size(); ++i) {
    const Variant& v = variants[i];
    const fs::path config = out / "configs" / (v.name + ".yaml");
    report::WriteFileAtomically(config, trial::DumpTrialConfig(v.options));
    std::vector<std::string> child = {"odil",
                                      "bench",
                                      "tasks",
                                      "--out",
                                      (out / v.name).string(),
                                      "--config",
                                      config.string(),
                                      "--trials",
                                      std::to_string(trials),
                                      "--first-seed",
                                      std::to_string(args.first_seed),
                                      "--methods",
                                      ""};
    for (const std::string& m : methods) child.back() += (child.back().empty() ? "" : ",") + m;
    if (args.quick) child.push_back("--quick");
    if (!args.tasks.empty())
      child.insert(child.end(), {"--tasks", JoinList(SplitList(args.tasks))});
    if (!args.conditions.empty()) {
      child.insert(child.end(), {"--conditions", JoinList(SplitList(args.conditions))});
    }
    if (args.jobs > 0) child.insert(child.end(), {"--jobs", std::to_string(args.jobs)});
    if (args.force) child.push_back("--force");
    if (args.quiet) child.push_back("--quiet");
    child.push_back("--no-trial-reports");
    log.Line("variant " + std::to_string(i + 1) + "/" + std::to_string(variants.size()) + ": " +
             v.label);
    const int rc = RunChild(child);
    if (g_ablate_stopped.load()) {
      throw std::runtime_error("interrupted (Ctrl-C or SIGTERM) in variant '" + v.name +
                               "'; run the same command again to resume");
    }
    if (rc != 0) {
      throw std::runtime_error("the benchmark of variant '" + v.name + "' stopped (exit " +
                               std::to_string(rc) +
                               "); run the same command again to resume: " + ShellJoin(child));
    }
    scores[v.name] = ReadScores(out / v.name / "results.json");
  }

  std::vector<BenchColumn> columns = {{"world"}};
  for (const std::string& m : methods) {
    const std::string l = MethodLabel(m);
    columns.push_back({l + " success", "%", 1});
    columns.push_back({l + " change", "points", 1});
    columns.push_back({l + " servo error median", "mm", 2});
  }
  BenchTable table("What each effect costs (ablation)", columns);
  for (const Variant& v : variants) {
    std::vector<BenchValue> row = {v.label};
    for (const std::string& m : methods) {
      const std::string l = MethodLabel(m);
      const MethodScore s = scores[v.name][l];
      const MethodScore all = scores["realistic"][l];
      row.push_back(s.success_pct);
      row.push_back(v.name == "realistic" ? BenchValue(std::monostate{})
                                          : BenchValue(s.success_pct - all.success_pct));
      row.push_back(s.error_median_mm);
    }
    table.AddRow(row);
  }
  table.SetCommand(command);
  table.AddNote(std::to_string(trials) + " trials per cell, seeds " +
                std::to_string(args.first_seed) + ".." +
                std::to_string(args.first_seed + trials - 1) +
                "; each row is an `odil bench tasks` run of its own in OUT/<variant>/ (its demos "
                "recorded in that world); change = success minus the realistic world's");
  table.AddNote(
      "Success is the mean over cells (task x condition); servo error is the evaluator's "
      "final TCP error, over the trials that ran the servo");
  table.AddNote("Machine: " + CpuModel() + ", load " + LoadAverage());
  table.SetMeta("trials_per_cell", trials);
  table.SetMeta("first_seed", args.first_seed);
  json variant_list = json::array();
  for (const Variant& v : variants) variant_list.push_back({{"name", v.name}, {"label", v.label}});
  table.SetMeta("variants", variant_list);

  // results.md and results.json beside the variants' folders (OUT is the ablation's own).
  std::string markdown = table.ToMarkdown();
  report::WriteFileAtomically(out / "results.md", "# odil bench ablate\n\n" + markdown);
  WriteJsonFile(
      out / "results.json",
      {{"format", "odil.bench"}, {"version", 1}, {"tables", json::array({table.ToJson()})}});
  std::printf("%s\n", markdown.c_str());
  std::printf("Wrote %s/results.md, results.json\n", args.out.c_str());
}

}  // namespace

void RegisterBenchAblate(CLI::App& bench) {
  auto args = std::make_shared<BenchAblateArgs>();
  CLI::App* cmd = bench.add_subcommand(
      "ablate",
      "What each effect of real hardware costs: `bench tasks` in the realistic world, with each "
      "effect off in turn, and in the ideal world (docs/reality-gap.md)");
  cmd->add_flag("--quick", args->quick, "Condition 4dof only, 1 trial per cell (CI smoke run)");
  cmd->add_option("--trials", args->trials, "Trials per cell, 1-100000 (default 5, 1 with --quick)")
      ->check(CLI::Range(1, 100000));
  cmd->add_option("--tasks", args->tasks, "Comma-separated task names (default: all built-in)");
  cmd->add_option("--conditions", args->conditions,
                  "Comma-separated: 4dof,4dof+,6dof+ (default: all)");
  cmd->add_option("--methods", args->methods, "Comma-separated (default: odil,dinobot)");
  cmd->add_option(
      "--effects", args->effects,
      "Comma-separated effects to switch off one at a time (default: all: " + EffectNames() + ")");
  cmd->add_option("--first-seed", args->first_seed, "Seed of the first trial of each cell")
      ->check(SeedCheck());
  cmd->add_option("--jobs", args->jobs,
                  "Trials run in parallel processes, 1-256 (default: the number of cores)")
      ->check(CLI::Range(1, 256));
  cmd->add_option("--out", args->out, "Ablation folder (resumed if run again)")->required();
  AddConfigOption(*cmd, &args->config)
      ->description(
          "YAML configuration (docs/config.md) of the realistic world the effects are switched off "
          "from");
  cmd->add_flag("--force", args->force,
                "Passed to each variant's `bench tasks` (start a changed variant over)");
  cmd->add_flag("--quiet", args->quiet, "No progress lines (the table is still printed)");
  cmd->callback([args] { RunBenchAblate(*args); });
}

}  // namespace odil::app
