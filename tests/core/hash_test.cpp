// Content hashes (core/hash.hpp): FNV-1a 64 against the published Fowler/Noll/Vo vectors, file
// hashing across the read-buffer boundary, and the error for a missing file.
#include "f1ope/core/hash.hpp"

#include <gtest/gtest.h>

#include <string>

#include "f1ope/core/atomic_file.hpp"
#include "f1ope/core/error.hpp"
#include "support/test_util.hpp"

using namespace f1ope;
namespace fs = std::filesystem;

TEST(Hash, Fnv1aMatchesPublishedVectors) {
  // FNV-1a 64 reference values (Fowler/Noll/Vo test suite).
  EXPECT_EQ(fnv1a64(""), 0xcbf29ce484222325ULL);
  EXPECT_EQ(fnv1a64("a"), 0xaf63dc4c8601ec8cULL);
  EXPECT_EQ(fnv1a64("foobar"), 0x85944171f73967e8ULL);
  // Continuation equals hashing the concatenation.
  EXPECT_EQ(fnv1a64("bar", fnv1a64("foo")), fnv1a64("foobar"));
  EXPECT_EQ(hex64(0xaf63dc4c8601ec8cULL), "af63dc4c8601ec8c");
  EXPECT_EQ(hex64(1), "0000000000000001");
}

TEST(Hash, FileHashFollowsContent) {
  const fs::path d = test::temp_dir("core_hash");
  // Larger than the 64 KiB read buffer, so the chunked path is exercised.
  std::string big(200000, 'x');
  for (std::size_t i = 0; i < big.size(); i += 7) big[i] = static_cast<char>('a' + i % 26);
  write_file_atomically(d / "a.bin", big);
  EXPECT_EQ(hash_file_content(d / "a.bin"), hex64(fnv1a64(big)));
  const std::string h0 = hash_file_content(d / "a.bin");
  big[123456] ^= 1;
  write_file_atomically(d / "a.bin", big);
  EXPECT_NE(hash_file_content(d / "a.bin"), h0);
  EXPECT_THROW_MSG(hash_file_content(d / "missing.bin"), IoError, "core.E201");
}

TEST(Hash, HexDigestOfBytes) {
  EXPECT_EQ(fnv1a64_hex(""), "cbf29ce484222325");
  EXPECT_EQ(fnv1a64_hex("foobar"), "85944171f73967e8");
}
