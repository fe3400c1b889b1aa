// Importance-sampling estimators of §2.4.3 and §4.3 (IS, PDIS, WIS, PHWIS, HPHWIS, PDWIS (C),
// PDWIS (Mean), PDWIS (Zero), TPDWIS), all computed in log space in double precision.
//
// Every estimator is a pure function of a TrajectoryBatch (log_ratio, termination_index T,
// rewards, gamma; conventions in ope/trajectory_batch.hpp). Notation, 0-based steps t:
//   c(i,t)  = sum_{k<=t} log_ratio(i,k)          cumulative log IS ratio, log p_{1:t} (Eq. 2.10)
//   g(i,t)  = gamma^t r(i,t) for t <= T(i), 0 after
//   R(i)    = sum_t g(i,t)                        discounted return (inclusive of step T)
// Weights are never exponentiated directly: each sum of weights is evaluated as
// exp(c - max c) (log-sum-exp normalisation), so ratios like exp(-1000) or exp(+800) neither
// underflow nor overflow. Unnormalised estimators (IS, PDIS, HPHWIS) are assembled as
// sign * exp(log|value|); `log_abs_value` is always finite-or--inf even when `value` is not
// representable in double (status kOverflow).
//
// Fill conventions after termination (thesis_code_differences.md §9.1–9.2):
//   IS, PDIS, WIS: only t <= T is used.
//   PDWIS (C):     log_ratio := 0 after T, i.e. c(i,t) = c(i,T) for t > T ("constant extension",
//                  the code's fill "zero"); every trajectory stays in every per-step normaliser.
//   PDWIS (Mean):  log_ratio := mean(log_ratio(i, t_start..T)) after T if T >= t_start, else -inf
//                  (the trajectory vanishes from later normalisers); t_start = 15.
//   PDWIS (Zero), TPDWIS: trajectories with T < t are excluded at step t (Eq. 4.14, 4.15).
//   PHWIS, HPHWIS: w(i, min(t, T)) in the W_t denominator (Eq. 4.10).
//
// Variants (thesis_code_differences.md §9.2): Variant::kEquations (default) implements the equations;
// Variant::kThesisCode reproduces the authors' code where it deviates:
//   TPDWIS: S_{t+1} = S_t (1 - S_t h_t), loop stopped once S_t <= 1e-8 (Eq. 4.16: S_t (1 - h_t));
//   PHWIS/HPHWIS: inner return sum excludes step T (sum_{k<T}) instead of R(i);
//   HPHWIS: exponent 1/t applied to the sum over {T = t} for t > 0 (none at t = 0), instead of
//           the per-trajectory power 1/T(tau) of Eq. 4.11, T(tau) = length = t + 1.
// Other estimators are identical in both variants.
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

#include "f1ope/ope/trajectory_batch.hpp"

