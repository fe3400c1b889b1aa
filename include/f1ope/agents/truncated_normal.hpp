// The truncated normal distribution of the stochastic agents (thesis §3.2, §4.3.1): each delta
// action is N(mu, sigma^2) truncated to its feasible interval [lo, hi], so every feasible action
// has positive density and importance ratios are always defined. log_prob is exact (the
// truncation's normalising constant included) and numerically stable for intervals far in a
// tail or very narrow; sampling is by exact inversion of the CDF (Wichura's AS 241 quantile,
// refined by one Newton step in log space), with uniform-proposal rejection for very narrow
// intervals. All functions are pure and thread-safe.
//
// Density (thesis_code_differences.md §1.2, scipy.stats.truncnorm):
//   p(x) = phi((x - mu)/sigma) / (sigma * (Phi(b) - Phi(a)))  for lo <= x <= hi, 0 outside,
//   with a = (lo - mu)/sigma, b = (hi - mu)/sigma.
#pragma once

#include <algorithm>
#include <cmath>
#include <limits>

#include "f1ope/core/error.hpp"
#include "f1ope/core/rng.hpp"

namespace f1ope::agents {

namespace normal {

constexpr double kLogSqrt2Pi = 0.91893853320467274178;  // log(sqrt(2 pi))
constexpr double kSqrt1_2 = 0.70710678118654752440;     // 1/sqrt(2)

/// log phi(z) of the standard normal density.
inline double log_pdf(double z) { return -0.5 * z * z - kLogSqrt2Pi; }

/// Phi(z), the standard normal CDF (via erfc: accurate in the lower tail).
inline double cdf(double z) { return 0.5 * std::erfc(-z * kSqrt1_2); }

/// log Phi(z), accurate for all z (asymptotic series below z = -36 where erfc underflows).
inline double log_cdf(double z) {
  if (z > 6.0) return std::log1p(-0.5 * std::erfc(z * kSqrt1_2));
  if (z > -36.0) return std::log(0.5 * std::erfc(-z * kSqrt1_2));
  if (z == -std::numeric_limits<double>::infinity()) return -std::numeric_limits<double>::infinity();
  // Phi(z) = phi(z)/(-z) * (1 - 1/z^2 + 3/z^4 - 15/z^6 + ...), terms (2k-1)!!/z^(2k).
  const double inv2 = 1.0 / (z * z);
  double term = 1.0, series = 1.0;
  for (int k = 1; k <= 8; ++k) {
    term *= -(2.0 * k - 1.0) * inv2;
    series += term;
  }
  return log_pdf(z) - std::log(-z) + std::log(series);
}

/// log(exp(a) + exp(b)).
inline double log_add_exp(double a, double b) {
  const double m = std::max(a, b);
  if (m == -std::numeric_limits<double>::infinity()) return m;
  return m + std::log1p(std::exp(std::min(a, b) - m));
}

/// True when [a, b] is so narrow that Phi(b) - Phi(a) is evaluated by quadrature (cancellation
/// would otherwise lose digits): (b - a) * (1 + max(|a|, |b|)) < 0.5.
inline bool is_narrow(double a, double b) {
  return (b - a) * (1.0 + std::max(std::fabs(a), std::fabs(b))) < 0.5;
}

/// log of the standard normal mass of [a, b], a < b (either may be infinite).
inline double log_mass(double a, double b) {
  if (is_narrow(a, b)) {
    // 8-point Gauss-Legendre on [a, b] in log space: exact to ~1e-16 relative here.
    static constexpr double kNodes[4] = {0.18343464249564980494, 0.52553240991632898582,
                                         0.79666647741362673959, 0.96028985649753623168};
    static constexpr double kWeights[4] = {0.36268378337836198297, 0.31370664587788728734,
                                           0.22238103445337447054, 0.10122853629037625915};
    const double mid = 0.5 * (a + b), half = 0.5 * (b - a);
    double lse[8], m = -std::numeric_limits<double>::infinity();
    for (int i = 0; i < 4; ++i) {
      const double t1 = mid + half * kNodes[i], t2 = mid - half * kNodes[i];
      lse[2 * i] = std::log(kWeights[i]) - 0.5 * t1 * t1;
      lse[2 * i + 1] = std::log(kWeights[i]) - 0.5 * t2 * t2;
      m = std::max(m, std::max(lse[2 * i], lse[2 * i + 1]));
    }
    double s = 0.0;
    for (double v : lse) s += std::exp(v - m);
    return std::log(half) + m + std::log(s) - kLogSqrt2Pi;
  }
  if (a > 0.0) return log_mass(-b, -a);  // symmetry: keep the work in the lower tail
  if (b <= 0.0) {
    const double lb = log_cdf(b), la = log_cdf(a);
    return lb + std::log1p(-std::exp(la - lb));
  }
  // a <= 0 < b: 1 - Phi(a) - Phi(-b), both terms <= 0.5.
  return std::log1p(-(cdf(a) + cdf(-b)));
}

/// Standard normal quantile z with log Phi(z) = log_p, for log_p <= log(0.5).
/// Wichura (1988), Algorithm AS 241 (PPND16), evaluated from log p in the tail so that p far
/// below the double range works; refined by one Newton step on log Phi.
inline double quantile_from_log_lower(double log_p) {
  if (log_p == -std::numeric_limits<double>::infinity()) return -std::numeric_limits<double>::infinity();
  double z;
  const double p = std::exp(log_p);
  const double q = p - 0.5;
  if (std::fabs(q) <= 0.425) {
    const double r = 0.180625 - q * q;
    z = q *
        (((((((2.5090809287301226727e+3 * r + 3.3430575583588128105e+4) * r + 6.7265770927008700853e+4) * r +
             4.5921953931549871457e+4) * r + 1.3731693765509461125e+4) * r + 1.9715909503065514427e+3) * r +
          1.3314166789178437745e+2) * r + 3.3871328727963666080e+0) /
        (((((((5.2264952788528545610e+3 * r + 2.8729085735721942674e+4) * r + 3.9307895800092710610e+4) * r +
             2.1213794301586595867e+4) * r + 5.3941960214247511077e+3) * r + 6.8718700749205790830e+2) * r +
          4.2313330701600911252e+1) * r + 1.0);
  } else {
    double r = std::sqrt(-log_p);
    if (r <= 5.0) {
      r -= 1.6;
      z = (((((((7.74545014278341407640e-4 * r + 2.27238449892691845833e-2) * r + 2.41780725177450611770e-1) * r +
               1.27045825245236838258e+0) * r + 3.64784832476320460504e+0) * r + 5.76949722146069140550e+0) * r +
            4.63033784615654529590e+0) * r + 1.42343711074968357734e+0) /
          (((((((1.05075007164441684324e-9 * r + 5.47593808499534494600e-4) * r + 1.51986665636164571966e-2) * r +
               1.48103976427480074590e-1) * r + 6.89767334985100004550e-1) * r + 1.67638483018380384940e+0) * r +
            2.05319162663775882187e+0) * r + 1.0);
    } else {
      r -= 5.0;
      z = (((((((2.01033439929228813265e-7 * r + 2.71155556874348757815e-5) * r + 1.24266094738807843860e-3) * r +
               2.65321895265761230930e-2) * r + 2.96560571828504891230e-1) * r + 1.78482653991729133580e+0) * r +
            5.46378491116411436990e+0) * r + 6.65790464350110377720e+0) /
          (((((((2.04426310338993978564e-15 * r + 1.42151175831644588870e-7) * r + 1.84631831751005468180e-5) * r +
               7.86869131145613259100e-4) * r + 1.48753612908506148525e-2) * r + 1.36929880922735805310e-1) * r +
            5.99832206555887937690e-1) * r + 1.0);
    }
    z = -z;  // lower tail
  }
  // Newton on f(z) = log Phi(z) - log p, f'(z) = phi(z)/Phi(z).
  const double lc = log_cdf(z);
  const double step = (lc - log_p) * std::exp(lc - log_pdf(z));
  if (std::isfinite(step)) z -= step;
  return z;
}

}  // namespace normal

/// N(mu, sigma^2) truncated to [lo, hi] (lo < hi, either may be +-infinity; sigma > 0).
class TruncatedNormal {
 public:
  /// Throws ConfigError (agents.E050) unless sigma > 0 and lo < hi.
  TruncatedNormal(double mu, double sigma, double lo, double hi) : mu_(mu), sigma_(sigma), lo_(lo), hi_(hi) {
    if (!(sigma > 0.0) || !std::isfinite(sigma) || !(lo < hi) || !std::isfinite(mu))
      F1OPE_THROW(ConfigError, "agents.E050", "TruncatedNormal(mu = ", mu, ", sigma = ", sigma, ", lo = ", lo,
                  ", hi = ", hi, "): need finite mu, 0 < sigma < inf and lo < hi");
    init();
  }
  /// Same without argument checks (hot loops; the caller guarantees the preconditions).
  static TruncatedNormal unchecked(double mu, double sigma, double lo, double hi) {
    return TruncatedNormal(mu, sigma, lo, hi, Unchecked{});
  }

