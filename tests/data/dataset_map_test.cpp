// The map of a dataset (data/dataset_map.hpp): path resolution, the content-hash check that
// catches a regenerated track, and the hash covering the image and every raceline CSV.
#include "f1ope/data/dataset_map.hpp"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "f1ope/core/error.hpp"
#include "f1ope/core/hash.hpp"
#include "support/test_util.hpp"

using namespace f1ope;
namespace fs = std::filesystem;

namespace {

/// A private copy of the bundled track, so the test can change its files.
fs::path copy_bundled_track(const std::string& tag) {
  const fs::path dir = test::temp_dir(tag) / "lab_circuit";
  fs::copy(test::source_path("maps/lab_circuit"), dir, fs::copy_options::recursive);
  return dir / "lab_circuit.yaml";
}

void append(const fs::path& p, const std::string& text) {
  std::ofstream(p, std::ios::app) << text;
}

}  // namespace

TEST(DatasetMap, PathIsTheOverrideElseTheRecordedMap) {
  data::DatasetMetadata meta;
  meta.split = "eval";
  meta.map_path = "maps/a.yaml";
  EXPECT_EQ(data::dataset_map_path(meta, "", "x"), "maps/a.yaml");
  EXPECT_EQ(data::dataset_map_path(meta, "b.yaml", "x"), "b.yaml");
  meta.map_path.clear();
  EXPECT_THROW_MSG(data::dataset_map_path(meta, "", "estimate"), ConfigError,
                   "[f1ope.data.E620] estimate: the eval dataset names no map");
}

TEST(DatasetMap, HashCoversYamlImageCenterlineAndRacelines) {
  const fs::path yaml = copy_bundled_track("dsmap_hash");
  const std::string h0 = map::track_map_hash(map::load_track_map(yaml));
  EXPECT_EQ(h0.size(), 16u);
  EXPECT_EQ(map::track_map_hash(map::load_track_map(yaml)), h0);  // stable
  // Every file enters: a trailing comment line changes nothing the loaders read, only the bytes.
  for (const char* f : {"raceline3.csv", "lab_circuit_centerline.csv", "lab_circuit.yaml"}) {
    const std::string before = map::track_map_hash(map::load_track_map(yaml));
    append(yaml.parent_path() / f, "\n# edited\n");
    EXPECT_NE(map::track_map_hash(map::load_track_map(yaml)), before) << f;
  }
}

TEST(DatasetMap, ChangedMapIsRejectedWithBothHashes) {
  const fs::path yaml = copy_bundled_track("dsmap_check");
  data::DatasetMetadata meta;
  meta.split = "train";
  meta.map_path = yaml.string();
  meta.map_hash = map::track_map_hash(map::load_track_map(yaml));
  EXPECT_EQ(data::load_dataset_map(meta, "", "estimate")->racelines.size(), 9u);  // same map: loads
  const std::string recorded = meta.map_hash;
  append(yaml.parent_path() / "raceline1.csv", "\n# regenerated\n");
  EXPECT_THROW_MSG(data::load_dataset_map(meta, "", "estimate"), ConfigError,
                   "[f1ope.data.E621] estimate: map " + yaml.string());
  try {
    data::load_dataset_map(meta, "", "estimate");
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("hash " + recorded), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("rebuild the dataset"), std::string::npos) << e.what();
  }
  meta.map_hash.clear();  // no recorded hash: no check
  EXPECT_NO_THROW(data::load_dataset_map(meta, "", "estimate"));
}

TEST(DatasetWorld, TheLidarFanOfTheCollectionWorld) {
  // The world YAML a dataset stores decides the beam fan every method casts with.
  data::DatasetMetadata meta;
  meta.split = "train";
  meta.world_yaml = "type: sim\nlidar:\n  num_beams: 1081\n  angle_min_deg: -135\n  angle_increment_deg: 0.25\n";
  map::LidarConfig fan = data::dataset_world(meta, "").lidar;
  EXPECT_EQ(fan.num_beams, 1081);
  EXPECT_NEAR(fan.angle_min_rad, -135.0 * 3.14159265358979323846 / 180.0, 1e-12);
  EXPECT_NEAR(fan.angle_increment_rad, 0.25 * 3.14159265358979323846 / 180.0, 1e-12);
  // An explicit world file wins; both bundled worlds cast the simulator's fan (4.7 rad over 1080 beams).
  for (const char* w : {"worlds/sim.yaml", "worlds/real.yaml"}) {
    fan = data::dataset_world(meta, test::source_path(w).string()).lidar;
    EXPECT_EQ(fan.num_beams, 1080) << w;
    EXPECT_NEAR(fan.angle_min_rad, -2.35, 1e-12) << w;
    EXPECT_NEAR(fan.angle_increment_rad, 4.7 / 1079.0, 1e-15) << w;
  }
  // No world recorded: the built-in sim world (the same simulator fan).
  meta.world_yaml.clear();
  fan = data::dataset_world(meta, "").lidar;
  EXPECT_EQ(map::to_string(fan), map::to_string(sim::WorldConfig::default_lidar()));
  EXPECT_EQ(map::to_string(fan), "1080 beams from -2.35 rad by 0.004355885078776645 rad, 30.0 m");
  // A broken recorded world names the dataset.
  meta.world_yaml = "type: sim\nlidar: {num_beams: many}\n";
  EXPECT_THROW_MSG(data::dataset_world(meta, ""), ConfigError, "world of the train dataset");
}
