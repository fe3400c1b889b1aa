#include "f1ope/map/racelines.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>

#include "f1ope/core/atomic_file.hpp"
#include "f1ope/core/error.hpp"
#include "f1ope/core/math.hpp"
#include "f1ope/map/distance_field.hpp"
#include "f1ope/map/track_generator.hpp"
#include "support/test_util.hpp"

using namespace f1ope::map;

namespace {

std::filesystem::path write_text(const std::string& name, const std::string& text) {
  const auto p = f1ope::test::temp_dir("racelines") / name;
  std::ofstream(p) << text;
  return p;
}

// Stadium centerline (counter-clockwise): straights of length a along y = cy +- r, semicircles of
// radius r; sampled every ~h metres.
void stadium(double a, double r, double h, Eigen::VectorXd* x, Eigen::VectorXd* y) {
  const double cx = 5.0, cy = 4.0;
  std::vector<double> xs, ys;
  const int ns = static_cast<int>(std::round(a / h)), nc = static_cast<int>(std::round(f1ope::kPi * r / h));
  for (int i = 0; i < ns; ++i) xs.push_back(cx - a / 2 + a * i / ns), ys.push_back(cy - r);
  for (int i = 0; i < nc; ++i) {
    const double t = -f1ope::kPi / 2 + f1ope::kPi * i / nc;
    xs.push_back(cx + a / 2 + r * std::cos(t)), ys.push_back(cy + r * std::sin(t));
  }
  for (int i = 0; i < ns; ++i) xs.push_back(cx + a / 2 - a * i / ns), ys.push_back(cy + r);
  for (int i = 0; i < nc; ++i) {
    const double t = f1ope::kPi / 2 + f1ope::kPi * i / nc;
    xs.push_back(cx - a / 2 + r * std::cos(t)), ys.push_back(cy + r * std::sin(t));
  }
  *x = Eigen::Map<Eigen::VectorXd>(xs.data(), static_cast<Eigen::Index>(xs.size()));
  *y = Eigen::Map<Eigen::VectorXd>(ys.data(), static_cast<Eigen::Index>(ys.size()));
}

// Exact distance from (px, py) to the stadium curve (a, r) centred at (5, 4).
double stadium_distance(double a, double r, double px, double py) {
  const double dx = std::max(std::abs(px - 5.0) - a / 2, 0.0);
  const double dy = py - 4.0;
  if (std::abs(px - 5.0) <= a / 2) return std::abs(std::abs(dy) - r);
  return std::abs(std::hypot(dx, dy) - r);
}

struct StadiumMap {
  double a = 4.0, r = 1.5, half_width = 0.8;
  OccupancyGrid grid;
  DistanceField dist;  // naive: brute force over boundary blocked cells
  Track track;
};

StadiumMap make_stadium_map() {
  StadiumMap m;
  auto& g = m.grid.geometry;
  g.width = 200;
  g.height = 160;
  g.resolution = 0.05;
  m.grid.cells.resize(static_cast<size_t>(g.width * g.height));
  for (int r = 0; r < g.height; ++r)
    for (int c = 0; c < g.width; ++c) {
      double x, y;
      g.cell_to_world(c, r, &x, &y);
      m.grid.cells[static_cast<size_t>(g.index(c, r))] =
          stadium_distance(m.a, m.r, x, y) <= m.half_width ? Occupancy::kFree : Occupancy::kOccupied;
    }
  m.dist.geometry = g;
  m.dist.dist_m.assign(m.grid.cells.size(), 0.0f);
  std::vector<std::pair<int, int>> boundary;
  for (int r = 0; r < g.height; ++r)
    for (int c = 0; c < g.width; ++c)
      if (m.grid.blocked(c, r) && (!m.grid.blocked(c + 1, r) || !m.grid.blocked(c - 1, r) ||
                                   !m.grid.blocked(c, r + 1) || !m.grid.blocked(c, r - 1)))
        boundary.emplace_back(c, r);
  for (int r = 0; r < g.height; ++r)
    for (int c = 0; c < g.width; ++c) {
      if (m.grid.blocked(c, r)) continue;
      double best = 1e18;
      for (auto [bc, br] : boundary) best = std::min(best, double((bc - c) * (bc - c) + (br - r) * (br - r)));
      m.dist.dist_m[static_cast<size_t>(g.index(c, r))] = static_cast<float>(std::sqrt(best) * g.resolution);
    }
  Eigen::VectorXd x, y;
  stadium(m.a, m.r, 0.05, &x, &y);
  m.track = Track::from_points(x, y, {}, {}, &m.dist);
  return m;
}

const StadiumMap& stadium_map() {
  static const StadiumMap m = make_stadium_map();
  return m;
}

void expect_speed_limits(const Raceline& l, const RacelineOptions& o) {
  const int n = static_cast<int>(l.size());
  ASSERT_EQ(l.v.size(), n);
  ASSERT_EQ(l.curvature.size(), n);
  for (int i = 0; i < n; ++i) {
    const int q = (i + 1) % n;
    const double ds = std::hypot(l.x[q] - l.x[i], l.y[q] - l.y[i]);
    EXPECT_GE(l.v[i], o.v_min - 1e-12);
    EXPECT_LE(l.v[i], o.v_max + 1e-12);
    // Above the v_min floor: a_lat = v^2 kappa <= limit; forward v_q^2 <= v_i^2 + 2 a ds; backward
    // v_i^2 <= v_q^2 + 2 d ds (periodic, q = i + 1).
    if (l.v[i] > o.v_min + 1e-9) {
      EXPECT_LE(l.v[i] * l.v[i] * std::abs(l.curvature[i]), o.lat_acc_max * (1 + 1e-9));
      EXPECT_LE(l.v[i] * l.v[i], l.v[q] * l.v[q] + 2 * o.dec_max * ds + 1e-9);
    }
    if (l.v[q] > o.v_min + 1e-9) {
      EXPECT_LE(l.v[q] * l.v[q], l.v[i] * l.v[i] + 2 * o.acc_max * ds + 1e-9);
    }
  }
}

// Mean distance from the points of a to the polyline points of b (nearest point).
double mean_nearest_distance(const Raceline& a, const Raceline& b) {
  double s = 0;
  for (Eigen::Index i = 0; i < a.size(); ++i) {
    double best = 1e18;
    for (Eigen::Index j = 0; j < b.size(); ++j) best = std::min(best, std::hypot(a.x[i] - b.x[j], a.y[i] - b.y[j]));
    s += best;
  }
  return s / static_cast<double>(a.size());
}

}  // namespace

