// odil demo: record the one demonstration of a task (the scripted demonstrator in simulation).
// odil run:  one test trial from a demonstration folder: 3-VS, adaptation, replay, evaluation.
// odil tasks: list the built-in tasks.

#include <nlohmann/json.hpp>

#include <atomic>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <stdexcept>

#include "commands.h"
#include "odil/camera/image_io.h"
#include "odil/config/output_dir.h"
#include "odil/demo/demonstration.h"
#include "odil/report/run_report.h"
#include "odil/report/video_writer.h"
#include "odil/tasks/demonstrator.h"
#include "odil/tasks/task_spec.h"
#include "odil/trial/trial.h"
#include "pose_json.h"

namespace odil::app {
namespace {

using nlohmann::json;

std::atomic<bool> g_stop{false};

extern "C" void OnInterrupt(int /*signal*/) { g_stop.store(true); }

/// Ctrl-C stops the run cleanly (robot stopped, results flushed and marked incomplete) instead
/// of killing the process with half-written files; a second Ctrl-C kills it.
class InterruptGuard {
 public:
  InterruptGuard() {
    g_stop.store(false);
    previous_ = std::signal(SIGINT, OnInterrupt);
  }
  ~InterruptGuard() { std::signal(SIGINT, previous_); }
  bool interrupted() const { return g_stop.load(); }

