// An in-memory ring track for world and collection tests: a free annulus 1.4..2.8 m around
// (3.5, 3.5) on a 140 x 140 grid of 0.05 m cells, centerline radius 2.1 m driven clockwise, with
// racelines "centerline" (2 m/s) and "raceline1" (the same line at 5 m/s, beyond the grip).
#pragma once

#include <cmath>
#include <memory>

#include "f1ope/core/math.hpp"
#include "f1ope/map/distance_field.hpp"
#include "f1ope/map/track_map.hpp"

namespace f1ope::test::ring {

constexpr double kCx = 3.5, kCy = 3.5, kRin = 1.4, kRout = 2.8, kR = 2.1;

inline std::shared_ptr<const map::TrackMap> ring_track() {
  static const std::shared_ptr<const map::TrackMap> tm = [] {
    auto grid = std::make_shared<map::OccupancyGrid>();
    grid->geometry.width = 140;
    grid->geometry.height = 140;
    grid->geometry.resolution = 0.05;
    grid->cells.resize(140 * 140);
    for (int r = 0; r < 140; ++r)
      for (int c = 0; c < 140; ++c) {
        double x, y;
        grid->geometry.cell_to_world(c, r, &x, &y);
        const double d = std::hypot(x - kCx, y - kCy);
        grid->cells[static_cast<size_t>(grid->geometry.index(c, r))] =
            (d >= kRin && d <= kRout) ? map::Occupancy::kFree : map::Occupancy::kOccupied;
      }
    auto t = std::make_shared<map::TrackMap>();
    t->dist = std::make_shared<map::DistanceField>(map::compute_distance_field(*grid));
    t->grid = grid;
    const int n = 200;
    map::Raceline c;
    c.name = "centerline";
    c.x.resize(n);
    c.y.resize(n);
    c.v = Eigen::VectorXd::Constant(n, 2.0);
    for (int i = 0; i < n; ++i) {  // clockwise
      const double a = -kTwoPi * i / n;
      c.x[i] = kCx + kR * std::cos(a);
      c.y[i] = kCy + kR * std::sin(a);
    }
    t->track = map::Track::from_points(c.x, c.y);
    t->racelines.push_back(c);
    c.name = "raceline1";
    c.v.setConstant(5.0);
    t->racelines.push_back(c);
    return std::shared_ptr<const map::TrackMap>(t);
  }();
  return tm;
}

}  // namespace f1ope::test::ring
