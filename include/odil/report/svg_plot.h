#pragma once
// Line plots and stage timelines drawn as inline SVG by our own code, so a report needs no
// JavaScript library and no network (docs/report.md). Every element carries a class the tests
// and the browser self-check look for: the root <svg class="odil-plot">, one
// <polyline class="series"> per unbroken run of finite points, <text class="tick-label">,
// <text class="axis-label">, <line class="reference">, <rect class="band">.

#include <string>
#include <vector>

namespace odil::report {

/// One curve. x and y must have the same length (a programmer's bug otherwise). Non-finite
/// points are gaps: the curve is split there into separate polylines.
struct PlotSeries {
  std::string name;  ///< Legend text.
  std::vector<double> x;
  std::vector<double> y;
  std::string color;  ///< CSS colour; empty picks the next colour of a fixed palette.
};

/// A horizontal line at y, e.g. the 100 ms control-period budget.
struct ReferenceLine {
  double y = 0.0;
  std::string label;
  std::string color = "#c0392b";
};

/// A shaded interval of x behind the curves, e.g. the time spent in one 3-VS stage.
struct Band {
  double x_begin = 0.0;
  double x_end = 0.0;
  std::string label;
  std::string color;  ///< CSS colour, drawn translucent.
};

struct LinePlot {
  std::string title;
  std::string x_label;  ///< "time"
  std::string x_unit;   ///< "s"; shown as "time (s)"
  std::string y_label;
  std::string y_unit;
  std::vector<PlotSeries> series;
  std::vector<ReferenceLine> references;
  std::vector<Band> bands;
  /// Errors, counts and times read best against zero, so the y range includes 0 by default.
  bool y_include_zero = true;
  /// Draw a dot at every point as well (for sparse series, where a line alone hides samples).
  bool markers = false;
  int width_px = 760;
  int height_px = 260;
};

/// True if any series has at least one finite (x, y) point.
bool HasData(const LinePlot& plot);

/// The plot as one <svg> element. Axes get "nice" ticks (1, 2 or 5 times a power of ten), the
/// ranges cover every finite point, reference line and (for x) band. A plot with no finite point
/// still renders (axes and a "no data" note) but contains no polyline.
std::string RenderSvgPlot(const LinePlot& plot);

/// Ticks covering [lo, hi] at a step of 1, 2 or 5 times a power of ten, about `target` of them.
/// Returns the tick values in increasing order (at least two if hi > lo).
std::vector<double> NiceTicks(double lo, double hi, int target = 6);

/// One segment of a timeline bar.
struct TimelineSegment {
  double t_begin_s = 0.0;
  double t_end_s = 0.0;
  std::string label;
  std::string color;
};

/// A horizontal bar of coloured segments (one <rect class="segment"> each, labelled when wide
/// enough, with a <title> tooltip) over a time axis in seconds, as <svg class="odil-plot
/// odil-timeline">.
std::string RenderSvgTimeline(const std::vector<TimelineSegment>& segments, int width_px = 760);

}  // namespace odil::report
