#include "f1ope/core/atomic_file.hpp"

#include <gtest/gtest.h>

#include <fstream>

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
