// Content hashes: 64-bit FNV-1a over bytes and files, printed as 16 hex digits. Used for the map
// hash of a dataset (data/dataset_map.hpp) and the benchmark cache keys (eval/job_cache.hpp).
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <string_view>

namespace f1ope {

constexpr std::uint64_t kFnvOffset = 14695981039346656037ULL;
constexpr std::uint64_t kFnvPrime = 1099511628211ULL;

/// FNV-1a 64 of `data`, continuing from `h`.
constexpr std::uint64_t fnv1a64(std::string_view data, std::uint64_t h = kFnvOffset) {
  for (const char c : data) {
    h ^= static_cast<unsigned char>(c);
    h *= kFnvPrime;
  }
  return h;
}
/// 16 lowercase hex digits.
std::string hex64(std::uint64_t v);
/// hex64(fnv1a64(bytes)).
inline std::string fnv1a64_hex(std::string_view bytes) { return hex64(fnv1a64(bytes)); }
/// FNV-1a 64 of a file's bytes, continuing from `h`. Throws IoError (core.E201) when it cannot be read.
std::uint64_t fnv1a64_file(const std::filesystem::path& path, std::uint64_t h = kFnvOffset);
/// hex64(fnv1a64_file(path)).
inline std::string hash_file_content(const std::filesystem::path& path) { return hex64(fnv1a64_file(path)); }

}  // namespace f1ope
