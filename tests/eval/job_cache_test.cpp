// Job cache of the benchmark runner: key stability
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
