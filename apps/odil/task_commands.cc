// odil demo: record the one demonstration of a task (the scripted demonstrator in simulation).
// odil run:  one test trial from a demonstration folder: 3-VS, adaptation, replay, evaluation.
// odil tasks: list the built-in tasks.

#include <nlohmann/json.hpp>

#include <atomic>
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <stdexcept>

#include "cli_checks.h"
#include "commands.h"
#include "interrupt_guard.h"
#include "odil/camera/image_io.h"
#include "odil/config/output_dir.h"
#include "odil/demo/demonstration.h"
#include "odil/report/html_report.h"
#include "odil/report/run_report.h"
#include "odil/report/video_writer.h"
#include "odil/tasks/checked_demonstration.h"
#include "odil/tasks/demonstrator.h"
#include "odil/tasks/evaluator.h"
#include "odil/tasks/task_spec.h"
#include "odil/trial/trial.h"
#include "odil/trial/trial_config.h"
#include "progress_line.h"
#include "run_output.h"

namespace odil::app {
namespace {

using nlohmann::json;

ProgressLine::Level LevelOf(bool quiet, bool verbose) {
  return quiet ? ProgressLine::kQuiet : verbose ? ProgressLine::kVerbose : ProgressLine::kNormal;
}

/// Progress on stderr: a line per event, prefixed with the elapsed wall time.
class Progress {
 public:
  Progress(ProgressLine::Level level, const char* prefix) : line_(level, prefix) {}
  // One status line per process: a copy would not know about the other's pending line.
  Progress(const Progress&) = delete;
  Progress& operator=(const Progress&) = delete;
  /// A callable for the trial and the writers that refers to this one.
  std::function<void(const std::string&)> Callback() const {
    return [this](const std::string& what) { (*this)(what); };
  }
  void operator()(const std::string& what) const {
    line_.Line("[" + ElapsedText(line_.elapsed_s()) + "] " + what);
  }
  const ProgressLine& line() const { return line_; }

  static std::string ElapsedText(double s) {
    char b[32];
    std::snprintf(b, sizeof(b), "%6.1f s", s);
    return b;
  }

 private:
  ProgressLine line_;
};

/// `odil run`'s status line from the trial's per-period status: the phase, robot time against
/// its bound (the servo's timeout, the replay's duration), the servo's own error, elapsed wall
/// time and the ETA. The replay's ETA is its remaining robot time at the wall rate measured so
/// far in the replay; the servo's length is not known in advance, so its ETA is a bound (the
/// time to its timeout at the servo's measured rate, "≤"). On a terminal the line is
/// rewritten at most 10 times a second; in a log, a line every 5 s and on every stage change.
/// --verbose adds a line per control period.
class RunStatus {
 public:
  explicit RunStatus(const Progress& progress) : progress_(progress) {}

  void operator()(const trial::TrialStatus& s) {
    using Phase = trial::TrialStatus::Phase;
    const double now_s = progress_.line().elapsed_s();
    const bool new_phase = !started_ || s.phase != phase_;
    if (new_phase) {
      phase_ = s.phase;
      phase_start_wall_s_ = now_s;
      phase_start_robot_s_ = s.t_s;
      started_ = true;
    }
    const bool stage_changed = s.phase == Phase::kServo && s.stage != stage_;
    stage_ = s.stage;
    const std::string text = Text(s, now_s);
    const ProgressLine& line = progress_.line();
    line.Detail("[" + Progress::ElapsedText(now_s) + "] " + text);
    // In a log, --verbose's per-period lines already say it all.
    if (!line.on_terminal() && line.level() == ProgressLine::kVerbose) return;
    const double min_gap_s = line.on_terminal() ? 0.1 : 5.0;
    if (new_phase || stage_changed || now_s - last_update_s_ >= min_gap_s) {
      progress_.line().Update(text);
      last_update_s_ = now_s;
    }
  }

