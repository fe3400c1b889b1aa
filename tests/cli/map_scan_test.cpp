// `f1ope_cli map scan`: CSV output vs analytic box distances, summary, preprocessing, errors.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <sstream>
#include <string>
#include <vector>

#include "support/test_util.hpp"

namespace {

constexpr double kPi = 3.14159265358979323846;

struct Row {
  int beam;
  double angle, range;
};

std::vector<Row> parse_csv(const std::string& out, std::string* header) {
  std::istringstream in(out);
  std::string line;
  std::getline(in, *header);
  std::vector<Row> rows;
  while (std::getline(in, line)) {
    Row r{};
    char c1, c2;
    std::istringstream ls(line);
    if (ls >> r.beam >> c1 >> r.angle >> c2 >> r.range) rows.push_back(r);
  }
  return rows;
}

std::string box() { return "--map \"" + f1ope::test::test_data_path("maps/box.yaml").string() + "\""; }

// Box fixture free rectangle in world coordinates: x in [-0.9, 2.9], y in [-0.4, 2.4].
double box_exit(double x, double y, double a) {
  const double c = std::cos(a), s = std::sin(a);
  double t = 1e300;
  if (c > 1e-12) t = std::min(t, (2.9 - x) / c);
  if (c < -1e-12) t = std::min(t, (-0.9 - x) / c);
  if (s > 1e-12) t = std::min(t, (2.4 - y) / s);
  if (s < -1e-12) t = std::min(t, (-0.4 - y) / s);
  return t;
}

}  // namespace

TEST(CliMapScan, CsvMatchesAnalyticBox) {
  for (const char* caster : {"bresenham", "raymarch"}) {
    const auto r = f1ope::test::run_cli("map scan " + box() + " --pose 0.95,1.05,0.3 --caster " + caster);
    ASSERT_EQ(r.exit_code, 0) << r.err;
    std::string header;
    const auto rows = parse_csv(r.out, &header);
    EXPECT_EQ(header, "beam,angle_rad,range_m");
    ASSERT_EQ(rows.size(), 1080u);
    for (const Row& row : rows) {
      EXPECT_NEAR(row.angle, (-135.0 + 0.25 * row.beam) * kPi / 180.0, 1e-6);
      EXPECT_NEAR(row.range, box_exit(0.95, 1.05, 0.3 + row.angle), 0.05) << caster << " beam " << row.beam;
    }
  }
}

TEST(CliMapScan, BeamsPreprocessAndSummary) {
  auto r = f1ope::test::run_cli("map scan " + box() + " --pose 0.95,1.05,0 --beams 4 --caster bresenham");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  std::string header;
  auto rows = parse_csv(r.out, &header);
  ASSERT_EQ(rows.size(), 4u);
  EXPECT_NEAR(rows[0].range, box_exit(0.95, 1.05, -135.0 * kPi / 180), 1e-3);

  r = f1ope::test::run_cli("map scan " + box() + " --pose 0.95,1.05,0 --preprocess --caster bresenham");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  rows = parse_csv(r.out, &header);
  EXPECT_EQ(header, "ray,angle_rad,range_norm");
  ASSERT_EQ(rows.size(), 54u);
  for (const Row& row : rows) {
    const double a = (5.0 * row.beam - 135.0) * kPi / 180.0;
    EXPECT_NEAR(row.angle, a, 1e-6);
    EXPECT_NEAR(row.range, std::min(box_exit(0.95, 1.05, a), 10.0) / 10.0, 1e-4);
  }

  // Ahead 1.95 m, left 1.35 m, right 1.45 m, behind 1.85 m; with max range 1.5 m, the beams
  // ahead and behind saturate.
  r = f1ope::test::run_cli("map scan " + box() + " --pose 0.95,1.05,0 --summary --max-range 1.5 --caster bresenham");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("beams: 1080"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("max_m: 1.5\n"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("caster: bresenham"), std::string::npos) << r.out;
  // Brute count of saturated beams from the analytic distances.
  int want = 0;
  for (int b = 0; b < 1080; ++b) want += box_exit(0.95, 1.05, (-135.0 + 0.25 * b) * kPi / 180.0) >= 1.5 - 1e-4;
  EXPECT_NE(r.out.find("max_range_count: " + std::to_string(want) + "\n"), std::string::npos)
      << r.out << " want " << want;
}

TEST(CliMapScan, NoiseIsSeeded) {
  const std::string base = "map scan " + box() + " --pose 0.95,1.05,0 --noise-std 0.05 --seed ";
  const auto a = f1ope::test::run_cli(base + "7"), b = f1ope::test::run_cli(base + "7"),
             c = f1ope::test::run_cli(base + "8");
  ASSERT_EQ(a.exit_code, 0) << a.err;
  EXPECT_EQ(a.out, b.out);
  EXPECT_NE(a.out, c.out);
}

TEST(CliMapScan, StartPointOnLabMap) {
  F1OPE_REQUIRE_SHARED(yaml, "maps/Infsaal3/Infsaal3_map.yaml");
  const auto r = f1ope::test::run_cli("map scan --map \"" + yaml.string() + "\" --start 3 --summary");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("max_range_count: 0"), std::string::npos) << r.out;  // closed lab room
  EXPECT_EQ(r.err.find("warning"), std::string::npos) << r.err;            // start is in free space
}

