#include "run_output.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <map>
#include <stdexcept>
#include <vector>

#include "odil/camera/image_io.h"
#include "odil/report/run_report.h"
#include "odil/report/video_writer.h"
#include "pose_json.h"

namespace odil::app {
namespace {

using nlohmann::json;

json StagesToJson(const servo::ServoRunResult& run) {
  json stages = json::array();
  for (const servo::StageSpan& s : run.stages) {
    stages.push_back({{"stage", servo::ToString(s.stage)},
                      {"t_begin_s", s.t_begin_s},
                      {"t_end_s", s.t_end_s}});
  }
  return stages;
}

void WriteStepLog(const std::filesystem::path& path, const servo::ServoRunResult& run) {
  std::ofstream out(path);
  out << "t_s,stage,error_translation,error_rotation_rad,wrist_matches,wrist_inliers,"
         "speed_m_s,angular_rad_s,compute_ms,global_ms,wrist_ms,geometry_dofs,geometry_fitness,"
         "event\n";
  for (const servo::StepRecord& s : run.steps) {
    std::string event = s.event;
    for (char& c : event) {
      if (c == '"') c = '\'';
    }
    char line[512];
    std::snprintf(line, sizeof(line), "%.3f,%s,%.6g,%.6g,%d,%d,%.6g,%.6g,%.3f,%.3f,%.3f,%d,%.3f,",
                  s.t_s, servo::ToString(s.stage), s.error_translation_m, s.error_rotation_rad,
                  s.wrist_matches, s.wrist_inliers, s.V_RE.head<3>().norm(),
                  s.V_RE.tail<3>().norm(), s.compute_ms, s.global_ms, s.wrist_ms, s.geometry_dofs,
                  s.geometry_fitness);
    out << line << '"' << event << "\"\n";
  }
  if (!out) throw std::runtime_error(path.string() + ": cannot write");
}

namespace {

// Percentiles of one list of times (ms), nearest rank: the value at or above p of the sorted
// list, so p99 of a 120-step trial is its second-largest step.
json TimeStats(std::vector<double> ms, const char* count_key) {
  json stats = {{count_key, ms.size()}};
  if (ms.empty()) return stats;
  std::sort(ms.begin(), ms.end());
  auto q = [&](double p) {
    return ms[std::min(ms.size() - 1, static_cast<std::size_t>(p * static_cast<double>(ms.size())))];
  };
  stats["median_ms"] = q(0.5);
  stats["p95_ms"] = q(0.95);
  stats["p99_ms"] = q(0.99);
  stats["max_ms"] = ms.back();
  return stats;
}

}  // namespace

json ComputeStats(const servo::ServoRunResult& run) {
  constexpr double kBudgetMs = 100.0;  // The robot's 10 Hz period (issue 22: no step over it).
  std::vector<double> ms, wrist_ms, global_ms;
  std::map<std::string, std::vector<double>> per_stage;
  for (const servo::StepRecord& s : run.steps) {
    ms.push_back(s.compute_ms);
    per_stage[servo::ToString(s.stage)].push_back(s.compute_ms);
    if (s.used_wrist) wrist_ms.push_back(s.wrist_ms);
    if (s.used_global) global_ms.push_back(s.global_ms);
  }
  if (ms.empty()) return json::object();
  int over = 0;
  for (double v : ms) over += v > kBudgetMs ? 1 : 0;
  json stats = TimeStats(ms, "steps");
  stats["budget_ms"] = kBudgetMs;
  stats["steps_over_budget"] = over;
  json stages = json::object();
  for (auto& [stage, values] : per_stage) stages[stage] = TimeStats(values, "steps");
  stats["per_stage"] = stages;
  // The wrist estimate runs in the loop; ODIL's global perception on its worker (the time it
  // took there, servo/global_worker.h), the FGR+ICP baseline's in the loop.
  stats["wrist"] = TimeStats(wrist_ms, "frames");
  stats["global"] = TimeStats(global_ms, "results");
  return stats;
}

/// The video's frames: both cameras side by side (a camera not read at a step shows its last
/// image), with the stage and time written on it; `use` gets each in order.
void ForEachComposedFrame(const std::vector<trial::VideoFrame>& frames,
                          const std::function<void(const cv::Mat&)>& use) {
  cv::Mat last_global, last_wrist;
  for (const trial::VideoFrame& f : frames) {
    if (!f.global_rgb.empty()) last_global = f.global_rgb;
    if (!f.wrist_rgb.empty()) last_wrist = f.wrist_rgb;
    char time[32];
    std::snprintf(time, sizeof(time), "t = %.1f s", f.t_s);
    use(report::ComposeVideoFrame(last_global, last_wrist, {f.stage, time}));
  }
}

/// run.mp4: one composed frame per control step of the servo, then the replay every 0.5 s.
bool WriteVideo(const std::filesystem::path& path, const std::vector<trial::VideoFrame>& frames,
                const ProgressFn& progress) {
  auto say = [&](const std::string& what) {
    if (progress) progress(what);
  };
  report::VideoWriter writer;
  bool opened = false;
  bool failed = false;
  ForEachComposedFrame(frames, [&](const cv::Mat& frame) {
    if (failed) return;
    if (!opened) {
      const report::VideoStatus status = writer.Open(path.string(), frame.cols, frame.rows);
      if (!status.ok) {
        say("no video: " + status.error);
        failed = true;
        return;
      }
      opened = true;
    }
    const report::VideoStatus status = writer.AddFrame(frame);
    if (!status.ok) {
      say("no video: " + status.error);
      failed = true;
    }
  });
  if (failed) return false;
  const report::VideoStatus status = writer.Close();
  if (!status.ok) say("no video: " + status.error);
  return status.ok;
}

void WriteReport(const std::filesystem::path& path, const demo::Demonstration& demo,
                 const trial::TrialResult& r, const RunFolderOptions& options,
                 const std::vector<report::Link>& links) {
  report::RunReportInputs in;
  in.title = "odil run: " + r.task + " (" + trial::ToString(r.method) + ", " +
             tasks::ToString(r.condition) + ", seed " + std::to_string(r.seed) + ")";
  in.controller = trial::ToString(r.method);
  in.bottleneck_global = {demo.global.frame.rgb, demo.global.mask};
  in.bottleneck_wrist = {demo.wrist.frame.rgb, demo.wrist.mask};
  auto matches = [](const servo::PixelPairs& pairs) {
    return report::PixelMatches{pairs.bottleneck_px, pairs.live_px};
  };
  for (const trial::KeyFrame& k : r.key_frames) {
    if (k.label == "global_final") {
      in.final_global.rgb = k.rgb;
      in.global_matches = matches(k.pairs);
    }
    if (k.label == "wrist_final") {
      in.final_wrist.rgb = k.rgb;
      in.wrist_matches = matches(k.pairs);
    }
  }
  for (const trial::StageFrame& f : r.stage_frames) {
    char label[96];
    std::snprintf(label, sizeof(label), "%s (t = %.1f s)", f.label.c_str(), f.t_s);
    // A frame read more than half a period before the key frame is an older one: say when.
    auto note = [&](double frame_t_s) {
      if (!std::isfinite(frame_t_s) || f.t_s - frame_t_s < 0.05) return std::string();
      char text[48];
      std::snprintf(text, sizeof(text), "frame of t = %.1f s", frame_t_s);
      return std::string(text);
    };
    in.stage_frames.push_back({label, f.global_rgb, f.wrist_rgb, matches(f.global_pairs),
                               matches(f.wrist_pairs), note(f.global_t_s), note(f.wrist_t_s)});
  }
  in.steps = r.servo.steps;
  in.stages = r.servo.stages;
  in.success = r.success;
  in.failure_reason = r.failure_stage.empty() ? r.failure_reason
                                              : r.failure_stage + ": " + r.failure_reason;
  in.final_error_translation_mm = 1e3 * r.servo_error_m;
  in.final_error_rotation_deg = r.servo_error_rad * 180.0 / M_PI;
  in.summary = {{"task", r.task},
                {"demo", options.demo_path},
                {"method", trial::ToString(r.method)},
                {"condition", tasks::ToString(r.condition)},
                {"seed", std::to_string(r.seed)},
                {"object yaw (deg)", std::to_string(r.placement.yaw_rad * 180.0 / M_PI)},
                {"adaptation", coordination::ToString(r.adapt_status)},
                {"execution (s)", std::to_string(r.execution_s)},
                {"wall time (s)", std::to_string(r.wall_s)}};
  in.links = links;
  in.image_options.max_width_px = options.report_image_width_px;
  report::WriteRunReport(in, path);
}

}  // namespace

json TrialResultToJson(const trial::TrialResult& r, const std::string& demo_path, bool complete) {
  json placement = {{"condition", tasks::ToString(r.placement.condition)},
                    {"seed", r.placement.seed},
                    {"yaw_deg", r.placement.yaw_rad * 180.0 / M_PI},
                    {"offset_m", {r.placement.offset_m.x(), r.placement.offset_m.y()}},
                    {"tilt_deg", {r.placement.tilt_rad.x() * 180.0 / M_PI,
                                  r.placement.tilt_rad.y() * 180.0 / M_PI}},
                    {"distractors", r.placement.distractors},
                    {"occluder", r.placement.occluder},
                    {"occluded_fraction_estimate", r.placement.occluded_fraction},
                    {"support", r.placement.support},
                    {"note", r.placement.note}};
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
  const bool servo_ran = r.servo.converged || r.servo.duration_s > 0.0;
  json j = {
      {"format", "odil.run"},
      {"version", 1},
      {"complete", complete},
      {"interrupted", r.interrupted},
      {"task", r.task},
      {"demo", demo_path},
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
        {"stages", StagesToJson(r.servo)},
        // null when the servo never ran (set-up failed, or the method could not start
        // from the demo): not a 0 mm error in the benchmark's medians.
        {"final_error_mm", servo_ran ? json(1e3 * r.servo_error_m) : json(nullptr)},
        {"final_error_deg", servo_ran ? json(r.servo_error_rad * 180.0 / M_PI) : json(nullptr)},
        {"dX_RO_error_mm", 1e3 * r.dX_RO_error_m},
        {"dX_RO_error_deg", r.dX_RO_error_rad * 180.0 / M_PI},
        {"compute_time", ComputeStats(r.servo)}}},
      {"adaptation", {{"status", coordination::ToString(r.adapt_status)}, {"phases", phases}}},
      {"execution_s", r.execution_s},
      {"evaluation",
       {{"success", r.outcome.success},
        {"reason", r.outcome.reason},
        {"held_s", r.outcome.held_s},
        {"measurements", measurements}}},
      {"wall_s", r.wall_s}};
  if (r.servo.X_RBt) j["servo"]["X_RBt"] = PoseToJson(*r.servo.X_RBt);
  json final_poses = json::object();
  for (const auto& [name, X_R_name] : r.final_poses_true) final_poses[name] = PoseToJson(X_R_name);
  j["evaluation"]["final_poses_true"] = std::move(final_poses);
  return j;
}

