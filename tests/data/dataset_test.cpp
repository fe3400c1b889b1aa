#include "f1ope/data/dataset.hpp"

#include <gtest/gtest.h>

#include "data/synthetic_dataset.hpp"
#include "f1ope/core/error.hpp"
#include "support/test_util.hpp"

using namespace f1ope;
using data::Dataset;
using data::EpisodeEnd;

TEST(Dataset, FromEpisodesTilesRowsInOrder) {
  const auto eps = test::small_episodes();
  const Dataset ds = Dataset::from_episodes(eps, test::small_agents());
  // Lengths 5..11 -> 5+6+...+11 = 56 rows.
  ASSERT_EQ(ds.num_rows(), 56);
  ASSERT_EQ(ds.num_trajectories(), 7);
  std::string err;
  EXPECT_TRUE(ds.validate(&err)) << err;
  Eigen::Index row = 0;
  for (int e = 0; e < 7; ++e) {
    const auto v = ds.trajectory(e);
    EXPECT_EQ(v.info.start, row);
    EXPECT_EQ(v.length(), 5 + e);
    EXPECT_EQ(v.termination(), 4 + e);
    EXPECT_EQ(v.terminal(), eps[static_cast<size_t>(e)].end != EpisodeEnd::kTruncated);
    EXPECT_EQ(v.info.end, eps[static_cast<size_t>(e)].end);
    EXPECT_EQ(v.info.start_index, e % 3);
    // Views return exactly the logged values.
    const auto& ep = eps[static_cast<size_t>(e)];
    EXPECT_TRUE(v.x() == ep.obs.x);
    EXPECT_TRUE(v.theta() == ep.obs.theta);
    EXPECT_TRUE(v.scans() == ep.obs.scans);
    EXPECT_TRUE(v.actions() == ep.delta_actions);
    EXPECT_TRUE(v.actions_absolute() == ep.abs_actions);
    EXPECT_TRUE(v.log_probs() == ep.log_prob);
    EXPECT_TRUE(v.t_action() == ep.t_action);
    EXPECT_TRUE(v.true_pose() == ep.true_pose);
    EXPECT_TRUE(v.observations().prev_speed == ep.obs.prev_speed);
    // Flags only on the last row, terminals for crashes, timeouts for truncations.
    for (Eigen::Index t = 0; t < v.length(); ++t) {
      const bool last = t == v.length() - 1;
      EXPECT_EQ(ds.terminals(row + t), last && v.terminal() ? 1 : 0);
      EXPECT_EQ(ds.timeouts(row + t), last && !v.terminal() ? 1 : 0);
      EXPECT_EQ(ds.trajectory_id(row + t), e);
    }
    EXPECT_EQ(v.reward(data::Reward::kLifetime).sum(), 0.0);  // zero until computed
    row += v.length();
  }
}

TEST(Dataset, AgentRowsAndTrajectories) {
  const Dataset ds = Dataset::from_episodes(test::small_episodes(), test::small_agents());
  // Agent 2 (FTG eval) owns episodes 3, 4, 6 with lengths 8, 9, 11 starting at rows 5+6+7=18, 26, 45.
  const std::string ftg = test::small_agents()[2].name;
  EXPECT_EQ(ds.agent_trajectories(ftg), (std::vector<Eigen::Index>{3, 4, 6}));
  const auto rows = ds.agent_rows(ftg);
  ASSERT_EQ(rows.size(), 8u + 9u + 11u);
  EXPECT_EQ(rows.front(), 18);
  EXPECT_EQ(rows[8], 26);
  EXPECT_EQ(rows[17], 45);
  EXPECT_EQ(rows.back(), 55);
  EXPECT_EQ(ds.agent_names(data::AgentRole::kEval), std::vector<std::string>{ftg});
  EXPECT_EQ(ds.agent_index("nope"), -1);
  EXPECT_THROW_MSG(ds.agent_rows("nope"), ConfigError, "data.E405");
}

