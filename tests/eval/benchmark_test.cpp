// Benchmark runner (issue 8): profiles and overrides, the job grid, --only globbing, cache keys,
// resumable parallel execution, and metric aggregation over seeds against hand values.
#include "f1ope/eval/benchmark.hpp"

#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <chrono>
#include <mutex>
#include <set>
#include <thread>

#include "f1ope/core/atomic_file.hpp"
#include "f1ope/core/error.hpp"
#include "f1ope/core/rng.hpp"
#include "f1ope/eval/methods.hpp"
#include "f1ope/eval/registry.hpp"
#include "support/test_util.hpp"

using namespace f1ope;
using namespace f1ope::eval;
namespace fs = std::filesystem;

namespace {

fs::path write_yaml(const std::string& tag, const std::string& text) {
  const fs::path p = test::temp_dir(tag) / "profile.yaml";
  write_file_atomically(p, text);
  return p;
}

BenchmarkConfig small_config() {
  BenchmarkConfig c;
  c.methods = {"wis", "tpdwis"};
  c.rewards = {"progress", "lifetime"};
  c.seeds = {0, 1, 2};
  return c;
}

// A deterministic fake method: agent estimates from an Rng seeded by the job identity only.
EstimatesFile fake_result(const Job& j) {
  Rng rng(derive_seed(j.seed, fnv1a64(j.method + "/" + j.reward)));
  EstimatesFile f;
  f.method = j.method;
  f.reward = j.reward;
  for (const char* name : {"A", "B", "C"}) {
    AgentEstimateEntry e;
    e.agent = name;
    e.mean = rng.uniform(0, 10);
    f.agents.push_back(e);
  }
  return f;
}

std::vector<std::string> keys_of(const std::vector<Job>& jobs, const BenchmarkConfig& c) {
  std::vector<std::string> k;
  for (const auto& j : jobs) k.push_back(job_key(j, c, "datahash"));
  return k;
}

std::string dir_snapshot(const fs::path& jobs_dir) {
  std::map<std::string, std::string> files;
  for (const auto& e : fs::directory_iterator(jobs_dir)) files[e.path().filename().string()] = read_file(e.path());
  std::string s;
  for (const auto& [k, v] : files) s += k + "\n" + v + "\n";
  return s;
}

}  // namespace

TEST(Benchmark, LoadProfileAndOverrides) {
  const fs::path p = write_yaml("bm_prof", R"(methods: [wis, pdis]
rewards: [progress]
seeds: [3, 4]
gamma: 0.95
radius: 2.5
group_fallback: nearest
bootstrap: 10
params:
  steps: 100
dataset_scale: 0.5
)");
  BenchmarkConfig c = load_profile(p);
  EXPECT_EQ(c.profile, "profile");
  EXPECT_EQ(c.methods, (std::vector<std::string>{"wis", "pdis"}));
  EXPECT_EQ(c.rewards, (std::vector<std::string>{"progress"}));
  EXPECT_EQ(c.seeds, (std::vector<std::uint64_t>{3, 4}));
  EXPECT_DOUBLE_EQ(c.gamma, 0.95);
  EXPECT_DOUBLE_EQ(c.radius, 2.5);
  EXPECT_EQ(c.group_fallback, "nearest");
  EXPECT_EQ(c.bootstrap, 10);
  EXPECT_EQ(c.params.at("steps"), "100");
  EXPECT_DOUBLE_EQ(c.dataset_scale, 0.5);
  EXPECT_EQ(c.min_group, 5);  // default kept
  apply_override(c, "seeds=0,1,2");
  apply_override(c, "methods=is");
  apply_override(c, "params.steps=7");
  apply_override(c, "gamma=1");
  EXPECT_EQ(c.seeds, (std::vector<std::uint64_t>{0, 1, 2}));
  EXPECT_EQ(c.methods, (std::vector<std::string>{"is"}));
  EXPECT_EQ(c.params.at("steps"), "7");
  EXPECT_DOUBLE_EQ(c.gamma, 1.0);
}

