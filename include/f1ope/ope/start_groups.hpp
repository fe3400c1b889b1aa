// Start-state grouping and averaging of §4.3.6 (thesis_code_differences.md §9.3), shared by every
// estimator family (IS, MB, FQE, DR):
//  - for each evaluation start e of the target agent, the behaviour (training) trajectories whose
//    start lies within r_start = 1 m of e in (x, y) (Euclidean, strict <) form the set G(e);
//  - the agent's estimate is the arithmetic mean over ALL evaluation starts of the per-start
//    estimates (several eval starts may share the same group; each counts once per eval start);
//  - bootstrap confidence intervals resample trajectories with replacement within each G(e)
//    (|G(e)| draws), recompute the agent-level mean, and take percentiles over resamples.
//    Resample b of start e uses its own stream Rng(derive_seed(seed, b, e)), so the result is
//    bit-identical for any OpenMP thread count.
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <exception>
#include <optional>
#include <string>
#include <vector>

#include "f1ope/core/error.hpp"
#include "f1ope/core/rng.hpp"

namespace f1ope::ope {

using RowSet = std::vector<Eigen::Index>;

/// What to do when fewer than min_size training trajectories start within the radius.
enum class GroupFallback {
  kError,    ///< throw EstimationError ope.E020 naming the eval start (thesis code behaviour)
  kNearest,  ///< use the min_size nearest training starts instead (ties by lower index)
};

struct StartGroupOptions {
  double radius = 1.0;  ///< r_start [m], strict <
  int min_size = 5;     ///< minimum |G(e)|
  GroupFallback fallback = GroupFallback::kError;
};

/// Groups per eval start. train_starts: N x 2 (x, y) [m], eval_starts: M x 2 (x, y) [m], same
/// world frame (REP-103). Returns M row sets (indices into train_starts, ascending).
/// Throws ShapeError (ope.E021) on a column count != 2, ConfigError (ope.E022) on radius <= 0 or
/// min_size < 1, EstimationError (ope.E020) when a group is too small and fallback = kError, or
/// when N < min_size under kNearest.
std::vector<RowSet> group_by_start(const Eigen::Ref<const Eigen::MatrixXd>& train_starts,
                                   const Eigen::Ref<const Eigen::MatrixXd>& eval_starts,
                                   const StartGroupOptions& options = {});

struct BootstrapOptions {
  int n_resamples = 200;    ///< B; 0 disables the bootstrap
  std::uint64_t seed = 0;
  double level = 0.95;      ///< two-sided percentile CI level
};

struct BootstrapResult {
  double ci_low = 0.0;   ///< (1 - level)/2 percentile of the resampled agent estimates
  double ci_high = 0.0;  ///< (1 + level)/2 percentile
  double std = 0.0;      ///< population std of the resampled agent estimates
  Eigen::VectorXd samples;  ///< agent-level estimates of the successful resamples, resample order
  int n_failed = 0;         ///< resamples without any defined per-start estimate
};

/// Percentile of `x` (any order) with linear interpolation between order statistics (numpy's
/// default, "type 7"). q in [0, 1]. Throws ConfigError (ope.E023) on empty x or q outside [0, 1].
double percentile(std::vector<double> x, double q);

/// Mean of per-start estimates; fn: std::optional<double>(const RowSet&) — nullopt marks a start
/// whose estimate is undefined (e.g. zero weight), which is left out of the mean and counted.
struct StartAverage {
  double value = 0.0;   ///< mean over the starts with a defined estimate (0 if none)
  int n_used = 0;       ///< starts that entered the mean
  int n_excluded = 0;   ///< starts whose estimate was undefined
};

/// Arithmetic mean over eval starts of fn(G(e)) (§4.3.6). Throws EstimationError (ope.E024) on
/// an empty group list.
template <typename Fn>
StartAverage average_over_starts(const std::vector<RowSet>& groups, Fn&& fn) {
  if (groups.empty()) F1OPE_THROW(EstimationError, "ope.E024", "average_over_starts: no evaluation starts");
  StartAverage a;
  double s = 0.0;
  for (const RowSet& g : groups) {
    const std::optional<double> v = fn(g);
    if (v) {
      s += *v;
      ++a.n_used;
    } else {
      ++a.n_excluded;
    }
  }
  if (a.n_used > 0) a.value = s / static_cast<double>(a.n_used);
  return a;
}

/// Resample b, start e: |G(e)| draws with replacement from G(e) using Rng(derive_seed(seed, b, e)).
inline RowSet bootstrap_resample(const RowSet& group, std::uint64_t seed, std::uint64_t b, std::uint64_t e) {
  Rng rng(derive_seed(seed, b, e));
  RowSet out(group.size());
  for (auto& r : out) r = group[rng.uniform_index(group.size())];
  return out;
}

/// Bootstrap of the agent-level mean: for each resample b, average_over_starts of
/// fn(resample of G(e)) (fn as in average_over_starts). Resamples in which no start has a defined
/// estimate are dropped (BootstrapResult::n_failed); if all fail, throws EstimationError ope.E026.
/// fn must be thread-safe (pure); parallel over b with OpenMP, bit-identical for any thread count.
template <typename Fn>
BootstrapResult bootstrap_over_starts(const std::vector<RowSet>& groups, Fn&& fn, const BootstrapOptions& opt) {
  if (opt.n_resamples < 1)
    F1OPE_THROW(ConfigError, "ope.E025", "bootstrap: n_resamples = ", opt.n_resamples, ": must be >= 1");
  if (!(opt.level > 0.0 && opt.level < 1.0))
    F1OPE_THROW(ConfigError, "ope.E025", "bootstrap: level = ", opt.level, ": must be in (0, 1)");
  if (groups.empty()) F1OPE_THROW(EstimationError, "ope.E024", "bootstrap: no evaluation starts");
  for (std::size_t e = 0; e < groups.size(); ++e)
    if (groups[e].empty())
      F1OPE_THROW(EstimationError, "ope.E024", "bootstrap: evaluation start ", e, " has an empty group");
  const int nb = opt.n_resamples;
  std::vector<double> samples(static_cast<std::size_t>(nb), 0.0);
  std::vector<char> ok(static_cast<std::size_t>(nb), 0);
  std::exception_ptr error = nullptr;
#pragma omp parallel for schedule(dynamic)
  for (int b = 0; b < nb; ++b) {
    try {
      double s = 0.0;
      int used = 0;
      for (std::size_t e = 0; e < groups.size(); ++e) {
        const std::optional<double> v = fn(bootstrap_resample(groups[e], opt.seed, static_cast<std::uint64_t>(b), e));
        if (v) {
          s += *v;
          ++used;
        }
      }
      if (used > 0) {
        samples[static_cast<std::size_t>(b)] = s / static_cast<double>(used);
        ok[static_cast<std::size_t>(b)] = 1;
      }
    } catch (...) {
#pragma omp critical(f1ope_bootstrap_error)
      if (!error) error = std::current_exception();
    }
  }
  if (error) std::rethrow_exception(error);
  std::vector<double> good;
  for (int b = 0; b < nb; ++b)
    if (ok[static_cast<std::size_t>(b)]) good.push_back(samples[static_cast<std::size_t>(b)]);
  BootstrapResult r;
  r.n_failed = nb - static_cast<int>(good.size());
  if (good.empty())
    F1OPE_THROW(EstimationError, "ope.E026", "bootstrap: none of the ", nb, " resamples had a defined estimate");
  r.samples = Eigen::Map<const Eigen::VectorXd>(good.data(), static_cast<Eigen::Index>(good.size()));
  const double mean = r.samples.mean();
  r.std = std::sqrt((r.samples.array() - mean).square().mean());
  r.ci_low = percentile(good, 0.5 * (1.0 - opt.level));
  r.ci_high = percentile(good, 0.5 * (1.0 + opt.level));
  return r;
}

}  // namespace f1ope::ope
