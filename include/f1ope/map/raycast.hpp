// 2D ray casting on occupancy grids: two casters with the same const interface, so they are
// interchangeable at compile time (templates) and selectable at run time (CasterKind).
//
// A ray starts at a world point (x, y) with world heading `angle` (REP-103, rad) and returns the
// distance [m] to where it ENTERS the first blocked cell (occupied, unknown, or outside the grid),
// capped at max_range_m. A start inside a blocked cell (or off the map) gives 0.
//
// - BresenhamCaster: Amanatides-Woo DDA grid traversal; exact first blocked cell and exact entry
//   distance (up to float rounding).
// - RayMarchCaster: sphere tracing on the distance field (range_libc's "ray marching"), made
//   exact: the step is max(guaranteed free radius = field value - cell diagonal, distance to the
//   next cell boundary + kCellEpsilon), so far from walls it jumps and next to walls it walks
//   cell by cell like the DDA. Ranges are within kCellEpsilon cells of the DDA's except for rays
//   clipping a blocked corner over less than kCellEpsilon. cast_fan() runs blocks of adjacent
//   beams of one pose in lockstep (2 x 16 lanes with AVX-512, 2 x 8 with AVX2, scalar otherwise).
//   Within one build cast() and cast_fan() agree bit for bit (AVX2 and AVX-512 builds agree too);
//   a build without FMA may differ in the last float bits (compiler FMA contraction).
//
// Both cast in map-cell coordinates internally, so any origin (incl. yaw) is honoured.
#pragma once

#include <cmath>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "f1ope/map/occupancy_grid.hpp"

namespace f1ope::map {

enum class CasterKind { kBresenham, kRayMarch };

/// "bresenham" | "raymarch" (also "ray_march", "dda"); throws ConfigError map.E301 otherwise.
CasterKind parse_caster_kind(const std::string& name);
const char* to_string(CasterKind kind);

/// Amanatides-Woo DDA traversal of the occupancy grid.
class BresenhamCaster {
 public:
  /// Throws ConfigError (map.E302) for a null/empty grid or max_range_m <= 0.
  BresenhamCaster(std::shared_ptr<const OccupancyGrid> grid, float max_range_m);

  /// Range [m] of one ray from world (x, y) at world heading `angle` [rad].
  float cast(float x, float y, float angle) const;
  /// n beams of one pose: beam k has world heading theta + a_k, given as cos_a[k] = cos(a_k),
  /// sin_a[k] = sin(a_k) (car-frame beam tables). out[k] = range [m]. No allocation.
  void cast_fan(float x, float y, float theta, const float* cos_a, const float* sin_a, int n,
                float* out) const {
    cast_fan(x, y, theta, cos_a, sin_a, n, max_range_m_, out);
  }
  /// Same with a per-call range cap: min(cap_m, max_range_m()).
  void cast_fan(float x, float y, float theta, const float* cos_a, const float* sin_a, int n,
                float cap_m, float* out) const;

  float max_range_m() const { return max_range_m_; }
  const OccupancyGrid& grid() const { return *grid_; }
  const GridGeometry& geometry() const { return grid_->geometry; }

 private:
  double cast_cells(double cx, double cy, double dx, double dy, double max_cells) const;
  std::shared_ptr<const OccupancyGrid> grid_;
  std::vector<std::uint8_t> blocked_;   // 1 = blocked, row 0 = bottom, padded by a blocked ring
  float max_range_m_;
};

/// Sphere tracing on the distance field (off-map = blocked).
class RayMarchCaster {
 public:
  /// Overshoot [cells] past a cell boundary on the cell-by-cell steps next to walls; bounds the
  /// range error (ranges are at most this much long) and the corner chords that can be skipped.
  static constexpr float kCellEpsilon = 1e-3f;

  /// Throws ConfigError (map.E303) for a null/empty field or max_range_m <= 0.
  RayMarchCaster(std::shared_ptr<const DistanceField> dist, float max_range_m);

  float cast(float x, float y, float angle) const;
  void cast_fan(float x, float y, float theta, const float* cos_a, const float* sin_a, int n,
                float* out) const {
    cast_fan(x, y, theta, cos_a, sin_a, n, max_range_m_, out);
  }
  void cast_fan(float x, float y, float theta, const float* cos_a, const float* sin_a, int n,
                float cap_m, float* out) const;

  float max_range_m() const { return max_range_m_; }
  const DistanceField& field() const { return *dist_; }
  const GridGeometry& geometry() const { return dist_->geometry; }

 private:
  std::shared_ptr<const DistanceField> dist_;
  // Padded field in CELLS: one ring of blocked cells around the map (stride width + 2), value =
  // max(0, distance to the nearest blocked centre - sqrt(2)) i.e. the guaranteed free radius
  // around any point of the cell, with blocked cells stored as -1 (hit marker).
  std::vector<float> safe_;
  int stride_ = 0;
  float pad_max_x_ = 0.0f, pad_max_y_ = 0.0f;   // clamp limits of padded coordinates
  float max_range_m_;
};

}  // namespace f1ope::map
