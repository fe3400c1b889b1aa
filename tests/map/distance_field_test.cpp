// distance_field: OpenCV EDT vs a naive O(cells x blocked) nearest-blocked-centre search.
#include "f1ope/map/distance_field.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "f1ope/core/error.hpp"
#include "f1ope/core/rng.hpp"
#include "f1ope/map/map_io.hpp"
#include "support/test_util.hpp"

using namespace f1ope::map;

namespace {

OccupancyGrid random_grid(int w, int h, double p_blocked, std::uint64_t seed, double res) {
  OccupancyGrid g;
  g.geometry.width = w;
  g.geometry.height = h;
  g.geometry.resolution = res;
  g.cells.resize(static_cast<size_t>(w * h));
  f1ope::Rng rng(seed);
  for (auto& c : g.cells) {
    const double u = rng.uniform();
    c = u < p_blocked * 0.5 ? Occupancy::kOccupied : (u < p_blocked ? Occupancy::kUnknown : Occupancy::kFree);
  }
  return g;
}

// Naive: distance [m] from the centre of (c, r) to the nearest blocked centre.
double naive_distance(const OccupancyGrid& g, int c, int r) {
  double best = std::numeric_limits<double>::infinity();
  for (int rr = 0; rr < g.geometry.height; ++rr)
    for (int cc = 0; cc < g.geometry.width; ++cc)
      if (g.at(cc, rr) != Occupancy::kFree) best = std::min(best, std::hypot(cc - c, rr - r));
  return best * g.geometry.resolution;
}

}  // namespace

TEST(DistanceField, MatchesNaiveOnRandomGrids) {
  for (std::uint64_t seed = 1; seed <= 4; ++seed) {
    const OccupancyGrid g = random_grid(37, 23, 0.03 * seed, seed, 0.05);
    const DistanceField df = compute_distance_field(g);
    ASSERT_EQ(df.dist_m.size(), g.cells.size());
    EXPECT_EQ(df.geometry.width, 37);
    for (int r = 0; r < 23; ++r)
      for (int c = 0; c < 37; ++c) {
        const double want = naive_distance(g, c, r);
        EXPECT_NEAR(df.at(c, r), want, 1e-4) << "cell " << c << "," << r << " seed " << seed;
        if (g.at(c, r) != Occupancy::kFree) {
          EXPECT_EQ(df.at(c, r), 0.0f);
        }
      }
  }
}

TEST(DistanceField, BoxFixtureHandValues) {
  const OccupancyGrid g = load_occupancy_grid(f1ope::test::test_data_path("maps/box.yaml"));
  const DistanceField df = compute_distance_field(g);
  // Box: border ring blocked; the interior cell (c, r) is min(c, r, 39-c, 29-r) cells from it.
  for (int r = 1; r < 29; ++r)
    for (int c = 1; c < 39; ++c) {
      const double want = std::min(std::min(c, 39 - c), std::min(r, 29 - r)) * 0.1;
      EXPECT_NEAR(df.at(c, r), want, 1e-5);
    }
  // at_world: nearest cell, 0 off the map (world = map + origin(-1, -0.5)).
  EXPECT_NEAR(df.at_world(-1.0 + 0.55, -0.5 + 0.35), 0.3, 1e-5);  // cell (5, 3)
  EXPECT_EQ(df.at_world(-2.0, 0.0), 0.0f);
}

TEST(DistanceField, NoObstacleGivesInfinity) {
  OccupancyGrid g;
  g.geometry.width = 4;
  g.geometry.height = 3;
  g.cells.assign(12, Occupancy::kFree);
  const DistanceField df = compute_distance_field(g);
  for (float d : df.dist_m) EXPECT_TRUE(std::isinf(d));
}

TEST(DistanceField, RejectsEmptyOrInconsistentGrid) {
  OccupancyGrid g;
  EXPECT_THROW_MSG(compute_distance_field(g), f1ope::ConfigError, "map.E220");
  g.geometry.width = 3;
  g.geometry.height = 3;
  g.cells.assign(8, Occupancy::kFree);
  EXPECT_THROW_MSG(compute_distance_field(g), f1ope::ConfigError, "8 cells for 3 x 3");
}

TEST(DistanceField, LabMapSampledCellsMatchNaive) {
  F1OPE_REQUIRE_SHARED(yaml, "maps/Infsaal3/Infsaal3_map.yaml");
  const OccupancyGrid g = load_occupancy_grid(yaml);
  const DistanceField df = compute_distance_field(g);
  f1ope::Rng rng(7);
  for (int i = 0; i < 200; ++i) {
    const int c = static_cast<int>(rng.uniform_index(229)), r = static_cast<int>(rng.uniform_index(173));
    EXPECT_NEAR(df.at(c, r), naive_distance(g, c, r), 1e-4) << c << "," << r;
  }
}
