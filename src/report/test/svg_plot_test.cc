#include "odil/report/svg_plot.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <sstream>
#include <string>
#include <vector>

namespace odil::report {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

int Count(const std::string& text, const std::string& needle) {
  int n = 0;
  for (std::size_t p = text.find(needle); p != std::string::npos; p = text.find(needle, p + 1)) {
    ++n;
  }
  return n;
}

struct Point {
  double x, y;
};

// The opening tags starting with `prefix` and the text between `open_end` and `close` after
// each, in document order (plain string scanning: GCC 12's <regex> trips -Wmaybe-uninitialized
// in the sanitizer build).
std::vector<std::string> Captures(const std::string& svg, const std::string& prefix,
                                  const std::string& open_end, const std::string& close) {
  std::vector<std::string> out;
  for (std::size_t at = svg.find(prefix); at != std::string::npos; at = svg.find(prefix, at + 1)) {
    const std::size_t tag_end = svg.find('>', at);
    const std::size_t start = svg.find(open_end, at);
    if (start == std::string::npos || tag_end == std::string::npos) break;
    if (start > tag_end && open_end != ">") continue;  // The attribute is not in this tag.
    const std::size_t from = start + open_end.size();
    const std::size_t to = svg.find(close, from);
    if (to == std::string::npos) break;
    out.push_back(svg.substr(from, to - from));
  }
  return out;
}

// The points of every polyline of series `name`, one vector per polyline, in document order.
std::vector<std::vector<Point>> Polylines(const std::string& svg, const std::string& name) {
  std::vector<std::vector<Point>> lines;
  for (const std::string& attribute :
       Captures(svg, "<polyline class=\"series\" data-series=\"" + name + "\"", " points=\"",
                "\"")) {
    std::vector<Point> points;
    std::istringstream in(attribute);
    std::string pair;
    while (in >> pair) {
      const std::size_t comma = pair.find(',');
      points.push_back({std::stod(pair.substr(0, comma)), std::stod(pair.substr(comma + 1))});
    }
    lines.push_back(points);
  }
  return lines;
}

std::vector<std::string> TextsOfClass(const std::string& svg, const std::string& cls) {
  return Captures(svg, "<text class=\"" + cls + "\"", ">", "</text>");
}

LinePlot TwoSeriesPlot() {
  LinePlot plot;
  plot.title = "compute time per step";
  plot.x_label = "time";
  plot.x_unit = "s";
  plot.y_label = "compute time";
  plot.y_unit = "ms";
  PlotSeries a{"total", {}, {}, ""};
  PlotSeries b{"wrist", {}, {}, ""};
  for (int i = 0; i < 37; ++i) {
    a.x.push_back(0.1 * i);
    a.y.push_back(40.0 + 30.0 * std::sin(0.3 * i));
  }
  for (int i = 0; i < 12; ++i) {
    b.x.push_back(0.3 * i);
    b.y.push_back(5.0 * i);
  }
  plot.series = {a, b};
  return plot;
}

TEST(SvgPlot, OnePolylinePointPerSample) {
  const std::string svg = RenderSvgPlot(TwoSeriesPlot());
  const auto total = Polylines(svg, "total");
  const auto wrist = Polylines(svg, "wrist");
  ASSERT_EQ(total.size(), 1u);
  ASSERT_EQ(wrist.size(), 1u);
  EXPECT_EQ(total[0].size(), 37u);
  EXPECT_EQ(wrist[0].size(), 12u);
  EXPECT_EQ(Count(svg, "<polyline"), 2);
  EXPECT_EQ(Count(svg, "<svg class=\"odil-plot\""), 1);
}

TEST(SvgPlot, PointsAreMappedMonotonicallyWithYUp) {
  const std::string svg = RenderSvgPlot(TwoSeriesPlot());
  // wrist: x and y both increase, so screen x increases and screen y decreases (SVG y is down).
  const auto wrist = Polylines(svg, "wrist");
  ASSERT_EQ(wrist.size(), 1u);
  for (std::size_t i = 1; i < wrist[0].size(); ++i) {
    EXPECT_GT(wrist[0][i].x, wrist[0][i - 1].x) << i;
    EXPECT_LT(wrist[0][i].y, wrist[0][i - 1].y) << i;
  }
  // Equal steps in data are equal steps on screen (a linear axis), to the 0.1 px printed.
  const double dx = wrist[0][1].x - wrist[0][0].x, dy = wrist[0][1].y - wrist[0][0].y;
  for (std::size_t i = 2; i < wrist[0].size(); ++i) {
    EXPECT_NEAR(wrist[0][i].x - wrist[0][i - 1].x, dx, 0.15) << i;
    EXPECT_NEAR(wrist[0][i].y - wrist[0][i - 1].y, dy, 0.15) << i;
  }
}

TEST(SvgPlot, NonFinitePointsSplitTheLine) {
  LinePlot plot;
  plot.series.push_back({"gappy", {0, 1, 2, 3, 4, 5, 6}, {1, 2, kNaN, 4, 5, 6, kNaN}, ""});
  const auto lines = Polylines(RenderSvgPlot(plot), "gappy");
  ASSERT_EQ(lines.size(), 2u);
  EXPECT_EQ(lines[0].size(), 2u);
  EXPECT_EQ(lines[1].size(), 3u);
}

TEST(SvgPlot, HasAxisLabelsWithUnitsAndTickLabels) {
  const std::string svg = RenderSvgPlot(TwoSeriesPlot());
  const auto axis = TextsOfClass(svg, "axis-label x-label");
  ASSERT_EQ(axis.size(), 1u);
  EXPECT_EQ(axis[0], "time (s)");
  const auto y_axis = TextsOfClass(svg, "axis-label y-label");
  ASSERT_EQ(y_axis.size(), 1u);
  EXPECT_EQ(y_axis[0], "compute time (ms)");
  // x data spans 0..3.6 s: ticks must cover it at a 1/2/5 step, starting at or below 0.
  const auto x_ticks = TextsOfClass(svg, "tick-label x-tick");
  ASSERT_GE(x_ticks.size(), 3u);
  EXPECT_LE(std::stod(x_ticks.front()), 0.0);
  EXPECT_GE(std::stod(x_ticks.back()), 3.6);
  // y data spans 10..70 ms with 0 included by default.
  const auto y_ticks = TextsOfClass(svg, "tick-label y-tick");
  ASSERT_GE(y_ticks.size(), 3u);
  EXPECT_EQ(std::stod(y_ticks.front()), 0.0);
  EXPECT_GE(std::stod(y_ticks.back()), 70.0);
  EXPECT_EQ(TextsOfClass(svg, "legend").size(), 2u);
}

TEST(SvgPlot, ReferenceLineIsInRangeAndLabelled) {
  LinePlot plot = TwoSeriesPlot();
  plot.references.push_back({100.0, "100 ms budget", "#c0392b"});
  const std::string svg = RenderSvgPlot(plot);
  EXPECT_EQ(Count(svg, "<line class=\"reference\""), 1);
  EXPECT_EQ(TextsOfClass(svg, "reference-label"), std::vector<std::string>{"100 ms budget"});
  // The data only reach 70 ms; the y axis must still extend to the 100 ms line.
  const auto y_ticks = TextsOfClass(svg, "tick-label y-tick");
  EXPECT_GE(std::stod(y_ticks.back()), 100.0);
}

TEST(SvgPlot, BandsAreDrawnAndEscaped) {
  LinePlot plot = TwoSeriesPlot();
  plot.bands = {{0.0, 1.5, "stage 1", "#4e79a7"}, {1.5, 3.6, "stage <2>", "#f28e2b"}};
  plot.title = "a & b";
  const std::string svg = RenderSvgPlot(plot);
  EXPECT_EQ(Count(svg, "<rect class=\"band\""), 2);
  EXPECT_NE(svg.find("stage &lt;2&gt;"), std::string::npos);
  EXPECT_EQ(svg.find("stage <2>"), std::string::npos);
  EXPECT_NE(svg.find("a &amp; b"), std::string::npos);
}

TEST(SvgPlot, EmptyPlotHasAxesButNoLine) {
  LinePlot plot;
  plot.series.push_back({"nothing", {0, 1}, {kNaN, kNaN}, ""});
  EXPECT_FALSE(HasData(plot));
  const std::string svg = RenderSvgPlot(plot);
  EXPECT_EQ(Count(svg, "<polyline"), 0);
  EXPECT_NE(svg.find("no data"), std::string::npos);
  EXPECT_GE(TextsOfClass(svg, "tick-label x-tick").size(), 2u);
  EXPECT_TRUE(HasData(TwoSeriesPlot()));
}

TEST(NiceTicks, CoverTheRangeWithRoundSteps) {
  struct Case {
    double lo, hi;
  };
  for (const Case c : {Case{0.0, 3.6}, Case{-0.013, 0.021}, Case{12.0, 987.0}, Case{0.0, 1.0},
                       Case{-250.0, -3.0}, Case{99.9, 100.1}}) {
    const std::vector<double> t = NiceTicks(c.lo, c.hi);
    ASSERT_GE(t.size(), 2u) << c.lo << " " << c.hi;
    EXPECT_LE(t.front(), c.lo);
    EXPECT_GE(t.back(), c.hi);
    const double step = t[1] - t[0];
    const double mantissa = step / std::pow(10.0, std::floor(std::log10(step) + 1e-9));
    EXPECT_TRUE(std::abs(mantissa - 1) < 1e-6 || std::abs(mantissa - 2) < 1e-6 ||
                std::abs(mantissa - 5) < 1e-6)
        << "step " << step;
    for (std::size_t i = 1; i < t.size(); ++i) EXPECT_NEAR(t[i] - t[i - 1], step, 1e-9 * step);
    // About the target count (6): never a handful too many or too few.
    EXPECT_LE(t.size(), 14u);
  }
}

TEST(SvgTimeline, OneSegmentPerSpan) {
  const std::string svg = RenderSvgTimeline({{0.0, 2.0, "stage 1", "#4e79a7"},
                                             {2.0, 5.5, "stage 2", "#f28e2b"},
                                             {5.5, 7.0, "stage 3", "#59a14f"}});
  EXPECT_EQ(Count(svg, "<rect class=\"segment\""), 3);
  EXPECT_EQ(TextsOfClass(svg, "segment-label").size(), 3u);
  EXPECT_NE(svg.find("class=\"odil-plot odil-timeline\""), std::string::npos);
  const auto ticks = TextsOfClass(svg, "tick-label x-tick");
  ASSERT_GE(ticks.size(), 2u);
  EXPECT_GE(std::stod(ticks.back()), 7.0);
}

}  // namespace
}  // namespace odil::report
