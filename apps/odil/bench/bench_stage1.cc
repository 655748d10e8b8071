// odil bench stage1: stage one of 3-VS alone (segmentation + candidate registration + Eq. 2) on
// the first global frame of the `bench tasks` trial scenes, scored against ground truth. It says
// how often the prior the servo would get is right, wrong or refused, and what the gates
// (fitness, inlier RMSE, colour NCC) measured on right and on wrong candidates, so the
// registration's thresholds can be chosen on numbers (docs/bench-stage1.md).
//
// Evaluator code: it reads the simulator's ground truth (object poses, the rendered object ids)
// to score the estimates; the estimators themselves see only the frame and the demo.

#include <nlohmann/json.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "bench_report.h"
#include "cli_checks.h"
#include "cli_lists.h"
#include "commands.h"
#include "interrupt_guard.h"
#include "odil/camera/intrinsics.h"
#include "odil/config/output_dir.h"
#include "odil/demo/demonstration.h"
#include "odil/perception/global_registration.h"
#include "odil/perception/segmenter.h"
#include "odil/tasks/demonstrator.h"
#include "odil/tasks/task_spec.h"
#include "odil/tasks/test_placement.h"
#include "odil/trial/trial.h"
#include "odil/trial/trial_config.h"
#include "progress_line.h"

