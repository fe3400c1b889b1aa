// Running the tasks of a benchmark task graph (task_graph.hpp): one task in this process
// (run_task: the body of every executor, local threads or a Slurm array element), which tasks are
// done (their outputs exist in the shared output folder), which are still needed, and the local
// executor (run_task_graph: N worker threads, list scheduling by the graph).
#pragma once

#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include "f1ope/eval/benchmark.hpp"
#include "f1ope/eval/job_cache.hpp"
#include "f1ope/eval/task_graph.hpp"

namespace f1ope::eval {

/// What a task needs to run. The dataset and report tasks call back into the front end (the
/// collection and the report writer are steps of `benchmark`, not of one job).
struct TaskContext {
  const BenchmarkConfig* cfg = nullptr;
  std::filesystem::path out;
  BenchmarkInputs* inputs = nullptr;  ///< loaded (every task but dataset needs them)
  const JobCache* cache = nullptr;
  std::function<void()> build_dataset, write_report;
};

/// True when every output of the task exists under ctx.out (an ensemble member also counts as done
/// when the joined ensemble exists; a task with unknown file names, "KEY" placeholders, is never
/// done).
bool task_done(const Task& task, const std::filesystem::path& out);
/// Tasks that still have to run for the graph's jobs: estimate tasks with a job missing in the
/// cache, the trainings they depend on whose outputs are missing (transitively), the dataset task
/// if its outputs are missing, the report task if anything else is missing or it is not done.
std::vector<char> needed_tasks(const TaskGraph& g, const std::filesystem::path& out);

struct TaskRunStats {
  int jobs_executed = 0, jobs_cached = 0;
};
/// Runs task `i` of the graph in this process. An estimate task runs its jobs missing from the
/// cache and stores each result as soon as it is done; a training stores its model under
/// <out>/models (atomic rename), an ensemble member as <model>.member<k>.bin until the join task
/// combines the members (and removes their files). Throws what the job throws; Interrupted
/// (core/stop_request.hpp) when a stop was requested inside an FQE training (its checkpoint saved).
TaskRunStats run_task(const TaskGraph& g, std::size_t i, TaskContext& ctx);

/// The local executor: the `needed` tasks (needed_tasks) on `n_threads` worker threads; a task
/// starts once its dependencies are done, ready tasks by longest remaining path first (the list
/// scheduler of simulate_wall). With n_threads > 1 every worker runs OpenMP code single-threaded.
/// On an exception the workers take no new task, finished tasks stay stored and the first
/// exception is rethrown. Results never depend on the thread count or the order.
TaskRunStats run_task_graph(const TaskGraph& g, const std::vector<char>& needed,
                            const std::function<TaskRunStats(std::size_t)>& run, int n_threads, bool progress);

}  // namespace f1ope::eval
