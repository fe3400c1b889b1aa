#include "f1ope/data/start_states.hpp"

#include <map>

#include "f1ope/core/error.hpp"
#include "f1ope/data/protocol.hpp"

namespace f1ope::data {

const char* start_set_name(StartSet s) {
  switch (s) {
    case StartSet::kEval: return "eval";
    case StartSet::kBehaviour: return "behaviour";
    case StartSet::kTrack: return "track";
  }
  return "?";
}

StartSet parse_start_set(const std::string& name) {
  if (name == "eval") return StartSet::kEval;
  if (name == "behaviour" || name == "behavior") return StartSet::kBehaviour;
  if (name == "track") return StartSet::kTrack;
  F1OPE_THROW(ConfigError, "data.E1760", "start set '", name, "': expected behaviour, track or eval");
}

Dataset start_states_dataset(const Dataset& behaviour, const std::vector<std::string>& targets, StartSet set) {
  if (set == StartSet::kEval)
    F1OPE_THROW(ConfigError, "data.E1761", "start_states_dataset: the eval start set is the eval dataset itself");
  if (targets.empty()) F1OPE_THROW(ConfigError, "data.E1761", "start_states_dataset: no target policy");
  if (behaviour.num_trajectories() == 0)
    F1OPE_THROW(EstimationError, "data.E1762", "start_states_dataset: the behaviour data has no trajectory");
  // The start rows: every trajectory's first row, or the first trajectory of each start point.
  std::vector<const TrajectoryInfo*> starts;
  if (set == StartSet::kBehaviour) {
    for (const TrajectoryInfo& t : behaviour.trajectories) starts.push_back(&t);
  } else {
    std::map<int, const TrajectoryInfo*> first;  // start point -> first trajectory begun there
    for (const TrajectoryInfo& t : behaviour.trajectories) first.emplace(t.start_index, &t);
    for (const auto& [k, t] : first) starts.push_back(t);
  }
  const Eigen::Index per_target = static_cast<Eigen::Index>(starts.size());
  Dataset ds;
  ds.meta = behaviour.meta;
  ds.meta.split = std::string("starts:") + start_set_name(set);
  ds.has_log_probs = behaviour.has_log_probs;
  for (const std::string& t : targets) ds.agents.push_back(agent_record(t, AgentRole::kEval));
  ds.resize(per_target * static_cast<Eigen::Index>(targets.size()));
  if (behaviour.latency.size() == behaviour.num_rows()) ds.latency.resize(ds.num_rows());
  Eigen::Index row = 0;
  for (std::size_t a = 0; a < targets.size(); ++a)
    for (const TrajectoryInfo* t : starts) {
      const Eigen::Index r = t->start;
      ds.obs.set_row(row, behaviour.obs, r);
      ds.actions.row(row) = behaviour.actions.row(r);
      ds.actions_absolute.row(row) = behaviour.actions_absolute.row(r);
      ds.log_probs.row(row) = behaviour.log_probs.row(r);
      ds.terminals[row] = 0;
      ds.timeouts[row] = 1;  // a one-row trajectory truncated at its start
      ds.trajectory_id[row] = static_cast<int>(row);
      ds.agent_id[row] = static_cast<int>(a);
      ds.start_index[row] = t->start_index;
      ds.t_state[row] = behaviour.t_state[r];
      ds.t_action[row] = behaviour.t_action[r];
      ds.true_pose.row(row) = behaviour.true_pose.row(r);
      if (ds.latency.size()) ds.latency[row] = behaviour.latency[r];
      TrajectoryInfo info;
      info.start = row;
      info.length = 1;
      info.termination = 0;
      info.terminal = false;
      info.end = EpisodeEnd::kTruncated;
      info.agent_id = static_cast<int>(a);
      info.start_index = t->start_index;
      ds.trajectories.push_back(info);
      ++row;
    }
  for (const auto& [topic, drops] : behaviour.message_drops) ds.message_drops[topic] = Eigen::VectorXi::Zero(ds.num_rows());
  std::string err;
  if (!ds.validate(&err)) F1OPE_THROW(EstimationError, "data.E1762", "start_states_dataset: ", err);
  return ds;
}

}  // namespace f1ope::data