 private:
  std::string Text(const trial::TrialStatus& s, double now_s) const {
    using Phase = trial::TrialStatus::Phase;
    // The wall rate from the phase's first status on (set-up and the first step excluded);
    // unknown ("?") until robot time has advanced.
    const double robot_s = s.t_s - phase_start_robot_s_;
    const double wall_per_robot_s = robot_s > 0.0 ? (now_s - phase_start_wall_s_) / robot_s : -1.0;
    const double eta_s = wall_per_robot_s >= 0.0 ? wall_per_robot_s * (s.bound_s - s.t_s) : -1.0;
    const bool servo_done = s.stage == servo::Stage::kConverged || s.stage == servo::Stage::kFailed;
    char b[256];
    if (s.phase == Phase::kServo) {
      std::snprintf(b, sizeof(b),
                    "servo %-9s t %5.1f/%.0f s  error %6.1f mm %5.2f deg  inliers %3d/%-3d  "
                    "step %4.0f ms  elapsed %s%s%s",
                    servo::ToString(s.stage), s.t_s, s.bound_s, 1e3 * s.error_m,
                    s.error_rad * 180.0 / M_PI, s.wrist_inliers, s.wrist_matches, s.compute_ms,
                    DurationText(now_s).c_str(), servo_done ? "" : "  ETA <= ",
                    servo_done ? "" : DurationText(eta_s).c_str());
    } else {
      const double percent = s.bound_s > 0.0 ? 100.0 * s.t_s / s.bound_s : 100.0;
      std::snprintf(b, sizeof(b), "replay t %5.1f/%.1f s (%3.0f%%)  elapsed %s  ETA %s", s.t_s,
                    s.bound_s, percent, DurationText(now_s).c_str(),
                    DurationText(eta_s).c_str());
    }
    return b;
  }