TEST(CliMapScan, StartPointsOnBundledTrack) {
  const auto yaml = f1ope::test::source_path("maps/lab_circuit/lab_circuit.yaml");
  if (!std::filesystem::exists(yaml)) GTEST_SKIP() << "maps/lab_circuit not generated yet";
  for (int k = 0; k < 10; ++k) {
    const auto r = f1ope::test::run_cli("map scan --map \"" + yaml.string() + "\" --start " + std::to_string(k) + " --summary");
    ASSERT_EQ(r.exit_code, 0) << r.err;
    EXPECT_EQ(r.err.find("warning"), std::string::npos) << "start " << k << ": " << r.err;  // in free space
    EXPECT_EQ(r.out.find("min_m: 0\n"), std::string::npos) << r.out;
  }
}

TEST(CliMapScan, BadInputExitsNonZeroWithMessage) {
  auto r = f1ope::test::run_cli("map scan --map /nonexistent/dir/m.yaml --pose 0,0,0");
  EXPECT_EQ(r.exit_code, 3);
  EXPECT_NE(r.err.find("map.E101"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("/nonexistent/dir/m.yaml"), std::string::npos) << r.err;
  EXPECT_TRUE(r.out.empty());

  r = f1ope::test::run_cli("map scan " + box() + " --pose 1,2");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("--pose"), std::string::npos) << r.err;
  r = f1ope::test::run_cli("map scan " + box() + " --pose 0,0,0 --caster laser");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("caster 'laser'"), std::string::npos) << r.err;
  r = f1ope::test::run_cli("map scan " + box());
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.err.find("--pose x,y,theta or --start K"), std::string::npos) << r.err;
  r = f1ope::test::run_cli("map scan " + box() + " --start 2");  // fixture has no centerline CSV
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("centerline"), std::string::npos) << r.err;
  r = f1ope::test::run_cli("map scan " + box() + " --pose 0,0,0 --beams 0");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("num_beams"), std::string::npos) << r.err;
  r = f1ope::test::run_cli("map scan " + box() + " --pose 0,0,0 --beams 100 --preprocess");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("needs >= 1061 beams, got 100"), std::string::npos) << r.err;
  r = f1ope::test::run_cli("map scan " + box() + " --pose -5,0,0 --summary");  // off the map
  EXPECT_EQ(r.exit_code, 0);
  EXPECT_NE(r.err.find("warning"), std::string::npos) << r.err;
}

TEST(CliMapScan, WorldFanIsTheGymFan) {
  // --world casts the world's beam fan (worlds/sim.yaml: 1080 beams over 4.7 rad from -2.35 rad),
  // the fan its datasets and every method's casts use; --preprocess prints its beams 0, 20, ..., 1060.
  const std::string world = "--world \"" + f1ope::test::source_path("worlds/sim.yaml").string() + "\"";
  auto r = f1ope::test::run_cli("map scan " + box() + " " + world + " --pose 0.95,1.05,0.3");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  std::string header;
  auto rows = parse_csv(r.out, &header);
  ASSERT_EQ(rows.size(), 1080u);
  const double step = 4.7 / 1079.0;
  for (const Row& row : rows) {
    EXPECT_NEAR(row.angle, -2.35 + step * row.beam, 1e-6);
    EXPECT_NEAR(row.range, box_exit(0.95, 1.05, 0.3 + row.angle), 0.05) << "beam " << row.beam;
  }
  r = f1ope::test::run_cli("map scan " + box() + " " + world + " --pose 0.95,1.05,0.3 --preprocess");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  rows = parse_csv(r.out, &header);
  EXPECT_EQ(header, "ray,angle_rad,range_norm");
  ASSERT_EQ(rows.size(), 54u);
  for (const Row& row : rows) {
    const double a = -2.35 + step * 20 * row.beam;
    EXPECT_NEAR(row.angle, a, 1e-6);
    EXPECT_NEAR(row.range, std::min(box_exit(0.95, 1.05, 0.3 + a), 10.0) / 10.0, 0.005) << "ray " << row.beam;
  }
  r = f1ope::test::run_cli("map scan " + box() + " " + world + " --pose 0.95,1.05,0.3 --summary");
  EXPECT_NE(r.out.find("lidar: 1080 beams from -2.35 rad by 0.004355885078776645 rad, 30.0 m"), std::string::npos) << r.out;
  r = f1ope::test::run_cli("map scan " + box() + " " + world + " --beams 500 --pose 0,0,0");  // fan given twice
  EXPECT_EQ(r.exit_code, 2) << r.err;
}
