// Ground truth of thesis §5.1: for each evaluation agent and reward, the mean and population
// standard deviation of the discounted return over the agent's evaluation trajectories
// (thesis_code_differences.md §4.4: np.mean / np.std with ddof 0, gamma^0 at t = 0). The returns are
// sums over the stored (termination-masked) rewards of data/rewards.hpp.
#pragma once

#include <Eigen/Core>
#include <filesystem>
#include <map>
#include <optional>
#include <string>

#include "f1ope/data/dataset.hpp"

namespace f1ope::data {

/// Return statistics of one agent for one reward.
struct ReturnStats {
  double mean = 0.0;
  double std = 0.0;  ///< population standard deviation (ddof 0)
  long long n = 0;   ///< number of trajectories
};

struct GroundTruthOptions {
  double gamma = kDefaultGamma;  ///< discount, in (0, 1]
  bool all_agents = false;       ///< include training agents too (default: role eval only)
  int min_trajectories = 1;      ///< agents with fewer trajectories are skipped (thesis code: 5)
};

/// {reward name: {agent name: stats}} (maps: ordered by name), plus what the file records about
/// how it was computed. JSON: the rewards are top-level objects, "gamma" and "collection_id"
/// top-level scalars (files of older versions have neither).
struct GroundTruth : std::map<std::string, std::map<std::string, ReturnStats>> {
  std::optional<double> gamma;  ///< discount of the returns; empty: not recorded (older file)
  std::string collection_id;    ///< DatasetMetadata::collection_id of the eval data; empty: unknown
};

/// Discounted return of every trajectory for one reward: R_i = sum_t gamma^t r_t (size = number
/// of trajectories).
Eigen::VectorXd trajectory_returns(const Dataset& ds, Reward reward, double gamma = kDefaultGamma);

/// Mean and population std of values (two-pass). n = 0 gives mean = std = 0.
ReturnStats return_stats(const Eigen::Ref<const Eigen::VectorXd>& values);

/// Ground truth of every (selected) agent with >= min_trajectories trajectories and every reward;
/// records options.gamma and ds.meta.collection_id (or collection_id_of(ds.meta) when empty).
/// ConfigError (data.E301) for gamma outside (0, 1] or min_trajectories < 1.
GroundTruth compute_ground_truth(const Dataset& ds, const GroundTruthOptions& options = {});

/// JSON text {reward: {agent: {"mean": m, "std": s, "n": n}}}, keys sorted, full precision.
std::string ground_truth_json(const GroundTruth& gt);
/// Writes ground_truth_json atomically.
void write_ground_truth(const std::filesystem::path& path, const GroundTruth& gt);
/// Parses a ground-truth JSON file; IoError (data.E302) naming the file and the bad key.
GroundTruth read_ground_truth(const std::filesystem::path& path);

/// The scorer's check that a ground truth was computed with the discount of the estimates:
/// ConfigError (data.E1704) naming the file and both gammas when they differ (|diff| > 1e-12).
/// `recorded` empty (a file of an older version): a warning (data.E1714) that the check is off.
/// `what` names the caller (e.g. "score", "benchmark").
void check_ground_truth_gamma(const std::optional<double>& recorded, const std::string& ground_truth_path,
                              double gamma, const std::string& what);

}  // namespace f1ope::data
