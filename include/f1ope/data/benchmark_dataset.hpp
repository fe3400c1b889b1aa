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

namespace f1ope::data {

struct BenchmarkDatasetOptions {
  std::string world;               ///< world YAML of the collection (e.g. worlds/real.yaml)
  std::string map;                 ///< map YAML (e.g. maps/lab_circuit/lab_circuit.yaml)
  std::filesystem::path out;       ///< directory: train.h5, eval.h5, composition.json, ground_truth.json
  std::uint64_t seed = 0;          ///< ProtocolOptions::seed
  double scale = 1.0;              ///< ProtocolOptions::scale
  int threads = 0;                 ///< OpenMP threads (0 = default); never changes the files
  bool quiet = false;              ///< no progress bar
};

struct BenchmarkDatasetSummary {
  std::string text;                ///< Table 3.4 of both splits, files written and timings
  long long recorded_steps = 0;
  double collection_seconds = 0.0, writing_seconds = 0.0;
};

/// Collects and writes the dataset. Throws the errors of the world / map loaders, the protocol
/// (data.E501) and the collection (data.E601 / E602).
BenchmarkDatasetSummary build_benchmark_dataset(const BenchmarkDatasetOptions& options);

}  // namespace f1ope::data
