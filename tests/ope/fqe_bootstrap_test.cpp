// Bootstrap CI of the FQE estimate (ope/fqe/bootstrap.hpp): resamples of the evaluation starts
// against a naive resampling loop with the documented seed rule, an FQE estimate of a small model
// end to end, thread-count independence and errors.
#include "f1ope/ope/fqe/bootstrap.hpp"

#include <gtest/gtest.h>
#include <omp.h>

#include <algorithm>
#include <cmath>
#include <vector>

#include "f1ope/core/error.hpp"
#include "f1ope/core/rng.hpp"
#include "support/test_util.hpp"

namespace {

using namespace f1ope::ope;
using Eigen::MatrixXf;
using Eigen::VectorXd;

double naive_percentile(std::vector<double> x, double q) {
  std::sort(x.begin(), x.end());
  const double h = q * static_cast<double>(x.size() - 1);
  const std::size_t lo = static_cast<std::size_t>(h);
  const std::size_t hi = std::min(lo + 1, x.size() - 1);
  return x[lo] + (h - static_cast<double>(lo)) * (x[hi] - x[lo]);
}

/// Naive bootstrap of the mean of v: resample b draws |v| indices from
/// Rng(derive_seed(derive_seed(seed, 0x626f6f74 "boot"), b, 0)).
std::vector<double> naive_means(const VectorXd& v, std::uint64_t seed, int B) {
  const std::uint64_t base = f1ope::derive_seed(seed, 0x626f6f74ULL);
  std::vector<double> means;
  for (int b = 0; b < B; ++b) {
    f1ope::Rng rng(f1ope::derive_seed(base, static_cast<std::uint64_t>(b), 0));
    double s = 0.0;
    for (Eigen::Index k = 0; k < v.size(); ++k) s += v(static_cast<Eigen::Index>(rng.uniform_index(v.size())));
    means.push_back(s / static_cast<double>(v.size()));
  }
  return means;
}

TEST(FqeBootstrap, MatchesANaiveResamplingLoop) {
  const VectorXd v = (VectorXd(7) << 3.0, 10.5, -1.25, 4.0, 4.0, 8.75, 0.5).finished();
  fqe::FqeEstimate est;
  est.per_start = v;
  est.value = v.mean();
  const BootstrapResult r = fqe::bootstrap_fqe(est, BootstrapOptions{80, 42, 0.9});
  const std::vector<double> m = naive_means(v, 42, 80);
  ASSERT_EQ(r.samples.size(), 80);
  EXPECT_EQ(r.n_failed, 0);
  for (int b = 0; b < 80; ++b) EXPECT_DOUBLE_EQ(r.samples(b), m[static_cast<std::size_t>(b)]) << b;
  EXPECT_DOUBLE_EQ(r.ci_low, naive_percentile(m, 0.05));
  EXPECT_DOUBLE_EQ(r.ci_high, naive_percentile(m, 0.95));
  double mean = 0.0, var = 0.0;
  for (double x : m) mean += x / 80.0;
  for (double x : m) var += (x - mean) * (x - mean) / 80.0;
  EXPECT_NEAR(r.std, std::sqrt(var), 1e-12);
  EXPECT_LT(r.ci_low, est.value);
  EXPECT_GT(r.ci_high, est.value);
}

TEST(FqeBootstrap, EndToEndWithEstimateFqe) {
  // Q(s, a) = s + a + 1 (FQE-L2: hidden ReLU(s + a + 1), output 0.01 h, scale 100); a ~ U(0, 2).
  f1ope::nn::Mlp net(f1ope::nn::MlpShape{2, {1}, 1});
  net.mutable_weight(0) << 1.0f, 1.0f;
  net.mutable_bias(0)(0) = 1.0f;
  net.mutable_weight(1)(0, 0) = 0.01f;
  net.mutable_bias(1)(0) = 0.0f;
  const fqe::FqeModel model(fqe::Variant::kL2, net, 1, 1, 100.0f, fqe::Support{0.0f, 100.0f, 101});
  const MatrixXf s0 = (MatrixXf(1, 6) << 0.0f, 1.0f, 2.0f, 3.0f, 4.0f, 5.0f).finished();
  const fqe::ActionSampler sampler = [](std::uint64_t seed, Eigen::Ref<MatrixXf> out) {
    for (Eigen::Index i = 0; i < out.cols(); ++i) {
      f1ope::Rng rng(f1ope::derive_seed(seed, static_cast<std::uint64_t>(i)));
      out(0, i) = static_cast<float>(rng.uniform(0.0, 2.0));
    }
  };
  const fqe::FqeEstimate est = fqe::estimate_fqe(model, s0, sampler, 20, 9);
  // Per-start values by hand: s + mean_k a_k + 1.
  VectorXd per(6);
  for (int m = 0; m < 6; ++m) {
    double a = 0.0;
    for (int k = 0; k < 20; ++k) {
      f1ope::Rng rng(f1ope::derive_seed(f1ope::derive_seed(9, static_cast<std::uint64_t>(k)), static_cast<std::uint64_t>(m)));
      a += static_cast<float>(rng.uniform(0.0, 2.0));
    }
    per(m) = m + a / 20.0 + 1.0;
  }
  ASSERT_TRUE(est.per_start.isApprox(per, 1e-5));
  const BootstrapResult r = fqe::bootstrap_fqe(est, BootstrapOptions{50, 9, 0.95});
  const std::vector<double> m = naive_means(est.per_start, 9, 50);
  for (int b = 0; b < 50; ++b) EXPECT_DOUBLE_EQ(r.samples(b), m[static_cast<std::size_t>(b)]);
  EXPECT_DOUBLE_EQ(r.ci_low, naive_percentile(m, 0.025));
  EXPECT_DOUBLE_EQ(r.ci_high, naive_percentile(m, 0.975));
}

TEST(FqeBootstrap, BitIdenticalForAnyThreadCountSeededAndChecked) {
  VectorXd v(40);
  f1ope::Rng rng(1);
  for (Eigen::Index i = 0; i < v.size(); ++i) v(i) = rng.normal();
  const int threads = omp_get_max_threads();
  omp_set_num_threads(1);
  const BootstrapResult one = fqe::bootstrap_start_mean(v, BootstrapOptions{64, 7, 0.95});
  omp_set_num_threads(std::max(2, threads));
  const BootstrapResult many = fqe::bootstrap_start_mean(v, BootstrapOptions{64, 7, 0.95});
  omp_set_num_threads(threads);
  EXPECT_EQ(one.samples, many.samples);
  EXPECT_NE(one.samples, fqe::bootstrap_start_mean(v, BootstrapOptions{64, 8, 0.95}).samples);
  // The resample stream is not an action-draw stream of the same seed.
  EXPECT_NE(fqe::bootstrap_seed(7), f1ope::derive_seed(7, 0));
  EXPECT_EQ(fqe::bootstrap_seed(7), f1ope::derive_seed(7, fqe::kBootstrapStream));
  EXPECT_THROW_MSG(fqe::bootstrap_start_mean(v, BootstrapOptions{0, 7, 0.95}), f1ope::ConfigError, "[f1ope.ope.E025]");
  EXPECT_THROW_MSG(fqe::bootstrap_start_mean(v, BootstrapOptions{10, 7, 1.0}), f1ope::ConfigError, "[f1ope.ope.E025]");
  EXPECT_THROW_MSG(fqe::bootstrap_start_mean(VectorXd(0), BootstrapOptions{10, 7, 0.95}), f1ope::EstimationError,
                   "[f1ope.ope.E024]");
  VectorXd bad = v;
  bad(3) = std::nan("");
  EXPECT_THROW_MSG(fqe::bootstrap_start_mean(bad, BootstrapOptions{10, 7, 0.95}), f1ope::ConfigError,
                   "[f1ope.ope.E1610]");
}

}  // namespace
