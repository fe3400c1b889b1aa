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
#include "settings_options.hpp"

namespace {

using namespace f1ope;
namespace fs = std::filesystem;

struct BenchmarkArgs {
  std::string profile = "quick", out = "out/benchmark", data_dir, only, worlds;
  std::vector<std::string> sets;
  int jobs = 1;
  bool list_jobs = false, quiet = false;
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

// One world's grid: dataset, jobs, report into `out`. Returns the cells when the whole grid has a
// result (the report was written), else nullopt.
std::optional<std::vector<eval::CellResult>> run_world(const BenchmarkArgs& a, const eval::BenchmarkConfig& cfg,
                                                       const fs::path& profile, const fs::path& out,
                                                       const fs::path& data_dir, bool data_given,
                                                       eval::BenchmarkInputs* loaded) {
  const std::vector<eval::Job> grid = eval::make_grid(cfg, eval_targets(cfg, data_dir));
  const std::vector<eval::Job> jobs = a.only.empty() ? grid : eval::filter_jobs(grid, a.only);
  if (a.list_jobs) {
    for (const auto& j : jobs) std::cout << j.id() << "\n";
    std::cerr << jobs.size() << " of " << grid.size() << " jobs (profile " << cfg.profile << ")\n";
    return std::nullopt;
  }
  if (jobs.empty()) F1OPE_THROW(ConfigError, "cli.E703", "--only '", a.only, "': matches none of the ", grid.size(), " jobs");

  if (!has_data(data_dir)) {
    if (data_given)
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
    return std::nullopt;
  }
  std::vector<eval::CellResult> cells = eval::aggregate(grid, results, inputs.ground_truth_path);
  const eval::ReportFiles report = eval::write_report(out, cells, cfg, inputs);
  for (const auto& r : eval::report_rewards(cells))
    std::cout << "\nreward " << r << "\n" << eval::reward_table_markdown(cells, r);
  std::cout << "\nwrote " << (out / "results.json").string() << ", " << (out / "results.csv").string() << ", "
            << (out / "report.md").string() << " and " << report.pngs.size() << " plots\n";
  for (const auto& n : report.notes) std::cout << "benchmark: note: " << n << "\n";
  if (loaded) *loaded = std::move(inputs);
  return cells;
}

// The profile over several worlds (`worlds` / --worlds): one sub-benchmark per world under
// <out>/worlds/<stem>/, then the gap-severity report in <out> (eval/gap_severity.hpp).
void run_worlds(const BenchmarkArgs& a, const eval::BenchmarkConfig& cfg, const fs::path& profile) {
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
  c->callback([args] { run_benchmark(*args); });
});

}  // namespace
