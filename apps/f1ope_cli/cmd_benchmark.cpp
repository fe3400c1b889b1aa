// `f1ope_cli benchmark`: the OPE benchmark grid of §5 (issue 8). Steps: dataset (reuse --data-dir
// with train.h5/eval.h5/ground_truth.json, else build it with `dataset build` into
// <out>/data) -> every method x reward x target x seed job (eval/benchmark.hpp), each cached as
// <out>/jobs/<key>.json -> metrics over seeds -> report dir (results.json, results.csv,
// report.md). Rerunning skips finished jobs; `--only` runs a subset; the report is written
// whenever every job of the grid has a result in the cache (so a grid split over machines is
// reported after their jobs/ directories are merged). Methods: the library registry (all thesis
// methods; MB / FQE / DR train their models inside the grid under <out>/models, see
// eval/methods.hpp) plus any `estimate` registry method the library lacks (bridged, see
// run_estimate_method: `mb` / `fqe` with a pre-trained params.model=FILE).
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <iomanip>
#include <iostream>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include "command_registry.hpp"
#include "estimate_registry.hpp"
#include "f1ope/core/data_dir.hpp"
#include "f1ope/core/error.hpp"
#include "f1ope/data/hdf5_io.hpp"
#include "f1ope/data/protocol.hpp"
#include "f1ope/data/ground_truth.hpp"
#include "f1ope/eval/benchmark.hpp"
#include "f1ope/eval/job_cache.hpp"
#include "f1ope/eval/report.hpp"

