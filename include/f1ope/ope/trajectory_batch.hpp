// The trajectory batch every OPE estimator family consumes (IS, MB, FQE, DR): n logged behaviour
// trajectories padded to a common horizon H, with per-step log importance ratios, per-step rewards
// and the termination index of each trajectory.
//
// Conventions (thesis_code_differences.md §9.1 and Decisions):
//  - Steps are 0-based, t = 0..H-1; the discount of step t is gamma^t (the thesis's gamma^{t-1}
//    with 1-based t).
//  - termination_index(i) = T(i) = LAST valid step of trajectory i, inclusive ("terminations are
//    inclusive"); a truncated trajectory of length L has T = L-1. Length = T + 1.
//  - log_ratio(i, t) = log pi_target(a_t|s_t) - log pi_behaviour(a_t|s_t) (Eq. 2.9 in log space).
//    Values at t > T are padding and are IGNORED by every estimator; each estimator applies its
//    own documented fill (ope/is/estimators.hpp). -inf is allowed (zero target probability).
//  - rewards(i, t) = r_t of trajectory i; values at t > T are ignored (treated as 0).
//  - Both matrices are column-major (Eigen default), so column t (all trajectories at step t) is
//    contiguous: the per-decision estimators sweep over t.
#pragma once

#include <Eigen/Core>
#include <optional>
#include <vector>

namespace f1ope::ope {

/// Per-dimension clipping of log-probabilities before summing over the action dimensions (the
/// thesis code's [-7, 2], "as in DOPE"; thesis_code_differences.md, Decisions: off by default).
struct LogProbClip {
  double lo = -7.0;
  double hi = 2.0;
};

/// n trajectories x H steps (see file comment for all conventions).
struct TrajectoryBatch {
  Eigen::MatrixXd log_ratio;          ///< n x H, log pi_t - log pi_b per step (nats)
  Eigen::MatrixXd rewards;            ///< n x H, per-step reward r_t
  Eigen::VectorXi termination_index;  ///< n, last valid step T (inclusive), 0 <= T < H
  double gamma = 0.99;                ///< discount factor in (0, 1]

  Eigen::Index size() const { return termination_index.size(); }
  Eigen::Index horizon() const { return log_ratio.cols(); }
  /// Largest termination index (-1 for an empty batch).
  int max_termination() const { return size() == 0 ? -1 : termination_index.maxCoeff(); }

  /// Throws ShapeError (ope.E001) on inconsistent shapes, ConfigError (ope.E002) on a gamma outside
  /// (0, 1] or a termination index outside [0, H), ConfigError (ope.E003) on a NaN/+inf log-ratio
  /// or a non-finite reward at a valid step (t <= T).
  void validate() const;

  /// Copy of the rows `rows` (duplicates allowed, e.g. bootstrap resamples), same H and gamma.
  TrajectoryBatch subset(const std::vector<Eigen::Index>& rows) const;
};

/// Builds a batch from flattened transitions. Episodes are stored back to back: episode e covers
/// rows [offset_e, offset_e + lengths(e)) of the N-row inputs (offsets = prefix sums of lengths).
///  - target_log_prob, behaviour_log_prob: N x D per-dimension log densities (D = 2 for
///    [steer, speed]); per step log pi = sum over dims (after clipping each dim to [lo, hi] if
///    `clip` is set, as the thesis code does).
///  - rewards: N per-step rewards.
///  - lengths: episode lengths (>= 1); T = length - 1.
///  - horizon: H; 0 = max length. Padding (t > T) is log_ratio 0, reward 0.
/// Throws ShapeError (ope.E004) when sum(lengths) != N or columns differ, ConfigError (ope.E005)
/// on a length < 1 or > horizon, on NaN log-probs or on clip.lo > clip.hi.
TrajectoryBatch build_trajectory_batch(const Eigen::Ref<const Eigen::MatrixXd>& target_log_prob,
                                       const Eigen::Ref<const Eigen::MatrixXd>& behaviour_log_prob,
                                       const Eigen::Ref<const Eigen::VectorXd>& rewards,
                                       const Eigen::Ref<const Eigen::VectorXi>& lengths, double gamma,
                                       const std::optional<LogProbClip>& clip = std::nullopt,
                                       Eigen::Index horizon = 0);

}  // namespace f1ope::ope
