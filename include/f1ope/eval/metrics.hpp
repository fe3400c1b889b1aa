// OPE metrics of §5.1 (thesis_code_differences.md §11) and the estimate / ground-truth files they read.
//  - Spearman rank correlation (SRC): Pearson correlation of average ranks (ties get the mean of
//    the ranks they span), as scipy.stats.spearmanr.
//  - Regret@1 (Eq. 5.3-5.4): |max_i V_i - V_{argmax_i V^_i}| in raw return units (absolute, not
//    normalised); ties in V^ -> the first maximal agent in agent order.
//  - MAE (Eq. 5.5): mean_i |V_i - V^_i|.
//  - Over seeds: mean and POPULATION std (ddof 0) of each metric.
//
// Estimates file (written by `f1ope_cli estimate`, read by `score`), JSON:
//   { "format": "f1ope.estimates.v1", "method": "tpdwis", "variant": "equations",
//     "reward": "progress", "gamma": 0.99,
//     "bootstrap": { "n_resamples": 200, "seed": 0, "level": 0.95 },          (optional)
//     "agents": { "<agent>": { "mean": V^, "std": bootstrap std (0 without bootstrap),
//                              "ci_low": .., "ci_high": .. (optional), "n_starts": .., "n_excluded": ..,
//                              "status": "ok" | "partial-zero-weight" | "zero-weight" | "overflow",
//                              "log_abs_value": .. (only for overflow) } } }
// The thesis's own format {"<agent>": {"mean": .., "std": ..}} is accepted on reading.
// Ground-truth file (teammate `data`): { "<reward>": { "<agent>": { "mean": V, "std": .., "n": .. } } }.
// Agent order is the order in the file (JSON object order is preserved).
#pragma once

#include <Eigen/Core>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

namespace f1ope::eval {

/// Average ranks (1-based; ties get the mean rank), as scipy.stats.rankdata(method="average").
Eigen::VectorXd average_ranks(const Eigen::Ref<const Eigen::VectorXd>& x);

/// Spearman correlation of truth and estimate; std::nullopt when undefined (a constant input,
/// i.e. zero rank variance). Throws ShapeError (eval.E001) on different sizes, EstimationError
/// (eval.E002) on fewer than 2 agents, ConfigError (eval.E003) on non-finite values.
std::optional<double> spearman(const Eigen::Ref<const Eigen::VectorXd>& truth,
                               const Eigen::Ref<const Eigen::VectorXd>& estimate);
/// Regret@1, absolute. Throws as spearman (>= 1 agent).
double regret_at_1(const Eigen::Ref<const Eigen::VectorXd>& truth, const Eigen::Ref<const Eigen::VectorXd>& estimate);
/// Mean absolute error. Throws as spearman (>= 1 agent).
double mean_absolute_error(const Eigen::Ref<const Eigen::VectorXd>& truth,
                           const Eigen::Ref<const Eigen::VectorXd>& estimate);

struct Metrics {
  std::optional<double> spearman;  ///< nullopt if undefined
  double regret_at_1 = 0.0;
  double mae = 0.0;
  int n_agents = 0;
};
/// All three metrics (needs >= 2 agents).
Metrics compute_metrics(const Eigen::Ref<const Eigen::VectorXd>& truth, const Eigen::Ref<const Eigen::VectorXd>& estimate);

struct MeanStd {
  double mean = 0.0;
  double std = 0.0;  ///< population std (ddof 0)
  int n = 0;         ///< runs that contributed (SRC: runs where it is defined)
};
struct MetricsSummary {
  MeanStd spearman, regret_at_1, mae;
};
/// Mean +- population std over runs (seeds). Throws EstimationError (eval.E004) on no runs.
MetricsSummary summarize(const std::vector<Metrics>& runs);

// --- Files --------------------------------------------------------------------------------

struct AgentEstimateEntry {
  std::string agent;
  double mean = 0.0;
  double std = 0.0;
  std::optional<double> ci_low, ci_high;
  int n_starts = 0;
  int n_excluded = 0;
  std::string status = "ok";
  std::optional<double> log_abs_value;
};

struct EstimatesFile {
  std::string method;
  std::string variant;
  std::string reward;  ///< empty if the file does not say (thesis format)
  double gamma = 0.99;
  std::optional<int> bootstrap_resamples;
  std::optional<unsigned long long> bootstrap_seed;
  std::optional<double> bootstrap_level;
  /// Start set of the estimates (data::start_set_name: eval | behaviour | track); empty = not
  /// recorded (the target's own evaluation starts).
  std::string start_set;
  std::vector<AgentEstimateEntry> agents;  ///< file order
};

/// An empty estimates file: method, variant, reward, gamma and, when bootstrap > 0, the bootstrap
/// settings (resamples, seed, level).
EstimatesFile make_estimates_file(const std::string& method, const std::string& variant, const std::string& reward,
                                  double gamma, int bootstrap = 0, unsigned long long bootstrap_seed = 0,
                                  double bootstrap_level = 0.95);

/// Writes atomically. Non-finite means (overflow) are written as null with log_abs_value.
void write_estimates(const std::filesystem::path& path, const EstimatesFile& file);
/// Throws IoError (eval.E010) on a missing/unparsable file, (eval.E011) on a missing or
/// non-numeric "mean" of an agent.
EstimatesFile read_estimates(const std::filesystem::path& path);
/// The JSON text write_estimates writes, and its inverse (`source` names the origin in errors;
/// a field of the wrong JSON type: IoError eval.E1430). Agents keep their file order.
std::string estimates_json_text(const EstimatesFile& file);
EstimatesFile parse_estimates(const std::string& text, const std::string& source);

/// Ground-truth means of one reward, file order. Throws IoError (eval.E012) on a missing or
/// unparsable file, ConfigError (eval.E013) when the reward is absent (listing those present),
/// IoError (eval.E014) on an agent without a numeric "mean".
/// What the file records with it: the discount (absent in older files) and the collection id.
struct GroundTruthColumn : std::vector<std::pair<std::string, double>> {
  std::string path;             ///< the file it was read from (for messages)
  std::optional<double> gamma;  ///< discount the returns were computed with; empty: not recorded
  std::string collection_id;    ///< collection of the eval data it was computed from; empty: unknown
};
GroundTruthColumn read_ground_truth(const std::filesystem::path& path, const std::string& reward);

/// Pairs ground truth and estimates over the ground-truth agents present in the estimates (GT
/// order). Estimates with a null mean (overflow) throw EstimationError (eval.E015) naming the agent.
struct Paired {
  std::vector<std::string> agents;
  Eigen::VectorXd truth, estimate;
  std::vector<std::string> missing;  ///< GT agents absent from the estimates
};
Paired pair_with_ground_truth(const std::vector<std::pair<std::string, double>>& truth, const EstimatesFile& est);
/// The scorers' entry: as above after checking that the ground truth's gamma is the estimates'
/// gamma (data::check_ground_truth_gamma: ConfigError data.E1704 when they differ).
Paired pair_with_ground_truth(const GroundTruthColumn& truth, const EstimatesFile& est);

}  // namespace f1ope::eval
