#include "f1ope/core/atomic_file.hpp"

#include <unistd.h>

#include <fstream>
#include <sstream>

#include "f1ope/core/error.hpp"

namespace f1ope {

namespace fs = std::filesystem;

fs::path temp_path_for(const fs::path& final_path) {
  return fs::path(final_path.string() + ".tmp." + std::to_string(::getpid()));
}

void write_atomically(const fs::path& final_path, const std::function<void(const fs::path&)>& write) {
  if (final_path.has_parent_path()) {
    std::error_code ec;
    fs::create_directories(final_path.parent_path(), ec);
    if (ec) F1OPE_THROW(IoError, "io.E001", "cannot create directory ", final_path.parent_path(), ": ", ec.message());
  }
  const fs::path tmp = temp_path_for(final_path);
  try {
    write(tmp);
  } catch (...) {
    std::error_code ec;
    fs::remove(tmp, ec);
    throw;
  }
  std::error_code ec;
  fs::rename(tmp, final_path, ec);
  if (ec) {
    fs::remove(tmp, ec);
    F1OPE_THROW(IoError, "io.E002", "cannot rename ", tmp, " to ", final_path, ": ", ec.message());
  }
}

void write_file_atomically(const fs::path& final_path, const std::string& contents) {
  write_atomically(final_path, [&](const fs::path& tmp) {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out) F1OPE_THROW(IoError, "io.E003", "cannot open ", tmp, " for writing");
    out.write(contents.data(), static_cast<std::streamsize>(contents.size()));
    out.flush();
    if (!out) F1OPE_THROW(IoError, "io.E004", "write to ", tmp, " failed");
  });
}

std::string read_file(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) F1OPE_THROW(IoError, "io.E005", "cannot open ", path, " for reading");
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

}  // namespace f1ope
