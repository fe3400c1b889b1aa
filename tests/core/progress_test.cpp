// Progress reporting (core/progress.hpp): the ETA weighs the jobs left by their cost, plain
// output (logs, pipes) is one line per 10 % of the work or per 30 s without carriage returns,
// terminal output is redrawn in place and fits the width. A fake clock makes it deterministic.
#include "f1ope/core/progress.hpp"

#include <gtest/gtest.h>

#include <cstdio>
#include <cstdlib>
#include <regex>
#include <sstream>
#include <string>
#include <vector>

using namespace f1ope;

namespace {

struct Capture {
  std::FILE* f = std::tmpfile();
  ~Capture() { std::fclose(f); }
  std::string text() const {
    std::fflush(f);
    std::rewind(f);
    std::string s;
    char buf[4096];
    std::size_t n;
    while ((n = std::fread(buf, 1, sizeof buf, f)) > 0) s.append(buf, n);
    return s;
  }
};

std::vector<std::string> lines_of(const std::string& s) {
  std::vector<std::string> v;
  std::istringstream in(s);
  for (std::string l; std::getline(in, l);) v.push_back(l);
  return v;
}

ProgressOptions options(std::FILE* f, double* t, ProgressStyle style = ProgressStyle::kAuto) {
  ProgressOptions o;
  o.stream = f;
  o.style = style;
  o.clock = [t] { return *t; };
  return o;
}

}  // namespace

TEST(Progress, EtaFormula) {
  EXPECT_DOUBLE_EQ(progress_eta_seconds(10.0, 2.0, 8.0), 40.0);
  EXPECT_DOUBLE_EQ(progress_eta_seconds(10.0, 0.0, 8.0), -1.0);  // nothing done yet: unknown
  EXPECT_DOUBLE_EQ(progress_eta_seconds(10.0, 5.0, 0.0), 0.0);
  EXPECT_EQ(format_duration(0.4), "0s");
  EXPECT_EQ(format_duration(42), "42s");
  EXPECT_EQ(format_duration(185), "3m05s");
  EXPECT_EQ(format_duration(7620), "2h07m");
  EXPECT_EQ(format_duration(-1), "?");
}

TEST(Progress, EtaWeighsTheJobsLeftByTheirCost) {
  Capture cap;
  double t = 0.0;
  // Two cheap jobs, then one eight times as expensive (e.g. IS jobs before an FQE training).
  ProgressBar bar("grid", std::vector<double>{1.0, 1.0, 8.0}, options(cap.f, &t, ProgressStyle::kOff));
  t = 1.0;
  bar.job_done(0);
  t = 2.0;
  bar.job_done(1);
  // 2 cost units took 2 s, 8 are left: 8 s (a per-job count would say 1 s).
  EXPECT_DOUBLE_EQ(bar.eta_seconds(), 8.0);
  bar.job_done(1);  // a job counts once
  EXPECT_DOUBLE_EQ(bar.eta_seconds(), 8.0);
  t = 10.0;
  bar.job_done(2);
  EXPECT_DOUBLE_EQ(bar.eta_seconds(), 0.0);
  // Jobs finishing out of order: the expensive one first.
  ProgressBar b2("grid", std::vector<double>{1.0, 1.0, 8.0}, options(cap.f, &t, ProgressStyle::kOff));
  t = 18.0;
  b2.job_done(2);
  EXPECT_DOUBLE_EQ(b2.eta_seconds(), 2.0);  // 8 units in 8 s, 2 left
}

TEST(Progress, StartAtDoesNotCountTowardsTheRate) {
  Capture cap;
  double t = 0.0;
  ProgressBar bar("train", 100, options(cap.f, &t, ProgressStyle::kOff));
  bar.start_at(50);  // restored from a checkpoint
  t = 10.0;
  bar.tick(10);
  EXPECT_DOUBLE_EQ(bar.eta_seconds(), 40.0);  // 10 steps in 10 s, 40 left
}