  double mu() const { return mu_; }
  double sigma() const { return sigma_; }
  double lo() const { return lo_; }
  double hi() const { return hi_; }
  /// log(Phi(b) - Phi(a)): log of the untruncated normal's mass inside [lo, hi].
  double log_mass() const { return log_mass_; }

  /// Exact log density; -infinity outside [lo, hi].
  double log_prob(double x) const {
    if (!(x >= lo_ && x <= hi_)) return std::isnan(x) ? x : -std::numeric_limits<double>::infinity();
    const double z = (x - mu_) / sigma_;
    return -0.5 * z * z - log_norm_;
  }
  double prob(double x) const { return std::exp(log_prob(x)); }

  /// P(X <= x).
  double cdf(double x) const {
    if (x <= lo_) return 0.0;
    if (x >= hi_) return 1.0;
    return std::min(1.0, std::exp(normal::log_mass(a_, (x - mu_) / sigma_) - log_mass_));
  }

  /// E[X] = mu + sigma * (phi(a) - phi(b)) / (Phi(b) - Phi(a)).
  double mean() const {
    if (normal::is_narrow(a_, b_)) {
      // Narrow interval: E[t] = int t phi / int phi by Gauss-Legendre quadrature.
      static constexpr double kNodes[4] = {0.18343464249564980494, 0.52553240991632898582,
                                           0.79666647741362673959, 0.96028985649753623168};
      static constexpr double kWeights[4] = {0.36268378337836198297, 0.31370664587788728734,
                                             0.22238103445337447054, 0.10122853629037625915};
      const double mid = 0.5 * (a_ + b_), half = 0.5 * (b_ - a_);
      const double m = a_ > 0.0 ? a_ : (b_ < 0.0 ? b_ : 0.0);  // point nearest 0: no overflow
      const double ref = -0.5 * m * m;
      double num = 0.0, den = 0.0;
      for (int i = 0; i < 4; ++i) {
        for (double t : {mid + half * kNodes[i], mid - half * kNodes[i]}) {
          const double w = kWeights[i] * std::exp(-0.5 * t * t - ref);
          num += w * t;
          den += w;
        }
      }
      return mu_ + sigma_ * (num / den);
    }
    const double pa = std::isfinite(a_) ? std::exp(normal::log_pdf(a_) - log_mass_) : 0.0;
    const double pb = std::isfinite(b_) ? std::exp(normal::log_pdf(b_) - log_mass_) : 0.0;
    return std::clamp(mu_ + sigma_ * (pa - pb), lo_, hi_);
  }

