// DDA (Amanatides & Woo 1987) and sphere-tracing ray casters (see raycast.hpp).
#include "f1ope/map/raycast.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#if defined(__AVX2__) || defined(__AVX512F__)
#include <immintrin.h>
#endif

#include "f1ope/core/error.hpp"

namespace f1ope::map {

CasterKind parse_caster_kind(const std::string& name) {
  if (name == "bresenham" || name == "dda") return CasterKind::kBresenham;
  if (name == "raymarch" || name == "ray_march") return CasterKind::kRayMarch;
  F1OPE_THROW(ConfigError, "map.E301", "caster '", name, "' is not one of bresenham, raymarch");
}

const char* to_string(CasterKind kind) { return kind == CasterKind::kBresenham ? "bresenham" : "raymarch"; }

// ---------------------------------------------------------------------------------------------
// BresenhamCaster

BresenhamCaster::BresenhamCaster(std::shared_ptr<const OccupancyGrid> grid, float max_range_m)
    : grid_(std::move(grid)), max_range_m_(max_range_m) {
  if (!grid_) F1OPE_THROW(ConfigError, "map.E302", "BresenhamCaster: null occupancy grid");
  const GridGeometry& g = grid_->geometry;
  if (g.width <= 0 || g.height <= 0 || grid_->cells.size() != static_cast<size_t>(g.width) * g.height)
    F1OPE_THROW(ConfigError, "map.E302", "BresenhamCaster: empty or inconsistent grid ", grid_->source);
  if (!(max_range_m > 0.0f) || !std::isfinite(max_range_m))
    F1OPE_THROW(ConfigError, "map.E302", "BresenhamCaster: max_range_m = ", max_range_m, " must be > 0");
  // Padded with a blocked ring (stride width + 2): the walk stops on the ring, no bounds checks.
  const int w = g.width, h = g.height;
  blocked_.assign(static_cast<size_t>(w + 2) * (h + 2), 1);
  for (int r = 0; r < h; ++r)
    for (int c = 0; c < w; ++c)
      blocked_[static_cast<size_t>(r + 1) * (w + 2) + (c + 1)] = grid_->at(c, r) != Occupancy::kFree ? 1 : 0;
}

double BresenhamCaster::cast_cells(double cx, double cy, double dx, double dy, double max_cells) const {
  const int w = grid_->geometry.width, h = grid_->geometry.height, stride = w + 2;
  int ix = static_cast<int>(std::floor(cx)), iy = static_cast<int>(std::floor(cy));
  if (ix < 0 || iy < 0 || ix >= w || iy >= h) return 0.0;  // starts off the map
  const std::uint8_t* cell = blocked_.data() + static_cast<size_t>(iy + 1) * stride + (ix + 1);
  if (*cell) return 0.0;
  constexpr double kInf = std::numeric_limits<double>::infinity();
  const int step_x = dx > 0 ? 1 : -1, step_y = dy > 0 ? stride : -stride;
  // t at which the ray crosses the next vertical / horizontal cell boundary, and per-cell deltas.
  double t_max_x = dx > 0 ? (ix + 1 - cx) / dx : (dx < 0 ? (cx - ix) / -dx : kInf);
  double t_max_y = dy > 0 ? (iy + 1 - cy) / dy : (dy < 0 ? (cy - iy) / -dy : kInf);
  const double t_dx = dx != 0 ? 1.0 / std::abs(dx) : kInf, t_dy = dy != 0 ? 1.0 / std::abs(dy) : kInf;
  while (true) {
    double t;
    if (t_max_x < t_max_y) {
      t = t_max_x;
      cell += step_x;
      t_max_x += t_dx;
    } else {
      t = t_max_y;
      cell += step_y;
      t_max_y += t_dy;
    }
    if (t >= max_cells) return max_cells;
    if (*cell) return t;  // first blocked cell (the ring = off the map)
  }
}

float BresenhamCaster::cast(float x, float y, float angle) const {
  const GridGeometry& g = grid_->geometry;
  double cx, cy;
  g.world_to_map_cells(x, y, &cx, &cy);
  const double a = static_cast<double>(angle) - g.origin_yaw;
  const double max_cells = max_range_m_ / g.resolution;
  const double t = cast_cells(cx, cy, std::cos(a), std::sin(a), max_cells);
  return t >= max_cells ? max_range_m_ : static_cast<float>(t * g.resolution);
}

void BresenhamCaster::cast_fan(float x, float y, float theta, const float* cos_a, const float* sin_a, int n,
                               float cap_m, float* out) const {
  const GridGeometry& g = grid_->geometry;
  const float cap = std::min(cap_m, max_range_m_);
  double cx, cy;
  g.world_to_map_cells(x, y, &cx, &cy);
  const double phi = static_cast<double>(theta) - g.origin_yaw;
  const double cp = std::cos(phi), sp = std::sin(phi);
  const double max_cells = cap / g.resolution;
  for (int k = 0; k < n; ++k) {
    // Heading phi + a_k by the angle-sum identity (per-beam tables, no trig per ray).
    const double dx = cp * cos_a[k] - sp * sin_a[k], dy = sp * cos_a[k] + cp * sin_a[k];
    const double norm = std::sqrt(dx * dx + dy * dy);
    const double t = cast_cells(cx, cy, dx / norm, dy / norm, max_cells);
    out[k] = t >= max_cells ? cap : static_cast<float>(t * g.resolution);
  }
}

// ---------------------------------------------------------------------------------------------
// RayMarchCaster

RayMarchCaster::RayMarchCaster(std::shared_ptr<const DistanceField> dist, float max_range_m)
    : dist_(std::move(dist)), max_range_m_(max_range_m) {
  if (!dist_) F1OPE_THROW(ConfigError, "map.E303", "RayMarchCaster: null distance field");
  const GridGeometry& g = dist_->geometry;
  if (g.width <= 0 || g.height <= 0 || dist_->dist_m.size() != static_cast<size_t>(g.width) * g.height)
    F1OPE_THROW(ConfigError, "map.E303", "RayMarchCaster: empty or inconsistent distance field");
  if (!(max_range_m > 0.0f) || !std::isfinite(max_range_m))
    F1OPE_THROW(ConfigError, "map.E303", "RayMarchCaster: max_range_m = ", max_range_m, " must be > 0");
  const int w = g.width, h = g.height;
  stride_ = w + 2;
  pad_max_x_ = static_cast<float>(w + 1);
  pad_max_y_ = static_cast<float>(h + 1);
  safe_.assign(static_cast<size_t>(w + 2) * (h + 2), -1.0f);  // ring = off-map = blocked
  const double inv_res = 1.0 / g.resolution;
  const double kDiag = std::sqrt(2.0);
  for (int r = 0; r < h; ++r) {
    for (int c = 0; c < w; ++c) {
      const double d_m = dist_->at(c, r);
      float v;
      if (d_m <= 0.0) {
        v = -1.0f;  // blocked cell: hit marker
      } else {
        // Nearest blocked centre, the off-map ring included (perpendicular distance to it).
        const double ring = std::min({c + 1.0, static_cast<double>(w - c), r + 1.0, static_cast<double>(h - r)});
        const double d = std::min(d_m * inv_res, ring);
        // Any point of this cell is at least d - sqrt(2) cells from every blocked cell square.
        v = static_cast<float>(std::max(0.0, d - kDiag));
      }
      safe_[static_cast<size_t>(r + 1) * stride_ + (c + 1)] = v;
    }
  }
}

namespace {

// Sphere tracing with an exact near-wall fallback, in padded cell coordinates:
// step = max(safe radius of the probe's cell, distance to leave the cell + eps). Far from walls the
// sphere step jumps; next to walls the walk is cell by cell (DDA-like), so no blocked cell is
// skipped and the first blocked probe lies within eps of the true entry point. The scalar and the
// SIMD versions perform the same float operations in the same order, so within one build they
// return identical ranges.
struct MarchParams {
  const float* safe;
  int stride;
  float max_x, max_y;  // clamp limits (the blocked ring)
  float ox, oy;        // ray origin [padded cells]
  float max_cells;
};

inline float march_one(const MarchParams& p, float dx, float dy) {
  constexpr float kEps = RayMarchCaster::kCellEpsilon;
  const float inv_x = 1.0f / std::max(std::abs(dx), 1e-20f), inv_y = 1.0f / std::max(std::abs(dy), 1e-20f);
  float t = 0.0f;
  while (true) {
    const float px = std::min(std::max(p.ox + t * dx, 0.0f), p.max_x);
    const float py = std::min(std::max(p.oy + t * dy, 0.0f), p.max_y);
    const float fx = std::floor(px), fy = std::floor(py);
    const float s = p.safe[static_cast<int>(fy) * p.stride + static_cast<int>(fx)];
    if (s < 0.0f) return t;                      // inside a blocked cell
    if (!(t < p.max_cells)) return p.max_cells;  // reached the range cap in free space
    const float bx = (dx > 0.0f ? (fx + 1.0f) - px : px - fx) * inv_x;
    const float by = (dy > 0.0f ? (fy + 1.0f) - py : py - fy) * inv_y;
    const float step = std::max(s, std::min(bx, by) + kEps);
    t = std::min(t + step, p.max_cells);
  }
}

// GCC 12 reports a false -Wmaybe-uninitialized inside the AVX-512 intrinsics' own
// _mm512_undefined_ps() at -O2; silence it for the kernels and their callers only.
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#endif

#if defined(__AVX512F__)
// 32 rays in lockstep as two independent 16-lane vectors; lane semantics identical to march_one.
inline void march_block32(const MarchParams& p, const float* dx_in, const float* dy_in, float* t_out) {
  const __m512 zero = _mm512_setzero_ps(), one = _mm512_set1_ps(1.0f);
  const __m512 eps = _mm512_set1_ps(RayMarchCaster::kCellEpsilon), tiny = _mm512_set1_ps(1e-20f);
  const __m512 max_x = _mm512_set1_ps(p.max_x), max_y = _mm512_set1_ps(p.max_y);
  const __m512 ox = _mm512_set1_ps(p.ox), oy = _mm512_set1_ps(p.oy), maxc = _mm512_set1_ps(p.max_cells);
  const __m512i stride = _mm512_set1_epi32(p.stride);
  __m512 dx[2], dy[2], ix[2], iy[2], t[2];
  __mmask16 act[2], hit[2], dxpos[2], dypos[2];
  for (int v = 0; v < 2; ++v) {
    dx[v] = _mm512_loadu_ps(dx_in + 16 * v);
    dy[v] = _mm512_loadu_ps(dy_in + 16 * v);
    ix[v] = _mm512_div_ps(one, _mm512_max_ps(_mm512_abs_ps(dx[v]), tiny));
    iy[v] = _mm512_div_ps(one, _mm512_max_ps(_mm512_abs_ps(dy[v]), tiny));
    dxpos[v] = _mm512_cmp_ps_mask(dx[v], zero, _CMP_GT_OQ);
    dypos[v] = _mm512_cmp_ps_mask(dy[v], zero, _CMP_GT_OQ);
    t[v] = zero;
    act[v] = 0xFFFF;
    hit[v] = 0;
  }
  while (true) {
    for (int v = 0; v < 2; ++v) {
      const __m512 px = _mm512_min_ps(_mm512_max_ps(_mm512_add_ps(ox, _mm512_mul_ps(t[v], dx[v])), zero), max_x);
      const __m512 py = _mm512_min_ps(_mm512_max_ps(_mm512_add_ps(oy, _mm512_mul_ps(t[v], dy[v])), zero), max_y);
      const __m512 fx = _mm512_roundscale_ps(px, _MM_FROUND_TO_NEG_INF | _MM_FROUND_NO_EXC);
      const __m512 fy = _mm512_roundscale_ps(py, _MM_FROUND_TO_NEG_INF | _MM_FROUND_NO_EXC);
      const __m512i idx = _mm512_add_epi32(_mm512_mullo_epi32(_mm512_cvttps_epi32(fy), stride), _mm512_cvttps_epi32(fx));
      const __m512 s = _mm512_i32gather_ps(idx, p.safe, 4);
      const __m512 bx = _mm512_mul_ps(
          _mm512_mask_blend_ps(dxpos[v], _mm512_sub_ps(px, fx), _mm512_sub_ps(_mm512_add_ps(fx, one), px)), ix[v]);
      const __m512 by = _mm512_mul_ps(
          _mm512_mask_blend_ps(dypos[v], _mm512_sub_ps(py, fy), _mm512_sub_ps(_mm512_add_ps(fy, one), py)), iy[v]);
      const __m512 step = _mm512_max_ps(s, _mm512_add_ps(_mm512_min_ps(bx, by), eps));
      const __mmask16 is_hit = _mm512_cmp_ps_mask(s, zero, _CMP_LT_OQ);
      const __mmask16 below = _mm512_cmp_ps_mask(t[v], maxc, _CMP_LT_OQ);
      hit[v] = static_cast<__mmask16>(hit[v] | (act[v] & is_hit));
      const __mmask16 adv = static_cast<__mmask16>(act[v] & ~is_hit & below);
      t[v] = _mm512_mask_blend_ps(adv, t[v], _mm512_min_ps(_mm512_add_ps(t[v], step), maxc));
      act[v] = adv;
    }
    if ((act[0] | act[1]) == 0) break;
  }
  for (int v = 0; v < 2; ++v) _mm512_storeu_ps(t_out + 16 * v, _mm512_mask_blend_ps(hit[v], maxc, t[v]));
}
#endif

#if defined(__AVX2__)
// 16 rays in lockstep as two independent 8-lane vectors (two dependency chains hide the gather
// latency). Lane semantics identical to march_one.
inline void march_block16(const MarchParams& p, const float* dx_in, const float* dy_in, float* t_out) {
  const __m256 zero = _mm256_setzero_ps(), one = _mm256_set1_ps(1.0f);
  const __m256 eps = _mm256_set1_ps(RayMarchCaster::kCellEpsilon), tiny = _mm256_set1_ps(1e-20f);
  const __m256 max_x = _mm256_set1_ps(p.max_x), max_y = _mm256_set1_ps(p.max_y);
  const __m256 ox = _mm256_set1_ps(p.ox), oy = _mm256_set1_ps(p.oy), maxc = _mm256_set1_ps(p.max_cells);
  const __m256 sign = _mm256_set1_ps(-0.0f);
  const __m256i stride = _mm256_set1_epi32(p.stride);
  __m256 dx[2], dy[2], ix[2], iy[2], t[2], act[2], hit[2], dxpos[2], dypos[2];
  for (int v = 0; v < 2; ++v) {
    dx[v] = _mm256_loadu_ps(dx_in + 8 * v);
    dy[v] = _mm256_loadu_ps(dy_in + 8 * v);
    ix[v] = _mm256_div_ps(one, _mm256_max_ps(_mm256_andnot_ps(sign, dx[v]), tiny));
    iy[v] = _mm256_div_ps(one, _mm256_max_ps(_mm256_andnot_ps(sign, dy[v]), tiny));
    dxpos[v] = _mm256_cmp_ps(dx[v], zero, _CMP_GT_OQ);
    dypos[v] = _mm256_cmp_ps(dy[v], zero, _CMP_GT_OQ);
    t[v] = zero;
    act[v] = _mm256_castsi256_ps(_mm256_set1_epi32(-1));
    hit[v] = zero;
  }
  while (true) {
    for (int v = 0; v < 2; ++v) {
      const __m256 px = _mm256_min_ps(_mm256_max_ps(_mm256_add_ps(ox, _mm256_mul_ps(t[v], dx[v])), zero), max_x);
      const __m256 py = _mm256_min_ps(_mm256_max_ps(_mm256_add_ps(oy, _mm256_mul_ps(t[v], dy[v])), zero), max_y);
      const __m256 fx = _mm256_floor_ps(px), fy = _mm256_floor_ps(py);
      const __m256i idx = _mm256_add_epi32(_mm256_mullo_epi32(_mm256_cvttps_epi32(fy), stride), _mm256_cvttps_epi32(fx));
      const __m256 s = _mm256_i32gather_ps(p.safe, idx, 4);
      const __m256 bx = _mm256_mul_ps(
          _mm256_blendv_ps(_mm256_sub_ps(px, fx), _mm256_sub_ps(_mm256_add_ps(fx, one), px), dxpos[v]), ix[v]);
      const __m256 by = _mm256_mul_ps(
          _mm256_blendv_ps(_mm256_sub_ps(py, fy), _mm256_sub_ps(_mm256_add_ps(fy, one), py), dypos[v]), iy[v]);
      const __m256 step = _mm256_max_ps(s, _mm256_add_ps(_mm256_min_ps(bx, by), eps));
      const __m256 is_hit = _mm256_cmp_ps(s, zero, _CMP_LT_OQ);
      const __m256 below = _mm256_cmp_ps(t[v], maxc, _CMP_LT_OQ);
      hit[v] = _mm256_or_ps(hit[v], _mm256_and_ps(act[v], is_hit));
      const __m256 adv = _mm256_and_ps(_mm256_andnot_ps(is_hit, act[v]), below);
      t[v] = _mm256_blendv_ps(t[v], _mm256_min_ps(_mm256_add_ps(t[v], step), maxc), adv);
      act[v] = adv;
    }
    if (_mm256_testz_ps(_mm256_or_ps(act[0], act[1]), _mm256_or_ps(act[0], act[1]))) break;
  }
  for (int v = 0; v < 2; ++v) _mm256_storeu_ps(t_out + 8 * v, _mm256_blendv_ps(maxc, t[v], hit[v]));
}
#else
inline void march_block16(const MarchParams& p, const float* dx, const float* dy, float* t_out) {
  for (int k = 0; k < 16; ++k) t_out[k] = march_one(p, dx[k], dy[k]);
}
#endif

}  // namespace

float RayMarchCaster::cast(float x, float y, float angle) const {
  const GridGeometry& g = dist_->geometry;
  double cx, cy;
  g.world_to_map_cells(x, y, &cx, &cy);
  const double a = static_cast<double>(angle) - g.origin_yaw;
  const float dx = static_cast<float>(std::cos(a)), dy = static_cast<float>(std::sin(a));
  const float max_cells = static_cast<float>(max_range_m_ / g.resolution);
  const MarchParams p{safe_.data(), stride_, pad_max_x_, pad_max_y_, static_cast<float>(cx + 1.0),
                      static_cast<float>(cy + 1.0), max_cells};
  const float t = march_one(p, dx, dy);
  return t >= max_cells ? max_range_m_ : t * static_cast<float>(g.resolution);  // as cast_fan
}

void RayMarchCaster::cast_fan(float x, float y, float theta, const float* cos_a, const float* sin_a, int n,
                              float cap_m, float* out) const {
  const GridGeometry& g = dist_->geometry;
  const float cap = std::min(cap_m, max_range_m_);
  double cx, cy;
  g.world_to_map_cells(x, y, &cx, &cy);
  const double phi = static_cast<double>(theta) - g.origin_yaw;
  const float cp = static_cast<float>(std::cos(phi)), sp = static_cast<float>(std::sin(phi));
  const float ox = static_cast<float>(cx + 1.0), oy = static_cast<float>(cy + 1.0);
  const float max_cells = static_cast<float>(cap / g.resolution);
  const float res = static_cast<float>(g.resolution);
  const MarchParams p{safe_.data(), stride_, pad_max_x_, pad_max_y_, ox, oy, max_cells};
  // Lane blocks of adjacent beams (neighbouring beams have similar lengths): 32 lanes with
  // AVX-512 (measured faster than 16 also for the sparse 54-ray fan), 16 otherwise.
#if defined(__AVX512F__)
  const int block = 32;
#else
  const int block = 16;
#endif
  alignas(64) float dx[32], dy[32], t[32];
  for (int k0 = 0; k0 < n; k0 += block) {
    const int m = std::min(block, n - k0);
    for (int k = 0; k < block; ++k) {
      const int j = k0 + std::min(k, m - 1);  // pad the tail with the last beam
      // Heading phi + a_j by the angle-sum identity (per-beam tables, no trig per ray).
      dx[k] = cp * cos_a[j] - sp * sin_a[j];
      dy[k] = sp * cos_a[j] + cp * sin_a[j];
    }
#if defined(__AVX512F__)
    if (block == 32) {
      march_block32(p, dx, dy, t);
    } else {
      march_block16(p, dx, dy, t);
    }
#else
    march_block16(p, dx, dy, t);
#endif
    for (int k = 0; k < m; ++k) out[k0 + k] = t[k] >= max_cells ? cap : t[k] * res;
  }
}

#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic pop
#endif

}  // namespace f1ope::map
