// End-to-end tests of `f1ope_cli benchmark` (cmd_benchmark.cpp): the dataset step (a tiny
// `dataset build --scale 0.02` into <out>/data), --list-jobs / --only, caching and resume
// (executed/cached counts), --jobs independence, agreement of the cached estimates with
// `f1ope_cli estimate`, and the report files.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>
#include <map>
#include <sstream>
#include <string>

#include "f1ope/core/atomic_file.hpp"
#include "f1ope/eval/metrics.hpp"
#include "f1ope/ope/fqe/f1tenth.hpp"
#include "support/test_util.hpp"

namespace {

using namespace f1ope;
namespace fs = std::filesystem;

std::string quick() { return test::source_path("profiles/quick.yaml").string(); }

// Small grid: 2 methods x 2 rewards x 1 seed on the lab circuit.
std::string grid_args() {
  return " --profile " + quick() + " --quiet --set methods=wis,tpdwis --set rewards=progress,lifetime --set world=" +
         test::source_path("worlds/real.yaml").string() +
         " --set map=" + test::source_path("maps/lab_circuit/lab_circuit.yaml").string() +
         " --set dataset_scale=0.02 --set dataset_seed=3 --set group_fallback=nearest";
}

struct Fixture {
  fs::path root;
  std::string first_out, error;
  bool ok = false;
};

// One benchmark run that builds its dataset (<root>/first/data) and runs the wis/progress job.
const Fixture& fixture() {
  static const Fixture f = [] {
    Fixture x;
    x.root = test::temp_dir("cli_benchmark");
    const auto r = test::run_cli("benchmark" + grid_args() + " --only wis/progress/* --out " +
                                 (x.root / "first").string());
    x.first_out = r.out;
    if (r.exit_code != 0) {
      x.error = r.err;
      return x;
    }
    x.ok = true;
    return x;
  }();
  return f;
}

fs::path data_dir() { return fixture().root / "first" / "data"; }

// results.json without its provenance block (date, command line, threads differ between runs).
std::string results_without_provenance(const fs::path& p) {
  nlohmann::ordered_json j = nlohmann::ordered_json::parse(read_file(p));
  j.erase("provenance");
  return j.dump(2);
}

int count_lines(const std::string& s) { return static_cast<int>(std::count(s.begin(), s.end(), '\n')); }

}  // namespace

TEST(CliBenchmark, ListJobsAndOnly) {
  auto r = test::run_cli("benchmark --profile " + quick() + " --list-jobs");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(count_lines(r.out), 26 * 4);  // 26 thesis methods x 4 rewards x 1 seed
  EXPECT_NE(r.out.find("tpdwis/min_action/all/seed0\n"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("adm5/progress/all/seed0\n"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("dr-tpdwis/lifetime/all/seed0\n"), std::string::npos) << r.out;
  r = test::run_cli("benchmark --profile " + quick() + " --list-jobs --set seeds=0,1,2 --only 'wis/*'");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(r.out, "wis/progress/all/seed0\nwis/progress/all/seed1\nwis/progress/all/seed2\n"
                   "wis/checkpoint/all/seed0\nwis/checkpoint/all/seed1\nwis/checkpoint/all/seed2\n"
                   "wis/lifetime/all/seed0\nwis/lifetime/all/seed1\nwis/lifetime/all/seed2\n"
                   "wis/min_action/all/seed0\nwis/min_action/all/seed1\nwis/min_action/all/seed2\n");
  EXPECT_NE(r.err.find("12 of 312 jobs"), std::string::npos) << r.err;
  // The paper profile resolves by name (profiles/ next to the source tree); one job per target
  // (the protocol's 15 eval agents before any dataset exists): IS x 1 seed, simulation x 5,
  // MB x 5 seeds, FQE + DR x 3 seeds.
  r = test::run_cli("benchmark --profile paper --list-jobs --out " + (test::temp_dir("cli_bm_paper") / "o").string());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(count_lines(r.out), (9 * 1 + 1 * 5 + 10 * 5 + 6 * 3) * 4 * 15);
  EXPECT_NE(r.out.find("fqe-dd/progress/pure_pursuit2_"), std::string::npos);
}

TEST(CliBenchmark, BuildsDatasetRunsSubsetThenResumes) {
  const Fixture& f = fixture();
  ASSERT_TRUE(f.ok) << f.error;
  EXPECT_NE(f.first_out.find("building the dataset"), std::string::npos) << f.first_out;
  EXPECT_NE(f.first_out.find("1 executed, 0 cached (of 1)"), std::string::npos) << f.first_out;
  EXPECT_NE(f.first_out.find("3 of 4 grid jobs have no result yet"), std::string::npos) << f.first_out;
  const fs::path out = f.root / "first";
  EXPECT_FALSE(fs::exists(out / "report.md"));
  // The full grid runs only the 3 missing jobs, then reports.
  auto r = test::run_cli("benchmark" + grid_args() + " --out " + out.string() + " --jobs 2");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("3 executed, 1 cached (of 4)"), std::string::npos) << r.out;
  ASSERT_TRUE(fs::exists(out / "report.md"));
  // A rerun executes nothing and writes the same results.
  const std::string before = results_without_provenance(out / "results.json");
  r = test::run_cli("benchmark" + grid_args() + " --out " + out.string());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("0 executed, 4 cached (of 4)"), std::string::npos) << r.out;
  EXPECT_EQ(results_without_provenance(out / "results.json"), before);
  int n_jobs = 0;
  for (const auto& e : fs::directory_iterator(out / "jobs")) n_jobs += e.path().extension() == ".json";
  EXPECT_EQ(n_jobs, 4);
  // A changed method setting invalidates the cache (new keys).
  r = test::run_cli("benchmark" + grid_args() + " --out " + out.string() + " --set radius=1.5 --only wis/*");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("2 executed, 0 cached (of 2)"), std::string::npos) << r.out;
}

