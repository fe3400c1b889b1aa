#include "f1ope/eval/job_cache.hpp"

#include <cstdio>
#include <fstream>
#include <system_error>

#include "f1ope/core/error.hpp"
#include "f1ope/core/provenance.hpp"

namespace f1ope::eval {

namespace fs = std::filesystem;

std::string cache_key(const std::vector<std::string>& parts) {
  std::uint64_t h = kFnvOffset;
  for (const std::string& p : parts) {
    h = fnv1a64(std::to_string(p.size()) + ":", h);
    h = fnv1a64(p, h);
  }
  return hex64(h);
}

std::vector<std::string> code_parts_of(Family family) {
  std::vector<std::string> parts = {"core", "map", "sim", "agents", "data", "ope_batch", "eval"};
  switch (family) {
    case Family::kSimulation: parts.insert(parts.end(), {"ope_mb"}); break;
    case Family::kModelBased: parts.insert(parts.end(), {"nn", "ope_mb"}); break;
    case Family::kFqe: parts.insert(parts.end(), {"nn", "ope_fqe"}); break;
    case Family::kIs: parts.insert(parts.end(), {"ope_is"}); break;
    case Family::kDr: parts.insert(parts.end(), {"nn", "ope_is", "ope_fqe", "ope_dr"}); break;
    default: return source_parts();
  }
  return parts;
}

std::string code_identity_of(Family family) { return code_identity(code_parts_of(family)); }

JobCache::JobCache(fs::path out_dir) : dir_(std::move(out_dir) / "jobs") {}

fs::path JobCache::path_for(const std::string& key) const { return dir_ / (key + ".json"); }

bool JobCache::has(const std::string& key) const { return load(key).has_value(); }

std::optional<EstimatesFile> JobCache::load(const std::string& key) const {
  const fs::path p = path_for(key);
  std::error_code ec;
  if (!fs::is_regular_file(p, ec)) return std::nullopt;
  try {
    return read_estimates(p);
  } catch (const Error&) {
    return std::nullopt;
  }
}

void JobCache::store(const std::string& key, const EstimatesFile& result) const {
  write_estimates(path_for(key), result);
}

}  // namespace f1ope::eval