  const Progress& progress_;
  bool started_ = false;
  trial::TrialStatus::Phase phase_ = trial::TrialStatus::Phase::kServo;
  servo::Stage stage_ = servo::Stage::kStage1;
  double phase_start_wall_s_ = 0.0;
  double phase_start_robot_s_ = 0.0;
  double last_update_s_ = -1e9;
};

// --- odil demo -----------------------------------------------------------------------------

struct DemoArgs {
  std::string task;
  std::string task_file;
  std::string out;
  std::string config;  // Its world section is used (noise, calibration error, render, rates).
  std::uint64_t seed = 0;
  bool force = false;
  bool quiet = false;
  bool keep_failed = false;  // Write a demo whose task predicate failed (for debugging a task).
};

void RunDemo(const DemoArgs& args) {
  if (args.task.empty() == args.task_file.empty()) {
    throw std::runtime_error("give exactly one of --task NAME or --task-file FILE");
  }
  const Progress progress(LevelOf(args.quiet, false), "");
  // From the start: a Ctrl-C while the world is built must not kill the process with the lock
  // and the staging folder left behind (it is honoured at the next check below).
  InterruptGuard interrupt;
  const tasks::TaskSpec task =
      args.task.empty() ? tasks::LoadTaskFile(args.task_file) : tasks::LoadTask(args.task);
  const trial::TrialOptions configured = LoadConfigOrDefaults(args.config);
  auto stop_if_interrupted = [&](const char* when) {
    if (interrupt.interrupted()) {
      throw std::runtime_error("demo of " + task.name + " interrupted (Ctrl-C or SIGTERM) " + when +
                               "; nothing written");
    }
  };
  // The output folder is checked and locked before the demonstration, not after it: a second
  // `odil demo --out D` started meanwhile is refused at once instead of demonstrating for a
  // minute and then finding D taken (or, with --force, replacing the first one's demo).
  config::OutputDir out(args.out, args.force, {args.task_file, args.config});
  progress("task " + task.name + " (" + coordination::ToString(task.paradigm) + "), seed " +
           std::to_string(args.seed));
  // The demo's world seed is --seed (default 0), not the config's trial seed: a test trial
  // must not share the demonstration's calibration-error draws (docs/config.md).
  sim::WorldOptions world_options = configured.world;
  world_options.seed = args.seed;
  world_options.stop =
      &InterruptGuard::flag();  // Honoured between the parts of the world's construction.
  std::unique_ptr<sim::World> world;
  try {
    world = tasks::MakeWorld(task, world_options);
  } catch (const sim::WorldBuildInterrupted&) {
    stop_if_interrupted("while the world was built");
    throw;  // Unreachable: only a set flag throws it.
  }
  stop_if_interrupted("while the world was built");
  tasks::DemonstratorOptions options;
  options.seed = args.seed;
  options.stop = &InterruptGuard::flag();
  // The task's success predicate is evaluated on the demonstration itself, after checking that
  // the simulation held and the arms kept apart (issue 23: a user's own task must say whether
  // its demo did the task before any trial is run). `odil task check` runs the same checks.
  progress(
      "demonstrating: bottleneck, captures, script, then the task's success predicate "
      "(Ctrl-C stops, nothing is written)");
  const tasks::CheckedDemonstration checked = tasks::DemonstrateAndCheck(*world, task, options);
  const tasks::DemonstratorResult& recorded = checked.recorded;
  if (recorded.status == tasks::DemonstratorStatus::kInterrupted) {
    throw std::runtime_error("demo of " + task.name + " " + checked.Why(task.name) +
                             "; nothing written");
  }
  if (!recorded.ok() || checked.broken()) {
    throw std::runtime_error(checked.Why(task.name) + "; nothing written");
  }
  stop_if_interrupted("while the demo was checked");
  const tasks::Outcome& verdict = checked.verdict;
  if (!verdict.success && !args.keep_failed) {
    throw std::runtime_error(checked.Why(task.name) +
                             "; nothing written (--keep-failed writes it anyway)");
  }
  demo::WriteDemonstration(recorded.demonstration, out);
  // What the demo was recorded with (only its world section applies), beside the demo.
  report::WriteFileAtomically(out.staging() / "config.yaml", trial::DumpTrialConfig(configured));
  stop_if_interrupted("while the demo was written");
  out.Commit();
  const demo::Demonstration& d = recorded.demonstration;
  std::printf("demo of %s written to %s: %.1f s of motion, %zu samples, paradigm %s\n",
              task.name.c_str(), args.out.c_str(), d.trajectory.duration_s(), d.trajectory.size(),
              coordination::ToString(d.plan.paradigm));
  const std::string verdict_text =
      verdict.success ? "achieved, held " + std::to_string(verdict.held_s).substr(0, 4) + " s"
                      : "NOT achieved (kept with --keep-failed): " + verdict.reason;
  std::printf("  task predicate on the demo: %s\n", verdict_text.c_str());
  for (int a = 0; a < robot::kNumArms; ++a) {
    for (const coordination::Primitive& p : d.plan.primitives[a]) {
      std::printf("  %-5s %-9s %5.1f - %5.1f s%s\n", robot::ToString(static_cast<robot::Arm>(a)),
                  coordination::ToString(p.kind), p.t_begin_s, p.t_end_s,
                  p.key_poses.empty() ? ""
                                      : (", " + std::to_string(p.key_poses.size()) + " key poses")
                                            .c_str());
    }
  }
}

// --- odil run ------------------------------------------------------------------------------

struct RunArgs {
  std::string demo;
  std::string task_file;
  std::string out;
  std::string config;
  // Override the config's trial section when given on the command line (the *_given flags).
  std::uint64_t seed = 1;
  std::string condition = "4dof";
  std::string method = "odil";
  bool seed_given = false;
  bool condition_given = false;
  bool method_given = false;
  bool force = false;
  bool quiet = false;
  bool verbose = false;
  bool video = false;
  bool frames = false;
  bool record = false;
};

void RunRun(const RunArgs& args) {
  const Progress progress(LevelOf(args.quiet, args.verbose), "");
  // From the start, so that no signal finds the default action once the output folder is
  // locked and staged; the trial honours it in its set-up already.
  InterruptGuard interrupt;
  // Effective settings: the defaults, then --config FILE, then the flags given explicitly. The
  // file is read first so that a bad key fails at once.
  trial::TrialOptions options = LoadConfigOrDefaults(args.config);
  const demo::Demonstration demo = demo::LoadDemonstration(args.demo);
  const tasks::TaskSpec task =
      args.task_file.empty() ? tasks::LoadTask(demo.task) : tasks::LoadTaskFile(args.task_file);
  if (args.seed_given) options.seed = args.seed;
  if (args.condition_given) options.condition = tasks::ConditionFromString(args.condition);
  if (args.method_given) options.method = trial::MethodFromString(args.method);
  options.keep_frames = args.video || args.frames;
  // The demo, the config and the task file are inputs: --force never replaces a folder that
  // holds one (config/output_dir.h).
  config::OutputDir out(args.out, args.force, {args.demo, args.config, args.task_file});
  if (args.record) {
    options.record_dir = out.Path("recording");
    options.record_demo_path = std::filesystem::absolute(args.demo).string();
  }
  options.stop = &InterruptGuard::flag();
  RunStatus status(progress);
  options.on_status = [&status](const trial::TrialStatus& s) { status(s); };
  progress("run " + task.name + " with " + trial::ToString(options.method) + ", condition " +
           tasks::ToString(options.condition) + ", seed " + std::to_string(options.seed) +
           (args.config.empty() ? "" : ", config " + args.config) + " (Ctrl-C stops cleanly)");
  const trial::TrialResult result = trial::RunTrial(demo, task, options, progress.Callback());
  options.on_status = nullptr;  // `status` is about to go; DumpTrialConfig copies options.
  progress.line().Finish();

  RunFolderOptions folder;
  folder.demo_path = args.demo;
  folder.video = args.video;
  folder.frame_pngs = args.frames;
  folder.config_yaml = trial::DumpTrialConfig(options);
  WriteRunFolder(out.staging(), demo, result, folder, progress.Callback());
  out.Commit();
  std::printf("%s: %s%s%s\n", args.out.c_str(),
              result.interrupted ? "INTERRUPTED (result.json marked incomplete)"
                                 : (result.success ? "success" : "failure"),
              result.failure_reason.empty() ? "" : " - ",
              result.failure_reason.empty()
                  ? ""
                  : (result.failure_stage + ": " + result.failure_reason).c_str());
  std::printf("  report: %s/report.html\n", args.out.c_str());
  if (args.record) {
    std::printf("  recording: %s/recording (odil playback --recording %s/recording)\n",
                args.out.c_str(), args.out.c_str());
  }
  if (!result.servo.converged && result.servo.duration_s <= 0.0) {
    std::printf("  servo did not run\n");  // Set-up failed, or the method could not start.
  } else {
    std::printf("  servo %s in %.1f s, final error %.2f mm / %.3f deg (true, evaluator)\n",
                result.servo.converged ? "converged" : "did not converge", result.servo.duration_s,
                1e3 * result.servo_error_m, result.servo_error_rad * 180.0 / M_PI);
  }
  if (result.interrupted) throw std::runtime_error("interrupted");
}

}  // namespace

void RegisterTaskCommands(CLI::App& app) {
  {
    auto args = std::make_shared<DemoArgs>();
    CLI::App* cmd = app.add_subcommand(
        "demo", "Record the one demonstration of a task (scripted demonstrator in simulation)");
    cmd->add_option("--task", args->task, "Built-in task name (see `odil tasks`)");
    cmd->add_option("--task-file", args->task_file, "A task file (docs/tasks.md)");
    cmd->add_option("--out", args->out, "Demo folder to write (docs/demo-format.md)")->required();
    // Seeds are unsigned: CLI11 would wrap -1 to 2^64 - 1 without the check.
    cmd->add_option("--seed", args->seed, "World seed (sensor noise, calibration error)")
        ->check(SeedCheck());
    AddConfigOption(*cmd, &args->config)->description(
        "YAML configuration (docs/config.md): its world section (noise, calibration error, "
        "render) is used");
    cmd->add_flag("--force", args->force, "Replace an existing --out folder");
    cmd->add_flag("--quiet", args->quiet, "No progress lines");
    cmd->add_flag("--keep-failed", args->keep_failed,
                  "Write the demo even if the task's success predicate fails on it");
    cmd->callback([args] { RunDemo(*args); });
  }
  {
    auto args = std::make_shared<RunArgs>();
    CLI::App* cmd = app.add_subcommand(
        "run", "One test trial: place the object anew, 3-VS to the bottleneck, replay, evaluate");
    cmd->add_option("--demo", args->demo, "Demo folder written by `odil demo`")->required();
    cmd->add_option("--out", args->out, "Run folder to write")->required();
    AddConfigOption(*cmd, &args->config)->description(
        "YAML configuration (docs/config.md); RUN/config.yaml of an earlier run repeats it "
        "exactly; --seed, --condition, --method override its trial section");
    CLI::Option* seed =
        cmd->add_option("--seed", args->seed, "Trial seed (object placement, noise; default 1)")
            ->check(SeedCheck());
    CLI::Option* condition =
        cmd->add_option("--condition", args->condition, "4dof | 4dof+ | 6dof+ (default 4dof)");
    CLI::Option* method = cmd->add_option("--method", args->method,
                                          "odil | fgr_icp | dinobot | robotap (default odil)");
    cmd->add_option("--task-file", args->task_file, "Task file (default: the demo's task)");
    cmd->add_flag("--video", args->video, "Also write run.mp4 (both cameras: every servo step, then the replay every 0.5 s)");
    cmd->add_flag("--frames", args->frames,
                  "Also write the video's frames as PNG files, OUT/frames/0000.png, ...");
    cmd->add_flag("--record", args->record,
                  "Also record the servo's frames, joint states and commands into OUT/recording "
                  "for `odil playback` (docs/playback.md; ~2 MB per step)");
    cmd->add_flag("--force", args->force, "Replace an existing --out folder");
    cmd->add_flag("--quiet", args->quiet, "No progress lines or status line");
    cmd->add_flag("--verbose", args->verbose,
                  "Also a line per control period (stage, error, inliers, compute time)");
    cmd->callback([args, seed, condition, method] {
      args->seed_given = seed->count() > 0;
      args->condition_given = condition->count() > 0;
      args->method_given = method->count() > 0;
      RunRun(*args);
    });
  }
  {
    CLI::App* cmd = app.add_subcommand("tasks", "List the built-in tasks");
    cmd->callback([] {
      for (const std::string& name : tasks::BuiltinTaskNames()) {
        const tasks::TaskSpec task = tasks::LoadTask(name);
        std::printf("%-16s %-14s %s\n", name.c_str(), coordination::ToString(task.paradigm),
                    task.description.c_str());
      }
    });
  }
}

}  // namespace odil::app
