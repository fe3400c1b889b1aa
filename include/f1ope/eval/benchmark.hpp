// `f1ope_cli benchmark` job grid (issue 8, thesis §5): every method x reward x target x seed is
// one independent Job, cached on disk (job_cache.hpp) under a key of its inputs, run in
// parallel on a thread pool, and aggregated into SRC / R@1 / MAE mean +- population std over
// seeds (§5.1, metrics.hpp).
//
// Methods are dispatched through a library registry (name -> MethodFn). Built in: the IS family
// (is, pdis, wis, phwis, hphwis, pdwis-c, pdwis-mean, pdwis-zero, tpdwis), simulation and the
// model-based methods (nm-mse, nm-ll, dm-mse, dm-ll, am, adm, nm-mse5, am5, dm-ll5, adm5;
// methods_mb.cpp), fqe-l2, fqe-dd and dr-is, dr-pdis, dr-wis, dr-tpdwis (methods_fqe.cpp). The
// model methods train their models inside the grid as shared artifacts (artifacts.hpp) under
// <out>/models/. Adding a method is one call: register_benchmark_method("name", fn).
//
// Method settings (params.<key>; a key with a family prefix enters only the cache keys of that
// family, see method_config_text): mb_* (dynamics-model training), rollout_* (MB and simulation
// rollouts), sim_* (simulation), fqe_* (FQE training; also DR, which uses FQE-DD), dr_* (DR).
// mb_seeds / fqe_seeds / is_seeds (lists) replace `seeds` for the MB / FQE+DR / IS families.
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


/// Benchmark configuration (a profile YAML, profiles/*.yaml, plus --set overrides).
struct BenchmarkConfig {
  std::string profile = "custom";
  std::vector<std::string> methods;  ///< registry names
  std::vector<std::string> rewards = {"progress", "checkpoint", "lifetime", "min_action"};
  std::vector<std::uint64_t> seeds = {0};
  std::string target = "all";  ///< "all" = every eval agent in one job, or one agent name
  double gamma = data::kDefaultGamma;
  std::string variant = "equations";  ///< IS variant (DECISIONS.md)
  double radius = 1.0;                ///< r_start [m] (§4.3.6)
  int min_group = 5;
  std::string group_fallback = "error";  ///< error|nearest
  int t_start = 15;                      ///< PDWIS (Mean)
  int bootstrap = 0;                     ///< bootstrap resamples per job (seeded by the job seed)
  std::map<std::string, std::string> params;  ///< method-specific settings (params.<key>)
  /// With target "all": one job per evaluation agent instead of one job for all of them (the
  /// grid then needs the target names, see make_grid), so a grid splits finely over machines.
  bool split_targets = false;
  // Dataset step (used only when the data directory lacks train.h5/eval.h5/ground_truth.json).
  std::string world = "worlds/real.yaml";                 ///< world YAML of the collection
  std::string map = "maps/lab_circuit/lab_circuit.yaml";  ///< map YAML (also the PP racelines)
  std::uint64_t dataset_seed = 0;
  double dataset_scale = 1.0;  ///< trajectories per agent multiplier (dataset build --scale)
};

/// Loads a profile YAML. Throws IoError (eval.E110) on a missing/unparsable file, ConfigError
/// (eval.E111) on an unknown key or a bad value (naming the key).
BenchmarkConfig load_profile(const std::filesystem::path& path);
/// Applies one `key=value` override (same keys as the YAML; lists comma-separated, e.g.
/// `seeds=0,1,2`; `params.K=V`). Throws ConfigError (eval.E112) on a malformed pair, (eval.E111)
/// on an unknown key or bad value.
void apply_override(BenchmarkConfig& cfg, const std::string& key_value);
/// Canonical text of the method-relevant settings (enters the cache key and the report).
/// Only the params.* keys relevant to the method enter: unprefixed keys for every method,
/// prefixed ones for their family (mb_/rollout_ for MB, sim_/rollout_ for simulation, fqe_ for FQE
/// and DR, dr_ for DR); the world path for MB/simulation; for FQE and DR the resolved
/// fqe_features (default included). Runtime-only keys (fqe_checkpoint_every) and the *_seeds
/// lists never enter.
std::string method_config_text(const BenchmarkConfig& cfg, const std::string& method);

/// Thesis family of a registry name (§5.3): "Simulation", "Model-based", "FQE", "IS", "DR", or
/// "" for a name outside the thesis's list.
std::string method_family(const std::string& method);
/// Seeds of a method's jobs: params.mb_seeds for Model-based, params.fqe_seeds for FQE and DR,
/// params.is_seeds for IS (comma-separated), else `seeds`. The *_seeds lists never enter a cache
/// key (each job's own seed does). Throws ConfigError (eval.E111) on a malformed list.
std::vector<std::uint64_t> method_seeds(const BenchmarkConfig& cfg, const std::string& method);

struct Job {
  std::string method, reward, target = "all";
  std::uint64_t seed = 0;
  /// "<method>/<reward>/<target>/seed<seed>", the name matched by --only.
  std::string id() const;
};

/// Grid in method-major order (method, reward, target, seed). With split_targets and target
/// "all", one job per name of `targets` (the evaluation agents, in dataset order). Throws
/// ConfigError (eval.E113) on an empty methods/rewards/seeds list, an unknown method (listing the
/// registered ones), an unknown reward, or split_targets without target names.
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

using MethodFn = std::function<EstimatesFile(const BenchmarkInputs&, const BenchmarkConfig&, const Job&)>;
/// Registers (or replaces) a method. Thread-safe w.r.t. other registrations, not w.r.t. runs.
void register_benchmark_method(const std::string& name, MethodFn fn);
/// Registered method names (sorted); IS family always present.
std::vector<std::string> benchmark_methods();
/// Runs one job through the registry. Throws ConfigError (eval.E113) on an unknown method.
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
