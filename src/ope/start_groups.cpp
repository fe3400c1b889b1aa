#include "f1ope/ope/start_groups.hpp"


#include <numeric>

namespace f1ope::ope {

std::vector<RowSet> group_by_start(const Eigen::Ref<const Eigen::MatrixXd>& train_starts,
                                   const Eigen::Ref<const Eigen::MatrixXd>& eval_starts,
                                   const StartGroupOptions& options) {
  if (train_starts.cols() != 2 || eval_starts.cols() != 2)
    F1OPE_THROW(ShapeError, "ope.E021", "group_by_start: train_starts is ", train_starts.rows(), "x",
                train_starts.cols(), ", eval_starts ", eval_starts.rows(), "x", eval_starts.cols(),
                ": expected N x 2 and M x 2 (x, y) [m]");
  if (!(options.radius > 0.0) || options.min_size < 1)
    F1OPE_THROW(ConfigError, "ope.E022", "group_by_start: radius = ", options.radius, ", min_size = ",
                options.min_size, ": need radius > 0 and min_size >= 1");
  const Eigen::Index n = train_starts.rows();
  std::vector<RowSet> groups(static_cast<std::size_t>(eval_starts.rows()));
  const double r2 = options.radius * options.radius;
  for (Eigen::Index e = 0; e < eval_starts.rows(); ++e) {
    const Eigen::VectorXd d2 = (train_starts.rowwise() - eval_starts.row(e)).rowwise().squaredNorm();
    RowSet& g = groups[static_cast<std::size_t>(e)];
    for (Eigen::Index i = 0; i < n; ++i)
      if (d2(i) < r2) g.push_back(i);  // §4.3.6: within r_start, strict <
    if (static_cast<int>(g.size()) >= options.min_size) continue;
    if (options.fallback == GroupFallback::kError || n < options.min_size)
      F1OPE_THROW(EstimationError, "ope.E020", "evaluation start ", e, " at (x, y) = (", eval_starts(e, 0), ", ",
                  eval_starts(e, 1), "): ", g.size(), " training trajectories start within r_start = ",
                  options.radius, " m (", n, " in total), need at least ", options.min_size);
    // Fallback: the min_size nearest training starts (stable: ties by lower index).
    RowSet idx(static_cast<std::size_t>(n));
    std::iota(idx.begin(), idx.end(), Eigen::Index{0});
    std::stable_sort(idx.begin(), idx.end(), [&](Eigen::Index a, Eigen::Index b) { return d2(a) < d2(b); });
    idx.resize(static_cast<std::size_t>(options.min_size));
    std::sort(idx.begin(), idx.end());
    g = std::move(idx);
  }
  return groups;
}

double percentile(std::vector<double> x, double q) {
  if (x.empty()) F1OPE_THROW(ConfigError, "ope.E023", "percentile: empty sample");
  if (!(q >= 0.0 && q <= 1.0)) F1OPE_THROW(ConfigError, "ope.E023", "percentile: q = ", q, ": must be in [0, 1]");
  std::sort(x.begin(), x.end());
  const double pos = q * static_cast<double>(x.size() - 1);
  const auto lo = static_cast<std::size_t>(std::floor(pos));
  const std::size_t hi = std::min(lo + 1, x.size() - 1);
  const double frac = pos - static_cast<double>(lo);
  return x[lo] + frac * (x[hi] - x[lo]);
}

}  // namespace f1ope::ope
