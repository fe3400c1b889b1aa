// Tests of the IS estimator family against naive direct formulas (plain products of exp, written
// from the thesis equations with 1-based t, independently of the library's log-space code),
// hand-computed values, a synthetic episodic MDP with an exactly known target value, and
// extreme log-ratios.
#include "f1ope/ope/is/estimators.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <set>
#include <vector>

#include "f1ope/core/error.hpp"
#include "f1ope/core/rng.hpp"
#include "support/test_util.hpp"

namespace {

using f1ope::ope::TrajectoryBatch;
using namespace f1ope::ope::is;
constexpr double kInf = std::numeric_limits<double>::infinity();

// ---------------------------------------------------------------------------------------------
// Naive reference implementations. Trajectories as vectors; thesis indexing t = 1..L (L = length),
// discount gamma^{t-1}; p_{1:t} = prod of exp(log ratio).
struct Traj {
  std::vector<double> lr;  // length L
  std::vector<double> r;   // length L
  int len() const { return static_cast<int>(lr.size()); }
};

double p1t(const Traj& x, int t) {  // p_{1:t}, t clipped to the length (min(t, T))
  double p = 1.0;
  for (int k = 1; k <= std::min(t, x.len()); ++k) p *= std::exp(x.lr[k - 1]);
  return p;
}
double ret(const Traj& x, double g, int upto) {  // sum_{t=1}^{upto} gamma^{t-1} r_t
  double s = 0.0;
  for (int t = 1; t <= upto; ++t) s += std::pow(g, t - 1) * x.r[t - 1];
  return s;
}
int max_len(const std::vector<Traj>& d) {
  int m = 0;
  for (auto& x : d) m = std::max(m, x.len());
  return m;
}

double naive_is(const std::vector<Traj>& d, double g) {  // Eq. 2.11
  double s = 0;
  for (auto& x : d) s += ret(x, g, x.len()) * p1t(x, x.len());
  return s / d.size();
}
double naive_pdis(const std::vector<Traj>& d, double g) {  // Eq. 2.12
  double s = 0;
  for (auto& x : d)
    for (int t = 1; t <= x.len(); ++t) s += std::pow(g, t - 1) * x.r[t - 1] * p1t(x, t);
  return s / d.size();
}
double naive_wis(const std::vector<Traj>& d, double g) {  // Eq. 2.13-2.14
  double num = 0, w = 0;
  for (auto& x : d) {
    num += ret(x, g, x.len()) * p1t(x, x.len());
    w += p1t(x, x.len());
  }
  return num / w;
}
// Eq. 4.9-4.11; code = thesis-code variant (inner sum excludes step T, exponent 1/(t-1) on the sum
// in 1-based t, i.e. 1/t 0-based).
double naive_phwis(const std::vector<Traj>& d, double g, bool heuristic, bool code) {
  double v = 0;
  for (int t = 1; t <= max_len(d); ++t) {
    double num_p = 0, num_h = 0, inner_num = 0, den = 0;
    for (auto& x : d) {
      den += p1t(x, t);  // p_{1:min(t,T)}
      if (x.len() != t) continue;
      num_p += p1t(x, t);
      num_h += std::pow(p1t(x, t), 1.0 / t);
      inner_num += p1t(x, t) * ret(x, g, code ? t - 1 : t);
    }
    if (num_p == 0) continue;
    double wt = num_p / den;
    if (heuristic) wt = code ? (t > 1 ? std::pow(num_p, 1.0 / (t - 1)) : num_p) / den : num_h / den;
    v += wt * inner_num / num_p;
  }
  return v;
}
// Eq. 4.12 with a per-trajectory extension: p(x, t) for t > L.
template <typename Ext>
double naive_pdwis(const std::vector<Traj>& d, double g, Ext ext) {
  double v = 0;
  for (int t = 1; t <= max_len(d); ++t) {
    double w = 0, s = 0;
    for (auto& x : d) {
      const double p = t <= x.len() ? p1t(x, t) : ext(x, t);
      w += p;
      if (t <= x.len()) s += std::pow(g, t - 1) * x.r[t - 1] * p;
    }
    v += s / w;
  }
  return v;
}
double naive_pdwis_c(const std::vector<Traj>& d, double g) {
  return naive_pdwis(d, g, [](const Traj& x, int) { return p1t(x, x.len()); });
}
double naive_pdwis_mean(const std::vector<Traj>& d, double g, int t_start0) {
  return naive_pdwis(d, g, [&](const Traj& x, int t) {
    const int T0 = x.len() - 1;  // 0-based termination index
    if (T0 < t_start0) return 0.0;
    double m = 0;
    for (int k = t_start0; k <= T0; ++k) m += x.lr[k];
    m /= (T0 - t_start0 + 1);
    return p1t(x, x.len()) * std::exp(m * (t - x.len()));
  });
}
double naive_pdwis_zero(const std::vector<Traj>& d, double g) {  // Eq. 4.13-4.14
  double v = 0;
  for (int t = 1; t <= max_len(d); ++t) {
    double w = 0, s = 0;
    for (auto& x : d)
      if (x.len() >= t) {
        w += p1t(x, t);
        s += std::pow(g, t - 1) * x.r[t - 1] * p1t(x, t);
      }
    v += s / w;
  }
  return v;
}
double naive_tpdwis(const std::vector<Traj>& d, double g) {  // Eq. 4.15-4.16
  double v = 0;
  for (int t = 1; t <= max_len(d); ++t) {
    double st = 1.0;  // S_t = prod_{t'<t} (1 - h_t')
    for (int tp = 1; tp < t; ++tp) {
      double end = 0, all = 0;
      for (auto& x : d)
        if (x.len() >= tp) {
          all += p1t(x, tp);
          if (x.len() == tp) end += p1t(x, tp);
        }
      st *= 1.0 - end / all;
    }
    double w = 0, s = 0;
    for (auto& x : d)
      if (x.len() >= t) {
        w += p1t(x, t);
        s += std::pow(g, t - 1) * x.r[t - 1] * p1t(x, t);
      }
    v += st * s / w;
  }
  return v;
}
// The authors' step_wis_termination loop, transcribed (thesis_code_differences.md §9.2).
double naive_tpdwis_code(const std::vector<Traj>& d, double g) {
  std::set<std::size_t> remaining;
  for (std::size_t i = 0; i < d.size(); ++i) remaining.insert(i);
  double S = 1.0, v = 0.0;
  for (int t = 0; t < max_len(d); ++t) {
    double W = 0;
    for (auto i : remaining) W += p1t(d[i], t + 1);
    double h = 0;
    std::vector<std::size_t> ended;
    for (auto i : remaining) {
      const double q = S * p1t(d[i], t + 1) / W;
      v += q * std::pow(g, t) * d[i].r[t];
      if (d[i].len() - 1 == t) {
        h += q;
        ended.push_back(i);
      }
    }
    for (auto i : ended) remaining.erase(i);
    S = S * (1 - h);
    if (S < 0 || std::abs(S) <= 1e-8) break;
  }
  return v;
}

TrajectoryBatch to_batch(const std::vector<Traj>& d, double g, int horizon = 0) {
  const int h = std::max(horizon, max_len(d));
  TrajectoryBatch b;
  b.log_ratio = Eigen::MatrixXd::Constant(d.size(), h, 123.0);  // garbage padding: must be ignored
  b.rewards = Eigen::MatrixXd::Constant(d.size(), h, -77.0);
  b.termination_index.resize(d.size());
  b.gamma = g;
  for (std::size_t i = 0; i < d.size(); ++i) {
    for (int t = 0; t < d[i].len(); ++t) {
      b.log_ratio(i, t) = d[i].lr[t];
      b.rewards(i, t) = d[i].r[t];
    }
    b.termination_index(i) = d[i].len() - 1;
  }
  return b;
}

// Three trajectories of lengths 2, 3 and 4 (T = 1, 2, 3), plus a second one of length 3.
std::vector<Traj> tiny() {
  return {{{0.1, -0.4}, {1.0, 2.0}},
          {{-0.2, 0.3, -0.5}, {0.5, 1.5, 1.0}},
          {{0.05, -0.1, -0.3, 0.2}, {1.0, 1.0, 2.0, 0.5}},
          {{-0.6, 0.1, 0.4}, {2.0, 0.0, 1.0}}};
}

void expect_near_rel(double got, double want, double rel = 1e-12) {
  EXPECT_NEAR(got, want, rel * std::max(1.0, std::abs(want))) << "got " << got << " want " << want;
}

// ---------------------------------------------------------------------------------------------
TEST(IsEstimators, HandComputedTwoTrajectories) {
  // tau1: length 1, ratio 1, r = 2; tau2: length 2, ratios 3 and 1, r = (1, 4); gamma = 0.5.
  // R1 = 2, R2 = 1 + 0.5*4 = 3; p1 = 1, p2 = 3.
  std::vector<Traj> d = {{{0.0}, {2.0}}, {{std::log(3.0), 0.0}, {1.0, 4.0}}};
  const TrajectoryBatch b = to_batch(d, 0.5);
  EXPECT_NEAR(ordinary_is(b).value, (2 * 1 + 3 * 3) / 2.0, 1e-14);          // 5.5
  EXPECT_NEAR(pdis(b).value, (2 * 1 + (1 * 3 + 0.5 * 4 * 3)) / 2.0, 1e-14);  // 5.5
  EXPECT_NEAR(wis(b).value, (2 * 1 + 3 * 3) / 4.0, 1e-14);                  // 2.75
  // PDWIS (C): t=1: (2*1 + 1*3)/4; t=2: weights (1, 3), rewards (0, 0.5*4) -> 6/4.
  EXPECT_NEAR(pdwis_constant(b).value, 5.0 / 4 + 6.0 / 4, 1e-14);
  // PDWIS (Zero): t=1 as above; t=2 only tau2 -> 2.
  EXPECT_NEAR(pdwis_zero(b).value, 5.0 / 4 + 2.0, 1e-14);
  // TPDWIS: S_2 = 1 - 1/4 = 3/4 -> 5/4 + 3/4*2.
  EXPECT_NEAR(tpdwis(b).value, 5.0 / 4 + 1.5, 1e-14);
  // Code variant: S_2 = 1*(1 - 1*1/4) = 3/4 as well at the first step.
  EXPECT_NEAR(tpdwis(b, Variant::kThesisCode).value, 5.0 / 4 + 1.5, 1e-14);
  // PHWIS: t=1: W = 1/(1+3), inner = 2; t=2: W = 3/(1+3), inner = 3 -> 0.5 + 2.25.
  EXPECT_NEAR(phwis(b).value, 0.25 * 2 + 0.75 * 3, 1e-14);
  // Thesis code: inner excludes step T: t=1 -> 0, t=2 -> 1.
  EXPECT_NEAR(phwis(b, Variant::kThesisCode).value, 0.75 * 1, 1e-14);
  // HPHWIS: t=2 numerator 3^{1/2}: 0.25*2 + sqrt(3)/4*3.
  EXPECT_NEAR(hphwis(b).value, 0.5 + std::sqrt(3.0) / 4 * 3, 1e-14);
  // Code: t(0-based)=1 -> 3^{1/1}: same as PHWIS code variant.
  EXPECT_NEAR(hphwis(b, Variant::kThesisCode).value, 0.75 * 1, 1e-14);
  // ESS of (1, 3): 16/10.
  EXPECT_NEAR(wis(b).ess, 1.6, 1e-14);
}

TEST(IsEstimators, TpdwisCodeVariantDiffersFromEq416) {
  // Three length-1.. trajectories where S h matters: lengths 1, 2, 3, equal ratios.
  std::vector<Traj> d = {{{0.0}, {1.0}}, {{0.0, 0.0}, {1.0, 1.0}}, {{0.0, 0.0, 0.0}, {1.0, 1.0, 1.0}}};
  const TrajectoryBatch b = to_batch(d, 1.0);
  // Eq. 4.16: S = 1, 2/3, 1/3 -> V = 1 + 2/3 + 1/3 = 2 (= mean return).
  EXPECT_NEAR(tpdwis(b).value, 2.0, 1e-14);
  // Code: S1 = 1*(1 - 1/3) = 2/3; h2 = 1/2 -> S2 = 2/3*(1 - 2/3*1/2) = 4/9 -> V = 1 + 2/3 + 4/9.
  EXPECT_NEAR(tpdwis(b, Variant::kThesisCode).value, 1.0 + 2.0 / 3 + 4.0 / 9, 1e-14);
}

TEST(IsEstimators, MatchNaiveFormulasOnTinyTrajectories) {
  const auto d = tiny();
  for (double g : {1.0, 0.9}) {
    const TrajectoryBatch b = to_batch(d, g, 6);
    expect_near_rel(ordinary_is(b).value, naive_is(d, g));
    expect_near_rel(pdis(b).value, naive_pdis(d, g));
    expect_near_rel(wis(b).value, naive_wis(d, g));
    expect_near_rel(phwis(b).value, naive_phwis(d, g, false, false));
    expect_near_rel(phwis(b, Variant::kThesisCode).value, naive_phwis(d, g, false, true));
    expect_near_rel(hphwis(b).value, naive_phwis(d, g, true, false));
    expect_near_rel(hphwis(b, Variant::kThesisCode).value, naive_phwis(d, g, true, true));
    expect_near_rel(pdwis_constant(b).value, naive_pdwis_c(d, g));
    expect_near_rel(pdwis_zero(b).value, naive_pdwis_zero(d, g));
    expect_near_rel(tpdwis(b).value, naive_tpdwis(d, g));
    expect_near_rel(tpdwis(b, Variant::kThesisCode).value, naive_tpdwis_code(d, g));
    // PDWIS (Mean) with t_start small enough for the fill to matter (thesis 15 needs longer data).
    expect_near_rel(pdwis_mean(b, 1).value, naive_pdwis_mean(d, g, 1));
    expect_near_rel(pdwis_mean(b, 2).value, naive_pdwis_mean(d, g, 2));
    for (Method m : all_methods()) EXPECT_EQ(estimate(m, b).status, Status::kOk) << to_string(m);
  }
}

TEST(IsEstimators, PdwisMeanThesisTStart) {
  // Lengths 30, 10, 20: the length-10 trajectory (T = 9 < 15) vanishes after its end; the
  // length-20 one is extended with the mean of its log-ratios at steps 15..19.
  f1ope::Rng rng(7);
  std::vector<Traj> d;
  for (int L : {30, 10, 20}) {
    Traj x;
    for (int t = 0; t < L; ++t) {
      x.lr.push_back(rng.normal(-0.05, 0.2));
      x.r.push_back(rng.uniform());
    }
    d.push_back(x);
  }
  const TrajectoryBatch b = to_batch(d, 0.99);
  expect_near_rel(pdwis_mean(b).value, naive_pdwis_mean(d, 0.99, 15), 1e-11);
  expect_near_rel(estimate(Method::kPdwisMean, b).value, naive_pdwis_mean(d, 0.99, 15), 1e-11);
}

TEST(IsEstimators, RandomBatchesMatchNaive) {
  f1ope::Rng rng(42);
  for (int rep = 0; rep < 20; ++rep) {
    std::vector<Traj> d;
    const int n = 2 + static_cast<int>(rng.uniform_index(8));
    for (int i = 0; i < n; ++i) {
      Traj x;
      const int L = 1 + static_cast<int>(rng.uniform_index(12));
      for (int t = 0; t < L; ++t) {
        x.lr.push_back(rng.normal(-0.1, 0.5));
        x.r.push_back(rng.normal(0.5, 1.0));  // signed rewards
      }
      d.push_back(x);
    }
    const double g = 0.95;
    const TrajectoryBatch b = to_batch(d, g);
    expect_near_rel(ordinary_is(b).value, naive_is(d, g), 1e-11);
    expect_near_rel(pdis(b).value, naive_pdis(d, g), 1e-11);
    expect_near_rel(wis(b).value, naive_wis(d, g), 1e-11);
    expect_near_rel(phwis(b).value, naive_phwis(d, g, false, false), 1e-11);
    expect_near_rel(hphwis(b).value, naive_phwis(d, g, true, false), 1e-11);
    expect_near_rel(hphwis(b, Variant::kThesisCode).value, naive_phwis(d, g, true, true), 1e-11);
    expect_near_rel(pdwis_constant(b).value, naive_pdwis_c(d, g), 1e-11);
    expect_near_rel(pdwis_zero(b).value, naive_pdwis_zero(d, g), 1e-11);
    expect_near_rel(tpdwis(b).value, naive_tpdwis(d, g), 1e-11);
    expect_near_rel(tpdwis(b, Variant::kThesisCode).value, naive_tpdwis_code(d, g), 1e-11);
    expect_near_rel(pdwis_mean(b, 3).value, naive_pdwis_mean(d, g, 3), 1e-11);
  }
}

// ---------------------------------------------------------------------------------------------
// Extreme ratios: naive double products under/overflow, the log-space code does not.
TEST(IsEstimators, ExtremeRatiosStayFiniteAndExact) {
  const auto d = tiny();
  const double g = 0.9;
  // Shift every step's log-ratio by the same delta: per-step normalised estimators over the alive
  // set (PDWIS (Zero), TPDWIS) are invariant; the naive product becomes 0/0 (NaN).
  for (double delta : {-300.0, +250.0}) {
    auto big = d;
    for (auto& x : big)
      for (auto& v : x.lr) v += delta;
    const TrajectoryBatch b = to_batch(big, g);
    if (delta < 0) {
      EXPECT_TRUE(std::isnan(naive_tpdwis(big, g)));  // the naive one breaks
    }
    const auto z = pdwis_zero(b);
    const auto tp = tpdwis(b);
    EXPECT_EQ(z.status, Status::kOk);
    EXPECT_EQ(tp.status, Status::kOk);
    expect_near_rel(z.value, naive_pdwis_zero(d, g), 1e-11);
    expect_near_rel(tp.value, naive_tpdwis(d, g), 1e-11);
    expect_near_rel(tpdwis(b, Variant::kThesisCode).value, naive_tpdwis_code(d, g), 1e-11);
  }
  // Equal lengths: WIS and PDWIS (C) are invariant under a common per-step shift.
  std::vector<Traj> eq = {{{0.1, 0.2, -0.1}, {1, 2, 3}}, {{-0.3, 0.0, 0.4}, {0.5, 0.5, 1}}};
  auto eq_big = eq;
  for (auto& x : eq_big)
    for (auto& v : x.lr) v -= 400.0;  // cumulative exp(-1200)
  EXPECT_TRUE(std::isnan(naive_wis(eq_big, g)));
  expect_near_rel(wis(to_batch(eq_big, g)).value, naive_wis(eq, g), 1e-11);
  expect_near_rel(pdwis_constant(to_batch(eq_big, g)).value, naive_pdwis_c(eq, g), 1e-11);
  expect_near_rel(phwis(to_batch(eq_big, g)).value, naive_phwis(eq, g, false, false), 1e-11);
  // IS and PDIS: exact in log space; exp(-1200) scaled value underflows, exp(+800) overflows.
  const auto lo = ordinary_is(to_batch(eq_big, g));
  EXPECT_EQ(lo.value, 0.0);
  EXPECT_NEAR(lo.log_abs_value, std::log(naive_is(eq, g)) - 1200.0, 1e-9);
  auto eq_hi = eq;
  for (auto& x : eq_hi)
    for (auto& v : x.lr) v += 800.0 / 3.0;
  const auto hi = ordinary_is(to_batch(eq_hi, g));
  EXPECT_EQ(hi.status, Status::kOverflow);
  EXPECT_TRUE(std::isinf(hi.value) && hi.value > 0);
  EXPECT_NEAR(hi.log_abs_value, std::log(naive_is(eq, g)) + 800.0, 1e-9);
  const auto pd = pdis(to_batch(eq_hi, g));
  EXPECT_EQ(pd.status, Status::kOverflow);
  EXPECT_FALSE(std::isnan(pd.log_abs_value));
  // Moderate shift where both work: equal.
  auto eq_mid = eq;
  for (auto& x : eq_mid)
    for (auto& v : x.lr) v += 100.0;
  expect_near_rel(pdis(to_batch(eq_mid, g)).value, naive_pdis(eq_mid, g), 1e-11);
  expect_near_rel(ordinary_is(to_batch(eq_mid, g)).value, naive_is(eq_mid, g), 1e-11);
  // HPHWIS beyond double range (the thesis's float32 infinity) is reported, not NaN.
  std::vector<Traj> hp = {{std::vector<double>(200, -10.0), std::vector<double>(200, 1.0)},
                          {std::vector<double>(100, -10.0), std::vector<double>(100, 1.0)}};
  const auto h = hphwis(to_batch(hp, 0.99));
  EXPECT_FALSE(std::isnan(h.value));
  EXPECT_FALSE(std::isnan(h.log_abs_value));
  EXPECT_EQ(h.status, Status::kOverflow);
}

TEST(IsEstimators, DegenerateWeightsAreReported) {
  TrajectoryBatch empty;
  empty.log_ratio.resize(0, 3);
  empty.rewards.resize(0, 3);
  empty.termination_index.resize(0);
  for (Method m : all_methods()) {
    const auto r = estimate(m, empty);
    EXPECT_EQ(r.status, Status::kEmpty) << to_string(m);
    EXPECT_EQ(r.value, 0.0);
  }
  // Zero target probability everywhere.
  std::vector<Traj> d = {{{-kInf, 0.0}, {1, 1}}, {{-kInf}, {2}}};
  const TrajectoryBatch b = to_batch(d, 0.9);
  for (Method m : all_methods()) {
    const auto r = estimate(m, b);
    EXPECT_FALSE(std::isnan(r.value)) << to_string(m);
    EXPECT_EQ(r.value, 0.0) << to_string(m);
    if (m != Method::kPhwis && m != Method::kHphwis) {
      EXPECT_EQ(r.status, Status::kZeroWeight) << to_string(m);
    }
    EXPECT_FALSE(static_cast<bool>(r));
  }
  // Only one trajectory has zero weight: WIS ignores it exactly.
  std::vector<Traj> d2 = {{{-kInf, 0.0}, {1, 1}}, {{0.0}, {2}}};
  const auto w = wis(to_batch(d2, 0.9));
  EXPECT_EQ(w.status, Status::kOk);
  EXPECT_DOUBLE_EQ(w.value, 2.0);
  for (Method m : all_methods()) {
    Options o;
    o.mean_t_start = 0;  // the -inf log-ratio enters the PDWIS (Mean) fill
    const auto r = estimate(m, to_batch(d2, 0.9, 3), o);
    EXPECT_FALSE(std::isnan(r.value)) << to_string(m);
    EXPECT_FALSE(std::isnan(r.log_abs_value)) << to_string(m);
  }
  // PDWIS (Zero): at step 2 the only alive trajectory has zero weight -> partial.
  const auto z = pdwis_zero(to_batch(d2, 0.9));
  EXPECT_EQ(z.status, Status::kPartialZeroWeight);
  EXPECT_EQ(z.degenerate_steps, 1);
  EXPECT_DOUBLE_EQ(z.value, 2.0);
}

TEST(IsEstimators, InvalidBatchesThrow) {
  TrajectoryBatch b = to_batch(tiny(), 0.9);
  TrajectoryBatch bad = b;
  bad.rewards.resize(3, 4);
  EXPECT_THROW_MSG((void)wis(bad), f1ope::ShapeError, "[f1ope.ope.E001] TrajectoryBatch: log_ratio is 4x4");
  bad = b;
  bad.gamma = 1.5;
  EXPECT_THROW_MSG((void)wis(bad), f1ope::ConfigError, "[f1ope.ope.E002] TrajectoryBatch.gamma = 1.5");
  bad = b;
  bad.termination_index(2) = 4;
  EXPECT_THROW_MSG((void)tpdwis(bad), f1ope::ConfigError, "[f1ope.ope.E002] TrajectoryBatch.termination_index(2) = 4");
  bad = b;
  bad.log_ratio(1, 2) = std::nan("");
  EXPECT_THROW_MSG((void)pdis(bad), f1ope::ConfigError, "[f1ope.ope.E003] TrajectoryBatch.log_ratio(1, 2)");
  bad = b;
  bad.log_ratio(1, 2) = kInf;
  EXPECT_THROW_MSG((void)pdis(bad), f1ope::ConfigError, "[f1ope.ope.E003] TrajectoryBatch.log_ratio(1, 2) = inf");
  bad = b;
  bad.rewards(0, 1) = kInf;
  EXPECT_THROW_MSG((void)ordinary_is(bad), f1ope::ConfigError, "[f1ope.ope.E003] TrajectoryBatch.rewards(0, 1)");
  bad = b;
  bad.rewards(0, 3) = std::nan("");  // padding: ignored
  EXPECT_NO_THROW((void)ordinary_is(bad));
  EXPECT_THROW_MSG((void)pdwis_mean(b, -1), f1ope::ConfigError, "[f1ope.ope.E012]");
  EXPECT_THROW_MSG(parse_method("tpdwiss"), f1ope::ConfigError, "[f1ope.ope.E010] --method 'tpdwiss'");
  EXPECT_THROW_MSG(parse_variant("code"), f1ope::ConfigError, "[f1ope.ope.E011] --variant 'code'");
  for (Method m : all_methods()) EXPECT_EQ(parse_method(to_string(m)), m);
}

// ---------------------------------------------------------------------------------------------
// Synthetic episodic MDP with early termination. Each step the agent picks a in {0, 1} (target
// pi(1) = p_t, behaviour pi_b(1) = p_b); reward r = 1 + a; after a = 0 the episode terminates at
// that step with probability q (crash; the step's reward is kept, termination inclusive);
// truncation at H steps. True value: sum_{t<H} gamma^t (1 + p_t) s^t, s = 1 - (1 - p_t) q.
struct Mdp {
  double p_target, p_behaviour, q, gamma;
  int horizon;
  double true_value() const {
    const double s = 1.0 - (1.0 - p_target) * q;
    double v = 0;
    for (int t = 0; t < horizon; ++t) v += std::pow(gamma * s, t) * (1.0 + p_target);
    return v;
  }
  TrajectoryBatch sample(int n, std::uint64_t seed) const {
    TrajectoryBatch b;
    b.log_ratio = Eigen::MatrixXd::Zero(n, horizon);
    b.rewards = Eigen::MatrixXd::Zero(n, horizon);
    b.termination_index = Eigen::VectorXi::Constant(n, horizon - 1);
    b.gamma = gamma;
    for (int i = 0; i < n; ++i) {
      f1ope::Rng rng(f1ope::derive_seed(seed, i));
      for (int t = 0; t < horizon; ++t) {
        const int a = rng.uniform() < p_behaviour ? 1 : 0;
        b.log_ratio(i, t) = a ? std::log(p_target / p_behaviour) : std::log((1 - p_target) / (1 - p_behaviour));
        b.rewards(i, t) = 1.0 + a;
        if (a == 0 && rng.uniform() < q) {
          b.termination_index(i) = t;
          break;
        }
      }
    }
    return b;
  }
};

double mean_abs_error(const Mdp& mdp, Method m, int n, int reps, std::uint64_t seed) {
  double e = 0;
  for (int k = 0; k < reps; ++k) e += std::abs(estimate(m, mdp.sample(n, f1ope::derive_seed(seed, k))).value - mdp.true_value());
  return e / reps;
}

TEST(IsEstimators, ConvergeToTrueValueOnSyntheticMdp) {
  const Mdp mdp{0.7, 0.5, 0.5, 0.95, 8};
  const double v = mdp.true_value();
  for (Method m : {Method::kIs, Method::kPdis, Method::kWis, Method::kTpdwis}) {
    const double e_small = mean_abs_error(mdp, m, 100, 20, 11);
    const double e_large = std::abs(estimate(m, mdp.sample(100000, 99)).value - v);
    EXPECT_LT(e_large, 0.15 * e_small) << to_string(m) << " e(1e2)=" << e_small << " e(1e5)=" << e_large;
    EXPECT_LT(e_large, 0.03 * v) << to_string(m);
  }
  // Eq. 4.16 is consistent; the code's S_t (1 - S_t h_t) is not: its bias does not vanish.
  const TrajectoryBatch big = mdp.sample(100000, 5);
  EXPECT_LT(std::abs(tpdwis(big).value - v), 0.01 * v);
  EXPECT_GT(std::abs(tpdwis(big, Variant::kThesisCode).value - v), 0.02 * v);
  // The TPDWIS survival diagnostic estimates P(T >= t) = s^t under the target.
  const auto diag = step_diagnostics(big);
  const double s = 1.0 - (1.0 - mdp.p_target) * mdp.q;
  for (int t = 0; t < mdp.horizon; ++t) EXPECT_NEAR(diag.survival(t), std::pow(s, t), 0.01) << t;
}

TEST(IsEstimators, PdwisZeroBiasWhenTargetTerminatesEarly) {
  // Target almost always takes a = 0 and a = 0 always terminates (q = 1): the true value is close
  // to the first-step reward; PDWIS (Zero) keeps adding the rewards of the behaviour trajectories
  // that survive (§4.3.4), TPDWIS weights them by S_t.
  const Mdp mdp{0.05, 0.5, 1.0, 0.99, 10};
  const double v = mdp.true_value();
  const TrajectoryBatch big = mdp.sample(100000, 3);
  const double zero = pdwis_zero(big).value;
  const double tp = tpdwis(big).value;
  EXPECT_GT(zero - v, 5.0) << "PDWIS(Zero) " << zero << " true " << v;  // bias of several rewards
  EXPECT_LT(std::abs(tp - v), 0.01 * v) << "TPDWIS " << tp << " true " << v;
  // The bias does not shrink with N.
  const double zero_small = mean_abs_error(mdp, Method::kPdwisZero, 1000, 5, 8);
  EXPECT_GT(std::abs(zero - v), 0.5 * zero_small);
}

TEST(IsEstimators, DiagnosticsOnTinyBatch) {
  std::vector<Traj> d = {{{0.0}, {2.0}}, {{std::log(3.0), 0.0}, {1.0, 4.0}}};
  const auto dg = step_diagnostics(to_batch(d, 0.5, 4));
  ASSERT_EQ(dg.n_alive.size(), 2);
  EXPECT_EQ(dg.n_alive(0), 2);
  EXPECT_EQ(dg.n_alive(1), 1);
  EXPECT_NEAR(dg.ess_alive(0), 16.0 / 10.0, 1e-14);
  EXPECT_NEAR(dg.ess_alive(1), 1.0, 1e-14);
  EXPECT_NEAR(dg.ess_constant(1), 1.6, 1e-14);
  EXPECT_NEAR(dg.alive_mass(0), 1.0, 1e-14);
  EXPECT_NEAR(dg.alive_mass(1), 0.75, 1e-14);
  EXPECT_NEAR(dg.hazard(0), 0.25, 1e-14);
  EXPECT_NEAR(dg.survival(0), 1.0, 1e-14);
  EXPECT_NEAR(dg.survival(1), 0.75, 1e-14);
  const Eigen::MatrixXd c = cumulative_log_ratio(to_batch(d, 0.5, 4));
  EXPECT_EQ(c.cols(), 4);
  EXPECT_DOUBLE_EQ(c(0, 3), 0.0);
  EXPECT_DOUBLE_EQ(c(1, 0), std::log(3.0));
  EXPECT_DOUBLE_EQ(c(1, 3), std::log(3.0));
}

}  // namespace