  /// The constants of sample() that depend only on the distribution: log Phi at both ends of
  /// the standardised interval oriented so that its lower end is <= 0 (unused when narrow).
  struct SampleConstants {
    double log_cdf_lower = 0.0;    ///< log Phi(a'), a' = a (or -b if a > 0)
    double log_cdf_neg_upper = 0.0;  ///< log Phi(-b'), b' = b (or -a if a > 0)
  };
  SampleConstants sample_constants() const {
    SampleConstants c;
    if (normal::is_narrow(a_, b_)) return c;
    const bool flip = a_ > 0.0;
    c.log_cdf_lower = normal::log_cdf(flip ? -b_ : a_);
    c.log_cdf_neg_upper = normal::log_cdf(-(flip ? -a_ : b_));
    return c;
  }

  /// One draw. Consumes one uniform (inversion) or a few (rejection, narrow intervals only).
  double sample(Rng& rng) const {
    return sample_impl(rng, [](double a) { return normal::log_cdf(a); },
                       [](double b) { return normal::log_cdf(-b); });
  }
  /// The same draw with the constants precomputed (many draws from one distribution): bit-identical
  /// to sample(rng) for the same generator state, without the two log Phi evaluations.
  double sample(Rng& rng, const SampleConstants& c) const {
    return sample_impl(rng, [&c](double) { return c.log_cdf_lower; }, [&c](double) { return c.log_cdf_neg_upper; });
  }