TEST(Dataset, CompositionCountsByHand) {
  const Dataset ds = Dataset::from_episodes(test::small_episodes(), test::small_agents());
  const data::Composition c = ds.composition();
  EXPECT_EQ(c.agents, 3);
  EXPECT_EQ(c.ftg, 1);
  EXPECT_EQ(c.pp, 2);
  EXPECT_EQ(c.trajectories, 7);
  EXPECT_EQ(c.terminations, 4);  // collision, cone, intervention, collision
  EXPECT_EQ(c.transitions, 56);
  EXPECT_EQ(data::composition_json(c),
            "{\"agents\": 3, \"ftg\": 1, \"pp\": 2, \"trajectories\": 7, \"terminations\": 4, \"transitions\": 56}");
  // An agent without trajectories is not counted.
  auto agents = test::small_agents();
  agents.push_back({"unused", "FTG", "{}", data::AgentRole::kTrain});
  EXPECT_EQ(Dataset::from_episodes(test::small_episodes(), agents).composition().ftg, 1);
}

TEST(Dataset, UnknownAgentIsRejected) {
  auto eps = test::small_episodes();
  eps[2].agent_name = "ghost";
  EXPECT_THROW_MSG(Dataset::from_episodes(eps, test::small_agents()), ConfigError,
                   "[f1ope.data.E403] episode 2: agent 'ghost' is not in the agents table");
}

TEST(Dataset, DuplicateAgentIsRejected) {
  auto agents = test::small_agents();
  agents.push_back(agents[0]);
  EXPECT_THROW_MSG(Dataset::from_episodes(test::small_episodes(), agents), ConfigError, "data.E406");
}

TEST(Dataset, InconsistentEpisodeIsRejected) {
  auto eps = test::small_episodes();
  eps[1].log_prob.conservativeResize(3, 2);
  EXPECT_THROW_MSG(Dataset::from_episodes(eps, test::small_agents()), ShapeError,
                   "episode 1 (agent 'pure_pursuit2_0.6_1.0_raceline2_0.3_0.5'): log_prob has 3 rows, expected 6");
  eps = test::small_episodes();
  eps[0] = data::EpisodeLog{};
  eps[0].agent_name = test::small_agents()[0].name;
  EXPECT_THROW_MSG(Dataset::from_episodes(eps, test::small_agents()), ShapeError, "episode 0");
}

TEST(Dataset, ValidateDetectsBrokenInvariants) {
  const Dataset good = Dataset::from_episodes(test::small_episodes(), test::small_agents());
  std::string err;
  Dataset ds = good;
  ds.trajectory_id(3) = 4;
  EXPECT_FALSE(ds.validate(&err));
  EXPECT_NE(err.find("row 3"), std::string::npos) << err;
  ds = good;
  ds.timeouts(0) = 1;
  EXPECT_FALSE(ds.validate(&err));
  EXPECT_NE(err.find("terminals/timeouts"), std::string::npos) << err;
  ds = good;
  ds.trajectories[1].start += 1;
  EXPECT_FALSE(ds.validate(&err));
  EXPECT_NE(err.find("tile"), std::string::npos) << err;
  ds = good;
  ds.trajectories[0].agent_id = 9;
  EXPECT_FALSE(ds.validate(&err));
  ds = good;
  ds.rewards.checkpoint.resize(3);
  EXPECT_FALSE(ds.validate(&err));
  EXPECT_NE(err.find("rewards/checkpoint has 3 rows"), std::string::npos) << err;
  ds = good;
  ds.trajectories.pop_back();
  EXPECT_FALSE(ds.validate(&err));
  EXPECT_NE(err.find("cover"), std::string::npos) << err;
  EXPECT_THROW_MSG(good.trajectory(7), ShapeError, "data.E407");
}

TEST(Dataset, RewardAndRoleNames) {
  for (data::Reward r : data::kAllRewards) EXPECT_EQ(data::parse_reward(data::reward_name(r)), r);
  EXPECT_STREQ(data::reward_name(data::Reward::kMinAction), "min_action");
  EXPECT_THROW_MSG(data::parse_reward("speed"), ConfigError, "data.E401");
  EXPECT_EQ(data::parse_role("eval"), data::AgentRole::kEval);
  EXPECT_THROW_MSG(data::parse_role("test"), ConfigError, "data.E402");
}