TEST(Racelines, GeometryOfCircle) {
  const int n = 360;
  Raceline c;
  c.x.resize(n);
  c.y.resize(n);
  for (int i = 0; i < n; ++i) {
    c.x[i] = 2.0 * std::cos(f1ope::kTwoPi * i / n);
    c.y[i] = 2.0 * std::sin(f1ope::kTwoPi * i / n);
  }
  compute_geometry(c);
  for (int i = 0; i < n; ++i) {
    EXPECT_NEAR(c.curvature[i], 0.5, 1e-4);  // counter-clockwise: left turn, 1/R
    EXPECT_NEAR(f1ope::wrap_to_pi(c.heading[i] - (f1ope::kTwoPi * i / n + f1ope::kPi / 2)), 0.0, 1e-9);
  }
  EXPECT_NEAR(closed_length(c), 2 * 360 * 2.0 * std::sin(f1ope::kPi / 360), 1e-9);  // chord sum
  EXPECT_NEAR(total_squared_curvature(c), f1ope::kTwoPi * 2.0 * 0.25, 1e-3);       // 2 pi R / R^2
  // Clockwise: negative curvature.
  c.x.reverseInPlace();
  c.y.reverseInPlace();
  compute_geometry(c);
  EXPECT_NEAR(c.curvature[10], -0.5, 1e-4);
}

