// Job cache of the benchmark runner: key stability and sensitivity, atomic per-job result files,
// and the code identity in every key (a changed implementation invalidates exactly its jobs).
#include "f1ope/eval/job_cache.hpp"

#include <gtest/gtest.h>

#include <fstream>
#include <nlohmann/json.hpp>
#include <map>
#include <set>

#include "f1ope/core/atomic_file.hpp"
#include "f1ope/core/error.hpp"
#include "f1ope/core/provenance.hpp"
#include "f1ope/core/version.hpp"
#include "f1ope/eval/benchmark.hpp"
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

// --- A cache that cannot lie (issue 21) ---

namespace {
EstimatesFile two_agents() {
  EstimatesFile f;
  f.method = "tpdwis";
  f.reward = "progress";
  f.variant = "equations";
  for (const char* n : {"ftg_a", "pp_b"}) {
    AgentEstimateEntry a;
    a.agent = n;
    a.mean = 7.25;
    a.n_starts = 50;
    f.agents.push_back(a);
  }
  return f;
}
std::string replace_once(std::string s, const std::string& from, const std::string& to) {
  const std::size_t k = s.find(from);
  EXPECT_NE(k, std::string::npos) << from;
  if (k != std::string::npos) s.replace(k, from.size(), to);
  return s;
}
}  // namespace

TEST(JobCacheBadInput, EntryStoresItsKeyAndChecksum) {
  const std::string text = encode_job_entry("k1", two_agents());
  const auto j = nlohmann::json::parse(text);
  EXPECT_EQ(j["format"], "f1ope.job.v1");
  EXPECT_EQ(j["key"], "k1");
  // Independent recomputation: FNV-1a 64 over the compact JSON of the result, keys in file order.
  const auto r = nlohmann::ordered_json::parse(text)["result"];
  EXPECT_EQ(j["checksum"], "fnv1a64:" + hex64(fnv1a64(r.dump())));
  EXPECT_EQ(decode_job_entry("k1", text, "e").agents.size(), 2u);
}

TEST(JobCacheBadInput, TamperedForeignAndMistypedEntriesAreRecomputedNotTrusted) {
  const fs::path d = test::temp_dir("jc_tamper");
  const JobCache cache(d);
  cache.store("k1", two_agents());
  const std::string good = read_file(cache.path_for("k1"));
  ASSERT_TRUE(cache.load("k1").has_value());
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"single-token edit of a value", replace_once(good, "7.25", "7.26")},
      {"agent renamed", replace_once(good, "\"pp_b\"", "\"pp_c\"")},
      {"agents emptied", replace_once(replace_once(good, "\"ftg_a\"", "\"x\""), "\"pp_b\"", "\"y\"")},
      {"wrong JSON type", replace_once(good, "\"n_starts\": 50", "\"n_starts\": \"fifty\"")},
      {"key is not a string", replace_once(good, "\"key\": \"k1\"", "\"key\": 1")},
      {"checksum removed", replace_once(good, "\"checksum\"", "\"checksun\"")},
      {"truncated", good.substr(0, good.size() / 2)},
      {"garbage", std::string("\x00\xff{[", 4)},
  };
  for (const auto& [what, text] : cases) {
    write_file_atomically(cache.path_for("k1"), text);
    testing::internal::CaptureStderr();
    EXPECT_FALSE(cache.load("k1").has_value()) << what;  // never trusted, never fatal
    const std::string warn = testing::internal::GetCapturedStderr();
    EXPECT_NE(warn.find("warning: ignoring job cache entry"), std::string::npos) << what << ": " << warn;
  }
  // Another job's (valid) entry copied under this key: refused by the stored key.
  cache.store("k2", two_agents());
  fs::copy_file(cache.path_for("k2"), cache.path_for("k1"), fs::copy_options::overwrite_existing);
  EXPECT_THROW_MSG(decode_job_entry("k1", read_file(cache.path_for("k1")), "k1.json"), IoError, "eval.E1433");
  testing::internal::CaptureStderr();
  EXPECT_FALSE(cache.load("k1").has_value());
  (void)testing::internal::GetCapturedStderr();
  // A tampered entry is replaced by the next store.
  cache.store("k1", two_agents());
  EXPECT_TRUE(cache.load("k1").has_value());
  EXPECT_THROW_MSG(decode_job_entry("k1", replace_once(good, "7.25", "7.26"), "k1.json"), IoError, "eval.E1434");
}

namespace {
// One job per family (two for IS) with the quick profile's settings.
std::map<std::string, std::string> job_keys() {
  BenchmarkConfig cfg;
  std::map<std::string, std::string> keys;
  for (const char* m : {"simulation", "nm-mse", "fqe-l2", "wis", "tpdwis", "dr-wis"})
    keys[m] = job_key(Job{m, "progress", "all", 0}, cfg, "00ff");
  return keys;
}

// Methods whose job key changes when the source hash of `part` changes.
std::set<std::string> invalidated_by(const std::string& part) {
  const auto before = job_keys();
  override_source_hash_for_testing(part, "0123456789abcdef");
  const auto after = job_keys();
  override_source_hash_for_testing(part, "");
  EXPECT_EQ(job_keys(), before) << "restoring " << part;
  std::set<std::string> changed;
  for (const auto& [m, k] : before)
    if (after.at(m) != k) changed.insert(m);
  return changed;
}
}  // namespace

TEST(JobCache, ChangedMethodImplementationInvalidatesExactlyItsJobs) {
  using S = std::set<std::string>;
  EXPECT_EQ(invalidated_by("ope_is"), (S{"wis", "tpdwis", "dr-wis"}));
  EXPECT_EQ(invalidated_by("ope_mb"), (S{"simulation", "nm-mse"}));
  EXPECT_EQ(invalidated_by("ope_fqe"), (S{"fqe-l2", "dr-wis"}));
  EXPECT_EQ(invalidated_by("ope_dr"), (S{"dr-wis"}));
  EXPECT_EQ(invalidated_by("nn"), (S{"nm-mse", "fqe-l2", "dr-wis"}));
  const S all{"simulation", "nm-mse", "fqe-l2", "wis", "tpdwis", "dr-wis"};
  for (const char* shared : {"core", "map", "sim", "agents", "data", "ope_batch", "eval"})
    EXPECT_EQ(invalidated_by(shared), all) << shared;
}

TEST(JobCache, CodeIdentityNamesTheBuiltSources) {
  // Every part has a 16-hex-digit hash of its sources at build time; the identity lists exactly
  // the requested parts, in the fixed part order, and rejects unknown parts.
  for (const std::string& p : source_parts()) EXPECT_EQ(source_hash(p).size(), 16u) << p;
  EXPECT_EQ(code_identity({"nn", "core"}),
            std::string("f1ope ") + version() + " core:" + source_hash("core") + " nn:" + source_hash("nn"));
  EXPECT_THROW(code_identity({"no_such_part"}), ConfigError);
  EXPECT_EQ(code_parts_of(Family::kOther), source_parts());
}
