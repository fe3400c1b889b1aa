// lidar: beam convention, batch scans vs analytic box distances, determinism across thread
// counts, seeded noise, thesis preprocessing (Table 3.1) and the 54-ray fast path.
#include "f1ope/map/lidar.hpp"

#include <gtest/gtest.h>
#include <omp.h>

#include <cmath>
#include <memory>

#include "f1ope/core/error.hpp"
#include "f1ope/core/rng.hpp"
#include "f1ope/map/distance_field.hpp"
#include "f1ope/map/map_io.hpp"
#include "support/test_util.hpp"

using namespace f1ope::map;
using f1ope::PosesX;
using f1ope::RangesXf;

namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kDeg = kPi / 180.0;

std::shared_ptr<const OccupancyGrid> box_grid() {
  return std::make_shared<const OccupancyGrid>(load_occupancy_grid(f1ope::test::test_data_path("maps/box.yaml")));
}

// Box fixture free rectangle in world coordinates: x in [-0.9, 2.9], y in [-0.4, 2.4].
double box_exit(double x, double y, double a) {
  const double c = std::cos(a), s = std::sin(a);
  double t = 1e300;
  if (c > 1e-12) t = std::min(t, (2.9 - x) / c);
  if (c < -1e-12) t = std::min(t, (-0.9 - x) / c);
  if (s > 1e-12) t = std::min(t, (2.4 - y) / s);
  if (s < -1e-12) t = std::min(t, (-0.4 - y) / s);
  return t;
}

PosesX random_box_poses(int n, std::uint64_t seed) {
  PosesX p(n, 3);
  f1ope::Rng rng(seed);
  for (int i = 0; i < n; ++i) p.row(i) << rng.uniform(-0.8, 2.8), rng.uniform(-0.3, 2.3), rng.uniform(0.0, 2 * kPi);
  return p;
}

// Plain loops (Eigen's float reductions trip a GCC 12 -Wmaybe-uninitialized false positive).
template <typename M>
float min_of(const M& m) {
  float v = m(0, 0);
  for (Eigen::Index i = 0; i < m.rows(); ++i)
    for (Eigen::Index j = 0; j < m.cols(); ++j) v = std::min(v, static_cast<float>(m(i, j)));
  return v;
}

}  // namespace

TEST(Lidar, DefaultConfigIsTheCarsHokuyo) {
  const LidarConfig cfg;
  EXPECT_EQ(cfg.num_beams, 1080);
  EXPECT_NEAR(cfg.beam_angle(0), -135.0 * kDeg, 1e-12);
  EXPECT_NEAR(cfg.beam_angle(540), 0.0, 1e-12);
  EXPECT_NEAR(cfg.beam_angle(1079), 134.75 * kDeg, 1e-12);
  EXPECT_DOUBLE_EQ(cfg.max_range_m, 30.0);
  std::string err;
  EXPECT_TRUE(cfg.validate(&err)) << err;
}

TEST(Lidar, ConfigValidationNamesTheField) {
  struct Case {
    LidarConfig cfg;
    const char* field;
  };
  LidarConfig a, b, c, d, e;
  a.num_beams = 0;
  b.max_range_m = 0.0;
  c.range_noise_std_m = -0.1;
  d.angle_increment_rad = -0.01;
  e.angle_min_rad = std::nan("");
  const Case cases[] = {{a, "num_beams"}, {b, "max_range_m"}, {c, "range_noise_std_m"},
                        {d, "angle_increment_rad"}, {e, "angle_min_rad"}};
  auto grid = box_grid();
  for (const Case& k : cases) {
    std::string err;
    EXPECT_FALSE(k.cfg.validate(&err));
    EXPECT_NE(err.find(k.field), std::string::npos) << err;
    EXPECT_THROW_MSG(Lidar(k.cfg, grid, nullptr), f1ope::ConfigError, std::string("map.E401"));
    EXPECT_THROW_MSG(Lidar(k.cfg, grid, nullptr), f1ope::ConfigError, k.field);
  }
  EXPECT_THROW_MSG(Lidar(LidarConfig{}, nullptr, nullptr, CasterKind::kBresenham), f1ope::ConfigError, "map.E402");
  EXPECT_THROW_MSG(Lidar(LidarConfig{}, nullptr, nullptr, CasterKind::kRayMarch), f1ope::ConfigError, "map.E402");
}