TEST(CliBenchmark, ResultsMatchEstimateCommandAndJobsCount) {
  const Fixture& f = fixture();
  ASSERT_TRUE(f.ok) << f.error;
  const fs::path o1 = f.root / "j1", o2 = f.root / "j2";
  auto r = test::run_cli("benchmark" + grid_args() + " --data-dir " + data_dir().string() + " --out " + o1.string() +
                         " --jobs 1");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  r = test::run_cli("benchmark" + grid_args() + " --data-dir " + data_dir().string() + " --out " + o2.string() +
                    " --jobs 2");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(results_without_provenance(o1 / "results.json"), results_without_provenance(o2 / "results.json"));

  // Same estimates as `estimate --method tpdwis` with the profile's start grouping.
  const fs::path est = f.root / "tpdwis_lifetime.json";
  r = test::run_cli("estimate --method tpdwis --data " + (data_dir() / "train.h5").string() + " --eval " +
                    (data_dir() / "eval.h5").string() + " --all-eval --reward lifetime --group-fallback nearest" +
                    " --map " + test::source_path("maps/lab_circuit/lab_circuit.yaml").string() + " --out " +
                    est.string());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const eval::EstimatesFile ref = eval::read_estimates(est);
  const auto j = nlohmann::json::parse(read_file(o1 / "results.json"));
  const nlohmann::json* cell = nullptr;
  for (const auto& c : j["results"])
    if (c["method"] == "tpdwis" && c["reward"] == "lifetime") cell = &c;
  ASSERT_NE(cell, nullptr);
  const auto& got = (*cell)["per_seed"][0]["estimates"];
  ASSERT_EQ(got.size(), ref.agents.size());
  for (const auto& a : ref.agents) EXPECT_EQ(got[a.agent]["mean"].get<double>(), a.mean) << a.agent;
  // Its metrics are those of the estimates against the ground truth.
  const auto gt = eval::read_ground_truth(data_dir() / "ground_truth.json", "lifetime");
  const eval::Paired p = eval::pair_with_ground_truth(gt, ref);
  const eval::Metrics m = eval::compute_metrics(p.truth, p.estimate);
  EXPECT_DOUBLE_EQ((*cell)["mae"]["mean"].get<double>(), m.mae);
  EXPECT_DOUBLE_EQ((*cell)["regret_at_1"]["mean"].get<double>(), m.regret_at_1);
  EXPECT_DOUBLE_EQ((*cell)["mae"]["std"].get<double>(), 0.0);  // one seed

  const std::string md = read_file(o1 / "report.md");
  EXPECT_NE(md.find("## Table 1: reward `progress`"), std::string::npos) << md;
  EXPECT_NE(md.find("## Table 2: reward `lifetime`"), std::string::npos) << md;
  EXPECT_NE(md.find("| WIS | "), std::string::npos) << md;
  EXPECT_NE(md.find("| TPDWIS | "), std::string::npos) << md;
  EXPECT_NE(md.find("Nr. Trajectories"), std::string::npos) << md;
  const std::string csv = read_file(o1 / "results.csv");
  EXPECT_EQ(csv.rfind("# f1ope ", 0), 0u) << csv;  // the provenance comment line
  EXPECT_EQ(count_lines(csv), 2 + 4 * 3);
}