TEST(Benchmark, ProfileErrors) {
  EXPECT_THROW_MSG(load_profile("/nonexistent/p.yaml"), IoError, "eval.E110");
  EXPECT_THROW_MSG(load_profile(write_yaml("bm_e1", "- a\n- b\n")), IoError, "eval.E110");
  EXPECT_THROW_MSG(load_profile(write_yaml("bm_dup", "gamma: 0.9\ngamma: 0.5\n")), ConfigError,
                   "eval.E1443");  // duplicate keys: yaml-cpp would keep the first silently
  EXPECT_THROW_MSG(load_profile(write_yaml("bm_e2", "methods: [wis]\nbogus: 1\n")), ConfigError, "'bogus'");
  EXPECT_THROW_MSG(load_profile(write_yaml("bm_e3", "gamma: abc\n")), ConfigError, "eval.E111");
  EXPECT_THROW_MSG(load_profile(write_yaml("bm_e4", "gamma: 1.5\n")), ConfigError, "'gamma'");
  EXPECT_THROW_MSG(load_profile(write_yaml("bm_e5", "params: 3\n")), ConfigError, "'params'");
  BenchmarkConfig c;
  EXPECT_THROW_MSG(apply_override(c, "seeds"), ConfigError, "eval.E112");
  EXPECT_THROW_MSG(apply_override(c, "=3"), ConfigError, "eval.E112");
  EXPECT_THROW_MSG(apply_override(c, "seeds=1,-2"), ConfigError, "'seeds'");
  EXPECT_THROW_MSG(apply_override(c, "radius=0"), ConfigError, "'radius'");
  EXPECT_THROW_MSG(apply_override(c, "min_group=0"), ConfigError, "'min_group'");
  EXPECT_THROW_MSG(apply_override(c, "group_fallback=maybe"), ConfigError, "'group_fallback'");
  EXPECT_THROW_MSG(apply_override(c, "variant=nope"), ConfigError, "ope.E");
  EXPECT_THROW_MSG(apply_override(c, "bootstrap=-1"), ConfigError, "'bootstrap'");
  EXPECT_THROW_MSG(apply_override(c, "t_start=1.5"), ConfigError, "'t_start'");
  EXPECT_THROW_MSG(apply_override(c, "dataset_scale=0"), ConfigError, "'dataset_scale'");
  EXPECT_THROW_MSG(apply_override(c, "nokey=1"), ConfigError, "unknown key 'nokey'");
}

TEST(Benchmark, BundledProfilesParse) {
  const BenchmarkConfig q = load_profile(test::source_path("profiles/quick.yaml"));
  const BenchmarkConfig p = load_profile(test::source_path("profiles/paper.yaml"));
  EXPECT_EQ(q.profile, "quick");
  EXPECT_EQ(p.profile, "paper");
  // Every thesis method (names.md): 1 + 10 MB + 2 FQE + 9 IS + 4 DR = 26, x 4 rewards.
  EXPECT_EQ(q.methods.size(), 26u);
  EXPECT_EQ(p.methods.size(), 26u);
  EXPECT_EQ(make_grid(q).size(), 26u * 4u * q.seeds.size());
  // Paper: one job per target (15 eval agents); IS 1 seed, simulation 5, MB 5, FQE/DR 3.
  EXPECT_TRUE(p.split_targets);
  std::vector<std::string> targets;
  for (int i = 0; i < 15; ++i) targets.push_back("agent" + std::to_string(i));
  EXPECT_EQ(make_grid(p, targets).size(), (9u * 1u + 1u * 5u + 10u * 5u + 6u * 3u) * 4u * 15u);
  EXPECT_THROW_MSG(make_grid(p), ConfigError, "split_targets");
  // The paper profile trains FQE with the thesis settings (§4.2, thesis_code_differences.md §8; issue #7):
  // AdamW lr 1e-4, wd 1e-5, batch 256, 4 x 256, tau 0.005, 200 000 steps, 20 actions per start.
  const FqeSettings f = fqe_settings(p);
  EXPECT_EQ(f.steps, 200000);
  EXPECT_EQ(f.batch, 256);
  EXPECT_EQ(f.lr, 1e-4);
  EXPECT_EQ(f.weight_decay, 1e-5);
  EXPECT_EQ(f.hidden, std::vector<int>({256, 256, 256, 256}));
  EXPECT_EQ(f.tau, 0.005);
  EXPECT_EQ(f.n_actions, 20);
  EXPECT_EQ(f.features, ope::fqe::FeatureSet::kTable42);
}

