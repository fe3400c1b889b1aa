// raycast: DDA and ray-marching casters vs analytic answers and a brute-force fine-step marcher.
#include "f1ope/map/raycast.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <memory>
#include <vector>

#include "f1ope/core/error.hpp"
#include "f1ope/core/rng.hpp"
#include "f1ope/map/distance_field.hpp"
#include "f1ope/map/map_io.hpp"
#include "support/test_util.hpp"

using namespace f1ope::map;

namespace {

constexpr double kPi = 3.14159265358979323846;

struct Casters {
  std::shared_ptr<const OccupancyGrid> grid;
  std::shared_ptr<const DistanceField> dist;
  std::unique_ptr<BresenhamCaster> dda;
  std::unique_ptr<RayMarchCaster> march;
  double res() const { return grid->geometry.resolution; }
};

Casters make(OccupancyGrid g, float max_range) {
  Casters c;
  c.grid = std::make_shared<const OccupancyGrid>(std::move(g));
  c.dist = std::make_shared<const DistanceField>(compute_distance_field(*c.grid));
  c.dda = std::make_unique<BresenhamCaster>(c.grid, max_range);
  c.march = std::make_unique<RayMarchCaster>(c.dist, max_range);
  return c;
}

Casters load(const std::string& rel, float max_range = 30.0f) {
  return make(load_occupancy_grid(f1ope::test::test_data_path(rel)), max_range);
}

// Brute force: march in WORLD coordinates with a fixed tiny step through the grid's own
// blocked_world() (independent of the casters' map-frame arithmetic); returns the first blocked
// sample distance [m] or max_range.
double brute_force(const OccupancyGrid& g, double x, double y, double angle, double max_range, double step_cells) {
  const double step = step_cells * g.geometry.resolution;
  const double c = std::cos(angle), s = std::sin(angle);
  for (double t = 0.0; t < max_range; t += step)
    if (g.blocked_world(x + t * c, y + t * s)) return t;
  return max_range;
}

// Free rectangle [x0, x1] x [y0, y1] (axis-aligned in world): exit distance along (c, s).
double rect_exit(double x, double y, double a, double x0, double x1, double y0, double y1) {
  const double c = std::cos(a), s = std::sin(a);
  double t = 1e300;
  if (c > 1e-12) t = std::min(t, (x1 - x) / c);
  if (c < -1e-12) t = std::min(t, (x0 - x) / c);
  if (s > 1e-12) t = std::min(t, (y1 - y) / s);
  if (s < -1e-12) t = std::min(t, (y0 - y) / s);
  return t;
}

OccupancyGrid all_free(int w, int h, double res) {
  OccupancyGrid g;
  g.geometry.width = w;
  g.geometry.height = h;
  g.geometry.resolution = res;
  g.cells.assign(static_cast<size_t>(w * h), Occupancy::kFree);
  return g;
}

// Compile-time interchangeability: any caster type works here.
template <typename Caster>
float cast_ahead(const Caster& c, float x, float y) {
  return c.cast(x, y, 0.0f);
}

}  // namespace

TEST(Raycast, BoxAxisAlignedWallsExact) {
  const Casters c = load("maps/box.yaml");
  // Inner wall faces in world: x in [-0.9, 2.9], y in [-0.4, 2.4]. Pose (0.95, 1.05).
  const double x = 0.95, y = 1.05;
  const double want[4] = {2.9 - x, 2.4 - y, x + 0.9, y + 0.4};  // +x, +y, -x, -y
  for (int k = 0; k < 4; ++k) {
    const float a = static_cast<float>(k * kPi / 2);
    EXPECT_NEAR(c.dda->cast(x, y, a), want[k], 1e-4) << "dda dir " << k;
    EXPECT_NEAR(c.march->cast(x, y, a), want[k], 0.5 * c.res()) << "march dir " << k;
    EXPECT_NEAR(c.march->cast(x, y, a), want[k], 0.1 * c.res()) << "march dir " << k;
  }
  EXPECT_NEAR(cast_ahead(*c.dda, 0.95f, 1.05f), 1.95, 1e-4);
  EXPECT_NEAR(cast_ahead(*c.march, 0.95f, 1.05f), 1.95, 0.05);
}

