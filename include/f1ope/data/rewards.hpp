// The four rewards of thesis §3.1.2, computed offline from logged states (thesis_code_differences.md §4,
// its Decisions where text and code differ). Pure functions over per-step arrays of one
// trajectory, plus compute_rewards (one trajectory, from a Track) and compute_dataset_rewards
// (every trajectory of a Dataset, OpenMP over trajectories, bit-identical for any thread count).
//
// Index conventions: arrays have one entry per logged step t = 0..n-1; r_t is the reward of the
// transition (s_t, a_t, s_{t+1}). The termination index T of a trajectory is its last step
// (thesis_code_differences.md §4.3) and r_t = 0 for t >= T ("reward 0 at the termination step": no s_{T+1};
// Eq. 3.3 lifetime = 1 - T_t). For truncated trajectories the same convention is the default,
// matching the ground truth of thesis_code_differences.md §4.4 (lifetime of a never-crashing 250-step
// trajectory = sum_{t<249} 0.99^t = 91.81); RewardOptions::truncated_last_step_reward keeps the
// ordinary reward at the last step of a truncated trajectory (the §4.5 relabelling convention).
#pragma once

#include <Eigen/Core>
#include <string>

#include "f1ope/data/dataset.hpp"
#include "f1ope/map/track.hpp"

namespace f1ope::data {

struct RewardOptions {
  double progress_scale = 100.0;        ///< C_p of Eq. 3.1
  bool progress_clip_negative = false;  ///< max(0, .) on progress steps (thesis code; Decisions: off)
  double seam_threshold = 0.5;          ///< |delta progress| above this is a start/finish crossing
  int num_checkpoints = 10;             ///< checkpoints per lap (Eq. 3.2), at progress k / num_checkpoints
  double checkpoint_reward = 10.0;      ///< C_c of Eq. 3.2
  double lifetime_reward = 1.0;         ///< Eq. 3.3 per surviving step
  double steer_max = 0.4189;            ///< [rad] steer_max of Eq. 3.4 (thesis_code_differences.md §4.2)
  double window_forward_m = 20.0;       ///< [m] forward search window of the sequential projection
  double window_back_m = 1.0;           ///< [m] backward part of the window (reversing cars)
  /// [m] compute_rewards / compute_dataset_rewards project onto the centerline resampled at this
  /// spacing when it is denser (thesis_code_differences.md §4.1 resamples at 0.1 m): 10x fewer segments
  /// per window on a 0.01 m line; the foot point of a point d off the line moves by at most about
  /// d / R * spacing / 2 of arc (a few mm), and progress returns telescope, so errors do not
  /// accumulate. 0 = always use the track as is.
  double projection_spacing_m = 0.1;
  bool truncated_last_step_reward = false;  ///< see file comment

  /// Checks ranges; on failure writes "RewardOptions::<field> = <v>: <constraint>" to *error.
  [[nodiscard]] bool validate(std::string* error) const;
};

/// Sequential centerline progress of a trajectory (thesis_code_differences.md §4.1): global projection at
/// the first pose, then each next pose projected only onto the segments from window_back_m behind
/// to window_forward_m ahead of the previous foot segment. x, y: n world positions [m]. Returns n
/// values in [0, 1). ShapeError (data.E201) if x and y differ in size.
Eigen::VectorXd trajectory_progress(const map::Track& track, const Eigen::Ref<const Eigen::VectorXd>& x,
                                    const Eigen::Ref<const Eigen::VectorXd>& y, const RewardOptions& options = {});

/// Unwraps progress in [0, 1) into a continuous value (laps added): a step below -threshold
/// crossed the seam forward (+1), a step above +threshold crossed it backward (-1).
Eigen::VectorXd unwrap_progress(const Eigen::Ref<const Eigen::VectorXd>& progress, double threshold = 0.5);

/// Eq. 3.1: r_t = C_p (p_{t+1} - p_t), the step unwrapped across the seam; r_{n-1} = 0 (no next
/// state). Negative steps are kept unless progress_clip_negative. Not termination-masked.
Eigen::VectorXd progress_reward(const Eigen::Ref<const Eigen::VectorXd>& progress, const RewardOptions& options = {});

/// Eq. 3.2: with u = unwrap_progress(progress), checkpoint k sits at u = k / K for every integer
/// k (K per lap, so lap l's checkpoint i is k = K l + i). Checkpoints at or behind u_0 count as
/// already reached. r_t = C_c x (number of checkpoints first exceeded at step t, i.e. u_t > k / K
/// and u_s <= k / K for all s < t). A checkpoint crossed again in the same lap (after reversing)
/// pays nothing; the same checkpoint in the next lap is a new one and pays again. Not masked.
Eigen::VectorXd checkpoint_reward(const Eigen::Ref<const Eigen::VectorXd>& progress, const RewardOptions& options = {});

/// Eq. 3.3 before masking: lifetime_reward at every step.
Eigen::VectorXd lifetime_reward(Eigen::Index n, const RewardOptions& options = {});

/// Eq. 3.4: r_t = 1 - (|steer_t| / steer_max)^2, steer_t = the absolute steering command issued
/// at t [rad] (thesis_code_differences.md §4.2). Not clipped: |steer| > steer_max gives r < 0.
Eigen::VectorXd min_action_reward(const Eigen::Ref<const Eigen::VectorXd>& steer_abs, const RewardOptions& options = {});

/// Sets r_t = 0 for t >= termination (no-op when termination >= r.size()).
void apply_termination(Eigen::Ref<Eigen::VectorXd> r, Eigen::Index termination);

/// The track compute_rewards projects onto: `track` itself, or track.resampled(spacing) when its
/// mean point spacing is below options.projection_spacing_m.
map::Track projection_track(const map::Track& track, const RewardOptions& options = {});

/// All four rewards of one trajectory, termination-masked at `termination` (r_t = 0 for t >=
/// termination; pass n to mask nothing). x, y [m]: logged positions; steer_abs [rad]: absolute
/// steering command issued at each step. ShapeError (data.E201) on size mismatch, ConfigError
/// (data.E202) on invalid options.
RewardColumns compute_rewards(const map::Track& track, const Eigen::Ref<const Eigen::VectorXd>& x,
                              const Eigen::Ref<const Eigen::VectorXd>& y,
                              const Eigen::Ref<const Eigen::VectorXd>& steer_abs, Eigen::Index termination,
                              const RewardOptions& options = {});

/// Fills ds.rewards for every trajectory from the logged observation poses (obs.x, obs.y) and
/// the absolute steering commands (actions_absolute column 0). Termination index: the last step
/// (truncated trajectories: no masking if options.truncated_last_step_reward).
void compute_dataset_rewards(Dataset& ds, const map::Track& track, const RewardOptions& options = {});

/// Discounted return sum_t gamma^t r_t (gamma^0 at t = 0).
double discounted_return(const Eigen::Ref<const Eigen::VectorXd>& rewards, double gamma = kDefaultGamma);

}  // namespace f1ope::data
