#include "f1ope/map/track.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>

#include "f1ope/core/error.hpp"
#include "f1ope/core/math.hpp"
#include "f1ope/core/rng.hpp"
#include "support/test_util.hpp"

using f1ope::map::DistanceField;
using f1ope::map::Occupancy;
using f1ope::map::OccupancyGrid;
using f1ope::map::Track;

namespace {

// 4 x 2 m rectangle, counter-clockwise (world frame), start at the origin: length 12 m.
Track rectangle() {
  Eigen::VectorXd x(4), y(4);
  x << 0, 4, 4, 0;
  y << 0, 0, 2, 2;
  return Track::from_points(x, y);
}

std::filesystem::path write_text(const std::string& name, const std::string& text) {
  const auto p = f1ope::test::temp_dir("track") / name;
  std::ofstream(p) << text;
  return p;
}

// Naive distance field: brute force over all blocked cells (independent of map::distance_field).
DistanceField naive_distance_field(const OccupancyGrid& g) {
  DistanceField d;
  d.geometry = g.geometry;
  const int w = g.geometry.width, h = g.geometry.height;
  std::vector<std::pair<int, int>> blocked;
  // The nearest blocked cell of a free cell is always a blocked cell with a free 4-neighbour.
  for (int r = 0; r < h; ++r)
    for (int c = 0; c < w; ++c)
      if (g.blocked(c, r) && (!g.blocked(c + 1, r) || !g.blocked(c - 1, r) || !g.blocked(c, r + 1) || !g.blocked(c, r - 1)))
        blocked.emplace_back(c, r);
  d.dist_m.assign(static_cast<size_t>(w) * h, 0.0f);
  for (int r = 0; r < h; ++r)
    for (int c = 0; c < w; ++c) {
      if (g.blocked(c, r)) continue;
      double best = 1e18;
      for (auto [bc, br] : blocked) best = std::min(best, double((bc - c) * (bc - c) + (br - r) * (br - r)));
      d.dist_m[static_cast<size_t>(r * w + c)] = static_cast<float>(std::sqrt(best) * g.geometry.resolution);
    }
  return d;
}

// Annulus around (5, 5): free for 1.5 m <= r <= 2.5 m, blocked elsewhere; 10 x 10 m at 0.05 m.
OccupancyGrid annulus_grid() {
  OccupancyGrid g;
  g.geometry.width = g.geometry.height = 200;
  g.geometry.resolution = 0.05;
  g.cells.resize(200 * 200);
  for (int r = 0; r < 200; ++r)
    for (int c = 0; c < 200; ++c) {
      double x, y;
      g.geometry.cell_to_world(c, r, &x, &y);
      const double rr = std::hypot(x - 5, y - 5);
      g.cells[static_cast<size_t>(r * 200 + c)] = (rr >= 1.5 && rr <= 2.5) ? Occupancy::kFree : Occupancy::kOccupied;
    }
  return g;
}

Track circle_track(double radius, int n, bool ccw) {
  Eigen::VectorXd x(n), y(n);
  for (int i = 0; i < n; ++i) {
    const double a = (ccw ? 1 : -1) * f1ope::kTwoPi * i / n;
    x[i] = 5 + radius * std::cos(a);
    y[i] = 5 + radius * std::sin(a);
  }
  return Track::from_points(x, y);
}

}  // namespace

TEST(Track, LengthAndArcLength) {
  const Track t = rectangle();
  EXPECT_EQ(t.size(), 4);
  EXPECT_DOUBLE_EQ(t.length(), 12.0);
  EXPECT_DOUBLE_EQ(t.s()[0], 0.0);
  EXPECT_DOUBLE_EQ(t.s()[1], 4.0);
  EXPECT_DOUBLE_EQ(t.s()[2], 6.0);
  EXPECT_DOUBLE_EQ(t.s()[3], 10.0);
  EXPECT_GT(t.signed_area(), 0.0);  // 8 m^2, counter-clockwise
  EXPECT_DOUBLE_EQ(t.signed_area(), 8.0);
  EXPECT_FALSE(t.clockwise());
}

