// Benchmark report directory (issue 8): results.json, results.csv and report.md with one
// Table 5.x-style table per reward (SRC, R@1, MAE as mean +- population std over seeds; best
// per column in bold: max SRC, min R@1, min MAE), the dataset composition (Table 3.4) and the
// configuration.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "f1ope/eval/benchmark.hpp"

namespace f1ope::eval {

/// Thesis-style display name of a registry method ("pdwis-c" -> "PDWIS(C)", "fqe-dd" -> "FQE-DD");
/// unknown names are returned unchanged.
std::string method_display_name(const std::string& method);
/// "0.123 ± 0.045" (3 decimals); "n/a" when no run defined the metric.
std::string format_mean_std(const MeanStd& v);
/// Markdown table of one reward.
std::string reward_table_markdown(const std::vector<CellResult>& cells, const std::string& reward);
/// Bar chart (PNG, OpenCV) of SRC mean per method for one reward (Figs. 5.2-5.4 style), with
/// +-std whiskers. Geometry (pixels): plot area rows [kChartTop, kChartTop + kChartHeight]
/// maps SRC +1 .. -1 linearly (0 at the middle); bar i spans columns
/// [kChartLeft + i*kChartBarPitch + 8, kChartLeft + (i+1)*kChartBarPitch - 8); image width
/// kChartLeft + n*kChartBarPitch + 20, height kChartTop + kChartHeight + 110 (labels below).
/// Bars are drawn in BGR (180, 119, 31), background white. Undefined SRC: no bar.
constexpr int kChartLeft = 60, kChartTop = 40, kChartHeight = 300, kChartBarPitch = 56;
/// The chart as raw 8-bit BGR pixels, row-major (pixel (x, y) at 3 * (y * width + x)).
struct Image8 {
  int width = 0, height = 0;
  std::vector<unsigned char> bgr;
};
Image8 render_src_bar_chart(const std::vector<CellResult>& cells, const std::string& reward);
/// render_src_bar_chart encoded as PNG. Throws IoError (eval.E130) when encoding fails.
void write_src_bar_chart(const std::filesystem::path& png, const std::vector<CellResult>& cells,
                         const std::string& reward);
/// Writes results.json, results.csv, report.md and src_<reward>.png atomically into dir.
void write_report(const std::filesystem::path& dir, const std::vector<CellResult>& cells,
                  const BenchmarkConfig& cfg, const BenchmarkInputs& inputs);

}  // namespace f1ope::eval
