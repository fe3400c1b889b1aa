// Safety cone (Eq. 3.5) and body/map collision.
#include "f1ope/sim/termination.hpp"

#include <algorithm>
#include <cmath>

#include "f1ope/core/error.hpp"
#include "f1ope/core/math.hpp"

namespace f1ope::sim {

ConeRule parse_cone_rule(const std::string& name, const std::string& where) {
  if (name == "thesis") return ConeRule::kThesis;
  if (name == "thesis-code") return ConeRule::kThesisCode;
  F1OPE_THROW(ConfigError, "sim.E010", where, ": unknown cone rule '", name,
              "' (expected 'thesis' or 'thesis-code')");
}

const char* to_string(ConeRule rule) { return rule == ConeRule::kThesis ? "thesis" : "thesis-code"; }

void cone_rays(const ConeConfig& cfg, int* first, int* last, Eigen::VectorXf* weights) {
  if (cfg.rule == ConeRule::kThesisCode) {
    // thesis_code_differences.md §3.1: rays 17..35, weights cos(|(j - 9) * 5 deg|), j = 0..18.
    *first = 17;
    *last = 35;
    weights->resize(19);
    for (int j = 0; j < 19; ++j) (*weights)[j] = static_cast<float>(std::cos(deg_to_rad(std::abs(j - 9) * 5.0)));
    return;
  }
  // Eq. 3.5: every ray whose true angle (5k - 135) deg lies within +-half_angle.
  int f = -1, l = -1;
  for (int k = 0; k < kNumRays; ++k) {
    const double a = 5.0 * k - 135.0;
    if (std::abs(a) <= cfg.half_angle_deg + 1e-9) {
      if (f < 0) f = k;
      l = k;
    }
  }
  *first = f;
  *last = l;
  weights->resize(f < 0 ? 0 : l - f + 1);
  for (int k = f; f >= 0 && k <= l; ++k) (*weights)[k - f] = static_cast<float>(std::cos(deg_to_rad(5.0 * k - 135.0)));
}

namespace {
bool cone_row(const float* scan, int first, const Eigen::VectorXf& w, double threshold) {
  for (Eigen::Index j = 0; j < w.size(); ++j) {
    const double d = static_cast<double>(scan[first + j]) * kRayRangeMax;
    if (static_cast<double>(w[j]) * d < threshold) return true;
  }
  return false;
}
}  // namespace

bool cone_terminated(const float* scan54, const ConeConfig& cfg) {
  int first, last;
  Eigen::VectorXf w;
  cone_rays(cfg, &first, &last, &w);
  return cone_row(scan54, first, w, cfg.threshold_m);
}

Eigen::Array<bool, Eigen::Dynamic, 1> cone_terminated(const Eigen::Ref<const ScansXf>& scans,
                                                      const ConeConfig& cfg) {
  int first, last;
  Eigen::VectorXf w;
  cone_rays(cfg, &first, &last, &w);
  Eigen::Array<bool, Eigen::Dynamic, 1> out(scans.rows());
  for (Eigen::Index i = 0; i < scans.rows(); ++i) out[i] = cone_row(scans.row(i).data(), first, w, cfg.threshold_m);
  return out;
}

bool body_collides(const map::OccupancyGrid& grid, const Pose2& pose, double width_m, double length_m) {
  const auto& g = grid.geometry;
  // Work in map-cell coordinates (the grid may be rotated by origin_yaw): cells are unit squares.
  double cx, cy;
  g.world_to_map_cells(pose.x, pose.y, &cx, &cy);
  const double yaw = pose.theta - g.origin_yaw;
  const double ux = std::cos(yaw), uy = std::sin(yaw);  // body long axis
  const double hl = 0.5 * length_m / g.resolution, hw = 0.5 * width_m / g.resolution;
  const double ex = std::abs(ux) * hl + std::abs(uy) * hw;  // AABB half extents
  const double ey = std::abs(uy) * hl + std::abs(ux) * hw;
  const int c0 = static_cast<int>(std::floor(cx - ex)), c1 = static_cast<int>(std::floor(cx + ex));
  const int r0 = static_cast<int>(std::floor(cy - ey)), r1 = static_cast<int>(std::floor(cy + ey));
  for (int r = r0; r <= r1; ++r) {
    for (int c = c0; c <= c1; ++c) {
      if (!grid.blocked(c, r)) continue;
      // SAT: cell [c, c+1] x [r, r+1] vs the oriented rectangle. The cell axes are covered by the
      // bounding-box loop; test the rectangle's two axes.
      const double qx = c + 0.5 - cx, qy = r + 0.5 - cy;  // cell centre relative to body centre
      const double along = std::abs(qx * ux + qy * uy);
      const double across = std::abs(-qx * uy + qy * ux);
      const double cell_along = 0.5 * (std::abs(ux) + std::abs(uy));  // half cell projected
      if (along > hl + cell_along) continue;
      if (across > hw + cell_along) continue;
      return true;
    }
  }
  return false;
}

}  // namespace f1ope::sim
