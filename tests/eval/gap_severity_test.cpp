// Sim-to-real gap figures and the gap-severity report: the agent groups of §5.2.1, the Fig.
// 5.5-style Simulation panels, the Fig. 5.6-style rollouts in both worlds, and the "estimator
// quality vs gap severity" tables, plot and files of a benchmark over several worlds.
#include "f1ope/eval/gap_severity.hpp"

#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "data/synthetic_dataset.hpp"
#include "f1ope/core/atomic_file.hpp"
#include "f1ope/eval/report.hpp"
#include "f1ope/map/track_map.hpp"
#include "support/test_util.hpp"

using namespace f1ope;
using namespace f1ope::eval;
namespace fs = std::filesystem;

namespace {

CellResult cell(const std::string& method, const std::string& reward, double src,
                const std::vector<std::pair<std::string, double>>& estimates = {}) {
  CellResult c;
  c.method = method;
  c.reward = reward;
  c.seeds = {0};
  Metrics m;
  m.spearman = src;
  c.runs = {m};
  c.errors = {""};
  EstimatesFile f;
  f.method = method;
  f.reward = reward;
  for (const auto& [a, v] : estimates) {
    AgentEstimateEntry e;
    e.agent = a;
    e.mean = v;
    f.agents.push_back(e);
  }
  c.estimates = {f};
  c.summary.spearman = {src, 0.0, 1};
  return c;
}

bool has_colour(const Image8& img, map::Bgr c) {
  for (int y = 0; y < img.height; ++y)
    for (int x = 0; x < img.width; ++x) {
      const map::Bgr p = img.at(x, y);
      if (p.b == c.b && p.g == c.g && p.r == c.r) return true;
    }
  return false;
}

const char* kShortPp = "pure_pursuit2_0.4_0.3_raceline4_0.3_0.5";
const char* kFastFtg = "StochasticContinousFTGAgent_0.5_2_0.7_0.03_0.1_5.0_0.3_0.5";

}  // namespace

TEST(GapSeverity, GroupsFollowTheThesisThresholds) {
  EXPECT_EQ(gap_group_of_name(kShortPp), GapGroup::kShortLookaheadPp);
  EXPECT_EQ(gap_group_of_name("pure_pursuit2_0.44_0.3_raceline1_0.3_0.5"), GapGroup::kShortLookaheadPp);
  EXPECT_EQ(gap_group_of_name("pure_pursuit2_0.5_0.5_raceline3_0.3_0.5"), GapGroup::kOther);  // 0.5 m is not < 0.5
  EXPECT_EQ(gap_group_of_name(kFastFtg), GapGroup::kFastFtg);                                   // k = 5 m
  EXPECT_EQ(gap_group_of_name("StochasticContinousFTGAgent_0.8_2_0.7_0.03_0.1_5.0_0.3_0.5"), GapGroup::kFastFtg);
  EXPECT_EQ(gap_group_of_name("StochasticContinousFTGAgent_1.0_1_0.2_0.03_0.1_5.0_0.3_0.5"), GapGroup::kOther);
  EXPECT_EQ(gap_group_of_name("not an agent"), GapGroup::kOther);
  EXPECT_EQ(gap_group_label(GapGroup::kFastFtg), "fast FTG");
  EXPECT_EQ(gap_group_label(GapGroup::kShortLookaheadPp), "short-lookahead PP");
}

TEST(GapSeverity, SimulationPanelsColourTheGroups) {
  const fs::path dir = test::temp_dir("gap_panels");
  const fs::path gt = dir / "gt.json";
  write_file_atomically(gt, std::string(R"({"progress": {")") + kShortPp + R"(": {"mean": 2.0}, ")" + kFastFtg +
                                R"(": {"mean": 9.0}, "pure_pursuit2_0.6_1.0_raceline2_0.3_0.5": {"mean": 5.0}}})");
  const std::vector<CellResult> cells = {
      cell("simulation", "progress", -0.5,
           {{kShortPp, 8.0}, {kFastFtg, 1.0}, {"pure_pursuit2_0.6_1.0_raceline2_0.3_0.5", 5.0}}),
      cell("wis", "progress", 0.9, {{kShortPp, 2.0}, {kFastFtg, 9.0}})};
  const data::Dataset eval = test::small_dataset(8);
  const auto panels = simulation_gap_panels(cells, {"progress", "lifetime"}, gt, eval);
  ASSERT_EQ(panels.size(), 1u);  // no Simulation cell for lifetime
  const ScatterPanel& p = panels.front();
  ASSERT_EQ(p.agents.size(), 3u);
  ASSERT_EQ(p.point_color.size(), 3u);
  for (std::size_t i = 0; i < 3; ++i) {
    const std::string& a = p.agents[i];
    const GapGroup g = a == kShortPp ? GapGroup::kShortLookaheadPp : a == kFastFtg ? GapGroup::kFastFtg : GapGroup::kOther;
    EXPECT_EQ(p.point_color[i].r, gap_group_color(g).r) << a;
    EXPECT_EQ(p.point_color[i].g, gap_group_color(g).g) << a;
    // The Simulation estimates, not WIS's.
    EXPECT_DOUBLE_EQ(p.estimate[i], a == kShortPp ? 8.0 : a == kFastFtg ? 1.0 : 5.0) << a;
    EXPECT_DOUBLE_EQ(p.truth[i], a == kShortPp ? 2.0 : a == kFastFtg ? 9.0 : 5.0) << a;
  }
  EXPECT_NE(p.title.find("SRC -0.50"), std::string::npos) << p.title;
  // Drawn in the group colours (the short-lookahead PP point above the diagonal).
  const Image8 img = render_scatter(panels, "t");
  EXPECT_TRUE(has_colour(img, gap_group_color(GapGroup::kShortLookaheadPp)));
  EXPECT_TRUE(has_colour(img, gap_group_color(GapGroup::kFastFtg)));
}

