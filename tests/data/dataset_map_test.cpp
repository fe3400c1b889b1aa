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
