// Pure Pursuit on hand-made straight and circular racelines; exact nearest-point lookup against
// brute force; per-sample lookahead in batches (the dev-HEAD defect must not exist).
#include "f1ope/agents/pure_pursuit.hpp"

#include <gtest/gtest.h>
#include <omp.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <sstream>

#include "f1ope/core/error.hpp"
#include "f1ope/core/math.hpp"
#include "f1ope/core/rng.hpp"
#include "support/test_util.hpp"

namespace {

using f1ope::agents::PurePursuit;
using f1ope::agents::PurePursuitParams;
using f1ope::agents::RacelineIndex;

f1ope::map::Raceline straight_line() {
  f1ope::map::Raceline r;
  r.name = "straight";
  const int n = 2001;
  r.x.resize(n);
  r.y.resize(n);
  r.v.resize(n);
  for (int i = 0; i < n; ++i) {
    r.x[i] = i * 0.01;
    r.y[i] = 0.0;
    r.v[i] = 2.0 + 0.001 * i;
  }
  return r;
}

// Clockwise circle of radius R around the origin starting at (R, 0).
f1ope::map::Raceline circle(double radius, int n, double v = 3.0) {
  f1ope::map::Raceline r;
  r.name = "circle";
  r.x.resize(n);
  r.y.resize(n);
  r.v = Eigen::VectorXd::Constant(n, v);
  for (int i = 0; i < n; ++i) {
    const double phi = -2.0 * M_PI * i / n;
    r.x[i] = radius * std::cos(phi);
    r.y[i] = radius * std::sin(phi);
  }
  return r;
}

PurePursuitParams pp_params(double scale, double lookahead) {
  PurePursuitParams p;
  p.speed_scale = scale;
  p.lookahead_m = lookahead;
  return p;
}

TEST(PurePursuit, StraightLineKnownAlphaAndSteer) {
  const auto line = straight_line();
  const PurePursuit pp(pp_params(0.6, 1.0), line);
  const double x = 5.003, y = 0.2;
  const auto t = pp.target(x, y, 0.0);
  EXPECT_EQ(t.closest, 500);  // x = 5.00 is 0.003 away in x, 5.01 is 0.007
  // First point with distance > 1: (x_j - 5.003)^2 + 0.04 > 1  <=>  x_j > 5.98280 -> x = 5.99.
  EXPECT_EQ(t.lookahead, 599);
  const double alpha = std::atan2(-0.2, line.x[599] - 5.003);
  EXPECT_NEAR(t.alpha, alpha, 1e-12);
  EXPECT_NEAR(t.steer, std::atan(2.0 * 0.3 * std::sin(alpha) / 1.0), 1e-12);
  EXPECT_NEAR(t.speed, (2.0 + 0.001 * 500) * 0.6, 1e-12);  // speed of the CLOSEST point
  // Heading +90 deg (facing +y): the target ahead on the line is to the right, alpha = -(pi/2 - atan2(0.2, dx)).
  const auto t2 = pp.target(x, y, M_PI / 2);
  EXPECT_NEAR(t2.alpha, std::atan2(-(line.x[599] - 5.003), -0.2), 1e-12);
  // Lookahead distance L enters Eq. 3.7 (not the actual point distance).
  const PurePursuit pp2(pp_params(1.0, 0.5), line);
  const auto t3 = pp2.target(x, y, 0.0);
  // (x_j - 5.003)^2 > 0.25 - 0.04 = 0.21 -> x_j > 5.46126 -> x = 5.47.
  EXPECT_EQ(t3.lookahead, 547);
  const double alpha3 = std::atan2(-0.2, line.x[547] - 5.003);
  EXPECT_NEAR(t3.steer, std::atan(2.0 * 0.3 * std::sin(alpha3) / 0.5), 1e-12);
}

TEST(PurePursuit, CircleSteersOnTheArc) {
  const double radius = 2.0;
  const int n = 1257;  // ~0.01 m spacing
  const auto c = circle(radius, n);
  const PurePursuit pp(pp_params(0.5, 1.0), c);
  // Car on the circle at (R, 0), heading along the clockwise tangent (-y): theta = 3 pi / 2.
  const auto t = pp.target(radius, 0.0, 1.5 * M_PI);
  EXPECT_EQ(t.closest, 0);
  // Chord to point j: 2 R sin(pi j / n) > 1 -> j > n asin(1/4) / pi = 101.1 -> j = 102.
  EXPECT_EQ(t.lookahead, 102);
  // Tangent-chord angle: the point is pi j / n to the right.
  EXPECT_NEAR(t.alpha, -M_PI * 102 / n, 1e-12);
  EXPECT_NEAR(t.steer, std::atan(2.0 * 0.3 * std::sin(-M_PI * 102 / n) / 1.0), 1e-12);
  // ... which is the steering of the circle's curvature, atan(l_wb / R), up to the discretisation.
  EXPECT_NEAR(t.steer, -std::atan(0.3 / radius), 2e-3);
  EXPECT_NEAR(t.speed, 1.5, 1e-12);
  // Stateless: the same pose gives the same answer from any point of the lap.
  const int k = 700;
  const double phi = -2.0 * M_PI * k / n;
  const auto tk = pp.target(radius * std::cos(phi), radius * std::sin(phi), f1ope::wrap_to_2pi(phi - M_PI / 2));
  EXPECT_EQ(tk.closest, k);
  EXPECT_EQ(tk.lookahead, k + 102);
  EXPECT_NEAR(tk.steer, t.steer, 1e-9);
}

TEST(PurePursuit, LookaheadSearchForcesTheLastCandidate) {
  // A loop of radius 0.2 m: every point is within L = 1 m, so only the last of the 200
  // candidates (distance forced to 10 m) qualifies; with 100 points that wraps to i_c + 199 mod 100.
  const auto c = circle(0.2, 100);
  const PurePursuit pp(pp_params(0.5, 1.0), c);
  const auto t = pp.target(0.2, 0.0, 1.5 * M_PI);
  EXPECT_EQ(t.closest, 0);
  EXPECT_EQ(t.lookahead, 99);
  const auto t2 = pp.target(c.x[37], c.y[37], 0.0);
  EXPECT_EQ(t2.closest, 37);
  EXPECT_EQ(t2.lookahead, (37 + 199) % 100);
  // Fewer candidates: with lookahead_points = 50 the forced one is i_c + 49.
  PurePursuitParams p = pp_params(0.5, 1.0);
  p.lookahead_points = 50;
  const PurePursuit pp50(p, c);
  EXPECT_EQ(pp50.target(c.x[37], c.y[37], 0.0).lookahead, 37 + 49);
}

TEST(PurePursuit, BatchUsesEachSamplesOwnLookahead) {
  const auto c = circle(2.0, 1257);
  const PurePursuit pp(pp_params(0.7, 0.9), c);
  f1ope::Rng rng(11);
  f1ope::sim::ObservationBatch obs;
  obs.resize(400);
  for (int i = 0; i < 400; ++i) {
    const double phi = rng.uniform(0, 2 * M_PI), rad = rng.uniform(1.5, 2.5);
    obs.x[i] = rad * std::cos(phi);
    obs.y[i] = rad * std::sin(phi);
    obs.theta[i] = rng.uniform(0, 2 * M_PI);
  }
  f1ope::sim::ActionsX batch;
  pp.targets(obs, &batch);
  int distinct_offsets = 0;
  long long first_offset = -1;
  for (int i = 0; i < 400; ++i) {
    const auto t = pp.target(obs.x[i], obs.y[i], obs.theta[i]);
    EXPECT_EQ(batch(i, 0), t.steer) << i;
    EXPECT_EQ(batch(i, 1), t.speed) << i;
    const long long off = (t.lookahead - t.closest + 1257) % 1257;
    if (first_offset < 0) first_offset = off;
    distinct_offsets += (off != first_offset);
  }
  EXPECT_GT(distinct_offsets, 100);  // lookahead offsets really differ between samples
  // Bit-identical for any thread count.
  f1ope::sim::ActionsX one;
  const int threads = omp_get_max_threads();
  omp_set_num_threads(1);
  pp.targets(obs, &one);
  omp_set_num_threads(threads);
  EXPECT_TRUE((one.array() == batch.array()).all());
}

TEST(RacelineIndex, EqualsBruteForceOnRandomRacelines) {
  f1ope::Rng rng(5);
  for (int trial = 0; trial < 30; ++trial) {
    const int n = 50 + static_cast<int>(rng.uniform_index(3000));
    Eigen::VectorXd x(n), y(n);
    const bool blob = trial % 3 == 0;
    for (int i = 0; i < n; ++i) {
      if (blob) {  // scattered points
        x[i] = rng.uniform(-5, 5);
        y[i] = rng.uniform(-3, 3);
      } else {  // noisy closed curve
        const double phi = 2 * M_PI * i / n;
        x[i] = 4 * std::cos(phi) + 0.05 * rng.normal() + 10;
        y[i] = 2.5 * std::sin(2 * phi) + 0.05 * rng.normal() - 3;
      }
    }
    if (trial % 2 == 0) {  // exact duplicates (ties -> first index), like a closed CSV
      x[n - 1] = x[0];
      y[n - 1] = y[0];
      x[n / 2] = x[n / 3];
      y[n / 2] = y[n / 3];
    }
    const RacelineIndex index(x, y, trial % 5 == 0 ? 0.05 : 0.0);
    for (int q = 0; q < 2000; ++q) {
      double qx, qy;
      const int kind = q % 4;
      if (kind == 0) {  // on a point
        const int i = static_cast<int>(rng.uniform_index(static_cast<std::uint64_t>(n)));
        qx = x[i];
        qy = y[i];
      } else if (kind == 1) {  // far away
        qx = rng.uniform(-200, 200);
        qy = rng.uniform(-200, 200);
      } else {
        qx = rng.uniform(-8, 18);
        qy = rng.uniform(-8, 5);
      }
      const Eigen::Index fast = index.nearest(qx, qy);
      const Eigen::Index brute = index.brute_force_nearest(qx, qy);
      ASSERT_EQ(fast, brute) << "trial " << trial << " query " << qx << ", " << qy;
      // Independent naive argmin (plain dx^2 + dy^2, first on ties).
      Eigen::Index naive = 0;
      double best = 1e300;
      for (int i = 0; i < n; ++i) {
        const double d = (x[i] - qx) * (x[i] - qx) + (y[i] - qy) * (y[i] - qy);
        if (d < best) {
          best = d;
          naive = i;
        }
      }
      const double dn = std::hypot(x[naive] - qx, y[naive] - qy), df = std::hypot(x[fast] - qx, y[fast] - qy);
      if (naive != fast) {
        EXPECT_NEAR(dn, df, 1e-12);  // only an exact-distance tie may differ
      }
    }
  }
}

TEST(RacelineIndex, TiesGoToTheFirstIndex) {
  Eigen::VectorXd x(4), y(4);
  x << 1, 0, -1, 0;
  y << 0, 1, 0, -1;
  const RacelineIndex index(x, y);
  EXPECT_EQ(index.nearest(0.0, 0.0), 0);  // all four at distance 1
  EXPECT_EQ(index.nearest(0.5, 0.5), 0);  // points 0 and 1 tie
  EXPECT_EQ(index.nearest(-0.5, 0.5), 1);
  EXPECT_EQ(index.nearest(-0.5, -0.5), 2);
}

TEST(RacelineIndex, EqualsBruteForceOnTheLabRaceline) {
  const std::filesystem::path csv = f1ope::test::shared_path("maps/Infsaal3/Infsaal3_raceline_.csv");
  if (csv.empty()) {
    GTEST_SKIP() << "../shared/maps/Infsaal3 is absent: skipping (lab data)";
  }
  std::ifstream in(csv);
  std::vector<double> xs, ys;
  std::string line;
  while (std::getline(in, line)) {
    std::stringstream ss(line);
    std::string a, b;
    std::getline(ss, a, ',');
    std::getline(ss, b, ',');
    xs.push_back(std::stod(a));
    ys.push_back(std::stod(b));
  }
  ASSERT_GT(xs.size(), 1000u);
  const Eigen::VectorXd x = Eigen::Map<Eigen::VectorXd>(xs.data(), static_cast<Eigen::Index>(xs.size()));
  const Eigen::VectorXd y = Eigen::Map<Eigen::VectorXd>(ys.data(), static_cast<Eigen::Index>(ys.size()));
  const RacelineIndex index(x, y);
  const auto xr = std::minmax_element(xs.begin(), xs.end()), yr = std::minmax_element(ys.begin(), ys.end());
  f1ope::Rng rng(9);
  for (int q = 0; q < 20000; ++q) {
    const double qx = rng.uniform(*xr.first - 1, *xr.second + 1), qy = rng.uniform(*yr.first - 1, *yr.second + 1);
    ASSERT_EQ(index.nearest(qx, qy), index.brute_force_nearest(qx, qy)) << qx << ", " << qy;
  }
}

TEST(PurePursuit, RejectsBadRacelines) {
  f1ope::map::Raceline empty;
  empty.name = "raceline9";
  EXPECT_THROW_MSG((void)PurePursuit(pp_params(0.5, 1.0), empty), f1ope::ConfigError, "[f1ope.agents.E060] raceline 'raceline9'");
  auto bad = straight_line();
  bad.v.resize(3);
  EXPECT_THROW_MSG((void)PurePursuit(pp_params(0.5, 1.0), bad), f1ope::ConfigError, "x, y, v of equal length");
  PurePursuitParams no_points = pp_params(0.5, 1.0);
  no_points.lookahead_points = 0;
  EXPECT_THROW_MSG((void)PurePursuit(no_points, straight_line()), f1ope::ConfigError,
                   "[f1ope.agents.E060] pure pursuit: lookahead_points = 0 must be >= 1");
  Eigen::VectorXd x(3), y(2);
  x << 0, 1, 2;
  y << 0, 1;
  EXPECT_THROW_MSG((void)RacelineIndex(x, y), f1ope::ConfigError, "[f1ope.agents.E060] RacelineIndex: need n >= 1 points");
  Eigen::VectorXd y3(3);
  y3 << 0, std::nan(""), 1;
  EXPECT_THROW_MSG((void)RacelineIndex(x, y3), f1ope::ConfigError, "coordinates must be finite");
}

}  // namespace
