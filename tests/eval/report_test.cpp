// Benchmark report: mean +- std formatting, Table 5.x-style rows grouped by family with the best
// value per column in bold, the cross-family table, scatter panels, and the report directory
// (results.json, results.csv, report.md, every PNG referenced).
#include "f1ope/eval/report.hpp"

#include <gtest/gtest.h>

#include <limits>

#include <nlohmann/json.hpp>

#include "data/synthetic_dataset.hpp"
#include "f1ope/core/atomic_file.hpp"
#include "f1ope/core/provenance.hpp"
#include "f1ope/core/version.hpp"
#include "f1ope/nn/cpu_dispatch.hpp"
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

TEST(Report, RewardTableBoldsBestPerColumn) {
  // SRC best = max (b), R@1 best = min (tie a and c at 0.5 -> both bold), MAE best = min (c).
  // Unknown names: family "Other", named on the first row only, appearance order.
  const std::vector<CellResult> cells = {cell("a", "progress", 0.5, 0.5, 3.0), cell("b", "progress", 0.9, 1.0, 2.0),
                                         cell("c", "progress", -0.2, 0.5, 1.0), cell("a", "lifetime", 0.1, 0.0, 0.0)};
  const std::string t = reward_table_markdown(cells, "progress");
  EXPECT_NE(t.find("| Family | Method | SRC ↑ | R@1 ↓ | MAE ↓ | seeds |"), std::string::npos) << t;
  EXPECT_NE(t.find("| Other | a | 0.500 ± 0.100 | **0.500 ± 0.000** | 3.000 ± 0.250 | 2 |"), std::string::npos) << t;
  EXPECT_NE(t.find("|  | b | **0.900 ± 0.100** | 1.000 ± 0.000 | 2.000 ± 0.250 | 2 |"), std::string::npos) << t;
  EXPECT_NE(t.find("|  | c | -0.200 ± 0.100 | **0.500 ± 0.000** | **1.000 ± 0.250** | 2 |"), std::string::npos) << t;
  EXPECT_EQ(t.find("lifetime"), std::string::npos);
  // 2 header lines + 3 rows.
  EXPECT_EQ(std::count(t.begin(), t.end(), '\n'), 5);
  // An undefined SRC (n = 0) is shown as n/a and never bold; unscorable seeds are flagged.
  std::vector<CellResult> u = {cell("a", "progress", 0.5, 0.5, 3.0)};
  u[0].summary.spearman = {0.0, 0.0, 0};
  u[0].runs[1].reset();
  const std::string tu = reward_table_markdown(u, "progress");
  EXPECT_NE(tu.find("| Other | a | n/a | **0.500 ± 0.000** | **3.000 ± 0.250** | 1 of 2 (not scorable"),
            std::string::npos)
      << tu;
}

TEST(Report, RewardTableGroupsRowsByFamilyInNamesOrder) {
  // Given scrambled; expected: Simulation, Model-based (nm-mse before adm5), FQE, IS (wis before
  // tpdwis), DR, Other.
  std::vector<CellResult> cells;
  for (const char* m : {"tpdwis", "mystery", "dr-wis", "adm5", "fqe-dd", "simulation", "wis", "nm-mse"})
    cells.push_back(cell(m, "progress", 0.1, 1.0, 1.0));
  const std::string t = reward_table_markdown(cells, "progress");
  const char* rows[] = {"| Simulation | Simulation |", "| Model-based | NM(MSE) |", "|  | ADM(5) |", "| FQE | FQE-DD |",
                        "| IS | WIS |", "|  | TPDWIS |", "| DR | DR-WIS |", "| Other | mystery |"};
  std::size_t pos = 0;
  for (const char* r : rows) {
    const std::size_t p = t.find(r);
    ASSERT_NE(p, std::string::npos) << r << "\n" << t;
    EXPECT_GT(p, pos) << r << "\n" << t;
    pos = p;
  }
  // All equal: every value bold.
  EXPECT_NE(t.find("| IS | WIS | **0.100 ± 0.100** | **1.000 ± 0.000** | **1.000 ± 0.250** | 2 |"), std::string::npos)
      << t;
}