 private:
  void (*previous_)(int) = SIG_DFL;
};

void WriteJson(const std::string& path, const json& j) {
  std::ofstream out(path);
  out << j.dump(2) << "\n";
  if (!out) throw std::runtime_error(path + ": cannot write");
}

double SecondsSince(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

/// Progress on stderr: one line per event, prefixed with the elapsed wall time.
class Progress {
 public:
  explicit Progress(bool quiet) : quiet_(quiet), start_(std::chrono::steady_clock::now()) {}
  void operator()(const std::string& what) const {
    if (!quiet_) std::fprintf(stderr, "[%6.1f s] %s\n", SecondsSince(start_), what.c_str());
  }

 private:
  bool quiet_;
  std::chrono::steady_clock::time_point start_;
};

/// Fails fast (before a long run) if `dir` is a non-empty folder and --force was not given.
void CheckOutput(const std::string& dir, bool force, const char* option) {
  namespace fs = std::filesystem;
  std::error_code ec;
  if (!force && fs::exists(dir, ec) &&
      (!fs::is_directory(dir, ec) || !fs::is_empty(dir, ec))) {
    throw std::runtime_error(std::string(option) + " " + dir +
                             " exists and is not empty (use --force to replace it)");
  }
}

// --- odil demo -----------------------------------------------------------------------------

struct DemoArgs {
  std::string task;
  std::string task_file;
  std::string out;
  std::uint64_t seed = 0;
  bool force = false;
  bool quiet = false;
};

void RunDemo(const DemoArgs& args) {
  if (args.task.empty() == args.task_file.empty()) {
    throw std::runtime_error("give exactly one of --task NAME or --task-file FILE");
  }
  const Progress progress(args.quiet);
  const tasks::TaskSpec task = tasks::LoadTask(args.task.empty() ? args.task_file : args.task);
  CheckOutput(args.out, args.force, "--out");
  progress("task " + task.name + " (" + coordination::ToString(task.paradigm) + "), seed " +
           std::to_string(args.seed));
  sim::WorldOptions world_options;
  world_options.seed = args.seed;
  std::unique_ptr<sim::World> world = tasks::MakeWorld(task, world_options);
  tasks::DemonstratorOptions options;
  options.seed = args.seed;
  progress("demonstrating: bottleneck, captures, script");
  const tasks::DemonstratorResult recorded = tasks::RecordDemonstration(*world, task, options);
  if (!recorded.ok()) {
    throw std::runtime_error("the demonstrator could not perform " + task.name + ": " +
                             recorded.message);
  }
  demo::SaveDemonstration(recorded.demonstration, args.out, args.force);
  const demo::Demonstration& d = recorded.demonstration;
  std::printf("demo of %s written to %s: %.1f s of motion, %zu samples, paradigm %s\n",
              task.name.c_str(), args.out.c_str(), d.trajectory.duration_s(), d.trajectory.size(),
              coordination::ToString(d.plan.paradigm));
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
  std::uint64_t seed = 1;
  std::string condition = "4dof";
  std::string method = "odil";
  bool force = false;
  bool quiet = false;
  bool video = false;
};

json StepsToJson(const servo::ServoRunResult& run) {
  json stages = json::array();
  for (const servo::StageSpan& s : run.stages) {
    stages.push_back({{"stage", servo::ToString(s.stage)},
                      {"t_begin_s", s.t_begin_s},
                      {"t_end_s", s.t_end_s}});
  }
  return stages;
}

void WriteStepLog(const std::string& path, const servo::ServoRunResult& run) {
  std::ofstream out(path);
  out << "t_s,stage,error_translation,error_rotation_rad,wrist_matches,wrist_inliers,"
         "speed_m_s,angular_rad_s,compute_ms,global_ms,wrist_ms,event\n";
  for (const servo::StepRecord& s : run.steps) {
    std::string event = s.event;
    for (char& c : event) {
      if (c == '"') c = '\'';
    }
    char line[512];
    std::snprintf(line, sizeof(line), "%.3f,%s,%.6g,%.6g,%d,%d,%.6g,%.6g,%.3f,%.3f,%.3f,", s.t_s,
                  servo::ToString(s.stage), s.error_translation_m, s.error_rotation_rad,
                  s.wrist_matches, s.wrist_inliers, s.V_RE.head<3>().norm(),
                  s.V_RE.tail<3>().norm(), s.compute_ms, s.global_ms, s.wrist_ms);
    out << line << '"' << event << "\"\n";
  }
  if (!out) throw std::runtime_error(path + ": cannot write");
}

json ComputeStats(const servo::ServoRunResult& run) {
  std::vector<double> ms;
  for (const servo::StepRecord& s : run.steps) ms.push_back(s.compute_ms);
  if (ms.empty()) return json::object();
  std::sort(ms.begin(), ms.end());
  auto q = [&](double p) {
    return ms[std::min(ms.size() - 1, static_cast<std::size_t>(p * static_cast<double>(ms.size())))];
  };
  int over = 0;
  for (double v : ms) over += v > 100.0 ? 1 : 0;
  return {{"steps", ms.size()},          {"median_ms", q(0.5)}, {"p95_ms", q(0.95)},
          {"max_ms", ms.back()},         {"budget_ms", 100.0},  {"steps_over_budget", over}};
}

json ResultToJson(const trial::TrialResult& r, const RunArgs& args, bool complete) {
  json placement = {{"condition", tasks::ToString(r.placement.condition)},
                    {"seed", r.placement.seed},
                    {"yaw_deg", r.placement.yaw_rad * 180.0 / M_PI},
                    {"offset_m", {r.placement.offset_m.x(), r.placement.offset_m.y()}}};
  json phases = json::array();
  for (const coordination::Phase& p : r.phases) {
    phases.push_back({{"arm", robot::ToString(p.arm)},
                      {"primitive", coordination::ToString(p.primitive_kind)},
                      {"kind", coordination::ToString(p.kind)},
                      {"t_begin_s", p.t_begin_s},
                      {"t_end_s", p.t_end_s},
                      {"description", p.description}});
  }
  json measurements = json::array();
  for (const tasks::Measurement& m : r.outcome.measurements) {
    measurements.push_back({{"label", m.label},
                            {"value", m.value},
                            {"threshold", m.threshold},
                            {"unit", m.unit},
                            {"ok", m.ok}});
  }
  json j = {{"format", "odil.run"},
            {"version", 1},
            {"complete", complete},
            {"interrupted", r.interrupted},
            {"task", r.task},
            {"demo", args.demo},
            {"method", trial::ToString(r.method)},
            {"condition", tasks::ToString(r.condition)},
            {"seed", r.seed},
            {"success", r.success},
            {"failure_stage", r.failure_stage},
            {"failure_reason", r.failure_reason},
            {"placement", placement},
            {"servo",
             {{"converged", r.servo.converged},
              {"duration_s", r.servo.duration_s},
              {"stages", StepsToJson(r.servo)},
              {"final_error_mm", 1e3 * r.servo_error_m},
              {"final_error_deg", r.servo_error_rad * 180.0 / M_PI},
              {"dX_RO_error_mm", 1e3 * r.dX_RO_error_m},
              {"dX_RO_error_deg", r.dX_RO_error_rad * 180.0 / M_PI},
              {"compute_time", ComputeStats(r.servo)}}},
            {"adaptation",
             {{"status", coordination::ToString(r.adapt_status)}, {"phases", phases}}},
            {"execution_s", r.execution_s},
            {"evaluation",
             {{"success", r.outcome.success},
              {"reason", r.outcome.reason},
              {"held_s", r.outcome.held_s},
              {"measurements", measurements}}},
            {"wall_s", r.wall_s}};
  if (r.servo.X_RBt) j["servo"]["X_RBt"] = PoseToJson(*r.servo.X_RBt);
  return j;
}

/// Both cameras side by side, one frame per control step, with the stage and time written on it.
bool WriteVideo(const std::string& path, const std::vector<trial::VideoFrame>& frames,
                const Progress& progress) {
  report::VideoWriter writer;
  cv::Mat last_global, last_wrist;
  bool opened = false;
  for (const trial::VideoFrame& f : frames) {
    if (!f.global_rgb.empty()) last_global = f.global_rgb;
    if (!f.wrist_rgb.empty()) last_wrist = f.wrist_rgb;
    char time[32];
    std::snprintf(time, sizeof(time), "t = %.1f s", f.t_s);
    const cv::Mat frame = report::ComposeVideoFrame(last_global, last_wrist, {f.stage, time});
    if (!opened) {
      const report::VideoStatus status = writer.Open(path, frame.cols, frame.rows);
      if (!status.ok) {
        progress("no video: " + status.error);
        return false;
      }
      opened = true;
    }
    const report::VideoStatus status = writer.AddFrame(frame);
    if (!status.ok) {
      progress("no video: " + status.error);
      return false;
    }
  }
  const report::VideoStatus status = writer.Close();
  if (!status.ok) progress("no video: " + status.error);
  return status.ok;
}

void WriteReport(const std::string& path, const demo::Demonstration& demo,
                 const trial::TrialResult& r, const RunArgs& args,
                 const std::vector<report::Link>& links) {
  report::RunReportInputs in;
  in.title = "odil run: " + r.task + " (" + trial::ToString(r.method) + ", " +
             tasks::ToString(r.condition) + ", seed " + std::to_string(r.seed) + ")";
  in.controller = trial::ToString(r.method);
  in.bottleneck_global = {demo.global.frame.rgb, demo.global.mask};
  in.bottleneck_wrist = {demo.wrist.frame.rgb, demo.wrist.mask};
  for (const trial::KeyFrame& k : r.key_frames) {
    if (k.label == "global_final") in.final_global.rgb = k.rgb;
    if (k.label == "wrist_final") in.final_wrist.rgb = k.rgb;
  }
  in.steps = r.servo.steps;
  in.stages = r.servo.stages;
  in.success = r.success;
  in.failure_reason = r.failure_stage.empty() ? r.failure_reason
                                              : r.failure_stage + ": " + r.failure_reason;
  in.final_error_translation_mm = 1e3 * r.servo_error_m;
  in.final_error_rotation_deg = r.servo_error_rad * 180.0 / M_PI;
  in.summary = {{"task", r.task},
                {"demo", args.demo},
                {"method", trial::ToString(r.method)},
                {"condition", tasks::ToString(r.condition)},
                {"seed", std::to_string(r.seed)},
                {"object yaw (deg)", std::to_string(r.placement.yaw_rad * 180.0 / M_PI)},
                {"adaptation", coordination::ToString(r.adapt_status)},
                {"execution (s)", std::to_string(r.execution_s)},
                {"wall time (s)", std::to_string(r.wall_s)}};
  in.links = links;
  report::WriteRunReport(in, path);
}

void RunRun(const RunArgs& args) {
  const Progress progress(args.quiet);
  const demo::Demonstration demo = demo::LoadDemonstration(args.demo);
  const tasks::TaskSpec task = tasks::LoadTask(args.task_file.empty() ? demo.task : args.task_file);
  trial::TrialOptions options;
  options.seed = args.seed;
  options.condition = tasks::ConditionFromString(args.condition);
  options.method = trial::MethodFromString(args.method);
  options.keep_frames = args.video;
  config::OutputDir out(args.out, args.force);
  InterruptGuard interrupt;
  options.stop = &g_stop;
  progress("run " + task.name + " with " + args.method + ", condition " + args.condition +
           ", seed " + std::to_string(args.seed) + " (Ctrl-C stops cleanly)");
  const trial::TrialResult result = trial::RunTrial(demo, task, options, progress);

  const bool complete = !result.interrupted;
  WriteJson(out.Path("result.json"), ResultToJson(result, args, complete));
  WriteStepLog(out.Path("steps.csv"), result.servo);
  camera::WriteRgbPng(out.Path("bottleneck_global.png"), demo.global.frame.rgb);
  camera::WriteRgbPng(out.Path("bottleneck_wrist.png"), demo.wrist.frame.rgb);
  for (const trial::KeyFrame& k : result.key_frames) {
    camera::WriteRgbPng(out.Path(k.label + ".png"), k.rgb);
  }
  std::vector<report::Link> links = {{"result.json", "result.json"}, {"steps.csv", "steps.csv"}};
  if (args.video && !result.video.empty()) {
    if (WriteVideo(out.Path("run.mp4"), result.video, progress)) links.push_back({"video", "run.mp4"});
  }
  WriteReport(out.Path("report.html"), demo, result, args, links);
  out.Commit();
  std::printf("%s: %s%s%s\n", args.out.c_str(),
              result.interrupted ? "INTERRUPTED (result.json marked incomplete)"
                                 : (result.success ? "success" : "failure"),
              result.failure_reason.empty() ? "" : " - ",
              result.failure_reason.empty()
                  ? ""
                  : (result.failure_stage + ": " + result.failure_reason).c_str());
  std::printf("  report: %s/report.html\n", args.out.c_str());
  std::printf("  servo %s in %.1f s, final error %.2f mm / %.3f deg (true, evaluator)\n",
              result.servo.converged ? "converged" : "did not converge", result.servo.duration_s,
              1e3 * result.servo_error_m, result.servo_error_rad * 180.0 / M_PI);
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
    cmd->add_option("--seed", args->seed, "World seed (sensor noise, calibration error)");
    cmd->add_flag("--force", args->force, "Replace an existing --out folder");
    cmd->add_flag("--quiet", args->quiet, "No progress lines");
    cmd->callback([args] { RunDemo(*args); });
  }
  {
    auto args = std::make_shared<RunArgs>();
    CLI::App* cmd = app.add_subcommand(
        "run", "One test trial: place the object anew, 3-VS to the bottleneck, replay, evaluate");
    cmd->add_option("--demo", args->demo, "Demo folder written by `odil demo`")->required();
    cmd->add_option("--out", args->out, "Run folder to write")->required();
    cmd->add_option("--seed", args->seed, "Trial seed (object placement, noise)");
    cmd->add_option("--condition", args->condition, "4dof | 4dof+ | 6dof+");
    cmd->add_option("--method", args->method, "odil | fgr_icp | dinobot | robotap");
    cmd->add_option("--task-file", args->task_file, "Task file (default: the demo's task)");
    cmd->add_flag("--video", args->video, "Also write run.mp4 (both cameras, every step)");
    cmd->add_flag("--force", args->force, "Replace an existing --out folder");
    cmd->add_flag("--quiet", args->quiet, "No progress lines");
    cmd->callback([args] { RunRun(*args); });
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