 private:
  struct Unchecked {};
  TruncatedNormal(double mu, double sigma, double lo, double hi, Unchecked)
      : mu_(mu), sigma_(sigma), lo_(lo), hi_(hi) {
    init();
  }
  // sample()'s one code path; log_cdf_lower(a') and log_cdf_neg_upper(b') give log Phi(a'),
  // log Phi(-b') (computed or looked up).
  template <class LowerTail, class UpperTail>
  double sample_impl(Rng& rng, LowerTail log_cdf_lower, UpperTail log_cdf_neg_upper) const {
    double t;
    if (normal::is_narrow(a_, b_)) {
      // Uniform proposal on [a, b], accept with phi(t)/phi(m), m = the point of [a, b] nearest 0.
      const double m = a_ > 0.0 ? a_ : (b_ < 0.0 ? b_ : 0.0);
      do {
        t = a_ + (b_ - a_) * rng.uniform();
      } while (std::log(1.0 - rng.uniform()) > 0.5 * (m * m - t * t));
    } else {
      // Inversion, oriented so that the interval's lower end is <= 0 (all work in lower tails).
      const bool flip = a_ > 0.0;
      const double a = flip ? -b_ : a_, b = flip ? -a_ : b_;
      double u = rng.uniform();
      while (u == 0.0) u = rng.uniform();  // (0, 1): keeps infinite bounds out of reach
      // Phi(t) = Phi(a) + u Z; if that exceeds 1/2 use 1 - Phi(t) = Phi(-b) + (1 - u) Z instead.
      const double log_p = normal::log_add_exp(log_cdf_lower(a), std::log(u) + log_mass_);
      if (log_p <= -0.69314718055994530942) {
        t = normal::quantile_from_log_lower(log_p);
      } else {
        const double log_q = normal::log_add_exp(log_cdf_neg_upper(b), std::log1p(-u) + log_mass_);
        t = -normal::quantile_from_log_lower(log_q);
      }
      t = std::clamp(t, a, b);
      if (flip) t = -t;
    }
    return std::clamp(mu_ + sigma_ * t, lo_, hi_);
  }
  void init() {
    a_ = (lo_ - mu_) / sigma_;
    b_ = (hi_ - mu_) / sigma_;
    log_mass_ = normal::log_mass(a_, b_);
    log_norm_ = std::log(sigma_) + normal::kLogSqrt2Pi + log_mass_;
  }
  double mu_, sigma_, lo_, hi_;
  double a_ = 0, b_ = 0, log_mass_ = 0, log_norm_ = 0;
};

}  // namespace f1ope::agents
