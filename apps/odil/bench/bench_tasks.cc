// odil bench tasks: the paper's Table II in simulation (Section IV-B). One demonstration per
// task, then N trials per task x condition x method, every method on the same test placements
// (same seeds), replay and evaluator. docs/bench-tasks.md describes the folder and the tables.
//
// Each trial runs in its own child process (`odil bench tasks --trial ...`, hidden): --jobs of
// them at a time, so that a crash or a hang in one trial is that trial's failure and not the
// benchmark's, and so that trials use both cores without sharing a simulator. Results are one
// folder per trial, written atomically; re-running the same command resumes, and --shard i/n
// runs a deterministic slice whose folders `odil bench tasks-merge` combines.

#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <nlohmann/json.hpp>

#include <algorithm>
#include <array>
#include <atomic>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <memory>
#include <optional>
#include <set>
#include <sstream>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include "bench_folder.h"
#include "bench_report.h"
#include "cli_checks.h"
#include "cli_lists.h"
#include "commands.h"
#include "odil/config/output_dir.h"
#include "odil/config/yaml_node.h"
#include "odil/demo/demonstration.h"
#include "odil/geometry/check.h"
#include "odil/report/html_report.h"
#include "odil/tasks/demonstrator.h"
#include "odil/tasks/task_spec.h"
#include "odil/trial/trial.h"
#include "odil/trial/trial_config.h"
#include "progress_line.h"
#include "run_output.h"

extern char** environ;

