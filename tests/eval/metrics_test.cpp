#include "f1ope/eval/metrics.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <limits>

#include "f1ope/core/error.hpp"
#include "support/test_util.hpp"

namespace {

using namespace f1ope::eval;

Eigen::VectorXd vec(std::initializer_list<double> v) {
  Eigen::VectorXd x(static_cast<Eigen::Index>(v.size()));
  Eigen::Index i = 0;
  for (double d : v) x(i++) = d;
  return x;
}

void write(const std::filesystem::path& p, const std::string& s) {
  std::ofstream o(p);
  o << s;
}

TEST(Metrics, AverageRanksWithTies) {
  const Eigen::VectorXd r = average_ranks(vec({3.0, 1.0, 3.0, 2.0, 3.0}));
  // Sorted: 1 (rank 1), 2 (rank 2), three 3s share ranks 3,4,5 -> 4.
  EXPECT_EQ(r, vec({4, 1, 4, 2, 4}));
}

TEST(Metrics, SpearmanHandComputed) {
  // No ties: 1 - 6 * sum d^2 / (n (n^2 - 1)) with d = (0, -1, 1, 0): 1 - 12/60.
  EXPECT_NEAR(*spearman(vec({1, 2, 3, 4}), vec({10, 30, 20, 40})), 0.8, 1e-15);
  EXPECT_NEAR(*spearman(vec({1, 2, 3}), vec({3, 2, 1})), -1.0, 1e-15);
  // Ties: ranks (1, 2.5, 2.5, 4) and (1.5, 1.5, 3, 4): Pearson = 3.75 / 4.5.
  EXPECT_NEAR(*spearman(vec({1, 2, 2, 3}), vec({1, 1, 2, 3})), 3.75 / 4.5, 1e-15);
  // Constant estimate: undefined, not NaN.
  EXPECT_FALSE(spearman(vec({1, 2, 3}), vec({5, 5, 5})).has_value());
}

TEST(Metrics, RegretAndMaeHandComputed) {
  EXPECT_DOUBLE_EQ(regret_at_1(vec({1, 5, 3}), vec({2, 1, 9})), 2.0);
  EXPECT_DOUBLE_EQ(regret_at_1(vec({1, 5, 3}), vec({9, 1, 9})), 4.0);  // tie -> first
  EXPECT_DOUBLE_EQ(regret_at_1(vec({1, 5, 3}), vec({0, 7, 1})), 0.0);
  EXPECT_DOUBLE_EQ(regret_at_1(vec({-4, -1}), vec({1, 0})), 3.0);  // absolute units
  EXPECT_DOUBLE_EQ(mean_absolute_error(vec({1, 5, 3}), vec({2, 1, 9})), 11.0 / 3.0);
  const Metrics m = compute_metrics(vec({1, 5, 3}), vec({2, 1, 9}));
  // Ranks (1, 3, 2) vs (2, 1, 3): d = (-1, 2, -1) -> 1 - 6*6/24 = -0.5.
  EXPECT_NEAR(*m.spearman, -0.5, 1e-15);
  EXPECT_EQ(m.n_agents, 3);
}

TEST(Metrics, BadInputsThrow) {
  EXPECT_THROW_MSG(spearman(vec({1, 2}), vec({1, 2, 3})), f1ope::ShapeError,
                   "[f1ope.eval.E001] spearman: 2 ground-truth values but 3 estimates");
  EXPECT_THROW_MSG(spearman(vec({1}), vec({1})), f1ope::EstimationError,
                   "[f1ope.eval.E002] spearman: needs at least 2 agents, got 1");
  EXPECT_THROW_MSG(mean_absolute_error(vec({1, 2}), vec({1, std::nan("")})), f1ope::ConfigError,
                   "[f1ope.eval.E003] mean_absolute_error: estimates contain a non-finite value");
  EXPECT_THROW_MSG(summarize({}), f1ope::EstimationError, "[f1ope.eval.E004]");
}

TEST(Metrics, SummaryIsMeanAndPopulationStd) {
  Metrics a, b, c;
  a.spearman = 0.8;
  a.regret_at_1 = 1.0;
  a.mae = 2.0;
  b.spearman = 0.6;
  b.regret_at_1 = 3.0;
  b.mae = 4.0;
  c.spearman = std::nullopt;  // undefined run: left out of SRC only
  c.regret_at_1 = 2.0;
  c.mae = 3.0;
  const MetricsSummary s = summarize({a, b, c});
  EXPECT_NEAR(s.spearman.mean, 0.7, 1e-15);
  EXPECT_NEAR(s.spearman.std, 0.1, 1e-15);
  EXPECT_EQ(s.spearman.n, 2);
  EXPECT_NEAR(s.regret_at_1.mean, 2.0, 1e-15);
  EXPECT_NEAR(s.regret_at_1.std, std::sqrt(2.0 / 3.0), 1e-15);  // ddof 0
  EXPECT_NEAR(s.mae.std, std::sqrt(2.0 / 3.0), 1e-15);
}

TEST(Metrics, EstimatesFileRoundTripAndThesisFormat) {
  const auto dir = f1ope::test::temp_dir("metrics");
  EstimatesFile f;
  f.method = "tpdwis";
  f.variant = "equations";
  f.reward = "progress";
  f.gamma = 0.99;
  f.bootstrap_resamples = 200;
  f.bootstrap_seed = 7;
  f.bootstrap_level = 0.9;
  f.agents.push_back({"zeta", 1.5, 0.1, 1.3, 1.7, 50, 0, "ok", std::nullopt});
  f.agents.push_back({"alpha", std::numeric_limits<double>::infinity(), 0.0, std::nullopt, std::nullopt, 50, 50,
                      "overflow", 812.5});
  write_estimates(dir / "est.json", f);
  const EstimatesFile g = read_estimates(dir / "est.json");
  EXPECT_EQ(g.method, "tpdwis");
  EXPECT_EQ(g.reward, "progress");
  EXPECT_EQ(*g.bootstrap_resamples, 200);
  EXPECT_EQ(*g.bootstrap_seed, 7ULL);
  ASSERT_EQ(g.agents.size(), 2u);
  EXPECT_EQ(g.agents[0].agent, "zeta");  // file order kept
  EXPECT_DOUBLE_EQ(g.agents[0].mean, 1.5);
  EXPECT_DOUBLE_EQ(*g.agents[0].ci_high, 1.7);
  EXPECT_TRUE(std::isnan(g.agents[1].mean));  // null on disk
  EXPECT_DOUBLE_EQ(*g.agents[1].log_abs_value, 812.5);
  write(dir / "thesis.json", R"({"b": {"mean": 2.0, "std": 0.0}, "a": {"mean": 1.0, "std": 0.5}})");
  const EstimatesFile t = read_estimates(dir / "thesis.json");
  ASSERT_EQ(t.agents.size(), 2u);
  EXPECT_EQ(t.agents[0].agent, "b");
  EXPECT_DOUBLE_EQ(t.agents[1].std, 0.5);
  EXPECT_TRUE(t.reward.empty());
  write(dir / "bad.json", R"({"a": {"std": 1}})");
  EXPECT_THROW_MSG(read_estimates(dir / "bad.json"), f1ope::IoError, "agent 'a' has no numeric \"mean\"");
  write(dir / "broken.json", "{");
  EXPECT_THROW_MSG(read_estimates(dir / "broken.json"), f1ope::IoError, "[f1ope.eval.E010] estimates file");
  EXPECT_THROW_MSG(read_estimates(dir / "none.json"), f1ope::IoError, "cannot open");
}

TEST(Metrics, GroundTruthAndPairing) {
  const auto dir = f1ope::test::temp_dir("gt");
  write(dir / "gt.json", R"({"progress": {"b": {"mean": 3.0, "std": 1, "n": 50}, "a": {"mean": 1.0, "std": 1, "n": 50},
                              "c": {"mean": 2.0, "std": 1, "n": 50}}, "lifetime": {"a": {"mean": 9}}})");
  const auto gt = read_ground_truth(dir / "gt.json", "progress");
  ASSERT_EQ(gt.size(), 3u);
  EXPECT_EQ(gt[0].first, "b");
  EXPECT_THROW_MSG(read_ground_truth(dir / "gt.json", "checkpoint"), f1ope::ConfigError,
                   "no reward 'checkpoint' (present: progress, lifetime)");
  write(dir / "gt_bad.json", R"({"progress": {"a": {"std": 1}}})");
  EXPECT_THROW_MSG(read_ground_truth(dir / "gt_bad.json", "progress"), f1ope::IoError,
                   "[f1ope.eval.E014] ground-truth file");
  EstimatesFile e;
  e.agents.push_back({"a", 1.5, 0, {}, {}, 0, 0, "ok", {}});
  e.agents.push_back({"b", 2.5, 0, {}, {}, 0, 0, "ok", {}});
  const Paired p = pair_with_ground_truth(gt, e);
  ASSERT_EQ(p.agents.size(), 2u);
  EXPECT_EQ(p.agents[0], "b");  // GT order
  EXPECT_EQ(p.truth, vec({3.0, 1.0}));
  EXPECT_EQ(p.estimate, vec({2.5, 1.5}));
  ASSERT_EQ(p.missing.size(), 1u);
  EXPECT_EQ(p.missing[0], "c");
  e.agents[0].mean = std::nan("");
  e.agents[0].status = "overflow";
  EXPECT_THROW_MSG(pair_with_ground_truth(gt, e), f1ope::EstimationError,
                   "[f1ope.eval.E015] estimate of agent 'a' is not finite (status overflow)");
}

