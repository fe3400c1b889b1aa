#include "f1ope/eval/job_cache.hpp"

#include <iostream>
#include <nlohmann/json.hpp>
#include <system_error>

#include "f1ope/core/atomic_file.hpp"
#include "f1ope/core/error.hpp"
#include "f1ope/core/provenance.hpp"

namespace f1ope::eval {

namespace fs = std::filesystem;

namespace {
constexpr const char* kEntryFormat = "f1ope.job.v1";
using Json = nlohmann::ordered_json;  // a job file holds a few dozen agents: order kept, size small

/// Checksum of an entry's result: FNV-1a 64 over its compact JSON text (key order as stored).
std::string result_checksum(const Json& result) { return "fnv1a64:" + hex64(fnv1a64(result.dump())); }
}  // namespace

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

std::string encode_job_entry(const std::string& key, const EstimatesFile& result) {
  Json entry;
  const Json r = Json::parse(estimates_json_text(result));
  entry["format"] = kEntryFormat;
  entry["key"] = key;
  entry["checksum"] = result_checksum(r);
  entry["result"] = r;
  return entry.dump(2) + "\n";
}

EstimatesFile decode_job_entry(const std::string& key, const std::string& text, const std::string& source) {
  Json entry;
  try {
    entry = Json::parse(text);
  } catch (const std::exception& e) {
    F1OPE_THROW(IoError, "eval.E1432", "job cache entry ", source, ": not valid JSON (", e.what(), ")");
  }
  const auto str = [&](const char* field) -> std::string {
    if (!entry.is_object() || !entry.contains(field) || !entry[field].is_string())
      F1OPE_THROW(IoError, "eval.E1432", "job cache entry ", source, ": no string field \"", field, "\"");
    return entry[field].get<std::string>();
  };
  if (str("format") != kEntryFormat)
    F1OPE_THROW(IoError, "eval.E1432", "job cache entry ", source, ": format '", str("format"), "', expected ",
                kEntryFormat);
  if (str("key") != key)
    F1OPE_THROW(IoError, "eval.E1433", "job cache entry ", source, ": holds the result of key ", str("key"),
                ", not of ", key);
  if (!entry.contains("result") || !entry["result"].is_object())
    F1OPE_THROW(IoError, "eval.E1432", "job cache entry ", source, ": no \"result\" object");
  const std::string want = result_checksum(entry["result"]);
  if (str("checksum") != want)
    F1OPE_THROW(IoError, "eval.E1434", "job cache entry ", source, ": checksum ", str("checksum"),
                " does not match its content (", want, ")");
  return parse_estimates(entry["result"].dump(), source);
}

std::optional<EstimatesFile> JobCache::load(const std::string& key) const {
  const fs::path p = path_for(key);
  std::error_code ec;
  if (!fs::exists(fs::symlink_status(p, ec))) return std::nullopt;
  try {
    return decode_job_entry(key, read_file(p), p.string());
  } catch (const std::exception& e) {  // any defect: recompute, never trust, never fatal
    std::cerr << "f1ope: warning: ignoring job cache entry (it is recomputed): " << e.what() << "\n";
    return std::nullopt;
  }
}

void JobCache::store(const std::string& key, const EstimatesFile& result) const {
  write_file_atomically(path_for(key), encode_job_entry(key, result));
}

}  // namespace f1ope::eval
