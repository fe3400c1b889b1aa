// The data-collection protocol of thesis §3.3 (thesis_code_differences.md §1.6), run in any world:
//   1. approach: the car is placed `approach_distance_m` before start point K on the centerline
//      and driven there by a deterministic centerline Pure Pursuit at 0.9 m/s (on the observed
//      pose, as the car's resetting PP does) until its centerline arc length reaches start K;
//   2. hold: 0.5 m/s and neutral steering for `hold_steps` agent steps (1 s = 20 steps; the car's
//      node uses 21 + 4);
//   3. record: the agent is engaged with previous targets (0.0 rad, 0.5 m/s); every 20 Hz step is
//      logged (observation, sampled delta, absolute command, per-dim log-probs, timestamps, true
//      pose) until the Eq. 3.5 safety cone fires on the observed scan, the body hits the map,
//      the operator intervenes, or the step limit (250) truncates the episode.
// The terminal row is logged with the action the agent sampled there (it is never emitted: the
// car brakes), so every row has a log-prob for importance sampling.
// Determinism: an episode depends only on (world config, track, agent, start, seed); run_episodes
// runs OpenMP over episodes with one world per thread, bit-identical for any thread count.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "f1ope/agents/delta_action.hpp"
#include "f1ope/agents/stochastic_agent.hpp"
#include "f1ope/data/episode.hpp"
#include "f1ope/map/track.hpp"
#include "f1ope/sim/world.hpp"

