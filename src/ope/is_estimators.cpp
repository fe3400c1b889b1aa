// Importance-sampling estimators in log space (see include/f1ope/ope/is/estimators.hpp).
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

/// Shapes, gamma and termination range (O(n)); the full validate() reports the exact problem.
void check_structure(const TrajectoryBatch& b) {
  const Index n = b.size();
  if (b.log_ratio.rows() != n || b.rewards.rows() != n || b.rewards.cols() != b.log_ratio.cols() ||
      !(b.gamma > 0.0 && b.gamma <= 1.0) ||
      (n > 0 && (b.termination_index.minCoeff() < 0 || b.termination_index.maxCoeff() >= b.horizon())))
    b.validate();
}

/// Per-trajectory summary of a sweep (original row order).
struct Summary {
  ArrayXd c_end;     // n, c(i, T(i))
  ArrayXd ret;       // n, R(i) inclusive of step T
  ArrayXd ret_excl;  // n, sum_{k<T} gamma^k r_k (thesis-code PHWIS)
  int t_max = -1;
};

/// One step of a sweep. Rows are in sweep order: sorted by termination index, descending, so the
/// trajectories alive at t (T >= t) are the prefix [0, n_alive) and those with T > t the prefix
/// [0, n_next); perm maps sweep position -> batch row.
struct Step {
  Index t;
  const ArrayXd& x;  ///< c(., t) with the constant (or fill) extension after T
  const ArrayXd& g;  ///< gamma^t r(., t), 0 after T
  Index n_alive, n_next;
  bool guard;        ///< some c is -inf: exponentials must map it to exactly 0
  const std::vector<Index>& perm;
};

/// w = exp(y - m) (vectorised); exact zeros for y = -inf when guard.
template <typename In, typename Out>
void exp_shifted(const In& y, double m, bool guard, Out&& w) {
  w = (y - m).exp();
  if (guard) w = ((y - m) > kExpLo).select(w, 0.0);
}

/// Streams the batch column by column, keeping only n-vectors (no n x H temporaries): for
/// t = 0..max T calls fn(Step) with x(j) = c(perm[j], t) after the constant extension, or, when
/// mean_t_start >= 0, after the PDWIS (Mean) extension c(i,T) + (t - T) m(i) with m(i) the mean
/// log-ratio of steps mean_t_start..T (-inf if T < mean_t_start), and g. Values are checked on the way (NaN /
/// +inf log-ratio or non-finite reward at a valid step -> TrajectoryBatch::validate() throws with
/// the exact position).
template <typename Fn>
Summary sweep(const TrajectoryBatch& b, int mean_t_start, Fn&& fn) {
  const Index n = b.size();
  check_structure(b);
  Summary s;
  s.t_max = b.max_termination();
  const int* T = b.termination_index.data();
  std::vector<Index> perm(static_cast<std::size_t>(n));
  std::iota(perm.begin(), perm.end(), Index{0});
  std::stable_sort(perm.begin(), perm.end(), [&](Index a, Index c) { return T[a] > T[c]; });
  const bool fill = mean_t_start >= 0;
  ArrayXd c = ArrayXd::Zero(n), g = ArrayXd::Zero(n), ret = ArrayXd::Zero(n), ret_excl(n), c_end(n), x, fs, ms;
  if (fill) {
    x = ArrayXd::Zero(n);
    fs = ArrayXd::Zero(n);
    ms = ArrayXd::Zero(n);  // sum of log-ratios from mean_t_start on
  }
  bool guard = false;
  Index n_alive = n;
  double disc = 1.0;
  for (Index t = 0; t <= s.t_max; ++t) {
    while (n_alive > 0 && T[perm[static_cast<std::size_t>(n_alive - 1)]] < t) --n_alive;
    Index n_next = n_alive;
    while (n_next > 0 && T[perm[static_cast<std::size_t>(n_next - 1)]] <= t) --n_next;
    const double* lr = b.log_ratio.col(t).data();
    const double* rw = b.rewards.col(t).data();
    for (Index j = 0; j < n_alive; ++j) {  // Eq. 2.10 in log space; frozen after T
      const Index i = perm[static_cast<std::size_t>(j)];
      c(j) += lr[i];
      g(j) = disc * rw[i];
      guard |= (lr[i] == -kInf);
    }
    if (fill && t >= mean_t_start)
      for (Index j = 0; j < n_alive; ++j) ms(j) += lr[perm[static_cast<std::size_t>(j)]];
    ret.head(n_alive) += g.head(n_alive);
    for (Index j = n_next; j < n_alive; ++j) {  // ending at t
      c_end(j) = c(j);
      ret_excl(j) = ret(j) - g(j);
      if (fill) fs(j) = t >= mean_t_start ? ms(j) / static_cast<double>(t - mean_t_start + 1) : -kInf;
    }
    if (fill) {
      x.head(n_alive) = c.head(n_alive);
      x.tail(n - n_alive) += fs.tail(n - n_alive);
      fn(Step{t, x, g, n_alive, n_next, guard, perm});
    } else {
      fn(Step{t, c, g, n_alive, n_next, guard, perm});
    }
    g.segment(n_next, n_alive - n_next).setZero();  // dead from t + 1 on
    disc *= b.gamma;
  }
  // NaN / +inf at a valid step propagates into c (constant after T); non-finite rewards into R.
  if (c.isNaN().any() || (c == kInf).any() || !ret.isFinite().all()) b.validate();
  s.c_end.resize(n);
  s.ret.resize(n);
  s.ret_excl.resize(n);
  for (Index j = 0; j < n; ++j) {
    const Index i = perm[static_cast<std::size_t>(j)];
    s.c_end(i) = c_end(j);
    s.ret(i) = ret(j);
    s.ret_excl(i) = ret_excl(j);
  }
  return s;
}