TEST(CliBenchmark, Errors) {
  auto r = test::run_cli("benchmark --profile no_such_profile --list-jobs");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("cli.E701"), std::string::npos) << r.err;
  r = test::run_cli("benchmark --profile " + quick() + " --list-jobs --set gamma=2");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("eval.E111"), std::string::npos) << r.err;
  r = test::run_cli("benchmark --profile " + quick() + " --list-jobs --set methods=wis,nope");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("eval.E1502"), std::string::npos) << r.err;
  r = test::run_cli("benchmark --profile " + quick() + " --only 'zzz*' --out /tmp/never_bm");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("cli.E703"), std::string::npos) << r.err;
  r = test::run_cli("benchmark --profile " + quick() + " --data-dir /nonexistent/dir --out /tmp/never_bm");
  EXPECT_EQ(r.exit_code, 3);
  EXPECT_NE(r.err.find("cli.E704"), std::string::npos) << r.err;
  r = test::run_cli("benchmark --profile " + quick() + " --jobs 0 --data-dir " + data_dir().string() +
                    " --out " + (fixture().root / "e").string());
  EXPECT_EQ(r.exit_code, 2);  // refused by the flag check, before the output folder is created
  EXPECT_NE(r.err.find("[f1ope.cli.E1612] usage: --jobs: 0 must be in [1, 1024]"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(fixture().root / "e"));
}

// The library's Simulation baseline gives the estimates of `estimate --method simulation` with the
// job seed (same seed rule, built-in sim world).
TEST(CliBenchmark, SimulationMatchesEstimateCommand) {
  const Fixture& f = fixture();
  ASSERT_TRUE(f.ok) << f.error;
  const fs::path out = f.root / "bridge";
  auto r = test::run_cli("benchmark" + grid_args() + " --set methods=simulation --set rewards=progress --set seeds=3" +
                         " --data-dir " + data_dir().string() + " --out " + out.string());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("1 executed, 0 cached (of 1)"), std::string::npos) << r.out;
  const fs::path est = f.root / "simulation_progress.json";
  r = test::run_cli("estimate --method simulation --seed 3 --data " + (data_dir() / "train.h5").string() + " --eval " +
                    (data_dir() / "eval.h5").string() + " --all-eval --reward progress --group-fallback nearest" +
                    " --map " + test::source_path("maps/lab_circuit/lab_circuit.yaml").string() + " --out " +
                    est.string());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const eval::EstimatesFile ref = eval::read_estimates(est);
  const auto j = nlohmann::json::parse(read_file(out / "results.json"));
  ASSERT_EQ(j["results"].size(), 1u);
  const auto& got = j["results"][0]["per_seed"][0]["estimates"];
  ASSERT_EQ(got.size(), ref.agents.size());
  for (const auto& a : ref.agents) EXPECT_EQ(got[a.agent]["mean"].get<double>(), a.mean) << a.agent;
  EXPECT_NE(read_file(out / "report.md").find("| Simulation | "), std::string::npos);
}

