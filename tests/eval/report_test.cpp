// Benchmark report: mean +- std formatting, Table 5.x-style rows with the best value per
// column in bold, and the report directory (results.json, results.csv, report.md).
#include "f1ope/eval/report.hpp"

#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "data/synthetic_dataset.hpp"
#include "f1ope/core/atomic_file.hpp"
#include "support/test_util.hpp"

using namespace f1ope;
using namespace f1ope::eval;
namespace fs = std::filesystem;

namespace {

CellResult cell(const std::string& method, const std::string& reward, double src, double r1, double mae) {
  CellResult c;
  c.method = method;
  c.reward = reward;
  c.seeds = {0, 1};
  Metrics m;
  m.spearman = src;
  m.regret_at_1 = r1;
  m.mae = mae;
  m.n_agents = 3;
  c.runs = {m, m};
  c.errors = {"", ""};
  EstimatesFile f;
  f.method = method;
  f.reward = reward;
  AgentEstimateEntry e;
  e.agent = "A";
  e.mean = 1.25;
  f.agents.push_back(e);
  c.estimates = {f, f};
  c.summary.spearman = {src, 0.1, 2};
  c.summary.regret_at_1 = {r1, 0.0, 2};
  c.summary.mae = {mae, 0.25, 2};
  return c;
}

}  // namespace

TEST(Report, FormatMeanStd) {
  EXPECT_EQ(format_mean_std({0.12345, 0.0456, 3}), "0.123 ± 0.046");
  EXPECT_EQ(format_mean_std({-1.0, 0.0, 1}), "-1.000 ± 0.000");
  EXPECT_EQ(format_mean_std({0.0, 0.0, 0}), "n/a");
  EXPECT_EQ(format_mean_std({3.1e12, 0.0, 1}), "3.100e+12 ± 0.000");
}

TEST(Report, MethodDisplayNames) {
  EXPECT_EQ(method_display_name("pdwis-c"), "PDWIS(C)");
  EXPECT_EQ(method_display_name("tpdwis"), "TPDWIS");
  EXPECT_EQ(method_display_name("dr-tpdwis"), "DR-TPDWIS");
  EXPECT_EQ(method_display_name("my-new-method"), "my-new-method");
}

TEST(Report, RewardTableBoldsBestPerColumn) {
  // SRC best = max (b), R@1 best = min (tie a and c at 0.5 -> both bold), MAE best = min (c).
  const std::vector<CellResult> cells = {cell("a", "progress", 0.5, 0.5, 3.0), cell("b", "progress", 0.9, 1.0, 2.0),
                                         cell("c", "progress", -0.2, 0.5, 1.0), cell("a", "lifetime", 0.1, 0.0, 0.0)};
  const std::string t = reward_table_markdown(cells, "progress");
  EXPECT_NE(t.find("| Method | SRC ↑ | R@1 ↓ | MAE ↓ | seeds |"), std::string::npos) << t;
  EXPECT_NE(t.find("| a | 0.500 ± 0.100 | **0.500 ± 0.000** | 3.000 ± 0.250 | 2 |"), std::string::npos) << t;
  EXPECT_NE(t.find("| b | **0.900 ± 0.100** | 1.000 ± 0.000 | 2.000 ± 0.250 | 2 |"), std::string::npos) << t;
  EXPECT_NE(t.find("| c | -0.200 ± 0.100 | **0.500 ± 0.000** | **1.000 ± 0.250** | 2 |"), std::string::npos) << t;
  EXPECT_EQ(t.find("lifetime"), std::string::npos);
  // 2 header lines + 3 rows.
  EXPECT_EQ(std::count(t.begin(), t.end(), '\n'), 5);
  // An undefined SRC (n = 0) is shown as n/a and never bold; unscorable seeds are flagged.
  std::vector<CellResult> u = {cell("a", "progress", 0.5, 0.5, 3.0)};
  u[0].summary.spearman = {0.0, 0.0, 0};
  u[0].runs[1].reset();
  const std::string tu = reward_table_markdown(u, "progress");
  EXPECT_NE(tu.find("| a | n/a | **0.500 ± 0.000** | **3.000 ± 0.250** | 1 of 2 (not scorable"), std::string::npos)
      << tu;
}