namespace {

using namespace f1ope;
namespace fs = std::filesystem;

struct BenchmarkArgs {
  std::string profile = "quick", out = "out/benchmark", data_dir, only;
  std::vector<std::string> sets;
  int jobs = 1;
  bool list_jobs = false, quiet = false;
};

fs::path self_exe() {
  std::error_code ec;
  const fs::path p = fs::read_symlink("/proc/self/exe", ec);
  return ec ? fs::path("f1ope_cli") : p;
}

// A profile name resolves to profiles/<name>.yaml under the working directory, then under the
// data directories (f1ope::data_dirs(): $F1OPE_DATA_DIR, <bin>/../share/f1ope, the build tree).
fs::path resolve_profile(const std::string& name) {
  if (fs::is_regular_file(name)) return name;
  const fs::path p = resolve_data_path(fs::path("profiles") / (name + ".yaml"));
  if (fs::is_regular_file(p)) return p;
  F1OPE_THROW(ConfigError, "cli.E701", "--profile '", name, "': neither a file nor profiles/", name,
              ".yaml under the working directory or a data directory (F1OPE_DATA_DIR, <bin>/../share/f1ope)");
}

std::string shell_quote(const std::string& s) {
  std::string q = "'";
  for (char c : s) q += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return q + "'";
}

bool has_data(const fs::path& d) {
  return fs::is_regular_file(d / "train.h5") && fs::is_regular_file(d / "eval.h5") &&
         fs::is_regular_file(d / "ground_truth.json");
}

// Dataset step: `dataset build` of this executable (the collection lives in cmd_dataset.cpp).
void build_dataset(const eval::BenchmarkConfig& cfg, const fs::path& dir, int jobs, bool quiet) {
  std::ostringstream cmd;
  cmd << shell_quote(self_exe().string()) << " dataset build --world " << shell_quote(cfg.world) << " --map "
      << shell_quote(cfg.map) << " --out " << shell_quote(dir.string()) << " --seed " << cfg.dataset_seed
      << " --scale " << std::setprecision(17) << cfg.dataset_scale << " --jobs " << jobs << (quiet ? " --quiet" : "");
  std::cout << "benchmark: building the dataset: " << cmd.str() << "\n" << std::flush;
  const int rc = std::system(cmd.str().c_str());
  if (rc != 0 || !has_data(dir))
    F1OPE_THROW(IoError, "cli.E702", "benchmark: dataset build into ", dir.string(), " failed (status ", rc, ")");
}

// Bridge: a method of the `estimate` registry (estimate_registry.hpp) that the library registry
// lacks (today only the generic `mb` and `fqe` with a pre-trained model file; every thesis method
// is a library method) runs as a benchmark method with the job's settings: seed = job seed,
// method settings from params.* (params.model -> --model, params.world -> --world, the rest ->
// --param). So any F1OPE_REGISTER_ESTIMATE_METHOD is a benchmark method too.
eval::EstimatesFile run_estimate_method(const cli::EstimateMethodFn& fn, const std::string& name,
                                        const eval::BenchmarkInputs& in, const eval::BenchmarkConfig& cfg,
                                        const eval::Job& job) {
  cli::EstimateArgs a;
  a.method = name;
  a.data = in.train_path.string();
  a.eval = in.eval_path.string();
  a.reward = job.reward;
  a.variant = cfg.variant;
  a.gamma = cfg.gamma;
  a.seed = job.seed;
  a.bootstrap = cfg.bootstrap;
  a.radius = cfg.radius;
  a.min_group = cfg.min_group;
  a.group_fallback = cfg.group_fallback;
  a.t_start = cfg.t_start;
  a.map = in.map_path;
  for (const auto& [k, v] : cfg.params) {
    bool family_key = false;  // settings of the library methods (mb_*, fqe_*, ...) are not for the bridge
    for (const char* p : {"mb_", "rollout_", "sim_", "fqe_", "dr_", "is_"}) family_key = family_key || k.rfind(p, 0) == 0;
    if (family_key) continue;
    if (k == "model")
      a.model = v;
    else if (k == "world")
      a.world = v;
    else
      a.params[k] = v;
  }
  const data::Reward reward = data::parse_reward(job.reward);
  eval::EstimatesFile file;
  file.method = name;
  file.variant = cfg.variant;
  file.reward = job.reward;
  file.gamma = cfg.gamma;
  for (eval::TargetInputs& t : eval::prepare_targets(in, cfg, job)) {
    cli::EstimateContext ctx{a, in.train, in.eval, t.name, *t.agent, reward, t.groups, t.eval_starts,
                             t.target_log_prob};
    file.agents.push_back(fn(ctx).entry);
  }
  return file;
}

void register_estimate_bridges() {
  const std::vector<std::string> have = eval::benchmark_methods();
  for (const auto& [name, fn] : cli::estimate_method_registry()) {
    if (std::find(have.begin(), have.end(), name) != have.end()) continue;
    eval::register_benchmark_method(
        name, [name = name, fn = fn](const eval::BenchmarkInputs& in, const eval::BenchmarkConfig& cfg,
                                     const eval::Job& job) { return run_estimate_method(fn, name, in, cfg, job); });
  }
}

// Evaluation agents for split_targets: the dataset's when it exists, else the protocol's plan
// (so --list-jobs works before the dataset is built).
std::vector<std::string> eval_targets(const eval::BenchmarkConfig& cfg, const fs::path& data_dir) {
  if (!cfg.split_targets || cfg.target != "all") return {};
  if (fs::is_regular_file(data_dir / "eval.h5"))
    return data::read_dataset(data_dir / "eval.h5").agent_names(data::AgentRole::kEval);
  data::ProtocolOptions po;
  po.seed = cfg.dataset_seed;
  po.scale = cfg.dataset_scale;
  std::vector<std::string> names;
  for (const auto& ag : data::make_collection_plan(po).eval.agents) names.push_back(ag.name);
  return names;
}

void run_benchmark(const BenchmarkArgs& a) {
  register_estimate_bridges();
  const fs::path profile = resolve_profile(a.profile);
  eval::BenchmarkConfig cfg = eval::load_profile(profile);
  for (const auto& kv : a.sets) eval::apply_override(cfg, kv);
  const fs::path out = a.out;
  const fs::path data_dir = a.data_dir.empty() ? out / "data" : fs::path(a.data_dir);
  const std::vector<eval::Job> grid = eval::make_grid(cfg, eval_targets(cfg, data_dir));
  const std::vector<eval::Job> jobs = a.only.empty() ? grid : eval::filter_jobs(grid, a.only);
  if (a.list_jobs) {
    for (const auto& j : jobs) std::cout << j.id() << "\n";
    std::cerr << jobs.size() << " of " << grid.size() << " jobs (profile " << cfg.profile << ")\n";
    return;
  }
  if (jobs.empty()) F1OPE_THROW(ConfigError, "cli.E703", "--only '", a.only, "': matches none of the ", grid.size(), " jobs");

  if (!has_data(data_dir)) {
    if (!a.data_dir.empty())
      F1OPE_THROW(IoError, "cli.E704", "--data-dir ", data_dir.string(),
                  ": needs train.h5, eval.h5 and ground_truth.json");
    build_dataset(cfg, data_dir, a.jobs, a.quiet);
  }
  eval::BenchmarkInputs inputs = eval::load_inputs(data_dir, cfg.map);
  // Before any work: the ground truth must be of the profile's gamma (scores would be meaningless).
  data::check_ground_truth_gamma(data::read_ground_truth(inputs.ground_truth_path).gamma,
                                 inputs.ground_truth_path.string(), cfg.gamma, "benchmark");
  inputs.artifacts = std::make_shared<eval::ArtifactStore>(out / "models");
  const eval::JobCache cache(out);
  auto keys_of = [&](const std::vector<eval::Job>& js) {
    std::vector<std::string> k;
    for (const auto& j : js) k.push_back(eval::job_key(j, cfg, inputs.data_hash));
    return k;
  };
  const std::vector<std::string> keys = keys_of(jobs);
  std::cout << "benchmark: profile " << cfg.profile << " (" << profile.string() << "), " << jobs.size() << " of "
            << grid.size() << " jobs, " << a.jobs << " worker(s), cache " << cache.dir().string() << "\n"
            << std::flush;
  const auto t0 = std::chrono::steady_clock::now();
  std::vector<double> costs;
  for (const auto& j : jobs) costs.push_back(eval::estimate_job_cost(j, cfg));
  const eval::RunStats st = eval::run_jobs(
      jobs, keys, cache, [&](const eval::Job& j) { return eval::run_method(inputs, cfg, j); }, a.jobs, !a.quiet,
      costs);
  const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::cout << "benchmark: " << st.executed << " executed, " << st.cached << " cached (of " << st.total << ") in "
            << std::setprecision(3) << secs << " s\n";
  const auto counts = inputs.artifacts->counts();
  if (!counts.empty()) {
    std::cout << "benchmark: artifacts (" << inputs.artifacts->dir().string() << "):";
    for (const auto& [k, v] : counts) std::cout << " " << k << "=" << v;
    std::cout << "\n";
  }

  // Report once the whole grid is in the cache.
  const std::vector<std::string> grid_keys = keys_of(grid);
  std::vector<eval::EstimatesFile> results;
  int missing = 0;
  for (const auto& k : grid_keys) {
    auto r = cache.load(k);
    if (r)
      results.push_back(std::move(*r));
    else
      ++missing;
  }
  if (missing > 0) {
    std::cout << "benchmark: " << missing << " of " << grid.size()
              << " grid jobs have no result yet; the report is written when the grid is complete\n";
    return;
  }
  const std::vector<eval::CellResult> cells = eval::aggregate(grid, results, inputs.ground_truth_path);
  const eval::ReportFiles report = eval::write_report(out, cells, cfg, inputs);
  std::vector<std::string> rewards;
  for (const auto& c : cells)
    if (std::find(rewards.begin(), rewards.end(), c.reward) == rewards.end()) rewards.push_back(c.reward);
  for (const auto& r : rewards) std::cout << "\nreward " << r << "\n" << eval::reward_table_markdown(cells, r);
  std::cout << "\nwrote " << (out / "results.json").string() << ", " << (out / "results.csv").string() << ", "
            << (out / "report.md").string() << " and " << report.pngs.size() << " plots\n";
  for (const auto& n : report.notes) std::cout << "benchmark: note: " << n << "\n";
}

F1OPE_REGISTER_COMMANDS(70, [](CLI::App& root) {
  auto args = std::make_shared<BenchmarkArgs>();
  auto* c = root.add_subcommand("benchmark", "Run the OPE benchmark grid (§5) with on-disk caching and a report");
  c->add_option("--profile", args->profile, "profile name (profiles/<name>.yaml: quick|paper) or YAML path")
      ->capture_default_str();
  c->add_option("--set", args->sets, "override a profile value key=value (repeatable; lists comma-separated)");
  c->add_option("--out", args->out, "output directory (jobs/, data/, results.json, results.csv, report.md)")
      ->capture_default_str();
  c->add_option("--data-dir", args->data_dir, "reuse a dataset directory (train.h5, eval.h5, ground_truth.json)");
  c->add_option("--jobs", args->jobs, "parallel jobs (never changes results)")->capture_default_str();
  c->add_flag("--list-jobs", args->list_jobs, "print the job ids of the grid (after --only) and exit");
  c->add_option("--only", args->only, "run only jobs whose id (method/reward/target/seedN) matches this glob "
                                      "(no wildcard: substring)");
  c->add_flag("--quiet", args->quiet, "no progress bar");
  c->callback([args] { run_benchmark(*args); });
});

}  // namespace
