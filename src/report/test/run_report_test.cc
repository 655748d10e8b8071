#include "odil/report/run_report.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>

#include "sample_run.h"

namespace odil::report {
namespace {

namespace fs = std::filesystem;

int Count(const std::string& text, const std::string& needle) {
  int n = 0;
  for (std::size_t p = text.find(needle); p != std::string::npos; p = text.find(needle, p + 1)) {
    ++n;
  }
  return n;
}

// The number of points of the polylines of series `name` (summed over gaps). A plain scan:
// std::regex recurses per character and overflows the stack on a page with base64 images.
int SeriesPoints(const std::string& html, const std::string& name) {
  const std::string tag = "data-series=\"" + name + "\"";
  int n = 0;
  for (std::size_t p = html.find(tag); p != std::string::npos; p = html.find(tag, p + 1)) {
    const std::size_t end_of_tag = html.find('>', p);
    const std::size_t points = html.find(" points=\"", p);
    if (points == std::string::npos || points > end_of_tag) continue;
    const std::size_t begin = points + 9, end = html.find('"', begin);
    std::istringstream in(html.substr(begin, end - begin));
    std::string pair;
    while (in >> pair) ++n;
  }
  return n;
}

TEST(RunReport, HasEverySection) {
  const RunReportInputs in = sample::SampleRun(false);
  const HtmlReport report = BuildRunReport(in);
  // Global and wrist: bottleneck + final each, plus the wrist matches image.
  EXPECT_EQ(report.image_count(), 5);
  // Timeline, translation, rotation, matches, compute time.
  EXPECT_EQ(report.plot_count(), 5);
  const std::string html = report.ToHtml();
  EXPECT_NE(html.find("failed: wrist object lost: 3 &lt; 12 inliers &amp; no &lt;recovery&gt;"),
            std::string::npos);
  EXPECT_NE(html.find("1.73 mm"), std::string::npos);
  EXPECT_NE(html.find("0.62 deg"), std::string::npos);
  EXPECT_NE(html.find("40 of the servo&#39;s matches shown"), std::string::npos);
  EXPECT_NE(html.find("100 ms budget"), std::string::npos);
  EXPECT_NE(html.find("href=\"run.mp4\""), std::string::npos);
  EXPECT_NE(html.find("stage 2 -&gt; stage 3 &amp; &lt;homography&gt; ok"), std::string::npos);
  EXPECT_EQ(Count(html, "<rect class=\"segment\""), 3);
  // Stage bands behind each of the four time plots.
  EXPECT_EQ(Count(html, "<rect class=\"band\""), 4 * 3);
}

// Issue 23: a strip of key frames per camera (a stage began, the servo ended, after the replay);
// a camera not read yet at a key frame is left out of its strip, not shown as a placeholder.
TEST(RunReport, KeyFramesAreAStripPerCamera) {
  RunReportInputs in = sample::SampleRun(false);
  const int without = BuildRunReport(in).image_count();
  const cv::Mat global(48, 64, CV_8UC3, cv::Scalar(10, 120, 200));
  const cv::Mat wrist(30, 40, CV_8UC3, cv::Scalar(200, 40, 10));
  in.stage_frames = {{"stage1 begins (t = 1.1 s)", global, cv::Mat(), {}, {}, "", ""},
                     {"stage2 begins (t = 3.4 s)", global, wrist, {}, {}, "", ""},
                     {"after the replay (t = 30.1 s)", global, wrist, {}, {}, "", ""}};
  const HtmlReport report = BuildRunReport(in);
  EXPECT_EQ(report.image_count(), without + 3 + 2);
  const std::string html = report.ToHtml();
  EXPECT_NE(html.find("Key frames"), std::string::npos);
  EXPECT_NE(html.find("global, stage1 begins (t = 1.1 s)"), std::string::npos);
  EXPECT_NE(html.find("wrist, after the replay (t = 30.1 s)"), std::string::npos);
  EXPECT_EQ(html.find("wrist, stage1 begins"), std::string::npos);
}

// Issue 23: the key frames show the matches the servo made on them, with their number.
TEST(RunReport, KeyFramesDrawTheServosMatches) {
  RunReportInputs in = sample::SampleRun(false);
  const cv::Mat global(48, 64, CV_8UC3, cv::Scalar(0, 0, 0));
  const cv::Mat wrist(30, 40, CV_8UC3, cv::Scalar(0, 0, 0));
  PixelMatches wrist_matches{{{5, 5}, {30, 20}}, {{10, 8}, {25, 20}}};
  in.stage_frames = {
      {"stage1 begins (t = 1.1 s)", global, cv::Mat(), {}, {}, "", ""},
      {"stage2 begins (t = 3.4 s)", global, wrist, {}, wrist_matches, "frame of t = 3.0 s", ""}};
  const std::string html = BuildRunReport(in).ToHtml();
  EXPECT_NE(html.find("wrist, stage2 begins (t = 3.4 s), 2 matches shown"), std::string::npos);
  // No matches on the global frame; its note says it is older than the key frame.
  EXPECT_NE(html.find("global, stage2 begins (t = 3.4 s), frame of t = 3.0 s<"), std::string::npos);
  in.stage_frames[1].wrist_matches.final_px.pop_back();
  try {
    (void)BuildRunReport(in);
    ADD_FAILURE() << "matches of different lengths were accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("key frame 'stage2 begins (t = 3.4 s)', wrist"),
              std::string::npos)
        << e.what();
  }
}

TEST(RunReport, PlotsOnePointPerStepAndGapsWhereUnmeasured) {
  const RunReportInputs in = sample::SampleRun(true);
  const std::string html = BuildRunReport(in).ToHtml();
  const int steps = static_cast<int>(in.steps.size());
  int wrist_steps = 0, global_steps = 0, over = 0;
  for (const auto& s : in.steps) {
    wrist_steps += s.used_wrist ? 1 : 0;
    global_steps += s.used_global ? 1 : 0;
    over += s.compute_ms > in.step_budget_ms ? 1 : 0;
  }
  EXPECT_EQ(SeriesPoints(html, "translation"), steps);
  EXPECT_EQ(SeriesPoints(html, "rotation"), steps);
  EXPECT_EQ(SeriesPoints(html, "total"), steps);
  EXPECT_EQ(SeriesPoints(html, "matches"), wrist_steps);
  EXPECT_EQ(SeriesPoints(html, "inliers"), wrist_steps);
  EXPECT_EQ(SeriesPoints(html, "global perception"), global_steps);
  EXPECT_EQ(SeriesPoints(html, "wrist perception"), wrist_steps);
  EXPECT_NE(html.find("<div class=\"result ok\">success: converged in 6.60 s</div>"),
            std::string::npos);
  EXPECT_NE(html.find("<td>" + std::to_string(over) + "</td>"), std::string::npos);
}

TEST(RunReport, NoStepsStillWritesAValidReport) {
  RunReportInputs in;
  in.failure_reason = "global camera: no object found";
  const HtmlReport report = BuildRunReport(in);
  EXPECT_EQ(report.image_count(), 0);
  EXPECT_EQ(report.plot_count(), 0);
  EXPECT_NE(report.ToHtml().find("No steps were recorded."), std::string::npos);
  EXPECT_NE(report.ToHtml().find("not evaluated"), std::string::npos);
}

TEST(RunReport, RejectsInconsistentInputs) {
  RunReportInputs in = sample::SampleRun(true);
  in.final_wrist.mask = cv::Mat::zeros(10, 10, CV_8UC1);
  EXPECT_THROW(BuildRunReport(in), std::invalid_argument);
  in = sample::SampleRun(true);
  in.wrist_matches.final_px.pop_back();
  EXPECT_THROW(BuildRunReport(in), std::invalid_argument);
}

TEST(RunReport, WriteRunReportWritesTheFile) {
  const fs::path dir =
      fs::path(::testing::TempDir()) / ("odil_run_report_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  const RunReportInputs in = sample::SampleRun(true);
  WriteRunReport(in, dir / "report.html");
  std::ifstream file(dir / "report.html");
  std::stringstream content;
  content << file.rdbuf();
  EXPECT_EQ(content.str(), BuildRunReport(in).ToHtml());
  fs::remove_all(dir);
}

}  // namespace
}  // namespace odil::report