TEST(GapSeverity, RolloutsStartTogetherAndTheRealCarDrivesDifferently) {
  const auto track = std::make_shared<const map::TrackMap>(
      map::load_track_map(test::source_path("maps/lab_circuit/lab_circuit.yaml")));
  const sim::WorldConfig simw = sim::load_world_config(test::source_path("worlds/sim.yaml"));
  const sim::WorldConfig realw = sim::load_world_config(test::source_path("worlds/real.yaml"));
  const GapRollout g = gap_rollout(simw, realw, track, kFastFtg, 0, 11);
  EXPECT_EQ(g.group, GapGroup::kFastFtg);
  ASSERT_GT(g.sim.length(), 0);
  ASSERT_GT(g.real.length(), 0);
  // Same start point: the first recorded poses lie within a few centimetres.
  EXPECT_LT(std::hypot(g.sim.true_pose(0, 0) - g.real.true_pose(0, 0), g.sim.true_pose(0, 1) - g.real.true_pose(0, 1)),
            0.1);
  EXPECT_FALSE(g.sim.length() == g.real.length() && g.sim.true_pose.isApprox(g.real.true_pose));
  const Image8 img = render_gap_rollouts({g, g}, *track, 1);
  const map::Image one = map::render_track(*track, [] {
    map::RenderOptions o;
    o.scale = 1;
    return o;
  }());
  EXPECT_EQ(img.width, 2 * one.width);  // two panels side by side
  EXPECT_TRUE(has_colour(img, {200, 90, 30}));  // sim path
  EXPECT_TRUE(has_colour(img, {40, 40, 220}));  // real path
}

TEST(GapSeverity, ExamplesAreTheFirstEvalAgentOfEachGroup) {
  const data::Dataset eval = test::small_dataset(8);  // one eval agent: the fast FTG 0.5_2_0.7
  const auto ex = gap_group_examples(eval);
  ASSERT_EQ(ex.size(), 2u);
  EXPECT_EQ(ex[0], "");  // the short-lookahead PP of small_dataset is a training agent
  EXPECT_EQ(ex[1], kFastFtg);
}

TEST(GapSeverity, TablesPlotAndFilesOverWorlds) {
  WorldResult mild{"worlds/real-mild.yaml", "real-mild",
                   {cell("simulation", "progress", 0.9), cell("adm5", "progress", 0.8), cell("wis", "progress", 0.3),
                    cell("tpdwis", "progress", 0.5)},
                   {},
                   {}};
  mild.train.trajectories = 10;
  mild.train.terminations = 4;
  mild.train.transitions = 1800;
  mild.eval.trajectories = 10;
  mild.eval.terminations = 6;
  mild.eval.transitions = 1600;
  WorldResult harsh{"worlds/real-harsh.yaml", "real-harsh",
                    {cell("simulation", "progress", -0.2), cell("adm5", "progress", 0.7), cell("wis", "progress", 0.1)},
                    mild.train,
                    mild.eval};
  const std::vector<WorldResult> worlds = {mild, harsh};

  const std::string md = gap_severity_markdown(worlds);
  EXPECT_NE(md.find("| real-mild | 40 % / 60 % / 50 % | 170.00 |"), std::string::npos) << md;
  EXPECT_NE(md.find("| Simulation | Simulation 0.900 ± 0.000 | Simulation -0.200 ± 0.000 |"), std::string::npos) << md;
  EXPECT_NE(md.find("| IS | TPDWIS 0.500 ± 0.000 | WIS 0.100 ± 0.000 |"), std::string::npos) << md;  // best per family

  const BarChart chart = gap_severity_chart(worlds);
  ASSERT_EQ(chart.groups.size(), 2u);  // 1 reward x 2 worlds
  EXPECT_EQ(chart.groups[1].label, "progress: real-harsh");
  ASSERT_EQ(chart.groups[1].bars.size(), 3u);  // Simulation, Model-based, IS
  EXPECT_DOUBLE_EQ(chart.groups[1].bars[0].value.mean, -0.2);
  EXPECT_EQ(chart.groups[0].bars[2].label, "TPDWIS");
  EXPECT_TRUE(chart.src_axis);

  const fs::path dir = test::temp_dir("gap_report");
  BenchmarkConfig cfg;
  cfg.profile = "quick";
  const fs::path png = write_gap_severity_report(dir, worlds, cfg);
  EXPECT_EQ(read_file(png).substr(0, 8), std::string("\x89PNG\r\n\x1a\n", 8));
  const auto j = nlohmann::json::parse(read_file(dir / "gap_severity.json"));
  EXPECT_EQ(j["worlds"][1]["name"], "real-harsh");
  EXPECT_DOUBLE_EQ(j["worlds"][1]["spearman"]["simulation"]["progress"].get<double>(), -0.2);
  EXPECT_DOUBLE_EQ(j["worlds"][0]["terminations"]["total"].get<double>(), 0.5);
  const std::string report = read_file(dir / "report.md");
  EXPECT_NE(report.find("## Estimator quality vs gap severity"), std::string::npos);
  EXPECT_NE(report.find("](gap_severity.png)"), std::string::npos);
  EXPECT_NE(report.find("(worlds/real-harsh/report.md)"), std::string::npos);
}
