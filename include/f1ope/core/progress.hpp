// Progress of long work on stderr. On a terminal one line is redrawn in place (at most ~10 times
// per second, fitted to the terminal width): "label [#####.....] done/total  1m05s elapsed, ETA
// 3m10s  <extra>". Anywhere else (a log file, a pipe, CI) plain lines are appended instead, one
// each time another 10 % of the work is done or 30 s have passed, never a carriage return.
// F1OPE_PROGRESS=tty|plain|off overrides the choice.
//
// Work is a list of jobs with a cost estimate each (any unit: what matters is the ratio between
// jobs); the ETA is elapsed time * (cost of the jobs left) / (cost done in this run), so a grid
// whose last jobs are the expensive ones does not promise an early end. Jobs of equal cost
// (training steps, episodes) use the count constructor and tick().
#pragma once

#include <atomic>
#include <cstdio>
#include <functional>
#include <mutex>
#include <string>
#include <vector>

namespace f1ope {

enum class ProgressStyle { kAuto, kTerminal, kPlain, kOff };

struct ProgressOptions {
  /// kAuto: kTerminal when the stream is a terminal (isatty), else kPlain; F1OPE_PROGRESS
  /// (tty, plain, off) overrides kAuto. quiet = true in the constructors means kOff.
  ProgressStyle style = ProgressStyle::kAuto;
  std::FILE* stream = stderr;
  /// Terminal columns; 0: the terminal's (TIOCGWINSZ), else $COLUMNS, else 80.
  int width = 0;
  /// Plain style: a line each time this fraction of the total cost is done ...
  double plain_every_fraction = 0.1;
  /// ... or this many seconds passed since the last line.
  double plain_every_seconds = 30.0;
  /// Monotonic clock in seconds; empty: std::chrono::steady_clock (tests inject a fake one).
  std::function<double()> clock;
};

/// Remaining seconds when `cost_done_run` cost units took `elapsed_s` and `cost_left` remain;
/// 0 when nothing is left, -1 (unknown) when nothing was done in this run yet.
double progress_eta_seconds(double elapsed_s, double cost_done_run, double cost_left);
/// "42s", "3m05s", "2h07m" (rounded to the second; negative: "?").
std::string format_duration(double seconds);

class ProgressBar {
 public:
  /// `total` jobs of cost 1 each (advance with tick()).
  ProgressBar(std::string label, long long total, bool quiet = false);
  ProgressBar(std::string label, long long total, ProgressOptions options);
  /// One job per entry with that cost estimate (> 0; advance with job_done()).
  ProgressBar(std::string label, std::vector<double> job_costs, bool quiet = false);
  ProgressBar(std::string label, std::vector<double> job_costs, ProgressOptions options);
  ProgressBar(const ProgressBar&) = delete;
  ProgressBar& operator=(const ProgressBar&) = delete;
  ~ProgressBar();

  /// Advances by n unit-cost jobs and redraws if due. `extra` (e.g. "loss 0.123") follows the ETA.
  /// Thread-safe.
  void tick(long long n = 1, const std::string& extra = {});
  /// Marks job `job` (an index into job_costs) done. Thread-safe; a job counts once.
  void job_done(std::size_t job, const std::string& extra = {});
  /// Counts `done` unit jobs as done before this run (e.g. restored from a checkpoint): they fill
  /// the bar but not the rate the ETA comes from. Call before the first tick().
  void start_at(long long done);
  /// Prints the final state (a newline on a terminal) once.
  void finish();

  /// Current ETA in seconds (progress_eta_seconds of this bar's state).
  double eta_seconds() const;

 private:
  double now() const;
  void advance(long long jobs, double cost, const std::string& extra);
  void draw_locked(const std::string& extra, bool final_line);

  std::string label_;
  ProgressOptions opt_;
  ProgressStyle style_ = ProgressStyle::kOff;
  std::vector<double> costs_;        // empty: unit costs
  std::vector<char> job_is_done_;
  long long total_jobs_ = 0;
  double total_cost_ = 0.0;
  double start_ = 0.0;
  mutable std::mutex mu_;
  long long done_jobs_ = 0;
  double done_cost_ = 0.0;
  double base_cost_ = 0.0;           // start_at()
  double last_draw_ = -1e300;
  double next_plain_fraction_ = 0.0;
  bool finished_ = false;
};

}  // namespace f1ope