TEST(Raycast, BoxObliqueRaysMatchRectangleExit) {
  const Casters c = load("maps/box.yaml");
  f1ope::Rng rng(11);
  int within_half = 0, n = 0;
  for (int i = 0; i < 3000; ++i) {
    const double x = rng.uniform(-0.85, 2.85), y = rng.uniform(-0.35, 2.35), a = rng.uniform(-kPi, kPi);
    const double want = rect_exit(x, y, a, -0.9, 2.9, -0.4, 2.4);
    const float ax = static_cast<float>(x), ay = static_cast<float>(y), aa = static_cast<float>(a);
    // DDA: exact up to float rounding of the inputs.
    EXPECT_NEAR(c.dda->cast(ax, ay, aa), want, 2e-4) << x << "," << y << "," << a;
    const double m = c.march->cast(ax, ay, aa);
    ++n;
    within_half += std::abs(m - want) <= 0.5 * c.res();
  }
  EXPECT_EQ(within_half, n) << "ray marching beyond half a cell of the analytic distance";
}

TEST(Raycast, CircleFromCentre) {
  const Casters c = load("maps/circle.yaml");
  // Free iff the cell centre is within 25 cells of cell (30, 30)'s centre. A point at distance rho
  // lies in a cell whose centre is within sqrt(2)/2 cell of rho, so the exit distance is in
  // [25 - sqrt(2)/2, 25 + sqrt(2)/2] cells.
  const double cx = 30.5 * 0.05, cy = 30.5 * 0.05, R = 25 * 0.05;
  for (int k = 0; k < 360; ++k) {
    const double a = k * kPi / 180.0;
    const double dda = c.dda->cast(cx, cy, a), rm = c.march->cast(cx, cy, a);
    EXPECT_NEAR(dda, R, std::sqrt(0.5) * 0.05 + 1e-6) << k;
    EXPECT_NEAR(rm, dda, 0.5 * 0.05) << k;
  }
  // Axis directions: the last free centre is 25 cells out, so the wall face is at 25.5 cells.
  EXPECT_NEAR(c.dda->cast(cx, cy, 0.0f), 25.5 * 0.05, 1e-4);
  EXPECT_NEAR(c.dda->cast(cx, cy, kPi / 2), 25.5 * 0.05, 1e-4);
  EXPECT_NEAR(c.march->cast(cx, cy, kPi), 25.5 * 0.05, 0.5 * 0.05);
}

TEST(Raycast, CorridorUnknownCountsAsBlocked) {
  const Casters c = load("maps/corridor.yaml");
  // Free band y in [0.2, 1.0] (unknown above, occupied below); block at x in [4.0, 4.1].
  const double x = 1.23, y = 0.61;
  EXPECT_NEAR(c.dda->cast(x, y, kPi / 2), 1.0 - y, 1e-4);   // unknown wall
  EXPECT_NEAR(c.dda->cast(x, y, -kPi / 2), y - 0.2, 1e-4);  // occupied wall
  EXPECT_NEAR(c.dda->cast(x, y, 0.0f), 4.0 - x, 1e-4);      // block across the corridor
  EXPECT_NEAR(c.dda->cast(x, y, kPi), x - 0.05, 1e-4);      // column 0 occupied
  EXPECT_NEAR(c.march->cast(x, y, kPi / 2), 1.0 - y, 0.5 * 0.05);
  EXPECT_NEAR(c.march->cast(x, y, -kPi / 2), y - 0.2, 0.5 * 0.05);
  EXPECT_NEAR(c.march->cast(x, y, 0.0f), 4.0 - x, 0.5 * 0.05);
  EXPECT_NEAR(c.march->cast(x, y, kPi), x - 0.05, 0.5 * 0.05);
  // Beyond the block: x in [4.1, 5.95].
  EXPECT_NEAR(c.dda->cast(4.5, 0.5, 0.0f), 5.95 - 4.5, 1e-4);
  EXPECT_NEAR(c.dda->cast(4.5, 0.5, kPi), 0.4, 1e-4);
}

