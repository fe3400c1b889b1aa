#include "f1ope/map/track_generator.hpp"

#include <gtest/gtest.h>

#include <cmath>

#include "f1ope/core/error.hpp"
#include "support/test_util.hpp"

using namespace f1ope::map;

namespace {
const GeneratedTrack& generated(std::uint64_t seed) {
  static std::map<std::uint64_t, GeneratedTrack> cache;
  auto it = cache.find(seed);
  if (it == cache.end()) it = cache.emplace(seed, generate_track(seed)).first;
  return it->second;
}

// Even-odd point-in-polygon on the centerline (independent of the generator's own routine).
bool inside_loop(const Track& t, double px, double py) {
  int crossings = 0;
  for (int i = 0; i < t.size(); ++i) {
    const int j = (i + 1) % t.size();
    const double xi = t.x()[i], yi = t.y()[i], xj = t.x()[j], yj = t.y()[j];
    if ((yi > py) != (yj > py)) {
      const double xc = xi + (py - yi) * (xj - xi) / (yj - yi);
      if (xc > px) ++crossings;
    }
  }
  return crossings % 2 == 1;
}
}  // namespace

TEST(TrackGenerator, LabSizedGrid) {
  const auto& g = generated(11);
  EXPECT_EQ(g.grid.geometry.width, 220);
  EXPECT_EQ(g.grid.geometry.height, 180);
  EXPECT_DOUBLE_EQ(g.grid.geometry.resolution, 0.05);
  EXPECT_NEAR(g.grid.geometry.width_m(), 11.0, 1e-9);
  EXPECT_NEAR(g.grid.geometry.height_m(), 9.0, 1e-9);
  EXPECT_EQ(g.grid.cells.size(), 220u * 180u);
  EXPECT_EQ(g.seed, 11u);
  EXPECT_GE(g.attempts, 1);
}

TEST(TrackGenerator, CenterlineInFreeSpaceWithCorridorWidths) {
  const TrackGeneratorOptions o;
  for (std::uint64_t seed : {1, 2, 11}) {
    const auto& g = generated(seed);
    const Track& t = g.track;
    EXPECT_GT(t.length(), 18.0) << seed;
    EXPECT_LT(t.length(), 40.0) << seed;
    EXPECT_FALSE(t.clockwise()) << seed;  // same sense as the lab track (see track.hpp)
    ASSERT_TRUE(t.has_widths());
    double wmin = 1e9, wmax = 0;
    for (int i = 0; i < t.size(); ++i) {
      EXPECT_FALSE(g.grid.blocked_world(t.x()[i], t.y()[i])) << "seed " << seed << " point " << i;
      const double w = t.width_left()[i] + t.width_right()[i];
      wmin = std::min(wmin, w);
      wmax = std::max(wmax, w);
      EXPECT_NEAR(t.width_left()[i], t.width_right()[i], 1e-12);
    }
    // One narrower section, elsewhere between width_min_m and width_max_m.
    EXPECT_NEAR(wmin, o.narrow_width_m, 0.01) << seed;
    EXPECT_LE(wmax, o.width_max_m + 1e-9) << seed;
    EXPECT_GT(wmax, 1.4) << seed;
    double narrow_len = 0;
    for (int i = 0; i < t.size(); ++i)
      if (t.width_left()[i] + t.width_right()[i] < o.narrow_width_m + 0.05) narrow_len += t.length() / t.size();
    EXPECT_GT(narrow_len, 0.8 * o.narrow_length_m) << seed;
    // Both corridor edges are free just inside and blocked just outside the wall (two cells of
    // tolerance: the raster uses the width of the nearest centerline point, which differs slightly
    // from the width at this point where the width varies or the track turns).
    for (int i = 0; i < t.size(); i += 7) {
      const Eigen::Index j = (i + 1) % t.size();
      const double tx = t.x()[j] - t.x()[i], ty = t.y()[j] - t.y()[i], l = std::hypot(tx, ty);
      const double nx = -ty / l, ny = tx / l;
      const double hw = t.width_left()[i];
      EXPECT_FALSE(g.grid.blocked_world(t.x()[i] + (hw - 0.1) * nx, t.y()[i] + (hw - 0.1) * ny)) << seed << " " << i;
      EXPECT_FALSE(g.grid.blocked_world(t.x()[i] - (hw - 0.1) * nx, t.y()[i] - (hw - 0.1) * ny)) << seed << " " << i;
      EXPECT_TRUE(g.grid.blocked_world(t.x()[i] + (hw + 0.1) * nx, t.y()[i] + (hw + 0.1) * ny)) << seed << " " << i;
      EXPECT_TRUE(g.grid.blocked_world(t.x()[i] - (hw + 0.1) * nx, t.y()[i] - (hw + 0.1) * ny)) << seed << " " << i;
    }
  }
}

