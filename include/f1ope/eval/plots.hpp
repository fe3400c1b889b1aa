// Benchmark plots (issue 8, thesis §5): PNGs drawn with OpenCV behind the compiled seam
// (src/eval/plots.cpp). Every chart is a pure function of its inputs (no fonts from the system,
// no time stamps), so the same inputs give the same pixels. Colours are 8-bit BGR.
//
// Geometry contracts (pixels; row 0 at the top; the tests check them):
//
// Bar chart (render_bar_chart; Figs. 5.2-5.4, 5.8-5.16). Bars are numbered k = 0.. across all
// groups, group g = 0..; bar k of group g occupies the slot starting at column
//   x_slot = kBarLeft + g * kBarGroupGap + k * kBarPitch
// and is filled over columns [x_slot + kBarInset, x_slot + kBarPitch - kBarInset). The plot area is
// rows [kBarTop, kBarTop + kBarHeight]; value v maps to row
//   row(v) = round(kBarTop + (hi - clamp(v, lo, hi)) / (hi - lo) * kBarHeight)
// with [lo, hi] from bar_axis(): [-1, 1] for a fixed SRC axis, else lo = min(0, smallest mean) and
// hi = nice_ceil(largest mean + std among the on-scale bars), nice_ceil = smallest {1, 2, 2.5, 5} x
// 10^k >= the value. A bar is off-scale when its mean exceeds kOffScaleFactor x the median of the
// non-zero absolute defined means (e.g. an HPHWIS MAE of 1e265 among MAEs of 1..40): it is drawn
// up to hi with a white notch and its value printed above the plot. A bar fills rows [min(row(0), row(v)), max(row(0), row(v)));
// an undefined value (n = 0) draws no bar and "n/a". Whiskers: +-std, black, at the bar centre.
// Image width kBarLeft + n_groups * kBarGroupGap + n_bars * kBarPitch + kBarRight, height
// kBarTop + kBarHeight + kBarBottom (rotated bar labels, then group labels).
//
// Scatter (render_scatter; Figs. 5.1/5.5): panel p's square plot area has its top-left corner at
// (kScatterLeft + p * kScatterPitch, kScatterTop) and side kScatterSize. Both axes share one range
// [lo, hi] (scatter_range: min/max over truth and estimate, padded by 5 % of the span; span 0 ->
// +-1), so the red y = x line (BGR (0, 0, 220)) is the diagonal. Point (t, e) is a filled disc of
// radius 3 centred at
//   (left + round((t - lo) / (hi - lo) * kScatterSize), top + kScatterSize - round((e - lo) / (hi - lo) * kScatterSize)).
// A point flagged `square` (FTG agents in the report) is a filled square of half-side 3 at the
// same centre instead; a point with an entry in `point_color` is drawn in that colour instead of
// the panel's. Grid lines at the multiples of nice_ceil((hi - lo) / 5) inside [lo, hi].
// Image width kScatterLeft + n_panels * kScatterPitch, height kScatterTop + kScatterSize + 50.
//
// Cumulative IS ratios (render_ratio_plot; Fig. 4.1): plot area columns [kRatioLeft, kRatioLeft +
// kRatioWidth], rows [kRatioTop, kRatioTop + kRatioHeight]. Step t of T_max (the longest curve's
// last step, >= 1) maps to column kRatioLeft + round(t / T_max * kRatioWidth); log10 value v to row
// kRatioTop + round((ymax - v) / (ymax - ymin) * kRatioHeight) with ymin = floor(min finite v) and
// ymax = ceil(max finite v) (ymax - ymin >= 1). A curve stops at its first non-finite value; a
// terminated trajectory gets an "x" (curve colour, half-size 4) at its last point. Image
// width kRatioLeft + kRatioWidth + 30, height kRatioTop + kRatioHeight + 50. A '\n' in the title
// starts a second, smaller title line.
#pragma once

