// Stochastic agents: delta scheme + truncated normal end to end, exact log-probs against an
// independent erf computation, degenerate intervals, sampling determinism, batch == row by row.
#include "f1ope/agents/stochastic_agent.hpp"

#include <gtest/gtest.h>
#include <omp.h>

#include <cmath>
#include <cstring>
#include <limits>
#include <vector>

#include "f1ope/core/error.hpp"
#include "f1ope/core/math.hpp"
#include "support/test_util.hpp"

namespace {

using namespace f1ope::agents;
using f1ope::sim::ActionsX;
using f1ope::sim::ObservationBatch;
constexpr double kInf = std::numeric_limits<double>::infinity();

// Independent truncated-normal log density via erf.
double tn_log_pdf_erf(double x, double mu, double sigma, double lo, double hi) {
  if (x < lo || x > hi) return -kInf;
  const double a = (lo - mu) / sigma, b = (hi - mu) / sigma, z = (x - mu) / sigma;
  const double mass = 0.5 * (std::erf(b / std::sqrt(2.0)) - std::erf(a / std::sqrt(2.0)));
  return -0.5 * z * z - std::log(sigma * std::sqrt(2.0 * M_PI) * mass);
}
// Independent soft step (thesis numbers M = 0.3, lambda = 0.1).
double step(double d) {
  if (std::fabs(d) <= 1e-8) d = 1e-4;
  return (d > 0 ? 1.0 : -1.0) * 0.3 * std::exp(-0.1 / std::fabs(d));
}

f1ope::map::Raceline circle(double radius, int n) {
  f1ope::map::Raceline r;
  r.name = "raceline2";
  r.x.resize(n);
  r.y.resize(n);
  r.v.resize(n);
  for (int i = 0; i < n; ++i) {
    const double phi = -2.0 * M_PI * i / n;
    r.x[i] = radius * std::cos(phi);
    r.y[i] = radius * std::sin(phi);
    r.v[i] = 2.0 + std::sin(phi);
  }
  return r;
}

// Random observations around a radius-2 circle, with corridor-like scans.
ObservationBatch random_obs(int n, std::uint64_t seed) {
  f1ope::Rng rng(seed);
  ObservationBatch obs;
  obs.resize(n);
  for (int i = 0; i < n; ++i) {
    const double phi = rng.uniform(0, 2 * M_PI), rad = rng.uniform(1.7, 2.3);
    obs.x[i] = rad * std::cos(phi);
    obs.y[i] = rad * std::sin(phi);
    obs.theta[i] = f1ope::wrap_to_2pi(phi - M_PI / 2 + 0.3 * rng.normal());
    obs.vx[i] = obs.vy[i] = obs.omega[i] = 0.0;
    obs.prev_steer[i] = rng.uniform(-0.4189, 0.4189);
    obs.prev_speed[i] = rng.uniform() < 0.05 ? 0.1 : rng.uniform(0.5, 5.0);
    obs.timestep[i] = i % 251;
    double v = rng.uniform();
    for (int j = 0; j < 54; ++j) {
      v = std::clamp(v + 0.2 * (rng.uniform() - 0.5), 0.02, 1.0);
      obs.scans(i, j) = static_cast<float>(v);
    }
  }
  return obs;
}

std::unique_ptr<TruncatedNormalDeltaAgent> ftg_agent(const std::string& name = "StochasticContinousFTGAgent_0.5_2_0.7_0.03_0.1_5.0_0.3_0.5") {
  return make_agent(parse_agent_name(name));
}
std::unique_ptr<TruncatedNormalDeltaAgent> pp_agent(const f1ope::map::Raceline& line,
                                          const std::string& name = "pure_pursuit2_0.6_1.0_raceline2_0.3_0.5") {
  return make_agent(parse_agent_name(name), [&](const std::string& n) -> const f1ope::map::Raceline& {
    EXPECT_EQ(n, "raceline2");
    return line;
  });
}

TEST(StochasticAgent, FtgEndToEndByHand) {
  ObservationBatch obs;
  obs.resize(1);
  obs.scans.setConstant(0.1f);
  for (int j = 30; j <= 40; ++j) obs.scans(0, j) = 0.9f;  // gap 32..38 after widening -> ray 35 -> 40 deg
  obs.x.setZero();
  obs.y.setZero();
  obs.theta.setZero();
  obs.prev_steer << 0.0;
  obs.prev_speed << 0.5;
  const auto agent = ftg_agent();
  ActionDistribution dist;
  agent->action_distribution(obs, &dist);
  const double g_steer = 40.0 * M_PI / 180.0;
  const double g_speed = static_cast<double>(0.1f) / 0.5 * 5.0;  // Eq. 3.6 with k = 0.5 (5 m)
  EXPECT_NEAR(dist.target(0, 0), g_steer, 1e-12);
  EXPECT_NEAR(dist.target(0, 1), g_speed, 1e-12);
  EXPECT_NEAR(dist.mean(0, 0), step(g_steer - 0.0), 1e-12);  // 0.3 exp(-0.1/0.698132) = 0.259964
  EXPECT_NEAR(dist.mean(0, 0), 0.259964, 1e-6);
  EXPECT_NEAR(dist.mean(0, 1), step(g_speed - 0.5), 1e-12);  // 0.3 exp(-0.2) = 0.2456
  EXPECT_DOUBLE_EQ(dist.lo(0, 0), -0.3);
  EXPECT_DOUBLE_EQ(dist.hi(0, 0), 0.3);
  EXPECT_DOUBLE_EQ(dist.lo(0, 1), 0.0);
  EXPECT_DOUBLE_EQ(dist.hi(0, 1), 0.3);
  ActionsX delta(1, 2);
  delta << 0.25, 0.2;
  LogProbsX lp;
  agent->log_prob(obs, delta, &lp);
  EXPECT_NEAR(lp(0, 0), tn_log_pdf_erf(0.25, step(g_steer), 0.03, -0.3, 0.3), 1e-10);
  EXPECT_NEAR(lp(0, 1), tn_log_pdf_erf(0.2, step(g_speed - 0.5), 0.1, 0.0, 0.3), 1e-10);
  // Outside the feasible set: -inf.
  delta << 0.31, 0.2;
  agent->log_prob(obs, delta, &lp);
  EXPECT_EQ(lp(0, 0), -kInf);
  delta << 0.0, -0.01;
  agent->log_prob(obs, delta, &lp);
  EXPECT_EQ(lp(0, 1), -kInf);
}

TEST(StochasticAgent, DegenerateSpeedIntervalHasLogProbZero) {
  ObservationBatch obs = random_obs(3, 1);
  obs.prev_speed << 0.1, 0.15, 0.0;  // < 0.2 m/s: lo = hi = 0.3
  const auto agent = ftg_agent();
  ActionDistribution dist;
  agent->action_distribution(obs, &dist);
  for (int i = 0; i < 3; ++i) {
    EXPECT_TRUE(dist.degenerate(i, 1));
    EXPECT_FALSE(dist.degenerate(i, 0));
    EXPECT_DOUBLE_EQ(dist.mean(i, 1), 0.3);
  }
  ActionsX delta(3, 2);
  delta << 0.0, 0.3, 0.01, 0.1, -0.02, -0.3;
  LogProbsX lp;
  agent->log_prob(obs, delta, &lp);
  for (int i = 0; i < 3; ++i) {
    EXPECT_EQ(lp(i, 1), 0.0);
    EXPECT_NEAR(lp(i, 0), tn_log_pdf_erf(delta(i, 0), dist.mean(i, 0), 0.03, dist.lo(i, 0), dist.hi(i, 0)), 1e-10);
  }
  f1ope::Rng rng(4);
  ActionsX sampled;
  agent->sample(obs, rng, &sampled, &lp);
  for (int i = 0; i < 3; ++i) {
    EXPECT_EQ(sampled(i, 1), 0.3);
    EXPECT_EQ(lp(i, 1), 0.0);
  }
}

TEST(StochasticAgent, FtgClipsPreviousSpeedPurePursuitDoesNot) {
  const auto line = circle(2.0, 1257);
  ObservationBatch obs = random_obs(1, 2);
  obs.prev_speed << 6.0;
  ActionDistribution f, p;
  ftg_agent()->action_distribution(obs, &f);
  pp_agent(line)->action_distribution(obs, &p);
  // FTG: v = clip(6, 0, 5) = 5 -> [-0.3, min(0.3, 0)] = [-0.3, 0].
  EXPECT_DOUBLE_EQ(f.lo(0, 1), -0.3);
  EXPECT_DOUBLE_EQ(f.hi(0, 1), 0.0);
  // PP: v = 6 raw -> hi = min(0.3, 5 - 6) = -1 < lo: empty interval, treated as a point mass at hi.
  EXPECT_DOUBLE_EQ(p.lo(0, 1), -0.3);
  EXPECT_DOUBLE_EQ(p.hi(0, 1), -1.0);
  EXPECT_TRUE(p.degenerate(0, 1));
  EXPECT_DOUBLE_EQ(p.mean(0, 1), -1.0);
}

void expect_log_probs_match_erf(const TruncatedNormalDeltaAgent& agent, const ObservationBatch& obs) {
  const int n = static_cast<int>(obs.size());
  ActionDistribution dist;
  agent.action_distribution(obs, &dist);
  ActionsX targets;
  agent.targets(obs, &targets);
  f1ope::Rng rng(99);
  ActionsX delta(n, 2);
  for (int i = 0; i < n; ++i) {
    // Independent mean and bounds from the targets.
    const double v = agent.spec().family == AgentFamily::kFollowTheGap ? std::min(std::max(obs.prev_speed[i], 0.0), 5.0)
                                                                        : obs.prev_speed[i];
    const double s = obs.prev_steer[i];
    const double lo_s = -std::min(0.3, 0.4189 + s), hi_s = std::min(0.3, 0.4189 - s);
    const double lo_v = std::min(std::max(0.5 - v, -0.3), 0.3), hi_v = std::min(0.3, 5.0 - v);
    ASSERT_EQ(dist.target(i, 0), targets(i, 0));
    ASSERT_NEAR(dist.lo(i, 0), lo_s, 1e-15);
    ASSERT_NEAR(dist.hi(i, 0), hi_s, 1e-15);
    ASSERT_NEAR(dist.lo(i, 1), lo_v, 1e-15);
    ASSERT_NEAR(dist.hi(i, 1), hi_v, 1e-15);
    ASSERT_NEAR(dist.mean(i, 0), std::min(std::max(step(targets(i, 0) - s), lo_s), hi_s), 1e-15);
    ASSERT_NEAR(dist.mean(i, 1), std::min(std::max(step(targets(i, 1) - v), lo_v), hi_v), 1e-15);
    delta(i, 0) = rng.uniform(-0.35, 0.35);
    delta(i, 1) = rng.uniform(-0.35, 0.35);
    if (i % 3 == 0) delta.row(i) = dist.mean.row(i);  // also at the mode
  }
  LogProbsX lp;
  agent.log_prob(obs, delta, &lp);
  int finite = 0;
  for (int i = 0; i < n; ++i) {
    for (int d = 0; d < 2; ++d) {
      const double sigma = d == 0 ? 0.03 : 0.1;
      if (dist.degenerate(i, d)) {
        EXPECT_EQ(lp(i, d), 0.0);
        continue;
      }
      const double expected = tn_log_pdf_erf(delta(i, d), dist.mean(i, d), sigma, dist.lo(i, d), dist.hi(i, d));
      if (std::isinf(expected)) {
        EXPECT_EQ(lp(i, d), expected) << "row " << i << " dim " << d;
      } else {
        ++finite;
        EXPECT_NEAR(lp(i, d), expected, 1e-9 * std::max(1.0, std::fabs(expected))) << "row " << i << " dim " << d;
      }
    }
  }
  EXPECT_GT(finite, n / 2);
}

TEST(StochasticAgent, FtgLogProbsMatchIndependentComputation) {
  expect_log_probs_match_erf(*ftg_agent(), random_obs(2000, 10));
  expect_log_probs_match_erf(*ftg_agent("StochasticContinousFTGAgent_1.0_1_0.2_0.03_0.1_5.0_0.3_0.5"), random_obs(500, 11));
}

TEST(StochasticAgent, PurePursuitLogProbsMatchIndependentComputation) {
  const auto line = circle(2.0, 1257);
  expect_log_probs_match_erf(*pp_agent(line), random_obs(2000, 12));
}

TEST(StochasticAgent, PurePursuitBatchEqualsRowByRowAndHonoursActions) {
  const auto line = circle(2.0, 1257);
  const auto agent = pp_agent(line, "pure_pursuit2_0.6_1.0_raceline2_0.3_0.5");
  const ObservationBatch obs = random_obs(300, 13);
  ActionsX delta(300, 2);
  f1ope::Rng rng(1);
  for (int i = 0; i < 300; ++i) delta.row(i) << rng.uniform(-0.1, 0.1), rng.uniform(-0.1, 0.1);
  LogProbsX batch;
  agent->log_prob(obs, delta, &batch);
  ActionsX batch_targets;
  agent->targets(obs, &batch_targets);
  for (int i = 0; i < 300; ++i) {
    ObservationBatch one;
    one.resize(1);
    one.scans.row(0) = obs.scans.row(i);
    one.x[0] = obs.x[i];
    one.y[0] = obs.y[i];
    one.theta[0] = obs.theta[i];
    one.vx[0] = one.vy[0] = one.omega[0] = 0;
    one.prev_steer[0] = obs.prev_steer[i];
    one.prev_speed[0] = obs.prev_speed[i];
    one.timestep[0] = 0;
    LogProbsX lp1;
    agent->log_prob(one, delta.row(i), &lp1);
    EXPECT_EQ(lp1(0, 0), batch(i, 0));
    EXPECT_EQ(lp1(0, 1), batch(i, 1));
    ActionsX t1;
    agent->targets(one, &t1);
    EXPECT_EQ(t1(0, 0), batch_targets(i, 0));
  }
  // Given actions are honoured: a different action gives a different (and correct) log-prob.
  ActionsX other = delta;
  other.col(0).array() += 0.01;
  LogProbsX lp2;
  agent->log_prob(obs, other, &lp2);
  int finite = 0;
  for (int i = 0; i < 300; ++i) {
    if (!std::isfinite(lp2(i, 0)) || !std::isfinite(batch(i, 0))) continue;
    ++finite;
    EXPECT_NE(lp2(i, 0), batch(i, 0)) << i;
  }
  EXPECT_GT(finite, 200);
}

TEST(StochasticAgent, SamplesAreDeterministicAndConsistent) {
  const auto line = circle(2.0, 1257);
  for (const bool pp : {false, true}) {
    const auto agent = pp ? pp_agent(line) : ftg_agent();
    const ObservationBatch obs = random_obs(1000, 21);
    std::vector<f1ope::Rng> rngs, rngs2;
    for (int i = 0; i < 1000; ++i) {
      rngs.emplace_back(f1ope::derive_seed(5, static_cast<std::uint64_t>(i)));
      rngs2.emplace_back(f1ope::derive_seed(5, static_cast<std::uint64_t>(i)));
    }
    ActionsX a, b;
    LogProbsX la, lb;
    const int threads = omp_get_max_threads();
    omp_set_num_threads(2);
    agent->sample(obs, rngs.data(), &a, &la);
    omp_set_num_threads(1);
    agent->sample(obs, rngs2.data(), &b, &lb);
    omp_set_num_threads(threads);
    EXPECT_TRUE((a.array() == b.array()).all());
    EXPECT_TRUE((la.array() == lb.array()).all());
    // Returned log-probs are the log density of the returned actions; actions are feasible.
    LogProbsX check;
    agent->log_prob(obs, a, &check);
    EXPECT_TRUE((check.array() == la.array()).all());
    ActionDistribution dist;
    agent->action_distribution(obs, &dist);
    EXPECT_TRUE((a.array() >= dist.lo.array().min(dist.hi.array())).all());
    EXPECT_TRUE((a.array() <= dist.hi.array().max(dist.lo.array())).all());
    // One generator consumed row by row: reproducible for the same seed.
    f1ope::Rng r1(77), r2(77);
    agent->sample(obs, r1, &a, &la);
    agent->sample(obs, r2, &b, &lb);
    EXPECT_TRUE((a.array() == b.array()).all());
    // mean_action is the mode mu.
    ActionsX mu;
    agent->mean_action(obs, &mu);
    EXPECT_TRUE((mu.array() == dist.mean.array()).all());
  }
}

// sample(dist, ...) draws from a precomputed distribution (FQE re-samples the same next
// states every epoch): bit-identical to sample(obs, ...) and to an independent per-row draw
// from TruncatedNormal(mean, sigma, lo, hi), incl. point-mass and NaN rows, any thread count.
TEST(StochasticAgent, SamplingFromPrecomputedDistributionEqualsSamplingAtObservations) {
  const auto line = circle(2.0, 1257);
  for (const bool pp : {false, true}) {
    const auto agent = pp ? pp_agent(line) : ftg_agent();
    ObservationBatch obs = random_obs(500, 88);
    obs.prev_speed[3] = 0.1;   // degenerate speed dim (lo = hi = 0.3)
    obs.prev_steer[4] = 0.8;   // degenerate steer dim (infeasible previous steering)
    obs.prev_speed[5] = std::numeric_limits<double>::quiet_NaN();  // NaN speed dim
    ActionDistribution dist;
    agent->action_distribution(obs, &dist);
    ASSERT_TRUE(dist.degenerate(3, 1));
    ASSERT_TRUE(dist.degenerate(4, 0));
    const auto rngs_of = [](std::uint64_t seed) {
      std::vector<f1ope::Rng> r;
      for (int i = 0; i < 500; ++i) r.emplace_back(f1ope::derive_seed(seed, static_cast<std::uint64_t>(i)));
      return r;
    };
    // Independent reference: one generator per row, dims in order, point masses draw nothing.
    ActionsX ref(500, 2);
    LogProbsX ref_lp(500, 2);
    std::vector<f1ope::Rng> r0 = rngs_of(9);
    for (int i = 0; i < 500; ++i)
      for (int d = 0; d < 2; ++d) {
        const double sigma = d == 0 ? 0.03 : 0.1;  // the agent name's sigma_steer, sigma_speed
        const double mu = dist.mean(i, d), lo = dist.lo(i, d), hi = dist.hi(i, d);
        if (std::isnan(mu) || std::isnan(lo) || std::isnan(hi)) {
          ref(i, d) = ref_lp(i, d) = std::numeric_limits<double>::quiet_NaN();
        } else if (!(hi > lo)) {
          ref(i, d) = mu;
          ref_lp(i, d) = 0.0;
        } else {
          const TruncatedNormal tn(mu, sigma, lo, hi);
          ref(i, d) = tn.sample(r0[static_cast<size_t>(i)]);
          ref_lp(i, d) = tn.log_prob(ref(i, d));
        }
      }
    const auto same = [](const auto& a, const auto& b) {  // bitwise (NaN == NaN)
      return a.rows() == b.rows() &&
             std::memcmp(a.data(), b.data(), sizeof(double) * static_cast<size_t>(a.size())) == 0;
    };
    EXPECT_TRUE(std::isnan(ref(5, 1)));
    EXPECT_EQ(ref(3, 1), 0.3);
    const int threads = omp_get_max_threads();
    for (const int nt : {1, 2}) {
      omp_set_num_threads(nt);
      std::vector<f1ope::Rng> r1 = rngs_of(9), r2 = rngs_of(9);
      ActionsX a, b;
      LogProbsX la, lb;
      agent->sample(obs, r1.data(), &a, &la);
      StochasticAgent::sample(dist, r2.data(), &b, &lb);
      EXPECT_TRUE(same(a, ref)) << "pp " << pp << " threads " << nt;
      EXPECT_TRUE(same(la, ref_lp)) << "pp " << pp << " threads " << nt;
      EXPECT_TRUE(same(b, ref)) << "pp " << pp << " threads " << nt;
      EXPECT_TRUE(same(lb, ref_lp)) << "pp " << pp << " threads " << nt;
      // Without log-probs: the same actions.
      std::vector<f1ope::Rng> r3 = rngs_of(9);
      StochasticAgent::sample(dist, r3.data(), &b, nullptr);
      EXPECT_TRUE(same(b, ref));
      // Prepared once for many draws (FQE): the same actions and log-probs.
      const PreparedActionDistribution prepared(dist);
      EXPECT_EQ(prepared.size(), 500);
      for (int rep = 0; rep < 2; ++rep) {
        std::vector<f1ope::Rng> r4 = rngs_of(9);
        prepared.sample(r4.data(), &b, &lb);
        EXPECT_TRUE(same(b, ref)) << "prepared, pp " << pp << " threads " << nt;
        EXPECT_TRUE(same(lb, ref_lp)) << "prepared, pp " << pp << " threads " << nt;
        std::vector<f1ope::Rng> used = r2;  // the generators after sample(dist, ...)
        bool same_use = true;
        for (size_t i = 0; i < 500; ++i) same_use = same_use && r4[i].next_u64() == used[i].next_u64();
        EXPECT_TRUE(same_use) << "the same generator use";
      }
    }
    omp_set_num_threads(threads);
    // Single generator consumed row by row: both overloads agree.
    f1ope::Rng g1(41), g2(41);
    ActionsX a, b;
    LogProbsX la, lb;
    agent->sample(obs, g1, &a, &la);
    StochasticAgent::sample(dist, g2, &b, &lb);
    EXPECT_TRUE(same(a, b));
    EXPECT_TRUE(same(la, lb));
    // Inconsistent distribution shapes are rejected.
    ActionDistribution bad = dist;
    bad.hi.resize(499, 2);
    EXPECT_THROW(StochasticAgent::sample(bad, g1, &a, nullptr), f1ope::ShapeError);
    EXPECT_THROW(PreparedActionDistribution{bad}, f1ope::ShapeError);
  }
}

TEST(StochasticAgent, LogProbIsBitIdenticalForAnyThreadCount) {
  const auto line = circle(2.0, 1257);
  for (const bool pp : {false, true}) {
    const auto agent = pp ? pp_agent(line) : ftg_agent();
    const ObservationBatch obs = random_obs(5000, 60);
    ActionsX mu;
    agent->mean_action(obs, &mu);
    mu.array() += 0.01;
    LogProbsX one, two;
    const int threads = omp_get_max_threads();
    omp_set_num_threads(1);
    agent->log_prob(obs, mu, &one);
    omp_set_num_threads(2);
    agent->log_prob(obs, mu, &two);
    omp_set_num_threads(threads);
    EXPECT_EQ(std::memcmp(one.data(), two.data(), sizeof(double) * static_cast<size_t>(one.size())), 0);
  }
}

TEST(StochasticAgent, InfeasiblePreviousSteeringIsAPointMass) {
  // |prev steer| > s_max + M = 0.7189: hi = min(0.3, 0.4189 - 0.8) = -0.3811 < lo = -0.3.
  ObservationBatch obs = random_obs(1, 61);
  obs.prev_steer << 0.8;
  const auto agent = ftg_agent();
  ActionDistribution dist;
  agent->action_distribution(obs, &dist);
  EXPECT_TRUE(dist.degenerate(0, 0));
  EXPECT_NEAR(dist.mean(0, 0), 0.4189 - 0.8, 1e-15);  // numpy clip semantics: the upper bound
  ActionsX delta(1, 2);
  delta << -0.3, 0.0;
  LogProbsX lp;
  agent->log_prob(obs, delta, &lp);
  EXPECT_EQ(lp(0, 0), 0.0);
}

TEST(StochasticAgent, SampleMomentsMatchTheTruncatedNormal) {
  ObservationBatch obs = random_obs(1, 30);
  obs.prev_steer << 0.35;   // steer interval [-0.3, 0.0689]: truncation matters
  obs.prev_speed << 4.95;   // speed interval [-0.3, 0.05]
  ObservationBatch many;
  many.resize(20000);
  for (int i = 0; i < 20000; ++i) {
    many.scans.row(i) = obs.scans.row(0);
    many.x[i] = obs.x[0];
    many.y[i] = obs.y[0];
    many.theta[i] = obs.theta[0];
    many.prev_steer[i] = obs.prev_steer[0];
    many.prev_speed[i] = obs.prev_speed[0];
  }
  const auto agent = ftg_agent();
  f1ope::Rng rng(3);
  ActionsX a;
  agent->sample(many, rng, &a, nullptr);
  ActionDistribution dist;
  agent->action_distribution(obs, &dist);
  for (int d = 0; d < 2; ++d) {
    const double sigma = d == 0 ? 0.03 : 0.1;
    const TruncatedNormal tn(dist.mean(0, d), sigma, dist.lo(0, d), dist.hi(0, d));
    EXPECT_NEAR(a.col(d).mean(), tn.mean(), 5 * sigma / std::sqrt(20000.0)) << "dim " << d;
  }
}

TEST(StochasticAgent, SumWithThesisClip) {
  LogProbsX lp(3, 2);
  lp << 2.59, -10.0, -kInf, 1.0, 0.5, 0.25;
  const LogProbClip clip;  // [-7, 2]
  const Eigen::VectorXd clipped = StochasticAgent::sum_log_probs(lp, &clip);
  EXPECT_DOUBLE_EQ(clipped[0], 2.0 - 7.0);
  EXPECT_DOUBLE_EQ(clipped[1], -7.0 + 1.0);
  EXPECT_DOUBLE_EQ(clipped[2], 0.75);
  const Eigen::VectorXd raw = StochasticAgent::sum_log_probs(lp);
  EXPECT_DOUBLE_EQ(raw[0], 2.59 - 10.0);
  EXPECT_EQ(raw[1], -kInf);
  // log_prob_sum == row sums of log_prob.
  const auto agent = ftg_agent();
  const ObservationBatch obs = random_obs(50, 40);
  ActionsX mu;
  agent->mean_action(obs, &mu);
  LogProbsX per;
  agent->log_prob(obs, mu, &per);
  const Eigen::VectorXd s = agent->log_prob_sum(obs, mu, &clip);
  for (int i = 0; i < 50; ++i)
    EXPECT_DOUBLE_EQ(s[i], std::min(std::max(per(i, 0), -7.0), 2.0) + std::min(std::max(per(i, 1), -7.0), 2.0));
}

TEST(StochasticAgent, ShapeAndConfigErrors) {
  const auto agent = ftg_agent();
  ObservationBatch obs = random_obs(10, 50);
  ActionsX delta(9, 2);
  delta.setZero();
  LogProbsX lp;
  EXPECT_THROW_MSG(agent->log_prob(obs, delta, &lp), f1ope::ShapeError, "agent log_prob: delta rows: expected 10, got 9");
  obs.scans.conservativeResize(8, 54);
  ActionsX t;
  EXPECT_THROW_MSG(agent->targets(obs, &t), f1ope::ShapeError, "FTG observation: scans rows: expected 10, got 8");
  obs.prev_speed.resize(3);
  EXPECT_THROW_MSG(agent->targets(obs, &t), f1ope::ShapeError, "prev_speed rows");
  EXPECT_THROW_MSG(make_agent(parse_agent_name("pure_pursuit2_0.6_1.0_raceline2_0.3_0.5")), f1ope::ConfigError,
                   "[f1ope.agents.E030] agent 'pure_pursuit2_0.6_1.0_raceline2_0.3_0.5': Pure Pursuit needs a raceline resolver");
  EXPECT_THROW_MSG(FollowTheGapAgent(parse_agent_name("pure_pursuit2_0.6_1.0_raceline2_0.3_0.5")), f1ope::ConfigError,
                   "[f1ope.agents.E030] FollowTheGapAgent: spec family is pure_pursuit");
  EXPECT_EQ(agent->name(), "StochasticContinousFTGAgent_0.5_2_0.7_0.03_0.1_5.0_0.3_0.5");
  const auto line = circle(2.0, 100);
  EXPECT_EQ(pp_agent(line)->name(), "pure_pursuit2_0.6_1.0_raceline2_0.3_0.5");
}

}  // namespace