TEST(Report, WritesResultsJsonCsvAndMarkdown) {
  const fs::path dir = test::temp_dir("report_dir");
  std::vector<CellResult> cells = {cell("wis", "progress", 0.5, 0.5, 3.0), cell("tpdwis", "progress", 0.9, 1.0, 2.0),
                                   cell("wis", "lifetime", 0.1, 0.0, 0.5)};
  cells[0].runs[1].reset();
  cells[0].errors[1] = "overflow";
  BenchmarkConfig cfg;
  cfg.profile = "quick";
  cfg.methods = {"wis", "tpdwis"};
  cfg.rewards = {"progress", "lifetime"};
  cfg.seeds = {0, 1};
  BenchmarkInputs in;
  in.train = test::small_dataset();
  in.eval = test::small_dataset(8);
  in.train_path = "/d/train.h5";
  in.eval_path = "/d/eval.h5";
  in.ground_truth_path = "/d/ground_truth.json";
  in.data_hash = "00ff";
  write_report(dir, cells, cfg, in);

  const auto j = nlohmann::json::parse(read_file(dir / "results.json"));
  EXPECT_EQ(j["format"], "f1ope.benchmark.results.v1");
  EXPECT_EQ(j["config"]["profile"], "quick");
  EXPECT_EQ(j["data"]["hash"], "00ff");
  EXPECT_EQ(j["composition"]["train"]["trajectories"], 7);  // small_dataset: 7 trajectories
  ASSERT_EQ(j["results"].size(), 3u);
  EXPECT_EQ(j["results"][1]["method"], "tpdwis");
  EXPECT_DOUBLE_EQ(j["results"][1]["spearman"]["mean"].get<double>(), 0.9);
  EXPECT_DOUBLE_EQ(j["results"][1]["mae"]["std"].get<double>(), 0.25);
  EXPECT_EQ(j["results"][0]["per_seed"][1]["error"], "overflow");
  EXPECT_DOUBLE_EQ(j["results"][0]["per_seed"][0]["estimates"]["A"]["mean"].get<double>(), 1.25);

  const std::string csv = read_file(dir / "results.csv");
  EXPECT_EQ(csv.substr(0, csv.find('\n')), "method,reward,metric,mean,std,n");
  EXPECT_NE(csv.find("tpdwis,progress,spearman,0.90000000000000002,0.10000000000000001,2\n"), std::string::npos) << csv;
  EXPECT_NE(csv.find("wis,lifetime,mae,0.5,0.25,2\n"), std::string::npos) << csv;
  EXPECT_EQ(std::count(csv.begin(), csv.end(), '\n'), 1 + 3 * 3);

  const std::string md = read_file(dir / "report.md");
  EXPECT_NE(md.find("## Table 1: reward `progress`"), std::string::npos) << md;
  EXPECT_NE(md.find("## Table 2: reward `lifetime`"), std::string::npos) << md;
  EXPECT_NE(md.find("| TPDWIS | **0.900 ± 0.100** | 1.000 ± 0.000 | **2.000 ± 0.250** | 2 |"), std::string::npos)
      << md;
  EXPECT_NE(md.find("| WIS | **0.100 ± 0.100** | **0.000 ± 0.000** | **0.500 ± 0.250** | 2 |"), std::string::npos)
      << md;
  EXPECT_NE(md.find("Dataset composition (Table 3.4)"), std::string::npos);
  EXPECT_NE(md.find("](src_progress.png)"), std::string::npos);
  EXPECT_TRUE(fs::is_regular_file(dir / "src_progress.png"));
  EXPECT_TRUE(fs::is_regular_file(dir / "src_lifetime.png"));
  EXPECT_NE(md.find("\"profile\": \"quick\""), std::string::npos);
}

TEST(Report, SrcBarChartGeometry) {
  const fs::path png = test::temp_dir("report_chart") / "src.png";
  // SRC +0.5 (bar from the zero line up to 1/4 of the plot height) and -1.0 (down to the bottom).
  std::vector<CellResult> cells = {cell("a", "progress", 0.5, 0.0, 0.0), cell("b", "progress", -1.0, 0.0, 0.0),
                                   cell("c", "lifetime", 0.9, 0.0, 0.0)};
  cells[0].summary.spearman.std = 0.0;
  cells[1].summary.spearman.std = 0.0;
  write_src_bar_chart(png, cells, "progress");
  const std::string bytes = read_file(png);
  ASSERT_GE(bytes.size(), 8u);
  EXPECT_EQ(bytes.substr(0, 8), std::string("\x89PNG\r\n\x1a\n", 8));
  const Image8 img = render_src_bar_chart(cells, "progress");
  EXPECT_EQ(img.width, kChartLeft + 2 * kChartBarPitch + 20);  // 2 progress methods
  EXPECT_EQ(img.height, kChartTop + kChartHeight + 110);
  ASSERT_EQ(img.bgr.size(), static_cast<std::size_t>(img.width * img.height * 3));
  auto is_bar = [&](int x, int y) {
    const unsigned char* p = &img.bgr[static_cast<std::size_t>(3 * (y * img.width + x))];
    return p[0] == 180 && p[1] == 119 && p[2] == 31;
  };
  const int zero = kChartTop + kChartHeight / 2;                // SRC 0
  const int half = kChartTop + kChartHeight / 4;                // SRC +0.5
  const int bottom = kChartTop + kChartHeight;                  // SRC -1
  const int xa = kChartLeft + kChartBarPitch / 2 + 3, xb = kChartLeft + kChartBarPitch + kChartBarPitch / 2 + 3;
  EXPECT_TRUE(is_bar(xa, half + 2));
  EXPECT_TRUE(is_bar(xa, zero - 2));
  EXPECT_FALSE(is_bar(xa, half - 3));
  EXPECT_FALSE(is_bar(xa, zero + 3));
  EXPECT_TRUE(is_bar(xb, zero + 3));
  EXPECT_TRUE(is_bar(xb, bottom - 2));
  EXPECT_FALSE(is_bar(xb, zero - 3));
  EXPECT_FALSE(is_bar(kChartLeft + 2, half + 2));  // gap between bars
}
