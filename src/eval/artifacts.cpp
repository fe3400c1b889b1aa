#include "f1ope/eval/artifacts.hpp"

#include <chrono>

namespace f1ope::eval {

namespace fs = std::filesystem;

namespace {
thread_local bool t_defer = false;
}  // namespace

bool defer_busy_artifacts(bool on) {
  const bool prev = t_defer;
  t_defer = on;
  return prev;
}

ArtifactStore::ArtifactStore(fs::path dir) : dir_(std::move(dir)) {
  if (!dir_.empty()) fs::create_directories(dir_);
}

fs::path ArtifactStore::path_for(const std::string& file) const { return dir_.empty() ? fs::path() : dir_ / file; }

std::shared_ptr<const void> ArtifactStore::get_erased(const std::string& key,
                                                      const std::function<std::shared_ptr<const void>()>& make) {
  std::promise<std::shared_ptr<const void>> promise;
  std::shared_future<std::shared_ptr<const void>> fut;
  bool mine = false;
  {
    std::lock_guard<std::mutex> lock(mu_);
    auto it = entries_.find(key);
    if (it == entries_.end()) {
      fut = promise.get_future().share();
      entries_.emplace(key, fut);
      mine = true;
    } else {
      fut = it->second;
    }
  }
  if (!mine) {
    if (t_defer && fut.wait_for(std::chrono::seconds(0)) != std::future_status::ready) throw ArtifactBusy(key);
    return fut.get();
  }
  // A started computation finishes: nested get() calls wait instead of deferring.
  const bool prev = defer_busy_artifacts(false);
  try {
    std::shared_ptr<const void> v = make();
    defer_busy_artifacts(prev);
    promise.set_value(v);
    return v;
  } catch (...) {
    defer_busy_artifacts(prev);
    {
      std::lock_guard<std::mutex> lock(mu_);
      entries_.erase(key);  // a later job may retry
    }
    promise.set_exception(std::current_exception());
    throw;
  }
}

void ArtifactStore::count(const std::string& event) {
  std::lock_guard<std::mutex> lock(mu_);
  ++counts_[event];
}

int ArtifactStore::count_of(const std::string& event) const {
  std::lock_guard<std::mutex> lock(mu_);
  const auto it = counts_.find(event);
  return it == counts_.end() ? 0 : it->second;
}

std::map<std::string, int> ArtifactStore::counts() const {
  std::lock_guard<std::mutex> lock(mu_);
  return counts_;
}

}  // namespace f1ope::eval
