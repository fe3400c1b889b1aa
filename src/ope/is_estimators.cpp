// Importance-sampling estimators in log space (see include/f1ope/ope/is/estimators.hpp).
// GCC 12 + Eigen AVX-512 reductions emit a false -Wmaybe-uninitialized (avx512fintrin.h).
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#include "f1ope/ope/is/estimators.hpp"


#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>

#include "f1ope/core/error.hpp"

namespace f1ope::ope::is {

namespace {

using Eigen::ArrayXd;
using Eigen::Index;
using Eigen::MatrixXd;

constexpr double kInf = std::numeric_limits<double>::infinity();
// Below this exponent exp() is treated as exactly 0 (Eigen's vectorised exp clamps at -709.78).
constexpr double kExpLo = -708.0;
const double kLogMax = std::log(std::numeric_limits<double>::max());

/// Maximum of a dense expression; -inf for an empty input (vectorised maxCoeff).
template <typename Derived>
double max_of(const Eigen::DenseBase<Derived>& expr) {
  if (expr.size() == 0) return -std::numeric_limits<double>::infinity();
  return expr.maxCoeff();
}

/// exp(x - m) elementwise with exact zeros for x = -inf (m finite).
inline ArrayXd shifted_exp(const ArrayXd& x, double m) {
  const ArrayXd d = x - m;
  return (d > kExpLo).select(d.exp(), 0.0);
}

/// log sum exp(x), -inf for an empty or all -inf x.
inline double log_sum_exp(const ArrayXd& x) {
  if (x.size() == 0) return -kInf;
  const double m = max_of(x);
  if (m == -kInf) return -kInf;
  return m + std::log(shifted_exp(x, m).sum());
}

/// Kish ESS (sum w)^2 / sum w^2 of weights exp(x); 0 if all zero.
inline double kish_ess(const ArrayXd& x) {
  if (x.size() == 0) return 0.0;
  const double m = max_of(x);
  if (m == -kInf) return 0.0;
  const ArrayXd w = shifted_exp(x, m);
  const double s = w.sum();
  return s * s / w.square().sum();
}

/// Sum of terms sign_k * exp(log_k) without overflow; returns log|sum| and sign.
struct SignedLogSum {
  std::vector<double> logs;
  std::vector<double> signs;
  void add(double log_abs, double sign) {
    if (log_abs == -kInf || sign == 0.0) return;
    logs.push_back(log_abs);
    signs.push_back(sign);
  }
  /// (log|S|, sign(S)); (-inf, 0) when empty or exactly cancelling.
  std::pair<double, double> result() const {
    if (logs.empty()) return {-kInf, 0.0};
    const double m = *std::max_element(logs.begin(), logs.end());
    double s = 0.0;
    for (std::size_t k = 0; k < logs.size(); ++k) s += signs[k] * std::exp(logs[k] - m);
    if (s == 0.0) return {-kInf, 0.0};
    return {m + std::log(std::abs(s)), s > 0 ? 1.0 : -1.0};
  }
};

/// Common per-call precomputation: c with constant extension, g, returns, c(i,T).
struct Prepared {
  MatrixXd c;       // n x H cumulative log-ratio, c(i,t) = c(i,T) for t > T
  MatrixXd g;       // n x H gamma^t r, 0 after T
  ArrayXd ret;      // n, R(i) inclusive of step T
  ArrayXd ret_excl; // n, sum_{k<T} gamma^k r_k (thesis-code PHWIS)
  ArrayXd c_end;    // n, c(i, T(i))
  int t_max = -1;
};

/// Fills the calling thread's workspace (kept between calls: the n x H matrices are ~1 MB each,
/// and a fresh allocation per call costs more in page faults than the estimator itself). The
/// reference stays valid until the next prepare() on the same thread.
Prepared& prepare(const TrajectoryBatch& b) {
  thread_local Prepared workspace;
  const Index n = b.size();
  // Cheap shape/parameter checks here; the value checks are fused into the sweep below and the
  // full validate() (with its precise message) only runs when something is wrong.
  if (b.log_ratio.rows() != n || b.rewards.rows() != n || b.rewards.cols() != b.log_ratio.cols() ||
      !(b.gamma > 0.0 && b.gamma <= 1.0) || (n > 0 && (b.termination_index.minCoeff() < 0 ||
                                                         b.termination_index.maxCoeff() >= b.horizon())))
    b.validate();
  Prepared& p = workspace;
  p.t_max = b.max_termination();
  const Index hu = p.t_max + 1;  // columns that matter
  p.c.resize(n, std::max<Index>(hu, 0));
  p.g.resize(n, std::max<Index>(hu, 0));
  const int* T = b.termination_index.data();
  p.ret = ArrayXd::Zero(n);
  p.ret_excl.resize(n);
  p.c_end.resize(n);
  double disc = 1.0;
  // One column-sequential sweep (column-major storage): c, g, R and c(i,T) together.
  for (Index t = 0; t < hu; ++t) {
    const double* lr = b.log_ratio.col(t).data();
    const double* rw = b.rewards.col(t).data();
    const double* cprev = t > 0 ? p.c.col(t - 1).data() : nullptr;
    double* c = p.c.col(t).data();
    double* g = p.g.col(t).data();
    const int ti = static_cast<int>(t);
    for (Index i = 0; i < n; ++i) {
      const bool alive = T[i] >= ti;
      const double inc = alive ? lr[i] : 0.0;  // Eq. 2.10 in log space; log_ratio := 0 after T
      c[i] = (cprev ? cprev[i] : 0.0) + inc;
      g[i] = alive ? disc * rw[i] : 0.0;
      p.ret(i) += g[i];
      if (T[i] == ti) {
        p.c_end(i) = c[i];
        p.ret_excl(i) = p.ret(i) - g[i];
      }
    }
    disc *= b.gamma;
  }
  // NaN or +inf at a valid step propagates into c; a non-finite reward into g.
  if (p.c.array().isNaN().any() || (p.c.array() == kInf).any() || !p.g.allFinite()) b.validate();
  return p;
}

EstimateResult base_result(const TrajectoryBatch& b, const Prepared& p) {
  EstimateResult r;
  r.n = b.size();
  r.ess = kish_ess(p.c_end);
  if (r.n == 0) r.status = Status::kEmpty;
  return r;
}

/// value = sign * exp(log_abs), with overflow reported.
void set_from_log(EstimateResult& r, double log_abs, double sign) {
  r.log_abs_value = log_abs;
  if (sign == 0.0 || log_abs == -kInf) {
    r.value = 0.0;
    return;
  }
  if (log_abs > kLogMax) {
    r.value = sign * kInf;
    r.status = Status::kOverflow;
    return;
  }
  r.value = sign * std::exp(log_abs);
}

/// Normalised value: r.value = v, log_abs_value consistent.
void set_value(EstimateResult& r, double v) {
  r.value = v;
  r.log_abs_value = v == 0.0 ? -kInf : std::log(std::abs(v));
}

/// Per-decision weighted sum sum_t sum_i g(i,t) w(i,t) / sum_i w(i,t) with w = exp(c(i,t)) over
/// all trajectories, or over the alive ones {T >= t} when alive_only. Counts zero normalisers.
double per_decision_weighted(const MatrixXd& c, const MatrixXd& g, const Eigen::VectorXi& term, bool alive_only,
                             int& degenerate, int& nonzero_steps) {
  double v = 0.0;
  ArrayXd x(c.rows()), w(c.rows());
  for (Index t = 0; t < c.cols(); ++t) {
    if (alive_only)
      x = (term.array() >= static_cast<int>(t)).select(c.col(t).array(), -kInf);
    else
      x = c.col(t).array();
    const double m = max_of(x);
    if (m == -kInf) {
      ++degenerate;
      continue;
    }
    ++nonzero_steps;
    w = ((x - m) > kExpLo).select((x - m).exp(), 0.0);
    v += (w * g.col(t).array()).sum() / w.sum();
  }
  return v;
}

void finish_degenerate(EstimateResult& r, int degenerate, int nonzero_steps) {
  r.degenerate_steps = degenerate;
  if (r.status != Status::kOk) return;
  if (nonzero_steps == 0)
    r.status = Status::kZeroWeight;
  else if (degenerate > 0)
    r.status = Status::kPartialZeroWeight;
}

EstimateResult phwis_impl(const TrajectoryBatch& b, Variant v, bool heuristic) {
  const Prepared& p = prepare(b);
  EstimateResult r = base_result(b, p);
  if (r.n == 0) return r;
  const Eigen::VectorXi& T = b.termination_index;
  // Trajectories grouped by termination index.
  std::vector<Index> order(static_cast<std::size_t>(r.n));
  std::iota(order.begin(), order.end(), Index{0});
  std::stable_sort(order.begin(), order.end(), [&](Index a, Index c) { return T(a) < T(c); });
  const ArrayXd& inner_ret = (v == Variant::kThesisCode) ? p.ret_excl : p.ret;
  SignedLogSum acc;
  int degenerate = 0, nonzero = 0;
  for (std::size_t k = 0; k < order.size();) {
    const int t = T(order[k]);
    std::size_t e = k;
    while (e < order.size() && T(order[e]) == t) ++e;
    const Index m = static_cast<Index>(e - k);
    ArrayXd ce(m), re(m);
    for (Index j = 0; j < m; ++j) {
      ce(j) = p.c_end(order[k + static_cast<std::size_t>(j)]);
      re(j) = inner_ret(order[k + static_cast<std::size_t>(j)]);
    }
    k = e;
    // Eq. 4.10 denominator: sum over all tau of p_{1:min(t,T)} = constant-extended column t.
    const double log_den = log_sum_exp(p.c.col(t).array());
    if (log_den == -kInf) {
      ++degenerate;
      continue;
    }
    ++nonzero;
    const double me = max_of(ce);
    if (me == -kInf) continue;  // W_t = 0: this horizon contributes nothing
    const ArrayXd we = shifted_exp(ce, me);
    const double inner = (we * re).sum() / we.sum();  // WIS within {T = t} (Eq. 4.9)
    double log_num;
    if (!heuristic) {
      log_num = me + std::log(we.sum());  // Eq. 4.10 numerator
    } else if (v == Variant::kEquations) {
      // Eq. 4.11: sum over {T = t} of p_{1:t}^{1/T(tau)}, T(tau) = length = t + 1.
      log_num = log_sum_exp(ce / static_cast<double>(t + 1));
    } else {
      // Thesis code: (sum over {T = t} of p_{1:t})^{1/t} for t > 0.
      const double ls = me + std::log(we.sum());
      log_num = t > 0 ? ls / static_cast<double>(t) : ls;
    }
    if (inner != 0.0) acc.add(log_num - log_den + std::log(std::abs(inner)), inner > 0 ? 1.0 : -1.0);
  }
  const auto [la, sg] = acc.result();
  set_from_log(r, la, sg);
  finish_degenerate(r, degenerate, nonzero);
  return r;
}

}  // namespace

std::string to_string(Method m) {
  switch (m) {
    case Method::kIs: return "is";
    case Method::kPdis: return "pdis";
    case Method::kWis: return "wis";
    case Method::kPhwis: return "phwis";
    case Method::kHphwis: return "hphwis";
    case Method::kPdwisC: return "pdwis-c";
    case Method::kPdwisMean: return "pdwis-mean";
    case Method::kPdwisZero: return "pdwis-zero";
    case Method::kTpdwis: return "tpdwis";
  }
  return "?";
}

const std::vector<Method>& all_methods() {
  static const std::vector<Method> m = {Method::kIs,     Method::kPdis,      Method::kWis,
                                        Method::kPhwis,  Method::kHphwis,    Method::kPdwisC,
                                        Method::kPdwisMean, Method::kPdwisZero, Method::kTpdwis};
  return m;
}

Method parse_method(const std::string& name) {
  std::string valid;
  for (Method m : all_methods()) {
    if (to_string(m) == name) return m;
    valid += (valid.empty() ? "" : "|") + to_string(m);
  }
  F1OPE_THROW(ConfigError, "ope.E010", "--method '", name, "': unknown IS method (valid: ", valid, ")");
}

std::string to_string(Variant v) { return v == Variant::kEquations ? "equations" : "thesis-code"; }

Variant parse_variant(const std::string& name) {
  if (name == "equations") return Variant::kEquations;
  if (name == "thesis-code") return Variant::kThesisCode;
  F1OPE_THROW(ConfigError, "ope.E011", "--variant '", name, "': must be equations|thesis-code");
}

std::string to_string(Status s) {
  switch (s) {
    case Status::kOk: return "ok";
    case Status::kEmpty: return "empty";
    case Status::kZeroWeight: return "zero-weight";
    case Status::kPartialZeroWeight: return "partial-zero-weight";
    case Status::kOverflow: return "overflow";
  }
  return "?";
}

EstimateResult ordinary_is(const TrajectoryBatch& b) {
  const Prepared& p = prepare(b);
  EstimateResult r = base_result(b, p);
  if (r.n == 0) return r;
  // Eq. 2.11: (1/n) sum R p_{1:T}, evaluated as exp(M) * sum R exp(c_T - M) / n.
  const double m = max_of(p.c_end);
  if (m == -kInf) {
    r.status = Status::kZeroWeight;
    set_value(r, 0.0);
    return r;
  }
  const double s = (p.ret * shifted_exp(p.c_end, m)).sum();
  set_from_log(r, s == 0.0 ? -kInf : m + std::log(std::abs(s)) - std::log(static_cast<double>(r.n)),
               s > 0 ? 1.0 : (s < 0 ? -1.0 : 0.0));
  return r;
}

EstimateResult pdis(const TrajectoryBatch& b) {
  const Prepared& p = prepare(b);
  EstimateResult r = base_result(b, p);
  if (r.n == 0) return r;
  // Eq. 2.12: (1/n) sum_tau sum_{t<=T} gamma^t r_t p_{1:t}; g = 0 after T.
  const double m = max_of(p.c);
  if (m == -kInf) {
    r.status = Status::kZeroWeight;
    set_value(r, 0.0);
    return r;
  }
  const auto d = p.c.array() - m;
  const double s = ((d > kExpLo).select(d.exp(), 0.0) * p.g.array()).sum();
  set_from_log(r, s == 0.0 ? -kInf : m + std::log(std::abs(s)) - std::log(static_cast<double>(r.n)),
               s > 0 ? 1.0 : (s < 0 ? -1.0 : 0.0));
  return r;
}

EstimateResult wis(const TrajectoryBatch& b) {
  const Prepared& p = prepare(b);
  EstimateResult r = base_result(b, p);
  if (r.n == 0) return r;
  // Eq. 2.13–2.14: sum R p_{1:T} / sum p_{1:T}.
  const double m = max_of(p.c_end);
  if (m == -kInf) {
    r.status = Status::kZeroWeight;
    set_value(r, 0.0);
    return r;
  }
  const ArrayXd w = shifted_exp(p.c_end, m);
  set_value(r, (w * p.ret).sum() / w.sum());
  return r;
}

EstimateResult phwis(const TrajectoryBatch& b, Variant v) { return phwis_impl(b, v, false); }
EstimateResult hphwis(const TrajectoryBatch& b, Variant v) { return phwis_impl(b, v, true); }

EstimateResult pdwis_constant(const TrajectoryBatch& b) {
  const Prepared& p = prepare(b);
  EstimateResult r = base_result(b, p);
  if (r.n == 0) return r;
  // Eq. 4.12 with p_t = 1 after T (PDWIS (C)): every trajectory in every normaliser.
  int degenerate = 0, nonzero = 0;
  set_value(r, per_decision_weighted(p.c, p.g, b.termination_index, false, degenerate, nonzero));
  finish_degenerate(r, degenerate, nonzero);
  return r;
}

EstimateResult pdwis_mean(const TrajectoryBatch& b, int t_start) {
  if (t_start < 0) F1OPE_THROW(ConfigError, "ope.E012", "pdwis_mean: t_start = ", t_start, ": must be >= 0");
  Prepared& p = prepare(b);
  EstimateResult r = base_result(b, p);
  if (r.n == 0) return r;
  // §4.3.4 PDWIS (Mean): after T extend with the mean log-ratio over steps t_start..T; T < t_start
  // -> the trajectory's weight is 0 after T (the code's -inf fill).
  const Eigen::VectorXi& T = b.termination_index;
  for (Index i = 0; i < r.n; ++i) {
    const int te = T(i);
    if (te >= p.t_max) continue;
    double fill = -kInf;
    if (te >= t_start) fill = b.log_ratio.row(i).segment(t_start, te - t_start + 1).mean();
    const double ce = p.c(i, te);
    for (Index t = te + 1; t <= p.t_max; ++t)
      p.c(i, t) = (fill == -kInf || ce == -kInf) ? -kInf : ce + static_cast<double>(t - te) * fill;
  }
  int degenerate = 0, nonzero = 0;
  set_value(r, per_decision_weighted(p.c, p.g, b.termination_index, false, degenerate, nonzero));
  finish_degenerate(r, degenerate, nonzero);
  return r;
}

EstimateResult pdwis_zero(const TrajectoryBatch& b) {
  const Prepared& p = prepare(b);
  EstimateResult r = base_result(b, p);
  if (r.n == 0) return r;
  // Eq. 4.13–4.14: normalise over {T >= t} only.
  int degenerate = 0, nonzero = 0;
  set_value(r, per_decision_weighted(p.c, p.g, b.termination_index, true, degenerate, nonzero));
  finish_degenerate(r, degenerate, nonzero);
  return r;
}

EstimateResult tpdwis(const TrajectoryBatch& b, Variant v) {
  const Prepared& p = prepare(b);
  EstimateResult r = base_result(b, p);
  if (r.n == 0) return r;
  const Eigen::ArrayXi T = b.termination_index.array();
  int degenerate = 0, nonzero = 0;
  double value = 0.0;
  double log_s = 0.0;  // equations: log S_t, Eq. 4.16 in log space
  double s_code = 1.0; // thesis code: S_t in linear space
  ArrayXd x(r.n), w(r.n);
  for (Index t = 0; t <= p.t_max; ++t) {
    x = (T >= static_cast<int>(t)).select(p.c.col(t).array(), -kInf);
    const double m = max_of(x);
    if (m == -kInf) {  // no weight among the alive: step contributes 0, S unchanged
      ++degenerate;
      continue;
    }
    ++nonzero;
    w = ((x - m) > kExpLo).select((x - m).exp(), 0.0);
    const double wsum = w.sum();
    const double vt = (w * p.g.col(t).array()).sum() / wsum;  // Eq. 4.14 inner sum
    const double survivors = (T > static_cast<int>(t)).select(w, 0.0).sum();
    if (v == Variant::kEquations) {
      value += std::exp(log_s) * vt;  // Eq. 4.15
      // Eq. 4.16: S_{t+1} = S_t (1 - h_t), 1 - h_t = (sum over T > t) / (sum over T >= t).
      log_s += survivors > 0.0 ? std::log(survivors) - std::log(wsum) : -kInf;
      if (log_s == -kInf) break;
    } else {
      value += s_code * vt;
      const double hazard = (wsum - survivors) / wsum;
      s_code = s_code * (1.0 - s_code * hazard);  // code: S_{t+1} = S_t (1 - S_t h_t)
      if (s_code < 0.0 || std::abs(s_code) <= 1e-8) break;
    }
  }
  set_value(r, value);
  finish_degenerate(r, degenerate, nonzero);
  return r;
}

EstimateResult estimate(Method m, const TrajectoryBatch& b, const Options& opt) {
  switch (m) {
    case Method::kIs: return ordinary_is(b);
    case Method::kPdis: return pdis(b);
    case Method::kWis: return wis(b);
    case Method::kPhwis: return phwis(b, opt.variant);
    case Method::kHphwis: return hphwis(b, opt.variant);
    case Method::kPdwisC: return pdwis_constant(b);
    case Method::kPdwisMean: return pdwis_mean(b, opt.mean_t_start);
    case Method::kPdwisZero: return pdwis_zero(b);
    case Method::kTpdwis: return tpdwis(b, opt.variant);
  }
  F1OPE_THROW(ConfigError, "ope.E010", "estimate: unknown method");
}

Eigen::MatrixXd cumulative_log_ratio(const TrajectoryBatch& b) {
  const Prepared& p = prepare(b);
  MatrixXd out(b.size(), b.horizon());
  const Index hu = p.c.cols();
  if (hu > 0) out.leftCols(hu) = p.c;
  for (Index t = hu; t < b.horizon(); ++t) out.col(t) = out.col(hu - 1);
  return out;
}

StepDiagnostics step_diagnostics(const TrajectoryBatch& b, Variant v) {
  const Prepared& p = prepare(b);
  StepDiagnostics d;
  const Index hu = p.t_max + 1;
  d.n_alive.setZero(hu);
  d.ess_alive.setZero(hu);
  d.ess_constant.setZero(hu);
  d.alive_mass.setZero(hu);
  d.hazard.setZero(hu);
  d.survival.setZero(hu);
  const Eigen::ArrayXi T = b.termination_index.array();
  double log_s = 0.0, s_code = 1.0;
  bool stopped = false;
  for (Index t = 0; t < hu; ++t) {
    const auto alive = T >= static_cast<int>(t);
    d.n_alive(t) = alive.count();
    const ArrayXd all = p.c.col(t).array();
    const ArrayXd x = alive.select(all, -kInf);
    d.ess_alive(t) = kish_ess(x);
    d.ess_constant(t) = kish_ess(all);
    const double log_alive = log_sum_exp(x), log_all = log_sum_exp(all);
    d.alive_mass(t) = log_all == -kInf ? 0.0 : std::exp(log_alive - log_all);
    double hazard = 0.0;
    bool degenerate = true;
    const double mx = max_of(x);
    if (mx > -kInf) {
      degenerate = false;
      const ArrayXd wx = shifted_exp(x, mx);
      hazard = (T == static_cast<int>(t)).select(wx, 0.0).sum() / wx.sum();  // h_t, Eq. 4.16
    }
    d.hazard(t) = hazard;
    d.survival(t) = stopped ? 0.0 : (v == Variant::kEquations ? std::exp(log_s) : s_code);
    if (degenerate || stopped) continue;
    if (v == Variant::kEquations) {
      log_s += hazard < 1.0 ? std::log1p(-hazard) : -kInf;
    } else {
      s_code = s_code * (1.0 - s_code * hazard);
      if (s_code < 0.0 || std::abs(s_code) <= 1e-8) stopped = true;
    }
  }
  return d;
}

}  // namespace f1ope::ope::is