TEST(Track, ProgressAndLateralByHand) {
  const Track t = rectangle();
  // (1, 0.3): foot (1, 0) on segment 0, s = 1, inside the loop = left of the CCW driving direction.
  auto p = t.project(1.0, 0.3);
  EXPECT_EQ(p.segment, 0);
  EXPECT_NEAR(p.s_m, 1.0, 1e-12);
  EXPECT_NEAR(p.progress, 1.0 / 12.0, 1e-12);
  EXPECT_NEAR(p.lateral_m, 0.3, 1e-12);
  // (4.5, 1): right of segment 1 (driving +y at x = 4), s = 4 + 1 = 5.
  p = t.project(4.5, 1.0);
  EXPECT_EQ(p.segment, 1);
  EXPECT_NEAR(p.s_m, 5.0, 1e-12);
  EXPECT_NEAR(p.lateral_m, -0.5, 1e-12);
  // (2, 2.2) on the top segment (driving -x): s = 6 + 2 = 8, outside = right.
  p = t.project(2.0, 2.2);
  EXPECT_NEAR(p.s_m, 8.0, 1e-12);
  EXPECT_NEAR(p.lateral_m, -0.2, 1e-12);
  EXPECT_NEAR(t.progress(2.0, 2.2), 8.0 / 12.0, 1e-12);
}

TEST(Track, ProgressAcrossStartFinishSeam) {
  const Track t = rectangle();
  // Closing segment 3 runs from (0, 2) down to (0, 0); the seam is at the origin.
  const double before = t.progress(0.01, 0.1);  // foot (0, 0.1) on segment 3: s = 10 + 1.9
  const double after = t.progress(0.1, 0.01);   // foot (0.1, 0) on segment 0: s = 0.1
  EXPECT_NEAR(before, 11.9 / 12.0, 1e-12);
  EXPECT_NEAR(after, 0.1 / 12.0, 1e-12);
  EXPECT_NEAR(t.project(0.01, 0.1).lateral_m, 0.01, 1e-12);  // driving -y: +x is left
  EXPECT_LT(before, 1.0);
  EXPECT_GE(after, 0.0);
  // Exactly at the seam: progress 0, never 1.
  EXPECT_EQ(t.progress(0.0, 0.0), 0.0);
  EXPECT_EQ(t.progress(-0.2, -0.2), 0.0);
  // Unwrapped difference across the seam is the small forward step.
  double d = after - before;
  if (d < -0.5) d += 1.0;
  EXPECT_NEAR(d * 12.0, 0.2, 1e-9);
}

TEST(Track, WindowedProjectionFollowsHint) {
  // A hairpin: out along y = 0 to x = 10, back along y = 0.4. A point at (5, 0.19) is nearest to the
  // outward leg (segment 0), but at (5, 0.21) nearest to the return leg.
  Eigen::VectorXd x(4), y(4);
  x << 0, 10, 10, 0;
  y << 0, 0, 0.4, 0.4;
  const Track t = Track::from_points(x, y);
  EXPECT_EQ(t.project(5, 0.21).segment, 2);
  // With hint 0 and window 0 only segment 0 is searched.
  const auto p = t.project(5, 0.21, 0, 0);
  EXPECT_EQ(p.segment, 0);
  EXPECT_NEAR(p.s_m, 5.0, 1e-12);
  EXPECT_NEAR(p.lateral_m, 0.21, 1e-12);
  // Window wraps around the end: hint 3, window 1 searches segments 3 and 0.
  EXPECT_EQ(t.project(5, 0.21, 3, 1).segment, 0);
  // A full window equals the global search.
  EXPECT_EQ(t.project(5, 0.21, 1, 3).segment, 2);
  // Negative hints wrap.
  EXPECT_EQ(t.project(5, 0.21, -2, 0).segment, 2);
}

TEST(Track, MatchesBruteForceOnCircle) {
  const Track t = circle_track(2.0, 400, true);
  f1ope::Rng rng(7);
  for (int k = 0; k < 500; ++k) {
    const double a = rng.uniform(0, f1ope::kTwoPi), r = rng.uniform(1.2, 2.8);
    const double px = 5 + r * std::cos(a), py = 5 + r * std::sin(a);
    // Naive reference: densely sample the polyline and take the nearest sample.
    double best = 1e18, best_s = 0;
    for (int i = 0; i < t.size(); ++i) {
      const int j = (i + 1) % t.size();
      for (int q = 0; q <= 100; ++q) {
        const double u = q / 100.0;
        const double sx = t.x()[i] + u * (t.x()[j] - t.x()[i]), sy = t.y()[i] + u * (t.y()[j] - t.y()[i]);
        const double d = std::hypot(px - sx, py - sy);
        if (d < best) {
          best = d;
          best_s = t.s()[i] + u * (j == 0 ? t.length() - t.s()[i] : t.s()[j] - t.s()[i]);
        }
      }
    }
    const auto p = t.project(px, py);
    EXPECT_NEAR(p.distance_m, best, 1e-3);
    double ds = std::abs(p.s_m - best_s);
    ds = std::min(ds, t.length() - ds);
    EXPECT_LT(ds, 0.01);
    EXPECT_NEAR(p.lateral_m, 2.0 - r, 2e-3);  // CCW: inside (r < 2) is left
  }
}

