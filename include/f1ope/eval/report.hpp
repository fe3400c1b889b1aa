// Benchmark report directory (issue 8, thesis §5): results.json, results.csv and report.md with
//  - one Table 5.x-style table per reward: rows grouped by family (Simulation, Model-based, FQE,
//    IS, DR, Other; method_names.hpp order), columns SRC / R@1 / MAE as mean +- population std
//    over seeds and the number of scored seeds; best per reward and column in bold (max SRC, min
//    R@1, min MAE, compared on the rounded values shown);
//  - a cross-family table like §5.3: the best method of each family per reward and metric;
//  - the dataset composition (Table 3.4) and the configuration;
//  - PNG plots (plots.hpp), each referenced from report.md: per reward src_/r1_/mae_<reward>.png
//    (bars per method grouped by family, Figs. 5.2-5.4, 5.8-5.13) and scatter_<reward>.png (estimate
//    vs ground truth of the best-SRC method of each family, Figs. 5.1/5.5); family_src/r1/mae.png
//    (best of each family per reward, Figs. 5.14-5.16); is_ratios.png (Fig. 4.1) and
//    trajectories.png (Fig. 3.8).
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "f1ope/eval/benchmark.hpp"
#include "f1ope/eval/method_names.hpp"
#include "f1ope/eval/plots.hpp"

namespace f1ope::eval {

/// "0.123 ± 0.045" (3 decimals; |v| >= 1e6 in %.3e); "n/a" when no run defined the metric.
std::string format_mean_std(const MeanStd& v);

enum class Metric { kSrc, kRegret, kMae };
/// "SRC", "R@1", "MAE".
std::string metric_label(Metric m);
/// File-name key: "src", "r1", "mae".
std::string metric_key(Metric m);
/// The summary field of a metric.
const MeanStd& metric_value(const CellResult& c, Metric m);
/// True for SRC (higher is better).
bool higher_is_better(Metric m);

/// Cells of one reward in report order (families, then names.md order).
std::vector<const CellResult*> reward_cells(const std::vector<CellResult>& cells, const std::string& reward);
/// Rewards in first-appearance order.
std::vector<std::string> report_rewards(const std::vector<CellResult>& cells);
/// Best cell of `family` for a reward and metric (defined values only; ties: first in report
/// order); nullptr when the family has no defined value.
const CellResult* best_of_family(const std::vector<CellResult>& cells, const std::string& reward, Family family,
                                 Metric m);
/// Families present among the cells, in report order.
std::vector<Family> report_families(const std::vector<CellResult>& cells);

/// Markdown table of one reward: | Family | Method | SRC ↑ | R@1 ↓ | MAE ↓ | seeds |, the family
/// named on the first row of its group.
std::string reward_table_markdown(const std::vector<CellResult>& cells, const std::string& reward);
/// One-table summary of every method (report order) x reward: "| Method | <reward> SRC / R@1 / MAE
/// | ... |", means with 2 decimals (%.1e from 1e6), "n/a" when undefined (the README's format).
std::string summary_table_markdown(const std::vector<CellResult>& cells);
/// Cross-family table of one metric (§5.3): | Family | <reward> ... |, each cell "<best method>
/// <mean ± std>", the best family per reward in bold.
std::string cross_family_table_markdown(const std::vector<CellResult>& cells, Metric m);

/// Bars of one reward and metric: one group per family, one bar per method in report order,
/// coloured by family (SRC on the fixed [-1, 1] axis).
BarChart metric_bar_chart(const std::vector<CellResult>& cells, const std::string& reward, Metric m);
/// Best method of each family per reward (Figs. 5.14-5.16): one group per reward, one bar per
/// family, family colours and legend.
BarChart cross_family_bar_chart(const std::vector<CellResult>& cells, Metric m);
/// Scatter panels of one reward (Figs. 5.1/5.5): per family the best-SRC method, one point per
/// ground-truth agent at (V, mean over seeds of its finite estimates); agents without a finite
/// estimate are counted in n_left_out. `truth`: read_ground_truth of the reward. With `eval`,
/// agents of family FTG in it get square markers (as the thesis highlights agent groups, Fig. 5.5).
std::vector<ScatterPanel> scatter_panels(const std::vector<CellResult>& cells, const std::string& reward,
                                         const std::vector<std::pair<std::string, double>>& truth,
                                         const data::Dataset* eval = nullptr);

/// Fig. 4.1 for one target agent: per training trajectory i the log10 cumulative IS ratio
/// c(i, t) / ln 10 for t = 0..T_i, c = ope::is::cumulative_log_ratio (sum of log pi_e - log pi_b,
/// both action dims), coloured per behaviour agent (data::agent_color, the trajectories.png
/// colours), terminated trajectories marked. Throws like prepare_targets.
std::vector<RatioCurve> cumulative_is_ratio_curves(const BenchmarkInputs& in, const BenchmarkConfig& cfg,
                                                   const std::string& target);
/// The default Fig. 4.1 target: the first eval agent of family PP (as in the thesis), else the
/// first eval agent; empty when there is none.
std::string default_ratio_target(const data::Dataset& eval);

/// SRC bar chart of one reward (= render_bar_chart(metric_bar_chart(cells, reward, kSrc))).
Image8 render_src_bar_chart(const std::vector<CellResult>& cells, const std::string& reward);
/// render_src_bar_chart encoded as PNG. Throws IoError (eval.E1604) when encoding fails.
void write_src_bar_chart(const std::filesystem::path& png, const std::vector<CellResult>& cells,
                         const std::string& reward);

struct ReportFiles {
  std::vector<std::filesystem::path> pngs;  ///< every PNG written (each referenced in report.md)
  std::vector<std::string> notes;           ///< figures that could not be drawn, and why
};
/// Writes results.json, results.csv, report.md and the PNGs atomically into dir. A figure whose
/// inputs are missing (no ground-truth file, no map for the trajectories, no eval agent) is left
/// out with a note in report.md instead of failing the report.
ReportFiles write_report(const std::filesystem::path& dir, const std::vector<CellResult>& cells,
                         const BenchmarkConfig& cfg, const BenchmarkInputs& inputs);

}  // namespace f1ope::eval
