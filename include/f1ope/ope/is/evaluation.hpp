// Agent-level IS evaluation (§4.3.6): one estimator applied to the start group of every
// evaluation start of the target agent, averaged, with a bootstrap CI (ope/start_groups.hpp).
#pragma once

#include <optional>
#include <vector>

#include "f1ope/ope/is/estimators.hpp"
#include "f1ope/ope/start_groups.hpp"
#include "f1ope/ope/trajectory_batch.hpp"

namespace f1ope::ope::is {

struct AgentEstimate {
  double value = 0.0;       ///< mean over the eval starts whose estimate is defined
  Status status = Status::kOk;  ///< kOk; kPartialZeroWeight if some per-start estimate had degenerate
                                ///< steps or some starts were empty/zero-weight; kOverflow if any
                                ///< start overflowed (value = +-inf, no bootstrap: not scorable);
                                ///< kZeroWeight if every start was excluded (value = 0)
  int n_starts = 0;         ///< evaluation starts
  int n_excluded = 0;       ///< starts excluded from the mean (status kEmpty/kZeroWeight/kOverflow)
  std::vector<EstimateResult> per_start;  ///< one per eval start, same order as the groups
  std::optional<BootstrapResult> bootstrap;  ///< present when requested
};

/// True if a per-start result enters the agent mean (kOk or kPartialZeroWeight).
inline bool usable(const EstimateResult& r) {
  return r.status == Status::kOk || r.status == Status::kPartialZeroWeight;
}

/// Applies `method` to train.subset(G(e)) for every group, averages (identical groups are
/// computed once), and bootstraps if `boot` is set. Throws like the estimators and
/// EstimationError (ope.E024/E026) as in start_groups.hpp.
AgentEstimate estimate_agent(Method method, const TrajectoryBatch& train, const std::vector<RowSet>& groups,
                             const Options& options = {},
                             const std::optional<BootstrapOptions>& boot = std::nullopt);

}  // namespace f1ope::ope::is
