// Planar lidar model (Hokuyo of thesis §3.1.1, car beam convention): beam i at car-frame angle
// angle_min + i * angle_increment (default -135 deg + 0.25 deg * i, i = 0..1079), max range 30 m,
// optional additive Gaussian range noise; plus the thesis preprocessing of Table 3.1
// (thesis_code_differences.md §1.6/§2.2).
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "f1ope/core/frames.hpp"
#include "f1ope/map/occupancy_grid.hpp"
#include "f1ope/map/raycast.hpp"
#include "f1ope/map/scan_preprocessing.hpp"

namespace f1ope::map {

/// Documented size limit of a scan (a larger request is refused, not run for hours).
inline constexpr int kMaxLidarBeams = 10000;

struct LidarConfig {
  int num_beams = 1080;
  double angle_min_rad = -135.0 * 3.14159265358979323846 / 180.0;
  double angle_increment_rad = 0.25 * 3.14159265358979323846 / 180.0;
  double max_range_m = 30.0;
  double range_noise_std_m = 0.0;   ///< std of additive Gaussian noise (scan_noisy only)
  /// False (with a message naming the field) if a value is out of range.
  [[nodiscard]] bool validate(std::string* err) const;
  /// Car-frame angle [rad] of beam i.
  double beam_angle(int i) const { return angle_min_rad + angle_increment_rad * i; }
};

/// "1080 beams from -2.35 rad by 0.004355885078776645 rad, 30.0 m" (shortest round-trip digits:
/// identifies the fan in cache keys); the noise std is left out (estimators cast noise-free).
std::string to_string(const LidarConfig& cfg);

class Lidar {
 public:
  /// Throws ConfigError map.E401 for an invalid cfg, map.E402 when the grid (Bresenham) is null.
  /// For kRayMarch a null `dist` is computed from the grid (map.E402 if both are null).
  Lidar(LidarConfig cfg, std::shared_ptr<const OccupancyGrid> grid,
        std::shared_ptr<const DistanceField> dist, CasterKind kind = CasterKind::kRayMarch);

  /// poses: N x 3 (x [m], y [m], theta [rad]) world frame; out: N x num_beams ranges [m],
  /// row-major. OpenMP over poses; the result does not depend on the thread count.
  void scan(const Eigen::Ref<const PosesX>& poses, Eigen::Ref<RangesXf> out) const;
  /// scan() plus N(0, range_noise_std_m^2) per beam; pose i draws from Rng(derive_seed(seed, i))
  /// in beam order; clipped to [0, max_range_m].
  void scan_noisy(const Eigen::Ref<const PosesX>& poses, std::uint64_t seed,
                  Eigen::Ref<RangesXf> out) const;
  /// Arbitrary car-frame beam angles [rad], the same for every pose: out N x angles.size().
  void scan_angles(const Eigen::Ref<const PosesX>& poses,
                   const Eigen::Ref<const Eigen::VectorXf>& angles, Eigen::Ref<RangesXf> out) const;

  /// Casts num_angles beams (car-frame tables cos_a/sin_a) of one pose into out (no allocation),
  /// capped at max_range_m (<= config max range). The building block of the batch calls.
  void cast_pose(double x, double y, double theta, const float* cos_a, const float* sin_a,
                 int num_angles, float max_range_m, float* out) const;

  const LidarConfig& config() const { return cfg_; }
  CasterKind caster_kind() const { return kind_; }
  /// Car-frame beam angles [rad] (num_beams), and their float cos/sin tables.
  const Eigen::VectorXf& beam_angles() const { return angles_; }
  const Eigen::VectorXf& cos_table() const { return cos_; }
  const Eigen::VectorXf& sin_table() const { return sin_; }

 private:
  LidarConfig cfg_;
  CasterKind kind_;
  std::shared_ptr<const OccupancyGrid> grid_;
  std::shared_ptr<const DistanceField> dist_;
  std::shared_ptr<const BresenhamCaster> bresenham_;   // immutable: copies of a Lidar share it
  std::shared_ptr<const RayMarchCaster> raymarch_;
  Eigen::VectorXf angles_, cos_, sin_;
};

// Thesis preprocessing (Table 3.1, thesis_code_differences.md §1.6/§2.2): constants and the
// per-row rule in scan_preprocessing.hpp; batch forms below.

/// ranges_1080: N x B raw ranges [m] with B >= 1061 (beams of the default config; the car's
/// 1081-beam scan is accepted too) -> N x 54, column k = clip(ranges(:, 20k), 0, 10) / 10.
/// Throws ShapeError when B < 1061.
Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> preprocess_scans(
    const Eigen::Ref<const RangesXf>& ranges_1080);
/// The 54 car-frame angles (5k - 135) deg in rad.
Eigen::VectorXf preprocessed_ray_angles();
/// Fast path for rollouts: casts only the 54 kept beams 0, 20, ..., 1060 of the lidar's config
/// (default config: the angles above; a gym-style config keeps its own beam angles, as the thesis
/// code's simulated scans do), capped at min(max_range, 10 m), normalised: out N x 54 in [0, 1].
/// Equals preprocess_scans(scan(poses)) up to float rounding at the 10 m cap. No noise.
/// Throws ConfigError map.E404 if the lidar has < 1061 beams, ShapeError for a wrong out shape.
void cast_preprocessed(const Lidar& lidar, const Eigen::Ref<const PosesX>& poses,
                       Eigen::Ref<RangesXf> out_54);

}  // namespace f1ope::map
