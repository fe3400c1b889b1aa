// f1ope_cli map info / render / generate.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <sstream>
#include <vector>

#include "f1ope/core/atomic_file.hpp"
#include "support/test_util.hpp"

namespace fs = std::filesystem;
using f1ope::test::run_cli;

namespace {
bool is_png(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  char sig[8] = {};
  in.read(sig, 8);
  return in && std::string(sig + 1, 3) == "PNG";
}
}  // namespace

TEST(CliMap, HelpListsSubcommands) {
  const auto r = run_cli("map --help");
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("info"), std::string::npos);
  EXPECT_NE(r.out.find("render"), std::string::npos);
  EXPECT_NE(r.out.find("generate"), std::string::npos);
  const auto g = run_cli("map generate --help");
  EXPECT_NE(g.out.find("--seed"), std::string::npos);
  EXPECT_NE(g.out.find("--out"), std::string::npos);
  const auto rr = run_cli("map render --help");
  EXPECT_NE(rr.out.find("--scale"), std::string::npos);
}

TEST(CliMap, InfoAndRenderLabMap) {
  F1OPE_REQUIRE_SHARED(yaml, "maps/Infsaal3/Infsaal3_map.yaml");
  const auto r = run_cli("map info --map " + yaml.string());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("229 x 173 cells"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("0.0500 m/cell"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("track length: 22.0"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("width:        min"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("racelines:    9 (generated in memory)"), std::string::npos) << r.out;
  const fs::path png = f1ope::test::temp_dir("climap") / "lab.png";
  const auto q = run_cli("map render --map " + yaml.string() + " --out " + png.string() + " --scale 2");
  ASSERT_EQ(q.exit_code, 0) << q.err;
  EXPECT_TRUE(is_png(png));
}

TEST(CliMap, GenerateWritesAllFilesAndIsDeterministic) {
  const fs::path dir = f1ope::test::temp_dir("climap_gen");
  const auto r = run_cli("map generate --seed 11 --out " + (dir / "a" / "circuit.yaml").string() + " --render " +
                         (dir / "a.png").string());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  for (const char* f : {"circuit.yaml", "circuit.pgm", "circuit_centerline.csv", "centerline.csv", "raceline1.csv",
                        "raceline8.csv"})
    EXPECT_TRUE(fs::exists(dir / "a" / f)) << f;
  EXPECT_TRUE(is_png(dir / "a.png"));
  EXPECT_NE(r.out.find("11.00 x 9.00 m"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("(from CSV)"), std::string::npos) << r.out;
  const auto r2 = run_cli("map generate --seed 11 --out " + (dir / "b" / "circuit.yaml").string());
  ASSERT_EQ(r2.exit_code, 0) << r2.err;
  for (const char* f : {"circuit.pgm", "circuit_centerline.csv", "raceline1.csv", "raceline5.csv"})
    EXPECT_EQ(f1ope::read_file(dir / "a" / f), f1ope::read_file(dir / "b" / f)) << f;
  const auto info = run_cli("map info --map " + (dir / "a" / "circuit.yaml").string());
  ASSERT_EQ(info.exit_code, 0) << info.err;
  EXPECT_NE(info.out.find("220 x 180 cells"), std::string::npos) << info.out;
}

TEST(CliMap, Errors) {
  auto r = run_cli("map info --map /nonexistent/map.yaml");
  EXPECT_EQ(r.exit_code, 3);
  EXPECT_NE(r.err.find("/nonexistent/map.yaml"), std::string::npos) << r.err;
  r = run_cli("map generate --seed 1 --out /tmp/not_a_yaml.txt");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("cli.E101"), std::string::npos) << r.err;
  r = run_cli("map render --map x.yaml");  // --out missing
  EXPECT_NE(r.exit_code, 0);
  r = run_cli("map render --map x.yaml --out y.png --scale 0");
  EXPECT_NE(r.exit_code, 0);
}

namespace {
std::vector<std::vector<double>> numeric_rows(const fs::path& csv) {
  std::ifstream in(csv);
  std::vector<std::vector<double>> rows;
  std::string line;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#' || line[0] == 'x') continue;
    std::vector<double> row;
    std::stringstream ss(line);
    std::string f;
    while (std::getline(ss, f, ',')) row.push_back(std::stod(f));
    rows.push_back(row);
  }
  return rows;
}
}  // namespace

TEST(CliMap, BundledMapIsReproducibleFromItsSeed) {
  const fs::path committed = f1ope::test::source_path("maps/lab_circuit");
  ASSERT_TRUE(fs::exists(committed / "lab_circuit.yaml"));
  const fs::path dir = f1ope::test::temp_dir("climap_bundled");
  const auto r = run_cli("map generate --seed 17 --out " + (dir / "lab_circuit.yaml").string());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(f1ope::read_file(dir / "lab_circuit.pgm"), f1ope::read_file(committed / "lab_circuit.pgm"));
  // CSVs numerically (last-digit differences between CPUs are tolerated).
  for (const char* f : {"lab_circuit_centerline.csv", "centerline.csv", "raceline1.csv", "raceline2.csv",
                        "raceline3.csv", "raceline4.csv", "raceline5.csv", "raceline6.csv", "raceline7.csv",
                        "raceline8.csv"}) {
    const auto a = numeric_rows(dir / f), b = numeric_rows(committed / f);
    ASSERT_EQ(a.size(), b.size()) << f;
    double worst = 0;
    for (size_t i = 0; i < a.size(); ++i)
      for (size_t j = 0; j < std::min<size_t>(3, a[i].size()); ++j) worst = std::max(worst, std::abs(a[i][j] - b[i][j]));
    EXPECT_LT(worst, 1e-3) << f;
  }
}
