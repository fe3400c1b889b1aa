#include "f1ope/data/dataset.hpp"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <set>
#include <sstream>
#include <unordered_map>

#include "f1ope/core/error.hpp"
#include "f1ope/core/hash.hpp"

namespace f1ope::data {

const char* reward_name(Reward r) {
  switch (r) {
    case Reward::kProgress: return "progress";
    case Reward::kCheckpoint: return "checkpoint";
    case Reward::kLifetime: return "lifetime";
    case Reward::kMinAction: return "min_action";
  }
  return "?";
}

Reward parse_reward(const std::string& name) {
  for (Reward r : kAllRewards)
    if (name == reward_name(r)) return r;
  F1OPE_THROW(ConfigError, "data.E401", "unknown reward '", name,
              "': expected one of progress, checkpoint, lifetime, min_action");
}

Eigen::VectorXd& RewardColumns::operator[](Reward r) {
  switch (r) {
    case Reward::kProgress: return progress;
    case Reward::kCheckpoint: return checkpoint;
    case Reward::kLifetime: return lifetime;
    case Reward::kMinAction: break;
  }
  return min_action;
}
const Eigen::VectorXd& RewardColumns::operator[](Reward r) const {
  return const_cast<RewardColumns&>(*this)[r];
}

const char* role_name(AgentRole r) { return r == AgentRole::kEval ? "eval" : "train"; }

AgentRole parse_role(const std::string& name) {
  if (name == "train") return AgentRole::kTrain;
  if (name == "eval") return AgentRole::kEval;
  F1OPE_THROW(ConfigError, "data.E402", "unknown agent role '", name, "': expected train or eval");
}

void Dataset::resize(Eigen::Index n) {
  obs.resize(n);
  actions.resize(n, 2);
  actions_absolute.resize(n, 2);
  log_probs.resize(n, 2);
  terminals.resize(n);
  timeouts.resize(n);
  for (Reward r : kAllRewards) rewards[r] = Eigen::VectorXd::Zero(n);
  trajectory_id.resize(n);
  agent_id.resize(n);
  start_index.resize(n);
  t_state.resize(n);
  t_action.resize(n);
  true_pose.resize(n, 3);
  if (latency.size() > 0) latency.resize(n);
  for (auto& [topic, drops] : message_drops) drops = Eigen::VectorXi::Zero(n);
}

std::string collection_id_of(const DatasetMetadata& meta) {
  std::uint64_t h = fnv1a64("f1ope.collection.v1");
  for (const std::string& part : {std::to_string(meta.seed), meta.world_yaml, meta.map_hash, meta.map_path,
                                  meta.created_by}) {
    h = fnv1a64(std::to_string(part.size()) + ":", h);  // length-prefixed: no ambiguous joins
    h = fnv1a64(part, h);
  }
  return hex64(h);
}

void Dataset::require_log_probs(const std::string& what) const {
  if (!has_log_probs)
    F1OPE_THROW(ConfigError, "data.E1707", what, ": the ", meta.split.empty() ? std::string("") : meta.split + " ",
                "dataset has no behaviour log-probs (its file has no /log_probs: the import could not take them "
                "from a topic or recompute them from the behaviour agent's spec); the importance-sampling and "
                "doubly-robust methods need them, the model-based, FQE and Simulation methods do not");
}

Dataset Dataset::from_episodes(const std::vector<EpisodeLog>& episodes, std::vector<AgentRecord> agents,
                               DatasetMetadata meta) {
  Dataset ds;
  ds.agents = std::move(agents);
  ds.meta = std::move(meta);
  std::unordered_map<std::string, int> agent_of;
  for (size_t a = 0; a < ds.agents.size(); ++a) {
    if (!agent_of.emplace(ds.agents[a].name, static_cast<int>(a)).second)
      F1OPE_THROW(ConfigError, "data.E406", "agents table: duplicate agent name '", ds.agents[a].name, "'");
  }
  Eigen::Index n = 0;
  for (size_t e = 0; e < episodes.size(); ++e) {
    const EpisodeLog& ep = episodes[e];
    const Eigen::Index t = ep.length();
    auto bad = [&](const char* field, Eigen::Index got) {
      F1OPE_THROW(ShapeError, "data.E404", "episode ", e, " (agent '", ep.agent_name, "'): ", field, " has ", got,
                  " rows, expected ", t);
    };
    if (t < 1) F1OPE_THROW(ShapeError, "data.E404", "episode ", e, " (agent '", ep.agent_name, "') is empty");
    if (ep.obs.scans.rows() != t) bad("obs.scans", ep.obs.scans.rows());
    if (ep.obs.y.size() != t) bad("obs.y", ep.obs.y.size());
    if (ep.obs.theta.size() != t) bad("obs.theta", ep.obs.theta.size());
    if (ep.obs.vx.size() != t) bad("obs.vx", ep.obs.vx.size());
    if (ep.obs.vy.size() != t) bad("obs.vy", ep.obs.vy.size());
    if (ep.obs.omega.size() != t) bad("obs.omega", ep.obs.omega.size());
    if (ep.obs.prev_steer.size() != t) bad("obs.prev_steer", ep.obs.prev_steer.size());
    if (ep.obs.prev_speed.size() != t) bad("obs.prev_speed", ep.obs.prev_speed.size());
    if (ep.obs.timestep.size() != t) bad("obs.timestep", ep.obs.timestep.size());
    if (ep.delta_actions.rows() != t) bad("delta_actions", ep.delta_actions.rows());
    if (ep.abs_actions.rows() != t) bad("abs_actions", ep.abs_actions.rows());
    if (ep.log_prob.rows() != t) bad("log_prob", ep.log_prob.rows());
    if (ep.t_state.size() != t) bad("t_state", ep.t_state.size());
    if (ep.t_action.size() != t) bad("t_action", ep.t_action.size());
    if (ep.true_pose.rows() != t) bad("true_pose", ep.true_pose.rows());
    if (ep.final_obs.size() != 0 && ep.final_obs.size() != 1) bad("final_obs", ep.final_obs.size());
    if (ep.final_obs.size() != episodes.front().final_obs.size())
      F1OPE_THROW(ShapeError, "data.E404", "episode ", e, " (agent '", ep.agent_name,
                  "'): final_obs recorded for some episodes only (all or none)");
    if (ep.latency.size() != 0 && ep.latency.size() != t) bad("latency", ep.latency.size());
    if (agent_of.find(ep.agent_name) == agent_of.end())
      F1OPE_THROW(ConfigError, "data.E403", "episode ", e, ": agent '", ep.agent_name,
                  "' is not in the agents table");
    n += t;
  }
  ds.latency.resize(n);
  ds.resize(n);
  const bool final_obs = !episodes.empty() && episodes.front().final_obs.size() == 1;
  if (final_obs) ds.final_obs.resize(static_cast<Eigen::Index>(episodes.size()));
  ds.trajectories.reserve(episodes.size());
  Eigen::Index row = 0;
  for (size_t e = 0; e < episodes.size(); ++e) {
    const EpisodeLog& ep = episodes[e];
    const Eigen::Index t = ep.length();
    TrajectoryInfo info;
    info.start = row;
    info.length = t;
    info.termination = t - 1;
    info.terminal = ep.terminal();
    info.end = ep.end;
    info.agent_id = agent_of.at(ep.agent_name);
    info.start_index = ep.start_index;
    ds.trajectories.push_back(info);
    ds.obs.scans.middleRows(row, t) = ep.obs.scans;
    ds.obs.x.segment(row, t) = ep.obs.x;
    ds.obs.y.segment(row, t) = ep.obs.y;
    ds.obs.theta.segment(row, t) = ep.obs.theta;
    ds.obs.vx.segment(row, t) = ep.obs.vx;
    ds.obs.vy.segment(row, t) = ep.obs.vy;
    ds.obs.omega.segment(row, t) = ep.obs.omega;
    ds.obs.prev_steer.segment(row, t) = ep.obs.prev_steer;
    ds.obs.prev_speed.segment(row, t) = ep.obs.prev_speed;
    ds.obs.timestep.segment(row, t) = ep.obs.timestep;
    ds.actions.middleRows(row, t) = ep.delta_actions;
    ds.actions_absolute.middleRows(row, t) = ep.abs_actions;
    ds.log_probs.middleRows(row, t) = ep.log_prob;
    ds.terminals.segment(row, t).setZero();
    ds.timeouts.segment(row, t).setZero();
    (info.terminal ? ds.terminals : ds.timeouts)(row + t - 1) = 1;
    ds.trajectory_id.segment(row, t).setConstant(static_cast<int>(e));
    ds.agent_id.segment(row, t).setConstant(info.agent_id);
    ds.start_index.segment(row, t).setConstant(info.start_index);
    ds.t_state.segment(row, t) = ep.t_state;
    ds.t_action.segment(row, t) = ep.t_action;
    ds.true_pose.middleRows(row, t) = ep.true_pose;
    if (ep.latency.size() == t)
      ds.latency.segment(row, t) = ep.latency;
    else
      ds.latency.segment(row, t) = ep.t_action - ep.t_state;
    if (final_obs) ds.final_obs.set_row(static_cast<Eigen::Index>(e), ep.final_obs, 0);
    row += t;
  }
  return ds;
}

TrajectoryView Dataset::trajectory(Eigen::Index i) const {
  if (i < 0 || i >= num_trajectories())
    F1OPE_THROW(ShapeError, "data.E407", "trajectory index ", i, " out of range [0, ", num_trajectories(), ")");
  TrajectoryView v;
  v.ds = this;
  v.index = i;
  v.info = trajectories[static_cast<size_t>(i)];
  return v;
}

sim::ObservationBatch TrajectoryView::observations() const {
  sim::ObservationBatch b;
  b.scans = scans();
  b.x = x();
  b.y = y();
  b.theta = theta();
  b.vx = vx();
  b.vy = vy();
  b.omega = omega();
  b.prev_steer = prev_steer();
  b.prev_speed = prev_speed();
  b.timestep = timestep();
  return b;
}

sim::ObservationBatch TrajectoryView::final_observation() const {
  if (!ds->has_final_observations())
    F1OPE_THROW(ShapeError, "data.E1706", "trajectory ", index,
                ": the dataset records no final observations (a schema-1 file or an import without them: "
                "rebuild or re-import)");
  sim::ObservationBatch b;
  b.resize(1);
  b.set_row(0, ds->final_obs, index);
  return b;
}

int Dataset::agent_index(const std::string& name) const {
  for (size_t a = 0; a < agents.size(); ++a)
    if (agents[a].name == name) return static_cast<int>(a);
  return -1;
}

std::vector<Eigen::Index> Dataset::agent_trajectories(const std::string& name) const {
  const int a = agent_index(name);
  if (a < 0) F1OPE_THROW(ConfigError, "data.E405", "agent '", name, "' is not in the dataset's agents table");
  std::vector<Eigen::Index> out;
  for (size_t i = 0; i < trajectories.size(); ++i)
    if (trajectories[i].agent_id == a) out.push_back(static_cast<Eigen::Index>(i));
  return out;
}

std::vector<Eigen::Index> Dataset::agent_rows(const std::string& name) const {
  std::vector<Eigen::Index> rows;
  for (Eigen::Index i : agent_trajectories(name)) {
    const TrajectoryInfo& t = trajectories[static_cast<size_t>(i)];
    for (Eigen::Index r = t.start; r < t.end_row(); ++r) rows.push_back(r);
  }
  return rows;
}

std::vector<std::string> Dataset::agent_names(AgentRole role) const {
  std::vector<std::string> out;
  for (const AgentRecord& a : agents)
    if (a.role == role) out.push_back(a.name);
  return out;
}

namespace {
std::string upper(std::string s) {
  for (char& c : s) c = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
  return s;
}
}  // namespace

Composition Dataset::composition() const {
  Composition c;
  std::vector<char> used(agents.size(), 0);
  for (const TrajectoryInfo& t : trajectories) {
    if (t.agent_id >= 0 && static_cast<size_t>(t.agent_id) < used.size()) used[static_cast<size_t>(t.agent_id)] = 1;
    c.trajectories += 1;
    c.terminations += t.terminal ? 1 : 0;
    c.transitions += t.length;
  }
  for (size_t a = 0; a < agents.size(); ++a) {
    if (!used[a]) continue;
    c.agents += 1;
    const std::string f = upper(agents[a].family);
    if (f == "FTG") c.ftg += 1;
    if (f == "PP") c.pp += 1;
  }
  return c;
}

std::string composition_json(const Composition& c) {
  std::ostringstream os;
  os << "{\"agents\": " << c.agents << ", \"ftg\": " << c.ftg << ", \"pp\": " << c.pp
     << ", \"trajectories\": " << c.trajectories << ", \"terminations\": " << c.terminations
     << ", \"transitions\": " << c.transitions << "}";
  return os.str();
}

bool Dataset::validate(std::string* error) const {
  std::ostringstream err;
  const Eigen::Index n = num_rows();
  auto fail = [&](const std::string& msg) {
    if (error) *error = msg;
    return false;
  };
  auto rows_ok = [&](const char* what, Eigen::Index got) {
    if (got != n) {
      err << what << " has " << got << " rows, expected " << n;
      return false;
    }
    return true;
  };
  if (!rows_ok("observations/lidar", obs.scans.rows()) || !rows_ok("observations/poses_y", obs.y.size()) ||
      !rows_ok("observations/theta", obs.theta.size()) || !rows_ok("observations/linear_vels_x", obs.vx.size()) ||
      !rows_ok("observations/linear_vels_y", obs.vy.size()) || !rows_ok("observations/ang_vels_z", obs.omega.size()) ||
      !rows_ok("observations/previous_action_steer", obs.prev_steer.size()) ||
      !rows_ok("observations/previous_action_speed", obs.prev_speed.size()) ||
      !rows_ok("observations/timestep", obs.timestep.size()) || !rows_ok("actions", actions.rows()) ||
      !rows_ok("actions_absolute", actions_absolute.rows()) || !rows_ok("log_probs", log_probs.rows()) ||
      !rows_ok("terminals", terminals.size()) || !rows_ok("timeouts", timeouts.size()) ||
      !rows_ok("rewards/progress", rewards.progress.size()) ||
      !rows_ok("rewards/checkpoint", rewards.checkpoint.size()) ||
      !rows_ok("rewards/lifetime", rewards.lifetime.size()) ||
      !rows_ok("rewards/min_action", rewards.min_action.size()) ||
      !rows_ok("trajectory_id", trajectory_id.size()) || !rows_ok("agent_id", agent_id.size()) ||
      !rows_ok("start_index", start_index.size()) || !rows_ok("timestamps/state", t_state.size()) ||
      !rows_ok("timestamps/action", t_action.size()) || !rows_ok("true_pose", true_pose.rows()))
    return fail(err.str());
  if (latency.size() != 0 && !rows_ok("timestamps/latency", latency.size())) return fail(err.str());
  for (const auto& [topic, drops] : message_drops) {
    if (topic.empty()) return fail("message_drops: empty topic role name");
    if (!rows_ok(("message_drops/" + topic).c_str(), drops.size())) return fail(err.str());
    if ((drops.array() < 0).any()) return fail("message_drops/" + topic + ": negative count");
  }
  const Eigen::Index nf = final_obs.size();
  if (nf != 0 && nf != num_trajectories())
    return fail("final_observations has " + std::to_string(nf) + " rows, expected 0 or one per trajectory (" +
                std::to_string(num_trajectories()) + ")");
  if (nf != 0 && (final_obs.scans.rows() != nf || final_obs.y.size() != nf || final_obs.theta.size() != nf ||
                  final_obs.vx.size() != nf || final_obs.vy.size() != nf || final_obs.omega.size() != nf ||
                  final_obs.prev_steer.size() != nf || final_obs.prev_speed.size() != nf ||
                  final_obs.timestep.size() != nf))
    return fail("final_observations: fields have different row counts");
  std::set<std::string> names;
  for (const AgentRecord& a : agents) {
    if (a.name.empty()) return fail("agents table: empty agent name");
    if (!names.insert(a.name).second) return fail("agents table: duplicate agent name '" + a.name + "'");
  }
  Eigen::Index row = 0;
  for (size_t i = 0; i < trajectories.size(); ++i) {
    const TrajectoryInfo& t = trajectories[i];
    err.str("");
    err << "trajectory " << i << ": ";
    if (t.start != row) return fail(err.str() + "starts at row " + std::to_string(t.start) +
                                    ", expected " + std::to_string(row) + " (trajectories must tile the rows)");
    if (t.length < 1 || t.end_row() > n) return fail(err.str() + "length " + std::to_string(t.length) +
                                                     " does not fit in " + std::to_string(n) + " rows");
    if (t.termination != t.length - 1) return fail(err.str() + "termination index must be length - 1");
    if (t.agent_id < 0 || static_cast<size_t>(t.agent_id) >= agents.size())
      return fail(err.str() + "agent id " + std::to_string(t.agent_id) + " not in the agents table (" +
                  std::to_string(agents.size()) + " agents)");
    if (t.terminal != (t.end != EpisodeEnd::kTruncated))
      return fail(err.str() + "terminal flag disagrees with the end reason");
    for (Eigen::Index r = t.start; r < t.end_row(); ++r) {
      const bool last = r == t.end_row() - 1;
      if (trajectory_id(r) != static_cast<int>(i) || agent_id(r) != t.agent_id || start_index(r) != t.start_index)
        return fail(err.str() + "row " + std::to_string(r) + ": trajectory_id/agent_id/start_index disagree with the index");
      const int want_term = last && t.terminal ? 1 : 0, want_to = last && !t.terminal ? 1 : 0;
      if (terminals(r) != want_term || timeouts(r) != want_to)
        return fail(err.str() + "row " + std::to_string(r) +
                    ": terminals/timeouts must be 0 except on the last row (terminals for a crash, timeouts for a truncation)");
    }
    row = t.end_row();
  }
  if (row != n) return fail("trajectories cover " + std::to_string(row) + " of " + std::to_string(n) + " rows");
  return true;
}

}  // namespace f1ope::data
