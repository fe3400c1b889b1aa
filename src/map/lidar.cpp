// Lidar model: batch scans over poses (OpenMP), noise, thesis preprocessing (Table 3.1).
#include "f1ope/map/lidar.hpp"

#include <algorithm>
#include <array>
#include <cmath>

#include "f1ope/core/error.hpp"
#include "f1ope/core/number_format.hpp"
#include "f1ope/core/rng.hpp"
#include "f1ope/map/distance_field.hpp"

namespace f1ope::map {

std::string to_string(const LidarConfig& cfg) {
  return std::to_string(cfg.num_beams) + " beams from " + format_number(cfg.angle_min_rad) + " rad by " +
         format_number(cfg.angle_increment_rad) + " rad, " + format_number(cfg.max_range_m) + " m";
}

bool LidarConfig::validate(std::string* err) const {
  auto fail = [&](const std::string& m) {
    if (err) *err = "LidarConfig::" + m;
    return false;
  };
  if (num_beams <= 0 || num_beams > kMaxLidarBeams)
    return fail("num_beams = " + std::to_string(num_beams) + " must be in [1, " + std::to_string(kMaxLidarBeams) + "]");
  if (!std::isfinite(angle_min_rad)) return fail("angle_min_rad must be finite");
  if (!std::isfinite(angle_increment_rad) || !(angle_increment_rad >= 0.0))
    return fail("angle_increment_rad must be finite and >= 0");
  if (!std::isfinite(max_range_m) || !(max_range_m > 0.0))
    return fail("max_range_m = " + std::to_string(max_range_m) + " must be > 0");
  if (!std::isfinite(range_noise_std_m) || !(range_noise_std_m >= 0.0))
    return fail("range_noise_std_m = " + std::to_string(range_noise_std_m) + " must be >= 0");
  return true;
}

Lidar::Lidar(LidarConfig cfg, std::shared_ptr<const OccupancyGrid> grid, std::shared_ptr<const DistanceField> dist,
             CasterKind kind)
    : cfg_(cfg), kind_(kind), grid_(std::move(grid)), dist_(std::move(dist)) {
  std::string err;
  if (!cfg_.validate(&err)) F1OPE_THROW(ConfigError, "map.E401", "invalid lidar config: ", err);
  const float max_r = static_cast<float>(cfg_.max_range_m);
  if (kind_ == CasterKind::kBresenham) {
    if (!grid_) F1OPE_THROW(ConfigError, "map.E402", "Lidar: the Bresenham caster needs an occupancy grid");
    bresenham_ = std::make_shared<const BresenhamCaster>(grid_, max_r);
  } else {
    if (!dist_) {
      if (!grid_) F1OPE_THROW(ConfigError, "map.E402", "Lidar: ray marching needs a distance field or a grid");
      dist_ = std::make_shared<const DistanceField>(compute_distance_field(*grid_));
    }
    raymarch_ = std::make_shared<const RayMarchCaster>(dist_, max_r);
  }
  angles_.resize(cfg_.num_beams);
  cos_.resize(cfg_.num_beams);
  sin_.resize(cfg_.num_beams);
  for (int i = 0; i < cfg_.num_beams; ++i) {
    const double a = cfg_.beam_angle(i);
    angles_[i] = static_cast<float>(a);
    cos_[i] = static_cast<float>(std::cos(a));
    sin_[i] = static_cast<float>(std::sin(a));
  }
}

void Lidar::cast_pose(double x, double y, double theta, const float* cos_a, const float* sin_a, int num_angles,
                      float max_range_m, float* out) const {
  if (bresenham_) {
    bresenham_->cast_fan(static_cast<float>(x), static_cast<float>(y), static_cast<float>(theta), cos_a, sin_a,
                         num_angles, max_range_m, out);
  } else {
    raymarch_->cast_fan(static_cast<float>(x), static_cast<float>(y), static_cast<float>(theta), cos_a, sin_a,
                        num_angles, max_range_m, out);
  }
}

namespace {
void cast_batch(const Lidar& lidar, const Eigen::Ref<const PosesX>& poses, const float* cos_a, const float* sin_a,
                int n, float cap, Eigen::Ref<RangesXf> out) {
  const Eigen::Index rows = poses.rows();
  float* base = out.data();
  const Eigen::Index stride = out.outerStride();
  // Poses are independent: any thread count gives bit-identical results.
#pragma omp parallel for schedule(dynamic, 8)
  for (Eigen::Index i = 0; i < rows; ++i)
    lidar.cast_pose(poses(i, 0), poses(i, 1), poses(i, 2), cos_a, sin_a, n, cap, base + i * stride);
}
}  // namespace

void Lidar::scan(const Eigen::Ref<const PosesX>& poses, Eigen::Ref<RangesXf> out) const {
  F1OPE_CHECK_SIZE("Lidar::scan out rows (one per pose)", out.rows(), poses.rows());
  F1OPE_CHECK_SIZE("Lidar::scan out cols (num_beams)", out.cols(), cfg_.num_beams);
  cast_batch(*this, poses, cos_.data(), sin_.data(), cfg_.num_beams, static_cast<float>(cfg_.max_range_m), out);
}

void Lidar::scan_noisy(const Eigen::Ref<const PosesX>& poses, std::uint64_t seed, Eigen::Ref<RangesXf> out) const {
  scan(poses, out);
  if (cfg_.range_noise_std_m == 0.0) return;
  const double sigma = cfg_.range_noise_std_m, rmax = cfg_.max_range_m;
  const Eigen::Index rows = poses.rows();
#pragma omp parallel for schedule(static)
  for (Eigen::Index i = 0; i < rows; ++i) {
    Rng rng(derive_seed(seed, static_cast<std::uint64_t>(i)));
    for (int b = 0; b < cfg_.num_beams; ++b) {
      const double r = out(i, b) + sigma * rng.normal();
      out(i, b) = static_cast<float>(std::clamp(r, 0.0, rmax));
    }
  }
}

void Lidar::scan_angles(const Eigen::Ref<const PosesX>& poses, const Eigen::Ref<const Eigen::VectorXf>& angles,
                        Eigen::Ref<RangesXf> out) const {
  F1OPE_CHECK_SIZE("Lidar::scan_angles out rows (one per pose)", out.rows(), poses.rows());
  F1OPE_CHECK_SIZE("Lidar::scan_angles out cols (angles)", out.cols(), angles.size());
  const int n = static_cast<int>(angles.size());
  Eigen::VectorXf c(n), s(n);
  for (int k = 0; k < n; ++k) {
    c[k] = static_cast<float>(std::cos(static_cast<double>(angles[k])));
    s[k] = static_cast<float>(std::sin(static_cast<double>(angles[k])));
  }
  cast_batch(*this, poses, c.data(), s.data(), n, static_cast<float>(cfg_.max_range_m), out);
}

Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> preprocess_scans(
    const Eigen::Ref<const RangesXf>& ranges_1080) {
  constexpr int kLastBeam = (kPreprocessedRays - 1) * kBeamSubsample;  // 1060
  if (ranges_1080.cols() <= kLastBeam)
    F1OPE_THROW(ShapeError, "map.E403", "preprocess_scans: need at least ", kLastBeam + 1, " beams per scan, got ",
                ranges_1080.cols());
  Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> out(ranges_1080.rows(), kPreprocessedRays);
  for (Eigen::Index i = 0; i < ranges_1080.rows(); ++i)
    preprocess_scan_row(ranges_1080.row(i).data(), out.row(i).data());
  return out;
}

Eigen::VectorXf preprocessed_ray_angles() {
  Eigen::VectorXf a(kPreprocessedRays);
  for (int k = 0; k < kPreprocessedRays; ++k)
    a[k] = static_cast<float>((5.0 * k - 135.0) * 3.14159265358979323846 / 180.0);
  return a;
}

void cast_preprocessed(const Lidar& lidar, const Eigen::Ref<const PosesX>& poses, Eigen::Ref<RangesXf> out_54) {
  F1OPE_CHECK_SIZE("cast_preprocessed out rows (one per pose)", out_54.rows(), poses.rows());
  F1OPE_CHECK_SIZE("cast_preprocessed out cols", out_54.cols(), kPreprocessedRays);
  // Beams 0, 20, ..., 1060 of the lidar's own beam convention (the default config gives
  // (5k - 135) deg; a gym-style config, e.g. 4.7 rad over 1080 beams, gives its own angles).
  const LidarConfig& cfg = lidar.config();
  if (cfg.num_beams <= (kPreprocessedRays - 1) * kBeamSubsample)
    F1OPE_THROW(ConfigError, "map.E404", "cast_preprocessed: the lidar has ", cfg.num_beams,
                " beams; the preprocessing keeps beams 0, 20, ..., 1060 (needs >= 1061)");
  std::array<float, kPreprocessedRays> ca{}, sa{};
  for (int k = 0; k < kPreprocessedRays; ++k) {
    ca[static_cast<size_t>(k)] = lidar.cos_table()[k * kBeamSubsample];
    sa[static_cast<size_t>(k)] = lidar.sin_table()[k * kBeamSubsample];
  }
  const float cap = static_cast<float>(std::min(kPreprocessRange, lidar.config().max_range_m));
  cast_batch(lidar, poses, ca.data(), sa.data(), kPreprocessedRays, cap, out_54);
  const float inv = static_cast<float>(1.0 / kPreprocessRange);
  for (Eigen::Index i = 0; i < out_54.rows(); ++i)
    for (int k = 0; k < kPreprocessedRays; ++k) out_54(i, k) = std::clamp(out_54(i, k) * inv, 0.0f, 1.0f);
}

}  // namespace f1ope::map
