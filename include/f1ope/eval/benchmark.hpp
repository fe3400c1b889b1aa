// `f1ope_cli benchmark` job grid (issue 8, thesis §5): every method x reward x target x seed is
// one independent Job, cached on disk (job_cache.hpp) under a key of its inputs, run in
// parallel on a thread pool, and aggregated into SRC / R@1 / MAE mean +- population std over
// seeds (§5.1, metrics.hpp).
//
// Methods come from the method registry (registry.hpp): its declared settings say which keys
// enter a method's cache key (method_config_text), its family and seeds list which seeds a
// method runs (method_seeds). The model methods train their models inside the grid as shared
// artifacts (artifacts.hpp) under <out>/models/.
#pragma once

#include <cstdint>
#include <filesystem>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "f1ope/agents/stochastic_agent.hpp"
#include "f1ope/data/dataset.hpp"
#include "f1ope/eval/artifacts.hpp"
#include "f1ope/eval/job_cache.hpp"
#include "f1ope/eval/metrics.hpp"
#include "f1ope/ope/is/evaluation.hpp"
#include "f1ope/ope/start_groups.hpp"

namespace f1ope::eval {

/// One agent's IS result as an estimates-file entry: mean, starts, status; an overflowed estimate
/// becomes +inf with the largest per-start log|value|; bootstrap std and CI when present.
AgentEstimateEntry to_estimate_entry(const std::string& agent, const ope::is::AgentEstimate& a);

/// Largest `bootstrap` setting (resamples per job): beyond it a run takes hours, not minutes.
inline constexpr int kMaxBootstrap = 100000;

/// Benchmark configuration (a profile YAML, profiles/*.yaml, plus --set overrides).
struct BenchmarkConfig {
  std::string profile = "custom";
  std::vector<std::string> methods;  ///< registry names
  std::vector<std::string> rewards = {"progress", "checkpoint", "lifetime", "min_action"};
  std::vector<std::uint64_t> seeds = {0};
  std::string target = "all";  ///< "all" = every eval agent in one job, or one agent name
  double gamma = data::kDefaultGamma;
  std::string variant = "equations";                       ///< IS variant (equations | thesis-code)
  double radius = ope::StartGroupOptions{}.radius;         ///< r_start [m] (§4.3.6)
  int min_group = ope::StartGroupOptions{}.min_size;
  std::string group_fallback = "error";                    ///< error|nearest
  int t_start = ope::is::Options{}.mean_t_start;           ///< PDWIS (Mean)
  int bootstrap = 0;                     ///< bootstrap resamples per job (seeded by the job seed), <= kMaxBootstrap
  double level = 0.95;                   ///< CI level of the bootstrap
  std::string logprob_clip;              ///< "lo,hi": per-dim log-prob clip before summing ("" = none)
  std::string model;                     ///< trained model file instead of training one ("" = train)
  std::map<std::string, std::string> params;  ///< method-specific settings (params.<key>)
  /// With target "all": one job per evaluation agent instead of one job for all of them (the
  /// grid then needs the target names, see make_grid), so a grid splits finely over machines.
  bool split_targets = false;
  // Dataset step (used only when the data directory lacks train.h5/eval.h5/ground_truth.json).
  std::string world = "worlds/real.yaml";                 ///< world YAML of the collection
  /// Several world YAMLs (e.g. the gap-severity family real-mild, real, real-harsh): `benchmark`
  /// then runs the profile once per world (world = each entry, its own dataset and cache under
  /// <out>/worlds/<stem>/) and writes the "estimator quality vs gap severity" report
  /// (gap_severity.hpp). Empty: the single `world`.
  std::vector<std::string> worlds;
  std::string map = "maps/lab_circuit/lab_circuit.yaml";  ///< map YAML (also the PP racelines)
  std::uint64_t dataset_seed = 0;
  double dataset_scale = 1.0;  ///< trajectories per agent multiplier (dataset build --scale)
  // Slurm executor (`--executor slurm`, docs/cluster.md); the command line's options win. Never in
  // a cache key.
  std::string slurm_partition, slurm_account, slurm_qos;
  std::vector<std::string> slurm_flags;  ///< extra sbatch flags (comma-separated in --set)
};

/// Loads a profile YAML. Throws IoError (eval.E110) on a missing/unparsable file, ConfigError
/// (eval.E111) on an unknown key or a bad value (naming the key).
BenchmarkConfig load_profile(const std::filesystem::path& path);
/// Applies one `key=value` override (same keys as the YAML; lists comma-separated, e.g.
/// `seeds=0,1,2`; `params.K=V`). Throws ConfigError (eval.E112) on a malformed pair, (eval.E111)
/// on an unknown key or bad value.
void apply_override(BenchmarkConfig& cfg, const std::string& key_value);
/// Canonical text of the method-relevant settings (enters the cache key and the report): the
/// method name and every setting the registry says it reads (MethodInfo::settings), resolved
/// (defaults included), except runtime-only ones (fqe_checkpoint_every) and the seeds lists.
std::string method_config_text(const BenchmarkConfig& cfg, const std::string& method);

/// Thesis family of a registered method (§5.3): "Simulation", "Model-based", "FQE", "IS", "DR",
/// or "" for a name that is not registered.
std::string method_family(const std::string& method);
/// Seeds of a method's jobs: its registered seeds list (params.mb_seeds for Model-based,
/// params.fqe_seeds for FQE and DR, params.is_seeds for IS; comma-separated) when set, else
/// `seeds`. The lists never enter a cache key (each job's own seed does). Throws ConfigError
/// (eval.E111) on a malformed list.
std::vector<std::uint64_t> method_seeds(const BenchmarkConfig& cfg, const std::string& method);

struct Job {
  std::string method, reward, target = "all";
  std::uint64_t seed = 0;
  /// "<method>/<reward>/<target>/seed<seed>", the name matched by --only.
  std::string id() const;
};

/// Grid in method-major order (method, reward, target, seed); methods by their canonical names
/// (a display name or alias in `methods` is accepted). With split_targets and target "all", one
/// job per name of `targets` (the evaluation agents, in dataset order). Throws ConfigError
/// (eval.E113) on an empty methods/rewards/seeds list, an unknown reward, or split_targets without
/// target names; (eval.E1502) on an unknown method and (eval.E1503/E1504) on an unknown or invalid
/// setting (registry.hpp).
std::vector<Job> make_grid(const BenchmarkConfig& cfg, const std::vector<std::string>& targets = {});
/// Shell-style glob (`*`, `?`) over the whole string.
bool glob_match(const std::string& pattern, const std::string& text);
/// Jobs whose id matches the glob; a pattern without wildcards matches as a substring.
std::vector<Job> filter_jobs(const std::vector<Job>& jobs, const std::string& pattern);

/// Inputs every job reads (shared read-only across threads).
struct BenchmarkInputs {
  data::Dataset train, eval;
  std::filesystem::path train_path, eval_path, ground_truth_path;
  std::string map_path;  ///< map YAML of Pure Pursuit racelines (empty: the eval dataset's)
  std::string data_hash;  ///< hash of the three files' contents
  std::string train_hash;  ///< hash of train.h5 (key of the models trained on it)
  /// Trained models and derived values shared by jobs (null: the model methods use a
  /// process-wide memory-only store). cmd_benchmark sets <out>/models.
  std::shared_ptr<ArtifactStore> artifacts;
};
/// Reads train.h5, eval.h5 and ground_truth.json from a directory and hashes them.
BenchmarkInputs load_inputs(const std::filesystem::path& data_dir, const std::string& map_path = {});
/// Inputs from two dataset files (`estimate`, `train-*`): `train_path` may be empty for methods
/// that do not read training data; no ground truth. Hashes as load_inputs.
BenchmarkInputs load_dataset_inputs(const std::filesystem::path& train_path, const std::filesystem::path& eval_path,
                                    const std::string& map_path = {});

/// Per-target inputs of a job (§4.3.6), shared by every method: the target agent, the
/// training-trajectory start groups of each of its eval starts, its eval starts (x, y) [m], and its
/// per-dim log-probs of the logged training actions (N_train x 2).
struct TargetInputs {
  std::string name;
  std::shared_ptr<const void> keep_alive;  ///< owns the map a Pure Pursuit agent's raceline lives in
  std::unique_ptr<agents::StochasticAgent> agent;
  std::vector<ope::RowSet> groups;
  Eigen::MatrixXd eval_starts, target_log_prob;
};
/// Targets of a job ("all": every eval agent, else the named one). Throws ConfigError (eval.E120
/// no eval agent, E121 unknown target, E122 PP target without a map), EstimationError (E123 no
/// eval trajectories, E124 NaN log-prob) and the start-grouping errors (ope.E02x).
std::vector<TargetInputs> prepare_targets(const BenchmarkInputs& in, const BenchmarkConfig& cfg, const Job& job);

/// Cache key: data hash, method config, job identity, f1ope version.
std::string job_key(const Job& job, const BenchmarkConfig& cfg, const std::string& data_hash);

/// A method's run function (registry.hpp): the estimates of one job.
using MethodFn = std::function<EstimatesFile(const BenchmarkInputs&, const BenchmarkConfig&, const Job&)>;
/// Registered method names (canonical names, report order).
std::vector<std::string> benchmark_methods();
/// Runs one job through the registry (the service behind `estimate`, `benchmark` and the Python
/// package): validates the settings, resolves the method name, runs it. Throws ConfigError
/// (eval.E1502) on an unknown method, (eval.E1503/E1504) on an unknown or invalid setting.
EstimatesFile run_method(const BenchmarkInputs& in, const BenchmarkConfig& cfg, const Job& job);

struct RunStats {
  int total = 0, cached = 0, executed = 0;
};
/// Runs every job whose result is not in the cache with `n_threads` workers (each job computes
/// alone from its identity, so results never depend on scheduling); stores each result as soon
/// as it finishes. On a job exception the workers stop taking new jobs, finished results stay
/// stored, and the first exception is rethrown. `run` is called for uncached jobs only.
/// With n_threads > 1 every worker runs OpenMP code single-threaded (omp_set_num_threads(1): no
/// oversubscription), and a job that finds a shared artifact being computed by another worker
/// (ArtifactBusy) is re-queued behind the others instead of waiting; retried jobs wait.
/// `job_costs` (one per job, any unit; empty: equal costs) weigh the progress ETA: elapsed time x
/// cost left / cost done (core/progress.hpp).
/// ConfigError (eval.E117) unless n_threads >= 1 (`--jobs`; every executor).
void check_worker_count(int n_threads);
RunStats run_jobs(const std::vector<Job>& jobs, const std::vector<std::string>& keys, const JobCache& cache,
                  const std::function<EstimatesFile(const Job&)>& run, int n_threads, bool progress,
                  const std::vector<double>& job_costs = {});

/// Rough cost of a job in seconds of one core at the quick profile's settings, from a per-family
/// table scaled by the settings that drive it (params.mb_steps and the ensemble size for
/// Model-based, params.fqe_steps for FQE and DR). Only the ratios matter: they weigh the ETA.
double estimate_job_cost(const Job& job, const BenchmarkConfig& cfg);

/// One (method, reward) cell: per-seed metrics and their summary.
struct CellResult {
  std::string method, reward;
  std::vector<std::uint64_t> seeds;
  std::vector<std::optional<Metrics>> runs;  ///< per seed; nullopt when not scorable (see errors)
  std::vector<std::string> errors;           ///< per seed; why it is not scorable (e.g. IS overflow)
  std::vector<EstimatesFile> estimates;      ///< per seed (target "all" or merged targets)
  MetricsSummary summary;                    ///< over the scorable seeds (n = 0: none)
};
/// Groups job results by (method, reward), merges per-target jobs of one seed, scores each seed
/// against the ground truth and summarizes. A seed whose estimates cannot be scored (an overflow
/// estimate, fewer than 2 agents with ground truth) is recorded in `errors` and left out of the
/// summary. Size mismatch throws ShapeError (eval.E114).
std::vector<CellResult> aggregate(const std::vector<Job>& jobs, const std::vector<EstimatesFile>& results,
                                  const std::filesystem::path& ground_truth);

}  // namespace f1ope::eval
