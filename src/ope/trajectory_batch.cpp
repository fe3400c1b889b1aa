#include "f1ope/ope/trajectory_batch.hpp"


#include <algorithm>
#include <cmath>
#include <limits>

#include "f1ope/core/error.hpp"

namespace f1ope::ope {

namespace {
constexpr double kInf = std::numeric_limits<double>::infinity();
}  // namespace

void TrajectoryBatch::validate() const {
  const Eigen::Index n = termination_index.size();
  const Eigen::Index h = log_ratio.cols();
  if (log_ratio.rows() != n || rewards.rows() != n || rewards.cols() != h)
    F1OPE_THROW(ShapeError, "ope.E001", "TrajectoryBatch: log_ratio is ", log_ratio.rows(), "x", log_ratio.cols(),
                ", rewards ", rewards.rows(), "x", rewards.cols(), ", termination_index ", n,
                ": expected log_ratio and rewards both n x H with n = termination_index size");
  if (!(gamma > 0.0 && gamma <= 1.0))
    F1OPE_THROW(ConfigError, "ope.E002", "TrajectoryBatch.gamma = ", gamma, ": must be in (0, 1]");
  for (Eigen::Index i = 0; i < n; ++i) {
    const int t_end = termination_index(i);
    if (t_end < 0 || t_end >= h)
      F1OPE_THROW(ConfigError, "ope.E002", "TrajectoryBatch.termination_index(", i, ") = ", t_end,
                  ": must be in [0, H) with H = ", h);
  }
  // Values at valid steps only (t <= T); padding is ignored.
  for (Eigen::Index t = 0; t < h; ++t) {
    const auto alive = (termination_index.array() >= static_cast<int>(t));
    const Eigen::ArrayXd lr = alive.select(log_ratio.col(t).array(), 0.0);
    const Eigen::ArrayXd r = alive.select(rewards.col(t).array(), 0.0);
    const bool bad_lr = lr.isNaN().any() || (lr == kInf).any();
    const bool bad_r = !r.isFinite().all();
    if (!bad_lr && !bad_r) continue;
    for (Eigen::Index i = 0; i < n; ++i) {
      if (!alive(i)) continue;
      if (std::isnan(lr(i)) || lr(i) == kInf)
        F1OPE_THROW(ConfigError, "ope.E003", "TrajectoryBatch.log_ratio(", i, ", ", t, ") = ", lr(i),
                    ": must be finite or -inf at a valid step");
      if (!std::isfinite(r(i)))
        F1OPE_THROW(ConfigError, "ope.E003", "TrajectoryBatch.rewards(", i, ", ", t, ") = ", r(i),
                    ": must be finite at a valid step");
    }
  }
}

TrajectoryBatch TrajectoryBatch::subset(const std::vector<Eigen::Index>& rows) const {
  TrajectoryBatch out;
  const Eigen::Index m = static_cast<Eigen::Index>(rows.size());
  out.log_ratio.resize(m, log_ratio.cols());
  out.rewards.resize(m, rewards.cols());
  out.termination_index.resize(m);
  out.gamma = gamma;
  for (Eigen::Index k = 0; k < m; ++k) {
    const Eigen::Index i = rows[static_cast<std::size_t>(k)];
    if (i < 0 || i >= size())
      F1OPE_THROW(ShapeError, "ope.E001", "TrajectoryBatch::subset: row ", i, " outside [0, ", size(), ")");
    out.log_ratio.row(k) = log_ratio.row(i);
    out.rewards.row(k) = rewards.row(i);
    out.termination_index(k) = termination_index(i);
  }
  return out;
}

TrajectoryBatch build_trajectory_batch(const Eigen::Ref<const Eigen::MatrixXd>& target_log_prob,
                                       const Eigen::Ref<const Eigen::MatrixXd>& behaviour_log_prob,
                                       const Eigen::Ref<const Eigen::VectorXd>& rewards,
                                       const Eigen::Ref<const Eigen::VectorXi>& lengths, double gamma,
                                       const std::optional<LogProbClip>& clip, Eigen::Index horizon) {
  const Eigen::Index n_rows = target_log_prob.rows();
  if (behaviour_log_prob.rows() != n_rows || behaviour_log_prob.cols() != target_log_prob.cols() ||
      rewards.size() != n_rows)
    F1OPE_THROW(ShapeError, "ope.E004", "build_trajectory_batch: target_log_prob ", n_rows, "x",
                target_log_prob.cols(), ", behaviour_log_prob ", behaviour_log_prob.rows(), "x",
                behaviour_log_prob.cols(), ", rewards ", rewards.size(), ": expected N x D, N x D, N");
  if (clip && !(clip->lo <= clip->hi))
    F1OPE_THROW(ConfigError, "ope.E005", "build_trajectory_batch: log-prob clip [", clip->lo, ", ", clip->hi,
                "]: lo must be <= hi");
  long long total = 0;
  Eigen::Index max_len = 0;
  for (Eigen::Index e = 0; e < lengths.size(); ++e) {
    if (lengths(e) < 1)
      F1OPE_THROW(ConfigError, "ope.E005", "build_trajectory_batch: lengths(", e, ") = ", lengths(e), ": must be >= 1");
    total += lengths(e);
    max_len = std::max<Eigen::Index>(max_len, lengths(e));
  }
  if (total != n_rows)
    F1OPE_THROW(ShapeError, "ope.E004", "build_trajectory_batch: sum of episode lengths = ", total,
                " but the inputs have N = ", n_rows, " rows");
  const Eigen::Index h = horizon > 0 ? horizon : max_len;
  if (max_len > h)
    F1OPE_THROW(ConfigError, "ope.E005", "build_trajectory_batch: an episode has length ", max_len,
                " > horizon ", h);
  if (target_log_prob.hasNaN() || behaviour_log_prob.hasNaN())
    F1OPE_THROW(ConfigError, "ope.E005", "build_trajectory_batch: ", target_log_prob.hasNaN() ? "target" : "behaviour",
                "_log_prob contains NaN");

  TrajectoryBatch b;
  const Eigen::Index n = lengths.size();
  b.log_ratio = Eigen::MatrixXd::Zero(n, h);
  b.rewards = Eigen::MatrixXd::Zero(n, h);
  b.termination_index = lengths.array() - 1;
  b.gamma = gamma;
  Eigen::Index row = 0;
  for (Eigen::Index e = 0; e < n; ++e) {
    for (Eigen::Index t = 0; t < lengths(e); ++t, ++row) {
      double lt = 0.0, lb = 0.0;
      for (Eigen::Index d = 0; d < target_log_prob.cols(); ++d) {
        double a = target_log_prob(row, d), c = behaviour_log_prob(row, d);
        if (clip) {  // thesis_code_differences.md §9.1: clip each dim, then sum
          a = std::clamp(a, clip->lo, clip->hi);
          c = std::clamp(c, clip->lo, clip->hi);
        }
        lt += a;
        lb += c;
      }
      if (lb == -kInf)
        F1OPE_THROW(ConfigError, "ope.E005", "build_trajectory_batch: behaviour_log_prob row ", row,
                    " is -inf (the logged action is impossible under the behaviour policy)");
      b.log_ratio(e, t) = (lt == -kInf) ? -kInf : lt - lb;  // Eq. 2.9 in log space
      b.rewards(e, t) = rewards(row);
    }
  }
  b.validate();
  return b;
}

}  // namespace f1ope::ope