TEST(Benchmark, FamiliesSeedsAndSplitTargets) {
  EXPECT_EQ(method_family("simulation"), "Simulation");
  EXPECT_EQ(method_family("adm5"), "Model-based");
  EXPECT_EQ(method_family("fqe-dd"), "FQE");
  EXPECT_EQ(method_family("pdwis-zero"), "IS");
  EXPECT_EQ(method_family("dr-tpdwis"), "DR");
  EXPECT_EQ(method_family("bogus"), "");
  BenchmarkConfig c = small_config();
  c.params["mb_seeds"] = "0,1,2,3,4";
  c.params["fqe_seeds"] = "7,8";
  EXPECT_EQ(method_seeds(c, "wis"), c.seeds);
  EXPECT_EQ(method_seeds(c, "simulation"), c.seeds);
  EXPECT_EQ(method_seeds(c, "am5"), (std::vector<std::uint64_t>{0, 1, 2, 3, 4}));
  EXPECT_EQ(method_seeds(c, "fqe-l2"), (std::vector<std::uint64_t>{7, 8}));
  EXPECT_EQ(method_seeds(c, "dr-wis"), (std::vector<std::uint64_t>{7, 8}));
  c.params["is_seeds"] = "3";
  EXPECT_EQ(method_seeds(c, "tpdwis"), (std::vector<std::uint64_t>{3}));
  EXPECT_EQ(method_seeds(c, "simulation"), c.seeds);
  c.params.erase("is_seeds");
  c.methods = {"nm-mse", "dr-is"};
  c.rewards = {"progress"};
  c.split_targets = true;
  const auto g = make_grid(c, {"A", "B"});
  ASSERT_EQ(g.size(), 2u * 5u + 2u * 2u);
  EXPECT_EQ(g[0].id(), "nm-mse/progress/A/seed0");
  EXPECT_EQ(g[5].id(), "nm-mse/progress/B/seed0");
  EXPECT_EQ(g.back().id(), "dr-is/progress/B/seed8");
  c.params["mb_seeds"] = "1,-1";
  EXPECT_THROW_MSG(make_grid(c, {"A"}), ConfigError, "mb_seeds");
  c.params.erase("mb_seeds");
  c.params["mb_stepz"] = "3";
  EXPECT_THROW_MSG(make_grid(c, {"A"}), ConfigError, "eval.E1503");
  EXPECT_THROW_MSG(make_grid(c, {"A"}), ConfigError, "did you mean 'mb_steps'");
  BenchmarkConfig d;
  apply_override(d, "split_targets=true");
  EXPECT_TRUE(d.split_targets);
  EXPECT_THROW_MSG(apply_override(d, "split_targets=yes"), ConfigError, "'split_targets'");
}