TEST(Track, BatchProgressEqualsScalar) {
  const Track t = circle_track(2.0, 300, false);
  Eigen::Matrix<double, Eigen::Dynamic, 2, Eigen::RowMajor> xy(1000, 2);
  f1ope::Rng rng(3);
  for (int k = 0; k < 1000; ++k) {
    xy(k, 0) = rng.uniform(2, 8);
    xy(k, 1) = rng.uniform(2, 8);
  }
  const Eigen::VectorXd p = t.progress(xy);
  for (int k = 0; k < 1000; ++k) {
    EXPECT_EQ(p[k], t.progress(xy(k, 0), xy(k, 1)));
    EXPECT_GE(p[k], 0.0);
    EXPECT_LT(p[k], 1.0);
  }
}

TEST(Track, PoseAtAndStartPoints) {
  const Track t = rectangle();
  auto q = t.pose_at(0.25);  // s = 3 on segment 0
  EXPECT_NEAR(q.x, 3.0, 1e-12);
  EXPECT_NEAR(q.y, 0.0, 1e-12);
  EXPECT_NEAR(q.theta, 0.0, 1e-12);
  q = t.pose_at(5.0 / 12.0);  // s = 5 on segment 1, heading +y
  EXPECT_NEAR(q.x, 4.0, 1e-12);
  EXPECT_NEAR(q.y, 1.0, 1e-12);
  EXPECT_NEAR(q.theta, f1ope::kPi / 2, 1e-12);
  q = t.pose_at(-1.0 / 12.0);  // wraps to s = 11 on segment 3, heading -y
  EXPECT_NEAR(q.x, 0.0, 1e-12);
  EXPECT_NEAR(q.y, 1.0, 1e-12);
  EXPECT_NEAR(q.theta, -f1ope::kPi / 2, 1e-12);

  const auto sp = t.start_points(10);
  ASSERT_EQ(sp.size(), 10u);
  EXPECT_NEAR(sp[0].x, 0.0, 1e-12);
  EXPECT_NEAR(sp[0].y, 0.0, 1e-12);
  for (int k = 0; k < 10; ++k) EXPECT_NEAR(t.progress(sp[k].x, sp[k].y), k / 10.0, 1e-9);
  // k = 3: s = 3.6 on segment 0; k = 6: s = 7.2 on segment 2 (heading pi).
  EXPECT_NEAR(sp[3].x, 3.6, 1e-12);
  EXPECT_NEAR(std::abs(sp[6].theta), f1ope::kPi, 1e-12);
  EXPECT_NEAR(sp[6].x, 4.0 - 1.2, 1e-12);
  EXPECT_THROW_MSG(t.start_points(0), f1ope::ConfigError, "map.E511");
}

TEST(Track, ReversedAndResampled) {
  const Track t = rectangle();
  const Track r = t.reversed();
  EXPECT_DOUBLE_EQ(r.length(), 12.0);
  EXPECT_LT(r.signed_area(), 0.0);
  EXPECT_EQ(r.x()[0], 0.0);
  EXPECT_EQ(r.y()[0], 0.0);
  EXPECT_EQ(r.y()[1], 2.0);  // first goes up the left side
  const Track s = t.resampled(0.1);
  EXPECT_EQ(s.size(), 120);
  EXPECT_NEAR(s.length(), 12.0, 1e-9);  // corners are sample points (12 m / 0.1 m)
  EXPECT_THROW_MSG(t.resampled(0.0), f1ope::ConfigError, "map.E512");
}