namespace f1ope::ope::is {

enum class Method {
  kIs,         ///< ordinary IS, Eq. 2.11
  kPdis,       ///< per-decision IS, Eq. 2.12
  kWis,        ///< trajectory-wise weighted IS, Eq. 2.13–2.14 (the code's cobs_wis)
  kPhwis,      ///< per-horizon WIS, Eq. 4.9–4.10
  kHphwis,     ///< heuristic PHWIS, Eq. 4.11
  kPdwisC,     ///< per-decision WIS, ratio held constant after termination (§4.3.4)
  kPdwisMean,  ///< per-decision WIS, mean-rate extension from t_start (§4.3.4)
  kPdwisZero,  ///< per-decision WIS over not-yet-terminated trajectories, Eq. 4.13–4.14
  kTpdwis,     ///< termination-aware PDWIS, Eq. 4.15–4.16
};

enum class Variant { kEquations, kThesisCode };

/// Outcome of an estimate. Never NaN.
enum class Status {
  kOk,                 ///< value is the estimate
  kEmpty,              ///< no trajectories: value = 0
  kZeroWeight,         ///< every relevant weight is zero (c = -inf): value = 0, estimate undefined
  kPartialZeroWeight,  ///< some per-step normalisers were zero; those steps contribute 0
  kOverflow,           ///< |value| exceeds double range: value = +-inf, log_abs_value is exact
};

/// CLI / file spelling: "is", "pdis", "wis", "phwis", "hphwis", "pdwis-c", "pdwis-mean",
/// "pdwis-zero", "tpdwis".
std::string to_string(Method m);
/// Inverse of to_string(Method); throws ConfigError (ope.E010) listing the valid names.
Method parse_method(const std::string& name);
/// All methods in declaration order.
const std::vector<Method>& all_methods();
/// "equations" | "thesis-code".
std::string to_string(Variant v);
/// Throws ConfigError (ope.E011).
Variant parse_variant(const std::string& name);
/// "ok", "empty", "zero-weight", "partial-zero-weight", "overflow".
std::string to_string(Status s);

struct Options {
  Variant variant = Variant::kEquations;
  int mean_t_start = 15;  ///< PDWIS (Mean) t_start (0-based first step of the mean), §4.3.4
};

struct [[nodiscard]] EstimateResult {
  double value = 0.0;          ///< the estimate (see status)
  Status status = Status::kOk;
  double log_abs_value = -1e300;  ///< log|value| (for unnormalised estimators beyond double range)
  double ess = 0.0;            ///< Kish ESS (sum w)^2 / sum w^2 of the trajectory-wise weights w(i,T(i))
  Eigen::Index n = 0;          ///< number of trajectories
  int degenerate_steps = 0;    ///< per-step normalisers that were zero (status kPartialZeroWeight)
  explicit operator bool() const { return status == Status::kOk; }
};

// Each function validates the batch (TrajectoryBatch::validate) and throws its errors.
EstimateResult ordinary_is(const TrajectoryBatch& b);
EstimateResult pdis(const TrajectoryBatch& b);
EstimateResult wis(const TrajectoryBatch& b);
EstimateResult phwis(const TrajectoryBatch& b, Variant v = Variant::kEquations);
EstimateResult hphwis(const TrajectoryBatch& b, Variant v = Variant::kEquations);
EstimateResult pdwis_constant(const TrajectoryBatch& b);
EstimateResult pdwis_mean(const TrajectoryBatch& b, int t_start = 15);
EstimateResult pdwis_zero(const TrajectoryBatch& b);
EstimateResult tpdwis(const TrajectoryBatch& b, Variant v = Variant::kEquations);

/// Dispatch by method.
EstimateResult estimate(Method m, const TrajectoryBatch& b, const Options& opt = {});

/// Cumulative log-ratios c(i,t) (n x H), with the PDWIS (C) constant extension after T
/// (c(i,t) = c(i,T) for t > T). This is what `estimate --dump-weights` writes (Fig. 4.1).
Eigen::MatrixXd cumulative_log_ratio(const TrajectoryBatch& b);

/// Per-step diagnostics, t = 0..max T (vectors of length max T + 1).
struct StepDiagnostics {
  Eigen::VectorXi n_alive;       ///< #trajectories with T >= t
  Eigen::VectorXd ess_alive;     ///< Kish ESS of w(i,t) over the alive set (PDWIS (Zero)/TPDWIS weights)
  Eigen::VectorXd ess_constant;  ///< Kish ESS of the constant-extended w(i,min(t,T)) over all (PDWIS (C))
  Eigen::VectorXd alive_mass;    ///< sum_{alive} w(i,t) / sum_all w(i,min(t,T)) in [0,1]
  Eigen::VectorXd hazard;        ///< h_t of Eq. 4.16: weighted fraction of the alive set ending at t
  Eigen::VectorXd survival;      ///< TPDWIS S_t (per `variant`), S_0 = 1: estimate of P(T >= t) under pi
};
/// Throws like the estimators. Empty batch -> empty vectors.
StepDiagnostics step_diagnostics(const TrajectoryBatch& b, Variant v = Variant::kEquations);

}  // namespace f1ope::ope::is
