// Start sets of a never-driven policy (issue 19, data/start_states.hpp): one single-row
// trajectory per behaviour trajectory start (or per start point), a copy of that row, for each
// target; start-set names and errors.
#include "f1ope/data/start_states.hpp"

#include <gtest/gtest.h>

#include "f1ope/core/error.hpp"
#include "support/test_util.hpp"
#include "synthetic_dataset.hpp"

namespace {

using namespace f1ope;

const std::string kA = "StochasticContinousFTGAgent_0.55_3_0.65_0.03_0.1_5.0_0.3_0.5";
const std::string kB = "pure_pursuit2_0.5_0.8_raceline3_0.3_0.5";

}  // namespace

TEST(StartStates, BehaviourSetCopiesEveryTrajectoryStartPerTarget) {
  const data::Dataset behaviour = test::small_dataset();  // 7 trajectories, start points e % 3
  const data::Dataset s = data::start_states_dataset(behaviour, {kA, kB}, data::StartSet::kBehaviour);
  ASSERT_EQ(s.num_trajectories(), 14);
  EXPECT_EQ(s.meta.split, "starts:behaviour");
  EXPECT_EQ(s.meta.map_path, behaviour.meta.map_path);
  ASSERT_EQ(s.agents.size(), 2u);
  EXPECT_EQ(s.agents[0].name, kA);
  EXPECT_EQ(s.agents[0].family, "FTG");
  EXPECT_EQ(s.agents[1].family, "PP");
  EXPECT_EQ(s.agent_names(data::AgentRole::kEval).size(), 2u);
  for (int a = 0; a < 2; ++a) {
    const auto trajs = s.agent_trajectories(a == 0 ? kA : kB);
    ASSERT_EQ(trajs.size(), 7u);
    for (std::size_t k = 0; k < trajs.size(); ++k) {
      const auto& t = s.trajectories[static_cast<std::size_t>(trajs[k])];
      const auto& b = behaviour.trajectories[k];
      EXPECT_EQ(t.length, 1);
      EXPECT_EQ(t.start_index, b.start_index);
      EXPECT_EQ(s.obs.x[t.start], behaviour.obs.x[b.start]);
      EXPECT_EQ(s.obs.prev_speed[t.start], behaviour.obs.prev_speed[b.start]);
      EXPECT_EQ(s.obs.scans.row(t.start), behaviour.obs.scans.row(b.start));
      EXPECT_EQ(s.true_pose.row(t.start), behaviour.true_pose.row(b.start));
    }
  }
}

TEST(StartStates, TrackSetTakesTheFirstTrajectoryOfEachStartPoint) {
  const data::Dataset behaviour = test::small_dataset();
  const data::Dataset s = data::start_states_dataset(behaviour, {kA}, data::StartSet::kTrack);
  ASSERT_EQ(s.num_trajectories(), 3);  // start points 0, 1, 2
  for (int k = 0; k < 3; ++k) {
    EXPECT_EQ(s.trajectories[static_cast<std::size_t>(k)].start_index, k);
    EXPECT_EQ(s.obs.x[k], behaviour.obs.x[behaviour.trajectories[static_cast<std::size_t>(k)].start]);  // trajectory k starts at k
  }
}

TEST(StartStates, NamesAndErrors) {
  EXPECT_EQ(data::parse_start_set("behaviour"), data::StartSet::kBehaviour);
  EXPECT_EQ(data::parse_start_set("track"), data::StartSet::kTrack);
  EXPECT_EQ(data::parse_start_set("eval"), data::StartSet::kEval);
  EXPECT_STREQ(data::start_set_name(data::StartSet::kTrack), "track");
  EXPECT_THROW_MSG(data::parse_start_set("train"), ConfigError, "[f1ope.data.E1760]");
  const data::Dataset behaviour = test::small_dataset();
  EXPECT_THROW_MSG(data::start_states_dataset(behaviour, {kA}, data::StartSet::kEval), ConfigError, "[f1ope.data.E1761]");
  EXPECT_THROW_MSG(data::start_states_dataset(behaviour, {}, data::StartSet::kTrack), ConfigError, "[f1ope.data.E1761]");
  EXPECT_THROW_MSG(data::start_states_dataset(data::Dataset(), {kA}, data::StartSet::kTrack), EstimationError,
                   "[f1ope.data.E1762]");
}