TEST(Raycast, RotatedOriginHonoured) {
  const Casters plain = load("maps/corridor.yaml");
  const Casters rot = load("maps/corridor_rotated.yaml");  // origin (2, -1, 0.5 rad)
  const double ox = 2.0, oy = -1.0, yaw = 0.5;
  f1ope::Rng rng(3);
  for (int i = 0; i < 500; ++i) {
    const double mx = rng.uniform(0.06, 5.9), my = rng.uniform(0.21, 0.99), a = rng.uniform(-kPi, kPi);
    const double wx = ox + std::cos(yaw) * mx - std::sin(yaw) * my, wy = oy + std::sin(yaw) * mx + std::cos(yaw) * my;
    const double want = brute_force(*rot.grid, wx, wy, a + yaw, 30.0, 0.01);
    const double p = plain.dda->cast(mx, my, a);
    EXPECT_NEAR(rot.dda->cast(wx, wy, a + yaw), p, 1e-3);
    EXPECT_NEAR(rot.dda->cast(wx, wy, a + yaw), want, 0.02 * 0.05 + 1e-6);
    EXPECT_NEAR(rot.march->cast(wx, wy, a + yaw), p, 0.5 * 0.05);
  }
  // Axis-aligned in the map frame = rotated by yaw in the world: block face at map x = 4.0.
  const double mx = 1.23, my = 0.61;
  const double wx = ox + std::cos(yaw) * mx - std::sin(yaw) * my, wy = oy + std::sin(yaw) * mx + std::cos(yaw) * my;
  EXPECT_NEAR(rot.dda->cast(wx, wy, yaw), 4.0 - mx, 1e-4);
  EXPECT_NEAR(rot.march->cast(wx, wy, yaw), 4.0 - mx, 0.5 * 0.05);
}

TEST(Raycast, OffMapIsBlockedAndStartsInsideWalls) {
  const Casters c = make(all_free(20, 10, 0.1), 30.0f);  // no walls at all: only the map edge
  EXPECT_NEAR(c.dda->cast(0.55, 0.45, 0.0f), 2.0 - 0.55, 1e-4);
  EXPECT_NEAR(c.march->cast(0.55, 0.45, 0.0f), 2.0 - 0.55, 0.05);
  EXPECT_NEAR(c.dda->cast(0.55, 0.45, -kPi / 2), 0.45, 1e-4);
  EXPECT_NEAR(c.march->cast(0.55, 0.45, -kPi / 2), 0.45, 0.05);
  EXPECT_NEAR(c.march->cast(0.55, 0.45, kPi * 0.75), std::sqrt(2.0) * 0.55, 0.05);
  EXPECT_EQ(c.dda->cast(-0.1f, 0.5f, 0.0f), 0.0f);   // start off the map
  EXPECT_EQ(c.march->cast(-0.1f, 0.5f, 0.0f), 0.0f);
  EXPECT_EQ(c.dda->cast(5.0f, 5.0f, 0.0f), 0.0f);
  EXPECT_EQ(c.march->cast(5.0f, 5.0f, 0.0f), 0.0f);
  const Casters box = load("maps/box.yaml");
  EXPECT_EQ(box.dda->cast(-0.95f, 0.0f, 0.0f), 0.0f);  // start in the wall ring
  EXPECT_EQ(box.march->cast(-0.95f, 0.0f, 0.0f), 0.0f);
}

TEST(Raycast, MaxRangeCap) {
  const Casters c = make(all_free(400, 50, 0.05), 5.0f);  // 20 m long, cap 5 m
  EXPECT_EQ(c.dda->cast(0.5, 1.25, 0.0f), 5.0f);
  EXPECT_EQ(c.march->cast(0.5, 1.25, 0.0f), 5.0f);
  EXPECT_NEAR(c.dda->cast(0.5, 1.25, kPi), 0.5, 1e-4);
  float out[2];
  const float ca[2] = {1.0f, -1.0f}, sa[2] = {0.0f, 0.0f};
  c.march->cast_fan(0.5f, 1.25f, 0.0f, ca, sa, 2, 3.0f, out);  // per-call cap min(3, 5)
  EXPECT_EQ(out[0], 3.0f);
  EXPECT_NEAR(out[1], 0.5, 0.025);
  c.dda->cast_fan(0.5f, 1.25f, 0.0f, ca, sa, 2, 30.0f, out);  // cap cannot exceed max range
  EXPECT_EQ(out[0], 5.0f);
}

TEST(Raycast, FanMatchesSingleRays) {
  const Casters c = load("maps/corridor.yaml");
  const int n = 37;  // not a multiple of the lane count: exercises the tail
  std::vector<float> ca(n), sa(n), dda(n), rm(n);
  for (int k = 0; k < n; ++k) {
    const double a = -2.0 + 0.11 * k;
    ca[static_cast<size_t>(k)] = static_cast<float>(std::cos(a));
    sa[static_cast<size_t>(k)] = static_cast<float>(std::sin(a));
  }
  const float x = 2.2f, y = 0.55f, th = 0.3f;
  c.dda->cast_fan(x, y, th, ca.data(), sa.data(), n, dda.data());
  c.march->cast_fan(x, y, th, ca.data(), sa.data(), n, rm.data());
  for (int k = 0; k < n; ++k) {
    const float a = th + static_cast<float>(-2.0 + 0.11 * k);
    EXPECT_NEAR(dda[static_cast<size_t>(k)], c.dda->cast(x, y, a), 1e-3) << k;
    EXPECT_NEAR(rm[static_cast<size_t>(k)], c.march->cast(x, y, a), 0.25 * 0.05) << k;
  }
}

