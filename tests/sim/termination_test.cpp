// Tests of Eq. 3.5 on hand-made scans and of the body/map collision on a hand-made grid.
#include "f1ope/sim/termination.hpp"

#include <gtest/gtest.h>

#include <cmath>

#include "f1ope/core/error.hpp"
#include "support/test_util.hpp"

namespace f1ope::sim {
namespace {

constexpr double kDeg = 3.14159265358979323846 / 180.0;

Eigen::Matrix<float, 1, kNumRays> open_scan() { return Eigen::Matrix<float, 1, kNumRays>::Ones(); }

TEST(Termination, ThesisConeFiresExactlyOnEq35Geometry) {
  // Ray k at (5k - 135) deg. Put an obstacle on one ray at a time at forward distance just below
  // and just above 0.3 m: d = 0.3 / cos(angle) -/+ 1 mm.
  for (int k = 0; k < kNumRays; ++k) {
    const double a = (5.0 * k - 135.0) * kDeg;
    const bool in_cone = std::abs(5.0 * k - 135.0) <= 50.0;
    auto scan = open_scan();
    // A reading that would breach the cone for any ray with |angle| < 90 deg: 0.25 m.
    scan[k] = 0.025f;
    EXPECT_EQ(cone_terminated(scan.data()), in_cone) << "ray " << k;
    if (in_cone) {
      scan[k] = static_cast<float>((0.3 / std::cos(a) - 0.002) / 10.0);
      EXPECT_TRUE(cone_terminated(scan.data())) << "ray " << k;
      scan[k] = static_cast<float>((0.3 / std::cos(a) + 0.002) / 10.0);
      EXPECT_FALSE(cone_terminated(scan.data())) << "ray " << k;
    }
  }
  EXPECT_FALSE(cone_terminated(open_scan().data()));
}

TEST(Termination, ThesisCodeConeUsesShiftedRaysAndWeights) {
  ConeConfig cfg;
  cfg.rule = ConeRule::kThesisCode;
  // Ray 37 (+50 deg) is outside the code's cone (rays 17..35) but inside Eq. 3.5's.
  auto scan = open_scan();
  scan[37] = 0.0f;
  EXPECT_FALSE(cone_terminated(scan.data(), cfg));
  EXPECT_TRUE(cone_terminated(scan.data()));  // Eq. 3.5 includes +50 deg
  // Ray 26 (-5 deg) gets weight cos 0 in the code: d = 0.301 m does not fire in the code
  // (0.301 >= 0.3), while cos(-5 deg) * 0.301 = 0.2999 fires under Eq. 3.5.
  scan = open_scan();
  scan[26] = 0.0301f;
  EXPECT_FALSE(cone_terminated(scan.data(), cfg));
  EXPECT_TRUE(cone_terminated(scan.data()));
  // Ray 17 at d = 0.43: code weight cos45 -> 0.304 (no), thesis cos50 -> 0.276 (fires).
  scan = open_scan();
  scan[17] = 0.043f;
  EXPECT_FALSE(cone_terminated(scan.data(), cfg));
  EXPECT_TRUE(cone_terminated(scan.data()));
}

TEST(Termination, BatchMatchesRowwise) {
  ScansXf scans = ScansXf::Ones(4, kNumRays);
  scans(1, 27) = 0.02f;   // 0 deg, 0.2 m
  scans(2, 10) = 0.0f;    // -85 deg: outside
  scans(3, 36) = 0.03f;   // +45 deg, 0.3 * cos45 = 0.21
  const auto flags = cone_terminated(scans);
  ASSERT_EQ(flags.size(), 4);
  EXPECT_FALSE(flags[0]);
  EXPECT_TRUE(flags[1]);
  EXPECT_FALSE(flags[2]);
  EXPECT_TRUE(flags[3]);
}

TEST(Termination, ParseConeRule) {
  EXPECT_EQ(parse_cone_rule("thesis", "x"), ConeRule::kThesis);
  EXPECT_EQ(parse_cone_rule("thesis-code", "x"), ConeRule::kThesisCode);
  EXPECT_THROW_MSG(parse_cone_rule("wide", "worlds/sim.yaml: termination.cone"), ConfigError,
                   "[f1ope.sim.E010] worlds/sim.yaml: termination.cone: unknown cone rule 'wide'");
}

// A 4 m x 2 m free box (0.05 m cells) with a one-cell wall ring, origin (0, 0).
map::OccupancyGrid box_grid() {
  map::OccupancyGrid g;
  g.geometry.width = 80;
  g.geometry.height = 40;
  g.geometry.resolution = 0.05;
  g.cells.assign(80 * 40, map::Occupancy::kFree);
  for (int c = 0; c < 80; ++c) {
    g.cells[static_cast<size_t>(g.geometry.index(c, 0))] = map::Occupancy::kOccupied;
    g.cells[static_cast<size_t>(g.geometry.index(c, 39))] = map::Occupancy::kOccupied;
  }
  for (int r = 0; r < 40; ++r) {
    g.cells[static_cast<size_t>(g.geometry.index(0, r))] = map::Occupancy::kOccupied;
    g.cells[static_cast<size_t>(g.geometry.index(79, r))] = map::Occupancy::kOccupied;
  }
  return g;
}

TEST(Termination, BodyCollidesWithWallExactly) {
  const auto g = box_grid();
  // Inner free area is x in [0.05, 3.95], y in [0.05, 1.95].
  EXPECT_FALSE(body_collides(g, {2.0, 1.0, 0.0}, 0.31, 0.58));
  // Heading +x: the front edge at x + 0.29. Right wall starts at x = 3.95.
  EXPECT_FALSE(body_collides(g, {3.95 - 0.29 - 0.005, 1.0, 0.0}, 0.31, 0.58));
  EXPECT_TRUE(body_collides(g, {3.95 - 0.29 + 0.005, 1.0, 0.0}, 0.31, 0.58));
  // Side: half width 0.155 from the bottom wall (top edge at y = 0.05).
  EXPECT_FALSE(body_collides(g, {2.0, 0.05 + 0.155 + 0.005, 0.0}, 0.31, 0.58));
  EXPECT_TRUE(body_collides(g, {2.0, 0.05 + 0.155 - 0.005, 0.0}, 0.31, 0.58));
  // Rotated 45 deg near the bottom wall: lowest corner at y - (0.29 + 0.155) / sqrt(2).
  const double reach = (0.29 + 0.155) / std::sqrt(2.0);
  EXPECT_FALSE(body_collides(g, {2.0, 0.05 + reach + 0.005, 45 * kDeg}, 0.31, 0.58));
  EXPECT_TRUE(body_collides(g, {2.0, 0.05 + reach - 0.005, 45 * kDeg}, 0.31, 0.58));
  // Off the map counts as collision.
  EXPECT_TRUE(body_collides(g, {-1.0, 1.0, 0.0}, 0.31, 0.58));
}

}  // namespace
}  // namespace f1ope::sim
