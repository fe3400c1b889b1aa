// A small progress bar on stderr ("label [#####.....] done/total  ETA 12s  <extra>"), redrawn at
// most ~10 times per second; silent when quiet is set. Thread-safe tick().
#pragma once

#include <atomic>
#include <chrono>
#include <cstdio>
#include <mutex>
#include <string>

namespace f1ope {

class ProgressBar {
 public:
  ProgressBar(std::string label, long long total, bool quiet = false)
      : label_(std::move(label)), total_(total), quiet_(quiet), start_(Clock::now()) {}
  ~ProgressBar() { finish(); }

  /// Advances by n and redraws if due. `extra` (e.g. "loss 0.123") is shown after the ETA.
  void tick(long long n = 1, const std::string& extra = {}) {
    const long long done = done_.fetch_add(n) + n;
    if (quiet_) return;
    std::lock_guard<std::mutex> lock(mu_);
    const auto now = Clock::now();
    if (done < total_ && now - last_draw_ < std::chrono::milliseconds(100)) return;
    last_draw_ = now;
    draw(done, extra);
  }
  /// Counts `done` steps as done before this run (e.g. restored from a checkpoint): they fill the
  /// bar but not the rate the ETA comes from. Call before the first tick().
  void start_at(long long done) {
    std::lock_guard<std::mutex> lock(mu_);
    done_.store(done);
    base_ = done;
  }
  /// Prints the final state and a newline (once).
  void finish() {
    if (quiet_ || finished_.exchange(true)) return;
    std::lock_guard<std::mutex> lock(mu_);
    draw(done_.load(), {});
    std::fputc('\n', stderr);
  }

 private:
  using Clock = std::chrono::steady_clock;
  void draw(long long done, const std::string& extra) {
    const double frac = total_ > 0 ? static_cast<double>(done) / static_cast<double>(total_) : 1.0;
    const int width = 30;
    const int filled = static_cast<int>(frac * width + 0.5);
    const double elapsed = std::chrono::duration<double>(Clock::now() - start_).count();
    const long long run = done - base_;  // done in this run
    const double eta = run > 0 ? elapsed * static_cast<double>(total_ - done) / static_cast<double>(run) : 0.0;
    std::string bar(static_cast<size_t>(filled), '#');
    bar.append(static_cast<size_t>(width - filled), '.');
    std::fprintf(stderr, "\r%s [%s] %lld/%lld  %.0fs elapsed, ETA %.0fs  %s", label_.c_str(), bar.c_str(),
                 done, total_, elapsed, eta, extra.c_str());
    std::fflush(stderr);
  }
  std::string label_;
  long long total_;
  bool quiet_;
  Clock::time_point start_;
  Clock::time_point last_draw_{};
  std::atomic<long long> done_{0};
  long long base_ = 0;  // start_at()
  std::atomic<bool> finished_{false};
  std::mutex mu_;
};

}  // namespace f1ope
