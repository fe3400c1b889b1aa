#include "f1ope/data/dataset_map.hpp"

#include "f1ope/core/error.hpp"

namespace f1ope::data {

std::string dataset_map_path(const DatasetMetadata& meta, const std::string& override_path, const std::string& what) {
  const std::string path = !override_path.empty() ? override_path : meta.map_path;
  if (path.empty())
    F1OPE_THROW(ConfigError, "data.E620", what, ": the ", meta.split, " dataset names no map; pass the map");
  return path;
}

std::shared_ptr<const map::TrackMap> load_dataset_map(const DatasetMetadata& meta, const std::string& override_path,
                                                      const std::string& what) {
  const std::string path = dataset_map_path(meta, override_path, what);
  auto tm = std::make_shared<const map::TrackMap>(map::load_track_map(path));
  if (!meta.map_hash.empty()) {
    const std::string h = map::track_map_hash(*tm);
    if (h != meta.map_hash)
      F1OPE_THROW(ConfigError, "data.E621", what, ": map ", path, " (content hash ", h, ") is not the map the ",
                  meta.split, " dataset was collected on (hash ", meta.map_hash, ", map ", meta.map_path,
                  "); the map changed since the collection: rebuild the dataset (f1ope_cli dataset build) "
                  "or pass the original map");
  }
  return tm;
}

sim::WorldConfig dataset_world(const DatasetMetadata& meta, const std::string& override_path) {
  if (!override_path.empty()) return sim::load_world_config(override_path);
  if (!meta.world_yaml.empty()) return sim::parse_world_config(meta.world_yaml, "world of the " + meta.split + " dataset");
  return sim::WorldConfig{};
}

}  // namespace f1ope::data