void WriteJsonFile(const std::filesystem::path& path, const json& j) {
  report::WriteFileAtomically(path, j.dump(2) + "\n");
}

void WriteRunFolder(const std::filesystem::path& dir, const demo::Demonstration& demo,
                    const trial::TrialResult& result, const RunFolderOptions& options,
                    const ProgressFn& progress) {
  WriteJsonFile(dir / "result.json", TrialResultToJson(result, options.demo_path,
                                                       !result.interrupted));
  WriteStepLog(dir / "steps.csv", result.servo);
  std::vector<report::Link> links = {{"result.json", "result.json"}, {"steps.csv", "steps.csv"}};
  if (!options.config_yaml.empty()) {
    report::WriteFileAtomically(dir / "config.yaml", options.config_yaml);
    links.push_back({"config.yaml", "config.yaml"});
  }
  if (options.key_frame_pngs) {
    camera::WriteRgbPng((dir / "bottleneck_global.png").string(), demo.global.frame.rgb);
    camera::WriteRgbPng((dir / "bottleneck_wrist.png").string(), demo.wrist.frame.rgb);
    for (const trial::KeyFrame& k : result.key_frames) {
      camera::WriteRgbPng((dir / (k.label + ".png")).string(), k.rgb);
    }
  }
  if (options.video && !result.video.empty()) {
    if (WriteVideo(dir / "run.mp4", result.video, progress)) links.push_back({"video", "run.mp4"});
  }
  if (options.frame_pngs && !result.video.empty()) {
    // The video's frames as PNG files (frames/0000.png, ...), for papers and for tools that
    // read images rather than MP4.
    std::filesystem::create_directories(dir / "frames");
    int index = 0;
    ForEachComposedFrame(result.video, [&](const cv::Mat& frame) {
      char name[32];
      std::snprintf(name, sizeof(name), "%04d.png", index++);
      camera::WriteRgbPng((dir / "frames" / name).string(), frame);
    });
    links.push_back({"frames (" + std::to_string(index) + " PNG)", "frames/"});
  }
  links.insert(links.end(), options.links.begin(), options.links.end());
  WriteReport(dir / "report.html", demo, result, options, links);
}

}  // namespace odil::app