TEST(Raycast, LabMapAgreesWithBruteForce) {
  F1OPE_REQUIRE_SHARED(yaml, "maps/Infsaal3/Infsaal3_map.yaml");
  const Casters c = make(load_occupancy_grid(yaml), 30.0f);
  const double res = c.res();
  f1ope::Rng rng(2024);
  int n = 0, dda_ok = 0, rm_ok = 0;
  while (n < 4000) {
    const double x = rng.uniform(0.0, 229 * res), y = rng.uniform(0.0, 173 * res), a = rng.uniform(-kPi, kPi);
    if (c.grid->blocked_world(x, y)) continue;
    const float fx = static_cast<float>(x), fy = static_cast<float>(y), fa = static_cast<float>(a);
    const double want = brute_force(*c.grid, fx, fy, fa, 30.0, 0.02);
    ++n;
    dda_ok += std::abs(c.dda->cast(fx, fy, fa) - want) <= res;
    rm_ok += std::abs(c.march->cast(fx, fy, fa) - want) <= res;
  }
  EXPECT_GE(dda_ok, static_cast<int>(std::ceil(0.999 * n))) << dda_ok << " / " << n;
  EXPECT_GE(rm_ok, static_cast<int>(std::ceil(0.999 * n))) << rm_ok << " / " << n;
  RecordProperty("dda_within_one_cell", dda_ok);
  RecordProperty("raymarch_within_one_cell", rm_ok);
}

TEST(Raycast, BadInput) {
  EXPECT_EQ(parse_caster_kind("bresenham"), CasterKind::kBresenham);
  EXPECT_EQ(parse_caster_kind("raymarch"), CasterKind::kRayMarch);
  EXPECT_STREQ(to_string(CasterKind::kRayMarch), "raymarch");
  EXPECT_THROW_MSG(parse_caster_kind("laser"), f1ope::ConfigError, "caster 'laser' is not one of");
  EXPECT_THROW_MSG(BresenhamCaster(nullptr, 10.0f), f1ope::ConfigError, "map.E302");
  EXPECT_THROW_MSG(RayMarchCaster(nullptr, 10.0f), f1ope::ConfigError, "map.E303");
  auto g = std::make_shared<const OccupancyGrid>(all_free(3, 3, 0.1));
  EXPECT_THROW_MSG(BresenhamCaster(g, 0.0f), f1ope::ConfigError, "max_range_m");
  auto d = std::make_shared<const DistanceField>(compute_distance_field(*g));
  EXPECT_THROW_MSG(RayMarchCaster(d, -1.0f), f1ope::ConfigError, "max_range_m");
  auto e = std::make_shared<const OccupancyGrid>();
  EXPECT_THROW_MSG(BresenhamCaster(e, 1.0f), f1ope::ConfigError, "empty or inconsistent");
}

TEST(Raycast, SimdFanBitIdenticalToScalarMarch) {
  // With theta = 0 and origin yaw = 0 the fan's direction is exactly (cos a, sin a) as cast()
  // computes it, so the 16-lane kernel must reproduce the scalar march bit for bit.
  F1OPE_REQUIRE_SHARED(yaml, "maps/Infsaal3/Infsaal3_map.yaml");
  const Casters c = make(load_occupancy_grid(yaml), 30.0f);
  f1ope::Rng rng(5);
  std::vector<float> ang(100), ca(100), sa(100), out(100);
  for (int i = 0; i < 50; ++i) {
    const float x = static_cast<float>(rng.uniform(0.5, 11.0)), y = static_cast<float>(rng.uniform(0.5, 8.0));
    for (size_t k = 0; k < 100; ++k) {
      ang[k] = static_cast<float>(rng.uniform(-kPi, kPi));
      ca[k] = static_cast<float>(std::cos(static_cast<double>(ang[k])));
      sa[k] = static_cast<float>(std::sin(static_cast<double>(ang[k])));
    }
    c.march->cast_fan(x, y, 0.0f, ca.data(), sa.data(), 100, out.data());
    for (size_t k = 0; k < 100; ++k) ASSERT_EQ(c.march->cast(x, y, ang[k]), out[k]) << i << "," << k;
  }
}