TEST(Benchmark, CacheKeysFollowTheMethodFamily) {
  BenchmarkConfig c = small_config();
  const Job mb{"nm-mse", "progress", "all", 0}, fqe{"fqe-dd", "progress", "all", 0}, dr{"dr-is", "progress", "all", 0},
      is{"wis", "progress", "all", 0}, sim{"simulation", "progress", "all", 0};
  auto keys = [&] {
    return std::vector<std::string>{job_key(mb, c, "d"), job_key(fqe, c, "d"), job_key(dr, c, "d"),
                                    job_key(is, c, "d"), job_key(sim, c, "d")};
  };
  const auto k0 = keys();
  c.params["mb_steps"] = "100";
  auto k = keys();
  EXPECT_NE(k[0], k0[0]);
  EXPECT_EQ(k[1], k0[1]);
  EXPECT_EQ(k[3], k0[3]);
  EXPECT_EQ(k[4], k0[4]);
  c.params["fqe_steps"] = "100";
  const auto k1 = keys();
  EXPECT_NE(k1[1], k[1]);
  EXPECT_NE(k1[2], k[2]);  // DR uses the FQE-DD model
  EXPECT_EQ(k1[3], k0[3]);
  c.params["fqe_checkpoint_every"] = "5";  // runtime only
  EXPECT_EQ(keys(), k1);
  c.params["fqe_features"] = "table-4.2";  // the default: same keys
  EXPECT_EQ(keys(), k1);
  c.params["fqe_features"] = "thesis-code";
  const auto kf = keys();
  EXPECT_NE(kf[1], k1[1]);
  EXPECT_NE(kf[2], k1[2]);
  EXPECT_EQ(kf[0], k1[0]);
  EXPECT_EQ(kf[3], k1[3]);
  c.params.erase("fqe_features");
  c.params["mb_seeds"] = "0,1,2";  // seed lists never enter keys (the job seed does)
  c.params["fqe_seeds"] = "4";
  c.params["is_seeds"] = "0";
  EXPECT_EQ(keys(), k1);
  c.params["rollout_horizon"] = "50";
  const auto k2 = keys();
  EXPECT_NE(k2[0], k1[0]);
  EXPECT_NE(k2[4], k1[4]);
  EXPECT_EQ(k2[1], k1[1]);
  c.world = "other.yaml";
  const auto k3 = keys();
  EXPECT_NE(k3[0], k2[0]);
  EXPECT_EQ(k3[3], k2[3]);
}

TEST(Benchmark, ModelArtifactKeysChangeWithStepsAndSeed) {
  BenchmarkInputs in;
  in.train_hash = "train";
  in.map_path = "map.yaml";
  BenchmarkConfig c = small_config();
  const std::string m0 = dynamics_model_key(in, c, "nm-mse", 0);
  EXPECT_EQ(dynamics_model_key(in, c, "nm-mse", 0), m0);
  EXPECT_NE(dynamics_model_key(in, c, "nm-mse", 1), m0);
  EXPECT_NE(dynamics_model_key(in, c, "nm-mse5", 0), m0);
  EXPECT_NE(dynamics_model_key(in, c, "nm-ll", 0), m0);
  c.params["rollout_horizon"] = "10";  // rollouts only: the model is shared
  EXPECT_EQ(dynamics_model_key(in, c, "nm-mse", 0), m0);
  c.params["mb_steps"] = "10";
  EXPECT_NE(dynamics_model_key(in, c, "nm-mse", 0), m0);
  EXPECT_NE(dynamics_model_file(in, c, "adm5", 2).find("mb-adm5-seed2-"), std::string::npos);
  in.train_hash = "other";
  EXPECT_NE(dynamics_model_key(in, c, "nm-mse", 0), dynamics_model_key(BenchmarkInputs{}, c, "nm-mse", 0));
  EXPECT_THROW_MSG(dynamics_model_key(in, c, "wis", 0), ConfigError, "eval.E132");

  using ope::fqe::Variant;
  const std::string f0 = fqe_model_key(in, c, Variant::kDistributional, "progress", "A", 0);
  EXPECT_NE(fqe_model_key(in, c, Variant::kDistributional, "progress", "A", 1), f0);
  EXPECT_NE(fqe_model_key(in, c, Variant::kDistributional, "lifetime", "A", 0), f0);
  EXPECT_NE(fqe_model_key(in, c, Variant::kDistributional, "progress", "B", 0), f0);
  EXPECT_NE(fqe_model_key(in, c, Variant::kL2, "progress", "A", 0), f0);
  c.params["fqe_steps"] = "10";
  EXPECT_NE(fqe_model_key(in, c, Variant::kDistributional, "progress", "A", 0), f0);
  c.params.erase("fqe_steps");
  c.gamma = 0.9;
  EXPECT_NE(fqe_model_key(in, c, Variant::kDistributional, "progress", "A", 0), f0);
  EXPECT_NE(fqe_model_file(in, c, Variant::kL2, "progress", "A", 1).find("fqe-l2-progress-seed1-"), std::string::npos);
}