TEST(Report, CrossFamilyTablePicksTheBestOfEachFamily) {
  // progress: IS best SRC tpdwis 0.9 (> wis 0.5); DR only dr-wis 0.95 -> bold (best family).
  // lifetime: IS only wis 0.7 (bold, DR absent -> n/a). MAE: lowest per family.
  const std::vector<CellResult> cells = {cell("wis", "progress", 0.5, 2.0, 1.0), cell("tpdwis", "progress", 0.9, 3.0, 4.0),
                                         cell("dr-wis", "progress", 0.95, 1.0, 5.0),
                                         cell("wis", "lifetime", 0.7, 0.0, 2.0)};
  const std::string s = cross_family_table_markdown(cells, Metric::kSrc);
  EXPECT_NE(s.find("| Family | progress | lifetime |\n|---|---|---|\n"), std::string::npos) << s;
  EXPECT_NE(s.find("| IS | TPDWIS 0.900 ± 0.100 | **WIS 0.700 ± 0.100** |"), std::string::npos) << s;
  EXPECT_NE(s.find("| DR | **DR-WIS 0.950 ± 0.100** | n/a |"), std::string::npos) << s;
  const std::string m = cross_family_table_markdown(cells, Metric::kMae);
  EXPECT_NE(m.find("| IS | **WIS 1.000 ± 0.250** | **WIS 2.000 ± 0.250** |"), std::string::npos) << m;
  EXPECT_NE(m.find("| DR | DR-WIS 5.000 ± 0.250 | n/a |"), std::string::npos) << m;
  EXPECT_EQ(best_of_family(cells, "progress", Family::kIs, Metric::kRegret)->method, "wis");
  EXPECT_EQ(best_of_family(cells, "lifetime", Family::kDr, Metric::kSrc), nullptr);
  // Bars of the cross-family chart: one group per reward, one bar per family present there.
  const BarChart c = cross_family_bar_chart(cells, Metric::kSrc);
  ASSERT_EQ(c.groups.size(), 2u);
  ASSERT_EQ(c.groups[0].bars.size(), 2u);
  EXPECT_EQ(c.groups[0].bars[0].label, "TPDWIS");
  EXPECT_EQ(c.groups[1].bars.size(), 1u);
  ASSERT_EQ(c.legend.size(), 2u);
  EXPECT_EQ(c.legend[1].first, "DR");
}

TEST(Report, SummaryTableHasOneRowPerMethodAndOneColumnPerReward) {
  std::vector<CellResult> cells = {cell("tpdwis", "progress", 0.974, 1.605, 2.0), cell("simulation", "progress", -0.2, 3.0, 4.0),
                                   cell("tpdwis", "lifetime", 0.5, 0.0, 3.1e265)};
  cells[0].summary.spearman.n = 0;  // undefined
  const std::string t = summary_table_markdown(cells);
  EXPECT_EQ(t,
            "| Method | progress SRC / R@1 / MAE | lifetime SRC / R@1 / MAE |\n|---|---|---|\n"
            "| Simulation | -0.20 / 3.00 / 4.00 | |\n"
            "| TPDWIS | n/a / 1.60 / 2.00 | 0.50 / 0.00 / 3.1e+265 |\n");
}