namespace {

// Model methods with tiny trainings: one job per target, two rewards.
std::string model_args() {
  return grid_args() + " --set methods=nm-mse,fqe-dd,dr-tpdwis,dr-wis --set split_targets=true" +
         " --set params.mb_steps=20 --set params.mb_hidden=16,16 --set params.mb_batch=64" +
         " --set params.rollout_horizon=40 --set params.fqe_steps=30 --set params.fqe_hidden=16,16" +
         " --set params.fqe_batch=64 --set params.fqe_checkpoint_every=10 --set params.fqe_n_actions=2" +
         " --set params.dr_n_next_actions=2 --set params.dr_n_initial_actions=2 --data-dir " + data_dir().string();
}

// "name=N" from the "benchmark: artifacts (...): k=v ..." line (0 if absent).
int artifact_count(const std::string& out, const std::string& name) {
  const auto line = out.find("benchmark: artifacts");
  if (line == std::string::npos) return 0;
  const auto end = out.find('\n', line);
  const std::string l = out.substr(line, end - line);
  const auto p = l.find(" " + name + "=");
  return p == std::string::npos ? 0 : std::stoi(l.substr(p + name.size() + 2));
}

std::map<std::string, std::string> job_files(const fs::path& out) {
  std::map<std::string, std::string> m;
  for (const auto& e : fs::directory_iterator(out / "jobs")) m[e.path().filename().string()] = read_file(e.path());
  return m;
}

}  // namespace

// In-grid training: the dynamics model is trained once for every reward and target, one FQE-DD
// model per (reward, target) serves fqe-dd and both DR methods; a rerun loads nothing new; a
// partial (killed) run resumes without redoing finished jobs or models; --jobs 1 == --jobs 2.
TEST(CliBenchmark, ModelMethodsTrainOnceResumeAndIgnoreJobs) {
  const Fixture& f = fixture();
  ASSERT_TRUE(f.ok) << f.error;
  const fs::path o2 = f.root / "models_j2", o1 = f.root / "models_j1";
  auto r = test::run_cli("benchmark" + model_args() + " --list-jobs");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const int n_targets = count_lines(r.out) / (4 * 2);  // 4 methods x 2 rewards x 1 seed
  ASSERT_GT(n_targets, 1);
  r = test::run_cli("benchmark" + model_args() + " --out " + o2.string() + " --jobs 2");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find(std::to_string(8 * n_targets) + " executed"), std::string::npos) << r.out;
  EXPECT_EQ(artifact_count(r.out, "trained:mb"), 1) << r.out;
  EXPECT_EQ(artifact_count(r.out, "rollouts:mb"), n_targets) << r.out;  // shared by both rewards
  EXPECT_EQ(artifact_count(r.out, "trained:fqe"), 2 * n_targets) << r.out;
  EXPECT_EQ(artifact_count(r.out, "values:dr"), 2 * n_targets) << r.out;  // shared by both DR methods
  int n_models = 0, n_ckpt = 0;
  for (const auto& e : fs::directory_iterator(o2 / "models")) {
    n_models += e.path().extension() == ".bin";
    n_ckpt += e.path().extension() == ".ckpt";
  }
  EXPECT_EQ(n_models, 1 + 2 * n_targets);
  EXPECT_EQ(n_ckpt, 0);  // removed once the model is saved
  ASSERT_TRUE(fs::exists(o2 / "report.md"));

  // Same grid with one worker: byte-identical job results.
  r = test::run_cli("benchmark" + model_args() + " --out " + o1.string() + " --jobs 1");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(job_files(o1), job_files(o2));

  // Rerun: everything cached, nothing trained or loaded.
  r = test::run_cli("benchmark" + model_args() + " --out " + o2.string() + " --jobs 2");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("0 executed, " + std::to_string(8 * n_targets) + " cached"), std::string::npos) << r.out;
  EXPECT_EQ(artifact_count(r.out, "trained:mb") + artifact_count(r.out, "trained:fqe"), 0) << r.out;

  // A killed run: some job results and one FQE model missing. The rerun redoes exactly those jobs,
  // retrains only the missing model, and ends with the same results.
  const auto before = job_files(o2);
  // Grid FQE models are train-fqe files (one format), so `estimate --model` can use them.
  int fqe_files = 0;
  for (const auto& e : fs::directory_iterator(o2 / "models"))
    if (e.path().extension() == ".bin" && e.path().filename().string().rfind("fqe-dd-progress-", 0) == 0) {
      const ope::fqe::F1tenthFqeFile f = ope::fqe::load_f1tenth_fqe(e.path());
      EXPECT_EQ(f.info.reward, data::Reward::kProgress);
      EXPECT_EQ(f.info.variant, ope::fqe::Variant::kDistributional);
      ++fqe_files;
    }
  EXPECT_GT(fqe_files, 0);
  int removed = 0;
  for (const auto& e : fs::directory_iterator(o2 / "jobs"))
    if (removed < 3 && e.path().extension() == ".json") {
      fs::remove(e.path());
      ++removed;
    }
  for (const auto& e : fs::directory_iterator(o2 / "models"))
    if (e.path().filename().string().rfind("fqe-dd-progress-", 0) == 0) {
      fs::remove(e.path());
      break;
    }
  r = test::run_cli("benchmark" + model_args() + " --out " + o2.string() + " --jobs 2");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("3 executed, " + std::to_string(8 * n_targets - 3) + " cached"), std::string::npos) << r.out;
  EXPECT_EQ(artifact_count(r.out, "trained:mb"), 0) << r.out;
  EXPECT_LE(artifact_count(r.out, "trained:fqe"), 1) << r.out;
  EXPECT_EQ(job_files(o2), before);

  // A changed training setting gives new model and job keys.
  r = test::run_cli("benchmark" + model_args() + " --out " + o2.string() + " --set params.mb_steps=21 --only 'nm-mse/*'");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(artifact_count(r.out, "trained:mb"), 1) << r.out;
}