TEST(Benchmark, BusyArtifactDefersTheJob) {
  // Job 0 computes a slow artifact; job 1 needs it too: with 2 workers it is deferred (ArtifactBusy)
  // and re-run after job 2, which needs nothing; the artifact is computed once.
  ArtifactStore store;
  std::atomic<int> made{0};
  std::mutex order_mu;
  std::vector<std::string> order;
  const BenchmarkConfig c = small_config();
  std::vector<Job> g = {Job{"a", "r", "all", 0}, Job{"b", "r", "all", 0}, Job{"c", "r", "all", 0}};
  std::atomic<bool> c_done{false};
  auto fn = [&](const Job& j) {
    if (j.method != "c") {
      store.get<int>("shared", [&] {
        ++made;
        for (int i = 0; i < 2000 && !c_done.load(); ++i) std::this_thread::sleep_for(std::chrono::milliseconds(1));
        return std::make_shared<const int>(1);
      });
    } else {
      c_done = true;
    }
    std::lock_guard<std::mutex> lock(order_mu);
    order.push_back(j.method);
    EstimatesFile f;
    f.method = j.method;
    return f;
  };
  const JobCache cache(test::temp_dir("bm_defer"));
  const RunStats s = run_jobs(g, {"k0", "k1", "k2"}, cache, fn, 2, false);
  EXPECT_EQ(s.executed, 3);
  EXPECT_EQ(made.load(), 1);
  ASSERT_EQ(order.size(), 3u);
  EXPECT_EQ(order[0], "c");  // b was deferred behind c while a computed the artifact
}

TEST(Benchmark, GridOrderAndErrors) {
  const BenchmarkConfig c = small_config();
  const auto g = make_grid(c);
  ASSERT_EQ(g.size(), 2u * 2u * 3u);
  EXPECT_EQ(g[0].id(), "wis/progress/all/seed0");
  EXPECT_EQ(g[1].id(), "wis/progress/all/seed1");
  EXPECT_EQ(g[3].id(), "wis/lifetime/all/seed0");
  EXPECT_EQ(g[11].id(), "tpdwis/lifetime/all/seed2");
  std::set<std::string> ids;
  for (const auto& j : g) ids.insert(j.id());
  EXPECT_EQ(ids.size(), g.size());
  BenchmarkConfig b = c;
  b.methods = {"wis", "no-such-method"};
  EXPECT_THROW_MSG(make_grid(b), ConfigError, "'no-such-method' is not registered");
  b = c;
  b.rewards = {"speed"};
  EXPECT_THROW_MSG(make_grid(b), ConfigError, "eval.E113");
  b = c;
  b.seeds.clear();
  EXPECT_THROW_MSG(make_grid(b), ConfigError, "'seeds' is empty");
  b = c;
  b.methods.clear();
  EXPECT_THROW_MSG(make_grid(b), ConfigError, "'methods' is empty");
}

TEST(Benchmark, GlobAndOnlyFilter) {
  EXPECT_TRUE(glob_match("*", ""));
  EXPECT_TRUE(glob_match("a*c", "abbbc"));
  EXPECT_TRUE(glob_match("a?c", "abc"));
  EXPECT_FALSE(glob_match("a?c", "ac"));
  EXPECT_FALSE(glob_match("a*c", "abcd"));
  EXPECT_TRUE(glob_match("*b*b*", "abcbd"));
  EXPECT_FALSE(glob_match("abc", "abcd"));
  const auto g = make_grid(small_config());
  EXPECT_EQ(filter_jobs(g, "wis/*").size(), 6u);
  EXPECT_EQ(filter_jobs(g, "*/lifetime/*/seed2").size(), 2u);
  EXPECT_EQ(filter_jobs(g, "tpdwis").size(), 6u);  // substring: only tpdwis ids contain it
  EXPECT_EQ(filter_jobs(g, "seed1").size(), 4u);
  EXPECT_EQ(filter_jobs(g, "nothing*").size(), 0u);
}

