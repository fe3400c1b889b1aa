// Job cache of the benchmark runner: FNV-1a 64 hashing (published test vectors), key stability
// and sensitivity, atomic per-job result files.
#include "f1ope/eval/job_cache.hpp"

#include <gtest/gtest.h>

#include <fstream>

#include "f1ope/core/atomic_file.hpp"
#include "f1ope/core/error.hpp"
#include "support/test_util.hpp"

using namespace f1ope;
using namespace f1ope::eval;
namespace fs = std::filesystem;

TEST(JobCache, Fnv1aMatchesPublishedVectors) {
  // FNV-1a 64 reference values (Fowler/Noll/Vo test suite).
  EXPECT_EQ(fnv1a64(""), 0xcbf29ce484222325ULL);
  EXPECT_EQ(fnv1a64("a"), 0xaf63dc4c8601ec8cULL);
  EXPECT_EQ(fnv1a64("foobar"), 0x85944171f73967e8ULL);
  // Continuation equals hashing the concatenation.
  EXPECT_EQ(fnv1a64("bar", fnv1a64("foo")), fnv1a64("foobar"));
  EXPECT_EQ(hex64(0xaf63dc4c8601ec8cULL), "af63dc4c8601ec8c");
  EXPECT_EQ(hex64(1), "0000000000000001");
}

TEST(JobCache, FileHashFollowsContent) {
  const fs::path d = test::temp_dir("jc_hash");
  // Larger than the 64 KiB read buffer, so the chunked path is exercised.
  std::string big(200000, 'x');
  for (std::size_t i = 0; i < big.size(); i += 7) big[i] = static_cast<char>('a' + i % 26);
  write_file_atomically(d / "a.bin", big);
  EXPECT_EQ(hash_file_content(d / "a.bin"), hex64(fnv1a64(big)));
  const std::string h0 = hash_file_content(d / "a.bin");
  big[123456] ^= 1;
  write_file_atomically(d / "a.bin", big);
  EXPECT_NE(hash_file_content(d / "a.bin"), h0);
  EXPECT_THROW_MSG(hash_file_content(d / "missing.bin"), IoError, "eval.E101");
}

TEST(JobCache, KeyIsStableAndBoundarySensitive) {
  EXPECT_EQ(cache_key({"ab", "c"}), cache_key({"ab", "c"}));
  EXPECT_NE(cache_key({"ab", "c"}), cache_key({"a", "bc"}));
  EXPECT_NE(cache_key({"ab", "c"}), cache_key({"c", "ab"}));
  EXPECT_NE(cache_key({"x"}), cache_key({"x", ""}));
  // Independent recomputation: length-prefixed parts, FNV-1a over "2:ab1:c".
  EXPECT_EQ(cache_key({"ab", "c"}), hex64(fnv1a64("2:ab1:c")));
}

TEST(JobCache, StoreLoadRoundTripAndCorruptFiles) {
  const fs::path d = test::temp_dir("jc_store");
  const JobCache cache(d);
  EXPECT_EQ(cache.dir(), d / "jobs");
  EXPECT_FALSE(cache.has("k1"));
  EXPECT_FALSE(cache.load("k1").has_value());
  EstimatesFile f;
  f.method = "wis";
  f.reward = "progress";
  f.variant = "equations";
  f.gamma = 0.99;
  AgentEstimateEntry a;
  a.agent = "A";
  a.mean = 1.0 / 3.0;
  a.n_starts = 4;
  f.agents.push_back(a);
  a.agent = "B";
  a.mean = -2.5e-7;
  f.agents.push_back(a);
  cache.store("k1", f);
  ASSERT_TRUE(cache.has("k1"));
  const auto g = cache.load("k1");
  ASSERT_TRUE(g.has_value());
  EXPECT_EQ(g->method, "wis");
  ASSERT_EQ(g->agents.size(), 2u);
  EXPECT_EQ(g->agents[0].agent, "A");
  EXPECT_EQ(g->agents[0].mean, 1.0 / 3.0);  // bit-exact round trip
  EXPECT_EQ(g->agents[1].mean, -2.5e-7);
  // Only the final file is left (no temporaries).
  int n = 0;
  for (const auto& e : fs::directory_iterator(d / "jobs")) {
    ++n;
    EXPECT_EQ(e.path().filename(), "k1.json");
  }
  EXPECT_EQ(n, 1);
  // A truncated (corrupt) result counts as absent and is replaced by the next store.
  write_file_atomically(cache.path_for("k2"), "{\"format\": \"f1ope.estim");
  EXPECT_FALSE(cache.has("k2"));
  cache.store("k2", f);
  EXPECT_TRUE(cache.has("k2"));
}
