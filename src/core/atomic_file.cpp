#include "f1ope/core/atomic_file.hpp"

#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <csignal>
#include <cstring>
#include <fstream>
#include <mutex>
#include <set>
#include <sstream>

#include "f1ope/core/error.hpp"

namespace f1ope {

namespace fs = std::filesystem;

namespace {

constexpr const char* kTempTag = ".tmp.";

/// "a directory", "a FIFO", ... for an existing non-regular file type; nullptr for a regular file.
const char* non_regular_kind(fs::file_type t) {
  switch (t) {
    case fs::file_type::directory: return "a directory";
    case fs::file_type::fifo: return "a FIFO";
    case fs::file_type::character: return "a character device";
    case fs::file_type::block: return "a block device";
    case fs::file_type::socket: return "a socket";
    case fs::file_type::regular:
    case fs::file_type::not_found:
    case fs::file_type::none: return nullptr;
    default: return "not a regular file";
  }
}

/// Refuses an existing target that is not a regular file (io.E1401).
void require_replaceable(const fs::path& target, const std::string& what) {
  std::error_code ec;
  const fs::file_status st = fs::status(target, ec);
  if (const char* kind = non_regular_kind(st.type()))
    F1OPE_THROW(IoError, "io.E1401", what, " ", target, " is ", kind,
                "; refusing to replace it with a regular file (name a regular file path)");
}

bool process_alive(long pid) {
  if (pid <= 0) return false;
  if (::kill(static_cast<pid_t>(pid), 0) == 0) return true;
  return errno == EPERM;  // exists, owned by someone else
}

struct FileId {
  dev_t dev = 0;
  ino_t ino = 0;
  bool operator==(const FileId& o) const { return dev == o.dev && ino == o.ino; }
};

/// Device + inode of an existing file (following symlinks); false when it does not exist.
bool file_id(const fs::path& p, FileId* id) {
  struct stat st {};
  if (::stat(p.c_str(), &st) != 0) return false;
  id->dev = st.st_dev;
  id->ino = st.st_ino;
  return true;
}

}  // namespace

fs::path write_target(const fs::path& path) {
  fs::path p = path;
  for (int depth = 0; depth < 40; ++depth) {
    std::error_code ec;
    if (!fs::is_symlink(fs::symlink_status(p, ec))) return p;
    const fs::path link = fs::read_symlink(p, ec);
    if (ec) F1OPE_THROW(IoError, "io.E1404", "cannot read symbolic link ", p, ": ", ec.message());
    p = link.is_absolute() ? link : p.parent_path() / link;
  }
  F1OPE_THROW(IoError, "io.E1404", "output ", path, ": too many levels of symbolic links");
}

fs::path temp_path_for(const fs::path& final_path) {
  return fs::path(write_target(final_path).string() + kTempTag + std::to_string(::getpid()));
}

int remove_stale_temporaries(const fs::path& dir) {
  int removed = 0;
  std::error_code ec;
  fs::directory_iterator it(dir.empty() ? fs::path(".") : dir, ec), end;
  for (; !ec && it != end; it.increment(ec)) {
    const std::string name = it->path().filename().string();
    const std::size_t at = name.rfind(kTempTag);
    if (at == std::string::npos || at == 0) continue;
    const std::string digits = name.substr(at + std::strlen(kTempTag));
    if (digits.empty() || digits.size() > 10 || digits.find_first_not_of("0123456789") != std::string::npos)
      continue;
    if (process_alive(std::stol(digits))) continue;
    std::error_code rec;
    if (fs::is_regular_file(fs::symlink_status(it->path(), rec)) && fs::remove(it->path(), rec)) ++removed;
  }
  return removed;
}

void write_atomically(const fs::path& final_path, const std::function<void(const fs::path&)>& write) {
  const fs::path target = write_target(final_path);
  require_replaceable(target, "output");
  if (target.has_parent_path()) {
    std::error_code ec;
    fs::create_directories(target.parent_path(), ec);
    if (ec) F1OPE_THROW(IoError, "io.E001", "cannot create directory ", target.parent_path(), ": ", ec.message());
  }
  {
    // Once per directory and process: a job folder receives thousands of writes.
    static std::mutex mu;
    static std::set<fs::path> cleaned;
    std::error_code aec;
    const fs::path dir = fs::absolute(target, aec).parent_path();
    std::lock_guard<std::mutex> lock(mu);
    if (cleaned.insert(dir).second) remove_stale_temporaries(dir);
  }
  const fs::path tmp = temp_path_for(target);
  try {
    write(tmp);
  } catch (...) {
    std::error_code ec;
    fs::remove(tmp, ec);
    throw;
  }
  std::error_code ec;
  fs::rename(tmp, target, ec);
  if (ec) {
    const std::string why = ec.message();  // before remove() reuses ec
    std::error_code rm;
    fs::remove(tmp, rm);
    F1OPE_THROW(IoError, "io.E002", "cannot rename ", tmp, " to ", target, ": ", why);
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
  std::error_code ec;
  const fs::file_status st = fs::status(path, ec);
  if (fs::exists(st) && !fs::is_regular_file(st))
    F1OPE_THROW(IoError, "io.E1405", "input ", path, " is ", non_regular_kind(st.type()), ", expected a file");
  std::ifstream in(path, std::ios::binary);
  if (!in) F1OPE_THROW(IoError, "io.E005", "cannot open ", path, " for reading");
  std::ostringstream ss;
  ss << in.rdbuf();
  if (in.bad()) F1OPE_THROW(IoError, "io.E005", "read error on ", path);
  return ss.str();
}

fs::path portable_path(const fs::path& p) {
  if (!p.is_absolute()) return p.lexically_normal();
  std::error_code ec;
  const fs::path cwd = fs::current_path(ec);
  if (ec) return p;
  const fs::path rel = p.lexically_normal().lexically_relative(cwd);
  if (rel.empty() || *rel.begin() == "..") return p;
  return rel;
}

void check_outputs(const std::vector<OutputPath>& outputs, const std::vector<fs::path>& inputs) {
  std::vector<std::pair<FileId, fs::path>> input_ids;
  for (const fs::path& in : inputs) {
    FileId id;
    if (!in.empty() && file_id(in, &id)) input_ids.emplace_back(id, in);
  }
  std::vector<std::pair<fs::path, const OutputPath*>> seen;  // lexically normal absolute targets
  for (const OutputPath& o : outputs) {
    if (o.path.empty()) continue;
    const fs::path target = write_target(o.path);
    std::error_code ec;
    const fs::file_status st = fs::status(target, ec);
    // The nearest existing ancestor must be a directory (create_directories would fail later).
    for (fs::path a = fs::absolute(target, ec).parent_path(); !a.empty(); a = a.parent_path()) {
      std::error_code aec;
      const fs::file_status ast = fs::status(a, aec);
      if (fs::exists(ast)) {
        if (!fs::is_directory(ast))
          F1OPE_THROW(IoError, "io.E1403", o.what, " ", o.path, ": ", a, " is not a directory");
        break;
      }
      if (a == a.root_path()) break;
    }
    if (o.kind == OutputPath::Kind::kDirectory) {
      if (fs::exists(st) && !fs::is_directory(st))
        F1OPE_THROW(IoError, "io.E1406", o.what, " ", o.path, ": exists and is not a directory");
      continue;
    }
    require_replaceable(target, o.what);
    FileId id;
    if (file_id(target, &id))
      for (const auto& [iid, ipath] : input_ids)
        if (id == iid)
          F1OPE_THROW(IoError, "io.E1402", o.what, " ", o.path, " is the same file as the input ", ipath,
                      "; writing it would destroy the input (choose another output path)");
    const fs::path norm = fs::absolute(target, ec).lexically_normal();
    for (const auto& [p, other] : seen)
      if (p == norm)
        F1OPE_THROW(IoError, "io.E1407", o.what, " and ", other->what, " name the same file ", o.path);
    seen.emplace_back(norm, &o);
  }
}

}  // namespace f1ope
