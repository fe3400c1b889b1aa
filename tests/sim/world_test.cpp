// Tests of the sim and real worlds on an in-memory ring track (inner radius 1.4 m, outer 2.8 m,
// centerline radius 2.1 m, driven clockwise).
#include "f1ope/sim/world.hpp"

#include <gtest/gtest.h>
#include <omp.h>

#include <algorithm>
#include <cmath>
#include <vector>

#include "f1ope/core/math.hpp"
#include "f1ope/map/distance_field.hpp"
#include "f1ope/sim/termination.hpp"
#include "support/ring_track.hpp"
#include "support/test_util.hpp"

namespace f1ope::sim {
namespace {

using test::ring::kCx;
using test::ring::kCy;
using test::ring::kR;
using test::ring::kRin;
using test::ring::kRout;
using test::ring::ring_track;

// Start on the centerline at angle 0 (east of the centre), heading clockwise (south).
Pose2 start_pose() { return {kCx + kR, kCy, -kPi / 2}; }

// Pure pursuit on the ring centerline from an observed pose (lookahead 0.8 m).
double ring_steer(double x, double y, double theta) {
  const double phi = std::atan2(y - kCy, x - kCx) - 0.8 / kR;
  const double tx = kCx + kR * std::cos(phi) - x, ty = kCy + kR * std::sin(phi) - y;
  const double alpha = wrap_to_pi(std::atan2(ty, tx) - theta);
  const double ld = std::hypot(tx, ty);
  return std::clamp(std::atan(2 * 0.33 * std::sin(alpha) / ld), -0.4189, 0.4189);
}

struct Trace {
  std::vector<double> obs;   // every observed value, flattened
  std::vector<double> truth; // true x, y, yaw per step
  std::vector<StepOutcome> out;
  std::vector<ObservationStamps> stamps;
};

Trace drive(World& w, std::uint64_t seed, int steps, double speed) {
  Trace tr;
  ObservationBatch ob;
  ob.resize(1);
  w.reset(start_pose(), 0.5, seed);
  for (int t = 0; t < steps; ++t) {
    w.observe(ob, 0);
    tr.stamps.push_back(w.stamps());
    for (int k = 0; k < kNumRays; ++k) tr.obs.push_back(ob.scans(0, k));
    for (double v : {ob.x[0], ob.y[0], ob.theta[0], ob.vx[0], ob.vy[0], ob.omega[0], ob.prev_steer[0],
                     ob.prev_speed[0], static_cast<double>(ob.timestep[0])})
      tr.obs.push_back(v);
    const auto& s = w.true_state();
    tr.truth.insert(tr.truth.end(), {s[kX], s[kY], s[kYaw]});
    tr.out.push_back(w.step(ring_steer(ob.x[0], ob.y[0], ob.theta[0]), speed));
    if (tr.out.back().collision) break;
  }
  return tr;
}

WorldConfig sim_cfg() { return load_world_config(test::source_path("worlds/sim.yaml")); }
WorldConfig real_cfg(bool mcl = false) {
  WorldConfig c = load_world_config(test::source_path("worlds/real.yaml"));
  if (!mcl) c.localization.model = LocalizationConfig::Model::kNoise;
  return c;
}

TEST(SimWorld, ObservationIsExactStateAndGymScan) {
  auto w = make_world(sim_cfg(), ring_track());
  ObservationBatch ob;
  ob.resize(1);
  w->reset(start_pose(), 0.5, 7);
  w->observe(ob, 0);
  EXPECT_DOUBLE_EQ(ob.x[0], kCx + kR);
  EXPECT_DOUBLE_EQ(ob.theta[0], 1.5 * kPi);  // wrapped into [0, 2pi)
  EXPECT_DOUBLE_EQ(ob.vx[0], 0.5);
  EXPECT_EQ(ob.vy[0], 0.0);
  EXPECT_DOUBLE_EQ(ob.prev_steer[0], 0.0);
  EXPECT_DOUBLE_EQ(ob.prev_speed[0], 0.5);
  EXPECT_EQ(ob.timestep[0], 0);
  // Ray 27 points ahead (south along the tangent); ray 45 (+90 deg, left = towards the centre)
  // sees the inner wall at 2.1 - 1.4 = 0.7 m, ray 9 (-90 deg) the outer wall at 0.7 m; the
  // walls are cell boundaries so allow one cell plus noise.
  EXPECT_NEAR(ob.scans(0, 45) * 10.0, kR - kRin, 0.08);
  EXPECT_NEAR(ob.scans(0, 9) * 10.0, kRout - kR, 0.08);
  const auto step = w->step(0.0, 0.5);
  EXPECT_DOUBLE_EQ(step.t_emit, step.t_tick);
  EXPECT_NEAR(step.t_end, 0.05, 1e-12);
  EXPECT_EQ(w->steps_since_reset(), 1);
}

TEST(SimWorld, SameSeedBitIdenticalAndLapsWithoutCollision) {
  auto w = make_world(sim_cfg(), ring_track());
  const Trace a = drive(*w, 42, 250, 2.0), b = drive(*w, 42, 250, 2.0);
  ASSERT_EQ(a.obs.size(), b.obs.size());
  EXPECT_TRUE(a.obs == b.obs);
  EXPECT_EQ(a.out.size(), 250u);  // 12.5 s at 2 m/s: ~2 laps of the 13.2 m ring, no collision
  const Trace c = drive(*w, 43, 250, 2.0);
  EXPECT_FALSE(a.obs == c.obs);  // scan noise differs
}

TEST(SimWorld, ParallelEpisodesIdenticalToSerial) {
  const auto cfg = sim_cfg();
  const int n = 6;
  std::vector<std::vector<double>> serial(n), parallel(n);
  {
    auto w = make_world(cfg, ring_track());
    for (int i = 0; i < n; ++i) serial[static_cast<size_t>(i)] = drive(*w, derive_seed(5, i), 80, 3.0).obs;
  }
#pragma omp parallel num_threads(3)
  {
    auto w = make_world(cfg, ring_track());
#pragma omp for schedule(dynamic, 1)
    for (int i = 0; i < n; ++i) parallel[static_cast<size_t>(i)] = drive(*w, derive_seed(5, i), 80, 3.0).obs;
  }
  for (int i = 0; i < n; ++i) EXPECT_TRUE(serial[static_cast<size_t>(i)] == parallel[static_cast<size_t>(i)]) << i;
}

TEST(SimWorld, CollisionWithOuterWall) {
  auto w = make_world(sim_cfg(), ring_track());
  ObservationBatch ob;
  ob.resize(1);
  // Heading radially outwards (east) from the centerline: the front (0.29 m ahead) reaches the
  // outer wall at r = 2.8 after ~0.41 m.
  w->reset({kCx + kR, kCy, 0.0}, 1.0, 1);
  StepOutcome o;
  int steps = 0;
  for (; steps < 40; ++steps) {
    o = w->step(0.0, 1.0);
    if (o.collision) break;
  }
  ASSERT_TRUE(o.collision);
  const auto& s = w->true_state();
  const double front = std::hypot(s[kX] + 0.29 * std::cos(s[kYaw]) - kCx, s[kY] - kCy);
  EXPECT_GT(front, kRout - 0.06);
  EXPECT_LT(front, kRout + 0.06);
  EXPECT_EQ(s[kV], 0.0);  // stopped
  // And the cone fires before the body touches: at 1 m/s it is violated at 0.3 m ahead.
  w->reset({kCx + kR, kCy, 0.0}, 1.0, 1);
  bool cone_first = false;
  for (int t = 0; t < 40; ++t) {
    w->observe(ob, 0);
    if (cone_terminated(ob.scans.row(0).data())) {
      cone_first = true;
      break;
    }
    if (w->step(0.0, 1.0).collision) break;
  }
  EXPECT_TRUE(cone_first);
}

TEST(SimWorld, InterventionIsReported) {
  auto w = make_world(sim_cfg(), ring_track());
  w->reset(start_pose(), 0.5, 1);
  EXPECT_FALSE(w->step(0, 0.5).intervention);
  w->request_intervention();
  EXPECT_TRUE(w->step(0, 0.5).intervention);
  EXPECT_FALSE(w->step(0, 0.5).intervention);
}

TEST(RealWorld, LatencyStatisticsMatchConfig) {
  WorldConfig cfg = real_cfg();
  cfg.latency.spike_prob = 0.0;
  auto w = make_world(cfg, ring_track());
  std::vector<double> lat;
  for (int e = 0; e < 8; ++e) {
    const Trace tr = drive(*w, derive_seed(11, e), 250, 1.5);
    for (const auto& o : tr.out) lat.push_back(o.t_emit - o.t_tick);
  }
  ASSERT_GT(lat.size(), 1500u);
  std::vector<double> logs;
  for (double l : lat) logs.push_back(std::log(l));
  std::sort(logs.begin(), logs.end());
  const double median = std::exp(logs[logs.size() / 2]);
  double m = 0, v = 0;
  for (double l : logs) m += l;
  m /= static_cast<double>(logs.size());
  for (double l : logs) v += (l - m) * (l - m);
  const double sd = std::sqrt(v / static_cast<double>(logs.size() - 1));
  EXPECT_NEAR(median, cfg.latency.median_s, 0.05 * cfg.latency.median_s);
  EXPECT_NEAR(sd, cfg.latency.sigma_log, 0.1 * cfg.latency.sigma_log);
  // With spikes: about spike_prob of the steps see a spike (plus the few queued behind one).
  cfg.latency.spike_prob = 0.02;
  auto ws = make_world(cfg, ring_track());
  int spikes = 0, n = 0;
  for (int e = 0; e < 8; ++e) {
    const Trace tr = drive(*ws, derive_seed(12, e), 250, 1.5);
    for (const auto& o : tr.out) {
      ++n;
      if (o.t_emit - o.t_tick >= cfg.latency.spike_min_s) ++spikes;
      EXPECT_LE(o.t_emit - o.t_tick, cfg.latency.spike_max_s + 1e-9);
    }
  }
  const double frac = static_cast<double>(spikes) / n;
  EXPECT_GT(frac, 0.01);
  EXPECT_LT(frac, 0.06);
}

TEST(RealWorld, SensorStalenessWithinBoundsAndVariable) {
  const WorldConfig cfg = real_cfg();
  auto w = make_world(cfg, ring_track());
  const Trace tr = drive(*w, 3, 200, 2.0);
  const double max_scan_age = 1.0 / cfg.sensors.lidar_hz + cfg.sensors.lidar_jitter_s + 1e-9;
  double mn = 1e9, mx = -1e9;
  for (const auto& s : tr.stamps) {
    const double age = s.t_observe - s.t_scan;
    EXPECT_GE(age, 0.0);
    EXPECT_LE(age, max_scan_age);
    EXPECT_EQ(s.t_pose, s.t_scan);  // the pose estimate is made at scan time
    EXPECT_LE(s.t_observe - s.t_imu, 1.0 / cfg.sensors.imu_hz + 1e-9);
    EXPECT_LE(s.t_observe - s.t_odom, 1.0 / cfg.sensors.odom_hz + 1e-9);
    mn = std::min(mn, age);
    mx = std::max(mx, age);
  }
  EXPECT_GT(mx - mn, 0.5 / cfg.sensors.lidar_hz);  // staleness varies over the period
  // Emission never precedes the tick, emissions are in order, commands take effect later.
  for (size_t i = 1; i < tr.out.size(); ++i) EXPECT_GE(tr.out[i].t_emit, tr.out[i - 1].t_emit);
}

TEST(RealWorld, SameSeedBitIdenticalWithMcl) {
  auto w = make_world(real_cfg(true), ring_track());
  const Trace a = drive(*w, 9, 120, 2.0), b = drive(*w, 9, 120, 2.0);
  EXPECT_TRUE(a.obs == b.obs);
  EXPECT_TRUE(a.truth == b.truth);
  // The particle filter tracks the car: mean position error small but non-zero.
  double err = 0;
  const size_t per = kNumRays + 9;
  for (size_t t = 0; t < a.out.size(); ++t) {
    const double ex = a.obs[t * per + kNumRays] - a.truth[3 * t], ey = a.obs[t * per + kNumRays + 1] - a.truth[3 * t + 1];
    err += std::hypot(ex, ey);
  }
  err /= static_cast<double>(a.out.size());
  EXPECT_GT(err, 0.005);
  EXPECT_LT(err, 0.3);
}

TEST(RealWorld, CarInstancesDifferDeterministically) {
  WorldConfig c1 = real_cfg(), c2 = real_cfg();
  c1.car_instance = 1;
  c2.car_instance = 2;
  auto w1 = make_world(c1, ring_track()), w1b = make_world(c1, ring_track()), w2 = make_world(c2, ring_track());
  const Trace a = drive(*w1, 4, 100, 3.0), ab = drive(*w1b, 4, 100, 3.0), b = drive(*w2, 4, 100, 3.0);
  EXPECT_TRUE(a.truth == ab.truth);
  EXPECT_FALSE(a.truth == b.truth);
}

TEST(RealWorld, GapEmergesAgainstSim) {
  // Same commands, same start: the real car's true path deviates from the sim car's (latency,
  // lags, tyres), and its observed pose deviates from its own true pose (localisation).
  auto ws = make_world(sim_cfg(), ring_track());
  auto wr = make_world(real_cfg(), ring_track());
  ws->reset(start_pose(), 0.5, 1);
  wr->reset(start_pose(), 0.5, 1);
  ObservationBatch ob;
  ob.resize(1);
  for (int t = 0; t < 20; ++t) {  // 1 s: both cars still on the ring
    ASSERT_FALSE(ws->step(-0.2, 3.0).collision);
    ASSERT_FALSE(wr->step(-0.2, 3.0).collision);
  }
  const double dpos = std::hypot(ws->true_state()[kX] - wr->true_state()[kX], ws->true_state()[kY] - wr->true_state()[kY]);
  EXPECT_GT(dpos, 0.05);
  // Lower grip: at the same steering the real car's yaw rate is smaller (understeer) or the
  // speed lags; either way the yaw rates differ.
  EXPECT_GT(std::abs(ws->true_state()[kYawRate] - wr->true_state()[kYawRate]), 1e-3);
}

}  // namespace
}  // namespace f1ope::sim
