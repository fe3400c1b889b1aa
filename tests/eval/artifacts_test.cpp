// Shared benchmark artifacts (issue 8): once-per-key computation across threads, a failed
// computation is forgotten, deferral instead of waiting, counters.
#include "f1ope/eval/artifacts.hpp"

#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <thread>
#include <vector>

#include "support/test_util.hpp"

using namespace f1ope::eval;

TEST(Artifacts, ComputedOncePerKeyAcrossThreads) {
  ArtifactStore store;
  EXPECT_FALSE(store.on_disk());
  std::atomic<int> made{0};
  std::vector<std::thread> pool;
  std::vector<int> seen(8, 0);
  for (int t = 0; t < 8; ++t)
    pool.emplace_back([&, t] {
      const auto v = store.get<int>("k", [&] {
        ++made;
        std::this_thread::sleep_for(std::chrono::milliseconds(50));  // others arrive meanwhile
        return std::make_shared<const int>(42);
      });
      seen[static_cast<std::size_t>(t)] = *v;
    });
  for (auto& th : pool) th.join();
  EXPECT_EQ(made.load(), 1);
  for (int v : seen) EXPECT_EQ(v, 42);
  // Another key is computed separately.
  EXPECT_EQ(*store.get<int>("k2", [] { return std::make_shared<const int>(7); }), 7);
  EXPECT_EQ(*store.get<int>("k", [] { return std::make_shared<const int>(0); }), 42);
}

TEST(Artifacts, FailureIsForgottenAndRethrown) {
  ArtifactStore store;
  EXPECT_THROW(store.get<int>("k", []() -> std::shared_ptr<const int> { throw std::runtime_error("boom"); }),
               std::runtime_error);
  EXPECT_EQ(*store.get<int>("k", [] { return std::make_shared<const int>(3); }), 3);
}

TEST(Artifacts, DeferralThrowsBusyInsteadOfWaiting) {
  ArtifactStore store;
  std::atomic<bool> started{false}, release{false};
  std::thread builder([&] {
    store.get<int>("slow", [&] {
      started = true;
      while (!release.load()) std::this_thread::sleep_for(std::chrono::milliseconds(1));
      return std::make_shared<const int>(5);
    });
  });
  while (!started.load()) std::this_thread::sleep_for(std::chrono::milliseconds(1));
  const bool prev = defer_busy_artifacts(true);
  EXPECT_FALSE(prev);
  EXPECT_THROW(store.get<int>("slow", [] { return std::make_shared<const int>(0); }), ArtifactBusy);
  // A key nobody computes is computed by the deferring thread itself.
  EXPECT_EQ(*store.get<int>("free", [] { return std::make_shared<const int>(1); }), 1);
  defer_busy_artifacts(false);
  release = true;
  EXPECT_EQ(*store.get<int>("slow", [] { return std::make_shared<const int>(0); }), 5);  // waits
  builder.join();
}

TEST(Artifacts, CountersAndPaths) {
  const auto dir = f1ope::test::temp_dir("artifacts") / "models";
  ArtifactStore store(dir);
  EXPECT_TRUE(std::filesystem::is_directory(dir));
  EXPECT_EQ(store.path_for("a.bin"), dir / "a.bin");
  store.count("trained:mb");
  store.count("trained:mb");
  store.count("loaded:fqe");
  EXPECT_EQ(store.count_of("trained:mb"), 2);
  EXPECT_EQ(store.count_of("loaded:fqe"), 1);
  EXPECT_EQ(store.count_of("none"), 0);
  EXPECT_EQ(store.counts().size(), 2u);
  EXPECT_TRUE(ArtifactStore().path_for("a.bin").empty());
}