namespace odil::app {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;
using Clock = std::chrono::steady_clock;

struct BenchTasksArgs {
  bool quick = false;
  int trials = 0;  // 0: 10, or 2 with --quick.
  std::vector<std::string> tasks;
  std::vector<std::string> conditions;
  std::vector<std::string> methods;
  std::uint64_t first_seed = 1;
  int jobs = 0;
  std::string shard;
  std::string out;
  std::string config;  // --config FILE (docs/config.md); empty: the defaults.
  std::string objects = "printed";  // --objects: printed, or plain (world.plain_task_objects).
  bool force = false;
  bool quiet = false;
  bool verbose = false;
  bool no_trial_reports = false;
  std::string trial;  // Hidden: run this one trial (a child process of the scheduler).
};

/// The options every trial of `m` starts from (then its own method, condition and seed);
/// `source` names the manifest in errors.
trial::TrialOptions TrialOptionsOf(const Manifest& m, const std::string& source) {
  return trial::ParseTrialConfig(m.config, source + " (config)");
}

/// `options` with the per-trial identity reset, so that it compares equal across configs that
/// differ only there (the grid overrides it anyway).
trial::TrialOptions BenchConfig(trial::TrialOptions options) {
  const trial::TrialOptions defaults = trial::DefaultTrialConfig();
  options.method = defaults.method;
  options.condition = defaults.condition;
  options.seed = defaults.seed;
  return options;
}

/// bench.json of the folder `out` (Manifest::Load: a ConfigError naming the file and the key).
/// Folders from before configuration files ran with the built-in defaults: the reader leaves
/// their config empty, and it is filled in here, where odil::trial is at hand.
Manifest LoadManifest(const fs::path& out) {
  Manifest m = Manifest::Load(out / "bench.json");
  if (m.config.empty()) m.config = trial::DumpTrialConfig(BenchConfig(trial::DefaultTrialConfig()));
  return m;
}

// --- Set-up ----------------------------------------------------------------------------------

/// Refuses a name given twice in a list option: each would run every trial twice.
void RefuseRepeats(const std::string& option, const std::vector<std::string>& names) {
  std::set<std::string> seen;
  for (const std::string& name : names) {
    if (!seen.insert(name).second) throw std::runtime_error(option + ": " + name + " given twice");
  }
}

Manifest ManifestFromArgs(const BenchTasksArgs& args) {
  Manifest m;
  std::vector<std::string> tasks = SplitList(args.tasks);
  if (tasks.empty()) tasks = tasks::BuiltinTaskNames();
  if (tasks.empty()) throw std::runtime_error("no tasks: no built-in tasks found and no --tasks");
  std::set<std::string> seen;
  for (const std::string& source : tasks) {
    const tasks::TaskSpec task = tasks::LoadTask(source);  // Names a bad task file.
    if (!seen.insert(task.name).second) throw std::runtime_error("--tasks: " + task.name + " given twice");
    // The name becomes the folder trials/<name>/, which bench.json's reader insists on.
    if (const std::string problem = TaskNameProblem(task.name); !problem.empty()) {
      throw std::runtime_error("--tasks " + source + ": task name '" + task.name + "': " + problem);
    }
    // A task file is recorded by its absolute path: the trial processes, a resume from another
    // folder and a merge must all find the same file.
    std::error_code ec;
    const bool is_file = fs::is_regular_file(source, ec);
    m.tasks.emplace_back(task.name, is_file ? fs::absolute(source).lexically_normal().string() : source);
  }
  m.conditions = SplitList(args.conditions);
  if (m.conditions.empty()) {
    m.conditions = args.quick ? std::vector<std::string>{"4dof"}
                              : std::vector<std::string>{"4dof", "4dof+", "6dof+"};
  }
  for (const std::string& c : m.conditions) (void)tasks::ConditionFromString(c);
  RefuseRepeats("--conditions", m.conditions);
  m.methods = SplitList(args.methods);
  if (m.methods.empty()) m.methods = {"odil", "fgr_icp", "dinobot", "robotap"};
  for (const std::string& method : m.methods) (void)trial::MethodFromString(method);
  RefuseRepeats("--methods", m.methods);
  m.trials = args.trials;
  if (m.trials < 1) throw std::runtime_error("--trials must be at least 1");
  if (m.TrialCount() > kMaxBenchTrials) {
    throw std::runtime_error("--trials " + std::to_string(m.trials) + ": " +
                             std::to_string(m.tasks.size()) + " tasks x " +
                             std::to_string(m.conditions.size()) + " conditions x " +
                             std::to_string(m.methods.size()) + " methods x " +
                             std::to_string(m.trials) + " = " + std::to_string(m.TrialCount()) +
                             " trials; a benchmark has at most " + std::to_string(kMaxBenchTrials));
  }
  m.first_seed = args.first_seed;
  if (m.first_seed >
      std::numeric_limits<std::uint64_t>::max() - static_cast<std::uint64_t>(m.trials - 1)) {
    throw std::runtime_error("--first-seed " + std::to_string(m.first_seed) +
                             ": the last seed of " + std::to_string(m.trials) +
                             " trials would pass 18446744073709551615");
  }
  if (!args.shard.empty()) {
    int i = 0, n = 0;
    char extra = 0;
    if (std::sscanf(args.shard.c_str(), "%d/%d%c", &i, &n, &extra) != 2 || n < 1 || i < 1 ||
        i > n || n > kMaxBenchTrials) {
      throw std::runtime_error("--shard " + args.shard + ": expected i/n with 1 <= i <= n <= " +
                               std::to_string(kMaxBenchTrials) + " (e.g. 2/4)");
    }
    m.shard_index = i;
    m.shard_count = n;
  }
  m.trial_reports = !args.no_trial_reports;
  trial::TrialOptions configured = LoadConfigOrDefaults(args.config);
  // Plain task objects (issue 21) are a setting of the world, so that the demos, every trial
  // and a resume see them through the manifest's config.
  if (args.objects == "plain") configured.world.plain_task_objects = true;
  m.config = trial::DumpTrialConfig(BenchConfig(configured));
  // What this writes, the resume, the trials and the merge read back (bench_folder.h): a refusal
  // here means that reader's lists disagree with the tasks / trial modules, a programmer's bug.
  try {
    (void)Manifest::FromJson(m.ToJson(), "bench.json");
  } catch (const config::ConfigError& e) {
    const std::string why =
        std::string("the manifest of valid arguments does not read back: ") + e.what();
    ODIL_CHECK(false, why.c_str());
  }
  return m;
}

/// Creates or resumes the output folder: a new or empty folder gets the manifest; a folder with
/// the same manifest is resumed; anything else is refused unless --force (then emptied, but
/// never when it holds or lies inside one of `inputs`: the config or a task file).
void PrepareFolder(const fs::path& out, const Manifest& manifest, bool force,
                   const std::vector<fs::path>& inputs, const ProgressLine& log) {
  std::error_code ec;
  const fs::path manifest_path = out / "bench.json";
  if (fs::exists(out, ec) && !fs::is_directory(out, ec)) {
    throw std::runtime_error("--out " + out.string() + " exists and is not a folder");
  }
  if (fs::exists(out, ec) && !fs::is_empty(out, ec)) {
    std::string why;
    if (!fs::exists(manifest_path, ec)) {
      why = "exists, is not empty and is not an `odil bench tasks` folder (no bench.json)";
    } else {
      why = LoadManifest(out).Difference(manifest);
      if (!why.empty()) why = "holds a different benchmark (" + why + ")";
    }
    if (!why.empty() && !force) {
      throw std::runtime_error("--out " + out.string() + " " + why +
                               "; use another folder, or --force to start it over");
    }
    if (!why.empty()) {
      if (const std::string overlap = config::InputOverlap(out, inputs); !overlap.empty()) {
        throw std::runtime_error("--out " + out.string() + " " + why +
                                 "; refusing to empty it with --force: it " + overlap +
                                 " (choose another output folder)");
      }
      log.Line("--force: emptying " + out.string());
      for (const auto& entry : fs::directory_iterator(out)) fs::remove_all(entry.path(), ec);
    } else {
      log.Line("resuming " + out.string());
    }
  }
  fs::create_directories(out / "trials", ec);
  fs::create_directories(out / "logs", ec);
  if (ec) throw std::runtime_error("--out " + out.string() + ": cannot create folders: " + ec.message());
  WriteJsonFile(manifest_path, manifest.ToJson());
  // The configuration as a file of its own, for people and for `odil run --config` (bench.json
  // holds the same text and is what trials and resumes read).
  report::WriteFileAtomically(out / "config.yaml", manifest.config);
}

/// Staging folders a killed child left behind (".seed_3.partial-PID").
void RemoveStaleStaging(const fs::path& out) {
  std::error_code ec;
  std::vector<fs::path> stale;
  for (auto it = fs::recursive_directory_iterator(out / "trials", ec);
       it != fs::recursive_directory_iterator(); it.increment(ec)) {
    const std::string name = it->path().filename().string();
    if (name.rfind('.', 0) == 0 && name.find(".partial-") != std::string::npos) {
      stale.push_back(it->path());
      it.disable_recursion_pending();
    }
  }
  for (const fs::path& p : stale) fs::remove_all(p, ec);
}

/// One demonstration per task, recorded once (seed 0, as `odil demo`) and reused on resume.
/// Returns the tasks whose demonstrator failed, with the reason.
std::map<std::string, std::string> EnsureDemos(const fs::path& out, const Manifest& m,
                                               const ProgressLine& log) {
  std::map<std::string, std::string> failed;
  for (const auto& [name, source] : m.tasks) {
    const fs::path dir = out / "demos" / name;
    std::error_code ec;
    if (fs::exists(dir / "demo.yaml", ec)) {
      try {
        (void)demo::LoadDemonstration(dir);
        log.Line("demo " + name + ": reusing " + dir.string());
        continue;
      } catch (const std::exception& e) {
        log.Line("demo " + name + ": " + e.what() + "; recording it again");
      }
    }
    const auto t0 = Clock::now();
    const tasks::TaskSpec task = tasks::LoadTask(source);
    sim::WorldOptions world_options = TrialOptionsOf(m, (out / "bench.json").string()).world;
    world_options.seed = 0;
    std::unique_ptr<sim::World> world = tasks::MakeWorld(task, world_options);
    const tasks::DemonstratorResult recorded = tasks::RecordDemonstration(*world, task, {});
    if (!recorded.ok()) {
      failed[name] = "the demonstrator could not perform the task: " + recorded.message;
      log.Line("demo " + name + ": FAILED: " + failed[name]);
      continue;
    }
    // As `odil demo` refuses them: a broken simulation or arms that ran into each other.
    const std::string broken =
        !world->physics_problem().empty() ? world->physics_problem() : world->arm_collision();
    if (!broken.empty()) {
      failed[name] = "the demonstration is unusable: " + broken;
      log.Line("demo " + name + ": FAILED: " + failed[name]);
      continue;
    }
    demo::SaveDemonstration(recorded.demonstration, dir, /*force=*/true);
    log.Line("demo " + name + ": recorded in " +
             DurationText(std::chrono::duration<double>(Clock::now() - t0).count()));
  }
  return failed;
}

// --- One trial (the child process) --------------------------------------------------------

void RunOneTrial(const BenchTasksArgs& args) {
  const fs::path out = args.out;
  const Manifest m = LoadManifest(out);
  const TrialId id = TrialId::Parse(args.trial);
  std::string source;
  for (const auto& [name, s] : m.tasks) {
    if (name == id.task) source = s;
  }
  if (source.empty()) throw std::runtime_error("--trial " + args.trial + ": task not in bench.json");
  const fs::path demo_dir = out / "demos" / id.task;
  const demo::Demonstration demo = demo::LoadDemonstration(demo_dir);
  const tasks::TaskSpec task = tasks::LoadTask(source);
  trial::TrialOptions options = TrialOptionsOf(m, (out / "bench.json").string());
  options.seed = id.seed;
  options.condition = tasks::ConditionFromString(id.condition);
  options.method = trial::MethodFromString(id.method);
  const trial::TrialResult result = trial::RunTrial(demo, task, options, [](const std::string& what) {
    std::fprintf(stderr, "  %s\n", what.c_str());
  });
  config::OutputDir dir(out / id.Dir(), /*force=*/true);
  RunFolderOptions folder;
  folder.demo_path = fs::relative(demo_dir, out / id.Dir()).string();
  folder.key_frame_pngs = false;  // The report embeds them; hundreds of PNGs add nothing.
  folder.report_image_width_px = 480;
  folder.links = {{"benchmark index", fs::relative(out / "report.html", out / id.Dir()).string()}};
  // This trial's own config (its method, condition and seed): `odil run --demo demos/TASK
  // --config trials/.../config.yaml` repeats it alone.
  folder.config_yaml = trial::DumpTrialConfig(options);
  if (m.trial_reports) {
    WriteRunFolder(dir.staging(), demo, result, folder);
  } else {
    WriteJsonFile(dir.staging() / "result.json", TrialResultToJson(result, folder.demo_path, true));
    report::WriteFileAtomically(dir.staging() / "config.yaml", folder.config_yaml);
  }
  dir.Commit();
  std::printf("%s: %s\n", id.Key().c_str(), result.success ? "success" : "failure");
}

// --- The scheduler ----------------------------------------------------------------------------

std::atomic<bool> g_interrupted{false};
// The running trials' processes, for the handler: a SIGINT or SIGTERM sent to this process
// alone (a scheduler's `kill PID`, not a terminal's Ctrl-C, which reaches the whole group) is
// passed on to them, so that they stop at once instead of running to their end. One slot per
// job (--jobs is at most kMaxJobs); 0 is a free slot. Lock-free atomics: kill() and atomic
// loads are what a signal handler may use.
constexpr int kMaxJobs = 256;
std::array<std::atomic<pid_t>, kMaxJobs> g_trial_pids{};
static_assert(std::atomic<pid_t>::is_always_lock_free && std::atomic<bool>::is_always_lock_free,
              "the signal handler needs lock-free atomics");
extern "C" void OnBenchInterrupt(int) {
  const int saved_errno = errno;  // kill() may set it under the interrupted code's feet.
  g_interrupted.store(true);
  for (std::atomic<pid_t>& slot : g_trial_pids) {
    const pid_t pid = slot.load();
    if (pid > 0) kill(pid, SIGTERM);
  }
  errno = saved_errno;
}
void KeepTrialPid(pid_t pid) {
  for (std::atomic<pid_t>& slot : g_trial_pids) {
    pid_t free = 0;
    if (slot.compare_exchange_strong(free, pid)) return;
  }
}
void ForgetTrialPid(pid_t pid) {
  for (std::atomic<pid_t>& slot : g_trial_pids) {
    pid_t mine = pid;
    if (slot.compare_exchange_strong(mine, 0)) return;
  }
}

struct Child {
  pid_t pid = -1;
  TrialId id;
  Clock::time_point start;
};

/// Starts `odil bench tasks --out OUT --trial KEY` with its output in the trial's log file.
pid_t SpawnTrial(const fs::path& out, const TrialId& id, bool verbose, int threads_per_child) {
  const std::string exe = fs::read_symlink("/proc/self/exe").string();
  std::vector<std::string> argv_s = {exe, "bench", "tasks", "--out", out.string(), "--trial", id.Key()};
  std::vector<char*> argv;
  for (std::string& s : argv_s) argv.push_back(s.data());
  argv.push_back(nullptr);

  // Each child gets its share of the cores for Mesa's rasterizer and Open3D's OpenMP, unless
  // the user chose: J children with all cores' threads each would oversubscribe the machine.
  std::vector<std::string> env_s;
  for (char** e = environ; *e != nullptr; ++e) env_s.emplace_back(*e);
  auto set_default = [&](const std::string& key, const std::string& value) {
    for (const std::string& e : env_s) {
      if (e.rfind(key + "=", 0) == 0) return;
    }
    env_s.push_back(key + "=" + value);
  };
  set_default("LP_NUM_THREADS", std::to_string(threads_per_child));
  set_default("OMP_NUM_THREADS", std::to_string(threads_per_child));
  std::vector<char*> envp;
  for (std::string& s : env_s) envp.push_back(s.data());
  envp.push_back(nullptr);

  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  const std::string log = (out / id.Log()).string();
  if (!verbose) {
    posix_spawn_file_actions_addopen(&actions, STDOUT_FILENO, log.c_str(),
                                     O_WRONLY | O_CREAT | O_TRUNC, 0644);
    posix_spawn_file_actions_adddup2(&actions, STDOUT_FILENO, STDERR_FILENO);
  }
  pid_t pid = -1;
  const int rc = posix_spawn(&pid, exe.c_str(), &actions, nullptr, argv.data(), envp.data());
  posix_spawn_file_actions_destroy(&actions);
  if (rc != 0) throw std::runtime_error("cannot start a trial process: " + std::string(std::strerror(rc)));
  return pid;
}

std::string LastLine(const fs::path& path) {
  std::ifstream in(path);
  std::string line, last;
  while (std::getline(in, line)) {
    if (!line.empty()) last = line;
  }
  return last;
}

/// A trial whose process died without a result: recorded as that trial's failure (so the table
/// counts it and a resume does not retry it forever; delete the folder to retry).
void RecordCrash(const fs::path& out, const TrialId& id, const std::string& why) {
  config::OutputDir dir(out / id.Dir(), /*force=*/true);
  const json j = {{"format", "odil.run"}, {"version", 1}, {"complete", true},
                  {"interrupted", false}, {"task", id.task}, {"method", id.method},
                  {"condition", id.condition}, {"seed", id.seed}, {"success", false},
                  {"failure_stage", "crash"}, {"failure_reason", why}};
  WriteJsonFile(dir.staging() / "result.json", j);
  dir.Commit();
}

std::string DescribeExit(int status) {
  if (WIFSIGNALED(status)) return "killed by signal " + std::to_string(WTERMSIG(status)) + " (" + strsignal(WTERMSIG(status)) + ")";
  if (WIFEXITED(status)) return "exited with status " + std::to_string(WEXITSTATUS(status));
  return "ended abnormally";
}

struct ScheduleStats {
  int run = 0;        // Trials this invocation ran to a result.
  double wall_s = 0;  // Wall time of the trial phase.
  bool interrupted = false;
};

ScheduleStats RunTrials(const fs::path& out, const std::vector<TrialId>& pending, int jobs,
                        bool verbose, const ProgressLine& progress) {
  ScheduleStats stats;
  struct sigaction action {};
  action.sa_handler = OnBenchInterrupt;
  sigemptyset(&action.sa_mask);
  action.sa_flags = 0;  // No SA_RESTART: waitpid returns on Ctrl-C.
  struct sigaction previous {
  }, previous_term{};
  sigaction(SIGINT, &action, &previous);
  sigaction(SIGTERM, &action, &previous_term);  // A scheduler's stop: the same clean end.
  const unsigned cores = std::max(1u, std::thread::hardware_concurrency());
  const int threads_per_child = std::max(1, static_cast<int>(cores) / jobs);

  const auto start = Clock::now();
  std::map<pid_t, Child> running;
  std::size_t next = 0;
  int done = 0, successes = 0;
  const int total = static_cast<int>(pending.size());
  auto elapsed = [&] { return std::chrono::duration<double>(Clock::now() - start).count(); };
  while (next < pending.size() || !running.empty()) {
    while (!g_interrupted.load() && next < pending.size() && static_cast<int>(running.size()) < jobs) {
      const TrialId& id = pending[next++];
      const pid_t pid = SpawnTrial(out, id, verbose, threads_per_child);
      KeepTrialPid(pid);
      // A stop that came while it was being started found no slot for it.
      if (g_interrupted.load()) kill(pid, SIGTERM);
      running[pid] = {-1, id, Clock::now()};
    }
    // Which child ended, without reaping it: its pid is forgotten while it still cannot be
    // reused, so the handler never signals a stranger.
    siginfo_t ended{};
    if (waitid(P_ALL, 0, &ended, WEXITED | WNOWAIT) < 0) {
      if (errno == EINTR) continue;  // A stop: launch no more, wait for the stopped ones.
      break;
    }
    const pid_t pid = ended.si_pid;
    ForgetTrialPid(pid);
    int status = 0;
    while (waitpid(pid, &status, 0) < 0 && errno == EINTR) {
    }
    auto it = running.find(pid);
    if (it == running.end()) continue;
    const Child child = it->second;
    running.erase(it);
    std::optional<BenchTrialResult> r = DoneResult(out, child.id);
    std::string line;
    if (!r && !g_interrupted.load()) {
      const std::string why = "trial process " + DescribeExit(status) + ": " +
                              LastLine(out / child.id.Log()) + " (log: " + child.id.Log().string() + ")";
      RecordCrash(out, child.id, why);
      r = DoneResult(out, child.id);
    }
    if (!r) continue;  // Interrupted before it finished: a resume runs it again.
    ++done;
    ++stats.run;
    const bool ok = r->success;
    successes += ok ? 1 : 0;
    const double t = elapsed();
    const double eta = done > 0 ? t / done * (total - done) : NAN;
    char buffer[512];
    std::string detail = ok ? "success" : "failure";
    if (!ok) detail += " (" + r->failure_stage + ")";
    std::snprintf(buffer, sizeof(buffer), "%d/%d trials, %d ok, elapsed %s, ETA %s, %.0f trials/h | %s: %s",
                  done, total, successes, DurationText(t).c_str(), DurationText(eta).c_str(),
                  t > 0 ? 3600.0 * done / t : 0.0, child.id.Key().c_str(), detail.c_str());
    progress.Update(buffer);
  }
  progress.Finish();
  sigaction(SIGINT, &previous, nullptr);
  sigaction(SIGTERM, &previous_term, nullptr);
  stats.wall_s = elapsed();
  stats.interrupted = g_interrupted.load();
  return stats;
}

// --- Tables -----------------------------------------------------------------------------------

double Median(std::vector<double> v) { return Percentile(std::move(v), 50.0); }

std::vector<double> Finite(const std::vector<double>& v) {
  std::vector<double> out;
  for (double x : v) {
    if (std::isfinite(x)) out.push_back(x);
  }
  return out;
}

std::string TopReason(const std::map<std::string, int>& reasons) {
  std::string best;
  int n = 0;
  for (const auto& [reason, count] : reasons) {
    if (count > n) {
      best = reason;
      n = count;
    }
  }
  if (best.size() > 90) best = best.substr(0, 87) + "...";
  return best.empty() ? "" : std::to_string(n) + "x " + best;
}

struct Aggregate {
  std::vector<BenchTable> tables;
  json trials = json::array();
  std::map<std::string, Cell> cells;  // task/condition/method.
  int found = 0, expected = 0;
};

// A number at path in a trial's compute_time, NaN where it is missing or not a number (a
// result.json written before a field existed, or edited: the table must not throw).
double ComputeNumber(const json& j, std::initializer_list<const char*> path) {
  const json* at = &j;
  for (const char* key : path) {
    if (!at->is_object()) return std::nan("");
    const auto it = at->find(key);
    if (it == at->end()) return std::nan("");
    at = &*it;
  }
  return at->is_number() ? at->get<double>() : std::nan("");
}

double MaxOf(const std::vector<double>& v) {
  const std::vector<double> f = Finite(v);
  return f.empty() ? std::nan("") : *std::max_element(f.begin(), f.end());
}

// The control loop per method (issue 22): every step against the 100 ms period, the wrist
// estimate's time and rate, the global perception's time. Per trial the results hold
// percentiles, so across trials the table gives the median of the trials' medians and the
// worst trial's p99 and maximum.
BenchTable LoopTable(const Manifest& m, const Aggregate& a, const std::string& command) {
  BenchTable loop("Control loop (step compute time against the 100 ms period)",
                  {{"method"},
                   {"trials"},
                   {"steps"},
                   {"steps over 100 ms"},
                   {"trials with one"},
                   {"step median", "ms", 1},
                   {"step p99, worst trial", "ms", 1},
                   {"step max", "ms", 1},
                   {"wrist median", "ms", 1},
                   {"wrist p99, worst trial", "ms", 1},
                   {"wrist rate", "Hz", 0},
                   {"global median", "ms", 0},
                   {"global max", "ms", 0}});
  for (const std::string& method : m.methods) {
    std::int64_t trials = 0, steps = 0, over = 0, trials_over = 0;
    std::vector<double> median, p99, max, wrist_median, wrist_p99, global_median, global_max;
    for (const auto& [key, c] : a.cells) {
      if (key.substr(key.rfind('/') + 1) != method) continue;
      for (const json& t : c.compute_time) {
        ++trials;
        const double n = ComputeNumber(t, {"steps"});
        const double o = ComputeNumber(t, {"steps_over_budget"});
        steps += std::isfinite(n) ? static_cast<std::int64_t>(n) : 0;
        over += std::isfinite(o) ? static_cast<std::int64_t>(o) : 0;
        trials_over += std::isfinite(o) && o > 0 ? 1 : 0;
        median.push_back(ComputeNumber(t, {"median_ms"}));
        p99.push_back(ComputeNumber(t, {"p99_ms"}));
        max.push_back(ComputeNumber(t, {"max_ms"}));
        wrist_median.push_back(ComputeNumber(t, {"wrist", "median_ms"}));
        wrist_p99.push_back(ComputeNumber(t, {"wrist", "p99_ms"}));
        global_median.push_back(ComputeNumber(t, {"global", "median_ms"}));
        global_max.push_back(ComputeNumber(t, {"global", "max_ms"}));
      }
    }
    if (trials == 0) continue;
    const double wrist_ms = Median(Finite(wrist_median));
    loop.AddRow({MethodLabel(method), trials, steps, over, trials_over, Median(Finite(median)),
                 MaxOf(p99), MaxOf(max), wrist_ms, MaxOf(wrist_p99),
                 std::isfinite(wrist_ms) && wrist_ms > 0.0 ? BenchValue(1e3 / wrist_ms)
                                                           : BenchValue(std::monostate{}),
                 Median(Finite(global_median)), MaxOf(global_max)});
  }
  loop.SetCommand(command);
  loop.AddNote(
      "Wall time of each control step (perception + control law) on this machine: for "
      "reporting, never for decisions. ODIL's global perception runs on a worker thread "
      "and is used servo.global_latency_s after its frame (docs/servo.md, \"The global "
      "camera off the loop\"), so its time is not in the step's; FGR+ICP's is. wrist "
      "rate: 1000 / the median wrist time, the rate one core sustains for the wrist "
      "estimate alone.");
  loop.AddNote("Machine: " + CpuModel() + ", load " + LoadAverage() +
               " (trials in parallel share the cores: run with --jobs 1 on an idle machine for "
               "one core per trial)");
  return loop;
}

Aggregate BuildTables(const fs::path& out, const Manifest& m, const std::vector<TrialId>& ids,
                      const std::map<std::string, std::string>& demo_failures,
                      const std::string& command, const std::string& throughput) {
  Aggregate a;
  a.expected = static_cast<int>(ids.size());
  for (const TrialId& id : ids) {
    const std::optional<BenchTrialResult> r = DoneResult(out, id);
    if (!r) continue;
    ++a.found;
    a.cells[id.task + "/" + id.condition + "/" + id.method].Add(*r);
    const json t = TrialSummaryJson(id, *r);
    a.trials.push_back(t);
  }

  // Table II: success % per task (rows) x condition and method (columns), average last.
  std::vector<BenchColumn> columns = {{"task"}};
  for (const std::string& c : m.conditions) {
    for (const std::string& method : m.methods) columns.push_back({c + " " + MethodLabel(method), "%", 0});
  }
  BenchTable table2("Task success (paper Table II, simulated)", columns);
  std::vector<std::vector<double>> per_column(columns.size());
  for (const auto& [task, source] : m.tasks) {
    std::vector<BenchValue> row = {task};
    std::size_t col = 1;
    for (const std::string& c : m.conditions) {
      for (const std::string& method : m.methods) {
        const auto it = a.cells.find(task + "/" + c + "/" + method);
        if (it == a.cells.end() || it->second.trials == 0) {
          row.push_back(std::monostate{});
        } else {
          const double pct = 100.0 * it->second.successes / it->second.trials;
          row.push_back(pct);
          per_column[col].push_back(pct);
        }
        ++col;
      }
    }
    table2.AddRow(row);
  }
  std::vector<BenchValue> average = {std::string("average")};
  for (std::size_t col = 1; col < columns.size(); ++col) {
    if (per_column[col].empty()) {
      average.push_back(std::monostate{});
    } else {
      double s = 0;
      for (double v : per_column[col]) s += v;
      average.push_back(s / per_column[col].size());
    }
  }
  table2.AddRow(average);
  table2.SetCommand(command);
  table2.AddNote(std::to_string(a.found) + " of " + std::to_string(a.expected) + " trials have results" +
                 (m.shard_count > 1 ? " (shard " + std::to_string(m.shard_index) + "/" +
                                          std::to_string(m.shard_count) + ")" : "") +
                 "; " + std::to_string(m.trials) + " per cell, seeds " + std::to_string(m.first_seed) +
                 ".." + std::to_string(m.first_seed + m.trials - 1) + ", the same for every method");
  for (const auto& [task, why] : demo_failures) table2.AddNote(task + ": no demonstration (" + why + ")");
  if (!throughput.empty()) table2.AddNote(throughput);
  table2.AddNote("Machine: " + CpuModel() + ", load " + LoadAverage());
  table2.SetMeta("trials_per_cell", m.trials);
  table2.SetMeta("first_seed", m.first_seed);
  table2.SetMeta("shard", {{"index", m.shard_index}, {"count", m.shard_count}});

  // Per method, over all its cells.
  BenchTable per_method("Per method",
                        {{"method"}, {"cells"}, {"trials"}, {"success (mean of cells)", "%", 1},
                         {"servo error median", "mm", 2}, {"servo error p90", "mm", 2},
                         {"rotation error median", "deg", 2}, {"trial wall median", "s", 1},
                         {"failures by stage"}});
  for (const std::string& method : m.methods) {
    int cells = 0, trials = 0;
    double pct_sum = 0;
    std::vector<double> mm, deg, wall;
    std::map<std::string, int> stages;
    for (const auto& [key, c] : a.cells) {
      if (key.substr(key.rfind('/') + 1) != method || c.trials == 0) continue;
      ++cells;
      trials += c.trials;
      pct_sum += 100.0 * c.successes / c.trials;
      mm.insert(mm.end(), c.error_mm.begin(), c.error_mm.end());
      deg.insert(deg.end(), c.error_deg.begin(), c.error_deg.end());
      wall.insert(wall.end(), c.wall_s.begin(), c.wall_s.end());
      for (const auto& [s, n] : c.failure_stages) stages[s] += n;
    }
    std::string by_stage;
    for (const auto& [s, n] : stages) by_stage += (by_stage.empty() ? "" : ", ") + s + " " + std::to_string(n);
    mm = Finite(mm);
    deg = Finite(deg);
    wall = Finite(wall);
    per_method.AddRow({MethodLabel(method), static_cast<std::int64_t>(cells),
                       static_cast<std::int64_t>(trials),
                       cells > 0 ? BenchValue(pct_sum / cells) : BenchValue(std::monostate{}),
                       Median(mm), Percentile(mm, 90.0), Median(deg), Median(wall),
                       by_stage.empty() ? std::string("-") : by_stage});
  }
  per_method.SetCommand(command);
  per_method.AddNote("servo error: the evaluator's true TCP error when the servo stopped, against "
                     "the true test bottleneck (every trial, failures included)");

  // Every cell, with where its failures came from.
  BenchTable cells_table("Cells", {{"task"}, {"condition"}, {"method"}, {"trials"}, {"success", "%", 0},
                                   {"servo error median", "mm", 2}, {"rotation median", "deg", 2},
                                   {"wall median", "s", 1}, {"most common failure"}});
  for (const auto& [task, source] : m.tasks) {
    for (const std::string& c : m.conditions) {
      for (const std::string& method : m.methods) {
        const auto it = a.cells.find(task + "/" + c + "/" + method);
        if (it == a.cells.end()) continue;
        const Cell& cell = it->second;
        std::vector<double> mm = cell.error_mm, deg = cell.error_deg;
        mm = Finite(mm);
        deg = Finite(deg);
        cells_table.AddRow({task, c, MethodLabel(method), static_cast<std::int64_t>(cell.trials),
                            100.0 * cell.successes / std::max(1, cell.trials), Median(mm), Median(deg),
                            Median(cell.wall_s), TopReason(cell.failure_reasons)});
      }
    }
  }
  cells_table.SetCommand(command);
  a.tables = {table2, per_method, cells_table, LoopTable(m, a, command)};
  return a;
}

/// report.html: the tables, per task x condition the servo error of every trial per method,
/// and a link to each trial's own report.
void WriteIndex(const fs::path& out, const Manifest& m, const Aggregate& a, const std::string& command) {
  report::HtmlReport html("odil bench tasks");
  html.AddParagraph("Command: " + command);
  for (const BenchTable& t : a.tables) {
    html.AddHeading(t.title());
    html.AddTable(ToHtmlTable(t));
    for (const std::string& note : t.notes()) html.AddParagraph(note);
  }
  for (const auto& [task, source] : m.tasks) {
    for (const std::string& c : m.conditions) {
      report::LinePlot plot;
      plot.title = task + ", " + c + ": final servo error per trial";
      plot.x_label = "seed";
      plot.y_label = "servo error";
      plot.y_unit = "mm";
      plot.markers = true;
      std::vector<report::Link> links;
      for (const std::string& method : m.methods) {
        report::PlotSeries s;
        s.name = MethodLabel(method);
        for (const json& t : a.trials) {
          if (t["task"] != task || t["condition"] != c || t["method"] != method) continue;
          // A crashed trial has no servo error: value(), since operator[] on a const json with a
          // missing key is undefined (it threw a type error and lost the whole report).
          const json error_mm = t.value("servo_error_mm", json());
          const double mm = error_mm.is_number() ? error_mm.get<double>() : NAN;
          s.x.push_back(t["seed"].get<double>());
          s.y.push_back(mm);
          const std::string folder = t["folder"].get<std::string>();
          const bool has_report = m.trial_reports && t["failure_stage"] != "crash";
          links.push_back({MethodLabel(method) + " seed " + std::to_string(t["seed"].get<int>()) +
                               (t["success"].get<bool>() ? ": success" : ": failure (" + t["failure_stage"].get<std::string>() + ")"),
                           folder + (has_report ? "/report.html" : "/result.json")});
        }
        if (!s.x.empty()) plot.series.push_back(s);
      }
      if (links.empty()) continue;
      html.AddHeading(task + ", " + c);
      if (report::HasData(plot)) html.AddPlot(plot);
      html.AddLinks(links);
    }
  }
  html.AddLinks({{"results.md", "results.md"}, {"results.json", "results.json"}, {"bench.json", "bench.json"}});
  html.Write(out / "report.html");
}

void WriteResults(const fs::path& out, const Manifest& m, const Aggregate& a, const std::string& command) {
  std::string markdown;
  json tables = json::array();
  for (const BenchTable& t : a.tables) {
    if (!markdown.empty()) markdown += "\n";
    markdown += t.ToMarkdown();
    tables.push_back(t.ToJson());
  }
  report::WriteFileAtomically(out / "results.md", markdown);
  WriteJsonFile(out / "results.json", {{"format", "odil.bench"}, {"version", 1}, {"tables", tables},
                                       {"manifest", m.ToJson()}, {"trials", a.trials}});
  WriteIndex(out, m, a, command);
}

std::string CommandLine(const BenchTasksArgs& args, const Manifest& m) {
  std::vector<std::string> argv = {"odil", "bench", "tasks"};
  if (args.quick) argv.push_back("--quick");
  std::string tasks, conditions, methods;
  for (const auto& [name, source] : m.tasks) tasks += (tasks.empty() ? "" : ",") + source;
  for (const auto& c : m.conditions) conditions += (conditions.empty() ? "" : ",") + c;
  for (const auto& x : m.methods) methods += (methods.empty() ? "" : ",") + x;
  argv.insert(argv.end(), {"--trials", std::to_string(m.trials), "--tasks", tasks, "--conditions",
                           conditions, "--methods", methods, "--first-seed", std::to_string(m.first_seed)});
  if (m.shard_count > 1) argv.insert(argv.end(), {"--shard", args.shard});
  if (args.jobs > 0) argv.insert(argv.end(), {"--jobs", std::to_string(args.jobs)});
  if (!args.config.empty()) argv.insert(argv.end(), {"--config", args.config});
  if (args.objects != "printed") argv.insert(argv.end(), {"--objects", args.objects});
  argv.insert(argv.end(), {"--out", args.out});
  return ShellJoin(argv);
}

void RunBenchTasks(const BenchTasksArgs& args_in) {
  BenchTasksArgs args = args_in;
  if (!args.trial.empty()) {
    RunOneTrial(args);
    return;
  }
  if (args.trials == 0) args.trials = args.quick ? 2 : 10;
  const Manifest manifest = ManifestFromArgs(args);
  const int jobs = args.jobs > 0 ? args.jobs : static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  const ProgressLine log(args.quiet ? ProgressLine::kQuiet : ProgressLine::kNormal, "[bench tasks] ");
  fs::path out = fs::absolute(args.out);
  if (out.filename().empty()) out = out.parent_path();  // A trailing separator.
  std::error_code ec;
  fs::create_directories(out.parent_path(), ec);
  // Locked before the folder is checked or emptied, so that a second scheduler (or a
  // tasks-merge into it) cannot empty or write the folder a first one is running in.
  const config::FolderLock lock(out, args.out);
  std::vector<fs::path> inputs = {args.config};
  for (const auto& [name, source] : manifest.tasks) {
    if (fs::path(source).is_absolute()) inputs.emplace_back(source);  // A task file, not a name.
  }
  PrepareFolder(out, manifest, args.force, inputs, log);
  RemoveStaleStaging(out);
  const std::string command = CommandLine(args, manifest);
  std::printf("%s\n", command.c_str());
  std::fflush(stdout);

  const std::map<std::string, std::string> demo_failures = EnsureDemos(out, manifest, log);
  const std::vector<TrialId> mine = ShardTrials(manifest);
  std::vector<TrialId> pending;
  for (const TrialId& id : mine) {
    if (demo_failures.count(id.task) == 0 && !DoneResult(out, id)) pending.push_back(id);
  }
  log.Line(std::to_string(mine.size()) + " trials in this " +
           (manifest.shard_count > 1 ? "shard" : "benchmark") + ", " +
           std::to_string(mine.size() - pending.size()) + " already done, " +
           std::to_string(pending.size()) + " to run with " + std::to_string(jobs) + " parallel processes");
  const ScheduleStats stats = RunTrials(out, pending, jobs, args.verbose, log);

  std::string throughput;
  if (stats.run > 0) {
    char b[256];
    std::snprintf(b, sizeof(b), "Throughput: %d trials in %.0f s with %d processes = %.0f trials/hour "
                  "(%.1f s of wall time per trial per process)", stats.run, stats.wall_s, jobs,
                  3600.0 * stats.run / stats.wall_s, stats.wall_s * jobs / stats.run);
    throughput = b;
  }
  const Aggregate a = BuildTables(out, manifest, mine, demo_failures, command, throughput);
  WriteResults(out, manifest, a, command);
  std::printf("\n");
  for (const BenchTable& t : a.tables) std::printf("%s\n", t.ToMarkdown().c_str());
  std::printf("Wrote %s/results.md, results.json, report.html\n", out.string().c_str());
  if (stats.interrupted) {
    throw std::runtime_error("interrupted: " + std::to_string(a.found) + " of " + std::to_string(a.expected) +
                             " trials have results; run the same command again to resume");
  }
}

// --- Merge ------------------------------------------------------------------------------------

struct MergeArgs {
  std::vector<std::string> inputs;
  std::string out;
  bool force = false;
};

void RunMerge(const MergeArgs& args) {
  if (args.inputs.empty()) throw std::runtime_error("give the shard folders to merge");
  std::optional<Manifest> merged;
  std::vector<fs::path> inputs;
  for (const std::string& in : args.inputs) {
    Manifest m = LoadManifest(in);
    m.shard_index = 1;
    m.shard_count = 1;
    if (merged && !merged->Difference(m).empty()) {
      throw std::runtime_error(in + ": a different benchmark than " + args.inputs[0] + " (" +
                               merged->Difference(m) + ")");
    }
    if (!merged) merged = m;
    inputs.push_back(in);
  }
  config::OutputDir out(args.out, args.force,
                        std::vector<fs::path>(args.inputs.begin(), args.inputs.end()));
  const ProgressLine log(ProgressLine::kNormal, "[bench tasks-merge] ");
  std::error_code ec;
  int copied = 0, duplicates = 0;
  for (const fs::path& in : inputs) {
    if (!fs::exists(out.staging() / "demos", ec) && fs::exists(in / "demos", ec)) {
      fs::copy(in / "demos", out.staging() / "demos", fs::copy_options::recursive, ec);
    }
    for (const TrialId& id : AllTrials(*merged)) {
      if (!DoneResult(in, id)) continue;
      if (fs::exists(out.staging() / id.Dir(), ec)) {
        ++duplicates;
        continue;
      }
      fs::create_directories((out.staging() / id.Dir()).parent_path(), ec);
      fs::copy(in / id.Dir(), out.staging() / id.Dir(), fs::copy_options::recursive, ec);
      if (ec) throw std::runtime_error((in / id.Dir()).string() + ": cannot copy: " + ec.message());
      ++copied;
    }
  }
  WriteJsonFile(out.staging() / "bench.json", merged->ToJson());
  report::WriteFileAtomically(out.staging() / "config.yaml", merged->config);
  std::vector<std::string> argv = {"odil", "bench", "tasks-merge", "--out", args.out};
  argv.insert(argv.end(), args.inputs.begin(), args.inputs.end());
  const std::string command = ShellJoin(argv);
  const Aggregate a = BuildTables(out.staging(), *merged, AllTrials(*merged), {}, command, "");
  WriteResults(out.staging(), *merged, a, command);
  out.Commit();
  log.Line("merged " + std::to_string(copied) + " trials from " + std::to_string(inputs.size()) +
           " folders" + (duplicates ? " (" + std::to_string(duplicates) + " duplicates skipped)" : ""));
  for (const BenchTable& t : a.tables) std::printf("%s\n", t.ToMarkdown().c_str());
}

}  // namespace

