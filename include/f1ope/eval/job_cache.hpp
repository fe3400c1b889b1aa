// On-disk job cache of `f1ope_cli benchmark` (issue 8): one result file per job,
// `<out>/jobs/<key>.json`, written atomically (core/atomic_file.hpp), so a killed run leaves
// either a complete result or none. The key is a 64-bit FNV-1a hash (hex) over the job's inputs:
// dataset file content hashes, method configuration, seed and the identity of the code the job's
// family runs (code_identity_of: the source hashes of exactly those library parts), so a rerun
// after a code change recomputes the jobs (and models) whose code changed and reuses the rest.
//
// An entry cannot lie: it is {"format": "f1ope.job.v1", "key": K, "checksum": "fnv1a64:<hex>",
// "result": <estimates file>}, the checksum taken over the result's compact JSON. An entry that
// does not parse, has a field of the wrong type, another key (a file copied from another job) or
// a checksum that does not match is reported with a warning and recomputed; it is never trusted
// and never fatal.
#pragma once

#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <string_view>

#include "f1ope/core/hash.hpp"  // fnv1a64, hex64, hash_file_content
#include "f1ope/eval/method_names.hpp"
#include "f1ope/eval/metrics.hpp"

namespace f1ope::eval {

/// Key of a job: hash over the length-prefixed parts (so ("ab","c") != ("a","bc")).
std::string cache_key(const std::vector<std::string>& parts);

/// Text of the cache entry of `result` under `key`, and its checked inverse: throws IoError
/// eval.E1432 (malformed), eval.E1433 (another key), eval.E1434 (checksum mismatch), eval.E1430
/// (wrong JSON types).
std::string encode_job_entry(const std::string& key, const EstimatesFile& result);
EstimatesFile decode_job_entry(const std::string& key, const std::string& text, const std::string& source);
/// The library parts (core/provenance.hpp) whose code a family's results depend on: every family
/// the common pipeline (core, map, sim, agents, data, ope_batch, eval), plus Simulation ope_mb;
/// Model-based nn, ope_mb; FQE nn, ope_fqe; IS ope_is; DR nn, ope_is, ope_fqe, ope_dr; Other all.
std::vector<std::string> code_parts_of(Family family);
/// code_identity(code_parts_of(family)): the part of every cache key that names the code.
std::string code_identity_of(Family family);

/// Directory `<out>/jobs` of per-job results (EstimatesFile JSON, eval/metrics.hpp).
class JobCache {
 public:
  explicit JobCache(std::filesystem::path out_dir);
  std::filesystem::path path_for(const std::string& key) const;
  /// True when a complete, readable result exists for the key.
  bool has(const std::string& key) const;
  /// The stored result, or nullopt when absent or unverifiable (then a warning names the defect;
  /// the entry is treated as absent and overwritten by the next store).
  std::optional<EstimatesFile> load(const std::string& key) const;
  /// Atomically stores a result.
  void store(const std::string& key, const EstimatesFile& result) const;
  const std::filesystem::path& dir() const { return dir_; }

 private:
  std::filesystem::path dir_;
};

}  // namespace f1ope::eval
