#include <cmath>
#include <limits>

#include "f1ope/core/error.hpp"
#include "f1ope/core/rng.hpp"
#include "f1ope/ope/dr/dr.hpp"
#include "f1ope/ope/fqe/bootstrap.hpp"

namespace f1ope::ope::dr {

using Eigen::Index;
using Eigen::MatrixXd;
using Eigen::VectorXd;

namespace {

void check_nh(const TrajectoryBatch& b, const Eigen::Ref<const MatrixXd>& m, const char* name) {
  if (m.rows() != b.size() || m.cols() != b.horizon())
    F1OPE_THROW(ShapeError, "ope.E201", "DR: ", name, " is ", m.rows(), "x", m.cols(), ", expected n x H = ", b.size(),
                "x", b.horizon());
}

std::vector<RowSet> all_rows_if_empty(const std::vector<RowSet>& groups, Index n) {
  if (!groups.empty()) return groups;
  RowSet all(static_cast<std::size_t>(n));
  for (Index i = 0; i < n; ++i) all[static_cast<std::size_t>(i)] = i;
  return {all};
}

}  // namespace

TrajectoryBatch transform_rewards(const TrajectoryBatch& batch, const Eigen::Ref<const MatrixXd>& q,
                                  const Eigen::Ref<const MatrixXd>& v_next, const Eigen::Ref<const MatrixXd>& next_mask) {
  batch.validate();
  check_nh(batch, q, "q");
  check_nh(batch, v_next, "v_next");
  check_nh(batch, next_mask, "next_mask");
  TrajectoryBatch out = batch;
  out.rewards.setZero();
  for (Index i = 0; i < batch.size(); ++i)
    for (int t = 0; t <= batch.termination_index(i); ++t) {
      const double qv = q(i, t), vn = v_next(i, t), m = next_mask(i, t);
      if (!std::isfinite(qv) || !std::isfinite(vn) || !std::isfinite(m))
        F1OPE_THROW(ConfigError, "ope.E202", "DR: non-finite q / v_next / mask at trajectory ", i, ", step ", t, " (",
                    qv, ", ", vn, ", ", m, ")");
      out.rewards(i, t) = batch.rewards(i, t) + batch.gamma * m * vn - qv;  // Eq. 4.25
    }
  return out;
}

std::string to_string_dr(is::Method m) { return "dr-" + is::to_string(m); }

is::Method parse_dr_method(const std::string& name) {
  if (name.rfind("dr-", 0) != 0)
    F1OPE_THROW(ConfigError, "ope.E203", "DR method '", name, "': expected dr-<is method>, e.g. dr-tpdwis");
  try {
    return is::parse_method(name.substr(3));
  } catch (const ConfigError& e) {
    F1OPE_THROW(ConfigError, "ope.E203", "DR method '", name, "': ", e.what());
  }
}

std::optional<double> dr_group_value(const TrajectoryBatch& transformed, const Eigen::Ref<const VectorXd>& v0,
                                     const RowSet& group, const DrOptions& options) {
  if (v0.size() != transformed.size())
    F1OPE_THROW(ShapeError, "ope.E201", "DR: v0 has ", v0.size(), " entries, batch ", transformed.size());
  if (group.empty()) return std::nullopt;
  const is::EstimateResult r = is::estimate(options.method, transformed.subset(group), options.is_options);
  if (r.status == is::Status::kEmpty || r.status == is::Status::kZeroWeight) return std::nullopt;
  double base = 0.0;
  for (Index i : group) base += v0(i);
  return r.value + base / static_cast<double>(group.size());  // Eq. 4.26
}

DrEstimate estimate_dr_from_values(const TrajectoryBatch& batch, const Eigen::Ref<const MatrixXd>& q,
                                   const Eigen::Ref<const MatrixXd>& v_next, const Eigen::Ref<const MatrixXd>& next_mask,
                                   const Eigen::Ref<const VectorXd>& v0, const std::vector<RowSet>& groups,
                                   const DrOptions& options) {
  if (v0.size() != batch.size())
    F1OPE_THROW(ShapeError, "ope.E201", "DR: v0 has ", v0.size(), " entries, batch ", batch.size());
  if (!v0.allFinite()) F1OPE_THROW(ConfigError, "ope.E202", "DR: non-finite initial-state value");
  DrEstimate est;
  const MatrixXd ones = MatrixXd::Ones(batch.size(), batch.horizon());
  if (options.mask_next_value) {
    est.transformed = transform_rewards(batch, q, v_next, next_mask);
  } else {
    check_nh(batch, next_mask, "next_mask");
    est.transformed = transform_rewards(batch, q, v_next, ones);
  }
  est.q = q;
  est.v_next = v_next;
  est.v0 = v0;
  const std::vector<RowSet> g = all_rows_if_empty(groups, batch.size());
  for (const RowSet& rs : g)
    for (Index i : rs)
      if (i < 0 || i >= batch.size())
        F1OPE_THROW(ShapeError, "ope.E201", "DR: group row ", i, " outside [0, ", batch.size(), ")");
  est.average = average_over_starts(g, [&](const RowSet& rs) { return dr_group_value(est.transformed, v0, rs, options); });
  est.value = est.average.value;
  return est;
}

BootstrapResult bootstrap_dr(const DrEstimate& est, const std::vector<RowSet>& groups, const DrOptions& options,
                             const BootstrapOptions& boot) {
  const Index n = est.transformed.size();
  if (est.v0.size() != n)
    F1OPE_THROW(ShapeError, "ope.E201", "DR bootstrap: v0 has ", est.v0.size(), " entries, batch ", n);
  const std::vector<RowSet> g = all_rows_if_empty(groups, n);
  for (const RowSet& rs : g)
    for (Index i : rs)
      if (i < 0 || i >= n) F1OPE_THROW(ShapeError, "ope.E201", "DR bootstrap: group row ", i, " outside [0, ", n, ")");
  BootstrapOptions o = boot;
  o.seed = fqe::bootstrap_seed(boot.seed);
  return bootstrap_over_starts(
      g, [&](const RowSet& rows) { return dr_group_value(est.transformed, est.v0, rows, options); }, o);
}

DrEstimate estimate_dr(const fqe::FqeModel& model, const TrajectoryBatch& batch, const fqe::TransitionSet& transitions,
                       const fqe::ActionSampler& next_sampler, const fqe::ActionSampler& initial_sampler,
                       const std::vector<RowSet>& groups, const DrOptions& options) {
  batch.validate();
  transitions.validate("DR transitions");
  if (options.n_next_actions < 1 || options.n_initial_actions < 1)
    F1OPE_THROW(ConfigError, "ope.E202", "DR: n_next_actions = ", options.n_next_actions, ", n_initial_actions = ",
                options.n_initial_actions, ": both must be >= 1");
  if (!next_sampler || !initial_sampler) F1OPE_THROW(ConfigError, "ope.E202", "DR: missing action sampler");
  const Index n = batch.size(), H = batch.horizon();
  Index total = 0;
  for (Index i = 0; i < n; ++i) total += batch.termination_index(i) + 1;
  if (transitions.size() != total)
    F1OPE_THROW(ShapeError, "ope.E201", "DR: ", transitions.size(), " transitions, but the batch's trajectories have ",
                total, " steps");
  if (transitions.state_dim() != model.state_dim() || transitions.action_dim() != model.action_dim())
    F1OPE_THROW(ShapeError, "ope.E201", "DR: transitions have ", transitions.state_dim(), " state / ",
                transitions.action_dim(), " action dims, the model ", model.state_dim(), " / ", model.action_dim());
  // Row of (i, t) in the flat transition arrays.
  Eigen::VectorXi first(n);
  {
    Index r = 0;
    for (Index i = 0; i < n; ++i) {
      first(i) = static_cast<int>(r);
      for (int t = 0; t <= batch.termination_index(i); ++t, ++r)
        if (std::abs(static_cast<double>(transitions.rewards(r)) - batch.rewards(i, t)) >
            1e-5 * (1.0 + std::abs(batch.rewards(i, t))))
          F1OPE_THROW(ConfigError, "ope.E204", "DR: transitions.rewards(", r, ") = ", transitions.rewards(r),
                      " differs from the batch reward ", batch.rewards(i, t), " of trajectory ", i, ", step ", t,
                      " (transitions not in trajectory order?)");
    }
  }
  // Q(s_t, a_t) at the logged actions.
  const Eigen::VectorXf q_flat = model.q_values(transitions.states, transitions.actions);
  // V(s_{t+1}) = mean of Q over N sampled target actions (Eq. 4.25).
  Eigen::VectorXd v_flat = Eigen::VectorXd::Zero(total);
  Eigen::MatrixXf a(transitions.action_dim(), total);
  for (int k = 0; k < options.n_next_actions; ++k) {
    a.setConstant(std::numeric_limits<float>::quiet_NaN());
    next_sampler(derive_seed(options.seed, 0, static_cast<std::uint64_t>(k)), a);
    if (!a.allFinite()) F1OPE_THROW(EstimationError, "ope.E205", "DR: next-action sampler left non-finite actions");
    v_flat += model.q_values(transitions.next_states, a).cast<double>();
  }
  v_flat /= static_cast<double>(options.n_next_actions);
  // V(s_0) of each behaviour trajectory over 20 sampled actions (Eq. 4.26).
  Eigen::MatrixXf s0(transitions.state_dim(), n);
  for (Index i = 0; i < n; ++i) s0.col(i) = transitions.states.col(first(i));
  VectorXd v0 = VectorXd::Zero(n);
  Eigen::MatrixXf a0(transitions.action_dim(), n);
  for (int k = 0; k < options.n_initial_actions; ++k) {
    a0.setConstant(std::numeric_limits<float>::quiet_NaN());
    initial_sampler(derive_seed(options.seed, 1, static_cast<std::uint64_t>(k)), a0);
    if (!a0.allFinite()) F1OPE_THROW(EstimationError, "ope.E205", "DR: initial-action sampler left non-finite actions");
    v0 += model.q_values(s0, a0).cast<double>();
  }
  v0 /= static_cast<double>(options.n_initial_actions);
  MatrixXd q = MatrixXd::Zero(n, H), vn = MatrixXd::Zero(n, H), mask = MatrixXd::Zero(n, H);
  for (Index i = 0; i < n; ++i)
    for (int t = 0; t <= batch.termination_index(i); ++t) {
      const Index r = first(i) + t;
      q(i, t) = q_flat(r);
      vn(i, t) = v_flat(r);
      mask(i, t) = transitions.mask(r);
    }
  return estimate_dr_from_values(batch, q, vn, mask, v0, groups, options);
}

}  // namespace f1ope::ope::dr
