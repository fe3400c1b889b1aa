#include "f1ope/ope/is/evaluation.hpp"


#include <cmath>
#include <limits>
#include <map>

namespace f1ope::ope::is {

AgentEstimate estimate_agent(Method method, const TrajectoryBatch& train, const std::vector<RowSet>& groups,
                             const Options& options, const std::optional<BootstrapOptions>& boot) {
  train.validate();
  AgentEstimate a;
  a.n_starts = static_cast<int>(groups.size());
  std::map<RowSet, EstimateResult> cache;
  bool partial = false, overflow = false;
  for (const RowSet& g : groups) {
    auto it = cache.find(g);
    if (it == cache.end()) it = cache.emplace(g, estimate(method, train.subset(g), options)).first;
    a.per_start.push_back(it->second);
    if (it->second.status == Status::kPartialZeroWeight) partial = true;
    if (it->second.status == Status::kOverflow) overflow = true;
  }
  std::size_t k = 0;
  const StartAverage avg = average_over_starts(groups, [&](const RowSet&) -> std::optional<double> {
    const EstimateResult& r = a.per_start[k++];
    if (!usable(r)) return std::nullopt;
    return r.value;
  });
  a.value = avg.value;
  a.n_excluded = avg.n_excluded;
  if (overflow) {
    // A start beyond the double range makes the mean over all starts beyond it too: the agent
    // overflows and is not scorable (docs/ope_is.md), whatever the finite starts average to.
    a.status = Status::kOverflow;
    double best = -std::numeric_limits<double>::infinity();
    for (const EstimateResult& r : a.per_start)
      if (r.status == Status::kOverflow && r.log_abs_value > best) {
        best = r.log_abs_value;
        a.value = std::copysign(std::numeric_limits<double>::infinity(), r.value);
      }
    return a;
  }
  if (avg.n_used == 0)
    a.status = Status::kZeroWeight;
  else if (partial || avg.n_excluded > 0)
    a.status = Status::kPartialZeroWeight;
  if (boot && boot->n_resamples > 0 && avg.n_used > 0) {
    a.bootstrap = bootstrap_over_starts(
        groups,
        [&](const RowSet& rows) -> std::optional<double> {
          const EstimateResult r = estimate(method, train.subset(rows), options);
          if (!usable(r)) return std::nullopt;
          return r.value;
        },
        *boot);
  }
  return a;
}

}  // namespace f1ope::ope::is
