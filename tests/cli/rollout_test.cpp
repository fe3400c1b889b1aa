// f1ope_cli rollout: one episode on the lab map, CSV contents, determinism, and bad inputs.
#include <gtest/gtest.h>

#include <fstream>
#include <sstream>
#include <vector>

#include "f1ope/core/atomic_file.hpp"
#include "support/test_util.hpp"

using namespace f1ope;
namespace fs = std::filesystem;

namespace {
std::vector<std::string> lines_of(const fs::path& p) {
  std::istringstream is(read_file(p));
  std::vector<std::string> v;
  std::string l;
  while (std::getline(is, l)) v.push_back(l);
  return v;
}
std::string world(const char* name) { return test::source_path(std::string("worlds/") + name + ".yaml").string(); }
}  // namespace

TEST(CliRollout, WritesCsvAndPngDeterministically) {
  F1OPE_REQUIRE_SHARED(map, "maps/Infsaal3/Infsaal3_map.yaml");
  const fs::path dir = test::temp_dir("cli_rollout");
  const std::string base = "rollout --world " + world("real") + " --map " + map.string() +
                           " --agent pure_pursuit2_0.6_1.0_centerline_0.3_0.5 --start 4 --seed 11";
  const auto r = test::run_cli(base + " --out " + (dir / "a.csv").string() + " --png " + (dir / "a.png").string());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("agent pure_pursuit2_0.6_1.0_centerline_0.3_0.5, start 4, seed 11"), std::string::npos) << r.out;
  EXPECT_TRUE(fs::exists(dir / "a.png"));
  const auto lines = lines_of(dir / "a.csv");
  ASSERT_GE(lines.size(), 3u);
  EXPECT_EQ(lines[0].rfind("t,x,y,theta,vx,vy,omega,prev_steer,prev_speed,d_steer,d_speed,steer,speed,", 0), 0u);
  EXPECT_EQ(lines.back().rfind("# end=", 0), 0u);
  EXPECT_NE(lines.back().find("start=4"), std::string::npos);
  // 20 + 54 columns; first row: timestep 0, previous targets (0, 0.5).
  std::vector<std::string> cells;
  std::stringstream ss(lines[1]);
  std::string c;
  while (std::getline(ss, c, ',')) cells.push_back(c);
  ASSERT_EQ(cells.size(), 74u);
  EXPECT_EQ(cells[0], "0");
  EXPECT_DOUBLE_EQ(std::stod(cells[7]), 0.0);
  EXPECT_DOUBLE_EQ(std::stod(cells[8]), 0.5);
  // Same seed -> identical file.
  const auto r2 = test::run_cli(base + " --out " + (dir / "b.csv").string());
  ASSERT_EQ(r2.exit_code, 0) << r2.err;
  EXPECT_EQ(read_file(dir / "a.csv"), read_file(dir / "b.csv"));
}

TEST(CliRollout, SummaryOfEpisodesIsThreadCountIndependent) {
  const std::string map = test::source_path("maps/lab_circuit/lab_circuit.yaml").string();
  const std::string base = "rollout --world " + world("real") + " --map " + map +
                           " --agent pure_pursuit2_0.5_0.5_raceline3_0.3_0.5 --episodes 4 --summary --seed 3";
  const auto a = test::run_cli(base + " --jobs 1");
  const auto b = test::run_cli(base + " --jobs 2");
  ASSERT_EQ(a.exit_code, 0) << a.err;
  ASSERT_EQ(b.exit_code, 0) << b.err;
  EXPECT_EQ(a.out, b.out);
  for (const char* key : {"4 episodes", "terminated", "steer sign changes", "lateral error RMS",
                          "(true pose vs raceline3)", "pose error RMS / max"})
    EXPECT_NE(a.out.find(key), std::string::npos) << key << "\n" << a.out;
  const auto c = test::run_cli("rollout --world " + world("sim") + " --map " + map +
                               " --agent pure_pursuit2_0.5_0.5_raceline3_0.3_0.5 --episodes 4 --out x.csv");
  EXPECT_NE(c.exit_code, 0);
  EXPECT_NE(c.err.find("cli.E203"), std::string::npos) << c.err;
}

TEST(CliRollout, BadInputsGiveClearErrors) {
  const fs::path dir = test::temp_dir("cli_rollout_bad");
  const fs::path bad = dir / "bad.yaml";
  {
    std::ofstream(bad) << "type: moon\n";
  }
  auto r = test::run_cli("rollout --world " + bad.string() + " --map m.yaml --agent x --out " + (dir / "o.csv").string());
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("[f1ope.sim.E107]"), std::string::npos) << r.err;
  r = test::run_cli("rollout --world " + (dir / "none.yaml").string() + " --map m.yaml --agent x --out o.csv");
  EXPECT_EQ(r.exit_code, 3);
  EXPECT_NE(r.err.find("[f1ope.sim.E100]"), std::string::npos) << r.err;
  r = test::run_cli("rollout --world " + world("sim") + " --map m.yaml --agent x --out o.csv --car-instance 2");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("[f1ope.cli.E201] --car-instance: only valid with a real world"), std::string::npos) << r.err;
  F1OPE_REQUIRE_SHARED(map, "maps/Infsaal3/Infsaal3_map.yaml");
  r = test::run_cli("rollout --world " + world("sim") + " --map " + map.string() +
                    " --agent pure_pursuit2_0.6_1.0_centerline_0.3_0.5 --start 12 --out " + (dir / "o.csv").string());
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("[f1ope.data.E601] start index 12 out of range [0, 9]"), std::string::npos) << r.err;
  r = test::run_cli("rollout --world " + world("sim") + " --map " + map.string() + " --agent nonsense_agent --out " +
                    (dir / "o.csv").string());
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("[f1ope.agents.E001]"), std::string::npos) << r.err;
}
