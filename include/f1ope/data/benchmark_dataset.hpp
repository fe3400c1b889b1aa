// The benchmark dataset as one library service (thesis §3.3/§3.4, Table 3.4): the collection plan
// of the protocol (protocol.hpp) run in a world (collection.hpp: every episode of both splits in
// one parallel loop, one world per thread), rewards on the map's track, the train/eval files,
// their composition and the ground truth of the eval agents. `f1ope_cli dataset build` and
// `f1ope_cli benchmark` (when its data directory is empty) both call it. Outputs are written
// atomically and do not depend on the thread count.
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "f1ope/data/dataset.hpp"
#include "f1ope/data/ground_truth.hpp"

namespace f1ope::data {

struct BenchmarkDatasetOptions {
  std::string world;               ///< world YAML of the collection (e.g. worlds/real.yaml)
  std::string map;                 ///< map YAML (e.g. maps/lab_circuit/lab_circuit.yaml)
  std::filesystem::path out;       ///< directory: train.h5, eval.h5, composition.json, ground_truth.json
  std::uint64_t seed = 0;          ///< ProtocolOptions::seed
  double scale = 1.0;              ///< ProtocolOptions::scale
  std::vector<std::string> eval_agents;  ///< ProtocolOptions::eval_agents (empty: the thesis's 15)
  int threads = 0;                 ///< OpenMP threads (0 = default); never changes the files
  bool quiet = false;              ///< no progress bar
};

struct BenchmarkDatasetSummary {
  std::string text;                ///< Table 3.4 of both splits, files written and timings
  long long recorded_steps = 0;
  double collection_seconds = 0.0, writing_seconds = 0.0;
};

/// Ground truth of policies that are not in a dataset (issue 19: `ground-truth --target`): each
/// target drives `episodes` episodes in the world by the collection protocol of the dataset
/// (collection.hpp), episode i from start point i % 10 with seed derive_seed(derive_seed(seed,
/// k), i) for target k; the returns are those of compute_ground_truth (§5.1). Bit-identical for
/// any thread count. ConfigError data.E1763 for episodes < 1 or no target.
struct PolicyGroundTruthOptions {
  std::string world, map;             ///< world YAML, map YAML
  std::vector<std::string> targets;   ///< policy names or YAML specs of any registered family
  int episodes = 50;
  std::uint64_t seed = 0;
  int threads = 0;
  double gamma = kDefaultGamma;
};
/// The ground truth and the collected eval-role dataset of the targets.
GroundTruth policy_ground_truth(const PolicyGroundTruthOptions& options, Dataset* episodes_out = nullptr);

/// Collects and writes the dataset. Throws the errors of the world / map loaders, the protocol
/// (data.E501) and the collection (data.E601 / E602).
BenchmarkDatasetSummary build_benchmark_dataset(const BenchmarkDatasetOptions& options);

}  // namespace f1ope::data
