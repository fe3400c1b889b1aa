// The benchmark grid as a dependency graph (issue 18): every unit of work of `f1ope_cli benchmark`
// is a Task with its inputs, outputs, dependencies and a cost estimate, so one graph serves every
// executor (local threads, Slurm job arrays, docs/cluster.md) and the planner (`--plan`).
//
// Stages, in dependency order:
//   dataset    build train.h5 / eval.h5 / ground_truth.json (only when the data directory lacks them)
//   mb-train   one dynamics-model training; an ensemble of E trains as E member tasks (§7.4: each
//              member its own initialisation and bootstrap stream, DynamicsModel::train_members)
//   mb-join    combines the E members into the ensemble file (bit-identical to training it whole)
//   fqe-train  one FQE model (variant, reward, target, seed), checkpointed, resumable
//   estimate   the grid jobs that share in-memory values (a model's rollouts serve the 4 rewards, an
//              FQE-DD model's Q/V values the 4 DR methods, a target's log-probs the IS methods), so
//              they run in one process
//   report     results.json / results.csv / report.md once every job has a result
//
// Costs are seconds of one core, from per-step costs measured on this project's machine
// (docs/cluster.md, "Cost model"); wall time of a task on c cores is cost / speedup(c).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "f1ope/eval/benchmark.hpp"

namespace f1ope::eval {

enum class TaskKind { kDataset = 0, kMbTrain, kMbJoin, kFqeTrain, kEstimate, kReport };
/// "dataset", "mb-train", "mb-join", "fqe-train", "estimate", "report" (also the Slurm stage names).
std::string task_kind_name(TaskKind kind);
/// Every stage in dependency order.
const std::vector<TaskKind>& task_stages();

struct Task {
  std::string id;  ///< "mb-train/adm5/seed0/member2", "fqe-train/dd/progress/<target>/seed0", "estimate/..."
  TaskKind kind = TaskKind::kEstimate;
  std::string family;  ///< cost family: "Dataset", "Model-based", "FQE", "IS", "DR", "Simulation", "Report"
  // Identity of a training task.
  std::string method;   ///< mb: the registry method (its model kind and ensemble size)
  std::string variant;  ///< fqe: "l2" | "dd"
  std::string reward, target;
  std::uint64_t seed = 0;
  int member = -1;    ///< mb-train of an ensemble: the member index; -1: the whole (single) model
  int ensemble = 1;   ///< mb: ensemble size of the model
  std::vector<std::size_t> jobs;  ///< estimate: indices into TaskGraph::jobs
  std::vector<std::size_t> deps;  ///< indices into TaskGraph::tasks (always smaller than this task's)
  std::vector<std::string> inputs, outputs;  ///< paths relative to the output folder (data: "data/...")
  double cost = 0.0;  ///< seconds of one core
  int cpus = 1;       ///< cores the task uses (its OpenMP threads)
  double mem_mb = 0.0;  ///< memory to request (measured peak RSS with margin)
};

struct TaskGraph {
  std::vector<Job> jobs;
  std::vector<Task> tasks;  ///< topologically ordered (deps before dependents)
};

/// What the graph builder needs besides the config and the jobs.
struct TaskGraphOptions {
  bool dataset = false;               ///< add the dataset task (the data directory lacks the files)
  std::string data_dir = "data";      ///< data directory as the outputs name it (relative to out)
  std::vector<std::string> targets;   ///< evaluation agents (target "all" trains one FQE model per agent)
  /// When set: the real output file names (model keys need the train.h5 hash); else placeholders
  /// ("models/mb-adm5-seed0-KEY.bin").
  const BenchmarkInputs* inputs = nullptr;
  /// Cores of a training task longer than a minute (1 or 2: 2 shortens the critical path by the
  /// measured 2-thread speedup, 1 gives the most throughput per core).
  int training_cpus = 1;
  /// Add the report task (false for a subset of the grid, `--only`: no report until the grid is
  /// complete).
  bool report = true;
};

/// Builds the graph of `jobs` (a make_grid result, possibly filtered by --only). Training tasks are
/// shared by every job that needs them; a method with a `model` file needs no training. Throws
/// ConfigError (eval.E1710) when a job of target "all" needs per-target models but no targets are
/// given.
TaskGraph make_task_graph(const BenchmarkConfig& cfg, const std::vector<Job>& jobs, const TaskGraphOptions& opt);

/// Per-step and per-job costs of the cost model (seconds of one core, measured: docs/cluster.md).
/// Dynamics-model training step of a model kind at the given widths and batch.
double mb_step_cost(const std::string& model_kind, const std::vector<int>& hidden, int batch);
/// FQE training step ("l2" | "dd") at the given widths and batch.
double fqe_step_cost(const std::string& variant, const std::vector<int>& hidden, int batch);
/// One grid job after its models exist, per target agent (IS with bootstrap: its resamples),
/// without the values its estimate group shares ...
double job_cost_per_target(const Job& job, const BenchmarkConfig& cfg);
/// ... which the group's first job of a family pays once per target (rollouts, log-probs, Q/V values).
double shared_cost_per_target(const Job& job);
/// Wall-time speedup of a task on `cpus` cores (1 core: 1).
double cpu_speedup(int cpus);
/// Wall seconds of a task on its cores.
double task_wall(const Task& t);

/// Longest path through the graph by wall time: the task indices from a source to a sink.
std::vector<std::size_t> critical_path(const TaskGraph& g);
/// Wall seconds of a path.
double path_wall(const TaskGraph& g, const std::vector<std::size_t>& path);
/// Wall time of the graph on `workers` machines of `cores_per_worker` cores each: list scheduling
/// (ready tasks by longest remaining path first, first machine with enough free cores; a task
/// needing more cores than a machine has takes a whole machine). Throws ConfigError (eval.E1711)
/// on workers < 1 or cores < 1.
double simulate_wall(const TaskGraph& g, int workers, int cores_per_worker);
/// Longest remaining path (wall seconds, the task's own included) of every task: the list
/// scheduler's priority.
std::vector<double> bottom_levels(const TaskGraph& g);

/// The graph as JSON (schema f1ope.plan.v1: tasks with id, stage, family, deps (ids), inputs,
/// outputs, jobs (ids), cost_s, cpus, mem_mb; a summary with CPU-hours per family, the critical
/// path and the predicted wall on 1/8/64/512 two-core workers).
std::string plan_json(const TaskGraph& g, const BenchmarkConfig& cfg);
/// The plan summary as text (`--plan` prints it).
std::string plan_summary(const TaskGraph& g);

}  // namespace f1ope::eval