TEST(MetricsBadInput, ScoringChecksTheGroundTruthGamma) {
  // `benchmark --set gamma=0.5` scored against a gamma-0.99 ground truth must be refused.
  const auto dir = f1ope::test::temp_dir("gtgamma");
  write(dir / "gt.json", R"({"gamma": 0.99, "collection_id": "c1",
                              "progress": {"a": {"mean": 1.0, "std": 1, "n": 5}, "b": {"mean": 2.0, "std": 1, "n": 5}}})");
  const GroundTruthColumn gt = read_ground_truth(dir / "gt.json", "progress");
  ASSERT_TRUE(gt.gamma.has_value());
  EXPECT_EQ(*gt.gamma, 0.99);
  EXPECT_EQ(gt.collection_id, "c1");
  EXPECT_EQ(gt.size(), 2u);
  EstimatesFile e;
  e.method = "tpdwis";
  e.agents.push_back({"a", 1.5, 0, {}, {}, 0, 0, "ok", {}});
  e.agents.push_back({"b", 2.5, 0, {}, {}, 0, 0, "ok", {}});
  e.gamma = 0.99;
  EXPECT_EQ(pair_with_ground_truth(gt, e).agents.size(), 2u);
  e.gamma = 0.5;
  EXPECT_THROW_MSG(pair_with_ground_truth(gt, e), f1ope::ConfigError,
                   "[f1ope.data.E1704] scoring tpdwis: the estimates use gamma = 0.5 but ground truth");
  EXPECT_THROW_MSG(read_ground_truth(dir / "none.json", "lifetime"), f1ope::IoError, "none.json");
  EXPECT_THROW_MSG(read_ground_truth(dir / "gt.json", "lifetime"), f1ope::ConfigError, "(present: progress)");
}

}  // namespace