TEST(Racelines, SpeedProfileOnCircleIsLateralLimit) {
  Raceline c;
  const int n = 200;
  c.x.resize(n);
  c.y.resize(n);
  for (int i = 0; i < n; ++i) c.x[i] = std::cos(f1ope::kTwoPi * i / n), c.y[i] = std::sin(f1ope::kTwoPi * i / n);
  RacelineOptions o;
  o.lat_acc_max = 3.0;
  compute_speed_profile(c, o);
  // v = sqrt(a_lat R) = sqrt(3) everywhere (R = 1 m, below v_max).
  for (int i = 0; i < n; ++i) EXPECT_NEAR(c.v[i], std::sqrt(3.0), 1e-3);
  o.v_max = 1.0;
  compute_speed_profile(c, o);
  for (int i = 0; i < n; ++i) EXPECT_DOUBLE_EQ(c.v[i], 1.0);
}

TEST(Racelines, SpeedProfileOnStadiumRespectsLimits) {
  Eigen::VectorXd x, y;
  stadium(6.0, 1.0, 0.05, &x, &y);
  Raceline l;
  l.name = "stadium";
  l.x = x;
  l.y = y;
  RacelineOptions o;
  compute_speed_profile(l, o);
  expect_speed_limits(l, o);
  // Turns: sqrt(4 * 1) = 2 m/s; the middle of a 6 m straight: accelerate over 3 m from 2 m/s:
  // sqrt(4 + 2 * 4 * 3) = 5.29 -> capped at v_max = 5.
  const int mid = static_cast<int>(std::round(3.0 / 0.05));  // middle of the first straight
  EXPECT_NEAR(l.v[mid], 5.0, 1e-9);
  const int turn = static_cast<int>(std::round(6.0 / 0.05)) + static_cast<int>(std::round(f1ope::kPi / 0.05 / 2));
  EXPECT_NEAR(l.v[turn], 2.0, 0.02);
  // Lower braking limit -> the car brakes earlier: the speed 1 m before the turn is lower.
  RacelineOptions soft = o;
  soft.dec_max = 1.0;
  Raceline l2 = l;
  compute_speed_profile(l2, soft);
  expect_speed_limits(l2, soft);
  const int before_turn = static_cast<int>(std::round(5.0 / 0.05));
  EXPECT_LT(l2.v[before_turn], l.v[before_turn]);
  // 1 m before a 2 m/s turn entry (+-2 points: the curvature is a 5-point average)
  EXPECT_NEAR(l2.v[before_turn], std::sqrt(4.0 + 2.0 * 1.0 * 1.0), 0.08);
}

TEST(Racelines, InvalidOptions) {
  RacelineOptions o;
  std::string err;
  EXPECT_TRUE(o.validate(&err));
  o.lat_acc_max = 0;
  EXPECT_FALSE(o.validate(&err));
  EXPECT_NE(err.find("lat_acc_max"), std::string::npos);
  Raceline l;
  l.x = Eigen::VectorXd::LinSpaced(5, 0, 1);
  l.y = Eigen::VectorXd::LinSpaced(5, 0, 2);
  EXPECT_THROW_MSG(compute_speed_profile(l, o), f1ope::ConfigError, "map.E601");
  o = RacelineOptions{};
  o.v_max = 0.1;
  EXPECT_THROW_MSG(compute_speed_profile(l, o), f1ope::ConfigError, "v_max");
  l.x.resize(2);
  l.y.resize(2);
  EXPECT_THROW_MSG(compute_speed_profile(l, RacelineOptions{}), f1ope::ConfigError, "map.E602");
}

