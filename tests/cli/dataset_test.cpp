// f1ope_cli dataset info | export | render | build and ground-truth, on small synthetic files
// (and the shared lab map where a map is needed).
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "data/synthetic_dataset.hpp"
#include "f1ope/core/atomic_file.hpp"
#include "f1ope/data/hdf5_io.hpp"
#include "support/test_util.hpp"

using namespace f1ope;
namespace fs = std::filesystem;

namespace {
fs::path small_file(const std::string& tag) {
  const fs::path p = test::temp_dir(tag) / "train.h5";
  data::write_dataset(p, test::small_dataset());
  return p;
}
std::vector<std::string> split_csv(const std::string& line) {
  std::vector<std::string> out;
  std::stringstream ss(line);
  std::string item;
  while (std::getline(ss, item, ',')) out.push_back(item);
  return out;
}
}  // namespace

TEST(CliDataset, InfoPrintsCompositionAndAgents) {
  const fs::path p = small_file("cli_info");
  const auto r = test::run_cli("dataset info " + p.string());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("Nr. Trajectories"), std::string::npos) << r.out;
  // 7 trajectories, 4 terminations, 56 transitions, 3 agents (1 FTG, 2 PP).
  auto row_value = [&](const std::string& name) {
    const size_t i = r.out.find(name);
    if (i == std::string::npos) return -1LL;
    std::istringstream is(r.out.substr(i + name.size()));
    long long v = -1;
    is >> v;
    return v;
  };
  EXPECT_EQ(row_value("Nr. Agents"), 3);
  EXPECT_EQ(row_value("\nFTG"), 1);
  EXPECT_EQ(row_value("\nPP"), 2);
  EXPECT_EQ(row_value("Nr. Trajectories"), 7);
  EXPECT_EQ(row_value("Nr. Terminations"), 4);
  EXPECT_EQ(row_value("Nr. Transitions"), 56);
  for (const auto& a : test::small_agents()) EXPECT_NE(r.out.find(a.name), std::string::npos) << a.name;
  EXPECT_NE(r.out.find("seed:          18446744073709551601"), std::string::npos) << r.out;
}

TEST(CliDataset, InfoErrors) {
  auto r = test::run_cli("dataset info /nonexistent/x.h5");
  EXPECT_EQ(r.exit_code, 3);
  EXPECT_NE(r.err.find("data.E110"), std::string::npos) << r.err;
  const fs::path txt = test::temp_dir("cli_bad") / "x.h5";
  write_file_atomically(txt, "hello");
  r = test::run_cli("dataset info " + txt.string());
  EXPECT_EQ(r.exit_code, 3);
  EXPECT_NE(r.err.find("data.E111"), std::string::npos) << r.err;
}

TEST(CliDataset, ExportCsvRoundTripsValues) {
  const fs::path p = small_file("cli_csv");
  const fs::path csv = p.parent_path() / "flat.csv";
  const auto r = test::run_cli("dataset export " + p.string() + " --csv " + csv.string());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  std::ifstream in(csv);
  std::string line;
  std::getline(in, line);
  const auto header = split_csv(line);
  ASSERT_EQ(header.size(), 33u + 54u);
  EXPECT_EQ(header[6], "poses_x");
  EXPECT_EQ(header[24], "reward_progress");
  const data::Dataset ds = test::small_dataset();
  int rows = 0;
  while (std::getline(in, line)) {
    const auto f = split_csv(line);
    ASSERT_EQ(f.size(), header.size());
    EXPECT_EQ(std::stoi(f[0]), ds.trajectory_id(rows));
    EXPECT_EQ(f[1], ds.agents[static_cast<size_t>(ds.agent_id(rows))].name);
    EXPECT_EQ(std::stod(f[6]), ds.obs.x(rows));  // %.17g: exact
    EXPECT_EQ(std::stod(f[24]), ds.rewards.progress(rows));
    EXPECT_EQ(std::stof(f[33 + 53]), ds.obs.scans(rows, 53));
    EXPECT_EQ(std::stoi(f[22]), ds.terminals(rows));
    ++rows;
  }
  EXPECT_EQ(rows, 56);
}

TEST(CliGroundTruth, WritesJsonMatchingNaiveReturns) {
  const fs::path p = small_file("cli_gt");
  const fs::path out = p.parent_path() / "gt.json";
  const auto r = test::run_cli("ground-truth --data " + p.string() + " --out " + out.string() + " --gamma 0.9");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto j = nlohmann::json::parse(read_file(out));
  const data::Dataset ds = test::small_dataset();
  const std::string ftg = test::small_agents()[2].name;
  // Naive: FTG (eval) owns trajectories 3, 4, 6; return = sum_t 0.9^t r_t with std::pow.
  std::vector<double> ret;
  for (int i : {3, 4, 6}) {
    const auto& t = ds.trajectories[static_cast<size_t>(i)];
    double s = 0;
    for (Eigen::Index k = 0; k < t.length; ++k) s += std::pow(0.9, static_cast<double>(k)) * ds.rewards.checkpoint(t.start + k);
    ret.push_back(s);
  }
  const double mean = (ret[0] + ret[1] + ret[2]) / 3;
  double var = 0;
  for (double v : ret) var += (v - mean) * (v - mean) / 3;
  ASSERT_TRUE(j.contains("checkpoint")) << j.dump();
  EXPECT_EQ(j["checkpoint"].size(), 1u);  // only the eval agent
  EXPECT_NEAR(j["checkpoint"][ftg]["mean"].get<double>(), mean, 1e-12);
  EXPECT_NEAR(j["checkpoint"][ftg]["std"].get<double>(), std::sqrt(var), 1e-12);
  EXPECT_EQ(j["checkpoint"][ftg]["n"].get<int>(), 3);
  for (const char* k : {"progress", "lifetime", "min_action"}) EXPECT_TRUE(j.contains(k)) << k;
}

