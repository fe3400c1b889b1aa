// Doubly robust OPE (§4.4; Thomas & Brunskill 2016, arXiv:1604.00923; thesis_code_differences.md §10):
// the per-step rewards are replaced by their temporal-difference corrections under a Q model
//   r^_t = r_t + gamma V(s_{t+1}) - Q(s_t, a_t),   V(s') = (1/N) sum_k Q(s', a'_k), a'_k ~ pi(s')
// (Eq. 4.25, N = 5), any IS estimator of ope/is/estimators.hpp is applied to r^, and the mean
// initial-state value of the matched behaviour trajectories is added (Eq. 4.26, 20 actions):
//   V_DR(e) = V^_IS(G(e); r^) + (1/|G(e)|) sum_{tau in G(e)} V(s_0^tau),
// and the agent estimate is the mean of V_DR(e) over the evaluation starts e (§4.3.6).
// Unlike the thesis code, every transition is transformed (no chunking remainder left at Q = 0).
// The next-state value is multiplied by the transition's bootstrap mask m_t = 1 - d_t, the same
// mask FQE is trained with, so with a Q that satisfies the Bellman equation the corrections
// telescope exactly (the thesis code evaluates V at a self-loop s_{T+1} = s_T instead;
// DrOptions::mask_next_value = false reproduces that).
#pragma once

#include <Eigen/Core>

#include <cstdint>
#include <string>
#include <vector>

#include "f1ope/ope/fqe/fqe.hpp"
#include "f1ope/ope/is/estimators.hpp"
#include "f1ope/ope/start_groups.hpp"
#include "f1ope/ope/trajectory_batch.hpp"