TEST(Benchmark, JobKeyStableAndSensitive) {
  const BenchmarkConfig c = small_config();
  const Job j{"wis", "progress", "all", 1};
  const std::string k = job_key(j, c, "h");
  EXPECT_EQ(k, job_key(j, c, "h"));
  EXPECT_EQ(k.size(), 16u);
  EXPECT_NE(k, job_key(j, c, "h2"));  // data changed
  EXPECT_NE(k, job_key(Job{"wis", "progress", "all", 2}, c, "h"));
  EXPECT_NE(k, job_key(Job{"pdis", "progress", "all", 1}, c, "h"));
  EXPECT_NE(k, job_key(Job{"wis", "lifetime", "all", 1}, c, "h"));
  EXPECT_NE(k, job_key(Job{"wis", "progress", "A", 1}, c, "h"));
  BenchmarkConfig c2 = c;
  c2.gamma = 0.98;
  EXPECT_NE(k, job_key(j, c2, "h"));
  c2 = c;
  c2.radius = 2.0;
  EXPECT_NE(k, job_key(j, c2, "h"));
  c2 = c;
  c2.params["fqe_steps"] = "5";  // a setting WIS does not read (registry.hpp)
  EXPECT_EQ(k, job_key(j, c2, "h"));
  c2 = c;
  c2.variant = "thesis-code";
  EXPECT_NE(k, job_key(j, c2, "h"));
  // Settings that do not affect a job (the grid's other methods/seeds, the dataset recipe,
  // which enters through the data hash) leave its key alone.
  c2 = c;
  c2.methods = {"wis"};
  c2.seeds = {1};
  c2.dataset_scale = 0.1;
  EXPECT_EQ(k, job_key(j, c2, "h"));
}

TEST(Benchmark, RerunSkipsFinishedJobs) {
  const BenchmarkConfig c = small_config();
  const auto g = make_grid(c);
  const auto keys = keys_of(g, c);
  const JobCache cache(test::temp_dir("bm_rerun"));
  std::atomic<int> calls{0};
  auto fn = [&](const Job& j) {
    ++calls;
    return fake_result(j);
  };
  RunStats s = run_jobs(g, keys, cache, fn, 2, false);
  EXPECT_EQ(s.total, 12);
  EXPECT_EQ(s.executed, 12);
  EXPECT_EQ(s.cached, 0);
  EXPECT_EQ(calls.load(), 12);
  s = run_jobs(g, keys, cache, fn, 2, false);
  EXPECT_EQ(s.executed, 0);
  EXPECT_EQ(s.cached, 12);
  EXPECT_EQ(calls.load(), 12);
  // A subset (--only) on a fresh cache runs only its jobs.
  const JobCache c2(test::temp_dir("bm_subset"));
  const auto sub = filter_jobs(g, "*/lifetime/*");
  s = run_jobs(sub, keys_of(sub, c), c2, fn, 1, false);
  EXPECT_EQ(s.executed, 6);
  EXPECT_EQ(calls.load(), 18);
  // Then the full grid runs only the other half.
  s = run_jobs(g, keys, c2, fn, 1, false);
  EXPECT_EQ(s.executed, 6);
  EXPECT_EQ(s.cached, 6);
}

TEST(Benchmark, InterruptedRunResumesToTheSameResults) {
  const BenchmarkConfig c = small_config();
  const auto g = make_grid(c);
  const auto keys = keys_of(g, c);
  // Uninterrupted reference, 1 worker.
  const fs::path ref_dir = test::temp_dir("bm_ref");
  run_jobs(g, keys, JobCache(ref_dir), fake_result, 1, false);
  // Interrupted: the 6th call throws (simulated kill), with 2 workers.
  const fs::path dir = test::temp_dir("bm_int");
  const JobCache cache(dir);
  std::atomic<int> calls{0};
  auto failing = [&](const Job& j) {
    if (++calls == 6) throw std::runtime_error("simulated interruption");
    return fake_result(j);
  };
  EXPECT_THROW(run_jobs(g, keys, cache, failing, 2, false), std::runtime_error);
  int finished = 0;
  for (const auto& k : keys) finished += cache.has(k);
  EXPECT_GE(finished, 5);  // the 5 jobs before the failure (the other worker may finish one more)
  EXPECT_LT(finished, 12);
  // No temporaries or partial files.
  for (const auto& e : fs::directory_iterator(dir / "jobs")) EXPECT_EQ(e.path().extension(), ".json") << e.path();
  // Resume: only the unfinished jobs run.
  std::atomic<int> resumed{0};
  const RunStats s = run_jobs(
      g, keys, cache,
      [&](const Job& j) {
        ++resumed;
        return fake_result(j);
      },
      2, false);
  EXPECT_EQ(s.cached, finished);
  EXPECT_EQ(s.executed, 12 - finished);
  EXPECT_EQ(resumed.load(), 12 - finished);
  EXPECT_EQ(dir_snapshot(dir / "jobs"), dir_snapshot(ref_dir / "jobs"));
}

