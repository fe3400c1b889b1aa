// Tests of transitions_from_dataset on a hand-made dataset.
#include "f1ope/ope/mb/transitions.hpp"

#include <gtest/gtest.h>

#include <cmath>

#include "data/synthetic_dataset.hpp"
#include "f1ope/core/error.hpp"
#include "support/test_util.hpp"

namespace f1ope::ope::mb {
namespace {

// Two trajectories (rows 0..2 and 3..4) with every field set to a value encoding its row.
data::Dataset hand_made(int len0 = 3, int len1 = 2) {
  Rng rng(1);
  std::vector<data::EpisodeLog> eps = {
      test::random_episode(rng, len0, "StochasticContinousFTGAgent_0.5_2_0.7_0.03_0.1_5.0_0.3_0.5",
                           data::EpisodeEnd::kConeSafety, 0),
      test::random_episode(rng, len1, "StochasticContinousFTGAgent_0.5_2_0.7_0.03_0.1_5.0_0.3_0.5",
                           data::EpisodeEnd::kTruncated, 1)};
  data::Dataset ds = data::Dataset::from_episodes(eps, test::small_agents());
  for (Eigen::Index r = 0; r < ds.num_rows(); ++r) {
    ds.obs.x[r] = 10.0 + static_cast<double>(r);
    ds.obs.y[r] = 20.0 + static_cast<double>(r);
    ds.obs.theta[r] = 0.5 * static_cast<double>(r);
    ds.obs.vx[r] = 1.0 + 0.25 * static_cast<double>(r);
    ds.obs.vy[r] = -0.125 * static_cast<double>(r);
    ds.obs.omega[r] = 0.0625 * static_cast<double>(r);
    ds.obs.prev_steer[r] = 0.01 * static_cast<double>(r);
    ds.obs.prev_speed[r] = 0.5 + 0.5 * static_cast<double>(r);
  }
  return ds;
}

void expect_state(const Eigen::MatrixXf& m, Eigen::Index col, int row) {
  const double r = row;
  EXPECT_FLOAT_EQ(m(0, col), static_cast<float>(10.0 + r));
  EXPECT_FLOAT_EQ(m(1, col), static_cast<float>(20.0 + r));
  EXPECT_FLOAT_EQ(m(2, col), static_cast<float>(std::sin(0.5 * r)));
  EXPECT_FLOAT_EQ(m(3, col), static_cast<float>(std::cos(0.5 * r)));
  EXPECT_FLOAT_EQ(m(4, col), static_cast<float>(1.0 + 0.25 * r));
  EXPECT_FLOAT_EQ(m(5, col), static_cast<float>(-0.125 * r));
  EXPECT_FLOAT_EQ(m(6, col), static_cast<float>(0.0625 * r));
}

TEST(MbTransitions, PairsConsecutiveRowsAndSkipsTrajectoryEnds) {
  const data::Dataset ds = hand_made();
  const Transitions tr = transitions_from_dataset(ds);
  // 5 rows, 2 trajectories -> 3 transitions: (0,1), (1,2), (3,4); no (2,3) across trajectories,
  // no self-loop at rows 2 and 4.
  ASSERT_EQ(tr.states.cols(), 3);
  ASSERT_EQ(tr.actions.cols(), 3);
  ASSERT_EQ(tr.next_states.cols(), 3);
  const int from[3] = {0, 1, 3}, to[3] = {1, 2, 4};
  for (int k = 0; k < 3; ++k) {
    expect_state(tr.states, k, from[k]);
    expect_state(tr.next_states, k, to[k]);
    // The absolute command issued at t = the previous-action fields of row t+1.
    EXPECT_FLOAT_EQ(tr.actions(0, k), static_cast<float>(0.01 * to[k]));
    EXPECT_FLOAT_EQ(tr.actions(1, k), static_cast<float>(0.5 + 0.5 * to[k]));
  }
}

TEST(MbTransitions, Errors) {
  data::Dataset bad = hand_made();
  bad.obs.vx.resize(2);
  EXPECT_THROW_MSG(transitions_from_dataset(bad), ShapeError, "ope.E130");
  const data::Dataset ones = hand_made(1, 1);
  EXPECT_THROW_MSG(transitions_from_dataset(ones), EstimationError, "ope.E131");
}

}  // namespace
}  // namespace f1ope::ope::mb
