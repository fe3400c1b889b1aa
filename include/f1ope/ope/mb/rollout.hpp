// Model-based OPE rollouts (thesis §4.1.6; thesis_code_differences.md §7.6): from each recorded initial
// state of a target agent's evaluation trajectories, one rollout with the stochastic target agent
// in the loop at 20 Hz for up to `horizon` (250) steps. Each step t, for every live rollout:
//   observation o_t (Table 3.1): pose (x, y, theta = atan2(sin, cos) wrapped to [0, 2pi)) and
//     velocities from the predicted state, previous absolute command, timestep t, and the 54
//     normalised rays ray-cast from the predicted pose on the map (O(x, y, theta) of §4.1.3, no
//     noise; map::cast_preprocessed);
//   delta ~ pi_target(. | o_t); absolute a_t = prev + delta (speed clamped to [speed_min,
//     speed_max] as the car wrapper / data collection does);
//   Eq. 3.5 on the cast rays: if flagged, T = t and the rollout ends (a_t is recorded, not applied);
//   else s_{t+1} = model(s_t, a_t) unless t = horizon - 1 (truncation, T = horizon - 1).
// Rewards: data::compute_rewards on the rollout's (x, y, steer) with termination T, i.e. the ground
// truth's convention (r_t = 0 for t >= T, also at the last step of a truncated rollout; the thesis
// code instead keeps r_249 of non-terminating rollouts, §7.6). Estimate = mean over rollouts of
// sum_t gamma^t r_t; std with ddof 0 (as the GT files).
// Batching: starts are processed in chunks of `batch_size`; per chunk and step there is exactly one
// call of the step function on all live rollouts (7 x m states, 2 x m actions), which for a
// DynamicsModel evaluates every ensemble member and averages. Determinism: rollout i samples from
// Rng(derive_seed(seed, i)) only; ray casting, sampling and reward computation are OpenMP over
// rows with per-row work, so results are bit-identical for any thread count (given a step function
// that is, as DynamicsModel::predict). Rollouts depend on batch_size only through the float
// rounding of the batched model products.
#pragma once

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "f1ope/agents/delta_action.hpp"
#include "f1ope/agents/stochastic_agent.hpp"
#include "f1ope/data/dataset.hpp"
#include "f1ope/data/rewards.hpp"
#include "f1ope/map/lidar.hpp"
#include "f1ope/map/track_map.hpp"
#include "f1ope/ope/mb/dynamics_model.hpp"
#include "f1ope/sim/termination.hpp"
#include "f1ope/sim/world_config.hpp"

