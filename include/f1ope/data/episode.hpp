// One logged episode at 20 Hz, as the collection protocol (§3.3) records it and the dataset
// (data/dataset.hpp) stores it. Row t holds what the agent observed at step t, the delta action
// it sampled, the absolute command that delta produced, and the behaviour log-probabilities.
#pragma once

#include <Eigen/Core>
#include <string>

#include "f1ope/sim/observation.hpp"

namespace f1ope::data {

/// Why an episode ended.
enum class EpisodeEnd : int {
  kTruncated = 0,     ///< reached the step limit (250) — a timeout, not a terminal
  kConeSafety = 1,    ///< Eq. 3.5 safety cone on the observed rays
  kCollision = 2,     ///< the car body hit the map
  kIntervention = 3,  ///< operator intervention flag
  kTerminal = 4,      ///< terminated, cause not recorded (files without trajectories/end_reason)
};

struct EpisodeLog {
  sim::ObservationBatch obs;       ///< T rows: observation at steps t = 0..T-1
  sim::ActionsX delta_actions;     ///< T x 2 [d_steer rad, d_speed m/s] sampled by the agent
  sim::ActionsX abs_actions;       ///< T x 2 [steer rad, speed m/s] = previous target + delta
  Eigen::Matrix<double, Eigen::Dynamic, 2, Eigen::RowMajor> log_prob;  ///< T x 2 behaviour log-probs [steer, speed]
  Eigen::VectorXd t_state;         ///< [s] T timestamps of the state estimate used at step t
  Eigen::VectorXd t_action;        ///< [s] T timestamps at which action t was emitted
  Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor> true_pose;  ///< T x 3 ground-truth (x, y, theta), for diagnostics
  /// 1 row: the observation after the last action (s_T of a T-row episode), or 0 rows when not
  /// recorded. Timestep T, previous action = the last absolute command.
  sim::ObservationBatch final_obs;
  /// T: [s] command stamp - observation stamp (empty: from_episodes uses t_action - t_state).
  Eigen::VectorXd latency;
  EpisodeEnd end = EpisodeEnd::kTruncated;
  int start_index = 0;             ///< which of the 10 start points (§3.3)
  std::string agent_name;          ///< thesis-style agent name string

  Eigen::Index length() const { return obs.size(); }
  bool terminal() const { return end != EpisodeEnd::kTruncated; }
};

}  // namespace f1ope::data
