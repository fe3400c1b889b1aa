// Doubly robust estimators (Eq. 4.25-4.26): hand cases, exactness with the true Q, reduction to
// IS with Q = 0, unbiasedness of DR-PDIS with a wrong Q, start groups, the FQE-model path, and the
// bootstrap CI against a naive resampling loop.
#include "f1ope/ope/dr/dr.hpp"

#include <gtest/gtest.h>

#include <omp.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <vector>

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

// --- bootstrap ----------------------------------------------------------------------------

// Type-7 percentile, written out independently of ope::percentile.
double naive_percentile(std::vector<double> x, double q) {
  std::sort(x.begin(), x.end());
  const double h = q * static_cast<double>(x.size() - 1);
  const std::size_t lo = static_cast<std::size_t>(h);
  const std::size_t hi = std::min(lo + 1, x.size() - 1);
  return x[lo] + (h - static_cast<double>(lo)) * (x[hi] - x[lo]);
}

// DR-PDIS of one resampled group, by hand: (1/n) sum_i sum_{t<=T} gamma^t rho_{i,0:t} r^_{i,t}
// with r^ = r + gamma m v_next - q, plus the mean v0 of the group (Eq. 4.25-4.26).
double naive_dr_pdis(const Episodes& e, const VectorXd& v0, const std::vector<Eigen::Index>& rows) {
  double is_part = 0.0, base = 0.0;
  for (const Eigen::Index i : rows) {
    double logw = 0.0, disc = 1.0;
    for (int t = 0; t <= e.batch.termination_index(i); ++t) {
      logw += e.batch.log_ratio(i, t);
      const double rhat = e.batch.rewards(i, t) + kGamma * e.mask(i, t) * e.v_next(i, t) - e.q(i, t);
      is_part += disc * std::exp(logw) * rhat;
      disc *= kGamma;
    }
    base += v0(i);
  }
  return (is_part + base) / static_cast<double>(rows.size());
}

// Episodes with a wrong Q (so that the DR estimate varies between resamples) and overlapping groups.
struct BootCase {
  Episodes e;
  VectorXd v0;
  std::vector<RowSet> groups;
};

BootCase boot_case() {
  const TrueQ t = value_iteration();
  BootCase c{sample_episodes(30, 25, 11, t), VectorXd(), {}};
  for (int i = 0; i < 30; ++i)
    for (int k = 0; k <= c.e.batch.termination_index(i); ++k) c.e.q(i, k) += 0.1 * ((i + k) % 3);
  c.v0.resize(30);
  for (int i = 0; i < 30; ++i) c.v0(i) = t.v[0] + 0.05 * (i % 4);
  RowSet a, b, all;
  for (Eigen::Index i = 0; i < 30; ++i) {
    if (i < 18) a.push_back(i);
    if (i >= 12) b.push_back(i);
    all.push_back(i);
  }
  c.groups = {a, b, all, a};  // a start group may repeat; each eval start is resampled on its own
  return c;
}

TEST(DrBootstrap, MatchesANaiveResamplingLoop) {
  const BootCase c = boot_case();
  dr::DrOptions o;
  o.method = is::Method::kPdis;
  o.seed = 23;
  const dr::DrEstimate est = dr::estimate_dr_from_values(c.e.batch, c.e.q, c.e.v_next, c.e.mask, c.v0, c.groups, o);
  const BootstrapOptions bo{60, o.seed, 0.9};
  const BootstrapResult r = dr::bootstrap_dr(est, c.groups, o, bo);
  // Naive loop with the documented seed rule: resample b of start e draws from
  // Rng(derive_seed(derive_seed(seed, 0x626f6f74 "boot"), b, e)).
  const std::uint64_t base = f1ope::derive_seed(23, 0x626f6f74ULL);
  std::vector<double> means;
  for (std::uint64_t b = 0; b < 60; ++b) {
    double s = 0.0;
    for (std::size_t e = 0; e < c.groups.size(); ++e) {
      f1ope::Rng rng(f1ope::derive_seed(base, b, e));
      std::vector<Eigen::Index> rows;
      for (std::size_t k = 0; k < c.groups[e].size(); ++k) rows.push_back(c.groups[e][rng.uniform_index(c.groups[e].size())]);
      s += naive_dr_pdis(c.e, c.v0, rows);
    }
    means.push_back(s / static_cast<double>(c.groups.size()));
  }
  ASSERT_EQ(r.samples.size(), 60);
  EXPECT_EQ(r.n_failed, 0);
  for (int b = 0; b < 60; ++b) EXPECT_NEAR(r.samples(b), means[static_cast<std::size_t>(b)], 1e-10) << b;
  EXPECT_NEAR(r.ci_low, naive_percentile(means, 0.05), 1e-10);
  EXPECT_NEAR(r.ci_high, naive_percentile(means, 0.95), 1e-10);
  double m = 0.0, v = 0.0;
  for (double x : means) m += x / 60.0;
  for (double x : means) v += (x - m) * (x - m) / 60.0;
  EXPECT_NEAR(r.std, std::sqrt(v), 1e-10);
  EXPECT_GT(r.std, 1e-4);
  EXPECT_LT(r.ci_low, est.value);
  EXPECT_GT(r.ci_high, est.value);
}

