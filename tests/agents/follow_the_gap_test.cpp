// Follow-the-Gap on hand-made scans, and against a literal per-pass re-implementation of
// thesis_code_differences.md §1.3 (copy, block edges, threshold, widen, repeat with h -= 0.05).
#include "f1ope/agents/follow_the_gap.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <vector>

#include "f1ope/core/rng.hpp"

namespace {

using f1ope::agents::follow_the_gap;
using f1ope::agents::FtgParams;
using Scan = std::array<float, 54>;
constexpr double kDeg = M_PI / 180.0;

Scan filled(float v) {
  Scan s;
  s.fill(v);
  return s;
}
void set(Scan* s, int from, int to, float v) {
  for (int i = from; i <= to; ++i) (*s)[static_cast<size_t>(i)] = v;
}

// Literal procedure (naive second method).
struct Naive {
  int ray;
  double speed;
};
Naive naive_ftg(const FtgParams& p, const Scan& scan, double v_min, double v_max) {
  std::vector<float> processed(54, -1.0f);
  bool solved = false;
  double h = p.horizon_m / 10.0;
  while (h > 0.05) {
    std::vector<float> row(scan.begin(), scan.end());
    row[0] = row[1] = row[52] = row[53] = -1.0f;
    for (float& v : row)
      if (v < static_cast<float>(h)) v = -1.0f;
    std::vector<float> widened = row;
    for (int i = 0; i < 54; ++i) {
      if (row[static_cast<size_t>(i)] != -1.0f) continue;
      for (int o = 1; o <= p.gap_blocker; ++o) {
        if (i - o >= 0) widened[static_cast<size_t>(i - o)] = -1.0f;
        if (i + o < 54) widened[static_cast<size_t>(i + o)] = -1.0f;
      }
    }
    if (std::any_of(widened.begin(), widened.end(), [](float v) { return v > 0; })) {
      processed = widened;
      solved = true;
      break;
    }
    h -= 0.05;
  }
  (void)solved;
  int m = static_cast<int>(std::max_element(processed.begin(), processed.end()) - processed.begin());
  if (m == 0) {
    processed[27] = 0.5f;
    m = 27;
  }
  int l = m, r = m;
  while (l > 0 && processed[static_cast<size_t>(l - 1)] > 0) --l;
  while (r < 53 && processed[static_cast<size_t>(r + 1)] > 0) ++r;
  const double k = p.speed_coefficient_m / 10.0;
  const double mid = scan[27];
  const double v = std::min(std::max(std::min(std::max(mid, 0.0), k) / k * v_max, v_min), v_max);
  return {(l + r) / 2, v};
}

FtgParams params(double k_m, int gb, double horizon_m) {
  FtgParams p;
  p.speed_coefficient_m = k_m;
  p.gap_blocker = gb;
  p.horizon_m = horizon_m;
  return p;
}

TEST(FollowTheGap, SingleGapSteersToItsMiddle) {
  Scan s = filled(0.1f);
  set(&s, 30, 40, 0.9f);  // free at h = 0.7; widening by 2 leaves 32..38 -> middle 35
  const auto t = follow_the_gap(params(5.0, 2, 7.0), s.data(), 0.5, 5.0);
  EXPECT_FALSE(t.fallback);
  EXPECT_EQ(t.gap_first, 32);
  EXPECT_EQ(t.gap_last, 38);
  EXPECT_EQ(t.target_ray, 35);
  EXPECT_NEAR(t.steer, 40.0 * kDeg, 1e-12);  // (5 * 35 - 135) deg
  EXPECT_NEAR(t.horizon, 0.7, 1e-15);
  // Gap on the right side: rays 5..15 free, blocker 1 -> 6..14 -> ray 10 -> -85 deg.
  Scan r = filled(0.1f);
  set(&r, 5, 15, 0.95f);
  const auto tr = follow_the_gap(params(5.0, 1, 7.0), r.data(), 0.5, 5.0);
  EXPECT_EQ(tr.target_ray, 10);
  EXPECT_NEAR(tr.steer, -85.0 * kDeg, 1e-12);
}

TEST(FollowTheGap, HorizonIsReducedUntilAGapExists) {
  Scan s = filled(0.3f);
  set(&s, 8, 14, 0.45f);   // free only below h = 0.45
  set(&s, 35, 45, 0.52f);  // free once h <= 0.52: passes 0.7, 0.65, 0.6, 0.55 fail, 0.5 succeeds
  const auto t = follow_the_gap(params(5.0, 2, 7.0), s.data(), 0.5, 5.0);
  EXPECT_FALSE(t.fallback);
  EXPECT_NEAR(t.horizon, 0.5, 1e-12);
  EXPECT_EQ(t.gap_first, 37);
  EXPECT_EQ(t.gap_last, 43);
  EXPECT_EQ(t.target_ray, 40);
  EXPECT_NEAR(t.steer, 65.0 * kDeg, 1e-12);
}

TEST(FollowTheGap, RepeatedSubtractionDecidesTheLastPass) {
  // All rays 0.07: only a pass at h ~ 0.05 frees them. From 0.2 the double subtraction reaches
  // 0.05000000000000002 > 0.05 (a pass happens); from 0.7 it ends at ~0.1 (no pass at 0.05).
  const Scan s = filled(0.07f);
  const auto from2 = follow_the_gap(params(5.0, 2, 2.0), s.data(), 0.5, 5.0);
  EXPECT_FALSE(from2.fallback);
  EXPECT_NEAR(from2.horizon, 0.05, 1e-12);
  EXPECT_EQ(from2.gap_first, 4);   // edges 0,1 / 52,53 widened by 2
  EXPECT_EQ(from2.gap_last, 49);
  EXPECT_EQ(from2.target_ray, 26);  // argmax = first free ray, gap 4..49
  const auto from7 = follow_the_gap(params(5.0, 2, 7.0), s.data(), 0.5, 5.0);
  EXPECT_TRUE(from7.fallback);
  EXPECT_EQ(from7.target_ray, 27);
}

TEST(FollowTheGap, GapBlockerRemovesNarrowGaps) {
  Scan s = filled(0.1f);
  set(&s, 20, 22, 0.95f);  // narrow but longest
  set(&s, 35, 45, 0.8f);   // wide
  const auto gb0 = follow_the_gap(params(5.0, 0, 7.0), s.data(), 0.5, 5.0);
  EXPECT_EQ(gb0.target_ray, 21);
  EXPECT_NEAR(gb0.steer, -30.0 * kDeg, 1e-12);
  const auto gb2 = follow_the_gap(params(5.0, 2, 7.0), s.data(), 0.5, 5.0);
  EXPECT_EQ(gb2.gap_first, 37);  // the narrow gap vanished, the wide one lost 2 rays per side
  EXPECT_EQ(gb2.gap_last, 43);
  EXPECT_EQ(gb2.target_ray, 40);
  // Widening is a single pass over the blocked set (no cascade): gap 10..30 with blocker 1 -> 11..29.
  Scan w = filled(0.1f);
  set(&w, 10, 30, 0.9f);
  const auto gb1 = follow_the_gap(params(5.0, 1, 7.0), w.data(), 0.5, 5.0);
  EXPECT_EQ(gb1.gap_first, 11);
  EXPECT_EQ(gb1.gap_last, 29);
}

TEST(FollowTheGap, FallbackGoesStraight) {
  const Scan s = filled(0.04f);  // below every horizon pass
  const auto t = follow_the_gap(params(5.0, 2, 2.0), s.data(), 0.5, 5.0);
  EXPECT_TRUE(t.fallback);
  EXPECT_EQ(t.target_ray, 27);
  EXPECT_NEAR(t.steer, 0.0, 1e-12);
  EXPECT_DOUBLE_EQ(t.speed, 0.5);  // 0.04 / 0.5 * 5 = 0.4 -> clipped to v_min
}

TEST(FollowTheGap, SpeedFormula) {
  Scan s = filled(0.9f);
  s[27] = 0.3f;
  // v = min(l, k)/k * v_max: 0.3/0.5*5 = 3.0; with k = 12 m: 0.3/1.2*5 = 1.25.
  EXPECT_NEAR(follow_the_gap(params(5.0, 2, 7.0), s.data(), 0.5, 5.0).speed, 3.0, 1e-6);
  EXPECT_NEAR(follow_the_gap(params(12.0, 2, 7.0), s.data(), 0.5, 5.0).speed, 1.25, 1e-6);
  s[27] = 0.9f;  // saturates at k: 5.0; with k = 12 m: 0.9/1.2*5 = 3.75
  EXPECT_DOUBLE_EQ(follow_the_gap(params(5.0, 2, 7.0), s.data(), 0.5, 5.0).speed, 5.0);
  EXPECT_NEAR(follow_the_gap(params(12.0, 2, 7.0), s.data(), 0.5, 5.0).speed, 3.75, 1e-6);
  s[27] = 0.0f;  // minimum speed
  EXPECT_DOUBLE_EQ(follow_the_gap(params(5.0, 2, 7.0), s.data(), 0.5, 5.0).speed, 0.5);
}

TEST(FollowTheGap, MatchesLiteralProcedureOnRandomScans) {
  f1ope::Rng rng(7);
  int fallbacks = 0, reduced = 0;
  for (int trial = 0; trial < 20000; ++trial) {
    Scan s;
    // Corridor-like scans: smooth random walk plus occasional obstacles, sometimes very short.
    const double scale = rng.uniform() < 0.2 ? 0.15 : 1.0;
    double v = rng.uniform();
    for (int i = 0; i < 54; ++i) {
      v = std::clamp(v + 0.15 * (rng.uniform() - 0.5), 0.0, 1.0);
      s[static_cast<size_t>(i)] = static_cast<float>(rng.uniform() < 0.05 ? 0.02 : v * scale);
    }
    const FtgParams p = params(4.0 + 8.0 * rng.uniform(), static_cast<int>(rng.uniform_index(11)),
                               2.0 + 0.5 * static_cast<double>(rng.uniform_index(13)));
    const auto t = follow_the_gap(p, s.data(), 0.5, 5.0);
    const Naive n = naive_ftg(p, s, 0.5, 5.0);
    ASSERT_EQ(t.target_ray, n.ray) << "trial " << trial;
    ASSERT_DOUBLE_EQ(t.speed, n.speed) << "trial " << trial;
    ASSERT_NEAR(t.steer, (5.0 * n.ray - 135.0) * kDeg, 1e-12);
    fallbacks += t.fallback;
    reduced += (!t.fallback && t.horizon < p.horizon_m / 10.0 - 1e-9);
  }
  // The random set exercises all branches.
  EXPECT_GT(fallbacks, 10);
  EXPECT_GT(reduced, 1000);
}

TEST(FollowTheGap, BatchEqualsRowByRow) {
  f1ope::Rng rng(3);
  f1ope::sim::ScansXf scans(300, 54);
  for (int i = 0; i < scans.rows(); ++i)
    for (int j = 0; j < 54; ++j) scans(i, j) = static_cast<float>(rng.uniform());
  const FtgParams p = params(6.0, 2, 8.0);
  f1ope::sim::ActionsX out;
  f1ope::agents::follow_the_gap_targets(p, scans, 0.5, 5.0, &out);
  ASSERT_EQ(out.rows(), 300);
  for (int i = 0; i < scans.rows(); ++i) {
    const auto t = follow_the_gap(p, scans.row(i).data(), 0.5, 5.0);
    EXPECT_EQ(out(i, 0), t.steer);
    EXPECT_EQ(out(i, 1), t.speed);
  }
}

}  // namespace
