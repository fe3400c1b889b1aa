// The offline OPE dataset of thesis §3.4, in memory: one row per logged 20 Hz step, columnar
// (one Eigen array per field, all with N rows), plus an agents table and a per-trajectory index.
// This is the immutable "model" object estimators read; it is written to / read from HDF5 by
// data/hdf5_io.hpp (layout documented in docs/dataset.md).
//
// Row conventions (thesis_code_differences.md §3.2): a trajectory occupies rows [start, start + length). Its
// termination index (local) is its last step, both for a crash/safety stop (terminals = 1 on
// that row) and for a truncation at the step limit (timeouts = 1 on that row).
#pragma once

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "f1ope/core/frames.hpp"
#include "f1ope/data/episode.hpp"
#include "f1ope/sim/observation.hpp"

namespace f1ope::data {

/// Version of the on-disk layout written by write_dataset (file attribute `schema_version`).
/// Version 2 (docs/dataset.md): checksummed metadata, fixed-length strings, collection id, final
/// observations, optional latency / message-drop columns. Version 1 files are read compatibly.
constexpr int kSchemaVersion = 2;
/// Oldest layout version read_dataset still reads.
constexpr int kOldestSchemaVersion = 1;
/// Default discount of every return in the benchmark (§5.1).
constexpr double kDefaultGamma = 0.99;

/// The four rewards of §3.1.2.
enum class Reward : int { kProgress = 0, kCheckpoint = 1, kLifetime = 2, kMinAction = 3 };
constexpr std::array<Reward, 4> kAllRewards{Reward::kProgress, Reward::kCheckpoint, Reward::kLifetime,
                                            Reward::kMinAction};
/// "progress", "checkpoint", "lifetime", "min_action" (the HDF5 dataset names under rewards/).
const char* reward_name(Reward r);
/// Inverse of reward_name; throws ConfigError (data.E401) listing the valid names.
Reward parse_reward(const std::string& name);

/// One N-vector per reward.
struct RewardColumns {
  Eigen::VectorXd progress, checkpoint, lifetime, min_action;
  Eigen::VectorXd& operator[](Reward r);
  const Eigen::VectorXd& operator[](Reward r) const;
};

/// Whether an agent is a behaviour (training) or an evaluation (target) agent.
enum class AgentRole : int { kTrain = 0, kEval = 1 };
/// "train" / "eval".
const char* role_name(AgentRole r);
/// Inverse of role_name; throws ConfigError (data.E402).
AgentRole parse_role(const std::string& name);

/// A row of the agents table.
struct AgentRecord {
  std::string name;             ///< thesis-style name string, unique in a dataset
  std::string family;           ///< "FTG" or "PP" (any other string is counted as neither)
  std::string parameters_json;  ///< the agent's parameters as a JSON object text
  AgentRole role = AgentRole::kTrain;
};

/// Per-trajectory index entry.
struct TrajectoryInfo {
  Eigen::Index start = 0;        ///< first row
  Eigen::Index length = 0;       ///< number of rows (>= 1)
  Eigen::Index termination = 0;  ///< local termination index = length - 1 (thesis_code_differences.md §3.2)
  bool terminal = false;         ///< true: crash / safety stop; false: truncated (timeout)
  EpisodeEnd end = EpisodeEnd::kTruncated;  ///< why it ended
  int agent_id = 0;              ///< row of the agents table
  int start_index = 0;           ///< which of the start points (§3.3)
  Eigen::Index end_row() const { return start + length; }  ///< one past the last row
};

/// File-level metadata (HDF5 root attributes).
struct DatasetMetadata {
  int schema_version = kSchemaVersion;
  std::string split;            ///< "train", "eval" or free text
  std::string world_yaml;       ///< full text of the world YAML used to collect
  std::string map_path;         ///< map YAML path as given
  std::string map_hash;         ///< content hash of the map files (FNV-1a 64, hex)
  std::uint64_t seed = 0;       ///< base seed of the collection
  std::string f1ope_version;    ///< library version that wrote the file
  std::string created_by;       ///< command line / tool that produced it
  std::string composition_json; ///< Table 3.4-style composition (may be empty)
  /// Identity of the collection run the file belongs to: train.h5, eval.h5 and ground_truth.json
  /// of one `dataset build` share it, so a mixed set is refused (check_same_collection). Empty:
  /// unknown (older files); write_dataset then derives it (collection_id_of).
  std::string collection_id;
};

/// The collection id write_dataset records when meta.collection_id is empty: FNV-1a 64 (hex) of
/// the seed, the world YAML text, the map hash, the map path and created_by — the inputs that make
/// two files one collection. Both splits of one build (same meta except `split`) get the same id.
std::string collection_id_of(const DatasetMetadata& meta);

/// Table 3.4 composition of a dataset.
struct Composition {
  int agents = 0, ftg = 0, pp = 0;
  long long trajectories = 0, terminations = 0, transitions = 0;
};

using LogProbsX = Eigen::Matrix<double, Eigen::Dynamic, 2, Eigen::RowMajor>;
using FlagsX = Eigen::Matrix<std::uint8_t, Eigen::Dynamic, 1>;

class Dataset;

/// Read-only view of one trajectory (rows [start, start + length) of a Dataset). Valid while the
/// Dataset lives and is not modified.
struct TrajectoryView {
  const Dataset* ds = nullptr;
  Eigen::Index index = 0;        ///< trajectory number
  TrajectoryInfo info;

