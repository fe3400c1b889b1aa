#include "f1ope/data/dataset_map.hpp"

#include <filesystem>
#include <iostream>

#include "f1ope/core/data_dir.hpp"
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
  std::error_code ec;
  if (override_path.empty() && !std::filesystem::exists(resolve_data_path(path), ec))
    F1OPE_THROW(IoError, "data.E1002", what, ": the map the ", meta.split, " dataset was collected on, ", path,
                meta.map_hash.empty() ? std::string() : " (content hash " + meta.map_hash + ")",
                ", does not exist here (not under the working directory nor a data directory); if the map moved, "
                "pass its YAML with --map (it is checked against the dataset's content hash)");
  auto tm = std::make_shared<const map::TrackMap>(map::load_track_map(path));
  if (!meta.map_hash.empty()) {
    const std::string h = map::track_map_hash(*tm);
    if (h != meta.map_hash)
      F1OPE_THROW(ConfigError, "data.E621", what, ": map ", path, " (content hash ", h, ") is not the map the ",
                  meta.split, " dataset was collected on (hash ", meta.map_hash, ", map ", meta.map_path,
                  "); the map changed since the collection: rebuild the dataset (f1ope_cli dataset build) "
                  "or pass the original map");
    if (!override_path.empty() && override_path != meta.map_path)
      std::cerr << "f1ope: " << what << ": using map " << override_path << " for the " << meta.split
                << " dataset collected on " << meta.map_path << " (same content hash " << h << ")\n";
  }
  return tm;
}

}  // namespace f1ope::data
