#include "f1ope/ope/start_groups.hpp"

#include <gtest/gtest.h>
#include <omp.h>

#include <cmath>

#include "support/test_util.hpp"

namespace {

using namespace f1ope::ope;

Eigen::MatrixXd pts(std::initializer_list<std::pair<double, double>> xy) {
  Eigen::MatrixXd m(static_cast<Eigen::Index>(xy.size()), 2);
  Eigen::Index i = 0;
  for (auto [x, y] : xy) m.row(i++) << x, y;
  return m;
}

TEST(StartGroups, WithinRadiusStrict) {
  // Distances from (0,0): 0, 0.5, 0.999, 1.0 (excluded, strict <), 0.6, 0.3, 5.
  const Eigen::MatrixXd train = pts({{0, 0}, {0.5, 0}, {0, 0.999}, {1.0, 0}, {0.6, 0}, {0, -0.3}, {5, 5}});
  const Eigen::MatrixXd eval = pts({{0, 0}});
  const auto g = group_by_start(train, eval);
  ASSERT_EQ(g.size(), 1u);
  EXPECT_EQ(g[0], (RowSet{0, 1, 2, 4, 5}));
}

TEST(StartGroups, TooFewIsAnErrorNamingTheStart) {
  const Eigen::MatrixXd train = pts({{0, 0}, {0.5, 0}, {5, 5}, {6, 6}, {7, 7}, {8, 8}});
  const Eigen::MatrixXd eval = pts({{0.1, 0.0}, {0.2, 0.1}});
  EXPECT_THROW_MSG(group_by_start(train, eval), f1ope::EstimationError,
                   "[f1ope.ope.E020] evaluation start 0 at (x, y) = (0.1, 0): 2 training trajectories start "
                   "within r_start = 1 m (6 in total), need at least 5");
  StartGroupOptions o;
  o.fallback = GroupFallback::kNearest;
  const auto g = group_by_start(train, eval, o);
  // Nearest 5 of (0.1, 0): 0, 1, then (5,5), (6,6), (7,7).
  EXPECT_EQ(g[0], (RowSet{0, 1, 2, 3, 4}));
  o.min_size = 7;
  EXPECT_THROW_MSG(group_by_start(train, eval, o), f1ope::EstimationError, "need at least 7");
  o.radius = 0;
  EXPECT_THROW_MSG(group_by_start(train, eval, o), f1ope::ConfigError, "[f1ope.ope.E022]");
  EXPECT_THROW_MSG(group_by_start(Eigen::MatrixXd::Zero(3, 3), eval), f1ope::ShapeError, "[f1ope.ope.E021]");
}

TEST(StartGroups, AverageExcludesUndefinedStarts) {
  const std::vector<RowSet> groups = {{0, 1}, {2}, {3, 4, 5}};
  const StartAverage a = average_over_starts(groups, [](const RowSet& g) -> std::optional<double> {
    if (g.size() == 1) return std::nullopt;
    return static_cast<double>(g.size());
  });
  EXPECT_DOUBLE_EQ(a.value, 2.5);
  EXPECT_EQ(a.n_used, 2);
  EXPECT_EQ(a.n_excluded, 1);
  EXPECT_THROW_MSG(average_over_starts({}, [](const RowSet&) { return std::optional<double>(1.0); }),
                   f1ope::EstimationError, "[f1ope.ope.E024]");
}

TEST(StartGroups, PercentileMatchesLinearInterpolation) {
  // numpy.percentile([1, 2, 3, 4], 25) = 1.75; 50 -> 2.5; 100 -> 4.
  EXPECT_DOUBLE_EQ(percentile({4, 1, 3, 2}, 0.25), 1.75);
  EXPECT_DOUBLE_EQ(percentile({4, 1, 3, 2}, 0.5), 2.5);
  EXPECT_DOUBLE_EQ(percentile({4, 1, 3, 2}, 1.0), 4.0);
  EXPECT_DOUBLE_EQ(percentile({7}, 0.3), 7.0);
  EXPECT_THROW_MSG(percentile({}, 0.5), f1ope::ConfigError, "[f1ope.ope.E023]");
  EXPECT_THROW_MSG(percentile({1}, 1.5), f1ope::ConfigError, "[f1ope.ope.E023]");
}

TEST(StartGroups, BootstrapOfMeanIsDeterministicAndCalibrated) {
  // Per-trajectory values; fn = mean of the resampled values. The bootstrap std of a mean of n
  // iid values approximates the population std / sqrt(n).
  std::vector<double> vals;
  f1ope::Rng rng(1);
  for (int i = 0; i < 400; ++i) vals.push_back(rng.normal(3.0, 2.0));
  RowSet all(400);
  for (int i = 0; i < 400; ++i) all[i] = i;
  const std::vector<RowSet> groups = {all};
  auto fn = [&](const RowSet& rows) -> std::optional<double> {
    double s = 0;
    for (auto r : rows) s += vals[static_cast<std::size_t>(r)];
    return s / rows.size();
  };
  BootstrapOptions o;
  o.n_resamples = 400;
  o.seed = 17;
  omp_set_num_threads(1);
  const BootstrapResult a = bootstrap_over_starts(groups, fn, o);
  omp_set_num_threads(2);
  const BootstrapResult b = bootstrap_over_starts(groups, fn, o);
  ASSERT_EQ(a.samples.size(), 400);
  EXPECT_EQ(a.samples, b.samples);  // bit-identical across thread counts
  EXPECT_EQ(a.ci_low, b.ci_low);
  double m = 0, v = 0;
  for (double x : vals) m += x;
  m /= vals.size();
  for (double x : vals) v += (x - m) * (x - m);
  const double se = std::sqrt(v / vals.size() / vals.size());
  EXPECT_NEAR(a.std, se, 0.15 * se);
  EXPECT_LT(a.ci_low, m);
  EXPECT_GT(a.ci_high, m);
  EXPECT_NEAR(a.ci_high - a.ci_low, 2 * 1.96 * se, 0.25 * 2 * 1.96 * se);
  // Another seed gives different resamples.
  o.seed = 18;
  EXPECT_NE(bootstrap_over_starts(groups, fn, o).samples, a.samples);
  // Resample indices stay in the group.
  const RowSet r = bootstrap_resample({10, 20, 30}, 5, 0, 0);
  for (auto i : r) EXPECT_TRUE(i == 10 || i == 20 || i == 30);
  o.n_resamples = 0;
  EXPECT_THROW_MSG(bootstrap_over_starts(groups, fn, o), f1ope::ConfigError, "[f1ope.ope.E025]");
  o.n_resamples = 5;
  EXPECT_THROW_MSG(bootstrap_over_starts(groups, [](const RowSet&) { return std::optional<double>(); }, o),
                   f1ope::EstimationError, "[f1ope.ope.E026]");
}

}  // namespace