TEST(Benchmark, RunJobsErrors) {
  const BenchmarkConfig c = small_config();
  const auto g = make_grid(c);
  const JobCache cache(test::temp_dir("bm_err"));
  EXPECT_THROW_MSG(run_jobs(g, {}, cache, fake_result, 1, false), ShapeError, "eval.E116");
  EXPECT_THROW_MSG(run_jobs(g, keys_of(g, c), cache, fake_result, 0, false), ConfigError, "eval.E117");
}

TEST(Benchmark, RegistryHasIsFamilyAndAcceptsNewMethods) {
  const auto names = benchmark_methods();
  for (const char* m : {"is", "pdis", "wis", "phwis", "hphwis", "pdwis-c", "pdwis-mean", "pdwis-zero", "tpdwis"})
    EXPECT_NE(std::find(names.begin(), names.end(), m), names.end()) << m;
  MethodInfo m;
  m.name = "test-constant";
  m.family = Family::kIs;
  m.run = [](const BenchmarkInputs&, const BenchmarkConfig&, const Job& j) { return fake_result(j); };
  register_method(m);
  BenchmarkConfig c = small_config();
  c.methods = {"test-constant"};
  ASSERT_EQ(make_grid(c).size(), 6u);
  const BenchmarkInputs in;
  const Job j{"test-constant", "progress", "all", 4};
  EXPECT_EQ(run_method(in, c, j).agents[1].mean, fake_result(j).agents[1].mean);
  EXPECT_THROW_MSG(run_method(in, c, Job{"nope", "progress", "all", 0}), ConfigError, "eval.E1502");
}

TEST(Benchmark, AggregateOverSeedsMatchesHandValues) {
  const fs::path gt = test::temp_dir("bm_agg") / "ground_truth.json";
  write_file_atomically(gt, R"({"progress": {"A": {"mean": 1.0}, "B": {"mean": 2.0}, "C": {"mean": 3.0}}})");
  auto est = [](double a, double b, double c) {
    EstimatesFile f;
    f.method = "m";
    f.reward = "progress";
    for (auto [n, v] : {std::pair<const char*, double>{"A", a}, {"B", b}, {"C", c}}) {
      AgentEstimateEntry e;
      e.agent = n;
      e.mean = v;
      f.agents.push_back(e);
    }
    return f;
  };
  const std::vector<Job> jobs = {{"m", "progress", "all", 0}, {"m", "progress", "all", 1}};
  // Seed 0: perfect ranking, errors 0.5,0.5,0.5 -> SRC 1, R@1 0, MAE 0.5.
  // Seed 1: estimates (3,2,1): reversed ranks -> SRC -1; argmax is A (truth 1) -> R@1 = 3-1 = 2;
  //         MAE = (2+0+2)/3 = 4/3.
  const auto cells = aggregate(jobs, {est(1.5, 2.5, 3.5), est(3, 2, 1)}, gt);
  ASSERT_EQ(cells.size(), 1u);
  const auto& s = cells[0].summary;
  EXPECT_NEAR(s.spearman.mean, 0.0, 1e-12);
  EXPECT_NEAR(s.spearman.std, 1.0, 1e-12);  // population std of {1, -1}
  EXPECT_NEAR(s.regret_at_1.mean, 1.0, 1e-12);
  EXPECT_NEAR(s.regret_at_1.std, 1.0, 1e-12);
  EXPECT_NEAR(s.mae.mean, (0.5 + 4.0 / 3.0) / 2.0, 1e-12);
  EXPECT_NEAR(s.mae.std, std::fabs(4.0 / 3.0 - 0.5) / 2.0, 1e-12);
  EXPECT_EQ(s.mae.n, 2);

  // Per-target jobs of one seed are merged before scoring.
  const std::vector<Job> split = {{"m", "progress", "A", 0}, {"m", "progress", "B", 0}, {"m", "progress", "C", 0}};
  auto one = [&](const char* n, double v) {
    EstimatesFile f = est(0, 0, 0);
    f.agents.erase(std::remove_if(f.agents.begin(), f.agents.end(), [&](const auto& e) { return e.agent != n; }),
                   f.agents.end());
    f.agents[0].mean = v;
    return f;
  };
  const auto merged = aggregate(split, {one("A", 3), one("B", 2), one("C", 1)}, gt);
  ASSERT_EQ(merged.size(), 1u);
  ASSERT_EQ(merged[0].estimates[0].agents.size(), 3u);
  EXPECT_NEAR(merged[0].summary.spearman.mean, -1.0, 1e-12);
  EXPECT_NEAR(merged[0].summary.regret_at_1.mean, 2.0, 1e-12);

  // An overflow seed is recorded and left out of the summary.
  EstimatesFile over = est(1, 2, 3);
  over.agents[1].mean = std::numeric_limits<double>::infinity();
  const auto withover = aggregate(jobs, {est(1.5, 2.5, 3.5), over}, gt);
  ASSERT_EQ(withover[0].runs.size(), 2u);
  EXPECT_TRUE(withover[0].runs[0].has_value());
  EXPECT_FALSE(withover[0].runs[1].has_value());
  EXPECT_NE(withover[0].errors[1].find("eval.E015"), std::string::npos) << withover[0].errors[1];
  EXPECT_EQ(withover[0].summary.mae.n, 1);
  EXPECT_NEAR(withover[0].summary.mae.mean, 0.5, 1e-12);

  EXPECT_THROW_MSG(aggregate(jobs, {est(1, 2, 3)}, gt), ShapeError, "eval.E114");
}

