#pragma once
// Report plots as standalone SVG documents (no plotting dependency): line and
// marker charts on linear axes with "nice" ticks, a legend, and optional equal
// scaling of x and y (for circles). Used by errormap and calibrate.

#include <string>
#include <vector>

namespace pivot::app::plot {

struct Series {
  std::string label;
  std::vector<double> x, y;  ///< same length; non-finite points are skipped
  bool lines = true;
  bool markers = true;
};

struct Chart {
  std::string title, x_label, y_label;
  std::vector<Series> series;
  bool equal_axes = false;  ///< one unit in x is as long as one unit in y
};

/// A standalone SVG document of `charts` laid out row by row in `columns`
/// columns, each panel `panel_w` x `panel_h` pixels.
std::string render_svg(const std::vector<Chart>& charts, int columns = 1, int panel_w = 480, int panel_h = 340);

}  // namespace pivot::app::plot