namespace f1ope::ope::dr {

/// Reward transform of Eq. 4.25 in the TrajectoryBatch layout (n x H, column-major):
///   out.rewards(i, t) = r(i, t) + gamma * next_mask(i, t) * v_next(i, t) - q(i, t)  for t <= T(i),
///   0 after T(i); log_ratio, termination_index and gamma are copied from `batch`.
/// q = Q(s_t, a_t), v_next = V(s_{t+1}), next_mask = m_t (1 - d_t). Throws ShapeError (ope.E201)
/// on a shape mismatch, ConfigError (ope.E202) on a non-finite q / v_next / mask at a valid step,
/// and the batch's own validation errors.
TrajectoryBatch transform_rewards(const TrajectoryBatch& batch, const Eigen::Ref<const Eigen::MatrixXd>& q,
                                  const Eigen::Ref<const Eigen::MatrixXd>& v_next,
                                  const Eigen::Ref<const Eigen::MatrixXd>& next_mask);

struct DrOptions {
  is::Method method = is::Method::kTpdwis;  ///< the IS estimator applied to r^
  is::Options is_options{};
  int n_next_actions = 5;      ///< N of Eq. 4.25
  int n_initial_actions = 20;  ///< actions per initial state, Eq. 4.26
  bool mask_next_value = true; ///< false: thesis code (V at the self-loop next state, unmasked)
  std::uint64_t seed = 0;      ///< action-sampling seed
};

/// "dr-is", "dr-pdis", ... (= "dr-" + is::to_string(m)).
std::string to_string_dr(is::Method m);
/// Inverse; throws ConfigError (ope.E203) on a name without the "dr-" prefix or an unknown method.
is::Method parse_dr_method(const std::string& name);

/// Eq. 4.26 per start group: V_DR(G) = IS(G; r^) + mean_{tau in G} v0(tau). Returns nullopt when
/// the IS part is undefined (status kEmpty / kZeroWeight). `transformed` holds the r^ batch of
/// all behaviour trajectories; v0 (n) the per-trajectory initial-state values.
std::optional<double> dr_group_value(const TrajectoryBatch& transformed, const Eigen::Ref<const Eigen::VectorXd>& v0,
                                     const RowSet& group, const DrOptions& options);

struct DrEstimate {
  double value = 0.0;             ///< mean over evaluation starts of V_DR(e)
  StartAverage average;           ///< used / excluded starts
  TrajectoryBatch transformed;    ///< the r^ batch (for diagnostics / bootstrap)
  Eigen::VectorXd v0;             ///< n, initial-state values V(s_0^tau) (20-action means)
  Eigen::MatrixXd q;              ///< n x H, Q(s_t, a_t)
  Eigen::MatrixXd v_next;         ///< n x H, V(s_{t+1}) (before masking)
};

/// Full DR estimate with an FQE model.
///  - batch: n behaviour trajectories (log-ratios of the target agent, rewards, T, gamma).
///  - transitions: their N = sum_i (T(i) + 1) transitions stored back to back in trajectory order
///    (trajectory i covers rows [sum_{k<i} (T(k)+1), ...)); transitions.rewards must equal the
///    batch's rewards at t <= T (checked, ope.E204); mask = 1 - d.
///  - next_sampler(seed, out Da x N): target actions at the N next states (recorded next scans, §10),
///    like initial_sampler in the model's action space (F1TENTH: fqe::make_agent_sampler with the
///    model file's features);
///  - initial_sampler(seed, out Da x n): target actions at the n trajectories' first states
///    (transitions.states at each trajectory's first row).
///  - groups: start groups (ope::group_by_start); empty = one group of all trajectories.
/// Draw k of the next actions uses seed derive_seed(options.seed, 0, k), draw k of the initial
/// actions derive_seed(options.seed, 1, k). Throws ShapeError (ope.E201) / ConfigError (ope.E202).
DrEstimate estimate_dr(const fqe::FqeModel& model, const TrajectoryBatch& batch,
                       const fqe::TransitionSet& transitions, const fqe::ActionSampler& next_sampler,
                       const fqe::ActionSampler& initial_sampler, const std::vector<RowSet>& groups,
                       const DrOptions& options = {});

/// Percentile bootstrap CI of a DR estimate over the behaviour trajectories of its IS part: resample
/// b redraws every start group G(e) with replacement (|G(e)| draws from Rng(derive_seed(
/// fqe::bootstrap_seed(boot.seed), b, e)), ope::bootstrap_resample) and recomputes the mean over
/// starts of dr_group_value (Eq. 4.26) on est.transformed and est.v0, i.e. the resampled
/// trajectories carry their corrected rewards and initial values; the Q model and the sampled
/// actions are held fixed. `groups` and `options` must be the ones of the estimate (empty groups =
/// one group of all trajectories); boot.seed = the estimate's options.seed (the resamples use a
/// stream no action draw uses, ope/fqe/bootstrap.hpp). Resamples without a defined per-start
/// value are dropped (BootstrapResult::n_failed). The same resampling code as the IS family
/// (ope::bootstrap_over_starts): parallel, bit-identical for any thread count. Throws ConfigError
/// (ope.E025) on bad options, EstimationError (ope.E024 / E026), ShapeError (ope.E201).
BootstrapResult bootstrap_dr(const DrEstimate& est, const std::vector<RowSet>& groups, const DrOptions& options,
                             const BootstrapOptions& boot);

/// Same with precomputed Q(s_t, a_t) (n x H), V(s_{t+1}) (n x H) and V(s_0) (n) — e.g. an exact
/// Q of a synthetic MDP. next_mask: n x H masks m_t (ignored when !options.mask_next_value).
DrEstimate estimate_dr_from_values(const TrajectoryBatch& batch, const Eigen::Ref<const Eigen::MatrixXd>& q,
                                   const Eigen::Ref<const Eigen::MatrixXd>& v_next,
                                   const Eigen::Ref<const Eigen::MatrixXd>& next_mask,
                                   const Eigen::Ref<const Eigen::VectorXd>& v0, const std::vector<RowSet>& groups,
                                   const DrOptions& options = {});

}  // namespace f1ope::ope::dr