TEST(Report, ScatterPanelsUseTheBestSrcMethodPerFamilyAndMeanOverSeeds) {
  std::vector<CellResult> cells = {cell("wis", "progress", 0.5, 0.0, 0.0), cell("tpdwis", "progress", 0.9, 0.0, 0.0),
                                   cell("simulation", "progress", -0.2, 0.0, 0.0)};
  // tpdwis: agent A estimates 1.0 and 3.0 over the two seeds -> 2.0; agent B overflowed in both.
  for (auto& f : cells[1].estimates) {
    AgentEstimateEntry b;
    b.agent = "B";
    b.mean = std::numeric_limits<double>::infinity();
    f.agents.push_back(b);
  }
  cells[1].estimates[0].agents[0].mean = 1.0;
  cells[1].estimates[1].agents[0].mean = 3.0;
  const std::vector<std::pair<std::string, double>> truth = {{"A", 5.0}, {"B", 6.0}, {"C", 7.0}};
  const std::vector<ScatterPanel> p = scatter_panels(cells, "progress", truth);
  ASSERT_EQ(p.size(), 2u);  // Simulation, IS (best = TPDWIS)
  EXPECT_EQ(p[0].title.rfind("Simulation", 0), 0u) << p[0].title;
  EXPECT_EQ(p[1].title.rfind("TPDWIS", 0), 0u) << p[1].title;
  ASSERT_EQ(p[1].truth.size(), 1u);
  EXPECT_DOUBLE_EQ(p[1].truth[0], 5.0);
  EXPECT_DOUBLE_EQ(p[1].estimate[0], 2.0);
  EXPECT_EQ(p[1].n_left_out, 1);  // B; C has no estimate at all
  EXPECT_EQ(p[0].color.b, family_color(Family::kSimulation).b);
  EXPECT_TRUE(p[1].square.size() == 1 && !p[1].square[0]);  // no eval dataset: discs
  // With the eval dataset: its FTG agent gets a square marker, a PP agent a disc.
  const data::Dataset eval = test::small_dataset(8);
  const std::string ftg = test::small_agents()[2].name, pp = test::small_agents()[0].name;
  for (auto& f : cells[1].estimates) {
    f.agents[0].agent = ftg;
    f.agents[1].agent = pp;
    f.agents[1].mean = 4.0;
  }
  const auto q = scatter_panels(cells, "progress", {{ftg, 1.0}, {pp, 2.0}}, &eval);
  ASSERT_EQ(q[1].square.size(), 2u);
  EXPECT_TRUE(q[1].square[0]);
  EXPECT_FALSE(q[1].square[1]);
}

