#include "f1ope/core/atomic_file.hpp"

#include <gtest/gtest.h>

#include <sys/stat.h>
#include <sys/sysmacros.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <fstream>
#include <functional>

#include "f1ope/core/error.hpp"
#include "support/test_util.hpp"

namespace fs = std::filesystem;

TEST(AtomicFile, WritesAndReadsBack) {
  const fs::path dir = f1ope::test::temp_dir("atomic");
  const fs::path p = dir / "sub" / "a.txt";
  f1ope::write_file_atomically(p, "hello");
  EXPECT_EQ(f1ope::read_file(p), "hello");
  EXPECT_FALSE(fs::exists(f1ope::temp_path_for(p)));
}

TEST(AtomicFile, InterruptedWriteLeavesOldFileIntact) {
  const fs::path dir = f1ope::test::temp_dir("atomic");
  const fs::path p = dir / "b.txt";
  f1ope::write_file_atomically(p, "old");
  EXPECT_THROW(f1ope::write_atomically(p,
                                       [](const fs::path& tmp) {
                                         std::ofstream(tmp) << "half";
                                         throw std::runtime_error("killed");
                                       }),
               std::runtime_error);
  EXPECT_EQ(f1ope::read_file(p), "old");
  EXPECT_FALSE(fs::exists(f1ope::temp_path_for(p)));
}

TEST(AtomicFile, MissingFileNamesPath) {
  EXPECT_THROW_MSG(f1ope::read_file("/nonexistent/x.bin"), f1ope::IoError, "/nonexistent/x.bin");
}

// --- Safe outputs (issue 21) ---

namespace {

std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const f1ope::Error& e) {
    return e.what();
  }
  return "";
}

long dead_pid() {
  // A pid above the kernel's pid_max cannot be alive.
  long max = 4194304;
  std::ifstream in("/proc/sys/kernel/pid_max");
  if (in) in >> max;
  return max + 1;
}

}  // namespace

TEST(AtomicFileBadInput, RefusesDirectoryFifoAndSocketTargets) {
  const fs::path dir = f1ope::test::temp_dir("atomic_kinds");
  fs::create_directories(dir / "d");
  EXPECT_THROW_MSG(f1ope::write_file_atomically(dir / "d", "x"), f1ope::IoError, "io.E1401");
  EXPECT_TRUE(fs::is_directory(dir / "d"));
  ASSERT_EQ(::mkfifo((dir / "fifo").c_str(), 0600), 0);
  EXPECT_THROW_MSG(f1ope::write_file_atomically(dir / "fifo", "x"), f1ope::IoError, "is a FIFO");
  EXPECT_TRUE(fs::is_fifo(dir / "fifo"));
  EXPECT_THROW_MSG(f1ope::check_outputs({{dir / "fifo", f1ope::OutputPath::Kind::kFile, "--out"}}, {}),
                   f1ope::IoError, "--out");
}

TEST(AtomicFileBadInput, RefusesAPrivateCharacterDevice) {
  const fs::path dir = f1ope::test::temp_dir("atomic_dev");
  const fs::path dev = dir / "null";
  if (::mknod(dev.c_str(), S_IFCHR | 0600, makedev(1, 3)) != 0)
    GTEST_SKIP() << "mknod not permitted here (needs root): " << std::strerror(errno);
  EXPECT_THROW_MSG(f1ope::write_file_atomically(dev, "x"), f1ope::IoError, "is a character device");
  EXPECT_TRUE(fs::is_character_file(dev));  // still a device, not replaced by a regular file
  // Through a symlink too.
  fs::create_symlink(dev, dir / "link");
  EXPECT_THROW_MSG(f1ope::write_file_atomically(dir / "link", "x"), f1ope::IoError, "io.E1401");
  EXPECT_TRUE(fs::is_character_file(dev));
}

TEST(AtomicFileBadInput, SymlinkWritesThroughToItsTarget) {
  const fs::path dir = f1ope::test::temp_dir("atomic_link");
  fs::create_directories(dir / "real");
  f1ope::write_file_atomically(dir / "real" / "t.txt", "old");
  fs::create_symlink("real/t.txt", dir / "l.txt");  // relative link
  EXPECT_EQ(f1ope::write_target(dir / "l.txt"), dir / "real" / "t.txt");
  EXPECT_EQ(f1ope::temp_path_for(dir / "l.txt").parent_path(), dir / "real");  // temp beside the target
  f1ope::write_file_atomically(dir / "l.txt", "new");
  EXPECT_TRUE(fs::is_symlink(dir / "l.txt"));  // the link stays a link
  EXPECT_EQ(f1ope::read_file(dir / "real" / "t.txt"), "new");
  // A dangling link creates its target.
  fs::create_symlink(dir / "real" / "fresh.txt", dir / "dangling");
  f1ope::write_file_atomically(dir / "dangling", "made");
  EXPECT_EQ(f1ope::read_file(dir / "real" / "fresh.txt"), "made");
  EXPECT_TRUE(fs::is_symlink(dir / "dangling"));
}

