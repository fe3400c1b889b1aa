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

/// "0.123 ± 0.045" (3 decimals); "n/a" when no run defined the metric.
std::string format_mean_std(const MeanStd& v);
/// Markdown table of one reward.
std::string reward_table_markdown(const std::vector<CellResult>& cells, const std::string& reward);
/// Writes results.json, results.csv, report.md atomically into dir.
void write_report(const std::filesystem::path& dir, const std::vector<CellResult>& cells,
                  const BenchmarkConfig& cfg, const BenchmarkInputs& inputs);

}  // namespace f1ope::eval
