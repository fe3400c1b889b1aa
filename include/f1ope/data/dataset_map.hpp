// The map a dataset was collected on: one place that resolves it (an explicit path or the one the
// dataset names) and checks that it is still the same map (content hash), so a regenerated track
// cannot silently pair old data with new racelines.
#pragma once

#include <memory>
#include <string>

#include "f1ope/data/dataset.hpp"
#include "f1ope/map/track_map.hpp"

namespace f1ope::data {

/// `override_path` when not empty, else the map the dataset names. Throws ConfigError (data.E620)
/// when neither names one; `what` names the caller in the message (e.g. "estimate --method mb").
std::string dataset_map_path(const DatasetMetadata& meta, const std::string& override_path, const std::string& what);

/// Loads dataset_map_path(...) (a relative path: under the working directory, then the data
/// directories, core/data_dir.hpp) and compares map::track_map_hash with meta.map_hash (skipped when
/// the dataset records no hash). Throws ConfigError (data.E621) on a mismatch, naming the map, the
/// dataset and both hashes: the map changed since the collection, so rebuild the dataset. Throws
/// IoError (data.E1002) when the dataset's own map does not exist here (moved): pass it as
/// override_path (--map); a moved map with the recorded hash is then used with a note on stderr.
std::shared_ptr<const map::TrackMap> load_dataset_map(const DatasetMetadata& meta, const std::string& override_path,
                                                      const std::string& what);

}  // namespace f1ope::data
