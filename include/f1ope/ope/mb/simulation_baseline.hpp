// The Simulation baseline of model-based OPE (thesis §4.1.1/§5): the rollouts of rollout.hpp run
// in the idealised `sim` world (sim::make_world) instead of a learned model. Rollout i resets the
// world at the recorded start pose (x, y, theta) with speed v0 = the recorded vx (the world
// zeroes vy, omega, steering — its reset contract), world noise from derive_seed(derive_seed(seed,
// i), 0), agent from derive_seed(derive_seed(seed, i), 1) (as data::run_episode). Each step: the
// world's observation (its own noisy gym scan, exact pose) with the rollout's previous command and
// timestep; sample; absolute command with the speed clamp; Eq. 3.5 on the observed rays ends the
// rollout at t (command not applied); else step the world, and a body collision or intervention
// ends it at t as well (the data-collection convention: T = the last observed step). Rewards and
// returns as rollout.hpp (score_paths). OpenMP over rollouts, one world per thread; results are
// bit-identical for any thread count.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "f1ope/ope/mb/rollout.hpp"
#include "f1ope/sim/world.hpp"
#include "f1ope/sim/world_config.hpp"

namespace f1ope::ope::mb {

/// Runs one world rollout per start. options.lidar is ignored (the world's config.lidar is
/// used), options.batch_size too. Throws ConfigError (ope.E133) on invalid options, ShapeError
/// (ope.E134) on inconsistent starts, and rethrows world errors (first by start index).
RolloutResult rollout_simulation(const sim::WorldConfig& world, std::shared_ptr<const map::TrackMap> track,
                                 const agents::StochasticAgent& agent, const RolloutStarts& starts,
                                 const RolloutOptions& options);

/// Simulation-baseline estimate of one target agent (starts = its evaluation trajectories).
AgentRolloutEstimate estimate_simulation(const sim::WorldConfig& world, std::shared_ptr<const map::TrackMap> track,
                                         const agents::StochasticAgent& agent, const data::Dataset& eval,
                                         const RolloutOptions& options);
/// Same for several targets by name / YAML path; target k uses seed derive_seed(options.seed, k).
std::vector<AgentRolloutEstimate> estimate_simulation(const sim::WorldConfig& world,
                                                      std::shared_ptr<const map::TrackMap> track,
                                                      const std::vector<std::string>& targets,
                                                      const data::Dataset& eval, const RolloutOptions& options);

}  // namespace f1ope::ope::mb