TEST(BenchmarkRunner, JobCostsFollowFamilyAndSettings) {
  BenchmarkConfig c;
  auto cost = [&](const std::string& m) { return estimate_job_cost(Job{m, "progress"}, c); };
  // Per-family table at the quick profile's settings: an FQE training outweighs an IS job > 100x.
  EXPECT_GT(cost("fqe-dd") / cost("tpdwis"), 100.0);
  EXPECT_DOUBLE_EQ(cost("adm5"), 5.0 * cost("adm"));  // ensembles of 5 train 5 members
  EXPECT_DOUBLE_EQ(cost("is"), cost("pdwis-c"));
  const double fqe = cost("fqe-l2"), dr = cost("dr-tpdwis"), mb = cost("nm-mse");
  c.params["fqe_steps"] = "200000";  // paper FQE training: 100x the quick profile's steps
  EXPECT_DOUBLE_EQ(cost("fqe-l2"), 100.0 * fqe);
  EXPECT_DOUBLE_EQ(cost("dr-tpdwis"), 100.0 * dr);
  EXPECT_DOUBLE_EQ(cost("nm-mse"), mb);
  c.params["mb_steps"] = "10000";
  EXPECT_DOUBLE_EQ(cost("nm-mse"), 10.0 * mb);
  c.params["mb_steps"] = "garbage";  // unparsable: the default (validation reports it elsewhere)
  EXPECT_DOUBLE_EQ(cost("nm-mse"), mb);
}

TEST(BenchmarkRunner, JobCostsMustMatchTheJobs) {
  const fs::path dir = test::temp_dir("bench_costs");
  const JobCache cache(dir);
  BenchmarkConfig c;
  c.methods = {"is", "wis"};
  c.rewards = {"progress"};
  c.seeds = {0};
  const auto g = make_grid(c);
  EXPECT_THROW_MSG(run_jobs(g, {"a", "b"}, cache, fake_result, 1, false, {1.0}), ShapeError, "2 jobs but 1 job costs");
  const RunStats s = run_jobs(g, {"a", "b"}, cache, fake_result, 1, false, {1.0, 50.0});
  EXPECT_EQ(s.executed, 2);
}
