// A policy family defined outside the library (issue 19): the test-only linear policy on the 54
// rays (tests/support/linear_rays_policy.hpp) registered here runs through collection
// (`dataset build --eval-agents`), ground truth, IS (WIS, PDIS), MB (NM-MSE rollouts), FQE
// (FQE-DD, sampling its next actions), DR (DR-WIS) and the benchmark grid, with no edit elsewhere.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "cli_in_process.hpp"
#include "f1ope/core/atomic_file.hpp"
#include "f1ope/data/hdf5_io.hpp"
#include "support/linear_rays_policy.hpp"
#include "support/test_util.hpp"

F1OPE_REGISTER_POLICY_FAMILY(f1ope::test::linear_rays_family());

namespace {

using namespace f1ope;
namespace fs = std::filesystem;

std::string read(const fs::path& p) { return read_file(p); }

}  // namespace

TEST(PolicyFamilyEndToEnd, TestFamilyRunsThroughCollectionGroundTruthEstimatorsAndBenchmark) {
  const fs::path root = test::temp_dir("policy_family_e2e");
  const fs::path data = root / "data";
  const std::string lin_a = "linear_rays_0.8_1.5_2.0", lin_b = "linear_rays_0.4_1.0_1.0";
  const std::string ftg = "StochasticContinousFTGAgent_0.5_2_0.7_0.03_0.1_5.0_0.3_0.5";
  test::CliRun r = test::run_cli_in_process(
      {"dataset", "build", "--world", test::source_path("worlds/sim.yaml").string(), "--map",
       test::source_path("maps/lab_circuit/lab_circuit.yaml").string(), "--scale", "0.1", "--quiet", "--out",
       data.string(), "--eval-agents", lin_a, lin_b, ftg});
  ASSERT_EQ(r.code, 0) << r.err << r.out;
  // Collection: the eval split holds the test family's trajectories under its canonical names.
  const data::Dataset eval = data::read_dataset(data / "eval.h5");
  const std::vector<std::string> names = eval.agent_names(data::AgentRole::kEval);
  const std::string canon_a = agents::canonical_policy_name(lin_a);
  ASSERT_EQ(names.size(), 3u);
  EXPECT_NE(std::find(names.begin(), names.end(), canon_a), names.end());
  EXPECT_EQ(eval.agents[static_cast<std::size_t>(eval.agent_index(canon_a))].family, "LIN");
  EXPECT_EQ(eval.agent_trajectories(canon_a).size(), 5u);
  // Ground truth: the test family's agents have returns.
  const auto gt = nlohmann::json::parse(read(data / "ground_truth.json"));
  ASSERT_TRUE(gt.contains("progress")) << gt.dump();
  ASSERT_TRUE(gt["progress"].contains(canon_a)) << gt.dump();
  EXPECT_TRUE(std::isfinite(gt["progress"][canon_a]["mean"].get<double>()));

  // The benchmark grid: IS, MB, FQE, DR on the three agents (tiny trainings).
  const fs::path bm = root / "bm";
  r = test::run_cli_in_process({"benchmark", "--profile", test::source_path("profiles/quick.yaml").string(), "--quiet",
                                "--out", bm.string(), "--data-dir", data.string(), "--set",
                                "methods=wis,pdis,nm-mse,fqe-dd,dr-wis", "--set", "rewards=progress", "--set",
                                "group_fallback=nearest", "--set", "params.mb_steps=40", "--set",
                                "params.fqe_steps=40", "--set", "params.mb_hidden=16,16", "--set",
                                "params.fqe_hidden=16,16"});
  ASSERT_EQ(r.code, 0) << r.err << r.out;
  const auto results = nlohmann::json::parse(read(bm / "results.json"));
  int checked = 0;
  for (const auto& f : fs::directory_iterator(bm / "jobs")) {
    if (f.path().extension() != ".json") continue;
    const auto entry = nlohmann::json::parse(read(f.path()));  // cache entry {format, key, checksum, result}
    ASSERT_TRUE(entry.contains("result")) << f.path();
    const auto& job = entry["result"];
    if (!job.contains("agents")) continue;
    ASSERT_TRUE(job["agents"].contains(canon_a)) << f.path() << "\n" << job.dump();
    const double v = job["agents"][canon_a]["mean"].get<double>();
    EXPECT_TRUE(std::isfinite(v)) << job["method"] << " " << v;
    ++checked;
  }
  EXPECT_EQ(checked, 5) << "one job per method";
  const std::string csv = read(bm / "results.csv");
  for (const std::string m : {"wis", "pdis", "nm-mse", "fqe-dd", "dr-wis"})
    EXPECT_NE(csv.find(m + ",progress,spearman,"), std::string::npos) << m << "\n" << csv;
  (void)results;
}