namespace f1ope::ope::mb {

/// Batched one-step dynamics in world units: (states 7 x m, absolute actions 2 x m [steer rad,
/// speed m/s]) -> next states 7 x m (column-major, Table 4.2 order). Must be callable from one
/// thread at a time; may use OpenMP inside.
using StepFunction =
    std::function<Eigen::MatrixXf(const Eigen::MatrixXf& states, const Eigen::MatrixXf& actions)>;

/// The step function of a trained model (ensemble mean prediction). Keeps a reference: `model`
/// must outlive the returned function.
StepFunction model_step(const DynamicsModel& model);

/// Initial conditions of a batch of rollouts.
struct RolloutStarts {
  Eigen::MatrixXf states;             ///< 7 x n, world units (Table 4.2 order)
  Eigen::MatrixXd prev_actions;       ///< 2 x n, previous absolute command [steer rad, speed m/s]
  std::vector<Eigen::Index> source;   ///< n: dataset trajectory number of each start (or -1)
  Eigen::Index size() const { return states.cols(); }
};

/// Row 0 (recorded initial state and previous command) of every trajectory of `agent` in `ds`, in
/// trajectory order. ConfigError (data.E405) if the agent is unknown, EstimationError (ope.E132)
/// if it has no trajectory.
RolloutStarts rollout_starts(const data::Dataset& ds, const std::string& agent);

struct RolloutOptions {
  int horizon = 250;             ///< max states per rollout (Eq. 3.5 truncation)
  int batch_size = 256;          ///< rollouts per chunk (thesis_code_differences.md §7.6)
  std::uint64_t seed = 0;        ///< rollout i: Rng(derive_seed(seed, i))
  double gamma = data::kDefaultGamma;
  double speed_min = agents::kSpeedCommandMin;  ///< [m/s] clamp of the absolute speed command (car wrapper)
  double speed_max = agents::kSpeedCommandMax;  ///< [m/s]
  sim::ConeConfig cone{};        ///< Eq. 3.5
  map::LidarConfig lidar = sim::WorldConfig::default_lidar();  ///< beams the 54 rays come from
  data::RewardOptions reward{};
  int threads = 0;               ///< OpenMP threads (0 = default); never changes results
  /// Range checks; on failure writes "RolloutOptions::<field> = <v>: <constraint>".
  [[nodiscard]] bool validate(std::string* error) const;
  /// Takes the lidar beams and the Eq. 3.5 cone of a world (the car the rollouts stand for).
  void use_world_sensors(const sim::WorldConfig& world) {
    lidar = world.lidar;
    cone = world.cone;
  }
};

/// One rollout, L = T + 1 steps.
struct RolloutPath {
  Eigen::MatrixXf states;        ///< 7 x L visited states s_0..s_T (s_0 recorded)
  sim::ActionsX deltas;          ///< L x 2 sampled delta actions
  sim::ActionsX actions;         ///< L x 2 absolute commands a_t (a_T never applied)
  sim::ScansXf scans;            ///< L x 54 cast (or observed) normalised rays
  Eigen::Index termination = 0;  ///< T (local index of the last state)
  bool terminated = false;       ///< true: Eq. 3.5 / collision; false: truncated at the horizon
  data::RewardColumns rewards;   ///< L each, termination-masked
  Eigen::Index length() const { return states.cols(); }
};

struct RolloutResult {
  std::vector<RolloutPath> paths;  ///< one per start, in start order
  Eigen::MatrixXd returns;         ///< n x 4 discounted returns, columns in data::kAllRewards order
  /// Mean / std (ddof 0) over rollouts of the discounted return of reward r.
  double mean(data::Reward r) const;
  double stddev(data::Reward r) const;
};

/// Runs the rollouts (see file comment). `track` provides grid + distance field (ray casting)
/// and the centerline (rewards). Throws ConfigError (ope.E133) on invalid options, ShapeError
/// (ope.E134) on inconsistent starts or a step function returning a wrong shape, EstimationError
/// (ope.E135) if it returns non-finite states, ConfigError (ope.E136) if the map has no distance
/// field or grid.
RolloutResult rollout_model(const StepFunction& step, const agents::StochasticAgent& agent,
                            const map::TrackMap& track, const RolloutStarts& starts, const RolloutOptions& options);

/// The input checks of rollout_model and rollout_simulation (`fn` names the caller in messages):
/// ConfigError (ope.E133) on invalid options, ShapeError (ope.E134) on starts that are not 7 x n
/// states and 2 x n previous actions or hold non-finite values, ConfigError (ope.E136) when
/// `track` is null or has no grid / distance field for ray casting.
void check_rollout_inputs(const char* fn, const RolloutOptions& options, const RolloutStarts& starts,
                          const map::TrackMap* track);

/// Rewards and discounted returns of finished paths (shared by the model and simulation
/// rollouts): fills path.rewards and result.returns from states (x, y) and actions (steer).
void score_paths(const map::TrackMap& track, const RolloutOptions& options, RolloutResult* result);

/// One target agent's model-based estimate.
struct AgentRolloutEstimate {
  std::string agent;
  RolloutStarts starts;
  RolloutResult result;
};

/// Model-based OPE (§4.1.6) of the target agent `agent` (its evaluation trajectories in `eval`
/// give the starts; the agent must match agent.name() in the table).
AgentRolloutEstimate estimate_model_based(const DynamicsModel& model, const agents::StochasticAgent& agent,
                                          const data::Dataset& eval, const map::TrackMap& track,
                                          const RolloutOptions& options);
/// Same for several targets given by name / YAML path (agents::resolve_agent_spec); Pure Pursuit
/// racelines are resolved on `track`. Target k uses seed derive_seed(options.seed, k).
std::vector<AgentRolloutEstimate> estimate_model_based(const DynamicsModel& model,
                                                       const std::vector<std::string>& targets,
                                                       const data::Dataset& eval, const map::TrackMap& track,
                                                       const RolloutOptions& options);

}  // namespace f1ope::ope::mb
