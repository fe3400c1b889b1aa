#include "f1ope/data/rewards.hpp"

#include <gtest/gtest.h>
#include <omp.h>

#include <cmath>

#include "data/synthetic_dataset.hpp"
#include "f1ope/core/error.hpp"
#include "support/test_util.hpp"

using namespace f1ope;
using data::RewardOptions;
using Eigen::VectorXd;

namespace {

/// A 10 m x 10 m square track, counter-clockwise from (0,0) along +x, points every 0.5 m:
/// lap 40 m, progress of (x, 0) = x / 40, of (0, y) on the closing edge = (40 - y) / 40.
map::Track square_track() {
  std::vector<double> xs, ys;
  for (int i = 0; i < 20; ++i) xs.push_back(0.5 * i), ys.push_back(0.0);
  for (int i = 0; i < 20; ++i) xs.push_back(10.0), ys.push_back(0.5 * i);
  for (int i = 0; i < 20; ++i) xs.push_back(10.0 - 0.5 * i), ys.push_back(10.0);
  for (int i = 0; i < 20; ++i) xs.push_back(0.0), ys.push_back(10.0 - 0.5 * i);
  return map::Track::from_points(Eigen::Map<VectorXd>(xs.data(), 80), Eigen::Map<VectorXd>(ys.data(), 80));
}

VectorXd vec(std::initializer_list<double> v) {
  VectorXd out(static_cast<Eigen::Index>(v.size()));
  Eigen::Index i = 0;
  for (double d : v) out(i++) = d;
  return out;
}

void expect_near(const VectorXd& got, const VectorXd& want, double tol = 1e-9) {
  ASSERT_EQ(got.size(), want.size());
  for (Eigen::Index i = 0; i < got.size(); ++i) EXPECT_NEAR(got(i), want(i), tol) << "index " << i;
}

}  // namespace

TEST(Rewards, ProgressOnSquareTrack) {
  const map::Track track = square_track();
  ASSERT_NEAR(track.length(), 40.0, 1e-12);
  // On the bottom edge, then up the right edge: progress = arc length / 40.
  const VectorXd x = vec({1.0, 4.0, 9.5, 10.0, 10.0}), y = vec({0.0, 0.0, 0.0, 2.0, 6.0});
  expect_near(data::trajectory_progress(track, x, y), vec({1.0 / 40, 4.0 / 40, 9.5 / 40, 12.0 / 40, 16.0 / 40}));
  EXPECT_THROW_MSG(data::trajectory_progress(track, x, vec({1.0})), ShapeError, "data.E201");
}

TEST(Rewards, ProgressRewardAcrossTheSeam) {
  // 0.97 -> 0.99 -> 0.01 -> 0.03: every step is +0.02 of a lap = 2 reward (C_p = 100).
  expect_near(data::progress_reward(vec({0.97, 0.99, 0.01, 0.03})), vec({2.0, 2.0, 2.0, 0.0}));
  // Backward across the seam: 0.01 -> 0.99 is -0.02.
  expect_near(data::progress_reward(vec({0.01, 0.99})), vec({-2.0, 0.0}));
}

TEST(Rewards, NegativeProgressKeptUnlessClipped) {
  const VectorXd p = vec({0.50, 0.49, 0.47, 0.48});
  expect_near(data::progress_reward(p), vec({-1.0, -2.0, 1.0, 0.0}));
  RewardOptions clip;
  clip.progress_clip_negative = true;
  expect_near(data::progress_reward(p, clip), vec({0.0, 0.0, 1.0, 0.0}));
}

TEST(Rewards, UnwrapProgress) {
  expect_near(data::unwrap_progress(vec({0.9, 0.95, 0.02, 0.1, 0.98, 0.5})), vec({0.9, 0.95, 1.02, 1.1, 0.98, 0.5}));
}

TEST(Rewards, CheckpointTwiceInOneLapPaysOnce) {
  // Start 0.05: next checkpoint 0.1. Cross 0.1 at t=2, back below at t=3, across again at t=4
  // (same lap: nothing), 0.2 at t=5, 0.3 at t=6.
  expect_near(data::checkpoint_reward(vec({0.05, 0.08, 0.12, 0.09, 0.13, 0.21, 0.35})),
              vec({0, 0, 10, 0, 0, 10, 10}));
}