namespace odil::app {
namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;
using geometry::Pose;
using nlohmann::json;

struct BenchStage1Args {
  bool quick = false;
  int trials = 0;  // 0: 10, or 2 with --quick.
  std::vector<std::string> tasks;
  std::vector<std::string> conditions;
  std::uint64_t first_seed = 1;
  std::string demos;  // A folder of demos/<task> (e.g. a `bench tasks` folder's demos/).
  double right_mm = 20.0;
  double right_deg = 15.0;
  std::string out;
  bool force = false;
  bool quiet = false;
  std::string config;
};

/// One mask registered against the demo object: what the gates measured and, from ground truth,
/// whether its pose (through Eq. 2) would have been a right prior.
struct CandidateScore {
  std::string kind;           // "best" or "alternative k".
  double on_object = 0.0;     // Share of the mask's pixels on the task object (ground truth).
  perception::RegistrationStatus status = perception::RegistrationStatus::kInvalidInput;
  std::string message;
  double fitness = 0.0, rmse_mm = 0.0, ncc = 0.0;
  double depth_agreement = 0.0, depth_visible = 0.0;  // Against the live depth image.
  double error_mm = NAN, error_deg = NAN;  // Of its prior against the true test bottleneck.
  bool right = false;
};

/// What stage one gave the servo on one trial scene.
struct SceneScore {
  std::string task, condition;
  std::uint64_t seed = 0;
  std::string segmentation;  // "ok" or the segmenter's message.
  bool accepted = false;     // RegisterCandidates accepted a prior.
  double error_mm = NAN, error_deg = NAN;  // Of the accepted prior.
  bool right = false;                      // Accepted and within the bounds.
  bool any_candidate_right = false;        // Some candidate's pose was right (accepted or not).
  double visible_fraction = 0.0;  // Task-object pixels now / in the demo's frame.
  std::string message;            // The refusal, if refused.
  json segmenter_candidates = json::array();  // Every cluster's scores, and what it is.
  double ms = 0.0;                // Segmentation + candidate registration.
  std::vector<CandidateScore> candidates;
};

double MaskShareOn(const cv::Mat& mask, const cv::Mat& object_ids, int object) {
  int in = 0, on = 0;
  for (int v = 0; v < mask.rows; ++v) {
    const unsigned char* m = mask.ptr<unsigned char>(v);
    const int* ids = object_ids.ptr<int>(v);
    for (int u = 0; u < mask.cols; ++u) {
      if (m[u] == 0) continue;
      ++in;
      if (ids[u] == object) ++on;
    }
  }
  return in == 0 ? 0.0 : static_cast<double>(on) / in;
}

int PixelsOf(const cv::Mat& object_ids, int object) {
  int n = 0;
  for (int v = 0; v < object_ids.rows; ++v) {
    const int* ids = object_ids.ptr<int>(v);
    for (int u = 0; u < object_ids.cols; ++u) n += ids[u] == object ? 1 : 0;
  }
  return n;
}

/// The demonstration of `task_name`, recorded (seed 0, as `odil demo` and `bench tasks`) into
/// the output's demos/ folder.
demo::Demonstration DemoFor(const std::string& task_name, const trial::TrialOptions& options,
                            const config::OutputDir& out, const ProgressLine& log) {
  const auto t0 = Clock::now();
  const tasks::TaskSpec task = tasks::LoadTask(task_name);
  sim::WorldOptions world_options = options.world;
  world_options.seed = 0;
  std::unique_ptr<sim::World> world = tasks::MakeWorld(task, world_options);
  tasks::DemonstratorOptions demonstrator;
  demonstrator.stop = world_options.stop;  // The command's Ctrl-C, if any.
  const tasks::DemonstratorResult recorded = tasks::RecordDemonstration(*world, task, demonstrator);
  if (recorded.status == tasks::DemonstratorStatus::kInterrupted) {
    throw std::runtime_error("bench stage1 interrupted (Ctrl-C or SIGTERM) while the demo of " +
                             task_name + " was recorded; nothing written");
  }
  if (!recorded.ok()) {
    throw std::runtime_error("demo " + task_name +
                             ": the demonstrator could not perform the task: " + recorded.message);
  }
  demo::SaveDemonstration(recorded.demonstration, out.staging() / "demos" / task_name, true);
  log.Line("demo " + task_name + ": recorded in " +
           std::to_string(std::chrono::duration<double>(Clock::now() - t0).count()).substr(0, 4) +
           " s");
  return recorded.demonstration;
}

SceneScore ScoreScene(const demo::Demonstration& demo, const tasks::TaskSpec& task,
                      tasks::Condition condition, std::uint64_t seed,
                      const trial::TrialOptions& options, perception::ClusterSegmenter& segmenter,
                      const perception::GlobalRegistration& registration, int demo_pixels,
                      const BenchStage1Args& args) {
  SceneScore s;
  s.task = task.name;
  s.condition = tasks::ToString(condition);
  s.seed = seed;
  // The trial's set-up, as trial::RunTrial does it (same seed, same placement, same world).
  sim::WorldOptions world_options = options.world;
  world_options.seed = seed;
  tasks::TestPlacement placement = tasks::SampleTestPlacement(task, condition, seed);
  Pose X_RO_demo;
  std::unique_ptr<sim::World> world =
      tasks::MakeTestWorld(task, &placement, world_options, &X_RO_demo);
  // The true demo bottleneck: the robot's kinematic errors put demo.X_RB (FK of the readings)
  // about a millimetre off (reality.robot), as in trial::RunTrial.
  const Pose X_RB_true =
      world->TrueTcpPoseAtReading(task.servo_arm, demo.bottleneck_state.q(task.servo_arm));
  const Pose X_RBt_true =
      tasks::TrueTestBottleneck(X_RO_demo, world->ObjectPose(task.task_object), X_RB_true);
  const sim::Capture capture = world->CaptureCamera(0, /*with_labels=*/true);
  const int object = static_cast<int>(world->scene().FindObject(task.task_object).value());
  s.visible_fraction =
      demo_pixels > 0 ? static_cast<double>(PixelsOf(capture.object_ids, object)) / demo_pixels
                      : 0.0;
  const Pose X_RCg = world->calibrated_extrinsics(0);

  auto score = [&](const std::string& kind, const cv::Mat& mask) {
    CandidateScore c;
    c.kind = kind;
    c.on_object = MaskShareOn(mask, capture.object_ids, object);
    const perception::RegistrationResult r = registration.Register(capture.frame, mask);
    c.status = r.status;
    c.message = r.message;
    c.fitness = r.fitness;
    c.rmse_mm = 1e3 * r.inlier_rmse_m;
    c.ncc = r.color_ncc;
    c.depth_agreement = r.depth_agreement;
    c.depth_visible = r.visible_fraction;
    if (!r.hypotheses.empty()) {
      const Pose prior = perception::BottleneckPriorFromGlobal(X_RCg, r.dX_CgO, demo.X_RB);
      c.error_mm = 1e3 * geometry::TranslationDistance(prior, X_RBt_true);
      c.error_deg = geometry::RotationDistance(prior, X_RBt_true) * 180.0 / M_PI;
      c.right = c.error_mm <= args.right_mm && c.error_deg <= args.right_deg;
    }
    s.any_candidate_right = s.any_candidate_right || c.right;
    s.candidates.push_back(c);
  };

  const auto t0 = Clock::now();
  const perception::SegmentationResult segmentation = segmenter.Segment(capture.frame);
  perception::RegistrationResult chosen;
  if (segmentation.ok()) {
    s.segmentation = "ok";
    chosen = perception::RegisterCandidates(registration, capture.frame, segmentation);
  } else {
    s.segmentation = segmentation.message;
  }
  s.ms = std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
  for (std::size_t i = 0; i < segmentation.candidates.size(); ++i) {
    const perception::ClusterCandidate& c = segmentation.candidates[i];
    // What the cluster is: the object under its centroid (the evaluator's labels).
    const Eigen::Vector2d uv = camera::Project(capture.frame.intrinsics, c.centroid_C);
    const int u = static_cast<int>(std::lround(uv.x())), v = static_cast<int>(std::lround(uv.y()));
    int id = -1;
    if (u >= 0 && v >= 0 && u < capture.object_ids.cols && v < capture.object_ids.rows) {
      id = capture.object_ids.at<int>(v, u);
    }
    s.segmenter_candidates.push_back(
        {{"index", i},
         {"object", id < 0 ? std::string("-") : world->scene().objects[id].name},
         {"best", static_cast<int>(i) == segmentation.best_candidate},
         {"parent", c.parent},
         {"points", c.num_points},
         {"score", c.score},
         {"color", c.color_similarity},
         {"size", c.size_similarity},
         {"shape", c.shape_similarity},
         {"height_mm", 1e3 * c.height_m},
         {"extents_mm", {1e3 * c.major_extent_m, 1e3 * c.minor_extent_m}},
         {"support_tilt_deg", c.support_tilt_rad * 180.0 / M_PI},
         {"passed_gates", c.passed_gates},
         {"rejected_by", c.rejected_by}});
  }
  if (!segmentation.ok()) {
    s.message = "segmentation: " + segmentation.message;
    return s;
  }
  // Each candidate alone (the evaluator's view: which of them were right, and their gates).
  score("best", segmentation.mask);
  for (std::size_t k = 0; k < segmentation.alternatives.size(); ++k) {
    score("alternative " + std::to_string(k + 1), segmentation.alternatives[k].mask);
  }
  s.accepted = chosen.ok();
  if (s.accepted) {
    const Pose prior = perception::BottleneckPriorFromGlobal(X_RCg, chosen.dX_CgO, demo.X_RB);
    s.error_mm = 1e3 * geometry::TranslationDistance(prior, X_RBt_true);
    s.error_deg = geometry::RotationDistance(prior, X_RBt_true) * 180.0 / M_PI;
    s.right = s.error_mm <= args.right_mm && s.error_deg <= args.right_deg;
  } else {
    s.message = "registration: " + chosen.message;
  }
  return s;
}

json ToJson(const SceneScore& s) {
  json candidates = json::array();
  for (const CandidateScore& c : s.candidates) {
    candidates.push_back({{"kind", c.kind},
                          {"on_task_object", c.on_object},
                          {"status", perception::ToString(c.status)},
                          {"message", c.message},
                          {"fitness", c.fitness},
                          {"inlier_rmse_mm", c.rmse_mm},
                          {"color_ncc", c.ncc},
                          {"depth_agreement", c.depth_agreement},
                          {"depth_visible_fraction", c.depth_visible},
                          {"prior_error_mm", std::isfinite(c.error_mm) ? json(c.error_mm) : json()},
                          {"prior_error_deg", std::isfinite(c.error_deg) ? json(c.error_deg) : json()},
                          {"right", c.right}});
  }
  return {{"task", s.task},
          {"condition", s.condition},
          {"seed", s.seed},
          {"segmentation", s.segmentation},
          {"accepted", s.accepted},
          {"right", s.right},
          {"any_candidate_right", s.any_candidate_right},
          {"prior_error_mm", std::isfinite(s.error_mm) ? json(s.error_mm) : json()},
          {"prior_error_deg", std::isfinite(s.error_deg) ? json(s.error_deg) : json()},
          {"visible_fraction", s.visible_fraction},
          {"message", s.message},
          {"stage1_ms", s.ms},
          {"candidates", candidates},
          {"segmenter_candidates", s.segmenter_candidates}};
}

double Share(int n, int of) { return of == 0 ? NAN : 100.0 * n / of; }

BenchTable OutcomeTable(const std::vector<SceneScore>& scores, const std::string& command,
                        const BenchStage1Args& args) {
  BenchTable table("Stage one on the trial scenes (global camera, first frame)",
                   {{"task"},
                    {"condition"},
                    {"scenes"},
                    {"right prior", "%", 0},
                    {"wrong prior", "%", 0},
                    {"refused, a candidate right", "%", 0},
                    {"refused, none right", "%", 0},
                    {"segmentation refused", "%", 0},
                    {"prior error median", "mm", 1},
                    {"prior error median", "deg", 2},
                    {"visible median", "%", 0},
                    {"stage 1 median", "ms", 0}});
  table.SetCommand(command);
  std::map<std::pair<std::string, std::string>, std::vector<const SceneScore*>> cells;
  for (const SceneScore& s : scores) cells[{s.task, s.condition}].push_back(&s);
  int total = 0, total_right = 0;
  for (const auto& [key, list] : cells) {
    int right = 0, wrong = 0, refused_right = 0, refused_none = 0, seg = 0;
    std::vector<double> mm, deg, visible, ms;
    for (const SceneScore* s : list) {
      if (s->segmentation != "ok") {
        ++seg;
      } else if (s->accepted) {
        (s->right ? right : wrong)++;
        mm.push_back(s->error_mm);
        deg.push_back(s->error_deg);
      } else {
        (s->any_candidate_right ? refused_right : refused_none)++;
      }
      visible.push_back(100.0 * s->visible_fraction);
      ms.push_back(s->ms);
    }
    const int n = static_cast<int>(list.size());
    total += n;
    total_right += right;
    table.AddRow({key.first, key.second, static_cast<std::int64_t>(n), Share(right, n),
                  Share(wrong, n), Share(refused_right, n), Share(refused_none, n), Share(seg, n),
                  Percentile(mm, 50.0), Percentile(deg, 50.0), Percentile(visible, 50.0),
                  Percentile(ms, 50.0)});
  }
  char buffer[400];
  std::snprintf(buffer, sizeof(buffer),
                "right: the accepted prior (Eq. 2 with the calibrated X_RCg) within %.0f mm and "
                "%.0f deg of the true test bottleneck; %d of %d scenes right (%.1f %%)",
                args.right_mm, args.right_deg, total_right, total, Share(total_right, total));
  table.AddNote(buffer);
  table.AddNote(
      "refused, a candidate right: every candidate refused by the gates, though one of them "
      "(best mask or an alternative) registered within the bounds: a gate too strict there");
  table.AddNote("visible: task-object pixels in the frame / in the demo's frame (occlusion, tilt)");
  return table;
}

/// Gate values of every registered candidate, split by whether its pose was right: where the
/// thresholds (min_fitness, max_inlier_rmse_m, min_color_ncc) fall between the two.
BenchTable GateTable(const std::vector<SceneScore>& scores, const std::string& command,
                     const trial::TrialOptions& options) {
  BenchTable table("Registration gates on right and wrong candidates",
                   {{"candidates"},
                    {"condition"},
                    {"n"},
                    {"refused", "%", 0},
                    {"fitness p10"},
                    {"fitness median"},
                    {"rmse median", "mm", 2},
                    {"rmse p90", "mm", 2},
                    {"ncc p10"},
                    {"ncc median"}});
  table.SetCommand(command);
  for (const bool right : {true, false}) {
    for (const std::string condition : {"4dof", "4dof+", "6dof+", "all"}) {
      std::vector<double> fitness, rmse, ncc;
      int refused = 0;
      for (const SceneScore& s : scores) {
        if (condition != "all" && s.condition != condition) continue;
        for (const CandidateScore& c : s.candidates) {
          if (c.right != right || !std::isfinite(c.error_mm)) continue;
          fitness.push_back(c.fitness);
          rmse.push_back(c.rmse_mm);
          ncc.push_back(c.ncc);
          refused += c.status == perception::RegistrationStatus::kOk ? 0 : 1;
        }
      }
      if (fitness.empty()) continue;
      const int n = static_cast<int>(fitness.size());
      table.AddRow({std::string(right ? "right" : "wrong"), condition, static_cast<std::int64_t>(n),
                    Share(refused, n), Percentile(fitness, 10.0), Percentile(fitness, 50.0),
                    Percentile(rmse, 50.0), Percentile(rmse, 90.0), Percentile(ncc, 10.0),
                    Percentile(ncc, 50.0)});
    }
  }
  const perception::GlobalRegistrationOptions& r = options.servo.registration;
  char buffer[300];
  std::snprintf(buffer, sizeof(buffer),
                "gates in use: min_fitness %.2f, max_inlier_rmse_m %.4f, min_color_ncc %.2f "
                "(servo.registration.*)",
                r.min_fitness, r.max_inlier_rmse_m, r.min_color_ncc);
  table.AddNote(buffer);
  table.AddNote("a candidate is every mask registered: the segmenter's best and its alternatives");
  return table;
}

void Run(const BenchStage1Args& args) {
  // Ctrl-C or SIGTERM: checked before each scene and inside each world's construction; the
  // output folder's staging and lock go with the exception (nothing written).
  const InterruptGuard interrupt;
  trial::TrialOptions options = LoadConfigOrDefaults(args.config);
  options.world.stop = &InterruptGuard::flag();
  const int trials = args.trials > 0 ? args.trials : (args.quick ? 2 : 10);
  std::vector<std::string> task_names = SplitList(args.tasks);
  if (task_names.empty()) task_names = tasks::BuiltinTaskNames();
  std::vector<std::string> condition_names = SplitList(args.conditions);
  if (condition_names.empty()) condition_names = {"4dof", "4dof+", "6dof+"};
  std::vector<tasks::Condition> conditions;
  for (const std::string& c : condition_names) conditions.push_back(tasks::ConditionFromString(c));
  std::vector<tasks::TaskSpec> specs;
  for (const std::string& t : task_names) specs.push_back(tasks::LoadTask(t));

  auto joined = [](const std::vector<std::string>& items) {
    std::string text;
    for (const std::string& item : items) text += (text.empty() ? "" : ",") + item;
    return text;
  };
  std::vector<std::string> argv = {"odil", "bench", "stage1", "--trials", std::to_string(trials)};
  if (!args.tasks.empty()) argv.insert(argv.end(), {"--tasks", joined(task_names)});
  if (!args.conditions.empty()) argv.insert(argv.end(), {"--conditions", joined(condition_names)});
  argv.insert(argv.end(), {"--first-seed", std::to_string(args.first_seed)});
  if (!args.demos.empty()) argv.insert(argv.end(), {"--demos", args.demos});
  if (!args.config.empty()) argv.insert(argv.end(), {"--config", args.config});
  argv.insert(argv.end(), {"--out", args.out});
  const std::string command = ShellJoin(argv);

  // Given demos are loaded first: a missing or corrupt one is refused before any folder exists.
  std::map<std::string, demo::Demonstration> given_demos;
  if (!args.demos.empty()) {
    for (const tasks::TaskSpec& task : specs) {
      given_demos.emplace(task.name, demo::LoadDemonstration(fs::path(args.demos) / task.name));
    }
  }
  // Before the run: fail fast on user data (and never replace a folder holding an input).
  config::OutputDir out(args.out, args.force, {args.demos, args.config});
  const ProgressLine log(args.quiet ? ProgressLine::kQuiet : ProgressLine::kNormal,
                         "[bench stage1] ");
  log.Line(command);
  const std::string load_before = LoadAverage();
  const auto start = Clock::now();
  std::vector<SceneScore> scores;
  const int total = static_cast<int>(specs.size() * conditions.size()) * trials;
  for (const tasks::TaskSpec& task : specs) {
    StopIfInterrupted(interrupt, "bench stage1", scores.size(), static_cast<std::size_t>(total));
    std::optional<demo::Demonstration> recorded;
    try {
      if (given_demos.count(task.name) == 0) recorded = DemoFor(task.name, options, out, log);
    } catch (const sim::WorldBuildInterrupted&) {
      StopIfInterrupted(interrupt, "bench stage1", scores.size(), static_cast<std::size_t>(total));
      throw;
    }
    const demo::Demonstration demo = recorded ? *recorded : given_demos.at(task.name);
    if (given_demos.count(task.name) != 0) {
      log.Line("demo " + task.name + ": " + (fs::path(args.demos) / task.name).string());
    }
    perception::ClusterSegmenter segmenter(demo.global.frame, demo.global.mask,
                                           options.servo.segmenter);
    const perception::GlobalRegistration registration(demo.global.frame, demo.global.mask,
                                                      options.servo.registration);
    const int demo_pixels = cv::countNonZero(demo.global.mask);
    for (const tasks::Condition condition : conditions) {
      for (int k = 0; k < trials; ++k) {
        const std::uint64_t seed = args.first_seed + static_cast<std::uint64_t>(k);
        StopIfInterrupted(interrupt, "bench stage1", scores.size(),
                          static_cast<std::size_t>(total));
        try {
          scores.push_back(ScoreScene(demo, task, condition, seed, options, segmenter, registration,
                                      demo_pixels, args));
        } catch (const sim::WorldBuildInterrupted&) {
          StopIfInterrupted(interrupt, "bench stage1", scores.size(),
                            static_cast<std::size_t>(total));
          throw;
        }
        const SceneScore& s = scores.back();
        const double elapsed = std::chrono::duration<double>(Clock::now() - start).count();
        const int done = static_cast<int>(scores.size());
        char line[512];
        std::snprintf(line, sizeof(line), "%d/%d scenes, elapsed %.0f s, ETA %.0f s | %s/%s/%llu: %s",
                      done, total, elapsed, elapsed / done * (total - done), s.task.c_str(),
                      s.condition.c_str(), static_cast<unsigned long long>(s.seed),
                      s.accepted ? (s.right ? "right" : "WRONG")
                                 : (s.any_candidate_right ? "refused (a candidate right)"
                                                          : "refused"));
        log.Update(line);
      }
    }
  }
  log.Finish();
  const double wall_s = std::chrono::duration<double>(Clock::now() - start).count();

  BenchTable outcomes = OutcomeTable(scores, command, args);
  BenchTable gates = GateTable(scores, command, options);
  char buffer[200];
  std::snprintf(buffer, sizeof(buffer), "%d scenes in %.0f s (one process, scene set-up included)",
                total, wall_s);
  outcomes.AddNote(buffer);
  outcomes.AddNote("Machine: " + CpuModel() + ", load " + load_before);
  json per_scene = json::array();
  for (const SceneScore& s : scores) per_scene.push_back(ToJson(s));
  outcomes.SetMeta("scenes", per_scene);
  outcomes.SetMeta("right_mm", args.right_mm);
  outcomes.SetMeta("right_deg", args.right_deg);
  outcomes.SetMeta("wall_s", wall_s);
  std::fputs(outcomes.ToMarkdown().c_str(), stdout);
  std::fputs("\n", stdout);
  std::fputs(gates.ToMarkdown().c_str(), stdout);
  WriteBenchResults({outcomes, gates}, out);
  WriteConfigYaml(out, options);
  out.Commit();
  std::printf("\nwrote %s\n", out.target().c_str());
}

}  // namespace

