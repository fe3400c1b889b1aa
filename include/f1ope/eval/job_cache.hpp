// On-disk job cache of `f1ope_cli benchmark` (issue 8): one result file per job,
// `<out>/jobs/<key>.json`, written atomically (core/atomic_file.hpp), so a killed run leaves
// either a complete result or none. The key is a 64-bit FNV-1a hash (hex) over the job's inputs:
// dataset file content hashes, method configuration, seed and the f1ope version.
#pragma once

#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <string_view>

#include "f1ope/core/hash.hpp"  // fnv1a64, hex64, hash_file_content
#include "f1ope/eval/metrics.hpp"

namespace f1ope::eval {

/// Key of a job: hash over the length-prefixed parts (so ("ab","c") != ("a","bc")).
std::string cache_key(const std::vector<std::string>& parts);

/// Directory `<out>/jobs` of per-job results (EstimatesFile JSON, eval/metrics.hpp).
class JobCache {
 public:
  explicit JobCache(std::filesystem::path out_dir);
  std::filesystem::path path_for(const std::string& key) const;
  /// True when a complete, readable result exists for the key.
  bool has(const std::string& key) const;
  /// The stored result, or nullopt when absent or unreadable (a foreign/corrupt file is treated
  /// as absent and overwritten by the next store).
  std::optional<EstimatesFile> load(const std::string& key) const;
  /// Atomically stores a result.
  void store(const std::string& key, const EstimatesFile& result) const;
  const std::filesystem::path& dir() const { return dir_; }

 private:
  std::filesystem::path dir_;
};

}  // namespace f1ope::eval