TEST(Progress, PlainOutputIsOneLinePerTenPercentWithoutCarriageReturns) {
  unsetenv("F1OPE_PROGRESS");
  Capture cap;  // a file, not a terminal: kAuto picks the plain style
  double t = 0.0;
  {
    ProgressBar bar("collecting", 100, options(cap.f, &t));
    for (int i = 0; i < 100; ++i) {
      t += 0.5;
      bar.tick(1, "episode " + std::to_string(i));
    }
  }
  const std::string out = cap.text();
  EXPECT_EQ(out.find('\r'), std::string::npos) << out;
  EXPECT_EQ(out.find('\x1b'), std::string::npos) << out;
  const auto lines = lines_of(out);
  ASSERT_EQ(lines.size(), 10u) << out;  // 10 % ... 90 %, then the final line
  const std::regex row(R"(collecting: +[0-9]+% [0-9]+/100, [0-9ms]+ elapsed, ETA [0-9ms]+  episode [0-9]+)");
  for (std::size_t i = 0; i + 1 < lines.size(); ++i) {
    EXPECT_TRUE(std::regex_match(lines[i], row)) << lines[i];
    EXPECT_EQ(lines[i].rfind("collecting: " + std::string(i < 9 ? " " : "") + std::to_string(10 * (i + 1)) + "% ", 0), 0u)
        << lines[i];
  }
  EXPECT_EQ(lines[1], "collecting:  20% 20/100, 10s elapsed, ETA 40s  episode 19");
  EXPECT_EQ(lines.back(), "collecting: 100% 100/100, 50s elapsed");
}

TEST(Progress, PlainOutputAlsoEveryThirtySeconds) {
  Capture cap;
  double t = 0.0;
  {
    ProgressBar bar("fqe", 1000, options(cap.f, &t, ProgressStyle::kPlain));
    for (int i = 0; i < 4; ++i) {
      t += 31.0;  // slow steps: far below 10 % each
      bar.tick();
    }
    t += 1.0;
    bar.tick();  // 1 s later: no line
  }
  const auto lines = lines_of(cap.text());
  ASSERT_EQ(lines.size(), 5u) << cap.text();  // 4 time-triggered lines + the final one
  EXPECT_EQ(lines[0], "fqe:   0% 1/1000, 31s elapsed, ETA 8h36m");
  EXPECT_EQ(lines.back(), "fqe:   0% 5/1000, 2m05s elapsed, ETA 6h54m");
}

TEST(Progress, WeightedPlainLinesFollowTheCost) {
  Capture cap;
  double t = 0.0;
  {
    // 1 expensive job (90 % of the cost) and 10 cheap ones.
    std::vector<double> costs(11, 1.0);
    costs[0] = 90.0;
    ProgressBar bar("benchmark", costs, options(cap.f, &t, ProgressStyle::kPlain));
    t = 90.0;
    bar.job_done(0);
    for (std::size_t j = 1; j < 11; ++j) {
      t += 1.0;
      bar.job_done(j);
    }
  }
  const auto lines = lines_of(cap.text());
  ASSERT_EQ(lines.size(), 2u) << cap.text();
  EXPECT_EQ(lines[0], "benchmark:  90% 1/11, 1m30s elapsed, ETA 10s");
  EXPECT_EQ(lines[1], "benchmark: 100% 11/11, 1m40s elapsed");
}

TEST(Progress, TerminalRedrawsInPlaceWithinTheWidth) {
  Capture cap;
  double t = 0.0;
  ProgressOptions o = options(cap.f, &t, ProgressStyle::kTerminal);
  o.width = 48;
  {
    ProgressBar bar("benchmark", 20, o);
    for (int i = 0; i < 20; ++i) {
      t += 0.2;
      bar.tick(1, "adm5/progress/all/seed0 with a long job name");
    }
  }
  const std::string out = cap.text();
  ASSERT_NE(out.find('\r'), std::string::npos);
  EXPECT_EQ(out.back(), '\n');
  std::size_t draws = 0;
  for (std::size_t p = out.find('\r'); p != std::string::npos; p = out.find('\r', p + 1)) {
    const std::size_t end = out.find("\x1b[K", p);
    ASSERT_NE(end, std::string::npos);
    EXPECT_LE(end - p - 1, 47u) << out.substr(p + 1, end - p - 1);
    ++draws;
  }
  EXPECT_EQ(draws, 21u);  // every tick (0.2 s apart) and the final line
  EXPECT_NE(out.find("\rbenchmark [#################] 20/20  4s elapsed\x1b[K\n"), std::string::npos) << out;
  EXPECT_EQ(lines_of(out).size(), 1u);  // one line in the terminal
}

TEST(Progress, EnvironmentOverridesTheStyle) {
  Capture cap;
  double t = 0.0;
  setenv("F1OPE_PROGRESS", "off", 1);
  {
    ProgressBar bar("x", 10, options(cap.f, &t));
    bar.tick(10);
  }
  unsetenv("F1OPE_PROGRESS");
  EXPECT_EQ(cap.text(), "");
}
