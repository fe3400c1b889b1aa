// Benchmark plots: the geometry contracts of plots.hpp checked pixel by pixel (a known value lands
// on the computed pixel, bar heights, off-scale bars, scatter points and the y = x line, IS-ratio
// curves and termination marks), determinism, PNG output.
#include "f1ope/eval/plots.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "f1ope/core/atomic_file.hpp"
#include "f1ope/core/error.hpp"
#include "support/test_util.hpp"

using namespace f1ope;
using namespace f1ope::eval;

namespace {

bool same(map::Bgr a, map::Bgr b) { return a.b == b.b && a.g == b.g && a.r == b.r; }
const map::Bgr kOrange{14, 127, 255}, kBlue{180, 119, 31}, kWhite{255, 255, 255};

Bar bar(const std::string& label, double mean, double std, map::Bgr c, int n = 1) { return {label, {mean, std, n}, c}; }

}  // namespace

TEST(Plots, NiceCeil) {
  EXPECT_DOUBLE_EQ(nice_ceil(3.0), 5.0);
  EXPECT_DOUBLE_EQ(nice_ceil(0.3), 0.5);
  EXPECT_DOUBLE_EQ(nice_ceil(7.2), 10.0);
  EXPECT_DOUBLE_EQ(nice_ceil(1.0), 1.0);
  EXPECT_DOUBLE_EQ(nice_ceil(2.2), 2.5);
  EXPECT_DOUBLE_EQ(nice_ceil(120.0), 200.0);
  EXPECT_DOUBLE_EQ(nice_ceil(0.0), 1.0);
}

TEST(Plots, BarHeightsAndGroupOffsets) {
  // Group 0: values 1 and 3 (orange); group 1: 2 (blue). Axis [0, nice_ceil(3)] = [0, 5].
  BarChart c;
  c.title = "t";
  c.groups = {{"A", {bar("a", 1.0, 0.0, kOrange), bar("b", 3.0, 0.0, kOrange)}}, {"B", {bar("c", 2.0, 0.0, kBlue)}}};
  const BarAxis ax = bar_axis(c);
  EXPECT_DOUBLE_EQ(ax.lo, 0.0);
  EXPECT_DOUBLE_EQ(ax.hi, 5.0);
  const Image8 img = render_bar_chart(c);
  EXPECT_EQ(img.width, kBarLeft + 2 * kBarGroupGap + 3 * kBarPitch + kBarRight);
  EXPECT_EQ(img.height, kBarTop + kBarHeight + kBarBottom);
  // row(v) = kBarTop + (5 - v) / 5 * kBarHeight: row(3) = 180, row(2) = 240, row(0) = 360.
  const int row3 = kBarTop + 2 * kBarHeight / 5, row2 = kBarTop + 3 * kBarHeight / 5, row0 = kBarTop + kBarHeight;
  const int xb = kBarLeft + 1 * kBarPitch + kBarInset;                     // bar k=1, group 0
  const int xc = kBarLeft + 1 * kBarGroupGap + 2 * kBarPitch + kBarInset;  // bar k=2, group 1
  EXPECT_TRUE(same(img.at(xb, row3), kOrange));
  EXPECT_FALSE(same(img.at(xb, row3 - 1), kOrange));
  EXPECT_TRUE(same(img.at(xb, row0 - 1), kOrange));
  EXPECT_TRUE(same(img.at(xb + kBarPitch - 2 * kBarInset - 1, row3 + 5), kOrange));  // last filled column
  EXPECT_FALSE(same(img.at(xb + kBarPitch - 2 * kBarInset, row3 + 5), kOrange));
  EXPECT_TRUE(same(img.at(xc, row2), kBlue));
  EXPECT_FALSE(same(img.at(xc, row2 - 1), kBlue));
  EXPECT_FALSE(same(img.at(xc - 1, row2 + 5), kBlue));
  // The group gap: nothing coloured between the groups.
  for (int x = kBarLeft + 2 * kBarPitch - kBarInset; x < xc; ++x) {
    EXPECT_FALSE(same(img.at(x, row2 + 5), kOrange)) << x;
    EXPECT_FALSE(same(img.at(x, row2 + 5), kBlue)) << x;
  }
  // Deterministic pixels.
  EXPECT_EQ(render_bar_chart(c).bgr, img.bgr);
}

TEST(Plots, OffScaleAndUndefinedBars) {
  // Means 1, 2, 0, 1000 (and one undefined): median of the non-zero |mean| = 2, 1000 > 100 x 2 ->
  // off-scale; axis from 0, 1 and 2 -> [0, 2].
  BarChart c;
  c.groups = {{"G", {bar("a", 1.0, 0.0, kBlue), bar("b", 2.0, 0.0, kBlue), bar("c", 1000.0, 0.0, kBlue),
                     bar("d", 0.0, 0.0, kBlue, 0), bar("e", 0.0, 0.0, kBlue)}}};
  EXPECT_TRUE(bar_off_scale(c, 1000.0));
  EXPECT_TRUE(bar_off_scale(c, 201.0));
  EXPECT_FALSE(bar_off_scale(c, 199.0));
  EXPECT_FALSE(bar_off_scale(c, 2.0));
  EXPECT_DOUBLE_EQ(bar_axis(c).hi, 2.0);
  const Image8 img = render_bar_chart(c);
  const int xb = kBarLeft + kBarPitch + kBarInset + 2, xc = kBarLeft + 2 * kBarPitch + kBarInset + 2,
            xd = kBarLeft + 3 * kBarPitch + kBarInset + 2;
  EXPECT_TRUE(same(img.at(xb, kBarTop), kBlue));  // 2 = hi: full height
  EXPECT_TRUE(same(img.at(xc, kBarTop), kBlue));  // clipped to the top ...
  EXPECT_TRUE(same(img.at(xc, kBarTop + 9), kWhite));  // ... with the white notch
  EXPECT_TRUE(same(img.at(xc, kBarTop + 20), kBlue));
  for (int y = kBarTop; y < kBarTop + kBarHeight; ++y) EXPECT_FALSE(same(img.at(xd, y), kBlue)) << y;  // no bar
  // SRC charts have the fixed [-1, 1] axis.
  c.src_axis = true;
  EXPECT_DOUBLE_EQ(bar_axis(c).lo, -1.0);
  EXPECT_DOUBLE_EQ(bar_axis(c).hi, 1.0);
  EXPECT_FALSE(bar_off_scale(c, 1000.0));
}

