// Occupancy grid and distance field of a ROS map_server map (the "model" objects of the map
// module: immutable after loading, shared read-only by ray casters, worlds and renderers).
//
// Storage: row-major, row 0 = the BOTTOM row of the map in world terms (image row H-1), i.e.
// cell (row, col) covers world points whose map-frame coordinates satisfy
//   col = floor(x_map / res), row = floor(y_map / res),
// where (x_map, y_map) = R(-origin_yaw) * ((x, y) - (origin_x, origin_y)).
// (The image is flipped top<->bottom once at load time; see map_io.hpp.)
#pragma once

#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

namespace f1ope::map {

/// map_server trinary occupancy.
enum class Occupancy : std::uint8_t { kFree = 0, kOccupied = 100, kUnknown = 255 };

/// Grid geometry shared by the occupancy grid and its distance field.
struct GridGeometry {
  int width = 0;            ///< cells along map x (image columns)
  int height = 0;           ///< cells along map y (image rows)
  double resolution = 0.05; ///< [m/cell]
  double origin_x = 0.0;    ///< [m] world x of the lower-left corner of cell (0, 0)
  double origin_y = 0.0;    ///< [m]
  double origin_yaw = 0.0;  ///< [rad]

  /// World point -> continuous map-frame coordinates in cells (not floored).
  void world_to_map_cells(double x, double y, double* cx, double* cy) const {
    const double dx = x - origin_x, dy = y - origin_y;
    const double c = std::cos(origin_yaw), s = std::sin(origin_yaw);
    *cx = (c * dx + s * dy) / resolution;
    *cy = (-s * dx + c * dy) / resolution;
  }
  /// World point -> integer cell (col, row) by std::floor; returns false when outside the grid.
  bool world_to_cell(double x, double y, int* col, int* row) const {
    double cx, cy;
    world_to_map_cells(x, y, &cx, &cy);
    *col = static_cast<int>(std::floor(cx));
    *row = static_cast<int>(std::floor(cy));
    return *col >= 0 && *row >= 0 && *col < width && *row < height;
  }
  /// Centre of cell (col, row) in world coordinates.
  void cell_to_world(int col, int row, double* x, double* y) const {
    const double mx = (col + 0.5) * resolution, my = (row + 0.5) * resolution;
    const double c = std::cos(origin_yaw), s = std::sin(origin_yaw);
    *x = origin_x + c * mx - s * my;
    *y = origin_y + s * mx + c * my;
  }
  int index(int col, int row) const { return row * width + col; }
  double width_m() const { return width * resolution; }
  double height_m() const { return height * resolution; }
};

/// Occupancy of every cell (row-major, row 0 at the bottom). Unknown cells count as obstacles
/// for ray casting and collision (conservative, like the car's stack).
struct OccupancyGrid {
  GridGeometry geometry;
  std::vector<Occupancy> cells;   ///< size width*height
  std::string source;             ///< YAML path it was loaded from (for messages), may be empty

  Occupancy at(int col, int row) const { return cells[static_cast<size_t>(geometry.index(col, row))]; }
  /// True for occupied or unknown cells, and for any cell outside the grid.
  bool blocked(int col, int row) const {
    if (col < 0 || row < 0 || col >= geometry.width || row >= geometry.height) return true;
    return at(col, row) != Occupancy::kFree;
  }
  /// True if the world point lies in a blocked cell (or off the map).
  bool blocked_world(double x, double y) const {
    int c, r;
    if (!geometry.world_to_cell(x, y, &c, &r)) return true;
    return blocked(c, r);
  }
};

/// Euclidean distance [m] from each cell centre to the nearest blocked cell (0 inside
/// obstacles), float32, same geometry and storage as the grid.
struct DistanceField {
  GridGeometry geometry;
  std::vector<float> dist_m;   ///< size width*height

  float at(int col, int row) const { return dist_m[static_cast<size_t>(geometry.index(col, row))]; }
  /// Distance at a world point (nearest cell; 0 off the map).
  float at_world(double x, double y) const {
    int c, r;
    if (!geometry.world_to_cell(x, y, &c, &r)) return 0.0f;
    return at(c, r);
  }
};

}  // namespace f1ope::map
