// The Slurm executor of the benchmark task graph (issue 18, docs/cluster.md): one sbatch job array
// per stage and resource class, `--dependency=afterok` on the arrays holding a task's
// dependencies, per-task resources (cores, memory, a time limit from the cost estimate with a
// margin), `--requeue` and `--signal=TERM@S` so a pre-empted or time-limited task checkpoints
// and continues when requeued. Every array element runs `f1ope_cli benchmark ... --run-tasks FILE
// --task-index $SLURM_ARRAY_TASK_ID` on the shared output folder (atomic renames as everywhere).
//
// Files under <out>/slurm/: <n>-<stage>-<k>.sbatch and .tasks (the tasks of each array element,
// one line per element), logs/<n>-<stage>-<k>-<jobid>_<index>.log, submissions.tsv (job id, array
// index, task ids, log of every submitted element) and failed/<task> (error and log of a task that
// failed). Submitting again skips the tasks whose outputs exist and those in a live array element.
#pragma once

#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include "f1ope/eval/task_graph.hpp"

namespace f1ope::eval {

struct SlurmOptions {
  std::string partition, account, qos;  ///< "" = the cluster's default
  std::vector<std::string> extra;       ///< further sbatch flags, one per entry ("--constraint=avx2")
  std::vector<std::string> setup;       ///< shell lines before the command (e.g. "module load hdf5")
  std::string cli;                      ///< absolute path of f1ope_cli
  std::vector<std::string> args;        ///< `benchmark` arguments that rebuild the same graph
  double chunk_s = 60.0;       ///< pack tasks into array elements of at least this cost (seconds of wall)
  double time_margin = 2.0;    ///< time limit = margin x predicted element wall + 5 min
  int signal_s = 60;           ///< SIGTERM this many seconds before the limit (--signal=TERM@S)
  int max_array = 1000;        ///< at most this many elements per array (Slurm's default MaxArraySize - 1)
};

/// Output of one shell command.
struct CommandResult {
  int status = -1;  ///< exit status (-1: could not run)
  std::string out;  ///< stdout (stderr joined)
};
CommandResult run_command(const std::string& command);
/// Single-quoted for sh.
std::string shell_quote(const std::string& s);

/// A live element of the queue (squeue -r): state (RUNNING, PENDING, ...) and reason.
struct QueueEntry {
  std::string state, reason;
};
/// The queue by job id ("123_4" for array elements); false when squeue fails (no Slurm, or the
/// controller does not answer).
bool slurm_queue(std::map<std::string, QueueEntry>* queue);

struct SlurmSubmitResult {
  int arrays = 0, elements = 0, tasks = 0;  ///< submitted now
  int done = 0, live = 0;                   ///< skipped: outputs exist / in a live array element
  std::vector<std::string> job_ids;
  std::string text;  ///< one line per array (stage, job id, elements, resources, dependency)
};
/// Writes and submits the arrays of every task still needed (needed_tasks) that is not in a live
/// element. Throws IoError (eval.E1715) when sbatch fails (its output in the message).
SlurmSubmitResult submit_slurm(const TaskGraph& g, const std::filesystem::path& out, const SlurmOptions& opt);

struct StageStatus {
  std::string stage;
  int done = 0, running = 0, pending = 0, failed = 0, unsubmitted = 0;
};
struct FailedTask {
  std::string id, log, error;
};
struct SlurmStatus {
  std::vector<StageStatus> stages;  ///< in stage order (stages without tasks left out)
  std::vector<FailedTask> failed;
  bool complete = false;  ///< every task done
  bool active = false;    ///< some task running or pending in the queue (or the queue did not answer)
  std::string text;       ///< the table `benchmark --status` prints
};
/// Status of every task from the outputs, the queue and the failure markers.
SlurmStatus slurm_status(const TaskGraph& g, const std::filesystem::path& out);

/// Task ids of line `index` of a .tasks file. Throws IoError (eval.E1716) on a missing file or line.
std::vector<std::string> read_task_line(const std::filesystem::path& tasks_file, int index);
/// Records / clears the failure of a task (run by the array element).
void mark_task_failed(const std::filesystem::path& out, const std::string& task, const std::string& error,
                      const std::string& log);
void clear_task_failed(const std::filesystem::path& out, const std::string& task);

}  // namespace f1ope::eval
