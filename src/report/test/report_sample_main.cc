// report_sample OUT_DIR: writes sample reports for the headless-browser check
// (tests/report/browser_check.sh): two trial reports with a video each, a benchmark index that
// links them, and two deliberately broken reports that the check must reject (so the check is
// shown to be able to fail). Prints one line per report:
//   good PATH N_IMAGES N_PLOTS     the browser must find these counts and no console error
//   bad-image PATH                 an embedded image that does not decode
//   bad-fetch PATH                 an external image, which the CSP blocks with a console error

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <stdexcept>
#include <string>

#include "odil/report/html_report.h"
#include "odil/report/run_report.h"
#include "odil/report/video_writer.h"
#include "sample_run.h"

namespace fs = std::filesystem;
using namespace odil::report;

namespace {

void WriteVideo(const RunReportInputs& run, const fs::path& path) {
  VideoWriter video;
  const cv::Mat first = ComposeVideoFrame(run.final_global.rgb, run.final_wrist.rgb, {}, 320, 180);
  if (auto s = video.Open(path.string(), first.cols, first.rows); !s) {
    throw std::runtime_error(s.error);
  }
  for (const auto& step : run.steps) {
    char time[32];
    std::snprintf(time, sizeof(time), "t = %.1f s", step.t_s);
    const cv::Mat frame = ComposeVideoFrame(run.final_global.rgb, run.final_wrist.rgb,
                                            {odil::servo::ToString(step.stage), time}, 320, 180);
    if (auto s = video.AddFrame(frame); !s) throw std::runtime_error(s.error);
  }
  if (auto s = video.Close(); !s) throw std::runtime_error(s.error);
}

void Print(const char* kind, const fs::path& path, const HtmlReport& report) {
  std::printf("%s %s %d %d\n", kind, fs::absolute(path).c_str(), report.image_count(),
              report.plot_count());
}

// Writes `html` with its first embedded image payload replaced by `replacement`.
void WriteTampered(const std::string& html, const std::string& replacement, const fs::path& path) {
  const std::string marker = "src=\"data:image/";
  const std::size_t begin = html.find(marker);
  const std::size_t end = html.find('"', begin + marker.size());
  if (begin == std::string::npos || end == std::string::npos) {
    throw std::runtime_error("sample report has no image to tamper with");
  }
  WriteFileAtomically(path, html.substr(0, begin) + "src=\"" + replacement + html.substr(end));
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: report_sample OUT_DIR\n");
    return 2;
  }
  try {
    const fs::path out = argv[1];
    fs::create_directories(out);
    Table trials{{"trial", "result", "failure reason", "translation error (mm)",
                  "rotation error (deg)", "report"},
                 {},
                 "Trials"};
    std::vector<Link> links;
    std::vector<CaptionedImage> thumbnails;
    LinePlot errors;
    errors.title = "final error per trial";
    errors.x_label = "trial";
    errors.y_label = "translation error";
    errors.y_unit = "mm";
    errors.markers = true;
    errors.series.push_back({"odil", {}, {}, ""});
    for (int trial = 0; trial < 2; ++trial) {
      const bool success = trial == 0;
      RunReportInputs run = odil::report::sample::SampleRun(success);
      run.final_error_translation_mm += trial;
      const std::string name = "trial_00" + std::to_string(trial);
      fs::create_directories(out / name);
      WriteVideo(run, out / name / "run.mp4");
      const HtmlReport report = BuildRunReport(run);
      report.Write(out / name / "report.html");
      Print("good", out / name / "report.html", report);
      trials.rows.push_back({name, success ? "success" : "failed", run.failure_reason,
                             std::to_string(run.final_error_translation_mm),
                             std::to_string(run.final_error_rotation_deg), name + "/report.html"});
      links.push_back({name, name + "/report.html"});
      thumbnails.push_back({run.final_wrist.rgb, name + ": final wrist view"});
      errors.series[0].x.push_back(trial);
      errors.series[0].y.push_back(run.final_error_translation_mm);
    }
    HtmlReport index("odil bench tasks: sample");
    index.AddResult(false, "1 of 2 trials succeeded");
    index.AddTable(trials);
    index.AddPlot(errors);
    index.AddImageRow(thumbnails, {ImageFormat::kJpeg, 80, 240});
    index.AddHeading("Trial reports");
    index.AddLinks(links);
    index.Write(out / "index.html");
    Print("good", out / "index.html", index);

    const std::string html = BuildRunReport(odil::report::sample::SampleRun(true)).ToHtml();
    WriteTampered(html, "data:image/png;base64,iVBORw0KGgoAAAAA", out / "bad_image.html");
    std::printf("bad-image %s\n", fs::absolute(out / "bad_image.html").c_str());
    WriteTampered(html, "https://example.invalid/image.png", out / "bad_fetch.html");
    std::printf("bad-fetch %s\n", fs::absolute(out / "bad_fetch.html").c_str());
  } catch (const std::exception& e) {
    std::fprintf(stderr, "report_sample: error: %s\n", e.what());
    return 1;
  }
  return 0;
}