TEST(CliGroundTruth, BadGammaAndMissingFile) {
  const fs::path p = small_file("cli_gt_bad");
  auto r = test::run_cli("ground-truth --data " + p.string() + " --out " + (p.parent_path() / "g.json").string() +
                         " --gamma 1.5");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("data.E301"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(p.parent_path() / "g.json"));
  r = test::run_cli("ground-truth --data /nonexistent.h5 --out /tmp/never.json");
  EXPECT_EQ(r.exit_code, 3);
}

TEST(CliDataset, RenderOnLabMap) {
  F1OPE_REQUIRE_SHARED(yaml, "maps/Infsaal3/Infsaal3_map.yaml");
  const fs::path p = small_file("cli_render");
  const fs::path png = p.parent_path() / "traj.png";
  auto r = test::run_cli("dataset render " + p.string() + " --map " + yaml.string() + " --out " + png.string() +
                         " --scale 2");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("7 trajectories, 4 terminations"), std::string::npos) << r.out;
  const std::string bytes = read_file(png);
  ASSERT_GT(bytes.size(), 8u);
  EXPECT_EQ(bytes.substr(1, 3), "PNG");
  const fs::path png2 = p.parent_path() / "traj_true.png";
  r = test::run_cli("dataset render " + p.string() + " --map " + yaml.string() + " --out " + png2.string() +
                    " --scale 2 --true-pose --agent " + test::small_agents()[2].name);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("3 trajectories, 2 terminations"), std::string::npos) << r.out;  // episodes 3, 4, 6
  EXPECT_NE(read_file(png2), bytes);
  r = test::run_cli("dataset render " + p.string() + " --map " + yaml.string() + " --out " + png.string() +
                    " --agent nobody");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("data.E512"), std::string::npos) << r.err;
}

TEST(CliDataset, TinyBuildIsDeterministicForAnyThreadCount) {
  F1OPE_REQUIRE_SHARED(yaml, "maps/Infsaal3/Infsaal3_map.yaml");
  const fs::path world = test::source_path("worlds/real.yaml");
  if (!fs::exists(world)) GTEST_SKIP() << "worlds/real.yaml absent";
  const fs::path d = test::temp_dir("cli_build");
  const std::string base = "dataset build --quiet --world " + world.string() + " --map " + yaml.string() +
                           " --seed 5 --scale 0.02 --out ";
  auto r1 = test::run_cli(base + (d / "j1").string() + " --jobs 1");
  ASSERT_EQ(r1.exit_code, 0) << r1.err;
  auto r2 = test::run_cli(base + (d / "j2").string() + " --jobs 2");
  ASSERT_EQ(r2.exit_code, 0) << r2.err;
  for (const char* f : {"train.h5", "eval.h5", "composition.json", "ground_truth.json"})
    EXPECT_EQ(read_file(d / "j1" / f), read_file(d / "j2" / f)) << f;
  const data::Dataset train = data::read_dataset(d / "j1" / "train.h5");
  const data::Dataset eval = data::read_dataset(d / "j1" / "eval.h5");
  EXPECT_EQ(train.num_trajectories(), 40);  // scale 0.02: one per agent
  EXPECT_EQ(eval.num_trajectories(), 15);
  EXPECT_EQ(train.composition().ftg, 8);
  EXPECT_EQ(eval.composition().pp, 11);
  EXPECT_EQ(eval.meta.seed, 5u);
  EXPECT_NE(r1.out.find("Nr. Transitions"), std::string::npos);
  // Lifetime reward: 1 on every step but the last of each trajectory (thesis_code_differences.md, Decisions).
  for (Eigen::Index i = 0; i < eval.num_trajectories(); ++i) {
    const auto v = eval.trajectory(i);
    EXPECT_EQ(v.reward(data::Reward::kLifetime).sum(), static_cast<double>(v.length() - 1));
  }
}

TEST(CliDataset, BadArguments) {
  auto r = test::run_cli("dataset build --world worlds/real.yaml --map /nonexistent/map.yaml --scale 0 --out /tmp/never");
  EXPECT_EQ(r.exit_code, 3);  // the map is read before the plan is made
  F1OPE_REQUIRE_SHARED(yaml, "maps/Infsaal3/Infsaal3_map.yaml");
  r = test::run_cli("dataset build --world " + test::source_path("worlds/real.yaml").string() + " --map " +
                    yaml.string() + " --scale 0 --out " + (test::temp_dir("cli_bad_scale") / "o").string());
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("ProtocolOptions::scale = 0"), std::string::npos) << r.err;
  r = test::run_cli("dataset export /nonexistent.h5 --csv /tmp/never.csv");
  EXPECT_EQ(r.exit_code, 3);
  EXPECT_NE(r.err.find("data.E110"), std::string::npos) << r.err;
}