void RegisterBenchStage1(CLI::App& bench) {
  auto args = std::make_shared<BenchStage1Args>();
  CLI::App* cmd = bench.add_subcommand(
      "stage1",
      "Stage one of 3-VS alone on the trial scenes: right / wrong / refused priors against "
      "ground truth, and the registration gates on right and wrong candidates");
  cmd->add_flag("--quick", args->quick, "2 scenes per task x condition (CI smoke run)");
  cmd->add_option("--trials", args->trials, "Scenes per task x condition (default 10)")
      ->check(CLI::Range(1, 100000));
  cmd->add_option("--tasks", args->tasks, "Comma-separated task names (default: all built-in)");
  cmd->add_option("--conditions", args->conditions, "Comma-separated: 4dof,4dof+,6dof+ (default: all)");
  cmd->add_option("--first-seed", args->first_seed,
                  "Seed of the first scene of each cell: the same scenes as `bench tasks` trials")
      ->check(SeedCheck());
  cmd->add_option("--demos", args->demos,
                  "Folder holding TASK/demo.yaml (e.g. a bench tasks folder's demos/); default: "
                  "record each task's demo (seed 0) into OUT/demos");
  cmd->add_option("--right-mm", args->right_mm, "A prior within this translation error is right")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  cmd->add_option("--right-deg", args->right_deg, "... and within this rotation error")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  cmd->add_option("--out", args->out, "Folder for results.md, results.json, report.html")->required();
  cmd->add_flag("--force", args->force, "Replace a non-empty --out folder");
  cmd->add_flag("--quiet", args->quiet, "No progress lines (the tables are still printed)");
  AddConfigOption(*cmd, &args->config);
  cmd->callback([args] { Run(*args); });
}

}  // namespace odil::app