TEST(Track, FromCsvFormats) {
  // Comma with header and widths, comment lines, closing duplicate point.
  auto p = write_text("a.csv",
                      "# a comment\nx_m,y_m,w_tr_right_m,w_tr_left_m\n0,0,0.5,0.6\n4,0,0.5,0.6\n4,2,0.5,0.6\n"
                      "0,2,0.5,0.6\n0,0,0.5,0.6\n");
  Track t = Track::from_csv(p);
  EXPECT_EQ(t.size(), 4);
  EXPECT_DOUBLE_EQ(t.length(), 12.0);
  EXPECT_TRUE(t.has_widths());
  EXPECT_DOUBLE_EQ(t.width_right()[2], 0.5);
  EXPECT_DOUBLE_EQ(t.width_left()[2], 0.6);
  EXPECT_EQ(t.source(), p);
  // Semicolon, TUM-style header in a comment, no widths.
  p = write_text("b.csv", "# x_m;y_m\n0;0\n4;0\n4;2\n0;2\n");
  t = Track::from_csv(p);
  EXPECT_DOUBLE_EQ(t.length(), 12.0);
  EXPECT_FALSE(t.has_widths());
  // Headerless with zero widths (the lab CSV's "x,y,0,0").
  p = write_text("c.csv", "0,0,0,0\n4,0,0,0\n4,2,0,0\n0,2,0,0\n");
  t = Track::from_csv(p);
  EXPECT_EQ(t.width_left()[1], 0.0);
  // Column order from the header.
  p = write_text("d.csv", "y_m,x_m\n0,0\n0,4\n2,4\n2,0\n");
  t = Track::from_csv(p);
  EXPECT_DOUBLE_EQ(t.x()[1], 4.0);
  EXPECT_GT(t.signed_area(), 0.0);
}

TEST(Track, FromCsvErrors) {
  EXPECT_THROW_MSG(Track::from_csv("/nonexistent/track.csv"), f1ope::IoError, "map.E501");
  EXPECT_THROW_MSG(Track::from_csv("/nonexistent/track.csv"), f1ope::IoError, "/nonexistent/track.csv");
  auto p = write_text("e1.csv", "0,0\n4,zero\n4,2\n");
  EXPECT_THROW_MSG(Track::from_csv(p), f1ope::IoError, "line 2 column 2");
  p = write_text("e2.csv", "0,0\n4\n4,2\n");  // a short row: truncated (the reader checks every row's width)
  EXPECT_THROW_MSG(Track::from_csv(p), f1ope::IoError, "map.E502");
  p = write_text("e2b.csv", "0\n4\n4\n");  // consistently one column
  EXPECT_THROW_MSG(Track::from_csv(p), f1ope::IoError, "map.E503");
  p = write_text("e3.csv", "0,0\n4,nan\n4,2\n");
  EXPECT_THROW_MSG(Track::from_csv(p), f1ope::IoError, "map.E504");
  p = write_text("e4.csv", "0,0,0.5,-0.1\n4,0,0.5,0.5\n4,2,0.5,0.5\n");
  EXPECT_THROW_MSG(Track::from_csv(p), f1ope::ConfigError, "map.E505");
  p = write_text("e5.csv", "0,0\n4,0\n0,0\n");
  EXPECT_THROW_MSG(Track::from_csv(p), f1ope::ConfigError, "at least 3 distinct points");
  EXPECT_THROW_MSG(Track::from_csv(p), f1ope::ConfigError, "e5.csv");
  Eigen::VectorXd x(3), y(2);
  x << 0, 1, 2;
  y << 0, 1;
  EXPECT_THROW(Track::from_points(x, y), f1ope::ShapeError);
}

TEST(Track, WidthsFromDistanceField) {
  const auto grid = annulus_grid();
  const auto dist = naive_distance_field(grid);
  const Track t = Track::from_points(circle_track(2.0, 200, false).x(), circle_track(2.0, 200, false).y(), {}, {}, &dist);
  ASSERT_TRUE(t.has_widths());
  // Clockwise circle: left = outside (wall at r = 2.5), right = inside (r = 1.5): 0.5 m each,
  // up to the rasterisation of the walls (one cell).
  for (int i = 0; i < t.size(); ++i) {
    EXPECT_NEAR(t.width_left()[i], 0.5, 0.05);
    EXPECT_NEAR(t.width_right()[i], 0.5, 0.05);
  }
  // Only missing widths are inferred: given ones are kept.
  Eigen::VectorXd wr = Eigen::VectorXd::Constant(200, 0.3), wl = Eigen::VectorXd::Zero(200);
  const Track u = Track::from_points(circle_track(2.0, 200, false).x(), circle_track(2.0, 200, false).y(), wr, wl, &dist);
  EXPECT_DOUBLE_EQ(u.width_right()[5], 0.3);
  EXPECT_NEAR(u.width_left()[5], 0.5, 0.05);
  // Direct wall distance along +x from the centre of the corridor at (7, 5): wall at x = 7.5.
  EXPECT_NEAR(f1ope::map::wall_distance_along(dist, 7.0, 5.0, 1.0, 0.0), 0.5, 0.05);
  EXPECT_EQ(f1ope::map::wall_distance_along(dist, 5.0, 5.0, 1.0, 0.0), 0.0);  // starts in a wall
}

