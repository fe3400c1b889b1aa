#include "f1ope/core/provenance.hpp"

#include <algorithm>
#include <chrono>
#include <ctime>
#include <fstream>
#include <map>
#include <mutex>
#include <sstream>

#include "core/provenance_data.hpp"
#include "f1ope/core/error.hpp"
#include "f1ope/core/version.hpp"

namespace f1ope {

const char* version() { return detail::kProvenance.version; }

const BuildInfo& build_info() {
  static const BuildInfo info = [] {
    const auto& p = detail::kProvenance;
    return BuildInfo{p.version, p.commit, p.source_hash, p.build_type, p.compiler, p.flags};
  }();
  return info;
}

const std::vector<std::string>& source_parts() {
  static const std::vector<std::string> parts = [] {
    std::vector<std::string> v;
    for (const auto& [part, hash] : detail::kProvenance.part_hashes) v.emplace_back(part);
    return v;
  }();
  return parts;
}

namespace {
std::mutex& override_mutex() {
  static std::mutex m;
  return m;
}
std::map<std::string, std::string>& overrides() {
  static std::map<std::string, std::string> o;
  return o;
}
}  // namespace

std::string source_hash(const std::string& part) {
  {
    std::lock_guard<std::mutex> lock(override_mutex());
    if (auto it = overrides().find(part); it != overrides().end()) return it->second;
  }
  for (const auto& [p, hash] : detail::kProvenance.part_hashes)
    if (part == p) return hash;
  std::ostringstream known;
  for (const std::string& p : source_parts()) known << (known.tellp() > 0 ? ", " : "") << p;
  F1OPE_THROW(ConfigError, "core.E1003", "source_hash: unknown library part '", part, "' (parts: ", known.str(), ")");
}

std::string code_identity(const std::vector<std::string>& parts) {
  for (const std::string& p : parts) source_hash(p);  // rejects unknown parts
  std::string id = std::string("f1ope ") + version();
  for (const std::string& p : source_parts())
    if (std::find(parts.begin(), parts.end(), p) != parts.end()) id += " " + p + ":" + source_hash(p);
  return id;
}

void override_source_hash_for_testing(const std::string& part, const std::string& hash) {
  source_hash(part);  // rejects unknown parts
  std::lock_guard<std::mutex> lock(override_mutex());
  if (hash.empty())
    overrides().erase(part);
  else
    overrides()[part] = hash;
}

std::string cpu_model() {
  std::ifstream in("/proc/cpuinfo");
  std::string line;
  while (std::getline(in, line)) {
    if (line.rfind("model name", 0) == 0) {
      const auto colon = line.find(':');
      if (colon == std::string::npos) break;
      std::string v = line.substr(colon + 1);
      v.erase(0, v.find_first_not_of(" \t"));
      return v;
    }
  }
  return "unknown";
}

std::string utc_timestamp() {
  const std::time_t t = std::chrono::system_clock::to_time_t(std::chrono::system_clock::now());
  std::tm tm{};
  gmtime_r(&t, &tm);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", &tm);
  return buf;
}

std::string command_line() {
  std::ifstream in("/proc/self/cmdline", std::ios::binary);
  std::string all((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  std::string out;
  std::size_t pos = 0;
  while (pos < all.size()) {
    const std::size_t end = std::min(all.find('\0', pos), all.size());
    const std::string arg = all.substr(pos, end - pos);
    pos = end + 1;
    const bool plain = !arg.empty() && arg.find_first_not_of("abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ"
                                                             "0123456789-_./=:,+@%") == std::string::npos;
    std::string q = arg;
    if (!plain) {
      q = "'";
      for (char c : arg) q += c == '\'' ? std::string("'\\''") : std::string(1, c);
      q += "'";
    }
    out += (out.empty() ? "" : " ") + q;
  }
  return out;
}

}  // namespace f1ope
