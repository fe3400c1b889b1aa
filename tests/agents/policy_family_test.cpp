// The policy-family registry (issue 19): FTG and PP are registrations whose policies are the
// thesis agents bit for bit; a family defined in this test (tests/support/linear_rays_policy.hpp)
// is found by name and by YAML, gives exact log-probs (independent erf computation), and samples
// reproducibly; registry errors have ids.
#include "f1ope/agents/policy_family.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <fstream>

#include "f1ope/agents/agent_spec.hpp"
#include "f1ope/core/error.hpp"
#include "support/linear_rays_policy.hpp"
#include "support/test_util.hpp"

F1OPE_REGISTER_POLICY_FAMILY(f1ope::test::linear_rays_family());

namespace {

using namespace f1ope;
namespace fs = std::filesystem;
using agents::LogProbsX;
using sim::ActionsX;

// Random observations with corridor-like scans and previous commands in range.
sim::ObservationBatch random_obs(int n, std::uint64_t seed) {
  Rng rng(seed);
  sim::ObservationBatch obs;
  obs.resize(n);
  for (int i = 0; i < n; ++i) {
    obs.x[i] = rng.uniform(-2, 2);
    obs.y[i] = rng.uniform(-2, 2);
    obs.theta[i] = rng.uniform(0, 6.28);
    obs.vx[i] = rng.uniform(0, 3);
    obs.vy[i] = obs.omega[i] = 0.0;
    obs.prev_steer[i] = rng.uniform(-0.4, 0.4);
    obs.prev_speed[i] = rng.uniform(0.5, 5.0);
    obs.timestep[i] = i;
    for (int k = 0; k < sim::kNumRays; ++k) obs.scans(i, k) = static_cast<float>(rng.uniform(0.05, 1.0));
  }
  return obs;
}

double tn_log_pdf_erf(double x, double mu, double sigma, double lo, double hi) {
  if (x < lo || x > hi) return -INFINITY;
  const double a = (lo - mu) / sigma, b = (hi - mu) / sigma, z = (x - mu) / sigma;
  const double mass = 0.5 * (std::erf(b / std::sqrt(2.0)) - std::erf(a / std::sqrt(2.0)));
  return -0.5 * z * z - std::log(sigma * std::sqrt(2.0 * M_PI) * mass);
}

bool same_bits(const Eigen::MatrixXd& a, const Eigen::MatrixXd& b) {
  return a.rows() == b.rows() && a.cols() == b.cols() &&
         std::memcmp(a.data(), b.data(), sizeof(double) * static_cast<std::size_t>(a.size())) == 0;
}

map::Raceline square_raceline() {
  map::Raceline r;
  r.name = "raceline2";
  const int n = 40;
  r.x.resize(n);
  r.y.resize(n);
  r.v.resize(n);
  for (int i = 0; i < n; ++i) {
    r.x[i] = 2.0 * std::cos(-2.0 * M_PI * i / n);
    r.y[i] = 2.0 * std::sin(-2.0 * M_PI * i / n);
    r.v[i] = 3.0;
  }
  return r;
}

}  // namespace

TEST(PolicyFamily, BuiltinsAreRegisteredFirst) {
  const auto fams = agents::policy_families();
  ASSERT_GE(fams.size(), 3u);
  EXPECT_EQ(fams[0].id, "ftg");
  EXPECT_EQ(fams[0].label, "FTG");
  EXPECT_EQ(fams[1].id, "pure_pursuit");
  EXPECT_EQ(fams[1].label, "PP");
  EXPECT_NE(agents::policy_families_markdown().find("| `linear_rays` | LIN |"), std::string::npos);
}

TEST(PolicyFamily, BuiltinPoliciesAreTheThesisAgentsBitForBit) {
  const map::Raceline line = square_raceline();
  const agents::RacelineResolver resolver = [&](const std::string&) -> const map::Raceline& { return line; };
  const sim::ObservationBatch obs = random_obs(300, 7);
  for (const std::string name : {"StochasticContinousFTGAgent_0.5_2_0.7_0.03_0.1_5.0_0.3_0.5",
                                 "pure_pursuit2_0.6_1.0_raceline2_0.3_0.5"}) {
    const auto direct = agents::make_agent(agents::parse_agent_name(name), resolver);
    const auto policy = agents::make_policy(name, resolver);
    EXPECT_EQ(policy->name(), direct->name());
    ActionsX m1, m2, d1, d2;
    direct->mean_action(obs, &m1);
    policy->mean_action(obs, &m2);
    EXPECT_TRUE(same_bits(m1, m2)) << name;
    Rng r1(3), r2(3);
    LogProbsX l1, l2;
    direct->sample(obs, r1, &d1, &l1);
    policy->sample(obs, r2, &d2, &l2);
    EXPECT_TRUE(same_bits(d1, d2)) << name;
    EXPECT_TRUE(same_bits(l1, l2)) << name;
    LogProbsX p1, p2;
    direct->log_prob(obs, d1, &p1);
    policy->log_prob(obs, d1, &p2);
    EXPECT_TRUE(same_bits(p1, p2)) << name;
    agents::ActionDistribution dist;
    EXPECT_TRUE(policy->truncated_normal_law(obs, &dist));
  }
}

