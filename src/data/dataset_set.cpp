#include "f1ope/data/dataset_set.hpp"

#include "f1ope/core/error.hpp"

namespace f1ope::data {

namespace {

/// The first member that records `field`, then every other member that records it must agree.
template <typename Get>
void check_field(const std::vector<SetMember>& files, Get get, const char* id, const char* what, const char* fix) {
  const SetMember* first = nullptr;
  for (const SetMember& f : files) {
    if (!f.meta || get(*f.meta).empty()) continue;
    if (!first) {
      first = &f;
      continue;
    }
    if (get(*f.meta) != get(*first->meta))
      F1OPE_THROW(ConfigError, id, f.path, " and ", first->path, " are not one dataset set: their ", what, " differ (",
                  get(*f.meta), " vs ", get(*first->meta), "); ", fix);
  }
}

}  // namespace

void check_same_collection(const std::vector<SetMember>& files) {
  check_field(
      files, [](const DatasetMetadata& m) -> const std::string& { return m.collection_id; }, "data.E1702",
      "collection ids",
      "they come from different `dataset build` runs (e.g. an interrupted rebuild with another seed): rebuild the "
      "whole set into one directory");
  check_field(
      files, [](const DatasetMetadata& m) -> const std::string& { return m.map_hash; }, "data.E1703",
      "map hashes", "they were collected on different maps: rebuild the set on one map");
}

void check_ground_truth_collection(const GroundTruth& gt, const std::string& ground_truth_path,
                                   const DatasetMetadata& eval, const std::string& eval_path) {
  if (gt.collection_id.empty() || eval.collection_id.empty()) return;
  if (gt.collection_id != eval.collection_id)
    F1OPE_THROW(ConfigError, "data.E1705", "ground truth ", ground_truth_path, " (collection ", gt.collection_id,
                ") was not computed from ", eval_path, " (collection ", eval.collection_id,
                "): recompute it with f1ope_cli ground-truth --data ", eval_path);
}

}  // namespace f1ope::data