// A profile over several worlds (issue 20, the gap-severity family): one sub-benchmark per world
// under <out>/worlds/<stem>/ with its own dataset and report, and the "estimator quality vs gap
// severity" report over them in <out>.
TEST(CliBenchmark, WorldsRunOneBenchmarkEachAndTheGapSeverityReport) {
  const fs::path out = test::temp_dir("cli_benchmark_worlds");
  const std::string worlds = test::source_path("worlds/real-mild.yaml").string() + "," +
                             test::source_path("worlds/real.yaml").string();
  const auto r = test::run_cli("benchmark" + grid_args() + " --set methods=simulation,wis --set rewards=progress" +
                               " --worlds " + worlds + " --out " + out.string());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  for (const char* w : {"real-mild", "real"}) {
    EXPECT_TRUE(fs::is_regular_file(out / "worlds" / w / "data" / "eval.h5")) << w;
    const std::string md = read_file(out / "worlds" / w / "report.md");
    EXPECT_NE(md.find("## Simulation vs reality (§5.2.1, Figs. 5.5/5.6)"), std::string::npos) << w;
    EXPECT_TRUE(fs::is_regular_file(out / "worlds" / w / "simulation_gap.png")) << w;
    EXPECT_TRUE(fs::is_regular_file(out / "worlds" / w / "gap_rollouts.png")) << w;
  }
  const std::string md = read_file(out / "report.md");
  EXPECT_NE(md.find("## Estimator quality vs gap severity"), std::string::npos) << md;
  EXPECT_NE(md.find("| Family | real-mild | real |"), std::string::npos) << md;
  EXPECT_TRUE(fs::is_regular_file(out / "gap_severity.png"));
  const auto j = nlohmann::json::parse(read_file(out / "gap_severity.json"));
  ASSERT_EQ(j["worlds"].size(), 2u);
  EXPECT_EQ(j["worlds"][0]["name"], "real-mild");
  // Each world's Simulation SRC in the summary is the one of its own report.
  const auto sub = nlohmann::json::parse(read_file(out / "worlds" / "real" / "results.json"));
  for (const auto& c : sub["results"])
    if (c["method"] == "simulation")
      EXPECT_EQ(j["worlds"][1]["spearman"]["simulation"]["progress"], c["spearman"]["mean"]);

  // One --data-dir cannot serve several worlds; two worlds may not share a sub-directory name.
  auto e = test::run_cli("benchmark" + grid_args() + " --worlds " + worlds + " --data-dir " + data_dir().string() +
                         " --out " + (out / "e").string());
  EXPECT_EQ(e.exit_code, 2);
  EXPECT_NE(e.err.find("cli.E1802"), std::string::npos) << e.err;
  e = test::run_cli("benchmark" + grid_args() + " --list-jobs --worlds " + test::source_path("worlds/real.yaml").string() +
                    "," + (out / "real.yaml").string() + " --out " + (out / "e").string());
  EXPECT_EQ(e.exit_code, 2);
  EXPECT_NE(e.err.find("cli.E1803"), std::string::npos) << e.err;
}