TEST(Track, LabCenterline) {
  F1OPE_REQUIRE_SHARED(csv, "maps/Infsaal3/Infsaal3_centerline.csv");
  const Track t = Track::from_csv(csv);
  EXPECT_EQ(t.size(), 2203);
  EXPECT_NEAR(t.length(), 22.06, 0.05);  // thesis_code_differences.md §4.1: lap ~22.06 m
  // Points are in the driving direction: progress increases along them (except at the seam).
  for (int i = 1; i < t.size(); i += 50) EXPECT_GT(t.progress(t.x()[i], t.y()[i]), t.progress(t.x()[i - 1], t.y()[i - 1]));
}

TEST(Track, BucketedGlobalProjectionEqualsLinearScan) {
  // Irregular closed curve with uneven spacing; points inside, around and far outside.
  const int n = 777;
  Eigen::VectorXd x(n), y(n);
  for (int i = 0; i < n; ++i) {
    const double a = f1ope::kTwoPi * std::pow(static_cast<double>(i) / n, 1.3);
    const double r = 3.0 + 0.8 * std::sin(5 * a) + 0.3 * std::cos(11 * a);
    x[i] = 1.0 + r * std::cos(a);
    y[i] = -2.0 + 0.7 * r * std::sin(a);
  }
  const Track t = Track::from_points(x, y);
  f1ope::Rng rng(11);
  for (int k = 0; k < 3000; ++k) {
    const double scale = k < 2000 ? 5.0 : 60.0;
    const double px = 1.0 + rng.uniform(-scale, scale), py = -2.0 + rng.uniform(-scale, scale);
    const auto a = t.project(px, py);
    const auto b = t.project(px, py, 0, n - 1);  // linear scan over every segment, from 0
    ASSERT_EQ(a.segment, b.segment) << px << "," << py;
    EXPECT_EQ(a.s_m, b.s_m);
    EXPECT_EQ(a.lateral_m, b.lateral_m);
  }
}

TEST(Track, ProgressTrackerStaysOnItsLeg) {
  // Hairpin: out along y = 0 (10 m), back along y = 0.4. A car drifting towards the return leg
  // on the way out keeps the outward leg's progress with the forward window, unlike the global
  // projection.
  Eigen::VectorXd x(4), y(4);
  x << 0, 10, 10, 0;
  y << 0, 0, 0.4, 0.4;
  const Track t = Track::from_points(x, y).resampled(0.1);
  f1ope::map::ProgressTracker tr(t, 2.0);  // 2 m forward window
  EXPECT_EQ(tr.window_segments(), 20);
  tr.reset(1.0, 0.05);
  EXPECT_NEAR(tr.last().s_m, 1.0, 1e-9);
  for (int k = 1; k <= 40; ++k) {
    const double px = 1.0 + 0.1 * k, py = 0.25;  // closer to y = 0.4 than to y = 0
    const auto p = tr.update(px, py);
    EXPECT_NEAR(p.s_m, px, 1e-9) << k;
    EXPECT_NEAR(p.lateral_m, 0.25, 1e-9);
    EXPECT_GT(std::abs(t.project(px, py).s_m - px), 5.0);  // the global projection jumps legs
  }
}

TEST(TrackBadInput, TruncatedRowsAreErrors) {
  // Cut mid-line: the last row lost its last columns; used to load as a shorter track.
  auto p = write_text("cut.csv", "x_m,y_m,w_tr_right_m,w_tr_left_m\n0,0,0.5,0.6\n4,0,0.5,0.6\n4,2,0.5,0.6\n0,2,0.5,0.6\n1,");
  EXPECT_THROW_MSG(Track::from_csv(p), f1ope::IoError, "line 6: 1 column(s), expected 4 (truncated or malformed row)");
  p = write_text("cut2.csv", "0,0,0,0\n4,0,0,0\n4,2,0\n0,2,0,0\n");  // headerless: the first row's width
  EXPECT_THROW_MSG(Track::from_csv(p), f1ope::IoError, "line 3: 3 column(s), expected 4");
}
