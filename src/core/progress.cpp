#include "f1ope/core/progress.hpp"

#include <sys/ioctl.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <cstring>

namespace f1ope {

namespace {

ProgressStyle resolve_style(ProgressStyle s, std::FILE* stream) {
  if (s != ProgressStyle::kAuto) return s;
  if (const char* env = std::getenv("F1OPE_PROGRESS")) {
    if (std::strcmp(env, "tty") == 0) return ProgressStyle::kTerminal;
    if (std::strcmp(env, "plain") == 0) return ProgressStyle::kPlain;
    if (std::strcmp(env, "off") == 0) return ProgressStyle::kOff;
  }
  return stream && isatty(fileno(stream)) ? ProgressStyle::kTerminal : ProgressStyle::kPlain;
}

int terminal_width(int configured, std::FILE* stream) {
  if (configured > 0) return configured;
  winsize ws{};
  if (stream && ioctl(fileno(stream), TIOCGWINSZ, &ws) == 0 && ws.ws_col > 0) return ws.ws_col;
  if (const char* c = std::getenv("COLUMNS")) {
    const int n = std::atoi(c);
    if (n > 0) return n;
  }
  return 80;
}

ProgressOptions quiet_options(bool quiet) {
  ProgressOptions o;
  if (quiet) o.style = ProgressStyle::kOff;
  return o;
}

}  // namespace

double progress_eta_seconds(double elapsed_s, double cost_done_run, double cost_left) {
  if (cost_left <= 0.0) return 0.0;
  if (cost_done_run <= 0.0) return -1.0;
  return elapsed_s * cost_left / cost_done_run;
}

std::string format_duration(double seconds) {
  if (!(seconds >= 0.0)) return "?";
  const long long s = std::llround(seconds);
  char buf[32];
  if (s < 60)
    std::snprintf(buf, sizeof buf, "%llds", s);
  else if (s < 3600)
    std::snprintf(buf, sizeof buf, "%lldm%02llds", s / 60, s % 60);
  else
    std::snprintf(buf, sizeof buf, "%lldh%02lldm", s / 3600, (s % 3600) / 60);
  return buf;
}

ProgressBar::ProgressBar(std::string label, long long total, bool quiet)
    : ProgressBar(std::move(label), total, quiet_options(quiet)) {}

ProgressBar::ProgressBar(std::string label, long long total, ProgressOptions options)
    : label_(std::move(label)), opt_(std::move(options)) {
  style_ = resolve_style(opt_.style, opt_.stream);
  total_jobs_ = std::max(0LL, total);
  total_cost_ = static_cast<double>(total_jobs_);
  start_ = last_draw_ = now();
}

ProgressBar::ProgressBar(std::string label, std::vector<double> job_costs, bool quiet)
    : ProgressBar(std::move(label), std::move(job_costs), quiet_options(quiet)) {}

ProgressBar::ProgressBar(std::string label, std::vector<double> job_costs, ProgressOptions options)
    : label_(std::move(label)), opt_(std::move(options)), costs_(std::move(job_costs)) {
  style_ = resolve_style(opt_.style, opt_.stream);
  for (double& c : costs_) c = std::isfinite(c) && c > 0.0 ? c : 1.0;  // a bad estimate counts as one unit
  job_is_done_.assign(costs_.size(), 0);
  total_jobs_ = static_cast<long long>(costs_.size());
  for (const double c : costs_) total_cost_ += c;
  start_ = last_draw_ = now();
}

ProgressBar::~ProgressBar() { finish(); }

double ProgressBar::now() const {
  if (opt_.clock) return opt_.clock();
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

void ProgressBar::tick(long long n, const std::string& extra) { advance(n, static_cast<double>(n), extra); }

void ProgressBar::job_done(std::size_t job, const std::string& extra) {
  double cost = 1.0;
  {
    std::lock_guard<std::mutex> lock(mu_);
    if (job < costs_.size()) {
      if (job_is_done_[job]) return;
      job_is_done_[job] = 1;
      cost = costs_[job];
    }
  }
  advance(1, cost, extra);
}

void ProgressBar::start_at(long long done) {
  std::lock_guard<std::mutex> lock(mu_);
  done_jobs_ = done;
  done_cost_ = base_cost_ = static_cast<double>(done);
  next_plain_fraction_ = total_cost_ > 0.0 ? done_cost_ / total_cost_ : 0.0;
}

void ProgressBar::advance(long long jobs, double cost, const std::string& extra) {
  std::lock_guard<std::mutex> lock(mu_);
  done_jobs_ += jobs;
  done_cost_ += cost;
  if (style_ == ProgressStyle::kOff || finished_) return;
  const double t = now();
  if (style_ == ProgressStyle::kTerminal) {
    if (done_jobs_ < total_jobs_ && t - last_draw_ < 0.1) return;
  } else {
    const double frac = total_cost_ > 0.0 ? done_cost_ / total_cost_ : 1.0;
    const bool step = frac + 1e-12 >= next_plain_fraction_ + opt_.plain_every_fraction;
    if (!step && t - last_draw_ < opt_.plain_every_seconds) return;
    if (done_jobs_ >= total_jobs_) return;  // finish() prints the last line
    if (step) next_plain_fraction_ = std::floor(frac / opt_.plain_every_fraction + 1e-9) * opt_.plain_every_fraction;
  }
  last_draw_ = t;
  draw_locked(extra, false);
}

double ProgressBar::eta_seconds() const {
  std::lock_guard<std::mutex> lock(mu_);
  return progress_eta_seconds(now() - start_, done_cost_ - base_cost_, total_cost_ - done_cost_);
}

void ProgressBar::finish() {
  std::lock_guard<std::mutex> lock(mu_);
  if (style_ == ProgressStyle::kOff || finished_) return;
  finished_ = true;
  draw_locked({}, true);
}

void ProgressBar::draw_locked(const std::string& extra, bool final_line) {
  const double elapsed = now() - start_;
  const double frac = total_cost_ > 0.0 ? std::min(1.0, done_cost_ / total_cost_) : 1.0;
  const double eta = progress_eta_seconds(elapsed, done_cost_ - base_cost_, total_cost_ - done_cost_);
  char counts[96];
  std::snprintf(counts, sizeof counts, "%lld/%lld", done_jobs_, total_jobs_);
  std::string times = format_duration(elapsed) + " elapsed";
  if (!final_line || done_jobs_ < total_jobs_) times += ", ETA " + format_duration(eta);
  std::FILE* out = opt_.stream;
  if (style_ == ProgressStyle::kPlain) {
    char pct[16];
    std::snprintf(pct, sizeof pct, "%3.0f%%", 100.0 * frac);
    std::string line = label_ + ": " + pct + " " + counts + ", " + times;
    if (!extra.empty()) line += "  " + extra;
    std::fprintf(out, "%s\n", line.c_str());
    std::fflush(out);
    return;
  }
  // Terminal: fit "label [bar] counts  times  extra" into width - 1 columns (no wrap).
  const int cols = terminal_width(opt_.width, out) - 1;
  const std::string fixed = label_ + " [] " + counts + "  " + times;
  int bar_w = std::clamp(cols - static_cast<int>(fixed.size()) - (extra.empty() ? 0 : 2 + static_cast<int>(extra.size())), 10, 30);
  if (static_cast<int>(fixed.size()) + bar_w > cols) bar_w = std::max(0, cols - static_cast<int>(fixed.size()));
  std::string line = label_ + " ";
  if (bar_w >= 5) {
    const int filled = static_cast<int>(frac * bar_w + 0.5);
    line += "[" + std::string(static_cast<std::size_t>(filled), '#') +
            std::string(static_cast<std::size_t>(bar_w - filled), '.') + "] ";
  }
  line += std::string(counts) + "  " + times;
  if (!extra.empty()) line += "  " + extra;
  if (cols > 0 && static_cast<int>(line.size()) > cols) line.resize(static_cast<std::size_t>(cols));
  std::fprintf(out, "\r%s\x1b[K%s", line.c_str(), final_line ? "\n" : "");
  std::fflush(out);
}

}  // namespace f1ope