/// Sweep without a per-step callback.
Summary summarize_batch(const TrajectoryBatch& b) {
  return sweep(b, -1, [](const Step&) {});
}

EstimateResult base_result(const TrajectoryBatch& b, const Summary& p) {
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

/// Per-decision weighted sum sum_t sum_i g(i,t) w(i,t) / sum_i w(i,t) with w = exp(x(i,t)) over all
/// trajectories, or over the alive ones {T >= t} when alive_only; x as in sweep(). Counts zero
/// normalisers. Returns the summary of the sweep.
Summary per_decision_weighted(const TrajectoryBatch& b, int mean_t_start, bool alive_only, double& v,
                              int& degenerate, int& nonzero_steps) {
  v = 0.0;
  ArrayXd w(b.size());
  return sweep(b, mean_t_start, [&](const Step& st) {
    const Index k = alive_only ? st.n_alive : b.size();
    const auto y = st.x.head(k);
    const double m = max_of(y);
    if (m == -kInf) {
      ++degenerate;
      return;
    }
    ++nonzero_steps;
    exp_shifted(y, m, st.guard || mean_t_start >= 0, w.head(k));
    v += (w.head(k) * st.g.head(k)).sum() / w.head(k).sum();
  });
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
  // Eq. 4.10 denominator at every termination time: sum over all tau of p_{1:min(t,T)}, i.e. the
  // constant-extended column t.
  std::vector<double> log_den;
  std::vector<char> has_end;
  if (b.size() > 0 && b.max_termination() >= 0) {
    log_den.assign(static_cast<std::size_t>(b.max_termination() + 1), -kInf);
    has_end.assign(log_den.size(), 0);
    for (Index i = 0; i < b.size(); ++i)
      if (b.termination_index(i) >= 0 && b.termination_index(i) < static_cast<int>(has_end.size()))
        has_end[static_cast<std::size_t>(b.termination_index(i))] = 1;
  }
  ArrayXd w(b.size());
  const Summary p = sweep(b, -1, [&](const Step& st) {
    if (!has_end[static_cast<std::size_t>(st.t)]) return;
    const double m = max_of(st.x);
    if (m == -kInf) return;
    exp_shifted(st.x, m, st.guard, w);
    log_den[static_cast<std::size_t>(st.t)] = m + std::log(w.sum());
  });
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
    const double ld = log_den[static_cast<std::size_t>(t)];
    if (ld == -kInf) {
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
    if (inner != 0.0) acc.add(log_num - ld + std::log(std::abs(inner)), inner > 0 ? 1.0 : -1.0);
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

// Sets r to the mean exp(log_scale) * scaled_sum / n of IS and PDIS, in log space; a scale of
// -inf (every weight zero) is reported as kZeroWeight with value 0.
static void set_log_mean(EstimateResult& r, double log_scale, double scaled_sum) {
  if (log_scale == -kInf) {
    r.status = Status::kZeroWeight;
    set_value(r, 0.0);
    return;
  }
  const double s = scaled_sum;
  set_from_log(r, s == 0.0 ? -kInf : log_scale + std::log(std::abs(s)) - std::log(static_cast<double>(r.n)),
               s > 0 ? 1.0 : (s < 0 ? -1.0 : 0.0));
}

EstimateResult ordinary_is(const TrajectoryBatch& b) {
  const Summary p = summarize_batch(b);
  EstimateResult r = base_result(b, p);
  if (r.n == 0) return r;
  // Eq. 2.11: (1/n) sum R p_{1:T}, evaluated as exp(M) * sum R exp(c_T - M) / n.
  const double m = max_of(p.c_end);
  set_log_mean(r, m, m == -kInf ? 0.0 : (p.ret * shifted_exp(p.c_end, m)).sum());
  return r;
}

EstimateResult pdis(const TrajectoryBatch& b) {
  // Eq. 2.12: (1/n) sum_tau sum_{t<=T} gamma^t r_t p_{1:t}, accumulated as exp(M) * S with a
  // running maximum M of the alive c(i,t) (S rescaled when M grows).
  double big_m = -kInf, acc = 0.0;
  ArrayXd w(b.size());
  const Summary p = sweep(b, -1, [&](const Step& st) {
    const auto y = st.x.head(st.n_alive);
    const double m = max_of(y);
    if (m == -kInf) return;
    if (m > big_m) {
      acc = big_m == -kInf ? 0.0 : acc * std::exp(big_m - m);
      big_m = m;
    }
    exp_shifted(y, big_m, true, w.head(st.n_alive));
    acc += (w.head(st.n_alive) * st.g.head(st.n_alive)).sum();
  });
  EstimateResult r = base_result(b, p);
  if (r.n == 0) return r;
  set_log_mean(r, big_m, acc);
  return r;
}

EstimateResult wis(const TrajectoryBatch& b) {
  const Summary p = summarize_batch(b);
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

namespace {
// Shared body of the per-decision WIS family: t_start < 0 holds the ratio constant after T,
// otherwise extends with the mean log-ratio over t_start..T; alive_only normalises over {T >= t}.
EstimateResult pdwis_family(const TrajectoryBatch& b, int t_start, bool alive_only) {
  int degenerate = 0, nonzero = 0;
  double v = 0.0;
  const Summary p = per_decision_weighted(b, t_start, alive_only, v, degenerate, nonzero);
  EstimateResult r = base_result(b, p);
  if (r.n == 0) return r;
  set_value(r, v);
  finish_degenerate(r, degenerate, nonzero);
  return r;
}
}  // namespace

// Eq. 4.12 with p_t = 1 after T (PDWIS (C)): every trajectory in every normaliser.
EstimateResult pdwis_constant(const TrajectoryBatch& b) { return pdwis_family(b, -1, false); }

EstimateResult pdwis_mean(const TrajectoryBatch& b, int t_start) {
  if (t_start < 0) F1OPE_THROW(ConfigError, "ope.E012", "pdwis_mean: t_start = ", t_start, ": must be >= 0");
  // §4.3.4 PDWIS (Mean): after T extend with the mean log-ratio over steps t_start..T; T < t_start
  // -> the trajectory's weight is 0 after T (the code's -inf fill).
  return pdwis_family(b, t_start, false);
}

// Eq. 4.13-4.14 PDWIS (Zero): normalise over {T >= t} only.
EstimateResult pdwis_zero(const TrajectoryBatch& b) { return pdwis_family(b, -1, true); }

EstimateResult tpdwis(const TrajectoryBatch& b, Variant v) {
  int degenerate = 0, nonzero = 0;
  double value = 0.0;
  double log_s = 0.0;   // equations: log S_t, Eq. 4.16 in log space
  double s_code = 1.0;  // thesis code: S_t in linear space
  bool stopped = false;
  ArrayXd w(b.size());
  const Summary p = sweep(b, -1, [&](const Step& st) {
    if (stopped) return;
    const Index k = st.n_alive;
    const auto y = st.x.head(k);
    const double m = max_of(y);
    if (m == -kInf) {  // no weight among the alive: step contributes 0, S unchanged
      ++degenerate;
      return;
    }
    ++nonzero;
    exp_shifted(y, m, st.guard, w.head(k));
    const double wsum = w.head(k).sum();
    const double vt = (w.head(k) * st.g.head(k)).sum() / wsum;  // Eq. 4.14 inner sum
    const double survivors = w.head(st.n_next).sum();             // T > t
    if (v == Variant::kEquations) {
      value += std::exp(log_s) * vt;  // Eq. 4.15
      // Eq. 4.16: S_{t+1} = S_t (1 - h_t), 1 - h_t = (sum over T > t) / (sum over T >= t).
      log_s += survivors > 0.0 ? std::log(survivors) - std::log(wsum) : -kInf;
      if (log_s == -kInf) stopped = true;
    } else {
      value += s_code * vt;
      const double hazard = (wsum - survivors) / wsum;
      s_code = s_code * (1.0 - s_code * hazard);  // code: S_{t+1} = S_t (1 - S_t h_t)
      if (s_code < 0.0 || std::abs(s_code) <= 1e-8) stopped = true;
    }
  });
  EstimateResult r = base_result(b, p);
  if (r.n == 0) return r;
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
  MatrixXd out(b.size(), b.horizon());
  Index last = -1;
  sweep(b, -1, [&](const Step& st) {
    for (Index j = 0; j < b.size(); ++j) out(st.perm[static_cast<std::size_t>(j)], st.t) = st.x(j);
    last = st.t;
  });
  for (Index t = last + 1; t < b.horizon(); ++t) {
    if (last >= 0)
      out.col(t) = out.col(last);
    else
      out.col(t).setZero();
  }
  return out;
}

StepDiagnostics step_diagnostics(const TrajectoryBatch& b, Variant v) {
  StepDiagnostics d;
  const Index hu = (b.size() > 0 && b.termination_index.size() == b.log_ratio.rows()) ? b.max_termination() + 1 : 0;
  d.n_alive.setZero(hu);
  d.ess_alive.setZero(hu);
  d.ess_constant.setZero(hu);
  d.alive_mass.setZero(hu);
  d.hazard.setZero(hu);
  d.survival.setZero(hu);
  double log_s = 0.0, s_code = 1.0;
  bool stopped = false;
  sweep(b, -1, [&](const Step& st) {
    const Index t = st.t, k = st.n_alive;
    const ArrayXd x = st.x.head(k);
    d.n_alive(t) = static_cast<int>(k);
    d.ess_alive(t) = kish_ess(x);
    d.ess_constant(t) = kish_ess(st.x);
    const double log_alive = log_sum_exp(x), log_all = log_sum_exp(st.x);
    d.alive_mass(t) = log_all == -kInf ? 0.0 : std::exp(log_alive - log_all);
    double hazard = 0.0;
    bool degenerate = true;
    const double mx = max_of(x);
    if (mx > -kInf) {
      degenerate = false;
      const ArrayXd wx = shifted_exp(x, mx);
      hazard = wx.segment(st.n_next, k - st.n_next).sum() / wx.sum();  // h_t, Eq. 4.16
    }
    d.hazard(t) = hazard;
    d.survival(t) = stopped ? 0.0 : (v == Variant::kEquations ? std::exp(log_s) : s_code);
    if (degenerate || stopped) return;
    if (v == Variant::kEquations) {
      log_s += hazard < 1.0 ? std::log1p(-hazard) : -kInf;
    } else {
      s_code = s_code * (1.0 - s_code * hazard);
      if (s_code < 0.0 || std::abs(s_code) <= 1e-8) stopped = true;
    }
  });
  return d;
}

}  // namespace f1ope::ope::is
