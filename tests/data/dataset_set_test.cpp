// One collection = train.h5 + eval.h5 + ground_truth.json of one build: mixed sets are refused.
#include "f1ope/data/dataset_set.hpp"

#include <gtest/gtest.h>

#include "data/synthetic_dataset.hpp"
#include "f1ope/core/error.hpp"
#include "f1ope/data/hdf5_io.hpp"
#include "support/test_util.hpp"

using namespace f1ope;
namespace fs = std::filesystem;

namespace {

data::DatasetMetadata build_meta(std::uint64_t seed, const std::string& split) {
  data::DatasetMetadata m;
  m.split = split;
  m.world_yaml = "name: real\n";
  m.map_path = "maps/lab_circuit/lab_circuit.yaml";
  m.map_hash = "00000000deadbeef";
  m.seed = seed;
  m.created_by = "f1ope_cli dataset build --seed " + std::to_string(seed);
  return m;
}

}  // namespace

TEST(DatasetSet, SplitsOfOneBuildShareTheCollectionId) {
  const data::DatasetMetadata t = build_meta(0, "train"), e = build_meta(0, "eval");
  EXPECT_EQ(data::collection_id_of(t), data::collection_id_of(e));
  EXPECT_EQ(data::collection_id_of(t).size(), 16u);
  EXPECT_NE(data::collection_id_of(t), data::collection_id_of(build_meta(1, "train")));
  data::DatasetMetadata other_world = t;
  other_world.world_yaml = "name: sim\n";
  EXPECT_NE(data::collection_id_of(t), data::collection_id_of(other_world));
}

TEST(DatasetSetBadInput, MixedTrainEvalSetIsRefused) {
  // An interrupted rebuild: a seed-1 train.h5 beside a seed-0 eval.h5.
  const fs::path dir = test::temp_dir("mixedset");
  data::Dataset train = test::small_dataset(), eval = test::small_dataset(11);
  train.meta = build_meta(1, "train");
  eval.meta = build_meta(0, "eval");
  data::write_dataset(dir / "train.h5", train);
  data::write_dataset(dir / "eval.h5", eval);
  const data::Dataset t = data::read_dataset(dir / "train.h5"), e = data::read_dataset(dir / "eval.h5");
  EXPECT_THROW_MSG(data::check_same_collection({{(dir / "train.h5").string(), &t.meta}, {(dir / "eval.h5").string(), &e.meta}}),
                   ConfigError, "[f1ope.data.E1702] " + (dir / "eval.h5").string() + " and " +
                                    (dir / "train.h5").string() + " are not one dataset set: their collection ids differ");
  // The same build is accepted.
  train.meta = build_meta(0, "train");
  data::write_dataset(dir / "train.h5", train);
  const data::Dataset t0 = data::read_dataset(dir / "train.h5");
  EXPECT_NO_THROW(data::check_same_collection({{"train.h5", &t0.meta}, {"eval.h5", &e.meta}}));
}

TEST(DatasetSetBadInput, DifferentMapsAreRefused) {
  data::DatasetMetadata t = build_meta(0, "train"), e = build_meta(0, "eval");
  t.collection_id = e.collection_id = "same";
  e.map_hash = "1111111111111111";
  EXPECT_THROW_MSG(data::check_same_collection({{"train.h5", &t}, {"eval.h5", &e}}), ConfigError,
                   "[f1ope.data.E1703] eval.h5 and train.h5 are not one dataset set: their map hashes differ "
                   "(1111111111111111 vs 00000000deadbeef)");
  // A file that records neither (an older file) is left out of the comparison.
  data::DatasetMetadata old = build_meta(0, "train");
  old.collection_id.clear();
  old.map_hash.clear();
  EXPECT_NO_THROW(data::check_same_collection({{"old.h5", &old}, {"eval.h5", &e}}));
}

TEST(DatasetSetBadInput, GroundTruthOfAnotherCollectionIsRefused) {
  data::Dataset eval = test::small_dataset();
  eval.meta = build_meta(0, "eval");
  eval.meta.collection_id = data::collection_id_of(eval.meta);
  const data::GroundTruth gt = data::compute_ground_truth(eval);
  EXPECT_NO_THROW(data::check_ground_truth_collection(gt, "gt.json", eval.meta, "eval.h5"));
  data::DatasetMetadata rebuilt = build_meta(1, "eval");
  rebuilt.collection_id = data::collection_id_of(rebuilt);
  EXPECT_THROW_MSG(data::check_ground_truth_collection(gt, "gt.json", rebuilt, "eval.h5"), ConfigError,
                   "[f1ope.data.E1705] ground truth gt.json (collection " + gt.collection_id +
                       ") was not computed from eval.h5");
}