TEST(Racelines, GeneratedLinesOnStadium) {
  const auto& m = stadium_map();
  RacelineOptions o;
  o.safety_margin_m = 0.25;  // the stadium corridor is 1.6 m wide
  const auto lines = generate_racelines(m.track, m.dist, o);
  ASSERT_EQ(lines.size(), 8u);
  const auto names = raceline_names();
  const Raceline center = centerline_raceline(m.track, o);
  EXPECT_EQ(center.name, "centerline");
  for (size_t k = 0; k < lines.size(); ++k) {
    const auto& l = lines[k];
    EXPECT_EQ(l.name, names[k]);
    ASSERT_GT(l.size(), 100);
    // Closed with uniform spacing: every gap (including last -> first) close to spacing_m.
    for (Eigen::Index i = 0; i < l.size(); ++i) {
      const Eigen::Index q = (i + 1) % l.size();
      EXPECT_LT(std::hypot(l.x[q] - l.x[i], l.y[q] - l.y[i]), 1.5 * o.spacing_m) << l.name << " i=" << i;
    }
    // Inside the corridor with the safety margin (exact geometry of the stadium corridor, with a
    // tolerance of one cell for the wall rasterisation).
    for (Eigen::Index i = 0; i < l.size(); ++i) {
      const double clearance = m.half_width - stadium_distance(m.a, m.r, l.x[i], l.y[i]);
      EXPECT_GE(clearance, o.safety_margin_m - m.grid.geometry.resolution) << l.name << " i=" << i;
    }
    expect_speed_limits(l, o);
    // Same driving direction as the centerline.
    EXPECT_GT(m.track.progress(l.x[l.size() / 4], l.y[l.size() / 4]), m.track.progress(l.x[1], l.y[1]));
  }
  // Pairwise distinct, and distinct from the centerline.
  for (size_t a = 0; a < lines.size(); ++a) {
    EXPECT_GT(mean_nearest_distance(lines[a], center), 0.02) << lines[a].name;
    for (size_t b = a + 1; b < lines.size(); ++b)
      EXPECT_GT(mean_nearest_distance(lines[a], lines[b]), 0.02) << lines[a].name << " vs " << lines[b].name;
  }
  // Minimum-curvature line (raceline1) bends less than the centerline and every other line;
  // the shortest-path line (raceline2) is the shortest.
  const double e_center = total_squared_curvature(center);
  const double e_mc = total_squared_curvature(lines[0]);
  EXPECT_LT(e_mc, 0.8 * e_center);
  for (size_t k = 1; k < lines.size(); ++k) EXPECT_LE(e_mc, total_squared_curvature(lines[k]) * 1.02) << lines[k].name;
  for (size_t k = 0; k < lines.size(); ++k) {
    if (k != 1) {
      EXPECT_LE(closed_length(lines[1]), closed_length(lines[k]) + 1e-6) << lines[k].name;
    }
  }
  EXPECT_LT(closed_length(lines[1]), m.track.length());
  // The optimised line is faster: shorter lap time sum ds / v (trapezoidal in 1/v).
  auto lap_time = [](const Raceline& l) {
    double t = 0;
    for (Eigen::Index i = 0; i < l.size(); ++i) {
      const Eigen::Index q = (i + 1) % l.size();
      t += std::hypot(l.x[q] - l.x[i], l.y[q] - l.y[i]) * 0.5 * (1 / l.v[i] + 1 / l.v[q]);
    }
    return t;
  };
  EXPECT_LT(lap_time(lines[0]), 0.95 * lap_time(center));
}

// Exact distance [m] from (x, y) to the nearest wall surface: the nearest square of a blocked
// cell that borders free space (brute force, independent of the distance field).
struct WallCells {
  std::vector<double> x0, y0;  // lower-left corners
  double res = 0;
};
WallCells wall_cells(const OccupancyGrid& g) {
  WallCells w;
  w.res = g.geometry.resolution;
  for (int r = 0; r < g.geometry.height; ++r)
    for (int c = 0; c < g.geometry.width; ++c) {
      if (g.at(c, r) == Occupancy::kFree) continue;
      bool border = false;
      for (auto [dc, dr] : {std::pair{1, 0}, {-1, 0}, {0, 1}, {0, -1}}) {
        const int cc = c + dc, rr = r + dr;
        if (cc >= 0 && rr >= 0 && cc < g.geometry.width && rr < g.geometry.height && g.at(cc, rr) == Occupancy::kFree)
          border = true;
      }
      if (!border) continue;
      double cx, cy;
      g.geometry.cell_to_world(c, r, &cx, &cy);  // cell centre
      w.x0.push_back(cx - 0.5 * w.res);
      w.y0.push_back(cy - 0.5 * w.res);
    }
  return w;
}
double wall_clearance(const WallCells& w, double x, double y) {
  double best = 1e18;
  for (size_t i = 0; i < w.x0.size(); ++i) {
    const double dx = std::max({w.x0[i] - x, 0.0, x - (w.x0[i] + w.res)});
    const double dy = std::max({w.y0[i] - y, 0.0, y - (w.y0[i] + w.res)});
    best = std::min(best, dx * dx + dy * dy);
  }
  return std::sqrt(best);
}