TEST(Rewards, CheckpointInTheNextLapPaysAgain) {
  // u_t = 0.05 + 0.1 t for t = 0..11 (wrapped into [0, 1)): checkpoint k / 10 is first exceeded
  // at t = k, so t = 1..11 each pay 10; t = 11 is checkpoint 0.1 of the second lap.
  const VectorXd p = vec({0.05, 0.15, 0.25, 0.35, 0.45, 0.55, 0.65, 0.75, 0.85, 0.95, 0.05, 0.15});
  VectorXd want = VectorXd::Constant(12, 10.0);
  want(0) = 0.0;
  expect_near(data::checkpoint_reward(p), want);
  EXPECT_NEAR(data::checkpoint_reward(p).sum(), 110.0, 1e-12);
}

TEST(Rewards, CheckpointAtStartIsNotPaidAndJumpsPayEach) {
  // Starting exactly on checkpoint 0.3: it counts as reached; a jump from 0.3 to 0.62 passes
  // 0.4, 0.5 and 0.6 in one step.
  expect_near(data::checkpoint_reward(vec({0.3, 0.62})), vec({0, 30}));
  RewardOptions four;
  four.num_checkpoints = 4;
  four.checkpoint_reward = 1.0;
  // Checkpoints at 0, 0.25, 0.5, 0.75 per lap: 0.9 -> 1.1 passes 1.0 (lap 2's checkpoint 0).
  expect_near(data::checkpoint_reward(vec({0.6, 0.9, 0.1, 0.3}), four), vec({0, 1, 1, 1}));
}

TEST(Rewards, CheckpointReversingAcrossSeamDoesNotPay) {
  // 0.02 -> 0.97 (backward over the seam) -> 0.03 -> 0.12: 0.0/1.0 was behind the start, the
  // first new checkpoint is 0.1.
  expect_near(data::checkpoint_reward(vec({0.02, 0.97, 0.03, 0.12})), vec({0, 0, 0, 10}));
}

TEST(Rewards, MinActionAtTheLimits) {
  const double s = 0.4189;
  const VectorXd steer = vec({0.0, s, -s, 0.5 * s, 0.5});
  // 1 - (|steer| / 0.4189)^2; beyond the limit it goes negative (no clipping).
  const double beyond = 1.0 - (0.5 / 0.4189) * (0.5 / 0.4189);
  expect_near(data::min_action_reward(steer), vec({1.0, 0.0, 0.0, 0.75, beyond}), 1e-12);
}

TEST(Rewards, TerminationZeroing) {
  VectorXd r = VectorXd::Ones(5);
  data::apply_termination(r, 3);
  expect_near(r, vec({1, 1, 1, 0, 0}));
  data::apply_termination(r, 10);  // beyond the end: no-op
  expect_near(r, vec({1, 1, 1, 0, 0}));
  expect_near(data::lifetime_reward(3), vec({1, 1, 1}));
}

TEST(Rewards, ComputeRewardsOnTrackAcrossSeamWithTermination) {
  const map::Track track = square_track();
  // Closing edge (0, y): progress (40 - y) / 40; then the bottom edge.
  const VectorXd x = vec({0.0, 0.0, 0.4, 1.2}), y = vec({1.0, 0.2, 0.0, 0.0});
  const VectorXd steer = vec({0.0, 0.4189, -0.4189, 0.2});
  // p = 0.975, 0.995, 0.01, 0.03 -> steps 0.02, 0.015, 0.02.
  data::RewardColumns r = data::compute_rewards(track, x, y, steer, 3);
  expect_near(r.progress, vec({2.0, 1.5, 2.0, 0.0}));
  expect_near(r.checkpoint, vec({0, 0, 10, 0}));  // u = 1.01 > 1.0 at t = 2
  expect_near(r.lifetime, vec({1, 1, 1, 0}));
  expect_near(r.min_action, vec({1, 0, 0, 0}));
  // Terminated at t = 2: that step and after are zero (thesis_code_differences.md, Decisions).
  r = data::compute_rewards(track, x, y, steer, 2);
  expect_near(r.progress, vec({2.0, 1.5, 0.0, 0.0}));
  expect_near(r.checkpoint, vec({0, 0, 0, 0}));
  expect_near(r.lifetime, vec({1, 1, 0, 0}));
  // Nothing masked.
  r = data::compute_rewards(track, x, y, steer, 4);
  expect_near(r.lifetime, vec({1, 1, 1, 1}));
  EXPECT_NEAR(r.min_action(3), 1.0 - (0.2 / 0.4189) * (0.2 / 0.4189), 1e-12);
  EXPECT_THROW_MSG(data::compute_rewards(track, x, y, vec({0.0}), 3), ShapeError, "data.E201");
}

