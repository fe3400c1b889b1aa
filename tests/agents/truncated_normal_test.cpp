// TruncatedNormal: density normalisation, log-probs against an independent erf formula,
// sampling against the density (chi-square), quantile accuracy, mean, argument errors.
#include "f1ope/agents/truncated_normal.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <limits>
#include <vector>

#include "support/test_util.hpp"

namespace {

using f1ope::agents::TruncatedNormal;
constexpr double kInf = std::numeric_limits<double>::infinity();

struct Case {
  double mu, sigma, lo, hi;
};

// Cases: the agents' typical ones (mean inside or on a bound), tails far away, narrow intervals,
// half-infinite intervals.
const std::vector<Case> kCases = {
    {0.1, 0.03, -0.3, 0.3},   {0.3, 0.03, -0.3, 0.3},   {-0.3, 0.1, -0.3, 0.0}, {0.05, 0.1, -0.3, -0.1},
    {0.0, 1.0, 8.0, 9.0},     {0.0, 1.0, 30.0, 31.0},   {0.0, 1.0, -37.0, -35.0}, {0.0, 1.0, 5.0, kInf},
    {0.0, 1.0, -kInf, -10.0}, {0.2, 0.03, 0.2, 0.2001}, {1.0, 2.0, -kInf, kInf}, {0.0, 1.0, 0.5, 0.5001},
    {0.0, 0.1, 0.3, 0.30001}, {-1.0, 0.5, 3.0, 3.5},
};

// Finite integration window of a case (infinite ends cut where the density is < 1e-300).
void window(const Case& c, double* a, double* b) {
  *a = std::isfinite(c.lo) ? c.lo : std::min(c.hi, c.mu) - 40.0 * c.sigma;
  *b = std::isfinite(c.hi) ? c.hi : std::max(c.lo, c.mu) + 40.0 * c.sigma;
}

// Composite Simpson rule of f on [a, b] with n (even) panels.
template <typename F>
double simpson(F f, double a, double b, int n) {
  const double h = (b - a) / n;
  double s = f(a) + f(b);
  for (int i = 1; i < n; ++i) s += f(a + i * h) * (i % 2 ? 4.0 : 2.0);
  return s * h / 3.0;
}

// Independent standard normal mass of [a, b] by erf / erfc (in whichever tail is accurate).
double mass_erf(double a, double b) {
  if (a > 0) return 0.5 * (std::erfc(a / std::sqrt(2.0)) - std::erfc(b / std::sqrt(2.0)));
  if (b < 0) return 0.5 * (std::erfc(-b / std::sqrt(2.0)) - std::erfc(-a / std::sqrt(2.0)));
  return 0.5 * (std::erf(b / std::sqrt(2.0)) - std::erf(a / std::sqrt(2.0)));
}

TEST(TruncatedNormal, DensityIntegratesToOne) {
  for (const Case& c : kCases) {
    const TruncatedNormal tn(c.mu, c.sigma, c.lo, c.hi);
    double a, b;
    window(c, &a, &b);
    const double integral = simpson([&](double x) { return tn.prob(x); }, a, b, 200000);
    EXPECT_NEAR(integral, 1.0, 1e-9) << "mu " << c.mu << " sigma " << c.sigma << " [" << c.lo << ", " << c.hi << "]";
  }
}

TEST(TruncatedNormal, LogProbMatchesErfFormula) {
  for (const Case& c : kCases) {
    const TruncatedNormal tn(c.mu, c.sigma, c.lo, c.hi);
    const double a = (c.lo - c.mu) / c.sigma, b = (c.hi - c.mu) / c.sigma;
    if (b - a < 1e-2) continue;  // erf differences lose digits there; covered by the integral test
    const double log_z = std::log(mass_erf(a, b));
    double wa, wb;
    window(c, &wa, &wb);
    for (int k = 0; k <= 20; ++k) {
      const double x = wa + (wb - wa) * k / 20.0;
      const double z = (x - c.mu) / c.sigma;
      const double expected = -0.5 * z * z - std::log(c.sigma * std::sqrt(2.0 * M_PI)) - log_z;
      EXPECT_NEAR(tn.log_prob(x), expected, 1e-10 * std::max(1.0, std::fabs(expected)))
          << "x " << x << " case mu " << c.mu << " [" << c.lo << ", " << c.hi << "]";
    }
  }
  const TruncatedNormal tn(0.0, 0.03, -0.3, 0.3);
  EXPECT_EQ(tn.log_prob(0.3000001), -kInf);
  EXPECT_EQ(tn.log_prob(-0.31), -kInf);
  EXPECT_TRUE(std::isnan(tn.log_prob(std::nan(""))));
}

TEST(TruncatedNormal, NarrowIntervalDensityIsNearlyUniform) {
  // On an interval of width w << sigma the density tends to 1/w.
  const double w = 1e-9;
  const TruncatedNormal tn(0.1, 0.03, 0.2, 0.2 + w);
  EXPECT_NEAR(tn.log_prob(0.2 + 0.5 * w), -std::log(w), 1e-6);
}

TEST(TruncatedNormal, QuantileInvertsTheCdf) {
  using f1ope::agents::normal::quantile_from_log_lower;
  for (double log_p = std::log(0.5); log_p > -700.0; log_p -= 3.7) {
    const double z = quantile_from_log_lower(log_p);
    // Independent check: log Phi(z) by erfc (valid while erfc does not underflow).
    const double phi = 0.5 * std::erfc(-z / std::sqrt(2.0));
    EXPECT_NEAR(std::log(phi), log_p, 1e-12 * std::max(1.0, -log_p)) << "log p " << log_p;
  }
  // Far below the double range of p: compare with the asymptotic log Phi(z) ~ -z^2/2 - log(-z sqrt(2 pi)).
  const double z = quantile_from_log_lower(-5000.0);
  const double approx = -0.5 * z * z - std::log(-z * std::sqrt(2.0 * M_PI)) + std::log(1.0 - 1.0 / (z * z) + 3.0 / std::pow(z, 4));
  EXPECT_NEAR(approx, -5000.0, 1e-9);
}

TEST(TruncatedNormal, SamplesMatchDensityChiSquare) {
  f1ope::Rng rng(20240611);
  constexpr int kBins = 40;
  constexpr int kSamples = 100000;
  for (const Case& c : kCases) {
    const TruncatedNormal tn(c.mu, c.sigma, c.lo, c.hi);
    double a, b;
    window(c, &a, &b);
    if (!std::isfinite(c.lo) || !std::isfinite(c.hi)) {
      // Bin the bulk only: 0.5 sigma beyond the finite end plus 6 sigma.
      if (!std::isfinite(c.hi)) b = std::max(c.lo, c.mu) + 6.0 * c.sigma;
      if (!std::isfinite(c.lo)) a = std::min(c.hi, c.mu) - 6.0 * c.sigma;
    }
    std::vector<double> counts(kBins + 2, 0.0);  // + underflow/overflow bins for open ends
    double sum = 0.0;
    for (int s = 0; s < kSamples; ++s) {
      const double x = tn.sample(rng);
      ASSERT_GE(x, c.lo);
      ASSERT_LE(x, c.hi);
      sum += x;
      int k = static_cast<int>(std::floor((x - a) / (b - a) * kBins));
      k = x < a ? -1 : (x >= b ? kBins : k);
      counts[static_cast<size_t>(k + 1)] += 1.0;
    }
    // Expected bin probabilities: Simpson of the normal kernel, normalised (naive second method).
    std::vector<double> prob(kBins + 2, 0.0);
    // Kernel exp(-z^2/2) scaled by its value at the interval point nearest mu (no underflow).
    const double m = std::min(std::max(c.mu, a), b);
    const double shift = 0.5 * std::pow((m - c.mu) / c.sigma, 2);
    auto f = [&](double x) { const double z = (x - c.mu) / c.sigma; return std::exp(-0.5 * z * z + shift); };
    double total = 0.0;
    for (int k = 0; k < kBins; ++k) {
      const double x0 = a + (b - a) * k / kBins, x1 = a + (b - a) * (k + 1) / kBins;
      prob[static_cast<size_t>(k + 1)] = simpson(f, x0, x1, 200);
      total += prob[static_cast<size_t>(k + 1)];
    }
    if (!std::isfinite(c.lo)) { prob[0] = simpson(f, a - 40 * c.sigma, a, 20000); total += prob[0]; }
    if (!std::isfinite(c.hi)) { prob[kBins + 1] = simpson(f, b, b + 40 * c.sigma, 20000); total += prob[kBins + 1]; }
    double chi2 = 0.0;
    int used = 0;
    for (size_t k = 0; k < prob.size(); ++k) {
      const double e = prob[k] / total * kSamples;
      if (e < 1e-9) {
        EXPECT_EQ(counts[k], 0.0);
        continue;
      }
      chi2 += (counts[k] - e) * (counts[k] - e) / e;
      ++used;
    }
    // chi-square 0.999 quantile for used - 1 degrees of freedom (Wilson-Hilferty).
    const double df = used - 1.0, t = 2.0 / (9.0 * df);
    const double critical = df * std::pow(1.0 - t + 3.09 * std::sqrt(t), 3);
    EXPECT_LT(chi2, critical)
        << "chi2 " << chi2 << " bins " << used << " case mu " << c.mu << " [" << c.lo << ", " << c.hi << "]";
    // The sample mean agrees with mean() within 5 standard errors (sd <= sigma).
    EXPECT_NEAR(sum / kSamples, tn.mean(), 5.0 * c.sigma / std::sqrt(kSamples)) << "case mu " << c.mu;
  }
}

// sample(rng, sample_constants()) is the same draw as sample(rng) (FQE's prepared sampler):
// bitwise over all cases (narrow, flipped, far tails, infinite ends) and both inversion branches;
// the constants are log Phi at the oriented standardised ends.
TEST(TruncatedNormal, SampleWithPrecomputedConstantsIsBitIdentical) {
  for (const Case& c : kCases) {
    const TruncatedNormal tn(c.mu, c.sigma, c.lo, c.hi);
    const TruncatedNormal::SampleConstants k = tn.sample_constants();
    const double a = (c.lo - c.mu) / c.sigma, b = (c.hi - c.mu) / c.sigma;
    if (!f1ope::agents::normal::is_narrow(a, b)) {
      const bool flip = a > 0.0;
      EXPECT_EQ(k.log_cdf_lower, f1ope::agents::normal::log_cdf(flip ? -b : a)) << c.mu << " " << c.lo;
      EXPECT_EQ(k.log_cdf_neg_upper, f1ope::agents::normal::log_cdf(flip ? a : -b)) << c.mu << " " << c.lo;
    }
    f1ope::Rng r1(99), r2(99);
    for (int s = 0; s < 2000; ++s) {
      const double x = tn.sample(r1), y = tn.sample(r2, k);
      ASSERT_EQ(std::memcmp(&x, &y, sizeof x), 0)
          << "case mu " << c.mu << " [" << c.lo << ", " << c.hi << "] draw " << s;
    }
    EXPECT_EQ(r1.next_u64(), r2.next_u64());  // the same number of uniforms consumed
  }
}

TEST(TruncatedNormal, MeanAndCdfMatchQuadrature) {
  for (const Case& c : kCases) {
    const TruncatedNormal tn(c.mu, c.sigma, c.lo, c.hi);
    double a, b;
    window(c, &a, &b);
    const double m = simpson([&](double x) { return x * tn.prob(x); }, a, b, 200000);
    EXPECT_NEAR(tn.mean(), m, 1e-9 * std::max(1.0, std::fabs(m))) << "case mu " << c.mu << " [" << c.lo << ", " << c.hi << "]";
    const double xm = 0.5 * (a + b);
    const double cdf = simpson([&](double x) { return tn.prob(x); }, a, xm, 200000);
    EXPECT_NEAR(tn.cdf(xm), cdf, 1e-9) << "case mu " << c.mu;
  }
}

TEST(TruncatedNormal, RejectsBadArguments) {
  EXPECT_THROW_MSG(TruncatedNormal(0.0, 0.0, -1.0, 1.0), f1ope::ConfigError, "[f1ope.agents.E050]");
  EXPECT_THROW_MSG(TruncatedNormal(0.0, -1.0, -1.0, 1.0), f1ope::ConfigError, "sigma = -1");
  EXPECT_THROW_MSG(TruncatedNormal(0.0, 1.0, 1.0, 1.0), f1ope::ConfigError, "lo < hi");
  EXPECT_THROW_MSG(TruncatedNormal(0.0, 1.0, 2.0, 1.0), f1ope::ConfigError, "[f1ope.agents.E050]");
}

}  // namespace