  Eigen::Index length() const { return info.length; }
  Eigen::Index termination() const { return info.termination; }
  bool terminal() const { return info.terminal; }
  // Column segments (the inline bodies are at the end of this header).
  auto x() const;
  auto y() const;
  auto theta() const;
  auto vx() const;
  auto vy() const;
  auto omega() const;
  auto prev_steer() const;
  auto prev_speed() const;
  auto timestep() const;
  auto scans() const;
  auto actions() const;
  auto actions_absolute() const;
  auto log_probs() const;
  auto reward(Reward r) const;
  auto t_state() const;
  auto t_action() const;
  auto true_pose() const;
  /// The observation after the last action (1 row); ShapeError (data.E1706) when not recorded.
  sim::ObservationBatch final_observation() const;
  /// A copy of the trajectory's observations as a batch.
  sim::ObservationBatch observations() const;
};

/// Columnar dataset. Every per-transition field has N rows; `trajectories` tiles [0, N) in
/// order; `trajectory_id[r]` is the trajectory of row r, `agent_id[r]` its agent.
class Dataset {
 public:
  // --- per-transition columns (N rows) ---
  sim::ObservationBatch obs;      ///< Table 3.1 observation at step t
  sim::ActionsX actions;          ///< N x 2 delta action [d_steer rad, d_speed m/s]
  sim::ActionsX actions_absolute; ///< N x 2 absolute command [steer rad, speed m/s] issued at t
  LogProbsX log_probs;            ///< N x 2 behaviour log-densities [steer, speed] (per dim)
  FlagsX terminals;               ///< 1 on the last row of a crash / safety-stopped trajectory
  FlagsX timeouts;                ///< 1 on the last row of a truncated trajectory
  RewardColumns rewards;          ///< §3.1.2 rewards (data/rewards.hpp), 0 until computed
  Eigen::VectorXi trajectory_id;  ///< trajectory of each row
  Eigen::VectorXi agent_id;       ///< agent (row of `agents`) of each row
  Eigen::VectorXi start_index;    ///< start point (§3.3) of each row's trajectory
  Eigen::VectorXd t_state;        ///< [s] timestamp of the state estimate used at t
  Eigen::VectorXd t_action;       ///< [s] timestamp at which action t was emitted
  PosesX true_pose;               ///< N x 3 ground-truth (x, y, theta), diagnostics only
  /// N: [s] command stamp - observation stamp of each step (imported logs; the collection stores
  /// t_action - t_state). Empty = not recorded. NaN = unknown for that row.
  Eigen::VectorXd latency;
  /// Per topic role (e.g. "scan", "pose", "odom", "command"): N counts of messages of that topic
  /// lost between step t-1 and step t (imported logs). Empty map = not recorded.
  std::map<std::string, Eigen::VectorXi> message_drops;
  /// False when the file has no behaviour log-probs (an import without them): `log_probs` is then
  /// NaN and require_log_probs refuses the IS and DR methods; MB, FQE and Simulation still run.
  bool has_log_probs = true;

  // --- per-trajectory final observation (M rows, or 0 = not recorded) ---
  /// The observation after each trajectory's last action (s_{T+1}; Minari's last observation).
  /// Kept apart from the N transition rows, so estimators never see it. Row i belongs to
  /// trajectory i; its timestep is length, its previous action the last command.
  sim::ObservationBatch final_obs;