TEST(TrackGenerator, InsideOccupiedOutsideUnknown) {
  const auto& g = generated(11);
  const auto& geo = g.grid.geometry;
  int n_in = 0, n_out = 0;
  for (int r = 0; r < geo.height; r += 3)
    for (int c = 0; c < geo.width; c += 3) {
      double x, y;
      geo.cell_to_world(c, r, &x, &y);
      const auto pr = g.track.project(x, y);
      const double hw = g.track.width_left_at(pr.progress);
      if (pr.distance_m < hw + 0.2) continue;  // corridor and walls
      if (inside_loop(g.track, x, y)) {
        EXPECT_EQ(g.grid.at(c, r), Occupancy::kOccupied) << c << "," << r;
        ++n_in;
      } else {
        EXPECT_EQ(g.grid.at(c, r), Occupancy::kUnknown) << c << "," << r;
        ++n_out;
      }
    }
  EXPECT_GT(n_in, 100);
  EXPECT_GT(n_out, 100);
  EXPECT_EQ(g.grid.at(0, 0), Occupancy::kUnknown);
}

TEST(TrackGenerator, TurnsAndStartOnStraight) {
  const auto& g = generated(11);
  const Track t = g.track.resampled(0.05);
  // Curvature over +-0.25 m (Menger on points 5 apart).
  const int n = t.size();
  double kmax = 0;
  int sharp_points = 0, sweeping_points = 0;
  for (int i = 0; i < n; ++i) {
    const int p = (i + n - 5) % n, q = (i + 5) % n;
    const double ax = t.x()[i] - t.x()[p], ay = t.y()[i] - t.y()[p], bx = t.x()[q] - t.x()[i], by = t.y()[q] - t.y()[i];
    const double cx = t.x()[q] - t.x()[p], cy = t.y()[q] - t.y()[p];
    const double k = std::abs(2 * (ax * by - ay * bx) / (std::hypot(ax, ay) * std::hypot(bx, by) * std::hypot(cx, cy)));
    kmax = std::max(kmax, k);
    if (k > 1 / 1.3) ++sharp_points;
    if (k > 1 / 3.0 && k < 1 / 1.5) ++sweeping_points;
  }
  EXPECT_LT(kmax, 1 / 0.8);  // drivable: radius >= 0.8 m
  EXPECT_GT(sharp_points, 10);
  EXPECT_GT(sweeping_points, 20);
  // Start (progress 0) on a straight: heading changes little over +-0.5 m.
  const double h0 = t.pose_at_s(-0.5).theta, h1 = t.pose_at_s(0.5).theta;
  EXPECT_LT(std::abs(std::remainder(h1 - h0, 2 * M_PI)), 0.35);
}

TEST(TrackGenerator, DeterministicBySeed) {
  const auto a = generate_track(5);
  const auto b = generate_track(5);
  EXPECT_EQ(a.grid.cells, b.grid.cells);
  EXPECT_EQ(a.track.x(), b.track.x());
  const auto c = generate_track(6);
  EXPECT_NE(a.grid.cells, c.grid.cells);
}

TEST(TrackGenerator, InvalidOptions) {
  TrackGeneratorOptions o;
  o.resolution = 0;
  EXPECT_THROW_MSG(generate_track(1, o), f1ope::ConfigError, "map.E801");
  o = TrackGeneratorOptions{};
  o.narrow_width_m = o.width_min_m + 0.1;  // > width_min_m
  EXPECT_THROW_MSG(generate_track(1, o), f1ope::ConfigError, "narrow_width_m");
  o = TrackGeneratorOptions{};
  o.width_m = 4.5;  // a 4.5 x 9 m hall cannot hold an 18 m circuit with these corridors
  o.max_attempts = 20;
  EXPECT_THROW_MSG(generate_track(1, o), f1ope::EstimationError, "map.E802");
}
