#include "f1ope/data/ground_truth.hpp"

#include <gtest/gtest.h>

#include <cmath>

#include "data/synthetic_dataset.hpp"
#include "f1ope/core/atomic_file.hpp"
#include "f1ope/core/error.hpp"
#include "support/test_util.hpp"

using namespace f1ope;

namespace {
/// Lifetime-like rewards: 1 on every row except each trajectory's last (termination) row.
data::Dataset lifetime_dataset() {
  data::Dataset ds = test::small_dataset();
  for (data::Reward r : data::kAllRewards) ds.rewards[r].setZero();
  for (const auto& t : ds.trajectories)
    ds.rewards.lifetime.segment(t.start, t.length - 1).setOnes();
  return ds;
}
}  // namespace

TEST(GroundTruth, TrajectoryReturnsByClosedForm) {
  const data::Dataset ds = lifetime_dataset();
  const Eigen::VectorXd ret = data::trajectory_returns(ds, data::Reward::kLifetime, 0.9);
  ASSERT_EQ(ret.size(), 7);
  for (int i = 0; i < 7; ++i) {
    const int ones = 4 + i;  // lengths 5..11, last row zero
    EXPECT_NEAR(ret(i), (1 - std::pow(0.9, ones)) / (1 - 0.9), 1e-12) << i;
  }
}

TEST(GroundTruth, ReturnStatsArePopulationStats) {
  Eigen::VectorXd v(4);
  v << 1, 2, 3, 6;  // mean 3, deviations -2 -1 0 3 -> var 14/4
  const data::ReturnStats s = data::return_stats(v);
  EXPECT_DOUBLE_EQ(s.mean, 3.0);
  EXPECT_DOUBLE_EQ(s.std, std::sqrt(3.5));
  EXPECT_EQ(s.n, 4);
  EXPECT_EQ(data::return_stats(Eigen::VectorXd()).n, 0);
}

TEST(GroundTruth, PerEvalAgentAndReward) {
  const data::Dataset ds = lifetime_dataset();
  const data::GroundTruth gt = data::compute_ground_truth(ds);
  ASSERT_EQ(gt.size(), 4u);
  const std::string ftg = test::small_agents()[2].name;
  // Only the eval agent (FTG) is reported; it owns episodes 3, 4, 6 (lengths 8, 9, 11).
  ASSERT_EQ(gt.at("lifetime").size(), 1u);
  const data::ReturnStats& s = gt.at("lifetime").at(ftg);
  const double g = 0.99;
  const double r3 = (1 - std::pow(g, 7)) / (1 - g), r4 = (1 - std::pow(g, 8)) / (1 - g),
               r6 = (1 - std::pow(g, 10)) / (1 - g);
  const double mean = (r3 + r4 + r6) / 3;
  const double sd = std::sqrt(((r3 - mean) * (r3 - mean) + (r4 - mean) * (r4 - mean) + (r6 - mean) * (r6 - mean)) / 3);
  EXPECT_NEAR(s.mean, mean, 1e-12);
  EXPECT_NEAR(s.std, sd, 1e-12);
  EXPECT_EQ(s.n, 3);
  EXPECT_EQ(gt.at("progress").at(ftg).mean, 0.0);
  // All agents, and the min_trajectories filter (agent 0 has 2, agent 1 has 2 trajectories).
  data::GroundTruthOptions all;
  all.all_agents = true;
  EXPECT_EQ(data::compute_ground_truth(ds, all).at("checkpoint").size(), 3u);
  all.min_trajectories = 3;
  EXPECT_EQ(data::compute_ground_truth(ds, all).at("checkpoint").size(), 1u);
}

