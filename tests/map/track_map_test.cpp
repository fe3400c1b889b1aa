#include "f1ope/map/track_map.hpp"

#include <gtest/gtest.h>

#include <fstream>

#include "f1ope/core/error.hpp"
#include "f1ope/map/map_io.hpp"
#include "f1ope/map/track_generator.hpp"
#include "support/test_util.hpp"

using namespace f1ope::map;
namespace fs = std::filesystem;

namespace {

void write_centerline(const fs::path& csv, const Track& t) {
  std::ofstream os(csv);
  os.precision(12);
  os << "# x_m,y_m,w_tr_right_m,w_tr_left_m\n";
  for (int i = 0; i < t.size(); ++i) os << t.x()[i] << ',' << t.y()[i] << ",0,0\n";  // zero widths: inferred
}

// A generated circuit saved as <dir>/<stem>.yaml + pgm + centerline CSV (widths left to inference).
fs::path make_map_dir(const std::string& tag, const std::string& stem, const std::string& csv_name) {
  const fs::path dir = f1ope::test::temp_dir(tag);
  const auto g = generate_track(11);
  save_occupancy_grid(dir / (stem + ".yaml"), g.grid, stem + ".pgm");
  write_centerline(dir / csv_name, g.track);
  return dir / (stem + ".yaml");
}

void expect_centerline_free(const TrackMap& m) {
  for (int i = 0; i < m.track.size(); ++i)
    EXPECT_FALSE(m.grid->blocked_world(m.track.x()[i], m.track.y()[i])) << "centerline point " << i;
}

}  // namespace

TEST(TrackMap, LabMap) {
  F1OPE_REQUIRE_SHARED(yaml, "maps/Infsaal3/Infsaal3_map.yaml");
  const TrackMap m = load_track_map(yaml);
  EXPECT_EQ(m.centerline_csv.filename(), "Infsaal3_centerline.csv");  // "_map" stripped
  EXPECT_NEAR(m.track.length(), 22.06, 0.05);
  expect_centerline_free(m);
  // Widths inferred from the distance field (the CSV has zeros): every point has room both sides.
  ASSERT_TRUE(m.track.has_widths());
  EXPECT_GT(m.track.width_left().minCoeff(), 0.3);
  EXPECT_GT(m.track.width_right().minCoeff(), 0.3);
  // No raceline CSVs next to the lab map: centerline + 8 generated.
  EXPECT_TRUE(m.racelines_generated);
  ASSERT_EQ(m.racelines.size(), 9u);
  EXPECT_EQ(m.racelines[0].name, "centerline");
  EXPECT_EQ(m.raceline("raceline4").name, "raceline4");
  for (const auto& r : m.racelines)
    for (Eigen::Index i = 0; i < r.size(); ++i) ASSERT_FALSE(m.grid->blocked_world(r.x[i], r.y[i])) << r.name;
  EXPECT_THROW_MSG(m.raceline("raceline9"), f1ope::ConfigError, "available: centerline, raceline1, raceline2");
  EXPECT_THROW_MSG(m.raceline("raceline9"), f1ope::ConfigError, "map.E701");
}

TEST(TrackMap, GeneratedMapRoundTrip) {
  const fs::path yaml = make_map_dir("trackmap", "circuit", "circuit_centerline.csv");
  TrackMap m = load_track_map(yaml);
  EXPECT_EQ(m.centerline_csv, yaml.parent_path() / "circuit_centerline.csv");
  EXPECT_NEAR(m.grid->geometry.width_m(), 11.0, 1e-9);
  EXPECT_NEAR(m.grid->geometry.height_m(), 9.0, 1e-9);
  expect_centerline_free(m);
  // Inferred widths agree with the generator's true widths (within ~1.5 cells).
  const auto g = generate_track(11);
  for (int i = 0; i < m.track.size(); i += 5) {
    EXPECT_NEAR(m.track.width_left()[i], g.track.width_left()[i], 0.08) << i;
    EXPECT_NEAR(m.track.width_right()[i], g.track.width_right()[i], 0.08) << i;
  }
  EXPECT_TRUE(m.racelines_generated);
  // With raceline CSVs present they are loaded instead of generated.
  for (const auto& r : m.racelines) save_raceline_csv(yaml.parent_path() / (r.name + ".csv"), r);
  const TrackMap m2 = load_track_map(yaml);
  EXPECT_FALSE(m2.racelines_generated);
  ASSERT_EQ(m2.racelines.size(), 9u);
  for (size_t k = 0; k < 9; ++k) {
    EXPECT_EQ(m2.racelines[k].name, m.racelines[k].name);
    ASSERT_EQ(m2.racelines[k].size(), m.racelines[k].size());
    EXPECT_NEAR((m2.racelines[k].x - m.racelines[k].x).cwiseAbs().maxCoeff(), 0.0, 1e-8);
  }
  // A partial set: the CSV present is used, the missing ones are generated.
  Raceline custom = m.racelines[3];
  custom.v *= 0.5;
  save_raceline_csv(yaml.parent_path() / "raceline3.csv", custom);
  fs::remove(yaml.parent_path() / "raceline5.csv");
  const TrackMap m3 = load_track_map(yaml);
  EXPECT_TRUE(m3.racelines_generated);
  EXPECT_NEAR(m3.raceline("raceline3").v[0], 0.5 * m.racelines[3].v[0], 1e-8);
  EXPECT_NEAR((m3.raceline("raceline5").x - m.raceline("raceline5").x).cwiseAbs().maxCoeff(), 0.0, 1e-12);
}

