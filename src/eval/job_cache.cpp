#include "f1ope/eval/job_cache.hpp"

#include <cstdio>
#include <fstream>
#include <system_error>

#include "f1ope/core/error.hpp"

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
