// `estimate`, `benchmark`, `train-fqe` and `methods` as views of one method registry (issue 14):
// every registered thesis method runs under the same name and settings in `estimate` and in a
// `benchmark` grid and gives the same estimates for the same settings and seed (all 26, on a tiny
// dataset with tiny models, bootstrap CIs included); `train-fqe` with the quick profile's settings
// writes the benchmark's FQE artifact byte for byte; a misspelt setting fails with the nearest key.
#include <gtest/gtest.h>

#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "f1ope/core/atomic_file.hpp"
#include "support/test_util.hpp"

namespace {

using namespace f1ope;
namespace fs = std::filesystem;

const std::vector<std::string> kThesisMethods = {
    "simulation", "nm-mse", "nm-ll", "dm-mse", "dm-ll", "am", "adm", "nm-mse5", "am5", "dm-ll5", "adm5",
    "fqe-l2", "fqe-dd", "is", "pdis", "wis", "phwis", "hphwis", "pdwis-c", "pdwis-mean", "pdwis-zero", "tpdwis",
    "dr-is", "dr-pdis", "dr-wis", "dr-tpdwis"};

std::string read(const fs::path& p) {
  std::ifstream in(p);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

std::string map_yaml() { return test::source_path("maps/lab_circuit/lab_circuit.yaml").string(); }

struct Fixture {
  fs::path root, profile, out;
  std::string error;
};

// A tiny profile (all 26 methods, one reward, tiny models, bootstrap CIs) and its benchmark run,
// which builds its dataset into <out>/data.
const Fixture& fixture() {
  static const Fixture f = [] {
    Fixture x;
    x.root = test::temp_dir("method_views");
    x.profile = x.root / "tiny.yaml";
    x.out = x.root / "bm";
    std::string methods;
    for (const auto& m : kThesisMethods) methods += (methods.empty() ? "" : ", ") + m;
    write_file_atomically(x.profile, "methods: [" + methods +
                                         "]\nrewards: [progress]\nseeds: [1]\ngroup_fallback: nearest\n"
                                         "bootstrap: 8\nlevel: 0.9\nworld: " +
                                         test::source_path("worlds/real.yaml").string() + "\nmap: " + map_yaml() +
                                         "\ndataset_seed: 4\ndataset_scale: 0.02\nparams:\n"
                                         "  mb_steps: 15\n  mb_hidden: [8, 8]\n  rollout_horizon: 15\n"
                                         "  fqe_steps: 15\n  fqe_hidden: [8, 8]\n  fqe_n_actions: 3\n"
                                         "  dr_n_initial_actions: 3\n  dr_n_next_actions: 2\n");
    const auto r = test::run_cli("benchmark --quiet --jobs 2 --profile " + x.profile.string() + " --out " +
                                 x.out.string());
    if (r.exit_code != 0) x.error = r.err + r.out;
    return x;
  }();
  return f;
}

}  // namespace

TEST(MethodViews, EveryMethodGivesTheSameEstimatesInEstimateAndBenchmark) {
  const Fixture& f = fixture();
  ASSERT_TRUE(f.error.empty()) << f.error;
  std::map<std::string, nlohmann::json> grid;  // method -> agents of its job
  for (const auto& e : fs::directory_iterator(f.out / "jobs")) {
    const auto j = nlohmann::json::parse(read(e.path()))["result"];  // {"format", "key", "checksum", "result"}
    grid[j["method"].get<std::string>()] = j["agents"];
  }
  ASSERT_EQ(grid.size(), kThesisMethods.size());
  const fs::path data = f.out / "data";
  for (const auto& m : kThesisMethods) {
    const fs::path est = f.root / ("est-" + m + ".json");
    // Own model cache: the models are retrained by `estimate`, not read from the grid's.
    const auto r = test::run_cli("estimate --profile " + f.profile.string() + " --method " + m + " --data " +
                                 (data / "train.h5").string() + " --eval " + (data / "eval.h5").string() +
                                 " --map " + map_yaml() + " --reward progress --all-eval --seed 1 --models " +
                                 (f.root / "est-models").string() + " --out " + est.string());
    ASSERT_EQ(r.exit_code, 0) << m << ": " << r.err;
    const auto e = nlohmann::json::parse(read(est));
    EXPECT_EQ(e["method"], m);
    ASSERT_TRUE(grid.count(m)) << m;
    EXPECT_EQ(e["agents"], grid[m]) << m;
    if (m == "tpdwis" || m == "adm5" || m == "fqe-dd" || m == "dr-wis")  // the bootstrap CI is there too
      EXPECT_TRUE(e["agents"].begin()->contains("ci_low")) << m << ": " << e["agents"].dump();
  }
  // Display names are accepted and give the same numbers.
  const fs::path est = f.root / "est-display.json";
  const auto r = test::run_cli("estimate --profile " + f.profile.string() + " --method 'PDWIS(Mean)' --data " +
                               (data / "train.h5").string() + " --eval " + (data / "eval.h5").string() +
                               " --reward progress --all-eval --seed 1 --out " + est.string());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(nlohmann::json::parse(read(est))["agents"], grid["pdwis-mean"]);
}

TEST(MethodViews, TrainFqeWritesTheBenchmarksArtifact) {
  const Fixture& f = fixture();
  ASSERT_TRUE(f.error.empty()) << f.error;
  const fs::path data = f.out / "data";
  const fs::path out = f.root / "quick-fqe";
  // The quick profile's FQE-DD job for one reward on the tiny dataset.
  auto r = test::run_cli("benchmark --quiet --profile " + test::source_path("profiles/quick.yaml").string() +
                         " --data-dir " + data.string() + " --set map=" + map_yaml() +
                         " --set methods=fqe-dd --set rewards=lifetime --set target=" +
                         "pure_pursuit2_0.6_1.0_raceline2_0.3_0.5 --out " + out.string());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  std::vector<fs::path> models;
  for (const auto& e : fs::directory_iterator(out / "models"))
    if (e.path().extension() == ".bin") models.push_back(e.path());
  ASSERT_EQ(models.size(), 1u);
  const fs::path mine = f.root / "train-fqe.bin";
  r = test::run_cli("train-fqe --quiet --profile quick --method fqe-dd --target "
                    "pure_pursuit2_0.6_1.0_raceline2_0.3_0.5 --reward lifetime --seed 0 --data " +
                    (data / "train.h5").string() + " --map " + map_yaml() + " --out " + mine.string());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("2000 steps, hidden 64x64"), std::string::npos) << r.out;
  const std::string a = read(mine), b = read(models[0]);
  ASSERT_FALSE(a.empty());
  EXPECT_TRUE(a == b) << "train-fqe output differs from the benchmark artifact " << models[0];
}

TEST(MethodViews, MisspeltSettingsFailWithTheNearestKey) {
  auto r = test::run_cli("benchmark --profile quick --list-jobs --set params.rolout_batch=64");
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.err.find("eval.E1503"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("did you mean 'rollout_batch'"), std::string::npos) << r.err;
  r = test::run_cli("benchmark --profile quick --list-jobs --set gama=0.9");
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.err.find("did you mean 'gamma'"), std::string::npos) << r.err;
  const std::string some_file = test::source_path("profiles/quick.yaml").string();
  r = test::run_cli("estimate --method tpdwis --eval " + some_file + " --reward progress --all-eval --set "
                    "rolout_batch=64");
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.err.find("did you mean 'rollout_batch'"), std::string::npos) << r.err;
  r = test::run_cli("estimate --method tpdwiss --eval " + some_file + " --reward progress --all-eval");
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.err.find("did you mean 'tpdwis'"), std::string::npos) << r.err;
  r = test::run_cli("train-fqe --target x --reward progress --data " + some_file + " --out /tmp/x --set fqe_stpes=3");
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.err.find("did you mean 'fqe_steps'"), std::string::npos) << r.err;
}