TEST(DrBootstrap, WisResamplesAgreeWithThePointEstimatorOnTheResampledTrajectories) {
  const BootCase c = boot_case();
  dr::DrOptions o;
  o.method = is::Method::kWis;
  o.seed = 5;
  const dr::DrEstimate est = dr::estimate_dr_from_values(c.e.batch, c.e.q, c.e.v_next, c.e.mask, c.v0, c.groups, o);
  const BootstrapResult r = dr::bootstrap_dr(est, c.groups, o, BootstrapOptions{25, 5, 0.95});
  const std::uint64_t base = f1ope::derive_seed(5, 0x626f6f74ULL);
  for (std::uint64_t b = 0; b < 25; ++b) {
    double s = 0.0;
    for (std::size_t e = 0; e < c.groups.size(); ++e) {
      f1ope::Rng rng(f1ope::derive_seed(base, b, e));
      std::vector<Eigen::Index> rows;
      for (std::size_t k = 0; k < c.groups[e].size(); ++k) rows.push_back(c.groups[e][rng.uniform_index(c.groups[e].size())]);
      // The resampled trajectories as a data set of their own, one group of all of them.
      const Eigen::Index n = static_cast<Eigen::Index>(rows.size());
      MatrixXd q(n, 25), vn(n, 25), mk(n, 25);
      VectorXd v0(n);
      for (Eigen::Index k = 0; k < n; ++k) {
        q.row(k) = c.e.q.row(rows[static_cast<std::size_t>(k)]);
        vn.row(k) = c.e.v_next.row(rows[static_cast<std::size_t>(k)]);
        mk.row(k) = c.e.mask.row(rows[static_cast<std::size_t>(k)]);
        v0(k) = c.v0(rows[static_cast<std::size_t>(k)]);
      }
      s += dr::estimate_dr_from_values(c.e.batch.subset(rows), q, vn, mk, v0, {}, o).value;
    }
    EXPECT_NEAR(r.samples(static_cast<Eigen::Index>(b)), s / static_cast<double>(c.groups.size()), 1e-10) << b;
  }
}

TEST(DrBootstrap, BitIdenticalForAnyThreadCountAndSeeded) {
  const BootCase c = boot_case();
  dr::DrOptions o;
  o.method = is::Method::kTpdwis;
  const dr::DrEstimate est = dr::estimate_dr_from_values(c.e.batch, c.e.q, c.e.v_next, c.e.mask, c.v0, c.groups, o);
  const int threads = omp_get_max_threads();
  omp_set_num_threads(1);
  const BootstrapResult one = dr::bootstrap_dr(est, c.groups, o, BootstrapOptions{40, 3, 0.95});
  omp_set_num_threads(std::max(2, threads));
  const BootstrapResult many = dr::bootstrap_dr(est, c.groups, o, BootstrapOptions{40, 3, 0.95});
  omp_set_num_threads(threads);
  EXPECT_EQ(one.samples, many.samples);
  EXPECT_EQ(one.ci_low, many.ci_low);
  EXPECT_EQ(one.ci_high, many.ci_high);
  const BootstrapResult other = dr::bootstrap_dr(est, c.groups, o, BootstrapOptions{40, 4, 0.95});
  EXPECT_NE(one.samples, other.samples);
  // Empty groups = one group of all trajectories; bad options and rows are rejected.
  const dr::DrEstimate all = dr::estimate_dr_from_values(c.e.batch, c.e.q, c.e.v_next, c.e.mask, c.v0, {}, o);
  EXPECT_EQ(dr::bootstrap_dr(all, {}, o, BootstrapOptions{10, 3, 0.95}).samples,
            dr::bootstrap_dr(all, {c.groups[2]}, o, BootstrapOptions{10, 3, 0.95}).samples);
  EXPECT_THROW_MSG(dr::bootstrap_dr(est, c.groups, o, BootstrapOptions{0, 3, 0.95}), f1ope::ConfigError,
                   "[f1ope.ope.E025]");
  EXPECT_THROW_MSG(dr::bootstrap_dr(est, {{0, 99}}, o, BootstrapOptions{10, 3, 0.95}), f1ope::ShapeError,
                   "group row 99");
}

}  // namespace