namespace f1ope::data {

struct CollectionOptions {
  int num_start_points = 10;        ///< start points along the centerline (§3.3)
  double approach_distance_m = 2.0; ///< [m] placed this far before the start point (> 0)
  double approach_speed = 0.9;      ///< [m/s] resetting Pure Pursuit speed (thesis_code_differences.md §1.6)
  double approach_lookahead_m = 0.8;///< [m] its lookahead
  double approach_tolerance_m = 0.05; ///< [m] start reached when within this arc length of it (or past)
  int max_approach_steps = 400;     ///< give up (EstimationError) after this many steps
  int hold_steps = 20;              ///< 1 s at 0.5 m/s, neutral steering
  double hold_speed = 0.5;          ///< [m/s]
  int max_steps = 0;                ///< recorded steps before truncation; 0 = the world's max_steps
  double speed_command_min = agents::kSpeedCommandMin;  ///< the car wrapper clips the speed command to [0.5, 7.0]
  double speed_command_max = agents::kSpeedCommandMax;
  /// Range checks; on failure writes "CollectionOptions::<field> = <v>: <constraint>".
  [[nodiscard]] bool validate(std::string* error) const;
};

/// Runs one episode from start point `start` (0..num_start_points-1) with per-episode `seed`
/// (world noise: derive_seed(seed, 0); agent noise: derive_seed(seed, 1)). Throws ConfigError
/// data.E601 for a bad start index/options, EstimationError data.E602 if the approach or hold
/// phase collides or does not reach the start point.
EpisodeLog run_episode(sim::World& world, const agents::StochasticAgent& agent, int start, std::uint64_t seed,
                       const CollectionOptions& options = {});

/// One episode request of a batch.
struct EpisodeRequest {
  int start = 0;
  std::uint64_t seed = 0;
};

/// Runs the requests in parallel (OpenMP over episodes, one world per thread built from cfg and
/// track); result i belongs to request i. `threads` <= 0: OpenMP default. Errors of any episode
/// are rethrown after the loop (the first by request index).
std::vector<EpisodeLog> run_episodes(const sim::WorldConfig& cfg, std::shared_ptr<const map::TrackMap> track,
                                     const agents::StochasticAgent& agent, const std::vector<EpisodeRequest>& requests,
                                     const CollectionOptions& options = {}, int threads = 0);

/// One episode of a batch of several agents.
struct EpisodeJob {
  const agents::StochasticAgent* agent = nullptr;
  int start = 0;
  std::uint64_t seed = 0;
};
/// Runs the jobs in parallel as run_episodes (one world per thread; result i belongs to job i,
/// bit-identical for any thread count); `on_done` (thread-safe, may be empty) after each episode.
std::vector<EpisodeLog> run_episode_jobs(const sim::WorldConfig& cfg, std::shared_ptr<const map::TrackMap> track,
                                         const std::vector<EpisodeJob>& jobs, const CollectionOptions& options = {},
                                         int threads = 0, const std::function<void()>& on_done = {});

/// Driving diagnostics of one episode (for the sim-vs-real comparisons of the README).
struct EpisodeStats {
  double duration_s = 0.0;              ///< length / 20 Hz
  double steer_sign_changes_per_s = 0;  ///< sign changes of the absolute steering command per second
  /// Steering reversal rate (driver-behaviour metric, e.g. McDonald & Hoffman 1980): reversals of
  /// the steering command's direction by at least `reversal_gap_rad` (0.05 rad), per second.
  double steer_reversals_per_s = 0;
  double steer_rate_rms = 0.0;          ///< [rad/s] RMS of (steer_t - steer_{t-1}) / period (oscillation energy)
  double lateral_error_rms_m = 0.0;     ///< RMS signed offset of the TRUE pose from `reference`
  double mean_speed = 0.0;              ///< [m/s] mean absolute speed command
  double progress_m = 0.0;              ///< [m] arc length travelled along `reference` (true pose, unwrapped)
  double mean_true_speed = 0.0;         ///< [m/s] true path length / duration (from the true poses)
  /// Localisation: position error |observed (x, y) - true (x, y)| per step (0 in `sim`).
  double pose_error_rms_m = 0.0;
  double pose_error_max_m = 0.0;
  int pose_error_steps_over = 0;        ///< steps with error > pose_error_threshold_m
};
/// Diagnostics of a log against a reference line (the raceline a PP follows, or the centerline).
/// agent_period_s is the step period (0.05 s).
EpisodeStats episode_stats(const EpisodeLog& log, const map::Track& reference, double agent_period_s = 0.05,
                           double reversal_gap_rad = 0.05, double pose_error_threshold_m = 0.3);

/// Aggregate of many episodes of one agent in one world (the sim-to-real figures of
/// docs/worlds.md; `f1ope_cli rollout --episodes N --summary`). Per-episode rates and RMS values
/// are averaged over episodes; the localisation figures are pooled over all steps.
struct RolloutSummary {
  int episodes = 0, terminated = 0, cone = 0, collision = 0, intervention = 0;
  double mean_length = 0.0;             ///< [steps]
  double steer_sign_changes_per_s = 0.0, steer_reversals_per_s = 0.0, steer_rate_rms = 0.0;
  double lateral_error_rms_m = 0.0, mean_speed = 0.0, mean_true_speed = 0.0, progress_m = 0.0;
  double pose_error_rms_m = 0.0;        ///< sqrt(mean over all steps of the squared position error)
  double pose_error_max_m = 0.0;
  double pose_error_frac_over = 0.0;    ///< fraction of all steps with error > the threshold
};
RolloutSummary summarize_episodes(const std::vector<EpisodeLog>& logs, const map::Track& reference,
                                  double agent_period_s = 0.05, double reversal_gap_rad = 0.05,
                                  double pose_error_threshold_m = 0.3);
/// Episode requests 0..n-1: start point i % num_start_points, seed derive_seed(seed, i).
std::vector<EpisodeRequest> round_robin_requests(int n, std::uint64_t seed, int num_start_points = 10);

/// CSV of a log: one row per step, header
/// t,x,y,theta,vx,vy,omega,prev_steer,prev_speed,d_steer,d_speed,steer,speed,logp_steer,logp_speed,
/// t_state,t_action,true_x,true_y,true_theta,ray0..ray53, then a final comment line
/// "# end=<truncated|cone|collision|intervention> start=<K> agent=<name>". Written atomically.
void write_episode_csv(const EpisodeLog& log, const std::string& path);
/// "truncated", "cone", "collision", "intervention".
const char* episode_end_name(EpisodeEnd end);

}  // namespace f1ope::data