TEST(Report, WritesResultsJsonCsvMarkdownAndEveryPlot) {
  const fs::path dir = test::temp_dir("report_dir");
  std::vector<CellResult> cells = {cell("wis", "progress", 0.5, 0.5, 3.0), cell("tpdwis", "progress", 0.9, 1.0, 2.0),
                                   cell("simulation", "progress", 0.2, 1.0, 2.0), cell("wis", "lifetime", 0.1, 0.0, 0.5)};
  cells[0].runs[1].reset();
  cells[0].errors[1] = "overflow";
  BenchmarkConfig cfg;
  cfg.profile = "quick";
  cfg.methods = {"wis", "tpdwis", "simulation"};
  cfg.rewards = {"progress", "lifetime"};
  cfg.seeds = {0, 1};
  cfg.min_group = 1;  // the tiny dataset: every eval start has a training start nearby
  cfg.group_fallback = "nearest";
  BenchmarkInputs in;
  in.train = test::small_dataset();
  in.eval = test::small_dataset(8);
  in.train_path = "/d/train.h5";
  in.eval_path = "/d/eval.h5";
  in.ground_truth_path = dir / "gt.json";
  write_file_atomically(in.ground_truth_path,
                        R"({"progress": {"A": {"mean": 2.0}}, "lifetime": {"A": {"mean": 1.0}}})");
  in.map_path = test::source_path("maps/lab_circuit/lab_circuit.yaml").string();
  in.data_hash = "00ff";
  const ReportFiles files = write_report(dir, cells, cfg, in);

  const auto j = nlohmann::json::parse(read_file(dir / "results.json"));
  EXPECT_EQ(j["format"], "f1ope.benchmark.results.v1");
  EXPECT_EQ(j["config"]["profile"], "quick");
  EXPECT_EQ(j["data"]["hash"], "00ff");
  EXPECT_EQ(j["composition"]["train"]["trajectories"], 7);  // small_dataset: 7 trajectories
  ASSERT_EQ(j["results"].size(), 4u);
  // Provenance: code, build, kernel path, machine and run.
  const auto& prov = j["provenance"];
  EXPECT_EQ(prov["f1ope_version"], version());
  EXPECT_EQ(prov["commit"], build_info().commit);
  EXPECT_EQ(prov["source_hash"], build_info().source_hash);
  EXPECT_EQ(prov["simd_path"], nn::kernel_path());
  EXPECT_EQ(prov["cpu_model"], cpu_model());
  EXPECT_GE(prov["threads"].get<int>(), 1);
  EXPECT_EQ(prov["date_utc"].get<std::string>().size(), 20u);
  EXPECT_FALSE(prov["command_line"].get<std::string>().empty());
  EXPECT_EQ(prov["config_hash"].get<std::string>().size(), 16u);
  EXPECT_EQ(j["results"][1]["method"], "tpdwis");
  EXPECT_DOUBLE_EQ(j["results"][1]["spearman"]["mean"].get<double>(), 0.9);
  EXPECT_DOUBLE_EQ(j["results"][1]["mae"]["std"].get<double>(), 0.25);
  EXPECT_EQ(j["results"][0]["per_seed"][1]["error"], "overflow");
  EXPECT_DOUBLE_EQ(j["results"][0]["per_seed"][0]["estimates"]["A"]["mean"].get<double>(), 1.25);

  const std::string csv = read_file(dir / "results.csv");
  // A provenance comment line (no date, no thread count: byte-comparable between reruns), then the header.
  const std::string first = csv.substr(0, csv.find('\n'));
  EXPECT_EQ(first.rfind("# f1ope " + std::string(version()) + " commit " + build_info().commit + " build ", 0), 0u)
      << first;
  EXPECT_NE(first.find(std::string(" simd ") + nn::kernel_path() + " cpu "), std::string::npos) << first;
  const std::string rest = csv.substr(first.size() + 1);
  EXPECT_EQ(rest.substr(0, rest.find('\n')), "method,reward,metric,mean,std,n");
  EXPECT_NE(csv.find("tpdwis,progress,spearman,0.90000000000000002,0.10000000000000001,2\n"), std::string::npos) << csv;
  EXPECT_NE(csv.find("wis,lifetime,mae,0.5,0.25,2\n"), std::string::npos) << csv;
  EXPECT_EQ(std::count(csv.begin(), csv.end(), '\n'), 2 + 4 * 3);

  const std::string md = read_file(dir / "report.md");
  EXPECT_NE(md.find("### Table 1: reward `progress`"), std::string::npos) << md;
  EXPECT_NE(md.find("### Table 2: reward `lifetime`"), std::string::npos) << md;
  EXPECT_NE(md.find("| IS | WIS | 0.500 ± 0.100 | **0.500 ± 0.000** | 3.000 ± 0.250 | 1 of 2"), std::string::npos)
      << md;
  EXPECT_NE(md.find("|  | TPDWIS | **0.900 ± 0.100** | 1.000 ± 0.000 | **2.000 ± 0.250** | 2 |"), std::string::npos)
      << md;
  EXPECT_NE(md.find("| IS | WIS | **0.100 ± 0.100** | **0.000 ± 0.000** | **0.500 ± 0.250** | 2 |"), std::string::npos)
      << md;
  EXPECT_LT(md.find("| Simulation | Simulation |"), md.find("| IS | WIS |"));  // family order
  EXPECT_NE(md.find("## Cross-family comparison (§5.3)"), std::string::npos);
  EXPECT_NE(md.find("## Summary"), std::string::npos);
  EXPECT_NE(md.find("| Nr. Trajectories | 7 | 7 | 14 |"), std::string::npos) << md;  // Table 3.4
  EXPECT_NE(md.find("\"profile\": \"quick\""), std::string::npos);

  // Every figure: 3 metrics x 2 rewards + 2 scatters + 3 cross-family + the Simulation gap
  // scatter + IS ratios + trajectories. The gap rollouts need the data's world, which the
  // synthetic dataset's YAML is not (gap_severity_test draws them).
  ASSERT_EQ(files.notes.size(), 1u);
  EXPECT_EQ(files.notes.front().rfind("gap_rollouts.png not drawn: ", 0), 0u) << files.notes.front();
  const std::vector<std::string> expected = {
      "src_progress.png", "r1_progress.png", "mae_progress.png", "scatter_progress.png", "src_lifetime.png",
      "r1_lifetime.png",  "mae_lifetime.png", "scatter_lifetime.png", "family_src.png", "family_r1.png",
      "family_mae.png",   "simulation_gap.png", "is_ratios.png",   "trajectories.png"};
  EXPECT_EQ(files.pngs.size(), expected.size());
  for (const auto& name : expected) {
    EXPECT_TRUE(fs::is_regular_file(dir / name)) << name;
    EXPECT_NE(md.find("](" + name + ")"), std::string::npos) << name;
    EXPECT_EQ(read_file(dir / name).substr(0, 8), std::string("\x89PNG\r\n\x1a\n", 8)) << name;
  }
  // The report references every PNG it wrote and only those; no temporary file is left behind.
  int links = 0;
  for (std::size_t p = md.find("!["); p != std::string::npos; p = md.find("![", p + 1)) ++links;
  EXPECT_EQ(links, static_cast<int>(expected.size()));
  for (const auto& e : fs::directory_iterator(dir))
    EXPECT_EQ(e.path().filename().string().find(".tmp"), std::string::npos) << e.path();
}