TEST(Rewards, SequentialWindowFollowsTheBranchItIsOn) {
  // A hairpin: out along y = 0 (x 0..10), back along y = 0.6. A car driving out at y = 0.35 is
  // globally nearer the return branch, but the sequential forward search keeps it on the first.
  std::vector<double> xs, ys;
  for (int i = 0; i <= 20; ++i) xs.push_back(0.5 * i), ys.push_back(0.0);
  for (int i = 0; i <= 20; ++i) xs.push_back(10.0 - 0.5 * i), ys.push_back(0.6);
  const map::Track track =
      map::Track::from_points(Eigen::Map<VectorXd>(xs.data(), 42), Eigen::Map<VectorXd>(ys.data(), 42));
  const double lap = track.length();  // 10 + 0.6 + 10 + 0.6
  ASSERT_NEAR(lap, 21.2, 1e-9);
  const VectorXd x = vec({1.0, 2.0, 3.0, 4.0}), y = vec({0.05, 0.35, 0.35, 0.35});
  RewardOptions opt;
  opt.window_forward_m = 3.0;
  expect_near(data::trajectory_progress(track, x, y, opt), vec({1.0 / lap, 2.0 / lap, 3.0 / lap, 4.0 / lap}));
  // The global projection of (3, 0.35) is on the return branch: arc 10 + 0.6 + 7.
  EXPECT_NEAR(track.progress(3.0, 0.35), 17.6 / lap, 1e-9);
}

TEST(Rewards, DatasetRewardsMaskAndAreThreadCountInvariant) {
  const map::Track track = square_track();
  auto eps = test::small_episodes();
  // Drive along the bottom edge at 0.25 m per step with a constant steering of 0.1 rad.
  for (auto& ep : eps)
    for (Eigen::Index t = 0; t < ep.length(); ++t) {
      ep.obs.x(t) = 0.25 * static_cast<double>(t);
      ep.obs.y(t) = 0.0;
      ep.abs_actions(t, 0) = 0.1;
    }
  data::Dataset ds = data::Dataset::from_episodes(eps, test::small_agents());
  omp_set_num_threads(1);
  data::compute_dataset_rewards(ds, track);
  const data::RewardColumns one = ds.rewards;
  omp_set_num_threads(2);
  data::compute_dataset_rewards(ds, track);
  for (data::Reward r : data::kAllRewards) EXPECT_TRUE(one[r] == ds.rewards[r]) << data::reward_name(r);
  const double ma = 1.0 - (0.1 / 0.4189) * (0.1 / 0.4189);
  for (Eigen::Index i = 0; i < ds.num_trajectories(); ++i) {
    const auto v = ds.trajectory(i);
    const Eigen::Index n = v.length();
    for (Eigen::Index t = 0; t < n; ++t) {
      const bool last = t == n - 1;
      EXPECT_EQ(v.reward(data::Reward::kLifetime)(t), last ? 0.0 : 1.0);
      EXPECT_NEAR(v.reward(data::Reward::kProgress)(t), last ? 0.0 : 100.0 * 0.25 / 40.0, 1e-9);
      EXPECT_NEAR(v.reward(data::Reward::kMinAction)(t), last ? 0.0 : ma, 1e-12);
    }
    // Checkpoints every 4 m = 16 steps: only the 11-step trajectories are too short; none pays.
    EXPECT_EQ(v.reward(data::Reward::kCheckpoint).sum(), 0.0);
  }
  // The §4.5 convention keeps the last step of truncated trajectories (episode 0 is truncated,
  // episode 1 a collision).
  RewardOptions keep;
  keep.truncated_last_step_reward = true;
  data::compute_dataset_rewards(ds, track, keep);
  EXPECT_EQ(ds.trajectory(0).reward(data::Reward::kLifetime)(4), 1.0);
  EXPECT_EQ(ds.trajectory(1).reward(data::Reward::kLifetime)(5), 0.0);
}