TEST(GroundTruth, JsonRoundTrip) {
  const data::GroundTruth gt = data::compute_ground_truth(test::small_dataset());
  const auto p = test::temp_dir("gt") / "gt.json";
  data::write_ground_truth(p, gt);
  const data::GroundTruth back = data::read_ground_truth(p);
  ASSERT_EQ(back.size(), gt.size());
  for (const auto& [reward, agents] : gt)
    for (const auto& [agent, s] : agents) {
      EXPECT_EQ(back.at(reward).at(agent).mean, s.mean);  // full precision
      EXPECT_EQ(back.at(reward).at(agent).std, s.std);
      EXPECT_EQ(back.at(reward).at(agent).n, s.n);
    }
}

TEST(GroundTruth, BadInputs) {
  data::GroundTruthOptions o;
  o.gamma = 1.5;
  EXPECT_THROW_MSG(data::compute_ground_truth(test::small_dataset(), o), ConfigError, "data.E301");
  const auto d = test::temp_dir("gtbad");
  write_file_atomically(d / "a.json", "{not json");
  EXPECT_THROW_MSG(data::read_ground_truth(d / "a.json"), IoError, "not valid JSON");
  write_file_atomically(d / "b.json", "{\"lifetime\": {\"agentA\": {\"mean\": 1.0}}}");
  EXPECT_THROW_MSG(data::read_ground_truth(d / "b.json"), IoError, "'lifetime/agentA' needs numeric");
  EXPECT_THROW_MSG(data::read_ground_truth(d / "none.json"), IoError, "none.json");
}

TEST(GroundTruth, RecordsGammaAndCollection) {
  data::Dataset ds = test::small_dataset();
  ds.meta.collection_id = "c0ffee";
  data::GroundTruthOptions o;
  o.gamma = 0.95;
  const data::GroundTruth gt = data::compute_ground_truth(ds, o);
  ASSERT_TRUE(gt.gamma.has_value());
  EXPECT_EQ(*gt.gamma, 0.95);
  EXPECT_EQ(gt.collection_id, "c0ffee");
  const auto p = test::temp_dir("gtmeta") / "gt.json";
  data::write_ground_truth(p, gt);
  const data::GroundTruth back = data::read_ground_truth(p);
  EXPECT_EQ(back.gamma, gt.gamma);
  EXPECT_EQ(back.collection_id, "c0ffee");
  EXPECT_EQ(back.size(), 4u);  // gamma/collection_id are not rewards
  // A dataset without an id gets the one write_dataset would record.
  ds.meta.collection_id.clear();
  EXPECT_EQ(data::compute_ground_truth(ds).collection_id, data::collection_id_of(ds.meta));
}

TEST(GroundTruthBadInput, GammaMismatchIsRefused) {
  // `benchmark --set gamma=0.5` against a gamma-0.99 ground truth.
  EXPECT_THROW_MSG(data::check_ground_truth_gamma(0.99, "data/ground_truth.json", 0.5, "benchmark"), ConfigError,
                   "[f1ope.data.E1704] benchmark: the estimates use gamma = 0.5 but ground truth "
                   "data/ground_truth.json was computed with gamma = 0.99; ");
  EXPECT_NO_THROW(data::check_ground_truth_gamma(0.99, "gt.json", 0.99, "score"));
  // An older file without gamma: a warning, the check is off.
  testing::internal::CaptureStderr();
  EXPECT_NO_THROW(data::check_ground_truth_gamma(std::nullopt, "old_gt.json", 0.5, "score"));
  EXPECT_NE(testing::internal::GetCapturedStderr().find("[f1ope.data.E1714] score: ground truth old_gt.json records no gamma"),
            std::string::npos);
  const auto d = test::temp_dir("gtgamma");
  write_file_atomically(d / "g.json", "{\"gamma\": 1.5, \"lifetime\": {}}");
  EXPECT_THROW_MSG(data::read_ground_truth(d / "g.json"), IoError, "\"gamma\" must be a number in (0, 1]");
  write_file_atomically(d / "n.json", "{\"lifetime\": {\"a\": {\"mean\": 1e999, \"std\": 0}}}");
  EXPECT_THROW(data::read_ground_truth(d / "n.json"), IoError);
}
