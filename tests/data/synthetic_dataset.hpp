// Test helper of the data tests: random but deterministic episodes and datasets (no simulator).
#pragma once

#include <string>
#include <vector>

#include "f1ope/agents/delta_action.hpp"
#include "f1ope/core/rng.hpp"
#include "f1ope/data/dataset.hpp"
#include "f1ope/data/episode.hpp"

namespace f1ope::test {

/// An episode of `len` rows with every field filled from rng; ends with `end`.
inline data::EpisodeLog random_episode(Rng& rng, int len, const std::string& agent, data::EpisodeEnd end,
                                       int start_index) {
  data::EpisodeLog ep;
  ep.obs.resize(len);
  for (int t = 0; t < len; ++t) {
    for (int k = 0; k < sim::kNumRays; ++k) ep.obs.scans(t, k) = static_cast<float>(rng.uniform());
    ep.obs.x(t) = rng.uniform(-5, 5);
    ep.obs.y(t) = rng.uniform(-5, 5);
    ep.obs.theta(t) = rng.uniform(0, 6.283185307179586);
    ep.obs.vx(t) = rng.uniform(0, 5);
    ep.obs.vy(t) = rng.normal(0, 0.1);
    ep.obs.omega(t) = rng.normal(0, 1);
    ep.obs.prev_steer(t) = rng.uniform(-0.4189, 0.4189);
    ep.obs.prev_speed(t) = rng.uniform(0.5, 5);
    ep.obs.timestep(t) = t;
  }
  ep.delta_actions.resize(len, 2);
  ep.abs_actions.resize(len, 2);
  ep.log_prob.resize(len, 2);
  ep.t_state.resize(len);
  ep.t_action.resize(len);
  ep.true_pose.resize(len, 3);
  for (int t = 0; t < len; ++t) {
    ep.delta_actions(t, 0) = rng.uniform(-0.3, 0.3);
    ep.delta_actions(t, 1) = rng.uniform(-0.3, 0.3);
    const agents::AbsoluteCommand cmd = agents::absolute_command(ep.obs.prev_steer(t), ep.obs.prev_speed(t),
                                                                 ep.delta_actions(t, 0), ep.delta_actions(t, 1));
    ep.abs_actions(t, 0) = cmd.steer;  // what the car wrapper sends (speed clipped)
    ep.abs_actions(t, 1) = cmd.speed;
    ep.log_prob(t, 0) = rng.normal(1, 1);
    ep.log_prob(t, 1) = rng.normal(0, 1);
    ep.t_state(t) = 0.05 * t + rng.uniform(0, 0.01);
    ep.t_action(t) = ep.t_state(t) + rng.uniform(0, 0.02);
    ep.true_pose(t, 0) = ep.obs.x(t) + rng.normal(0, 0.01);
    ep.true_pose(t, 1) = ep.obs.y(t) + rng.normal(0, 0.01);
    ep.true_pose(t, 2) = ep.obs.theta(t);
  }
  ep.end = end;
  ep.start_index = start_index;
  ep.agent_name = agent;
  return ep;
}

/// Three agents (2 PP train + 1 FTG eval), 7 episodes of lengths 5..11, mixed ends.
inline std::vector<data::AgentRecord> small_agents() {
  return {{"pure_pursuit2_0.6_1.0_raceline2_0.3_0.5", "PP", "{\"speed_multiplier\": 0.6}", data::AgentRole::kTrain},
          {"pure_pursuit2_0.4_0.3_raceline4_0.3_0.5", "PP", "{\"speed_multiplier\": 0.4}", data::AgentRole::kTrain},
          {"StochasticContinousFTGAgent_0.5_2_0.7_0.03_0.1_5.0_0.3_0.5", "FTG", "{\"k\": 0.5}",
           data::AgentRole::kEval}};
}

inline std::vector<data::EpisodeLog> small_episodes(std::uint64_t seed = 7) {
  Rng rng(seed);
  const auto agents = small_agents();
  std::vector<data::EpisodeLog> eps;
  const data::EpisodeEnd ends[] = {data::EpisodeEnd::kTruncated, data::EpisodeEnd::kCollision,
                                   data::EpisodeEnd::kConeSafety, data::EpisodeEnd::kTruncated,
                                   data::EpisodeEnd::kIntervention, data::EpisodeEnd::kTruncated,
                                   data::EpisodeEnd::kCollision};
  const int agent_of[] = {0, 0, 1, 2, 2, 1, 2};
  for (int e = 0; e < 7; ++e)
    eps.push_back(random_episode(rng, 5 + e, agents[static_cast<size_t>(agent_of[e])].name, ends[e], e % 3));
  return eps;
}

inline data::Dataset small_dataset(std::uint64_t seed = 7) {
  data::DatasetMetadata meta;
  meta.split = "train";
  meta.world_yaml = "name: real\ndelay_steps: 2\n";
  meta.map_path = "maps/lab/lab.yaml";
  meta.map_hash = "";  // no map recorded: load_dataset_map skips the content check
  meta.seed = 0xFFFFFFFFFFFFFFF1ULL;  // exercises the full uint64 range
  meta.f1ope_version = "0.1.0";
  meta.created_by = "unit test";
  data::Dataset ds = data::Dataset::from_episodes(small_episodes(seed), small_agents(), meta);
  Rng rng(seed + 1);
  for (data::Reward r : data::kAllRewards)
    for (Eigen::Index i = 0; i < ds.num_rows(); ++i) ds.rewards[r](i) = rng.normal(0, 3);
  return ds;
}

}  // namespace f1ope::test
