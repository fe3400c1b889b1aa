// Bootstrap confidence intervals of the FQE estimate (Eq. 2.6) and the seed rule shared with the
// DR bootstrap (ope/dr/dr.hpp). The resampling, percentile and std code is the one of the IS
// family (ope::bootstrap_over_starts in ope/start_groups.hpp); this header only says what is
// resampled:
//  - FQE: the estimate is the mean over the target's M evaluation starts of the per-start values
//    (1/K) sum_k Q(s0_m, a_k), so a resample draws M starts with replacement and re-averages
//    their (fixed) per-start values; the Q model and the sampled actions are held fixed.
//  - DR: resamples the behaviour trajectories within every start group (dr::bootstrap_dr).
// Seeds: resample b, group e draws from Rng(derive_seed(bootstrap_seed(seed), b, e)) with the
// estimate's seed (FQE: e = 0 always). bootstrap_seed() moves the resamples to a stream index that
// no action draw uses (FQE draws use derive_seed(seed, k), k < n_actions; DR draws
// derive_seed(seed, 0|1, k)), so the resampling never reuses an action-sampling stream.
// Parallel over resamples (OpenMP), bit-identical for any thread count.
#pragma once

#include <Eigen/Core>

#include <cstdint>
#include <numeric>
#include <optional>

#include "f1ope/core/rng.hpp"
#include "f1ope/ope/fqe/fqe.hpp"
#include "f1ope/ope/start_groups.hpp"

namespace f1ope::ope::fqe {

/// Stream index of the FQE / DR bootstrap resamples ("boot"); larger than any action-draw index.
inline constexpr std::uint64_t kBootstrapStream = 0x626f6f74ULL;

/// Base seed of the resamples of an estimate computed with `seed` (see the file comment).
inline std::uint64_t bootstrap_seed(std::uint64_t seed) { return derive_seed(seed, kBootstrapStream); }

/// Percentile bootstrap of the mean of `per_start` (M >= 1 values, e.g. FqeEstimate::per_start):
/// resample b takes M draws with replacement, index draw from Rng(derive_seed(bootstrap_seed(
/// opt.seed), b, 0)) (ope::bootstrap_resample); ci / std / samples as in ope::BootstrapResult.
/// Throws ConfigError (ope.E025) on n_resamples < 1 or level outside (0, 1), EstimationError
/// (ope.E024) on M = 0 and ConfigError (ope.E1610) on a non-finite per-start value.
inline BootstrapResult bootstrap_start_mean(const Eigen::Ref<const Eigen::VectorXd>& per_start,
                                            const BootstrapOptions& opt) {
  if (!per_start.allFinite())
    F1OPE_THROW(ConfigError, "ope.E1610", "FQE bootstrap: non-finite per-start value");
  RowSet all(static_cast<std::size_t>(per_start.size()));
  std::iota(all.begin(), all.end(), Eigen::Index{0});
  const std::vector<RowSet> one_group = per_start.size() > 0 ? std::vector<RowSet>{all} : std::vector<RowSet>{};
  BootstrapOptions o = opt;
  o.seed = bootstrap_seed(opt.seed);
  return bootstrap_over_starts(
      one_group,
      [&](const RowSet& rows) -> std::optional<double> {
        double s = 0.0;
        for (const Eigen::Index i : rows) s += per_start(i);
        return s / static_cast<double>(rows.size());
      },
      o);
}

/// Bootstrap CI of an FQE estimate over its evaluation starts (bootstrap_start_mean of
/// est.per_start); opt.seed = the seed estimate_fqe was called with.
inline BootstrapResult bootstrap_fqe(const FqeEstimate& est, const BootstrapOptions& opt) {
  return bootstrap_start_mean(est.per_start, opt);
}

}  // namespace f1ope::ope::fqe
