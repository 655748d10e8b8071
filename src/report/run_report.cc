#include "odil/report/run_report.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <stdexcept>

#include "odil/report/draw.h"

namespace odil::report {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kRadToDeg = 180.0 / M_PI;

std::string Fixed(double v, int decimals) {
  if (!std::isfinite(v)) return "-";
  char buffer[64];
  std::snprintf(buffer, sizeof(buffer), "%.*f", decimals, v);
  return buffer;
}

double Median(std::vector<double> v) {
  if (v.empty()) return kNaN;
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  return n % 2 == 1 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

void CheckView(const CameraView& view, const char* name) {
  if (view.rgb.empty() || view.mask.empty()) return;
  if (view.mask.size() != view.rgb.size() || view.mask.type() != CV_8UC1) {
    throw std::invalid_argument(std::string("BuildRunReport: ") + name +
                                ".mask must be CV_8UC1 and the size of " + name + ".rgb");
  }
  if (view.rgb.type() != CV_8UC3) {
    throw std::invalid_argument(std::string("BuildRunReport: ") + name +
                                ".rgb must be CV_8UC3 RGB");
  }
}

cv::Mat Shown(const CameraView& view) {
  if (view.rgb.empty() || view.mask.empty()) return view.rgb;
  return OverlayMask(view.rgb, view.mask);
}

// One camera's section: bottleneck and final side by side, then the matches between them.
void AddCameraSection(HtmlReport& report, const char* camera, const CameraView& bottleneck,
                      const CameraView& final_view, const PixelMatches& matches,
                      const ImageOptions& options) {
  if (bottleneck.rgb.empty() && final_view.rgb.empty()) return;
  report.AddHeading(std::string("Bottleneck vs final: ") + camera + " camera");
  const cv::Mat a = Shown(bottleneck), b = Shown(final_view);
  const std::string mask_note =
      bottleneck.mask.empty() && final_view.mask.empty() ? "" : " (object mask tinted)";
  report.AddImageRow({{a, std::string("demonstration bottleneck, ") + camera + mask_note},
                      {b, std::string("final, ") + camera + mask_note}},
                     options);
  if (!matches.bottleneck_px.empty() && !a.empty() && !b.empty()) {
    const cv::Mat drawn = DrawMatches(a, b, matches.bottleneck_px, matches.final_px);
    const std::string what = std::string(camera) == "global"
                                 ? " correspondences of the global registration shown"
                                 : " of the servo's matches shown";
    report.AddImage({drawn, std::to_string(matches.bottleneck_px.size()) + what +
                                ", bottleneck (left) to final (right)"},
                    options);
  }
}

// The key frames (a stage began, the servo ended, the replay ended) as one strip per camera,
// at a third of the report's image width so that a strip of five fits a row.
void AddKeyFrameStrips(HtmlReport& report, const RunReportInputs& in) {
  if (in.stage_frames.empty()) return;
  report.AddHeading("Key frames");
  report.AddParagraph(
      "What each camera saw when a servo stage began, when the servo ended and after the "
      "replay (the video, run.mp4 with --video, has every step). Where the servo matched a "
      "frame against the bottleneck image, each match is a dot where the point is now with a "
      "line to where it was at the bottleneck: on the wrist camera what is left to servo away, "
      "on the global camera the object's motion as the registration found it.");
  ImageOptions small = in.image_options;
  small.max_width_px = std::max(160, in.image_options.max_width_px / 3);
  for (const bool wrist : {false, true}) {
    std::vector<CaptionedImage> row;
    for (const RunReportInputs::KeyFrames& k : in.stage_frames) {
      const cv::Mat& rgb = wrist ? k.wrist_rgb : k.global_rgb;
      if (rgb.empty()) continue;
      const PixelMatches& m = wrist ? k.wrist_matches : k.global_matches;
      std::string caption = (wrist ? "wrist, " : "global, ") + k.label;
      const std::string& note = wrist ? k.wrist_note : k.global_note;
      if (!note.empty()) caption += ", " + note;
      if (m.bottleneck_px.empty()) {
        row.push_back({rgb, caption});
      } else {
        caption += ", " + std::to_string(m.bottleneck_px.size()) + " matches shown";
        row.push_back({DrawShifts(rgb, m.final_px, m.bottleneck_px), caption});
      }
    }
    if (!row.empty()) report.AddImageRow(row, small);
  }
}

LinePlot TimePlot(const std::string& title, const std::string& y_label, const std::string& unit,
                  const std::vector<Band>& bands) {
  LinePlot plot;
  plot.title = title;
  plot.x_label = "time";
  plot.x_unit = "s";
  plot.y_label = y_label;
  plot.y_unit = unit;
  plot.bands = bands;
  return plot;
}

}  // namespace

std::string StageColor(servo::Stage stage) {
  switch (stage) {
    case servo::Stage::kStage1:
      return "#4e79a7";
    case servo::Stage::kStage2:
      return "#f28e2b";
    case servo::Stage::kStage3:
      return "#59a14f";
    case servo::Stage::kConverged:
      return "#76b7b2";
    case servo::Stage::kFailed:
      return "#e15759";
  }
  return "#bab0ac";
}

std::vector<TimelineSegment> StageTimeline(const std::vector<servo::StageSpan>& stages) {
  std::vector<TimelineSegment> segments;
  for (const servo::StageSpan& s : stages) {
    segments.push_back({s.t_begin_s, s.t_end_s, servo::ToString(s.stage), StageColor(s.stage)});
  }
  return segments;
}

std::vector<Band> StageBands(const std::vector<servo::StageSpan>& stages) {
  std::vector<Band> bands;
  for (const servo::StageSpan& s : stages) {
    bands.push_back({s.t_begin_s, s.t_end_s, servo::ToString(s.stage), StageColor(s.stage)});
  }
  return bands;
}

HtmlReport BuildRunReport(const RunReportInputs& in) {
  CheckView(in.bottleneck_global, "bottleneck_global");
  CheckView(in.bottleneck_wrist, "bottleneck_wrist");
  CheckView(in.final_global, "final_global");
  CheckView(in.final_wrist, "final_wrist");
  for (const auto* m : {&in.wrist_matches, &in.global_matches}) {
    if (m->bottleneck_px.size() != m->final_px.size()) {
      throw std::invalid_argument(std::string("BuildRunReport: ") +
                                  (m == &in.wrist_matches ? "wrist" : "global") +
                                  "_matches: bottleneck_px and final_px differ in length");
    }
  }
  for (const RunReportInputs::KeyFrames& k : in.stage_frames) {
    for (const PixelMatches* m : {&k.global_matches, &k.wrist_matches}) {
      if (m->bottleneck_px.size() != m->final_px.size()) {
        throw std::invalid_argument("BuildRunReport: key frame '" + k.label + "', " +
                                    (m == &k.wrist_matches ? "wrist" : "global") +
                                    " matches: bottleneck_px and final_px differ in length");
      }
    }
  }

  HtmlReport report(in.title);
  const double duration_s = in.steps.empty() ? 0.0 : in.steps.back().t_s - in.steps.front().t_s;
  report.AddResult(in.success, in.success ? "converged in " + Fixed(duration_s, 2) + " s"
                                          : (in.failure_reason.empty() ? "no reason recorded"
                                                                       : in.failure_reason));

  std::vector<double> compute_ms;
  int over_budget = 0;
  for (const servo::StepRecord& s : in.steps) {
    compute_ms.push_back(s.compute_ms);
    if (s.compute_ms > in.step_budget_ms) ++over_budget;
  }
  const auto evaluated = [](double v, int decimals, const char* unit) {
    return std::isfinite(v) ? Fixed(v, decimals) + " " + unit : std::string("not evaluated");
  };
  std::vector<std::pair<std::string, std::string>> summary = {
      {"controller", in.controller.empty() ? "-" : in.controller},
      {"result", in.success ? "success" : "failed"},
      {"failure reason", in.success ? "-" : in.failure_reason},
      {"final translation error", evaluated(in.final_error_translation_mm, 2, "mm")},
      {"final rotation error", evaluated(in.final_error_rotation_deg, 2, "deg")},
      {"duration", Fixed(duration_s, 2) + " s"},
      {"steps", std::to_string(in.steps.size())},
      {"median / max step compute",
       Fixed(Median(compute_ms), 1) + " / " +
           Fixed(
               compute_ms.empty() ? kNaN : *std::max_element(compute_ms.begin(), compute_ms.end()),
               1) +
           " ms"},
      {"steps over the " + Fixed(in.step_budget_ms, 0) + " ms budget", std::to_string(over_budget)},
  };
  summary.insert(summary.end(), in.summary.begin(), in.summary.end());
  report.AddKeyValues(summary);
  if (!in.links.empty()) report.AddLinks(in.links);

  if (!in.stages.empty()) {
    report.AddHeading("Stage timeline");
    report.AddTimeline(StageTimeline(in.stages));
    Table table{{"stage", "begin (s)", "end (s)", "duration (s)", "steps", "median compute (ms)",
                 "max compute (ms)"},
                {},
                ""};
    for (const servo::StageSpan& span : in.stages) {
      std::vector<double> ms;
      for (const servo::StepRecord& s : in.steps) {
        if (s.stage == span.stage && s.t_s >= span.t_begin_s && s.t_s <= span.t_end_s) {
          ms.push_back(s.compute_ms);
        }
      }
      table.rows.push_back({servo::ToString(span.stage), Fixed(span.t_begin_s, 2),
                            Fixed(span.t_end_s, 2), Fixed(span.t_end_s - span.t_begin_s, 2),
                            std::to_string(ms.size()), Fixed(Median(ms), 1),
                            Fixed(ms.empty() ? kNaN : *std::max_element(ms.begin(), ms.end()), 1)});
    }
    report.AddTable(table);
  }

  AddCameraSection(report, "global", in.bottleneck_global, in.final_global, in.global_matches,
                   in.image_options);
  AddCameraSection(report, "wrist", in.bottleneck_wrist, in.final_wrist, in.wrist_matches,
                   in.image_options);
  AddKeyFrameStrips(report, in);

  if (in.steps.empty()) {
    report.AddHeading("Steps");
    report.AddParagraph("No steps were recorded.");
    return report;
  }
  const std::vector<Band> bands = StageBands(in.stages);
  std::vector<double> t, trans_mm, rot_deg, matches, inliers, total, global_ms, wrist_ms;
  for (const servo::StepRecord& s : in.steps) {
    t.push_back(s.t_s);
    trans_mm.push_back(s.error_translation_m * 1000.0);
    rot_deg.push_back(s.error_rotation_rad * kRadToDeg);
    // A step that did not look through the wrist camera has no match count: a gap, not a 0.
    matches.push_back(s.used_wrist ? s.wrist_matches : kNaN);
    inliers.push_back(s.used_wrist ? s.wrist_inliers : kNaN);
    total.push_back(s.compute_ms);
    global_ms.push_back(s.used_global ? s.global_ms : kNaN);
    wrist_ms.push_back(s.used_wrist ? s.wrist_ms : kNaN);
  }
  report.AddHeading("Controller error");
  report.AddParagraph(
      "The controller's own error measure at each step (its distance to the bottleneck "
      "estimate), not ground truth; shaded by stage.");
  // Two plots rather than two y-scales on one: millimetres and degrees share no axis.
  LinePlot translation = TimePlot("translation error", "translation error", "mm", bands);
  translation.series.push_back({"translation", t, trans_mm, ""});
  report.AddPlot(translation);
  LinePlot rotation = TimePlot("rotation error", "rotation error", "deg", bands);
  rotation.series.push_back({"rotation", t, rot_deg, "#d62728"});
  report.AddPlot(rotation);

  report.AddHeading("Wrist matches");
  LinePlot match_plot = TimePlot("wrist matches and inliers per step", "pairs", "", bands);
  match_plot.series.push_back({"matches", t, matches, ""});
  match_plot.series.push_back({"inliers", t, inliers, ""});
  match_plot.markers = true;
  if (HasData(match_plot)) {
    report.AddPlot(match_plot);
  } else {
    report.AddParagraph("No step used the wrist camera.");
  }

  report.AddHeading("Compute time per step");
  LinePlot time_plot = TimePlot("compute time per step", "compute time", "ms", bands);
  time_plot.series.push_back({"total", t, total, "#333333"});
  time_plot.series.push_back({"global perception", t, global_ms, ""});
  time_plot.series.push_back({"wrist perception", t, wrist_ms, ""});
  time_plot.references.push_back(
      {in.step_budget_ms, Fixed(in.step_budget_ms, 0) + " ms budget", "#c0392b"});
  time_plot.markers = true;
  report.AddPlot(time_plot);

  Table events{{"time (s)", "stage", "event"}, {}, ""};
  for (const servo::StepRecord& s : in.steps) {
    if (!s.event.empty()) {
      events.rows.push_back({Fixed(s.t_s, 2), servo::ToString(s.stage), s.event});
    }
  }
  if (!events.rows.empty()) {
    report.AddHeading("Events");
    report.AddTable(events);
  }
  return report;
}

void WriteRunReport(const RunReportInputs& inputs, const std::filesystem::path& path) {
  BuildRunReport(inputs).Write(path);
}

}  // namespace odil::report
