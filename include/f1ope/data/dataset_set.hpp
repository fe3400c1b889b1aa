// A dataset set: the train.h5, eval.h5 and ground_truth.json of one collection. Every file
// records the collection's id (DatasetMetadata::collection_id, GroundTruth::collection_id) and the
// map's content hash, so a set mixed from two builds (an interrupted rebuild leaves a seed-1
// train.h5 beside a seed-0 eval.h5) or from two maps is refused before any estimate is made.
#pragma once

#include <string>
#include <vector>

#include "f1ope/data/dataset.hpp"
#include "f1ope/data/ground_truth.hpp"

namespace f1ope::data {

/// One file of a set: its path (for messages) and its metadata.
struct SetMember {
  std::string path;
  const DatasetMetadata* meta = nullptr;
};

/// Refuses files of different collections: ConfigError data.E1702 (collection ids differ) or
/// data.E1703 (map hashes differ: the map check of one file then covers all), naming both files
/// and values. A file that records no collection id / map hash is left out of that comparison
/// (its reader warned: data.E1711, data.E1712).
void check_same_collection(const std::vector<SetMember>& files);

/// Refuses a ground truth computed from another collection than `eval` (ConfigError data.E1705).
/// Skipped when either records no collection id.
void check_ground_truth_collection(const GroundTruth& gt, const std::string& ground_truth_path,
                                   const DatasetMetadata& eval, const std::string& eval_path);

}  // namespace f1ope::data