TEST(AtomicFileBadInput, StaleTemporariesOfDeadProcessesAreRemoved) {
  const fs::path dir = f1ope::test::temp_dir("atomic_stale");
  const fs::path dead = dir / ("a.txt.tmp." + std::to_string(dead_pid()));
  const fs::path live = dir / ("b.txt.tmp." + std::to_string(::getpid()));
  const fs::path other = dir / "notes.tmp.txt";  // not a temporary of ours
  std::ofstream(dead) << "half";
  std::ofstream(live) << "being written";
  std::ofstream(other) << "keep";
  EXPECT_EQ(f1ope::remove_stale_temporaries(dir), 1);
  EXPECT_FALSE(fs::exists(dead));
  EXPECT_TRUE(fs::exists(live));
  EXPECT_TRUE(fs::exists(other));
  // write_atomically cleans the target's directory.
  std::ofstream(dead) << "half";
  f1ope::write_file_atomically(dir / "c.txt", "x");
  EXPECT_FALSE(fs::exists(dead));
}

TEST(AtomicFileBadInput, FailedRenameNamesTheRealError) {
  const fs::path dir = f1ope::test::temp_dir("atomic_rename");
  // The writer creates no temporary: rename fails with ENOENT, which the message must name
  // (it used to print "Success": the error code was overwritten before formatting).
  const std::string msg = error_of([&] { f1ope::write_atomically(dir / "x.txt", [](const fs::path&) {}); });
  EXPECT_NE(msg.find("io.E002"), std::string::npos) << msg;
  EXPECT_NE(msg.find(std::strerror(ENOENT)), std::string::npos) << msg;
  EXPECT_EQ(msg.find("Success"), std::string::npos) << msg;
}

TEST(AtomicFileBadInput, GuardRefusesAnOutputThatIsAnInput) {
  const fs::path dir = f1ope::test::temp_dir("atomic_guard");
  f1ope::write_file_atomically(dir / "in.h5", "data");
  using K = f1ope::OutputPath::Kind;
  EXPECT_THROW_MSG(f1ope::check_outputs({{dir / "in.h5", K::kFile, "--out"}}, {dir / "in.h5"}), f1ope::IoError,
                   "io.E1402");
  // The same file under another name: a hard link, a symlink, a path with "..".
  fs::create_hard_link(dir / "in.h5", dir / "hard.h5");
  fs::create_symlink(dir / "in.h5", dir / "soft.h5");
  fs::create_directories(dir / "sub");
  for (const fs::path& alias : {dir / "hard.h5", dir / "soft.h5", dir / "sub" / ".." / "in.h5"})
    EXPECT_THROW_MSG(f1ope::check_outputs({{alias, K::kFile, "--csv"}}, {dir / "in.h5"}), f1ope::IoError,
                     "same file as the input");
  // An output under a file, a directory output that is a file, two outputs naming one file.
  EXPECT_THROW_MSG(f1ope::check_outputs({{dir / "in.h5" / "x.json", K::kFile, "--out"}}, {}), f1ope::IoError,
                   "io.E1403");
  EXPECT_THROW_MSG(f1ope::check_outputs({{dir / "in.h5", K::kDirectory, "--out"}}, {}), f1ope::IoError, "io.E1406");
  EXPECT_THROW_MSG(f1ope::check_outputs({{dir / "o.json", K::kFile, "--out"}, {dir / "o.json", K::kFile, "--csv"}}, {}),
                   f1ope::IoError, "io.E1407");
  // Fine: new files, an existing regular file that is not an input, optional (empty) outputs.
  EXPECT_NO_THROW(f1ope::check_outputs({{dir / "new.json", K::kFile, "--out"}, {"", K::kFile, "--png"},
                                        {dir / "hard.h5", K::kFile, "--dump"}, {dir / "newdir", K::kDirectory, "--out"}},
                                       {dir / "missing.h5"}));
  EXPECT_FALSE(fs::exists(dir / "newdir"));  // the guard creates nothing
}

TEST(AtomicFileBadInput, ReadFileRefusesADirectory) {
  const fs::path dir = f1ope::test::temp_dir("atomic_readdir");
  EXPECT_THROW_MSG(f1ope::read_file(dir), f1ope::IoError, "io.E1405");
}

TEST(AtomicFile, PortablePathIsRelativeUnderTheWorkingDirectory) {
  const fs::path cwd = fs::current_path();
  EXPECT_EQ(f1ope::portable_path(cwd / "maps" / "a.yaml"), fs::path("maps/a.yaml"));
  EXPECT_EQ(f1ope::portable_path("maps/./b.yaml"), fs::path("maps/b.yaml"));
  EXPECT_EQ(f1ope::portable_path("/nonexistent_root_dir/c.yaml"), fs::path("/nonexistent_root_dir/c.yaml"));
}
