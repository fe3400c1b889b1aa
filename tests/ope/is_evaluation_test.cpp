#include "f1ope/ope/is/evaluation.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "support/test_util.hpp"

namespace {

using namespace f1ope::ope;
using namespace f1ope::ope::is;

// Four length-1 trajectories: WIS of a group = weighted mean of its rewards.
TrajectoryBatch four() {
  TrajectoryBatch b;
  b.log_ratio.resize(4, 1);
  b.rewards.resize(4, 1);
  b.termination_index = Eigen::VectorXi::Zero(4);
  b.log_ratio << 0.0, std::log(3.0), 0.0, -std::numeric_limits<double>::infinity();
  b.rewards << 1.0, 5.0, 2.0, 7.0;
  b.gamma = 0.99;
  return b;
}

TEST(IsEvaluation, MeanOverEvalStartsWithDuplicates) {
  const TrajectoryBatch b = four();
  // Start 0 and 1 share group {0, 1}: WIS = (1 + 15) / 4 = 4; start 2: {2} -> 2.
  const std::vector<RowSet> groups = {{0, 1}, {0, 1}, {2}};
  const AgentEstimate a = estimate_agent(Method::kWis, b, groups);
  EXPECT_DOUBLE_EQ(a.value, (4.0 + 4.0 + 2.0) / 3.0);
  EXPECT_EQ(a.status, Status::kOk);
  EXPECT_EQ(a.n_starts, 3);
  ASSERT_EQ(a.per_start.size(), 3u);
  EXPECT_DOUBLE_EQ(a.per_start[2].value, 2.0);
  // IS: (1*1 + 3*5)/2 = 8 and 2.
  EXPECT_DOUBLE_EQ(estimate_agent(Method::kIs, b, groups).value, (8.0 + 8.0 + 2.0) / 3.0);
}

TEST(IsEvaluation, ZeroWeightStartsAreExcludedAndReported) {
  const TrajectoryBatch b = four();
  const AgentEstimate a = estimate_agent(Method::kWis, b, {{0, 1}, {3}});
  EXPECT_DOUBLE_EQ(a.value, 4.0);
  EXPECT_EQ(a.n_excluded, 1);
  EXPECT_EQ(a.status, Status::kPartialZeroWeight);
  EXPECT_EQ(a.per_start[1].status, Status::kZeroWeight);
  const AgentEstimate z = estimate_agent(Method::kWis, b, {{3}, {3}});
  EXPECT_EQ(z.status, Status::kZeroWeight);
  EXPECT_EQ(z.value, 0.0);
  EXPECT_FALSE(std::isnan(z.value));
}

TEST(IsEvaluationBadInput, OneOverflowingStartMakesTheAgentOverflowNotScorable) {
  // Row 1 has a weight e^800 (beyond the double range) for reward 1: IS of group {1} overflows.
  TrajectoryBatch b = four();
  b.log_ratio(1, 0) = 800.0;
  const std::vector<RowSet> groups = {{0}, {2}, {1}, {0, 2}};
  for (const Method m : {Method::kIs, Method::kPdis}) {  // the rule is the same for HPHWIS (estimate_agent)
    const AgentEstimate a = estimate_agent(m, b, groups, {}, BootstrapOptions{20, 1, 0.95});
    EXPECT_EQ(a.per_start[2].status, Status::kOverflow);
    EXPECT_EQ(a.status, Status::kOverflow);  // was partial-zero-weight with the finite mean of the others
    EXPECT_TRUE(std::isinf(a.value) && a.value > 0);
    EXPECT_FALSE(a.bootstrap.has_value());
    EXPECT_EQ(to_string(a.status), std::string("overflow"));
  }
}

TEST(IsEvaluation, BootstrapBracketsTheEstimate) {
  f1ope::Rng rng(4);
  TrajectoryBatch b;
  const int n = 200, h = 5;
  b.log_ratio.resize(n, h);
  b.rewards.resize(n, h);
  b.termination_index.resize(n);
  for (int i = 0; i < n; ++i) {
    for (int t = 0; t < h; ++t) {
      b.log_ratio(i, t) = rng.normal(0.0, 0.2);
      b.rewards(i, t) = rng.uniform();
    }
    b.termination_index(i) = static_cast<int>(rng.uniform_index(h));
  }
  RowSet g1, g2;
  for (int i = 0; i < n; ++i) (i < 120 ? g1 : g2).push_back(i);
  BootstrapOptions o;
  o.n_resamples = 100;
  o.seed = 1;
  const AgentEstimate a = estimate_agent(Method::kTpdwis, b, {g1, g2}, {}, o);
  ASSERT_TRUE(a.bootstrap.has_value());
  EXPECT_EQ(a.bootstrap->samples.size(), 100);
  EXPECT_LT(a.bootstrap->ci_low, a.value);
  EXPECT_GT(a.bootstrap->ci_high, a.value);
  EXPECT_GT(a.bootstrap->std, 0.0);
  const AgentEstimate again = estimate_agent(Method::kTpdwis, b, {g1, g2}, {}, o);
  EXPECT_EQ(again.bootstrap->samples, a.bootstrap->samples);
}

}  // namespace
