// `f1ope_cli benchmark`: the OPE benchmark grid of §5 (issue 8). Steps: dataset (reuse --data-dir
// with train.h5/eval.h5/ground_truth.json, else build it in-process with the library's
// data::build_benchmark_dataset into <out>/data) -> every method x reward x target x seed job
// (eval/benchmark.hpp), each cached as <out>/jobs/<key>.json -> metrics over seeds -> report dir
// (results.json, results.csv, report.md). Rerunning skips finished jobs; `--only` runs a subset;
// the report is written whenever every job of the grid has a result in the cache (so a grid split
// over machines is reported after their jobs/ directories are merged). Methods: the method
// registry (eval/registry.hpp; MB / FQE / DR train their models inside the grid under
// <out>/models, see eval/methods.hpp).
#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <thread>
#include <filesystem>
#include <iomanip>
#include <iostream>
#include <memory>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include "command_registry.hpp"
#include "f1ope/core/data_dir.hpp"
#include "f1ope/core/error.hpp"
#include "f1ope/data/benchmark_dataset.hpp"
#include "f1ope/data/hdf5_io.hpp"
#include "f1ope/data/protocol.hpp"
#include "f1ope/data/ground_truth.hpp"
#include "f1ope/eval/benchmark.hpp"
#include "f1ope/eval/gap_severity.hpp"
#include "f1ope/eval/job_cache.hpp"
#include "f1ope/eval/report.hpp"
#include "f1ope/eval/slurm.hpp"
#include "f1ope/eval/task_graph.hpp"
#include "f1ope/eval/task_runner.hpp"
#include "f1ope/core/atomic_file.hpp"
#include "f1ope/core/stop_request.hpp"
#include "settings_options.hpp"