TEST(Rewards, DiscountedReturnByHand) {
  EXPECT_NEAR(data::discounted_return(vec({1, 2, 3}), 0.5), 1 + 1 + 0.75, 1e-15);
  // Never-crashing 250-step lifetime with the last step zeroed: sum_{t<249} 0.99^t.
  VectorXd r = VectorXd::Ones(250);
  r(249) = 0.0;
  EXPECT_NEAR(data::discounted_return(r), (1 - std::pow(0.99, 249)) / 0.01, 1e-9);
  EXPECT_NEAR(data::discounted_return(r), 91.812, 5e-4);
}

TEST(Rewards, InvalidOptions) {
  RewardOptions o;
  o.steer_max = 0.0;
  EXPECT_THROW_MSG(data::min_action_reward(vec({0.1}), o), ConfigError,
                   "[f1ope.data.E202] invalid reward options: RewardOptions::steer_max = 0: must be > 0");
  o = {};
  o.num_checkpoints = 0;
  EXPECT_THROW_MSG(data::checkpoint_reward(vec({0.1}), o), ConfigError, "num_checkpoints");
  o = {};
  o.seam_threshold = 1.5;
  EXPECT_THROW_MSG(data::progress_reward(vec({0.1}), o), ConfigError, "seam_threshold");
}

TEST(Rewards, ResampledProjectionTrackAgreesWithDenseTrack) {
  // A circle of radius 3.5 m with 2200 points (0.01 m, like the lab centerline): the 0.1 m
  // projection track gives the same progress to a few millimetres of arc for points up to ~0.6 m
  // off the line (the foot point on a 0.1 m chord: error <= offset / R * 0.05 m).
  const int n = 2200;
  VectorXd cx(n), cy(n);
  for (int i = 0; i < n; ++i) {
    const double a = 2.0 * 3.14159265358979323846 * i / n;
    cx(i) = 3.5 * std::cos(a);
    cy(i) = 3.5 * std::sin(a);
  }
  const map::Track dense = map::Track::from_points(cx, cy);
  const map::Track proj = data::projection_track(dense);
  EXPECT_LT(proj.size(), 300);
  RewardOptions as_is;
  as_is.projection_spacing_m = 0.0;
  EXPECT_EQ(data::projection_track(dense, as_is).size(), n);
  Rng rng(3);
  VectorXd x(200), y(200);
  for (int t = 0; t < 200; ++t) {
    const double a = 0.07 * t, r = 3.5 + rng.normal(0, 0.2);
    x(t) = r * std::cos(a);
    y(t) = r * std::sin(a);
  }
  const VectorXd pd = data::trajectory_progress(dense, x, y), pp = data::trajectory_progress(proj, x, y);
  for (int t = 0; t < 200; ++t) {
    double d = std::abs(pd(t) - pp(t));
    d = std::min(d, 1.0 - d);  // seam
    EXPECT_LT(d * dense.length(), 0.6 / 3.5 * 0.05 + 1e-4) << t;
  }
  // The rewards agree accordingly.
  const VectorXd steer = VectorXd::Zero(200);
  const auto a = data::compute_rewards(dense, x, y, steer, 199, as_is), b = data::compute_rewards(dense, x, y, steer, 199);
  EXPECT_LT((a.progress - b.progress).cwiseAbs().maxCoeff(), 2 * (0.6 / 3.5 * 0.05 + 1e-4) / dense.length() * 100);
  EXPECT_EQ(a.checkpoint.sum(), b.checkpoint.sum());
}