TEST(Lidar, ScanMatchesAnalyticBoxForBothCasters) {
  auto grid = box_grid();
  const PosesX poses = random_box_poses(20, 5);
  for (CasterKind kind : {CasterKind::kBresenham, CasterKind::kRayMarch}) {
    const Lidar lidar(LidarConfig{}, grid, nullptr, kind);
    EXPECT_EQ(lidar.caster_kind(), kind);
    RangesXf out(20, 1080), copied(20, 1080);
    lidar.scan(poses, out);
    const Lidar copy = lidar;  // copies share the immutable caster
    copy.scan(poses, copied);
    EXPECT_TRUE(copied == out);
    for (int i = 0; i < 20; ++i)
      for (int b = 0; b < 1080; b += 7) {
        // Beam b at world heading theta - 135 deg + 0.25 deg * b.
        const double want = box_exit(poses(i, 0), poses(i, 1), poses(i, 2) + (-135.0 + 0.25 * b) * kDeg);
        ASSERT_NEAR(out(i, b), want, kind == CasterKind::kBresenham ? 1e-3 : 0.5 * 0.1)
            << to_string(kind) << " pose " << i << " beam " << b;
      }
  }
}

TEST(Lidar, ScanAnglesAndMaxRange) {
  auto grid = box_grid();
  LidarConfig cfg;
  cfg.max_range_m = 1.0;
  const Lidar lidar(cfg, grid, nullptr, CasterKind::kBresenham);
  PosesX pose(1, 3);
  pose << 0.95, 1.05, kPi / 2;  // facing +y
  Eigen::VectorXf angles(3);
  angles << 0.0f, static_cast<float>(-kPi / 2), static_cast<float>(kPi / 2);  // ahead, right, left
  RangesXf out(1, 3);
  lidar.scan_angles(pose, angles, out);
  EXPECT_NEAR(out(0, 0), 1.0, 1e-6);         // 1.35 m to the +y wall, capped at 1 m
  EXPECT_NEAR(out(0, 1), 1.0, 1e-6);         // right = +x: 1.95 m, capped
  EXPECT_NEAR(out(0, 2), 0.95 + 0.9 > 1.0 ? 1.0 : 1.85, 1e-6);
  pose << 0.95, 1.05, 0.0;
  lidar.scan_angles(pose, angles, out);
  EXPECT_NEAR(out(0, 1), 1.05 + 0.4 > 1.0 ? 1.0 : 1.45, 1e-6);
  PosesX near_wall(1, 3);
  near_wall << 2.55, 1.05, 0.0;
  lidar.scan_angles(near_wall, angles, out);
  EXPECT_NEAR(out(0, 0), 0.35, 1e-4);
}

TEST(Lidar, ShapeErrors) {
  const Lidar lidar(LidarConfig{}, box_grid(), nullptr);
  const PosesX poses = random_box_poses(3, 1);
  RangesXf wrong_rows(2, 1080), wrong_cols(3, 54);
  EXPECT_THROW_MSG(lidar.scan(poses, wrong_rows), f1ope::ShapeError, "expected 3, got 2");
  EXPECT_THROW_MSG(lidar.scan(poses, wrong_cols), f1ope::ShapeError, "num_beams");
  EXPECT_THROW_MSG(lidar.scan_noisy(poses, 1, wrong_cols), f1ope::ShapeError, "num_beams");
  Eigen::VectorXf angles(5);
  angles.setZero();
  EXPECT_THROW_MSG(lidar.scan_angles(poses, angles, wrong_cols), f1ope::ShapeError, "angles");
  EXPECT_THROW_MSG(cast_preprocessed(lidar, poses, wrong_rows), f1ope::ShapeError, "cast_preprocessed");
  RangesXf short_scan(2, 1060);
  EXPECT_THROW_MSG(preprocess_scans(short_scan), f1ope::ShapeError, "need at least 1061 beams");
}