TEST(Racelines, EveryGeneratedLineKeepsTheWallClearanceOnLabCircuits) {
  const RacelineOptions o;
  // The margin keeps the Eq. 3.5 cone quiet beside a parallel wall: a ray at 50 deg reaches a
  // wall at lateral distance h after h / sin(50 deg), so cos * d = h / tan(50 deg) < 0.3 m fires
  // for h < 0.3 tan(50 deg) = 0.358 m; the default leaves more than 5 cm of tracking error.
  EXPECT_GT(o.safety_margin_m, 0.3 * std::tan(50.0 * M_PI / 180.0) + 0.05);
  for (std::uint64_t seed : {17u}) {  // the bundled maps/lab_circuit
    const GeneratedTrack g = generate_track(seed);
    const DistanceField dist = compute_distance_field(g.grid);
    const WallCells walls = wall_cells(g.grid);
    ASSERT_GT(walls.x0.size(), 500u);
    const auto lines = generate_racelines(g.track, dist, o);
    ASSERT_EQ(lines.size(), 8u);
    for (const auto& l : lines) {
      double worst = 1e18;
      for (Eigen::Index i = 0; i < l.size(); ++i) {  // points and segment midpoints
        const Eigen::Index q = (i + 1) % l.size();
        worst = std::min(worst, wall_clearance(walls, l.x[i], l.y[i]));
        worst = std::min(worst, wall_clearance(walls, 0.5 * (l.x[i] + l.x[q]), 0.5 * (l.y[i] + l.y[q])));
      }
      std::printf("[clearance] seed %llu %s: %.3f m\n", static_cast<unsigned long long>(seed), l.name.c_str(), worst);
      EXPECT_GE(worst, o.safety_margin_m - 0.02) << "seed " << seed << " " << l.name;
    }
  }
}

TEST(Racelines, Deterministic) {
  const auto& m = stadium_map();
  const auto a = generate_racelines(m.track, m.dist, RacelineOptions{});
  const auto b = generate_racelines(m.track, m.dist, RacelineOptions{});
  for (size_t k = 0; k < a.size(); ++k) {
    EXPECT_EQ(a[k].x, b[k].x);
    EXPECT_EQ(a[k].v, b[k].v);
  }
}

TEST(Racelines, CsvRoundTrip) {
  const auto& m = stadium_map();
  const Raceline c = centerline_raceline(m.track, RacelineOptions{});
  const auto p = f1ope::test::temp_dir("racelines") / "sub" / "centerline.csv";
  save_raceline_csv(p, c);
  const Raceline r = load_raceline_csv(p, "centerline");
  ASSERT_EQ(r.size(), c.size());
  for (Eigen::Index i = 0; i < c.size(); ++i) {
    EXPECT_NEAR(r.x[i], c.x[i], 1e-8);
    EXPECT_NEAR(r.v[i], c.v[i], 1e-8);
    EXPECT_NEAR(r.heading[i], c.heading[i], 1e-8);
    EXPECT_NEAR(r.curvature[i], c.curvature[i], 1e-8);
  }
  EXPECT_FALSE(std::filesystem::exists(f1ope::temp_path_for(p)));
}

