#include "pivot/app/svg_plot.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>

namespace pivot::app::plot {
namespace {

constexpr std::array<const char*, 8> kColours = {"#1f77b4", "#d62728", "#2ca02c", "#ff7f0e",
                                                 "#9467bd", "#8c564b", "#e377c2", "#17becf"};

std::string escape(const std::string& s) {
  std::string out;
  for (char ch : s) {
    switch (ch) {
      case '&':
        out += "&amp;";
        break;
      case '<':
        out += "&lt;";
        break;
      case '>':
        out += "&gt;";
        break;
      case '"':
        out += "&quot;";
        break;
      default:
        out += ch;
    }
  }
  return out;
}

struct Range {
  double lo = std::numeric_limits<double>::infinity();
  double hi = -std::numeric_limits<double>::infinity();
  void add(double v) {
    if (!std::isfinite(v)) return;
    lo = std::min(lo, v);
    hi = std::max(hi, v);
  }
  bool empty() const { return !(lo <= hi); }
};

// A tick step of 1, 2 or 5 times a power of ten giving about `target` ticks.
double nice_step(double span, int target) {
  if (!(span > 0)) return 1.0;
  const double raw = span / target;
  const double mag = std::pow(10.0, std::floor(std::log10(raw)));
  const double f = raw / mag;
  const double m = f < 1.5 ? 1 : f < 3.5 ? 2 : f < 7.5 ? 5 : 10;
  return m * mag;
}

void pad(Range& r) {
  if (r.empty()) {
    r.lo = 0;
    r.hi = 1;
  } else if (r.hi - r.lo < 1e-12 * std::max(1.0, std::abs(r.hi))) {
    const double d = std::max(1e-9, std::abs(r.hi) * 0.05 + 0.5 * (r.hi == 0));
    r.lo -= d;
    r.hi += d;
  }
}

std::string tick_label(double v, double step) {
  const int decimals = std::max(0, static_cast<int>(-std::floor(std::log10(step) + 1e-9)));
  if (std::abs(v) < step * 1e-6) v = 0;
  return fmt::format("{:.{}f}", v, decimals);
}

/// The axis ranges of a plot area pw x ph for the data of `c` (padded; equal
/// units on both axes, or rounded to the tick steps stx, sty).
void axis_ranges(const Chart& c, double pw, double ph, Range& rx, Range& ry, double& stx, double& sty) {
  for (const Series& s : c.series)
    for (size_t i = 0; i < s.x.size() && i < s.y.size(); ++i)
      if (std::isfinite(s.x[i]) && std::isfinite(s.y[i])) {
        rx.add(s.x[i]);
        ry.add(s.y[i]);
      }
  pad(rx);
  pad(ry);
  if (c.equal_axes) {
    // Grow the smaller range so that one unit is equally long on both axes.
    const double sx = (rx.hi - rx.lo) / pw, sy = (ry.hi - ry.lo) / ph;
    const double s = std::max(sx, sy);
    const double cx = 0.5 * (rx.lo + rx.hi), cy = 0.5 * (ry.lo + ry.hi);
    rx.lo = cx - 0.5 * s * pw;
    rx.hi = cx + 0.5 * s * pw;
    ry.lo = cy - 0.5 * s * ph;
    ry.hi = cy + 0.5 * s * ph;
  }
  stx = nice_step(rx.hi - rx.lo, 6);
  sty = nice_step(ry.hi - ry.lo, 5);
  if (!c.equal_axes) {
    rx.lo = std::floor(rx.lo / stx) * stx;
    rx.hi = std::ceil(rx.hi / stx) * stx;
    ry.lo = std::floor(ry.lo / sty) * sty;
    ry.hi = std::ceil(ry.hi / sty) * sty;
  }
}

void panel(std::string& svg, const Chart& c, double ox, double oy, double w, double h) {
  const double left = 62, right = 12, top = 28, bottom = 44;
  const double pw = w - left - right, ph = h - top - bottom;
  Range rx, ry;
  double stx = 1, sty = 1;
  axis_ranges(c, pw, ph, rx, ry, stx, sty);
  auto X = [&](double v) { return ox + left + (v - rx.lo) / (rx.hi - rx.lo) * pw; };
  auto Y = [&](double v) { return oy + top + ph - (v - ry.lo) / (ry.hi - ry.lo) * ph; };

  svg += fmt::format(
      "<rect x=\"{:.1f}\" y=\"{:.1f}\" width=\"{:.1f}\" height=\"{:.1f}\" fill=\"white\" stroke=\"#444\"/>\n",
      ox + left, oy + top, pw, ph);
  for (double t = std::ceil(rx.lo / stx) * stx; t <= rx.hi + 1e-9 * stx; t += stx) {
    svg += fmt::format("<line x1=\"{0:.1f}\" y1=\"{1:.1f}\" x2=\"{0:.1f}\" y2=\"{2:.1f}\" stroke=\"#ddd\"/>\n", X(t),
                       oy + top, oy + top + ph);
    svg += fmt::format("<text x=\"{:.1f}\" y=\"{:.1f}\" font-size=\"11\" text-anchor=\"middle\">{}</text>\n", X(t),
                       oy + top + ph + 14, tick_label(t, stx));
  }
  for (double t = std::ceil(ry.lo / sty) * sty; t <= ry.hi + 1e-9 * sty; t += sty) {
    svg += fmt::format("<line x1=\"{0:.1f}\" y1=\"{2:.1f}\" x2=\"{1:.1f}\" y2=\"{2:.1f}\" stroke=\"#ddd\"/>\n",
                       ox + left, ox + left + pw, Y(t));
    svg += fmt::format("<text x=\"{:.1f}\" y=\"{:.1f}\" font-size=\"11\" text-anchor=\"end\">{}</text>\n",
                       ox + left - 4, Y(t) + 4, tick_label(t, sty));
  }
  svg += fmt::format(
      "<text x=\"{:.1f}\" y=\"{:.1f}\" font-size=\"13\" font-weight=\"bold\" text-anchor=\"middle\">{}</text>\n",
      ox + left + pw / 2, oy + 18, escape(c.title));
  svg += fmt::format("<text x=\"{:.1f}\" y=\"{:.1f}\" font-size=\"12\" text-anchor=\"middle\">{}</text>\n",
                     ox + left + pw / 2, oy + h - 8, escape(c.x_label));
  svg += fmt::format(
      "<text x=\"{0:.1f}\" y=\"{1:.1f}\" font-size=\"12\" text-anchor=\"middle\" transform=\"rotate(-90 {0:.1f} "
      "{1:.1f})\">{2}</text>\n",
      ox + 14, oy + top + ph / 2, escape(c.y_label));
  svg += fmt::format(
      "<clipPath id=\"clip{0:.0f}_{1:.0f}\"><rect x=\"{2:.1f}\" y=\"{3:.1f}\" width=\"{4:.1f}\" "
      "height=\"{5:.1f}\"/></clipPath>\n",
      ox, oy, ox + left, oy + top, pw, ph);
  for (size_t si = 0; si < c.series.size(); ++si) {
    const Series& s = c.series[si];
    const char* col = kColours[si % kColours.size()];
    const size_t n = std::min(s.x.size(), s.y.size());
    if (s.lines) {
      std::string pts;
      for (size_t i = 0; i < n; ++i) {
        if (!std::isfinite(s.x[i]) || !std::isfinite(s.y[i])) continue;
        pts += fmt::format("{:.2f},{:.2f} ", X(s.x[i]), Y(s.y[i]));
      }
      svg += fmt::format(
          "<polyline clip-path=\"url(#clip{:.0f}_{:.0f})\" fill=\"none\" stroke=\"{}\" stroke-width=\"1.5\" "
          "points=\"{}\"/>\n",
          ox, oy, col, pts);
    }
    if (s.markers)
      for (size_t i = 0; i < n; ++i) {
        if (!std::isfinite(s.x[i]) || !std::isfinite(s.y[i])) continue;
        svg += fmt::format("<circle cx=\"{:.2f}\" cy=\"{:.2f}\" r=\"2.6\" fill=\"{}\"/>\n", X(s.x[i]), Y(s.y[i]), col);
      }
    // legend, top right inside the plot area
    const double ly = oy + top + 14 + 15.0 * static_cast<double>(si);
    svg += fmt::format(
        "<line x1=\"{:.1f}\" y1=\"{:.1f}\" x2=\"{:.1f}\" y2=\"{:.1f}\" stroke=\"{}\" stroke-width=\"2\"/>\n",
        ox + left + pw - 120, ly - 4, ox + left + pw - 104, ly - 4, col);
    svg += fmt::format("<text x=\"{:.1f}\" y=\"{:.1f}\" font-size=\"11\">{}</text>\n", ox + left + pw - 100, ly,
                       escape(s.label));
  }
}

}  // namespace

std::string render_svg(const std::vector<Chart>& charts, int columns, int panel_w, int panel_h) {
  columns = std::max(1, columns);
  const int n = static_cast<int>(charts.size());
  const int rows = std::max(1, (n + columns - 1) / columns);
  const int cols = std::min(columns, std::max(1, n));
  std::string svg = fmt::format(
      "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{}\" "
      "height=\"{}\" "
      "viewBox=\"0 0 {} {}\" font-family=\"sans-serif\">\n<rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n",
      cols * panel_w, rows * panel_h, cols * panel_w, rows * panel_h);
  for (int i = 0; i < n; ++i)
    panel(svg, charts[static_cast<size_t>(i)], (i % columns) * panel_w, (i / columns) * panel_h, panel_w, panel_h);
  svg += "</svg>\n";
  return svg;
}

}  // namespace pivot::app::plot
