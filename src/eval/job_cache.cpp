#include "f1ope/eval/job_cache.hpp"

#include <cstdio>
#include <fstream>
#include <system_error>

#include "f1ope/core/error.hpp"

namespace f1ope::eval {

namespace fs = std::filesystem;

std::uint64_t fnv1a64(std::string_view data, std::uint64_t h) {
  for (const char c : data) {
    h ^= static_cast<unsigned char>(c);
    h *= kFnvPrime;
  }
  return h;
}

std::string hex64(std::uint64_t v) {
  char buf[17];
  std::snprintf(buf, sizeof buf, "%016llx", static_cast<unsigned long long>(v));
  return buf;
}

std::string hash_file_content(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) F1OPE_THROW(IoError, "eval.E101", "cannot read ", path.string(), " to hash it");
  std::uint64_t h = kFnvOffset;
  std::string buf(1 << 16, '\0');
  while (in) {
    in.read(buf.data(), static_cast<std::streamsize>(buf.size()));
    h = fnv1a64(std::string_view(buf.data(), static_cast<std::size_t>(in.gcount())), h);
  }
  if (in.bad()) F1OPE_THROW(IoError, "eval.E101", "read error while hashing ", path.string());
  return hex64(h);
}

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
