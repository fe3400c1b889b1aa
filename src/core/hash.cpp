#include "f1ope/core/hash.hpp"

#include <cstdio>
#include <fstream>

#include "f1ope/core/error.hpp"

namespace f1ope {

std::string hex64(std::uint64_t v) {
  char buf[17];
  std::snprintf(buf, sizeof buf, "%016llx", static_cast<unsigned long long>(v));
  return buf;
}

std::uint64_t fnv1a64_file(const std::filesystem::path& path, std::uint64_t h) {
  std::ifstream in(path, std::ios::binary);
  if (!in) F1OPE_THROW(IoError, "core.E201", "cannot read ", path.string(), " to hash it");
  std::string buf(1 << 16, '\0');
  while (in) {
    in.read(buf.data(), static_cast<std::streamsize>(buf.size()));
    h = fnv1a64(std::string_view(buf.data(), static_cast<std::size_t>(in.gcount())), h);
  }
  if (in.bad()) F1OPE_THROW(IoError, "core.E201", "read error while hashing ", path.string());
  return h;
}

}  // namespace f1ope
