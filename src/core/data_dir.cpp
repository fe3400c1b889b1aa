#include "f1ope/core/data_dir.hpp"

#include <cstdlib>

namespace f1ope {

namespace fs = std::filesystem;

namespace {
fs::path executable_dir() {
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);  // Linux; elsewhere only F1OPE_DATA_DIR
  return ec ? fs::path() : exe.parent_path();
}
}  // namespace

std::vector<fs::path> data_dirs() {
  std::vector<fs::path> dirs;
  std::error_code ec;
  auto add = [&](const fs::path& d) {
    if (!d.empty() && fs::is_directory(d, ec)) dirs.push_back(d.lexically_normal());
  };
  if (const char* env = std::getenv("F1OPE_DATA_DIR"); env && *env) add(env);
  if (const fs::path exe = executable_dir(); !exe.empty()) {
    add(exe / ".." / "share" / "f1ope");
    add(exe / "share" / "f1ope");
  }
  return dirs;
}

fs::path resolve_data_path(const fs::path& path) {
  std::error_code ec;
  if (path.empty() || path.is_absolute() || fs::exists(path, ec)) return path;
  for (const fs::path& d : data_dirs())
    if (fs::exists(d / path, ec)) return d / path;
  return path;
}

}  // namespace f1ope