TEST(Report, MissingInputsLeaveFiguresOutWithANote) {
  const fs::path dir = test::temp_dir("report_notes");
  const std::vector<CellResult> cells = {cell("wis", "progress", 0.5, 0.5, 3.0)};
  BenchmarkConfig cfg;
  BenchmarkInputs in;
  in.train = test::small_dataset();
  in.eval = test::small_dataset(8);
  in.ground_truth_path = dir / "absent.json";
  in.map_path = (dir / "absent.yaml").string();
  const ReportFiles files = write_report(dir, cells, cfg, in);
  const std::string md = read_file(dir / "report.md");
  EXPECT_FALSE(fs::exists(dir / "scatter_progress.png"));
  EXPECT_FALSE(fs::exists(dir / "trajectories.png"));
  EXPECT_TRUE(fs::exists(dir / "src_progress.png"));
  EXPECT_EQ(md.find("](scatter_progress.png)"), std::string::npos);
  EXPECT_NE(md.find("## Notes"), std::string::npos);
  EXPECT_NE(md.find("- scatter_progress.png not drawn: "), std::string::npos) << md;
  EXPECT_NE(md.find("- trajectories.png not drawn (map "), std::string::npos) << md;
  EXPECT_GE(files.notes.size(), 2u);
}

TEST(Report, SrcBarChartGeometry) {
  const fs::path png = test::temp_dir("report_chart") / "src.png";
  // SRC +0.5 (bar from the zero line up to 1/4 of the plot height) and -1.0 (down to the bottom);
  // both IS family -> one group, IS blue.
  std::vector<CellResult> cells = {cell("wis", "progress", 0.5, 0.0, 0.0), cell("tpdwis", "progress", -1.0, 0.0, 0.0),
                                   cell("pdis", "lifetime", 0.9, 0.0, 0.0)};
  cells[0].summary.spearman.std = 0.0;
  cells[1].summary.spearman.std = 0.0;
  write_src_bar_chart(png, cells, "progress");
  const std::string bytes = read_file(png);
  ASSERT_GE(bytes.size(), 8u);
  EXPECT_EQ(bytes.substr(0, 8), std::string("\x89PNG\r\n\x1a\n", 8));
  const Image8 img = render_src_bar_chart(cells, "progress");
  EXPECT_EQ(img.width, kBarLeft + 1 * kBarGroupGap + 2 * kBarPitch + kBarRight);  // 2 progress methods, 1 family
  EXPECT_EQ(img.height, kBarTop + kBarHeight + kBarBottom);
  ASSERT_EQ(img.bgr.size(), static_cast<std::size_t>(img.width * img.height * 3));
  auto is_bar = [&](int x, int y) {
    const map::Bgr p = img.at(x, y);
    return p.b == 180 && p.g == 119 && p.r == 31;
  };
  const int zero = kBarTop + kBarHeight / 2;    // SRC 0
  const int half = kBarTop + kBarHeight / 4;    // SRC +0.5
  const int bottom = kBarTop + kBarHeight;      // SRC -1
  const int xa = kBarLeft + kBarInset + 3, xb = kBarLeft + kBarPitch + kBarInset + 3;
  EXPECT_TRUE(is_bar(xa, half));
  EXPECT_TRUE(is_bar(xa, zero - 2));
  EXPECT_FALSE(is_bar(xa, half - 1));
  EXPECT_FALSE(is_bar(xa, zero + 2));
  EXPECT_TRUE(is_bar(xb, zero + 2));
  EXPECT_TRUE(is_bar(xb, bottom - 1));
  EXPECT_FALSE(is_bar(xb, zero - 2));
  EXPECT_FALSE(is_bar(xb, bottom + 1));
  EXPECT_FALSE(is_bar(kBarLeft + kBarInset - 1, half + 2));  // left of the first bar
  EXPECT_FALSE(is_bar(kBarLeft + kBarPitch - kBarInset, half + 2));  // gap between bars
}