  // --- tables ---
  std::vector<AgentRecord> agents;
  std::vector<TrajectoryInfo> trajectories;
  DatasetMetadata meta;

  /// Builds the columns from logged episodes, in the given order. Every episode's agent_name
  /// must be in `agents` (else ConfigError data.E403); every episode needs >= 1 row and
  /// consistent array sizes (else ShapeError data.E404). Rewards are zero-filled; compute them
  /// with compute_dataset_rewards (data/rewards.hpp).
  static Dataset from_episodes(const std::vector<EpisodeLog>& episodes, std::vector<AgentRecord> agents,
                               DatasetMetadata meta = {});

  Eigen::Index num_rows() const { return obs.size(); }
  Eigen::Index num_trajectories() const { return static_cast<Eigen::Index>(trajectories.size()); }
  /// True when final_obs holds one row per trajectory.
  bool has_final_observations() const { return final_obs.size() > 0 && final_obs.size() == num_trajectories(); }
  /// Throws ConfigError (data.E1707) naming `what` (e.g. "estimate --method tpdwis") when the
  /// dataset has no behaviour log-probs (has_log_probs false).
  void require_log_probs(const std::string& what) const;
  TrajectoryView trajectory(Eigen::Index i) const;

  /// Row of the agents table with that name, or -1.
  int agent_index(const std::string& name) const;
  /// All rows of that agent's trajectories, ascending; ConfigError (data.E405) if unknown.
  std::vector<Eigen::Index> agent_rows(const std::string& name) const;
  /// Trajectory numbers of that agent, ascending; ConfigError (data.E405) if unknown.
  std::vector<Eigen::Index> agent_trajectories(const std::string& name) const;
  /// Agents with the given role, in table order.
  std::vector<std::string> agent_names(AgentRole role) const;

  /// Table 3.4 counts (agents that own at least one trajectory; FTG/PP by family).
  Composition composition() const;

  /// Checks all invariants (sizes, tiling of trajectories, id columns, flags, agent ids, unique
  /// agent names). Returns false with a description in *error.
  [[nodiscard]] bool validate(std::string* error) const;
  /// Resizes every per-transition column to n rows (values uninitialised, rewards zeroed).
  void resize(Eigen::Index n);
};

/// JSON text of a composition: {"agents":..,"ftg":..,"pp":..,"trajectories":..,"terminations":..,"transitions":..}.
std::string composition_json(const Composition& c);

// --- Implementation ---

inline auto TrajectoryView::x() const { return ds->obs.x.segment(info.start, info.length); }
inline auto TrajectoryView::y() const { return ds->obs.y.segment(info.start, info.length); }
inline auto TrajectoryView::theta() const { return ds->obs.theta.segment(info.start, info.length); }
inline auto TrajectoryView::vx() const { return ds->obs.vx.segment(info.start, info.length); }
inline auto TrajectoryView::vy() const { return ds->obs.vy.segment(info.start, info.length); }
inline auto TrajectoryView::omega() const { return ds->obs.omega.segment(info.start, info.length); }
inline auto TrajectoryView::prev_steer() const { return ds->obs.prev_steer.segment(info.start, info.length); }
inline auto TrajectoryView::prev_speed() const { return ds->obs.prev_speed.segment(info.start, info.length); }
inline auto TrajectoryView::timestep() const { return ds->obs.timestep.segment(info.start, info.length); }
inline auto TrajectoryView::scans() const { return ds->obs.scans.middleRows(info.start, info.length); }
inline auto TrajectoryView::actions() const { return ds->actions.middleRows(info.start, info.length); }
inline auto TrajectoryView::actions_absolute() const {
  return ds->actions_absolute.middleRows(info.start, info.length);
}
inline auto TrajectoryView::log_probs() const { return ds->log_probs.middleRows(info.start, info.length); }
inline auto TrajectoryView::reward(Reward r) const { return ds->rewards[r].segment(info.start, info.length); }
inline auto TrajectoryView::t_state() const { return ds->t_state.segment(info.start, info.length); }
inline auto TrajectoryView::t_action() const { return ds->t_action.segment(info.start, info.length); }
inline auto TrajectoryView::true_pose() const { return ds->true_pose.middleRows(info.start, info.length); }

}  // namespace f1ope::data