#include <Eigen/Core>
#include <filesystem>
#include <string>
#include <vector>

#include "f1ope/eval/metrics.hpp"
#include "f1ope/eval/method_names.hpp"
#include "f1ope/map/render.hpp"

namespace f1ope::eval {

/// Raw 8-bit BGR pixels, row-major (pixel (x, y) at 3 * (y * width + x)).
struct Image8 {
  int width = 0, height = 0;
  std::vector<unsigned char> bgr;
  map::Bgr at(int x, int y) const {
    const std::size_t i = 3 * (static_cast<std::size_t>(y) * static_cast<std::size_t>(width) + x);
    return {bgr[i], bgr[i + 1], bgr[i + 2]};
  }
};
/// Encodes as PNG and writes atomically. Throws IoError (eval.E1604) when encoding fails.
void write_png(const std::filesystem::path& png, const Image8& image);

/// Family colours (matplotlib tab10): Simulation red, Model-based orange, FQE green, IS blue
/// (BGR (180, 119, 31)), DR purple, Other grey.
map::Bgr family_color(Family f);

// --- Bar chart ------------------------------------------------------------------------------
constexpr int kBarLeft = 70, kBarTop = 60, kBarHeight = 300, kBarPitch = 40, kBarInset = 6, kBarGroupGap = 24,
              kBarRight = 20, kBarBottom = 150;
constexpr double kOffScaleFactor = 100.0;

struct Bar {
  std::string label;
  MeanStd value;  ///< n = 0: undefined
  map::Bgr color{180, 119, 31};
};
struct BarGroup {
  std::string label;
  std::vector<Bar> bars;
};
struct BarChart {
  std::string title, y_label;
  std::vector<BarGroup> groups;
  bool src_axis = false;  ///< fixed [-1, 1] axis (SRC)
  std::vector<std::pair<std::string, map::Bgr>> legend;  ///< drawn top right when non-empty
};
struct BarAxis {
  double lo = 0.0, hi = 1.0;
};
/// Axis range of a chart (see the contract above).
BarAxis bar_axis(const BarChart& chart);
/// Smallest {1, 2, 2.5, 5} x 10^k >= v (v > 0); 1 for v <= 0.
double nice_ceil(double v);
/// True when `value` is off-scale for the chart (see the contract above).
bool bar_off_scale(const BarChart& chart, double value);
Image8 render_bar_chart(const BarChart& chart);

// --- Scatter --------------------------------------------------------------------------------
constexpr int kScatterLeft = 60, kScatterTop = 50, kScatterSize = 260, kScatterPitch = 320;

struct ScatterPanel {
  std::string title;
  std::vector<double> truth, estimate;  ///< same size; one point per agent
  std::vector<bool> square;             ///< per point: square marker (empty: all discs)
  std::vector<map::Bgr> point_color;    ///< per point: marker colour (empty: `color` for all)
  std::vector<std::string> agents;      ///< per point: the agent it stands for (not drawn; may be empty)
  map::Bgr color{180, 119, 31};
  int n_left_out = 0;  ///< agents without a finite estimate (noted under the panel)
};
struct ScatterRange {
  double lo = -1.0, hi = 1.0;
};
ScatterRange scatter_range(const ScatterPanel& panel);
Image8 render_scatter(const std::vector<ScatterPanel>& panels, const std::string& title);

// --- Cumulative IS ratios -------------------------------------------------------------------
constexpr int kRatioLeft = 70, kRatioTop = 50, kRatioWidth = 640, kRatioHeight = 360;

struct RatioCurve {
  Eigen::VectorXd log10_ratio;  ///< t = 0..T: log10 of the cumulative IS ratio p_{0:t}
  bool terminated = false;      ///< ended by a termination (not truncation): marked with "x"
  map::Bgr color{180, 119, 31};
};
Image8 render_ratio_plot(const std::vector<RatioCurve>& curves, const std::string& title);

}  // namespace f1ope::eval
