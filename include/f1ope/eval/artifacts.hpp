// Trained-model artifacts of `f1ope_cli benchmark` (issue 8): dynamics models, FQE models and
// derived per-target values that several jobs share (a dynamics model serves every reward and
// target; an FQE-DD model serves fqe-dd and the four dr-* methods). Files live under
// `<out>/models/` and are written atomically, so a grid split over machines tolerates duplicate
// trainings (the last rename wins; both files are identical). Within one process every key is
// computed at most once: concurrent callers of get() wait for the first (once-per-key future).
//
// Deferral: a benchmark worker that runs with defer_busy_artifacts(true) gets ArtifactBusy instead
// of waiting when another thread is still computing the artifact, so it can run another job
// meanwhile (run_jobs re-queues the job; every artifact is memoized, so the retry is cheap).
#pragma once

#include <cstdint>
#include <exception>
#include <filesystem>
#include <functional>
#include <future>
#include <map>
#include <memory>
#include <mutex>
#include <string>

namespace f1ope::eval {

/// Thrown by ArtifactStore::get in deferral mode when the artifact is being computed elsewhere.
class ArtifactBusy : public std::exception {
 public:
  explicit ArtifactBusy(std::string key) : key_(std::move(key)) {}
  const char* what() const noexcept override { return key_.c_str(); }

 private:
  std::string key_;
};

/// Sets the calling thread's deferral mode (see file comment); returns the previous mode.
bool defer_busy_artifacts(bool on);

class ArtifactStore {
 public:
  /// `dir` empty: memory only (nothing is written).
  explicit ArtifactStore(std::filesystem::path dir = {});
  const std::filesystem::path& dir() const { return dir_; }
  bool on_disk() const { return !dir_.empty(); }
  /// dir / file (empty path when memory only).
  std::filesystem::path path_for(const std::string& file) const;

  /// The artifact `key`, computed by `make` at most once per process (a failed make is forgotten,
  /// its exception goes to every waiting caller).
  template <class T>
  std::shared_ptr<const T> get(const std::string& key, const std::function<std::shared_ptr<const T>()>& make) {
    return std::static_pointer_cast<const T>(get_erased(key, [&]() -> std::shared_ptr<const void> { return make(); }));
  }

  /// Event counters ("trained:mb", "loaded:fqe", ...), for logs and tests.
  void count(const std::string& event);
  int count_of(const std::string& event) const;
  std::map<std::string, int> counts() const;

 private:
  std::shared_ptr<const void> get_erased(const std::string& key, const std::function<std::shared_ptr<const void>()>& make);

  std::filesystem::path dir_;
  mutable std::mutex mu_;
  std::map<std::string, std::shared_future<std::shared_ptr<const void>>> entries_;
  std::map<std::string, int> counts_;
};

}  // namespace f1ope::eval