TEST(PolicyFamily, YamlSpecDispatchesOnFamily) {
  const fs::path dir = test::temp_dir("policy_family_yaml");
  {
    std::ofstream(dir / "ftg.yaml") << "family: ftg\nparameters: {gap_blocker: 2, horizon_m: 7.0, speed_coefficient_m: 5.0}\n";
    std::ofstream(dir / "lin.yaml") << "family: linear_rays\nparameters: {k_s: 0.8, v0: 1.5, k_v: 2.0}\n";
    std::ofstream(dir / "bad.yaml") << "family: nonesuch\nparameters: {}\n";
  }
  EXPECT_EQ(agents::canonical_policy_name((dir / "ftg.yaml").string()),
            agents::agent_name(agents::load_agent_spec(dir / "ftg.yaml")));
  EXPECT_EQ(agents::canonical_policy_name((dir / "lin.yaml").string()), "linear_rays_0.80000000000000004_1.5_2");
  EXPECT_EQ(agents::make_policy((dir / "lin.yaml").string())->name(), "linear_rays_0.80000000000000004_1.5_2");
  EXPECT_EQ(agents::policy_family_of((dir / "lin.yaml").string()).id, "linear_rays");
  EXPECT_THROW_MSG(agents::canonical_policy_name((dir / "bad.yaml").string()), Error, "[f1ope.agents.E1755]");
  EXPECT_THROW_MSG(agents::canonical_policy_name((dir / "missing.yaml").string()), Error, "[f1ope.agents.E1753]");
}

TEST(PolicyFamily, UnknownNameAndDuplicateFamilyThrow) {
  EXPECT_THROW_MSG(agents::make_policy("no_such_policy_1"), Error, "[f1ope.agents.E001]");
  EXPECT_THROW_MSG(agents::register_policy_family(test::linear_rays_family()), Error, "[f1ope.agents.E1750]");
  agents::PolicyFamily incomplete;
  incomplete.id = "incomplete";
  EXPECT_THROW_MSG(agents::register_policy_family(incomplete), Error, "[f1ope.agents.E1750]");
}

TEST(PolicyFamily, TestFamilyHasExactLogProbsAndReproducibleSamples) {
  const auto policy = agents::make_policy("linear_rays_0.8_1.5_2.0");
  EXPECT_EQ(policy->name(), "linear_rays_0.80000000000000004_1.5_2");
  agents::ActionDistribution dist;
  EXPECT_FALSE(policy->truncated_normal_law(random_obs(2, 1), &dist));
  const sim::ObservationBatch obs = random_obs(200, 11);
  ActionsX delta;
  LogProbsX lp_sampled;
  Rng rng(5);
  policy->sample(obs, rng, &delta, &lp_sampled);
  LogProbsX lp;
  policy->log_prob(obs, delta, &lp);
  EXPECT_TRUE(same_bits(lp, lp_sampled));
  for (Eigen::Index i = 0; i < obs.size(); ++i) {
    // Independent: the family's formula written out, erf-based density.
    double left = 0, right = 0;
    for (int k = 0; k < 27; ++k) right += obs.scans(i, k);
    for (int k = 28; k < 54; ++k) left += obs.scans(i, k);
    const double gs = 0.8 * (left / 26 - right / 27), gv = 1.5 + 2.0 * obs.scans(i, 27);
    const double slo = -std::min(0.3, 0.4189 + obs.prev_steer[i]), shi = std::min(0.3, 0.4189 - obs.prev_steer[i]);
    const double vlo = std::clamp(0.5 - obs.prev_speed[i], -0.3, 0.3), vhi = std::min(0.3, 5.0 - obs.prev_speed[i]);
    const double ms = std::min(std::max(gs - obs.prev_steer[i], slo), shi);
    const double mv = std::min(std::max(gv - obs.prev_speed[i], vlo), vhi);
    ASSERT_GE(delta(i, 0), slo);
    ASSERT_LE(delta(i, 0), shi);
    EXPECT_NEAR(lp(i, 0), tn_log_pdf_erf(delta(i, 0), ms, 0.05, slo, shi), 1e-9) << i;
    if (vhi > vlo) EXPECT_NEAR(lp(i, 1), tn_log_pdf_erf(delta(i, 1), mv, 0.15, vlo, vhi), 1e-9) << i;
  }
  // One generator per row == the same generators row by row.
  std::vector<Rng> rngs;
  for (int i = 0; i < obs.size(); ++i) rngs.emplace_back(100 + i);
  ActionsX d1, d2;
  policy->sample(obs, rngs.data(), &d1, nullptr);
  ActionsX row;
  d2.resize(obs.size(), 2);
  for (int i = 0; i < obs.size(); ++i) {
    Rng r(100 + i);
    policy->sample(obs.select_rows(std::vector<Eigen::Index>{i}), r, &row, nullptr);
    d2.row(i) = row.row(0);
  }
  EXPECT_TRUE(same_bits(d1, d2));
}