namespace {

using namespace f1ope;
namespace fs = std::filesystem;

struct BenchmarkArgs {
  std::string profile = "quick", out = "out/benchmark", data_dir, only, worlds;
  std::vector<std::string> sets;
  int jobs = 1;
  bool list_jobs = false, quiet = false;
  // Task graph and executors (issue 18, docs/cluster.md).
  std::string plan, executor = "local", run_tasks;
  int task_index = -1;
  bool status = false, wait = false;
  std::string partition, account, qos;
  std::vector<std::string> sbatch_flags, slurm_setup;
  double slurm_chunk = 60.0;
  int training_cpus = 1;
};

bool has_data(const fs::path& d) {
  return fs::is_regular_file(d / "train.h5") && fs::is_regular_file(d / "eval.h5") &&
         fs::is_regular_file(d / "ground_truth.json");
}

// Dataset step: the library's collection service (the one `dataset build` runs).
void build_dataset(const eval::BenchmarkConfig& cfg, const fs::path& dir, int jobs, bool quiet) {
  data::BenchmarkDatasetOptions o;
  o.world = cfg.world;
  o.map = cfg.map;
  o.out = dir;
  o.seed = cfg.dataset_seed;
  o.scale = cfg.dataset_scale;
  o.threads = jobs;
  o.quiet = quiet;
  std::cout << "benchmark: building the dataset into " << dir.string() << " (world " << cfg.world << ", map "
            << cfg.map << ", seed " << cfg.dataset_seed << ", scale " << cfg.dataset_scale << ")\n"
            << std::flush;
  const data::BenchmarkDatasetSummary s = data::build_benchmark_dataset(o);
  std::cout << s.text << std::flush;
}

// Evaluation agents for split_targets: the dataset's when it exists, else the protocol's plan
// (so --list-jobs works before the dataset is built).
std::vector<std::string> eval_targets(const eval::BenchmarkConfig& cfg, const fs::path& data_dir) {
  if (fs::is_regular_file(data_dir / "eval.h5"))
    return data::read_dataset(data_dir / "eval.h5").agent_names(data::AgentRole::kEval);
  data::ProtocolOptions po;
  po.seed = cfg.dataset_seed;
  po.scale = cfg.dataset_scale;
  std::vector<std::string> names;
  for (const auto& ag : data::make_collection_plan(po).eval.agents) names.push_back(ag.name);
  return names;
}

// The benchmark's arguments that rebuild the same graph in another process (a Slurm element).
std::vector<std::string> graph_args(const BenchmarkArgs& a, const fs::path& profile) {
  std::vector<std::string> v = {"--profile", fs::absolute(profile).string(), "--out", fs::absolute(a.out).string(),
                                "--quiet"};
  if (!a.data_dir.empty()) v.insert(v.end(), {"--data-dir", fs::absolute(a.data_dir).string()});
  if (!a.only.empty()) v.insert(v.end(), {"--only", a.only});
  for (const auto& kv : a.sets) v.insert(v.end(), {"--set", kv});
  v.insert(v.end(), {"--training-cpus", std::to_string(a.training_cpus)});
  return v;
}

std::string self_executable() {
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  return ec ? std::string("f1ope_cli") : exe.string();
}

// Report once the whole grid is in the cache: its cells; nullopt (and a message) otherwise.
std::optional<std::vector<eval::CellResult>> write_benchmark_report(const std::vector<eval::Job>& grid, const eval::BenchmarkConfig& cfg,
                            const eval::BenchmarkInputs& inputs, const eval::JobCache& cache, const fs::path& out) {
  std::vector<eval::EstimatesFile> results;
  int missing = 0;
  for (const auto& j : grid) {
    auto r = cache.load(eval::job_key(j, cfg, inputs.data_hash));
    if (r)
      results.push_back(std::move(*r));
    else
      ++missing;
  }
  if (missing > 0) {
    std::cout << "benchmark: " << missing << " of " << grid.size()
              << " grid jobs have no result yet; the report is written when the grid is complete\n";
    return std::nullopt;
  }
  std::vector<eval::CellResult> cells = eval::aggregate(grid, results, inputs.ground_truth_path);
  const eval::ReportFiles report = eval::write_report(out, cells, cfg, inputs);
  for (const auto& r : eval::report_rewards(cells))
    std::cout << "\nreward " << r << "\n" << eval::reward_table_markdown(cells, r);
  std::cout << "\nwrote " << (out / "results.json").string() << ", " << (out / "results.csv").string() << ", "
            << (out / "report.md").string() << " and " << report.pngs.size() << " plots\n";
  for (const auto& n : report.notes) std::cout << "benchmark: note: " << n << "\n";
  return cells;
}

// Inputs of the grid with the artifact store under <out>/models; the ground truth's gamma checked.
eval::BenchmarkInputs grid_inputs(const eval::BenchmarkConfig& cfg, const fs::path& data_dir, const fs::path& out) {
  eval::BenchmarkInputs inputs = eval::load_inputs(data_dir, cfg.map);
  // Before any work: the ground truth must be of the profile's gamma (scores would be meaningless).
  data::check_ground_truth_gamma(data::read_ground_truth(inputs.ground_truth_path).gamma,
                                 inputs.ground_truth_path.string(), cfg.gamma, "benchmark");
  inputs.artifacts = std::make_shared<eval::ArtifactStore>(out / "models");
  return inputs;
}

// Data files as the task outputs name them: relative to <out> when inside it.
std::string data_dir_name(const fs::path& out, const fs::path& data_dir) {
  const fs::path rel = fs::absolute(data_dir).lexically_relative(fs::absolute(out));
  return !rel.empty() && rel.begin()->string() != ".." ? rel.string() : fs::absolute(data_dir).string();
}

// One Slurm array element: the tasks of line --task-index of --run-tasks, in order.
void run_task_list(const BenchmarkArgs& a, const eval::BenchmarkConfig& cfg, const std::vector<eval::Job>& grid,
                   const std::vector<eval::Job>& jobs, const fs::path& data_dir) {
  install_stop_on_sigterm();  // a pre-empted task checkpoints and exits 75; the script requeues it
  const fs::path out = a.out;
  const std::vector<std::string> ids = eval::read_task_line(a.run_tasks, a.task_index);
  const char* log_env = std::getenv("F1OPE_TASK_LOG");
  const std::string log = log_env ? log_env : "(no log: run outside Slurm)";
  std::string current;
  try {
    std::unique_ptr<eval::BenchmarkInputs> inputs;
    std::unique_ptr<eval::JobCache> cache;
    eval::TaskGraph graph;
    const auto t0 = std::chrono::steady_clock::now();
    for (const std::string& id : ids) {
      current = id;
      const auto ts = std::chrono::steady_clock::now();
      if (id == "dataset") {
        if (!has_data(data_dir)) build_dataset(cfg, data_dir, 1, a.quiet);
      } else {
        if (!inputs) {
          if (!has_data(data_dir))
            F1OPE_THROW(IoError, "cli.E1720", "task ", id, ": the dataset ", data_dir.string(), " is missing");
          inputs = std::make_unique<eval::BenchmarkInputs>(grid_inputs(cfg, data_dir, out));
          cache = std::make_unique<eval::JobCache>(out);
          eval::TaskGraphOptions go;
          go.data_dir = data_dir_name(out, data_dir);
          go.targets = eval_targets(cfg, data_dir);
          go.inputs = inputs.get();
          go.training_cpus = a.training_cpus;
    go.report = jobs.size() == grid.size();
          graph = eval::make_task_graph(cfg, jobs, go);
        }
        std::size_t i = graph.tasks.size();
        for (std::size_t k = 0; k < graph.tasks.size(); ++k)
          if (graph.tasks[k].id == id) i = k;
        if (i == graph.tasks.size())
          F1OPE_THROW(ConfigError, "cli.E1721", "task '", id, "' is not in the graph of these arguments");
        eval::TaskContext ctx;
        ctx.cfg = &cfg;
        ctx.out = out;
        ctx.inputs = inputs.get();
        ctx.cache = cache.get();
        ctx.write_report = [&] {
          if (!write_benchmark_report(grid, cfg, *inputs, *cache, out))
            F1OPE_THROW(EstimationError, "cli.E1722", "report: grid jobs are missing");
        };
        const eval::TaskRunStats st = eval::run_task(graph, i, ctx);
        std::cout << "benchmark: task " << id << " done in " << std::setprecision(3)
                  << std::chrono::duration<double>(std::chrono::steady_clock::now() - ts).count() << " s ("
                  << st.jobs_executed << " jobs executed, " << st.jobs_cached << " cached)\n"
                  << std::flush;
      }
      eval::clear_task_failed(out, id);
    }
    std::cout << "benchmark: " << ids.size() << " task(s) in "
              << std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() << " s\n";
  } catch (const Interrupted& e) {
    std::cout << "benchmark: task " << current << " interrupted: " << e.what() << "\n" << std::flush;
    throw;
  } catch (const std::exception& e) {
    eval::mark_task_failed(out, current, e.what(), log);
    throw;
  }
}

// One world's grid: dataset, tasks (local threads or Slurm arrays), report into `out`. Returns the
// cells when the whole grid has a result (the report was written), else nullopt.
std::optional<std::vector<eval::CellResult>> run_world(const BenchmarkArgs& a, const eval::BenchmarkConfig& cfg,
                                                       const fs::path& profile, const fs::path& out,
                                                       const fs::path& data_dir, bool data_given,
                                                       eval::BenchmarkInputs* loaded) {
  const std::vector<std::string> targets = eval_targets(cfg, data_dir);
  const std::vector<eval::Job> grid =
      eval::make_grid(cfg, cfg.split_targets && cfg.target == "all" ? targets : std::vector<std::string>{});
  const std::vector<eval::Job> jobs = a.only.empty() ? grid : eval::filter_jobs(grid, a.only);
  if (a.list_jobs) {
    for (const auto& j : jobs) std::cout << j.id() << "\n";
    std::cerr << jobs.size() << " of " << grid.size() << " jobs (profile " << cfg.profile << ")\n";
    return std::nullopt;
  }
  if (jobs.empty()) F1OPE_THROW(ConfigError, "cli.E703", "--only '", a.only, "': matches none of the ", grid.size(), " jobs");
  if (!a.run_tasks.empty()) {
    run_task_list(a, cfg, grid, jobs, data_dir);
    return std::nullopt;
  }

  // The graph as the planner, --status and the Slurm executor see it: with the dataset task when the
  // data are missing, real file names when they exist.
  const bool data_present = has_data(data_dir);
  if (!a.plan.empty() || a.status || a.executor == "slurm") {
    if (!data_present && data_given)
      F1OPE_THROW(IoError, "cli.E704", "--data-dir ", data_dir.string(),
                  ": needs train.h5, eval.h5 and ground_truth.json");
    std::unique_ptr<eval::BenchmarkInputs> inputs;
    if (data_present) inputs = std::make_unique<eval::BenchmarkInputs>(grid_inputs(cfg, data_dir, out));
    eval::TaskGraphOptions go;
    go.dataset = !data_present;
    go.data_dir = data_dir_name(out, data_dir);
    go.targets = targets;
    go.inputs = inputs.get();
    go.training_cpus = a.training_cpus;
    go.report = jobs.size() == grid.size();
    eval::TaskGraph graph = eval::make_task_graph(cfg, jobs, go);
    if (!a.plan.empty()) {
      write_file_atomically(a.plan, eval::plan_json(graph, cfg));
      std::cout << eval::plan_summary(graph) << "wrote " << a.plan << "\n";
      return std::nullopt;
    }
    if (a.status) {
      std::cout << eval::slurm_status(graph, out).text;
      return std::nullopt;
    }
    eval::SlurmOptions so;
    so.partition = a.partition.empty() ? cfg.slurm_partition : a.partition;
    so.account = a.account.empty() ? cfg.slurm_account : a.account;
    so.qos = a.qos.empty() ? cfg.slurm_qos : a.qos;
    so.extra = cfg.slurm_flags;
    so.extra.insert(so.extra.end(), a.sbatch_flags.begin(), a.sbatch_flags.end());
    so.setup = a.slurm_setup;
    so.cli = self_executable();
    so.args = graph_args(a, profile);
    so.chunk_s = a.slurm_chunk;
    fs::create_directories(out);
    const eval::SlurmSubmitResult r = eval::submit_slurm(graph, out, so);
    std::cout << r.text << "slurm: submitted " << r.tasks << " tasks in " << r.arrays << " arrays (" << r.elements
              << " elements); skipped " << r.done << " done, " << r.live << " in live jobs\n"
              << std::flush;
    if (!a.wait) return std::nullopt;
    const auto t0 = std::chrono::steady_clock::now();
    int idle = 0;  // consecutive polls with nothing queued (a just-finished element may still write)
    for (;;) {
      std::this_thread::sleep_for(std::chrono::seconds(2));
      if (go.dataset && has_data(data_dir)) {  // the dataset task is done: the real file names
        inputs = std::make_unique<eval::BenchmarkInputs>(grid_inputs(cfg, data_dir, out));
        go.dataset = false;
        go.inputs = inputs.get();
        graph = eval::make_task_graph(cfg, jobs, go);
      }
      const eval::SlurmStatus st = eval::slurm_status(graph, out);
      idle = st.active ? 0 : idle + 1;
      if (st.complete || idle >= 3) {
        std::cout << st.text << "slurm: waited "
                  << std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() << " s\n";
        if (!st.complete)
          F1OPE_THROW(EstimationError, "cli.E1724", "benchmark via Slurm ended incomplete: ", st.failed.size(),
                      " failed task(s) (see --status)");
        return std::nullopt;
      }
    }
  }

  if (!data_present) {
    if (data_given)
      F1OPE_THROW(IoError, "cli.E704", "--data-dir ", data_dir.string(),
                  ": needs train.h5, eval.h5 and ground_truth.json");
    build_dataset(cfg, data_dir, a.jobs, a.quiet);
  }
  eval::BenchmarkInputs inputs = grid_inputs(cfg, data_dir, out);
  const eval::JobCache cache(out);
  std::cout << "benchmark: profile " << cfg.profile << " (" << profile.string() << "), " << jobs.size() << " of "
            << grid.size() << " jobs, " << a.jobs << " worker(s), cache " << cache.dir().string() << "\n"
            << std::flush;
  install_stop_on_sigterm();  // SIGTERM: running FQE trainings checkpoint, no new task starts
  const auto t0 = std::chrono::steady_clock::now();
  // The local executor: the graph's tasks (trainings, joins, estimate groups) on --jobs threads.
  eval::TaskGraphOptions go;
  go.data_dir = data_dir_name(out, data_dir);
  go.targets = targets;
  go.inputs = &inputs;
  const eval::TaskGraph graph = eval::make_task_graph(cfg, jobs, go);
  std::vector<char> needed = eval::needed_tasks(graph, out);
  for (std::size_t i = 0; i < graph.tasks.size(); ++i)
    if (graph.tasks[i].kind == eval::TaskKind::kReport) needed[i] = 0;  // written below for the whole grid
  eval::TaskContext ctx;
  ctx.cfg = &cfg;
  ctx.out = out;
  ctx.inputs = &inputs;
  ctx.cache = &cache;
  const eval::TaskRunStats st = eval::run_task_graph(
      graph, needed, [&](std::size_t i) { return eval::run_task(graph, i, ctx); }, a.jobs, !a.quiet);
  const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::cout << "benchmark: " << st.jobs_executed << " executed, " << jobs.size() - st.jobs_executed << " cached (of "
            << jobs.size() << ") in " << std::setprecision(3) << secs << " s\n";
  const auto counts = inputs.artifacts->counts();
  if (!counts.empty()) {
    std::cout << "benchmark: artifacts (" << inputs.artifacts->dir().string() << "):";
    for (const auto& [k, v] : counts) std::cout << " " << k << "=" << v;
    std::cout << "\n";
  }
  const auto cells = write_benchmark_report(grid, cfg, inputs, cache, out);
  if (loaded) *loaded = std::move(inputs);
  return cells;
}

// The profile over several worlds (`worlds` / --worlds): one sub-benchmark per world under
// <out>/worlds/<stem>/, then the gap-severity report in <out> (eval/gap_severity.hpp).
void run_worlds(const BenchmarkArgs& a, const eval::BenchmarkConfig& cfg, const fs::path& profile) {
  if (!a.plan.empty() || a.status || a.executor != "local" || !a.run_tasks.empty())
    F1OPE_THROW(ConfigError, "cli.E1726", "benchmark: --plan, --status and --executor slurm take one world; run "
                                         "them per world (--set world=W --out <out>/worlds/<name>)");
  if (!a.data_dir.empty())
    F1OPE_THROW(ConfigError, "cli.E1802", "benchmark: --data-dir names one dataset, but the profile runs ",
                cfg.worlds.size(), " worlds (each collects its own under <out>/worlds/<name>/data)");
  std::vector<eval::WorldResult> worlds;
  bool complete = true;
  for (const auto& w : cfg.worlds) {
    const std::string name = fs::path(w).stem().string();
    for (const auto& other : worlds)
      if (other.name == name)
        F1OPE_THROW(ConfigError, "cli.E1803", "benchmark worlds: '", w, "' and '", other.world,
                    "' have the same name '", name, "' (the sub-directory of <out>/worlds/)");
    eval::BenchmarkConfig one = cfg;
    one.world = w;
    one.worlds.clear();
    const fs::path out = fs::path(a.out) / "worlds" / name;
    std::cout << "benchmark: world " << name << " (" << w << ")\n" << std::flush;
    if (a.list_jobs) std::cout << "# world " << name << "\n";
    eval::BenchmarkInputs inputs;
    auto cells = run_world(a, one, profile, out, out / "data", false, &inputs);
    worlds.push_back({w, name, {}, {}, {}});
    if (!cells) {
      complete = false;
      continue;
    }
    worlds.back().cells = std::move(*cells);
    worlds.back().train = inputs.train.composition();
    worlds.back().eval = inputs.eval.composition();
  }
  if (a.list_jobs) return;
  if (!complete) {
    std::cout << "benchmark: not every world's grid is complete; the gap-severity report is written when they are\n";
    return;
  }
  const fs::path png = eval::write_gap_severity_report(a.out, worlds, cfg);
  std::cout << "\n" << eval::gap_severity_markdown(worlds) << "\nwrote " << (fs::path(a.out) / "report.md").string()
            << ", " << (fs::path(a.out) / "gap_severity.json").string() << " and " << png.string() << "\n";
}

void run_benchmark(const BenchmarkArgs& a) {
  const fs::path profile = cli::resolve_profile(a.profile);
  eval::BenchmarkConfig cfg = eval::load_profile(profile);
  for (const auto& kv : a.sets) eval::apply_override(cfg, kv);
  if (a.executor != "local" && a.executor != "slurm")
    F1OPE_THROW(ConfigError, "cli.E1723", "--executor '", a.executor, "': must be local|slurm");
  if (a.training_cpus < 1 || a.training_cpus > 2)
    F1OPE_THROW(ConfigError, "cli.E1725", "--training-cpus ", a.training_cpus, ": must be 1 or 2");
  if (!a.worlds.empty()) eval::apply_override(cfg, "worlds=" + a.worlds);
  if (!cfg.worlds.empty()) return run_worlds(a, cfg, profile);
  const fs::path out = a.out;
  const fs::path data_dir = a.data_dir.empty() ? out / "data" : fs::path(a.data_dir);
  (void)run_world(a, cfg, profile, out, data_dir, !a.data_dir.empty(), nullptr);
}


F1OPE_REGISTER_COMMANDS(70, [](CLI::App& root) {
  auto args = std::make_shared<BenchmarkArgs>();
  auto* c = root.add_subcommand("benchmark", "Run the OPE benchmark grid (§5) with on-disk caching and a report");
  c->add_option("--profile", args->profile, "profile name (profiles/<name>.yaml: quick|paper) or YAML path")
      ->capture_default_str();
  c->add_option("--set", args->sets, "override a profile value key=value (repeatable; lists comma-separated)");
  c->add_option("--out", args->out, "output directory (jobs/, data/, results.json, results.csv, report.md)")
      ->capture_default_str();
  c->add_option("--worlds", args->worlds, "run the profile over several world YAMLs (comma-separated, e.g. "
                                          "worlds/real-mild.yaml,worlds/real.yaml,worlds/real-harsh.yaml): one "
                                          "sub-benchmark each under <out>/worlds/<stem>/ and the gap-severity report");
  c->add_option("--data-dir", args->data_dir, "reuse a dataset directory (train.h5, eval.h5, ground_truth.json)");
  c->add_option("--jobs", args->jobs, "parallel jobs (never changes results)")->capture_default_str();
  c->add_flag("--list-jobs", args->list_jobs, "print the job ids of the grid (after --only) and exit");
  c->add_option("--only", args->only, "run only jobs whose id (method/reward/target/seedN) matches this glob "
                                      "(no wildcard: substring)");
  c->add_flag("--quiet", args->quiet, "no progress bar");
  c->add_option("--plan", args->plan, "write the task graph (JSON) to this file, print CPU-hours per family, the "
                                      "critical path and the predicted wall time on 1/8/64/512 workers; run nothing");
  c->add_option("--executor", args->executor, "local (threads of this process) | slurm (sbatch job arrays)")
      ->capture_default_str();
  c->add_flag("--status", args->status, "show done/running/pending/failed tasks per stage (cache + queue)");
  c->add_flag("--wait", args->wait, "with --executor slurm: wait until the graph is done or stuck");
  c->add_option("--partition", args->partition, "Slurm partition (default: profile slurm_partition)");
  c->add_option("--account", args->account, "Slurm account (default: profile slurm_account)");
  c->add_option("--qos", args->qos, "Slurm QOS (default: profile slurm_qos)");
  c->add_option("--sbatch-flag", args->sbatch_flags, "extra sbatch flag (repeatable), e.g. --sbatch-flag=--constraint=avx2");
  c->add_option("--slurm-setup", args->slurm_setup, "shell line run before each task (repeatable), e.g. 'module load hdf5'");
  c->add_option("--slurm-chunk", args->slurm_chunk, "pack tasks into array elements of at least this many seconds")
      ->capture_default_str();
  c->add_option("--training-cpus", args->training_cpus,
                "cores of each training longer than a minute in --plan / --executor slurm (1 or 2)")
      ->capture_default_str();
  c->add_option("--run-tasks", args->run_tasks, "(executors) run the tasks of line --task-index of this file");
  c->add_option("--task-index", args->task_index, "(executors) line of --run-tasks");
  c->callback([args] { run_benchmark(*args); });
});

}  // namespace
