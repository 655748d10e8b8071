#include "odil/report/svg_plot.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <sstream>

#include "odil/geometry/check.h"
#include "odil/report/encoding.h"

namespace odil::report {
namespace {

// Colour-blind-friendly enough, and distinct from the stage band colours (which are pale).
const char* const kPalette[] = {"#1f77b4", "#ff7f0e", "#2ca02c", "#9467bd", "#8c564b", "#e377c2"};
constexpr int kPaletteSize = sizeof(kPalette) / sizeof(kPalette[0]);

// Margins of the plotting area: room for the title and legend above, y tick labels at the left
// (up to ~8 characters at 11 px), x tick labels and the x label below.
constexpr double kLeft = 64.0, kRight = 16.0, kTop = 44.0, kBottom = 42.0;

std::string Num(double v, int decimals = 1) {
  char buffer[64];
  std::snprintf(buffer, sizeof(buffer), "%.*f", decimals, v);
  return buffer;
}

// Decimals that show a tick step exactly (steps are 1, 2 or 5 times a power of ten).
int TickDecimals(double step) {
  if (!(step > 0.0)) return 0;
  return std::max(0, static_cast<int>(std::ceil(-std::log10(step) - 1e-9)));
}

std::string TickText(double v, int decimals) {
  if (std::abs(v) < 1e-12) v = 0.0;  // No "-0.0".
  return Num(v, decimals);
}

std::string AxisTitle(const std::string& label, const std::string& unit) {
  return unit.empty() ? label : label + " (" + unit + ")";
}

struct Range {
  double lo = std::numeric_limits<double>::infinity();
  double hi = -std::numeric_limits<double>::infinity();
  void Add(double v) {
    if (!std::isfinite(v)) return;
    lo = std::min(lo, v);
    hi = std::max(hi, v);
  }
  bool valid() const { return lo <= hi; }
};

// A range with positive width: a constant series still gets a readable axis around its value.
Range Widen(Range r) {
  if (!r.valid()) {
    r.lo = 0.0;
    r.hi = 1.0;
  } else if (r.hi - r.lo <= 0.0) {
    const double pad = std::max(1.0, std::abs(r.lo) * 0.1);
    r.lo -= pad;
    r.hi += pad;
  }
  return r;
}

}  // namespace

bool HasData(const LinePlot& plot) {
  for (const PlotSeries& s : plot.series) {
    for (std::size_t i = 0; i < s.x.size() && i < s.y.size(); ++i) {
      if (std::isfinite(s.x[i]) && std::isfinite(s.y[i])) return true;
    }
  }
  return false;
}

std::vector<double> NiceTicks(double lo, double hi, int target) {
  ODIL_CHECK(std::isfinite(lo) && std::isfinite(hi) && hi > lo, "NiceTicks needs lo < hi");
  ODIL_CHECK(target >= 2, "NiceTicks needs a target of at least 2 ticks");
  const double raw = (hi - lo) / target;
  const double magnitude = std::pow(10.0, std::floor(std::log10(raw)));
  double step = magnitude;
  for (const double m : {1.0, 2.0, 5.0, 10.0}) {
    step = m * magnitude;
    if (step >= raw) break;
  }
  // Integer multiples of the step, so ticks print exactly (no 0.30000000000000004).
  const long first = static_cast<long>(std::floor(lo / step + 1e-9));
  const long last = static_cast<long>(std::ceil(hi / step - 1e-9));
  std::vector<double> ticks;
  for (long k = first; k <= last; ++k) ticks.push_back(static_cast<double>(k) * step);
  if (ticks.size() < 2) ticks.push_back(static_cast<double>(last + 1) * step);
  return ticks;
}

std::string RenderSvgPlot(const LinePlot& plot) {
  for (const PlotSeries& s : plot.series) {
    ODIL_CHECK(s.x.size() == s.y.size(), "PlotSeries x and y must have the same length");
  }
  const double width = std::max(plot.width_px, 200);
  const double height = std::max(plot.height_px, 120);
  const double plot_w = width - kLeft - kRight;
  const double plot_h = height - kTop - kBottom;

  Range xr, yr;
  for (const PlotSeries& s : plot.series) {
    for (std::size_t i = 0; i < s.x.size(); ++i) {
      if (!std::isfinite(s.x[i]) || !std::isfinite(s.y[i])) continue;
      xr.Add(s.x[i]);
      yr.Add(s.y[i]);
    }
  }
  const bool has_data = xr.valid();
  for (const ReferenceLine& r : plot.references) yr.Add(r.y);
  for (const Band& b : plot.bands) {
    xr.Add(b.x_begin);
    xr.Add(b.x_end);
  }
  if (plot.y_include_zero && yr.valid()) yr.Add(0.0);
  xr = Widen(xr);
  yr = Widen(yr);
  const std::vector<double> xt = NiceTicks(xr.lo, xr.hi, 8);  // Wide plots: more x ticks.
  const std::vector<double> yt = NiceTicks(yr.lo, yr.hi, 5);
  const double x0 = xt.front(), x1 = xt.back(), y0 = yt.front(), y1 = yt.back();
  const auto px = [&](double x) { return kLeft + (x - x0) / (x1 - x0) * plot_w; };
  const auto py = [&](double y) { return kTop + plot_h - (y - y0) / (y1 - y0) * plot_h; };

  std::ostringstream o;
  o << "<svg class=\"odil-plot\" xmlns=\"http://www.w3.org/2000/svg\" width=\"" << Num(width, 0)
    << "\" height=\"" << Num(height, 0) << "\" viewBox=\"0 0 " << Num(width, 0) << ' '
    << Num(height, 0) << "\" role=\"img\" aria-label=\"" << HtmlEscape(plot.title) << "\">\n";
  o << "<title>" << HtmlEscape(plot.title) << "</title>\n";
  o << "<rect class=\"frame\" x=\"" << Num(kLeft) << "\" y=\"" << Num(kTop) << "\" width=\""
    << Num(plot_w) << "\" height=\"" << Num(plot_h) << "\" fill=\"#fff\" stroke=\"#999\"/>\n";

  for (const Band& b : plot.bands) {
    const double a = px(std::max(b.x_begin, x0)), e = px(std::min(b.x_end, x1));
    if (!(e > a)) continue;
    o << "<rect class=\"band\" x=\"" << Num(a) << "\" y=\"" << Num(kTop) << "\" width=\""
      << Num(e - a) << "\" height=\"" << Num(plot_h) << "\" fill=\""
      << HtmlEscape(b.color.empty() ? "#ddd" : b.color) << "\" fill-opacity=\"0.25\"><title>"
      << HtmlEscape(b.label) << "</title></rect>\n";
    // Label only bands wide enough to hold it (about 6 px per character at 10 px).
    if (!b.label.empty() && e - a > 6.0 * static_cast<double>(b.label.size()) + 4.0) {
      o << "<text class=\"band-label\" x=\"" << Num((a + e) / 2) << "\" y=\"" << Num(kTop + 11)
        << "\" font-size=\"10\" text-anchor=\"middle\" fill=\"#555\">" << HtmlEscape(b.label)
        << "</text>\n";
    }
  }

  // Grid and ticks.
  const int xd = TickDecimals(xt[1] - xt[0]), yd = TickDecimals(yt[1] - yt[0]);
  for (const double t : xt) {
    const double x = px(t);
    o << "<line class=\"grid\" x1=\"" << Num(x) << "\" y1=\"" << Num(kTop) << "\" x2=\"" << Num(x)
      << "\" y2=\"" << Num(kTop + plot_h) << "\" stroke=\"#eee\"/>\n";
    o << "<text class=\"tick-label x-tick\" x=\"" << Num(x) << "\" y=\"" << Num(kTop + plot_h + 14)
      << "\" font-size=\"11\" text-anchor=\"middle\">" << TickText(t, xd) << "</text>\n";
  }
  for (const double t : yt) {
    const double y = py(t);
    o << "<line class=\"grid\" x1=\"" << Num(kLeft) << "\" y1=\"" << Num(y) << "\" x2=\""
      << Num(kLeft + plot_w) << "\" y2=\"" << Num(y) << "\" stroke=\"#eee\"/>\n";
    o << "<text class=\"tick-label y-tick\" x=\"" << Num(kLeft - 6) << "\" y=\"" << Num(y + 4)
      << "\" font-size=\"11\" text-anchor=\"end\">" << TickText(t, yd) << "</text>\n";
  }
  o << "<text class=\"axis-label x-label\" x=\"" << Num(kLeft + plot_w / 2) << "\" y=\""
    << Num(height - 6) << "\" font-size=\"12\" text-anchor=\"middle\">"
    << HtmlEscape(AxisTitle(plot.x_label, plot.x_unit)) << "</text>\n";
  o << "<text class=\"axis-label y-label\" x=\"14\" y=\"" << Num(kTop + plot_h / 2)
    << "\" font-size=\"12\" text-anchor=\"middle\" transform=\"rotate(-90 14 "
    << Num(kTop + plot_h / 2) << ")\">" << HtmlEscape(AxisTitle(plot.y_label, plot.y_unit))
    << "</text>\n";
  o << "<text class=\"plot-title\" x=\"" << Num(kLeft) << "\" y=\"16\" font-size=\"13\" "
    << "font-weight=\"bold\">" << HtmlEscape(plot.title) << "</text>\n";

  for (const ReferenceLine& r : plot.references) {
    if (!std::isfinite(r.y)) continue;
    const double y = py(r.y);
    o << "<line class=\"reference\" x1=\"" << Num(kLeft) << "\" y1=\"" << Num(y) << "\" x2=\""
      << Num(kLeft + plot_w) << "\" y2=\"" << Num(y) << "\" stroke=\"" << HtmlEscape(r.color)
      << "\" stroke-dasharray=\"6 4\" stroke-width=\"1.5\"/>\n";
    o << "<text class=\"reference-label\" x=\"" << Num(kLeft + plot_w - 4) << "\" y=\""
      << Num(y - 4) << "\" font-size=\"11\" text-anchor=\"end\" fill=\"" << HtmlEscape(r.color)
      << "\">" << HtmlEscape(r.label) << "</text>\n";
  }

  // Series: one polyline per run of finite points; the legend on the row under the title.
  double legend_x = kLeft;
  for (std::size_t si = 0; si < plot.series.size(); ++si) {
    const PlotSeries& s = plot.series[si];
    const std::string color =
        s.color.empty() ? kPalette[si % static_cast<std::size_t>(kPaletteSize)] : s.color;
    const std::string name = HtmlEscape(s.name);
    std::ostringstream points;
    int run = 0;
    const auto flush = [&]() {
      if (run > 0) {
        o << "<polyline class=\"series\" data-series=\"" << name << "\" fill=\"none\" stroke=\""
          << HtmlEscape(color) << "\" stroke-width=\"1.8\" points=\"" << points.str() << "\"/>\n";
      }
      points.str("");
      run = 0;
    };
    for (std::size_t i = 0; i < s.x.size(); ++i) {
      if (!std::isfinite(s.x[i]) || !std::isfinite(s.y[i])) {
        flush();
        continue;
      }
      if (run > 0) points << ' ';
      points << Num(px(s.x[i])) << ',' << Num(py(s.y[i]));
      ++run;
      if (plot.markers) {
        o << "<circle class=\"marker\" cx=\"" << Num(px(s.x[i])) << "\" cy=\"" << Num(py(s.y[i]))
          << "\" r=\"2.2\" fill=\"" << HtmlEscape(color) << "\"/>\n";
      }
    }
    flush();
    o << "<rect class=\"legend-swatch\" x=\"" << Num(legend_x) << "\" y=\"26\" width=\"14\" "
      << "height=\"4\" fill=\"" << HtmlEscape(color) << "\"/>\n";
    o << "<text class=\"legend\" x=\"" << Num(legend_x + 18) << "\" y=\"32\" font-size=\"11\">"
      << name << "</text>\n";
    legend_x += 30.0 + 6.5 * static_cast<double>(s.name.size());
  }
  if (!has_data) {
    o << "<text class=\"no-data\" x=\"" << Num(kLeft + plot_w / 2) << "\" y=\""
      << Num(kTop + plot_h / 2) << "\" font-size=\"12\" text-anchor=\"middle\" fill=\"#999\">"
      << "no data</text>\n";
  }
  o << "</svg>";
  return o.str();
}

std::string RenderSvgTimeline(const std::vector<TimelineSegment>& segments, int width_px) {
  const double width = std::max(width_px, 200);
  constexpr double kBarTop = 6.0, kBarH = 26.0, kHeight = 58.0;
  const double bar_w = width - kLeft - kRight;
  Range tr;
  for (const TimelineSegment& s : segments) {
    tr.Add(s.t_begin_s);
    tr.Add(s.t_end_s);
  }
  tr = Widen(tr);
  const std::vector<double> ticks = NiceTicks(tr.lo, tr.hi);
  const double t0 = ticks.front(), t1 = ticks.back();
  const auto px = [&](double t) { return kLeft + (t - t0) / (t1 - t0) * bar_w; };

  std::ostringstream o;
  o << "<svg class=\"odil-plot odil-timeline\" xmlns=\"http://www.w3.org/2000/svg\" width=\""
    << Num(width, 0) << "\" height=\"" << Num(kHeight, 0) << "\" viewBox=\"0 0 " << Num(width, 0)
    << ' ' << Num(kHeight, 0) << "\" role=\"img\" aria-label=\"stage timeline\">\n";
  o << "<rect class=\"frame\" x=\"" << Num(kLeft) << "\" y=\"" << Num(kBarTop) << "\" width=\""
    << Num(bar_w) << "\" height=\"" << Num(kBarH) << "\" fill=\"#f6f6f6\" stroke=\"#999\"/>\n";
  for (const TimelineSegment& s : segments) {
    if (!std::isfinite(s.t_begin_s) || !std::isfinite(s.t_end_s)) continue;
    const double a = px(s.t_begin_s);
    // An instantaneous segment (e.g. the converged state) still gets a visible sliver.
    const double w = std::max(px(s.t_end_s) - a, 2.0);
    o << "<rect class=\"segment\" x=\"" << Num(a) << "\" y=\"" << Num(kBarTop) << "\" width=\""
      << Num(w) << "\" height=\"" << Num(kBarH) << "\" fill=\""
      << HtmlEscape(s.color.empty() ? "#bbb" : s.color) << "\"><title>" << HtmlEscape(s.label)
      << ": " << Num(s.t_begin_s, 2) << "-" << Num(s.t_end_s, 2) << " s</title></rect>\n";
    if (!s.label.empty() && w > 6.5 * static_cast<double>(s.label.size()) + 4.0) {
      o << "<text class=\"segment-label\" x=\"" << Num(a + w / 2) << "\" y=\""
        << Num(kBarTop + kBarH / 2 + 4) << "\" font-size=\"11\" text-anchor=\"middle\">"
        << HtmlEscape(s.label) << "</text>\n";
    }
  }
  const int decimals = TickDecimals(ticks[1] - ticks[0]);
  for (const double t : ticks) {
    o << "<text class=\"tick-label x-tick\" x=\"" << Num(px(t)) << "\" y=\""
      << Num(kBarTop + kBarH + 14) << "\" font-size=\"11\" text-anchor=\"middle\">"
      << TickText(t, decimals) << "</text>\n";
  }
  o << "<text class=\"axis-label x-label\" x=\"" << Num(kLeft - 8) << "\" y=\""
    << Num(kBarTop + kBarH + 14) << "\" font-size=\"11\" text-anchor=\"end\">time (s)</text>\n";
  o << "</svg>";
  return o.str();
}

}  // namespace odil::report