void RegisterBenchTasks(CLI::App& bench) {
  {
    auto args = std::make_shared<BenchTasksArgs>();
    CLI::App* cmd = bench.add_subcommand(
        "tasks", "Paper Table II in simulation: tasks x conditions x methods, N trials each");
    cmd->add_flag("--quick", args->quick, "Condition 4dof only, 2 trials per cell (CI smoke run)");
    cmd->add_option(
           "--trials", args->trials,
           "Trials per task x condition x method (default 10 as in the paper; 2 with --quick)")
        ->check(CLI::Range(1, 100000));
    cmd->add_option("--tasks", args->tasks, "Comma-separated task names or task files (default: all built-in)");
    cmd->add_option("--conditions", args->conditions, "Comma-separated: 4dof,4dof+,6dof+ (default: all)");
    cmd->add_option("--methods", args->methods, "Comma-separated: odil,fgr_icp,dinobot,robotap (default: all)");
    // Seeds are unsigned: CLI11 would wrap -1 to 2^64 - 1 without the check.
    cmd->add_option("--first-seed", args->first_seed,
                    "Seed of the first trial of each cell (then +1, +2, ...)")
        ->check(SeedCheck());
    cmd->add_option("--jobs", args->jobs,
                    "Trials run in parallel processes, 1-256 (default: the number of cores)")
        ->check(CLI::Range(1, kMaxJobs));
    cmd->add_option("--objects", args->objects,
                    "printed (the objects' own print) or plain: the task objects and their "
                    "look-alikes in one colour, no print (world.plain_task_objects, issue 21)")
        ->check(CLI::IsMember({"printed", "plain"}));
    cmd->add_option("--shard", args->shard, "Run only slice i of n (1-based, e.g. 2/4); merge with tasks-merge");
    cmd->add_option("--out", args->out, "Benchmark folder (resumed if it holds the same benchmark)")->required();
    AddConfigOption(*cmd, &args->config)->description(
        "YAML configuration of every trial and demo (docs/config.md; its trial method, condition "
        "and seed are set by the grid); copied to OUT/config.yaml, and a resume must use the same");
    cmd->add_flag("--force", args->force, "Start over in an --out folder that holds something else");
    cmd->add_flag("--no-trial-reports", args->no_trial_reports, "Write only result.json per trial");
    cmd->add_flag("--quiet", args->quiet, "No progress lines (the tables are still printed)");
    cmd->add_flag("--verbose", args->verbose, "Show every trial's own progress instead of logging it to logs/");
    cmd->add_option("--trial", args->trial, "(internal) run one trial TASK/CONDITION/METHOD/SEED")->group("");
    cmd->callback([args] { RunBenchTasks(*args); });
  }
  {
    auto args = std::make_shared<MergeArgs>();
    CLI::App* cmd = bench.add_subcommand(
        "tasks-merge", "Combine the folders of `odil bench tasks --shard i/n` runs into one table");
    cmd->add_option("inputs", args->inputs, "Shard folders")->required();
    cmd->add_option("--out", args->out, "Merged folder to write")->required();
    cmd->add_flag("--force", args->force, "Replace an existing --out folder");
    cmd->callback([args] { RunMerge(*args); });
  }
}

}  // namespace odil::app
