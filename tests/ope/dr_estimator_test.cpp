// Doubly robust estimators (Eq. 4.25-4.26): hand cases, exactness with the true Q, reduction to
// IS with Q = 0, unbiasedness of DR-PDIS with a wrong Q, start groups, the FQE-model path.
#include "f1ope/ope/dr/dr.hpp"

#include <gtest/gtest.h>

#include <array>
#include <cmath>

#include "f1ope/core/error.hpp"
#include "f1ope/core/rng.hpp"
#include "support/chain_mdp.hpp"
#include "support/test_util.hpp"

namespace {

using namespace f1ope::ope;
using Eigen::MatrixXd;
using Eigen::MatrixXf;
using Eigen::VectorXd;
using Eigen::VectorXf;

// Chain MDP of support/chain_mdp.hpp; behaviour b(1|s) = 0.5.
using f1ope::test::chain::kGamma;
using f1ope::test::chain::kStates;
using f1ope::test::chain::p_target;
using f1ope::test::chain::reward;
using f1ope::test::chain::TrueQ;
using f1ope::test::chain::value_iteration;

struct Episodes {
  TrajectoryBatch batch;
  MatrixXd q, v_next, mask;  // n x H, exact
  std::vector<std::vector<int>> states, actions;
};

Episodes sample_episodes(int n, int H, std::uint64_t seed, const TrueQ& t) {
  Episodes e;
  e.batch.gamma = kGamma;
  e.batch.log_ratio = MatrixXd::Zero(n, H);
  e.batch.rewards = MatrixXd::Zero(n, H);
  e.batch.termination_index.resize(n);
  e.q = e.v_next = MatrixXd::Zero(n, H);
  e.mask = MatrixXd::Zero(n, H);
  f1ope::Rng rng(seed);
  for (int i = 0; i < n; ++i) {
    int s = 0, tt = 0;
    e.states.emplace_back();
    e.actions.emplace_back();
    for (tt = 0; tt < H; ++tt) {
      const int a = rng.uniform() < 0.5 ? 1 : 0;
      const double pt = a == 1 ? p_target(s) : 1 - p_target(s);
      e.batch.log_ratio(i, tt) = std::log(pt) - std::log(0.5);
      e.batch.rewards(i, tt) = reward(s, a);
      const int s2 = a == 1 ? s + 1 : s;
      e.q(i, tt) = t.q[s][a];
      e.v_next(i, tt) = t.v[s2];
      e.mask(i, tt) = s2 == kStates ? 0.0 : 1.0;  // truncation is not termination: keep V(s_{T+1})
      e.states.back().push_back(s);
      e.actions.back().push_back(a);
      s = s2;
      if (s == kStates) break;
    }
    e.batch.termination_index(i) = std::min(tt, H - 1);
  }
  return e;
}

TEST(DrTransform, HandComputedRewards) {
  TrajectoryBatch b;
  b.gamma = 0.9;
  b.log_ratio = MatrixXd::Zero(1, 3);
  b.rewards = (MatrixXd(1, 3) << 1.0, 2.0, 99.0).finished();
  b.termination_index = Eigen::VectorXi::Constant(1, 1);
  const MatrixXd q = (MatrixXd(1, 3) << 0.5, 0.7, 5.0).finished();
  const MatrixXd v = (MatrixXd(1, 3) << 3.0, 4.0, 6.0).finished();
  const MatrixXd m = (MatrixXd(1, 3) << 1.0, 0.0, 1.0).finished();
  const TrajectoryBatch t = dr::transform_rewards(b, q, v, m);
  EXPECT_DOUBLE_EQ(t.rewards(0, 0), 1.0 + 0.9 * 3.0 - 0.5);
  EXPECT_DOUBLE_EQ(t.rewards(0, 1), 2.0 - 0.7);  // masked: nothing bootstrapped after the end
  EXPECT_DOUBLE_EQ(t.rewards(0, 2), 0.0);        // padding
  EXPECT_THROW_MSG(dr::transform_rewards(b, MatrixXd::Zero(2, 3), v, m), f1ope::ShapeError, "[f1ope.ope.E201]");
  MatrixXd bad = q;
  bad(0, 1) = std::nan("");
  EXPECT_THROW_MSG(dr::transform_rewards(b, bad, v, m), f1ope::ConfigError, "[f1ope.ope.E202]");
}

TEST(DrEstimator, ExactQGivesTheTrueValueWithZeroVarianceAcrossDatasets) {
  const TrueQ t = value_iteration();
  for (is::Method m : {is::Method::kIs, is::Method::kPdis, is::Method::kWis, is::Method::kTpdwis}) {
    dr::DrOptions o;
    o.method = m;
    for (std::uint64_t seed = 1; seed <= 8; ++seed) {
      const Episodes e = sample_episodes(40, 30, seed, t);
      const VectorXd v0 = VectorXd::Constant(40, t.v[0]);
      const dr::DrEstimate est = dr::estimate_dr_from_values(e.batch, e.q, e.v_next, e.mask, v0, {}, o);
      EXPECT_NEAR(est.value, t.v[0], 1e-12) << dr::to_string_dr(m) << " seed " << seed;
      // The plain IS estimate of the same data is not exact (the check can fail).
      if (seed == 1 && m == is::Method::kPdis) {
        const double plain = is::estimate(m, e.batch).value;
        EXPECT_GT(std::abs(plain - t.v[0]), 1e-3);
      }
    }
  }
}

TEST(DrEstimator, ZeroQReducesToThePlainIsEstimator) {
  const TrueQ t = value_iteration();
  const Episodes e = sample_episodes(30, 25, 3, t);
  const MatrixXd z = MatrixXd::Zero(30, 25);
  for (is::Method m : {is::Method::kIs, is::Method::kPdis, is::Method::kWis, is::Method::kTpdwis}) {
    dr::DrOptions o;
    o.method = m;
    const dr::DrEstimate est = dr::estimate_dr_from_values(e.batch, z, z, e.mask, VectorXd::Zero(30), {}, o);
    EXPECT_NEAR(est.value, is::estimate(m, e.batch).value, 1e-12) << dr::to_string_dr(m);
  }
}

TEST(DrEstimator, PdisWithAWrongQIsStillUnbiased) {
  // DR-PDIS is unbiased for any Q (Jiang & Li 2016): average over many datasets ~ V(0).
  const TrueQ t = value_iteration();
  dr::DrOptions o;
  o.method = is::Method::kPdis;
  const int reps = 300, n = 20, H = 60;
  double sum = 0.0, sum2 = 0.0;
  for (int r = 0; r < reps; ++r) {
    Episodes e = sample_episodes(n, H, 1000 + static_cast<std::uint64_t>(r), t);
    // Wrong Q: +0.5 on a = 1, -0.3 on a = 0; V consistent with the wrong Q under pi.
    for (int i = 0; i < n; ++i)
      for (int k = 0; k <= e.batch.termination_index(i); ++k) {
        const int s = e.states[i][k], a = e.actions[i][k];
        e.q(i, k) += a == 1 ? 0.5 : -0.3;
        const int s2 = a == 1 ? s + 1 : s;
        if (s2 < kStates) e.v_next(i, k) += p_target(s2) * 0.5 - (1 - p_target(s2)) * 0.3;
      }
    const double v0w = t.v[0] + p_target(0) * 0.5 - (1 - p_target(0)) * 0.3;
    const double v = dr::estimate_dr_from_values(e.batch, e.q, e.v_next, e.mask, VectorXd::Constant(n, v0w), {}, o).value;
    sum += v;
    sum2 += v * v;
  }
  const double mean = sum / reps, sd = std::sqrt(sum2 / reps - mean * mean);
  EXPECT_GT(sd, 1e-3);  // a wrong Q is no longer exact
  EXPECT_NEAR(mean, t.v[0], 4.0 * sd / std::sqrt(reps));
}

TEST(DrEstimator, StartGroupsUseTheirOwnTrainingStarts) {
  // Two single-step trajectories, ratios 1: PDIS(G) = mean of r^ over G.
  TrajectoryBatch b;
  b.gamma = 0.5;
  b.log_ratio = MatrixXd::Zero(2, 1);
  b.rewards = (MatrixXd(2, 1) << 1.0, 3.0).finished();
  b.termination_index = Eigen::VectorXi::Zero(2);
  const MatrixXd q = (MatrixXd(2, 1) << 0.5, 1.0).finished(), v = MatrixXd::Zero(2, 1), m = MatrixXd::Zero(2, 1);
  const VectorXd v0 = (VectorXd(2) << 10.0, 20.0).finished();
  dr::DrOptions o;
  o.method = is::Method::kPdis;
  // Groups {0}, {1}, {0, 1}: (0.5 + 10) , (2 + 20), (1.25 + 15) -> mean 16.25.
  const dr::DrEstimate est = dr::estimate_dr_from_values(b, q, v, m, v0, {{0}, {1}, {0, 1}}, o);
  EXPECT_NEAR(est.value, (10.5 + 22.0 + 16.25) / 3.0, 1e-12);
  EXPECT_EQ(est.average.n_used, 3);
  EXPECT_THROW_MSG(dr::estimate_dr_from_values(b, q, v, m, v0, {{0, 5}}, o), f1ope::ShapeError, "group row 5");
}

TEST(DrEstimator, MethodNames) {
  EXPECT_EQ(dr::to_string_dr(is::Method::kTpdwis), "dr-tpdwis");
  EXPECT_EQ(dr::parse_dr_method("dr-wis"), is::Method::kWis);
  EXPECT_THROW_MSG(dr::parse_dr_method("tpdwis"), f1ope::ConfigError, "[f1ope.ope.E203]");
  EXPECT_THROW_MSG(dr::parse_dr_method("dr-xyz"), f1ope::ConfigError, "[f1ope.ope.E203]");
}

// Q(s, a) = s + a + 1 as an FQE-L2 model: hidden ReLU(s + a + 1), output 0.01 h, scale 100.
fqe::FqeModel affine_model() {
  f1ope::nn::Mlp net(f1ope::nn::MlpShape{2, {1}, 1});
  net.mutable_weight(0) << 1.0f, 1.0f;
  net.mutable_bias(0)(0) = 1.0f;
  net.mutable_weight(1)(0, 0) = 0.01f;
  net.mutable_bias(1)(0) = 0.0f;
  return fqe::FqeModel(fqe::Variant::kL2, net, 1, 1, 100.0f, fqe::Support{0.0f, 100.0f, 101});
}

float sampled_action(std::uint64_t seed, Eigen::Index i) {
  f1ope::Rng rng(f1ope::derive_seed(seed, static_cast<std::uint64_t>(i)));
  return static_cast<float>(rng.uniform(0.0, 2.0));
}

TEST(DrEstimator, FqeModelPathMatchesANaiveComputation) {
  const fqe::FqeModel model = affine_model();
  // Two trajectories of lengths 3 and 2 (T = 2, 1), states s = 0.5 (i + t), logged a = 0.25 t.
  TrajectoryBatch b;
  b.gamma = 0.9;
  b.log_ratio = (MatrixXd(2, 3) << 0.1, -0.2, 0.05, 0.3, 0.0, 0.0).finished();
  b.rewards = (MatrixXd(2, 3) << 1.0, 0.5, 2.0, 0.25, 1.5, 0.0).finished();
  b.termination_index = (Eigen::VectorXi(2) << 2, 1).finished();
  fqe::TransitionSet tr;
  const int N = 5;
  tr.states.resize(1, N);
  tr.next_states.resize(1, N);
  tr.actions.resize(1, N);
  tr.rewards.resize(N);
  tr.mask.resize(N);
  int r = 0;
  for (int i = 0; i < 2; ++i)
    for (int t = 0; t <= b.termination_index(i); ++t, ++r) {
      tr.states(0, r) = 0.5f * static_cast<float>(i + t);
      tr.next_states(0, r) = 0.5f * static_cast<float>(i + t + 1);
      tr.actions(0, r) = 0.25f * static_cast<float>(t);
      tr.rewards(r) = static_cast<float>(b.rewards(i, t));
      tr.mask(r) = t == b.termination_index(i) ? 0.0f : 1.0f;
    }
  auto sampler = [](std::uint64_t seed, Eigen::Ref<MatrixXf> out) {
    for (Eigen::Index i = 0; i < out.cols(); ++i) out(0, i) = sampled_action(seed, i);
  };
  dr::DrOptions o;
  o.method = is::Method::kPdis;
  o.seed = 17;
  const dr::DrEstimate est = dr::estimate_dr(model, b, tr, sampler, sampler, {}, o);
  // Naive: r^ = r + gamma m mean_k Q(s', a'_k) - Q(s, a) with Q = s + a + 1; V0 over 20 draws.
  TrajectoryBatch expect = b;
  r = 0;
  double v0_sum = 0.0;
  for (int i = 0; i < 2; ++i) {
    double v0 = 0.0;
    for (int k = 0; k < 20; ++k)
      v0 += 0.5 * i + sampled_action(f1ope::derive_seed(17, 1, static_cast<std::uint64_t>(k)), i) + 1.0;
    v0_sum += v0 / 20.0;
    for (int t = 0; t <= b.termination_index(i); ++t, ++r) {
      double v = 0.0;
      for (int k = 0; k < 5; ++k)
        v += 0.5 * (i + t + 1) + sampled_action(f1ope::derive_seed(17, 0, static_cast<std::uint64_t>(k)), r) + 1.0;
      v /= 5.0;
      const double q = 0.5 * (i + t) + 0.25 * t + 1.0;
      expect.rewards(i, t) = b.rewards(i, t) + 0.9 * tr.mask(r) * v - q;
      EXPECT_NEAR(est.q(i, t), q, 1e-5);
      EXPECT_NEAR(est.v_next(i, t), v, 1e-5);
    }
  }
  const double naive = is::pdis(expect).value + v0_sum / 2.0;
  EXPECT_NEAR(est.value, naive, 1e-5);
  // Reordered transitions are caught by the reward check.
  fqe::TransitionSet bad = tr;
  std::swap(bad.rewards(0), bad.rewards(1));
  EXPECT_THROW_MSG(dr::estimate_dr(model, b, bad, sampler, sampler, {}, o), f1ope::ConfigError, "[f1ope.ope.E204]");
  fqe::TransitionSet shortset = tr;
  shortset.rewards.conservativeResize(4);
  shortset.mask.conservativeResize(4);
  shortset.states.conservativeResize(1, 4);
  shortset.next_states.conservativeResize(1, 4);
  shortset.actions.conservativeResize(1, 4);
  EXPECT_THROW_MSG(dr::estimate_dr(model, b, shortset, sampler, sampler, {}, o), f1ope::ShapeError, "4 transitions");
}

}  // namespace
