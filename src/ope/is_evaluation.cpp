#include "f1ope/ope/is/evaluation.hpp"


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
  if (avg.n_used == 0)
    a.status = overflow ? Status::kOverflow : Status::kZeroWeight;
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
