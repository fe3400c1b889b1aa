// A new estimator is one registration (issue 14): this file registers a toy method with one
// declared setting and drives the CLI's own subcommands in-process (the test links them, see
// tests/CMakeLists.txt) — `methods` lists it with its family and setting, `estimate` runs it, a
// `benchmark` grid (which builds its tiny dataset in-process) runs and reports it in its family.
// Nothing outside this file knows the method.
#include <gtest/gtest.h>

#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "cli_in_process.hpp"
#include "f1ope/core/error.hpp"
#include "f1ope/eval/registry.hpp"
#include "support/test_util.hpp"

namespace {

using namespace f1ope;
using test::CliRun;
using test::run_cli_in_process;
namespace fs = std::filesystem;

// value of eval agent j = toy_offset + 10 j + seed (so each setting and the seed show in the output).
eval::EstimatesFile run_toy(const eval::BenchmarkInputs& in, const eval::BenchmarkConfig& cfg, const eval::Job& job) {
  const auto it = cfg.params.find("toy_offset");
  const double offset = it == cfg.params.end() ? 0.5 : std::stod(it->second);
  std::vector<std::string> targets = {job.target};
  if (job.target == "all") targets = in.eval.agent_names(data::AgentRole::kEval);
  eval::EstimatesFile f = eval::make_estimates_file(job.method, cfg.variant, job.reward, cfg.gamma);
  for (const auto& t : targets) {
    eval::AgentEstimateEntry e;
    e.agent = t;
    e.mean = offset + 10.0 * in.eval.agent_index(t) + static_cast<double>(job.seed);
    e.n_starts = 1;
    f.agents.push_back(e);
  }
  return f;
}

eval::MethodInfo toy_info() {
  eval::MethodInfo m;
  m.name = "toy-constant";
  m.display = "Toy(C)";
  m.family = eval::Family::kFqe;
  m.doc = "a constant per agent (test)";
  eval::SettingSpec s;
  s.key = "toy_offset";
  s.type = eval::SettingType::kDouble;
  s.default_value = "0.5";
  s.min = 0;
  s.max = 100;
  s.doc = "offset of every estimate";
  m.settings = {eval::common_setting("gamma"), s};
  m.run = run_toy;
  return m;
}
F1OPE_REGISTER_METHOD(toy_info());

std::string read(const fs::path& p) {
  std::ifstream in(p);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

}  // namespace

TEST(ToyMethod, AppearsInMethods) {
  const CliRun r = run_cli_in_process({"methods", "--json"});
  ASSERT_EQ(r.code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  bool found = false;
  for (const auto& m : j["methods"])
    if (m["name"] == "toy-constant") {
      found = true;
      EXPECT_EQ(m["family"], "FQE");
      EXPECT_EQ(m["display"], "Toy(C)");
      ASSERT_EQ(m["settings"].size(), 2u);
      EXPECT_EQ(m["settings"][1]["key"], "params.toy_offset");
      EXPECT_EQ(m["settings"][1]["default"], "0.5");
    }
  EXPECT_TRUE(found) << r.out;
}

TEST(ToyMethod, RunsInBenchmarkAndEstimate) {
  const fs::path root = test::temp_dir("toy_method");
  const fs::path out = root / "bm";
  // Benchmark grid with the toy and WIS; the dataset step builds a tiny dataset in-process.
  CliRun r = run_cli_in_process({"benchmark", "--profile", test::source_path("profiles/quick.yaml").string(), "--quiet", "--out",
               out.string(), "--set", "methods=toy-constant,wis", "--set", "rewards=progress", "--set",
               "world=" + test::source_path("worlds/real.yaml").string(), "--set",
               "map=" + test::source_path("maps/lab_circuit/lab_circuit.yaml").string(), "--set", "dataset_scale=0.02",
               "--set", "group_fallback=nearest", "--set", "params.toy_offset=2.5"});
  ASSERT_EQ(r.code, 0) << r.err << r.out;
  const std::string csv = read(out / "results.csv");
  EXPECT_NE(csv.find("toy-constant,progress,spearman,"), std::string::npos) << csv;
  const std::string report = read(out / "report.md");
  EXPECT_NE(report.find("| FQE | Toy(C) |"), std::string::npos) << report;
  // A misspelt setting of the toy is an error with the suggestion.
  r = run_cli_in_process({"benchmark", "--profile", test::source_path("profiles/quick.yaml").string(), "--list-jobs", "--set",
           "methods=toy-constant", "--set", "params.toy_ofset=1"});
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("did you mean 'toy_offset'"), std::string::npos) << r.err;

  // estimate: same name (or display name), same setting key, same numbers as the grid's job.
  const fs::path est = root / "toy.json";
  r = run_cli_in_process({"estimate", "--method", "Toy(C)", "--data", (out / "data" / "train.h5").string(), "--eval",
           (out / "data" / "eval.h5").string(), "--reward", "progress", "--all-eval", "--seed", "0", "--set",
           "toy_offset=2.5", "--out", est.string()});
  ASSERT_EQ(r.code, 0) << r.err;
  const auto e = nlohmann::json::parse(read(est));
  EXPECT_EQ(e["method"], "toy-constant");
  ASSERT_FALSE(e["agents"].empty());
  bool compared = false;
  for (const auto& f : fs::directory_iterator(out / "jobs")) {
    // A job entry wraps the estimates file: {"format", "key", "checksum", "result"} (eval/job_cache.hpp).
    const auto job = nlohmann::json::parse(read(f.path()))["result"];
    if (job["method"] != "toy-constant") continue;
    EXPECT_EQ(job["agents"], e["agents"]);
    compared = true;
  }
  EXPECT_TRUE(compared);
  // The first eval agent's value shows the setting: 2.5 + 10 * index.
  double min_mean = 1e9;
  for (const auto& [name, a] : e["agents"].items()) min_mean = std::min(min_mean, a["mean"].get<double>());
  EXPECT_GE(min_mean, 2.5);
}
