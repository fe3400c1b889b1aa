#include "f1ope/ope/trajectory_batch.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "f1ope/core/error.hpp"
#include "support/test_util.hpp"

namespace {

using namespace f1ope::ope;
constexpr double kInf = std::numeric_limits<double>::infinity();

struct Flat {
  Eigen::MatrixXd target{5, 2}, behaviour{5, 2};
  Eigen::VectorXd rewards{5};
  Eigen::VectorXi lengths{2};
  Flat() {
    // Episode 0: rows 0..1; episode 1: rows 2..4.
    target << -1.0, 2.5, -8.0, 0.5, 0.0, 0.0, -0.5, 3.0, 1.0, -9.0;
    behaviour << -2.0, 1.0, -1.0, 0.0, 0.5, 0.2, -0.5, 2.6, 0.0, -1.0;
    rewards << 1, 2, 3, 4, 5;
    lengths << 2, 3;
  }
};

TEST(TrajectoryBatch, BuildsPaddedRowsFromFlatTransitions) {
  Flat f;
  const TrajectoryBatch b = build_trajectory_batch(f.target, f.behaviour, f.rewards, f.lengths, 0.9, std::nullopt, 4);
  ASSERT_EQ(b.size(), 2);
  ASSERT_EQ(b.horizon(), 4);
  EXPECT_EQ(b.termination_index(0), 1);
  EXPECT_EQ(b.termination_index(1), 2);
  EXPECT_EQ(b.max_termination(), 2);
  // log ratio = sum over dims target - sum over dims behaviour.
  EXPECT_DOUBLE_EQ(b.log_ratio(0, 0), (-1.0 + 2.5) - (-2.0 + 1.0));
  EXPECT_DOUBLE_EQ(b.log_ratio(0, 1), (-8.0 + 0.5) - (-1.0 + 0.0));
  EXPECT_DOUBLE_EQ(b.log_ratio(1, 2), (1.0 - 9.0) - (0.0 - 1.0));
  EXPECT_DOUBLE_EQ(b.log_ratio(0, 2), 0.0);  // padding
  EXPECT_DOUBLE_EQ(b.rewards(1, 0), 3.0);
  EXPECT_DOUBLE_EQ(b.rewards(0, 3), 0.0);
  EXPECT_DOUBLE_EQ(b.gamma, 0.9);
}

TEST(TrajectoryBatch, ClipsEachDimensionBeforeSumming) {
  Flat f;
  const TrajectoryBatch b = build_trajectory_batch(f.target, f.behaviour, f.rewards, f.lengths, 0.9, LogProbClip{});
  EXPECT_EQ(b.horizon(), 3);  // max length
  // Row 0: target (-1, 2.5 -> 2), behaviour (-2, 1).
  EXPECT_DOUBLE_EQ(b.log_ratio(0, 0), (-1.0 + 2.0) - (-2.0 + 1.0));
  // Row 1: target (-8 -> -7, 0.5).
  EXPECT_DOUBLE_EQ(b.log_ratio(0, 1), (-7.0 + 0.5) - (-1.0));
  // Row 3: target (-0.5, 3 -> 2), behaviour (-0.5, 2.6 -> 2): ratio 1.
  EXPECT_DOUBLE_EQ(b.log_ratio(1, 1), 0.0);
  // Row 4: target (1, -9 -> -7).
  EXPECT_DOUBLE_EQ(b.log_ratio(1, 2), (1.0 - 7.0) - (0.0 - 1.0));
}

TEST(TrajectoryBatch, SubsetCopiesRowsWithDuplicates) {
  Flat f;
  const TrajectoryBatch b = build_trajectory_batch(f.target, f.behaviour, f.rewards, f.lengths, 0.9);
  const TrajectoryBatch s = b.subset({1, 1, 0});
  ASSERT_EQ(s.size(), 3);
  EXPECT_EQ(s.termination_index(0), 2);
  EXPECT_EQ(s.termination_index(2), 1);
  EXPECT_EQ(s.log_ratio.row(1), b.log_ratio.row(1));
  EXPECT_EQ(s.rewards.row(2), b.rewards.row(0));
  EXPECT_THROW_MSG(b.subset({2}), f1ope::ShapeError, "[f1ope.ope.E001] TrajectoryBatch::subset: row 2 outside [0, 2)");
}

TEST(TrajectoryBatch, BadInputsThrow) {
  Flat f;
  Eigen::VectorXi bad_len(2);
  bad_len << 2, 2;
  EXPECT_THROW_MSG(build_trajectory_batch(f.target, f.behaviour, f.rewards, bad_len, 0.9), f1ope::ShapeError,
                   "[f1ope.ope.E004] build_trajectory_batch: sum of episode lengths = 4 but the inputs have N = 5");
  Eigen::MatrixXd b3 = Eigen::MatrixXd::Zero(5, 3);
  EXPECT_THROW_MSG(build_trajectory_batch(f.target, b3, f.rewards, f.lengths, 0.9), f1ope::ShapeError,
                   "[f1ope.ope.E004] build_trajectory_batch: target_log_prob 5x2, behaviour_log_prob 5x3");
  Eigen::VectorXi zero_len(3);
  zero_len << 2, 0, 3;
  EXPECT_THROW_MSG(build_trajectory_batch(f.target, f.behaviour, f.rewards, zero_len, 0.9), f1ope::ConfigError,
                   "[f1ope.ope.E005] build_trajectory_batch: lengths(1) = 0");
  EXPECT_THROW_MSG(build_trajectory_batch(f.target, f.behaviour, f.rewards, f.lengths, 0.9, std::nullopt, 2),
                   f1ope::ConfigError, "[f1ope.ope.E005] build_trajectory_batch: an episode has length 3 > horizon 2");
  EXPECT_THROW_MSG(build_trajectory_batch(f.target, f.behaviour, f.rewards, f.lengths, 0.9, LogProbClip{2, -7}),
                   f1ope::ConfigError, "[f1ope.ope.E005] build_trajectory_batch: log-prob clip [2, -7]");
  Flat g;
  g.behaviour(3, 1) = std::nan("");
  EXPECT_THROW_MSG(build_trajectory_batch(g.target, g.behaviour, g.rewards, g.lengths, 0.9), f1ope::ConfigError,
                   "[f1ope.ope.E005] build_trajectory_batch: behaviour_log_prob contains NaN");
  Flat h;
  h.behaviour(3, 1) = -kInf;
  EXPECT_THROW_MSG(build_trajectory_batch(h.target, h.behaviour, h.rewards, h.lengths, 0.9), f1ope::ConfigError,
                   "[f1ope.ope.E005] build_trajectory_batch: behaviour_log_prob row 3 is -inf");
  EXPECT_THROW_MSG(build_trajectory_batch(f.target, f.behaviour, f.rewards, f.lengths, 0.0), f1ope::ConfigError,
                   "[f1ope.ope.E002] TrajectoryBatch.gamma = 0");
  Flat k;
  k.target(1, 0) = -kInf;  // zero target probability: allowed, ratio -inf
  const TrajectoryBatch b = build_trajectory_batch(k.target, k.behaviour, k.rewards, k.lengths, 0.9);
  EXPECT_EQ(b.log_ratio(0, 1), -kInf);
}

}  // namespace