TEST(Racelines, LoadsThesisSevenColumnFormat) {
  // x, y, vx, psi (TUM: heading - pi/2), kappa, s, ax; psi = 0 means heading +y.
  const auto p = write_text("tum.csv", "0,0,2.0,0.0,0.1,0.0,1.0\n0,1,2.5,0.0,0.1,1.0,1.0\n-1,1,3.0,1.5707963267948966,0.1,2.0,1.0\n");
  const Raceline r = load_raceline_csv(p, "raceline4");
  EXPECT_EQ(r.name, "raceline4");
  ASSERT_EQ(r.size(), 3);
  EXPECT_DOUBLE_EQ(r.v[1], 2.5);
  EXPECT_NEAR(r.heading[0], f1ope::kPi / 2, 1e-12);
  EXPECT_NEAR(std::abs(r.heading[2]), f1ope::kPi, 1e-12);
  EXPECT_DOUBLE_EQ(r.curvature[2], 0.1);
  // 3 columns: x, y, v only.
  const auto q = write_text("xyv.csv", "x_m;y_m;v_mps\n0;0;1\n1;0;2\n1;1;3\n");
  const Raceline s = load_raceline_csv(q, "x");
  EXPECT_EQ(s.heading.size(), 0);
  EXPECT_DOUBLE_EQ(s.v[2], 3.0);
}

TEST(Racelines, LoadErrors) {
  EXPECT_THROW_MSG(load_raceline_csv("/nonexistent/r.csv", "r"), f1ope::IoError, "map.E604");
  EXPECT_THROW_MSG(load_raceline_csv(write_text("e1.csv", "0,0,1\n1,x,1\n1,1,1\n"), "r"), f1ope::IoError, "map.E605");
  EXPECT_THROW_MSG(load_raceline_csv(write_text("e2.csv", "0,0,1\n1,0,1\n"), "r"), f1ope::IoError, "map.E606");
  EXPECT_THROW_MSG(load_raceline_csv(write_text("e3.csv", "x_m,y_m,speed\n0,0,1\n1,0,1\n1,1,1\n"), "r"),
                   f1ope::IoError, "map.E607");
  // A row narrower than the others (a file cut mid-line) is refused by the CSV reader itself ...
  EXPECT_THROW_MSG(load_raceline_csv(write_text("e4.csv", "0,0,1\n1,0\n1,1,1\n"), "r"), f1ope::IoError,
                   "map.E605] CSV file");
  // ... rows of one width with too few columns for x, y, v by the raceline loader.
  EXPECT_THROW_MSG(load_raceline_csv(write_text("e4b.csv", "0,0\n1,0\n1,1\n"), "r"), f1ope::IoError,
                   "map.E608] raceline CSV");
  EXPECT_THROW_MSG(load_raceline_csv(write_text("e5.csv", "0,0,1\n1,0,-1\n1,1,1\n"), "r"), f1ope::IoError, "map.E609");
  EXPECT_THROW_MSG(load_raceline_csv(write_text("e6.csv", "0,0,1\n1,0,-1\n1,1,1\n"), "r"), f1ope::IoError, "e6.csv");
}

TEST(Racelines, LabRacelineFile) {
  F1OPE_REQUIRE_SHARED(csv, "maps/Infsaal3/Infsaal3_raceline_.csv");
  const Raceline r = load_raceline_csv(csv, "centerline");
  EXPECT_EQ(r.size(), 2203);
  EXPECT_NEAR(r.v.minCoeff(), 2.026, 0.001);
  EXPECT_NEAR(r.v.maxCoeff(), 4.381, 0.001);
  // TUM psi + pi/2 is the direction of travel along the point order.
  for (int i = 0; i + 1 < r.size(); i += 100) {
    const double dir = std::atan2(r.y[i + 1] - r.y[i], r.x[i + 1] - r.x[i]);
    EXPECT_NEAR(f1ope::wrap_to_pi(r.heading[i] - dir), 0.0, 0.05) << i;
  }
}