TEST(Lidar, BitIdenticalForAnyThreadCount) {
  F1OPE_REQUIRE_SHARED(yaml, "maps/Infsaal3/Infsaal3_map.yaml");
  auto grid = std::make_shared<const OccupancyGrid>(load_occupancy_grid(yaml));
  auto dist = std::make_shared<const DistanceField>(compute_distance_field(*grid));
  PosesX poses(64, 3);
  f1ope::Rng rng(9);
  for (int i = 0; i < 64; ++i) poses.row(i) << rng.uniform(0, 11.4), rng.uniform(0, 8.6), rng.uniform(-kPi, kPi);
  LidarConfig cfg;
  cfg.range_noise_std_m = 0.05;
  for (CasterKind kind : {CasterKind::kRayMarch, CasterKind::kBresenham}) {
    const Lidar lidar(cfg, grid, dist, kind);
    RangesXf a(64, 1080), b(64, 1080), na(64, 1080), nb(64, 1080), pa(64, 54), pb(64, 54);
    const int saved = omp_get_max_threads();
    omp_set_num_threads(1);
    lidar.scan(poses, a);
    lidar.scan_noisy(poses, 77, na);
    cast_preprocessed(lidar, poses, pa);
    omp_set_num_threads(3);
    lidar.scan(poses, b);
    lidar.scan_noisy(poses, 77, nb);
    cast_preprocessed(lidar, poses, pb);
    omp_set_num_threads(saved);
    EXPECT_TRUE(a == b) << to_string(kind);
    EXPECT_TRUE(na == nb) << to_string(kind);
    EXPECT_TRUE(pa == pb) << to_string(kind);
    // A single-pose call gives the same row as the batch.
    RangesXf one(1, 1080);
    lidar.scan(poses.row(17), one);
    EXPECT_TRUE(one.row(0) == a.row(17));
  }
}

TEST(Lidar, NoiseIsSeededPerPoseAndClipped) {
  auto grid = box_grid();
  LidarConfig cfg;
  cfg.range_noise_std_m = 0.2;
  cfg.max_range_m = 2.0;
  const Lidar lidar(cfg, grid, nullptr, CasterKind::kBresenham);
  const PosesX poses = random_box_poses(8, 2);
  RangesXf clean(8, 1080), noisy(8, 1080), again(8, 1080), other(8, 1080);
  lidar.scan(poses, clean);
  lidar.scan_noisy(poses, 123, noisy);
  lidar.scan_noisy(poses, 123, again);
  lidar.scan_noisy(poses, 124, other);
  EXPECT_TRUE(noisy == again);
  EXPECT_FALSE(noisy == other);
  // Golden: pose i draws normals from Rng(derive_seed(123, i)) in beam order.
  for (int i = 0; i < 8; ++i) {
    f1ope::Rng rng(f1ope::derive_seed(123, static_cast<std::uint64_t>(i)));
    for (int b = 0; b < 1080; ++b) {
      const double want = std::min(2.0, std::max(0.0, clean(i, b) + 0.2 * rng.normal()));
      ASSERT_NEAR(noisy(i, b), want, 1e-6) << i << "," << b;
      ASSERT_GE(noisy(i, b), 0.0f);
      ASSERT_LE(noisy(i, b), 2.0f);
    }
  }
  // Zero noise std: scan_noisy == scan.
  const Lidar quiet(LidarConfig{}, grid, nullptr, CasterKind::kBresenham);
  RangesXf q1(8, 1080), q2(8, 1080);
  quiet.scan(poses, q1);
  quiet.scan_noisy(poses, 5, q2);
  EXPECT_TRUE(q1 == q2);
}

TEST(Lidar, NoiseStatistics) {
  // Wide open map (max range never reached off the map edge for these poses), sigma 0.1 m.
  OccupancyGrid g;
  g.geometry.width = 400;
  g.geometry.height = 400;
  g.geometry.resolution = 0.05;
  g.cells.assign(400 * 400, Occupancy::kFree);
  LidarConfig cfg;
  cfg.range_noise_std_m = 0.1;
  const Lidar lidar(cfg, std::make_shared<const OccupancyGrid>(std::move(g)), nullptr);
  PosesX poses(50, 3);
  for (int i = 0; i < 50; ++i) poses.row(i) << 10.0, 10.0, 0.1 * i;
  RangesXf clean(50, 1080), noisy(50, 1080);
  lidar.scan(poses, clean);
  lidar.scan_noisy(poses, 99, noisy);
  double sum = 0.0, sum2 = 0.0;
  for (int i = 0; i < 50; ++i)
    for (int b = 0; b < 1080; ++b) {
      const double d = static_cast<double>(noisy(i, b)) - clean(i, b);
      sum += d;
      sum2 += d * d;
    }
  const double mean = sum / 54000.0, var = sum2 / 54000.0 - mean * mean;
  EXPECT_NEAR(mean, 0.0, 0.002);           // 54000 samples: se 0.0004
  EXPECT_NEAR(std::sqrt(var), 0.1, 0.002);
}