TEST(TrackMap, FindsCenterlineWithMapSuffixStripped) {
  const fs::path yaml = make_map_dir("trackmap2", "hall_map", "hall_centerline.csv");
  EXPECT_EQ(find_centerline_csv(yaml), yaml.parent_path() / "hall_centerline.csv");
  EXPECT_EQ(load_track_map(yaml).centerline_csv.filename(), "hall_centerline.csv");
}

TEST(TrackMap, Errors) {
  const fs::path yaml = make_map_dir("trackmap3", "nocl", "other.csv");
  EXPECT_TRUE(find_centerline_csv(yaml).empty());
  EXPECT_THROW_MSG(load_track_map(yaml), f1ope::IoError, "map.E702");
  EXPECT_THROW_MSG(load_track_map(yaml), f1ope::IoError, "nocl_centerline.csv");
  EXPECT_THROW(load_track_map("/nonexistent/map.yaml"), f1ope::IoError);
}

TEST(TrackMap, BundledMap) {
  const fs::path yaml = f1ope::test::source_path("maps/lab_circuit/lab_circuit.yaml");
  ASSERT_TRUE(fs::exists(yaml)) << "bundled map missing: run f1ope_cli map generate (see maps/lab_circuit/README.md)";
  const TrackMap m = load_track_map(yaml);
  EXPECT_NEAR(m.grid->geometry.width_m(), 11.0, 0.01);
  EXPECT_NEAR(m.grid->geometry.height_m(), 9.0, 0.01);
  EXPECT_NEAR(m.grid->geometry.resolution, 0.05, 1e-12);
  expect_centerline_free(m);
  EXPECT_GT(m.track.length(), 18.0);
  EXPECT_LT(m.track.length(), 30.0);
  EXPECT_FALSE(m.track.clockwise());  // same sense as the lab track
  const Eigen::VectorXd w = m.track.width_left() + m.track.width_right();
  // Corridor as wide as the lab map Infsaal3's (1.75-2.8 m, maps/lab_circuit/README.md).
  EXPECT_NEAR(w.minCoeff(), 1.8, 0.05);  // the narrower section
  EXPECT_GT(w.maxCoeff(), 2.2);
  EXPECT_LE(w.maxCoeff(), 2.9 + 1e-9);
  EXPECT_FALSE(m.racelines_generated);
  ASSERT_EQ(m.racelines.size(), 9u);
  const double margin = RacelineOptions{}.safety_margin_m;
  for (const auto& r : m.racelines) {
    ASSERT_GT(r.size(), 100) << r.name;
    if (r.name == "centerline") continue;
    for (Eigen::Index i = 0; i < r.size(); ++i)
      EXPECT_GE(m.dist->at_world(r.x[i], r.y[i]), margin - m.grid->geometry.resolution) << r.name << " " << i;
  }
}

TEST(TrackMapBadInput, MapThatContradictsItsCenterlineIsRefused) {
  const fs::path yaml = make_map_dir("trackmap_contra", "hall", "hall_centerline.csv");
  // Shift the centerline by 50 m: every point lies off the map.
  const Track t = Track::from_csv(yaml.parent_path() / "hall_centerline.csv");
  std::ofstream os(yaml.parent_path() / "hall_centerline.csv");
  os.precision(12);
  for (int i = 0; i < t.size(); ++i) os << t.x()[i] + 50.0 << ',' << t.y()[i] << ",0,0\n";
  os.close();
  EXPECT_THROW_MSG(load_track_map(yaml), f1ope::ConfigError, "[f1ope.map.E1448] map " + yaml.string());
  EXPECT_THROW_MSG(load_track_map(yaml), f1ope::ConfigError,
                   std::to_string(t.size()) + " of " + std::to_string(t.size()) + " centerline points lie off the map");
}