TEST(Plots, ScatterPointsAndDiagonal) {
  ScatterPanel p;
  p.truth = {0.0, 10.0, 5.0};
  p.estimate = {0.0, 10.0, 2.0};
  p.color = kOrange;
  const ScatterRange r = scatter_range(p);  // [0 - 0.5, 10 + 0.5]
  EXPECT_DOUBLE_EQ(r.lo, -0.5);
  EXPECT_DOUBLE_EQ(r.hi, 10.5);
  ScatterPanel q = p;
  q.color = kBlue;
  const Image8 img = render_scatter({p, q}, "title");
  EXPECT_EQ(img.width, kScatterLeft + 2 * kScatterPitch);
  EXPECT_EQ(img.height, kScatterTop + kScatterSize + 50);
  // (5, 2): column offset round(5.5 / 11 * 260) = 130, row offset round(2.5 / 11 * 260) = 59.
  const int x = kScatterLeft + 130, y = kScatterTop + kScatterSize - 59;
  EXPECT_TRUE(same(img.at(x, y), kOrange));
  EXPECT_TRUE(same(img.at(x + 3, y), kOrange));  // radius 3
  EXPECT_FALSE(same(img.at(x + 5, y), kOrange));
  EXPECT_TRUE(same(img.at(x + kScatterPitch, y), kBlue));  // panel 1
  EXPECT_FALSE(same(img.at(x + 3, y + 3), kOrange));          // outside the disc ...
  ScatterPanel sq = p;
  sq.square = {false, false, true};
  const Image8 img_sq = render_scatter({sq}, "title");
  EXPECT_TRUE(same(img_sq.at(x + 3, y + 3), kOrange));  // ... inside the square (half-side 3)
  EXPECT_FALSE(same(img_sq.at(x + 4, y), kOrange));
  // y = x at 7.5: offset round(8 / 11 * 260) = 189 on both axes, red.
  const map::Bgr red{0, 0, 220};
  EXPECT_TRUE(same(img.at(kScatterLeft + 189, kScatterTop + kScatterSize - 189), red));
  // Degenerate: one value -> +-1 around it.
  ScatterPanel d;
  d.truth = {3.0};
  d.estimate = {3.0};
  EXPECT_DOUBLE_EQ(scatter_range(d).lo, 2.0);
  EXPECT_DOUBLE_EQ(scatter_range(d).hi, 4.0);
}

TEST(Plots, RatioCurvesAndTerminationMarks) {
  RatioCurve a;  // t = 0..4, log10 0 .. -4, terminated
  a.log10_ratio = Eigen::VectorXd::LinSpaced(5, 0.0, -4.0);
  a.terminated = true;
  a.color = kOrange;
  RatioCurve b;  // stops at -inf after t = 1; never marked
  b.log10_ratio.resize(3);
  b.log10_ratio << -1.0, -1.0, -std::numeric_limits<double>::infinity();
  b.terminated = true;
  b.color = kBlue;
  const Image8 img = render_ratio_plot({a, b}, "t");
  EXPECT_EQ(img.width, kRatioLeft + kRatioWidth + 30);
  EXPECT_EQ(img.height, kRatioTop + kRatioHeight + 50);
  // ymin -4, ymax 0, T_max 4: t = 2 (v = -2) -> column 70 + 320, row 50 + 180.
  auto col = [](double t) { return kRatioLeft + static_cast<int>(std::lround(t / 4.0 * kRatioWidth)); };
  auto row = [](double v) { return kRatioTop + static_cast<int>(std::lround(-v / 4.0 * kRatioHeight)); };
  EXPECT_TRUE(same(img.at(col(2), row(-2)), kOrange));
  EXPECT_TRUE(same(img.at(col(4), row(-4)), kOrange));              // "x" centre
  EXPECT_TRUE(same(img.at(col(4) - 3, row(-4) - 3), kOrange));      // "x" arm
  EXPECT_TRUE(same(img.at(col(0.5), row(-1)), kBlue));              // b's flat segment
  EXPECT_FALSE(same(img.at(col(1.5), row(-1)), kBlue));             // b stops at t = 1
  EXPECT_EQ(render_ratio_plot({a, b}, "t").bgr, img.bgr);
}

TEST(Plots, WritesPngAtomically) {
  const auto dir = test::temp_dir("plots_png");
  BarChart c;
  c.groups = {{"G", {bar("a", 0.5, 0.1, kBlue)}}};
  write_png(dir / "c.png", render_bar_chart(c));
  const std::string bytes = read_file(dir / "c.png");
  EXPECT_EQ(bytes.substr(0, 8), std::string("\x89PNG\r\n\x1a\n", 8));
  EXPECT_FALSE(std::filesystem::exists(temp_path_for(dir / "c.png")));
  Image8 bad;
  bad.width = 3;
  bad.height = 3;  // no pixels
  EXPECT_THROW(write_png(dir / "bad.png", bad), IoError);
}