TEST(Lidar, PreprocessScansKeepsEvery20thBeam) {
  RangesXf r(2, 1080);
  for (int b = 0; b < 1080; ++b) {
    r(0, b) = 0.01f * static_cast<float>(b);  // beam 20k -> 0.2k m
    r(1, b) = 30.0f - 0.02f * static_cast<float>(b);
  }
  const auto p = preprocess_scans(r);
  ASSERT_EQ(p.rows(), 2);
  ASSERT_EQ(p.cols(), 54);
  for (int k = 0; k < 54; ++k) {
    EXPECT_NEAR(p(0, k), std::min(0.2 * k, 10.0) / 10.0, 1e-6) << k;
    EXPECT_NEAR(p(1, k), std::min(30.0 - 0.4 * k, 10.0) / 10.0, 1e-6) << k;
  }
  RangesXf neg(1, 1081);
  neg.setConstant(-1.0f);
  EXPECT_EQ(min_of(preprocess_scans(neg)), 0.0f);  // clipped at 0, 1081-beam scans accepted
  const Eigen::VectorXf a = preprocessed_ray_angles();
  ASSERT_EQ(a.size(), 54);
  EXPECT_NEAR(a[0], -135.0 * kDeg, 1e-6);
  EXPECT_NEAR(a[27], 0.0, 1e-6);
  EXPECT_NEAR(a[53], 130.0 * kDeg, 1e-6);
  const LidarConfig cfg;
  for (int k = 0; k < 54; ++k) EXPECT_NEAR(a[k], cfg.beam_angle(20 * k), 1e-6);
}

TEST(Lidar, FastPathMatchesPreprocessedFullScan) {
  auto grid = box_grid();
  const PosesX poses = random_box_poses(30, 8);
  for (CasterKind kind : {CasterKind::kBresenham, CasterKind::kRayMarch}) {
    const Lidar lidar(LidarConfig{}, grid, nullptr, kind);
    RangesXf full(30, 1080), fast(30, 54);
    lidar.scan(poses, full);
    cast_preprocessed(lidar, poses, fast);
    const auto slow = preprocess_scans(full);
    for (int i = 0; i < 30; ++i)
      for (int k = 0; k < 54; ++k) {
        ASSERT_NEAR(fast(i, k), slow(i, k), 1e-5f) << to_string(kind) << " " << i << "," << k;
        ASSERT_GE(fast(i, k), 0.0f);
        ASSERT_LE(fast(i, k), 1.0f);
      }
  }
  // A gym-style config (1080 beams over 4.7 rad from -2.35 rad, thesis_code_differences.md §2.2): the fast
  // path keeps that config's beams 20k, i.e. angle -2.35 + 20k * 4.7 / 1079.
  LidarConfig gym;
  gym.angle_min_rad = -2.35;
  gym.angle_increment_rad = 4.7 / 1079.0;
  const Lidar gl(gym, grid, nullptr, CasterKind::kBresenham);
  RangesXf gfast(30, 54);
  cast_preprocessed(gl, poses, gfast);
  for (int i = 0; i < 30; ++i)
    for (int k = 0; k < 54; ++k) {
      const double a = poses(i, 2) - 2.35 + 20.0 * k * 4.7 / 1079.0;
      ASSERT_NEAR(gfast(i, k), std::min(box_exit(poses(i, 0), poses(i, 1), a), 10.0) / 10.0, 1e-4) << i << "," << k;
    }
  LidarConfig few;
  few.num_beams = 1000;
  const Lidar fl(few, grid, nullptr);
  EXPECT_THROW_MSG(cast_preprocessed(fl, poses, gfast), f1ope::ConfigError, "map.E404");

  // Cap at 10 m: a long corridor-free map gives exactly 1.0.
  OccupancyGrid g;
  g.geometry.width = 600;
  g.geometry.height = 600;
  g.geometry.resolution = 0.05;
  g.cells.assign(600 * 600, Occupancy::kFree);
  const Lidar open(LidarConfig{}, std::make_shared<const OccupancyGrid>(std::move(g)), nullptr);
  PosesX centre(1, 3);
  centre << 15.0, 15.0, 0.0;
  RangesXf out(1, 54);
  cast_preprocessed(open, centre, out);
  EXPECT_EQ(min_of(out), 1.0f);
}
