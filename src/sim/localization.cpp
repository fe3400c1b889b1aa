// Monte-Carlo localisation: see include/f1ope/sim/localization.hpp.
#include "f1ope/sim/localization.hpp"

#include <omp.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>

#include "f1ope/core/error.hpp"
#include "f1ope/core/math.hpp"

namespace f1ope::sim {

namespace {

constexpr double kSqrt2Pi = 2.50662827463100050242;
constexpr int kMaxBeamsOnStack = 256;

template <typename T>
void check_field(std::ostringstream& os, bool& ok, const char* name, T value, bool good,
                 const char* constraint) {
  if (good || !ok) return;
  ok = false;
  os << "Invalid configuration. MclConfig::" << name << " = " << value
     << ". Violated constraint: " << constraint;
}

bool finite(double v) { return std::isfinite(v); }

}  // namespace

bool MclConfig::validate(std::string* err) const {
  std::ostringstream os;
  bool ok = true;
  check_field(os, ok, "num_particles", num_particles, num_particles >= 1 && num_particles <= kMaxParticles,
              "in [1, 100000]");
  check_field(os, ok, "num_beams_used", num_beams_used, num_beams_used >= 1 && num_beams_used <= map::kMaxLidarBeams,
              "in [1, 10000]");
  check_field(os, ok, "range_max_m", range_max_m, finite(range_max_m) && range_max_m > 0, "> 0");
  check_field(os, ok, "lidar_offset_x_m", lidar_offset_x_m, finite(lidar_offset_x_m), "finite");
  check_field(os, ok, "z_hit", z_hit, finite(z_hit) && z_hit >= 0, ">= 0");
  check_field(os, ok, "z_short", z_short, finite(z_short) && z_short >= 0, ">= 0");
  check_field(os, ok, "z_max", z_max, finite(z_max) && z_max >= 0, ">= 0");
  check_field(os, ok, "z_rand", z_rand, finite(z_rand) && z_rand >= 0, ">= 0");
  const double zsum = z_hit + z_short + z_max + z_rand;
  check_field(os, ok, "z_hit + z_short + z_max + z_rand", zsum, finite(zsum) && zsum > 0, "> 0");
  check_field(os, ok, "sigma_hit_m", sigma_hit_m, finite(sigma_hit_m) && sigma_hit_m > 0, "> 0");
  check_field(os, ok, "lambda_short", lambda_short, finite(lambda_short) && lambda_short > 0,
              "> 0");
  check_field(os, ok, "squash_factor", squash_factor, finite(squash_factor) && squash_factor >= 1,
              ">= 1");
  check_field(os, ok, "alpha1", alpha1, finite(alpha1) && alpha1 >= 0, ">= 0");
  check_field(os, ok, "alpha2", alpha2, finite(alpha2) && alpha2 >= 0, ">= 0");
  check_field(os, ok, "alpha3", alpha3, finite(alpha3) && alpha3 >= 0, ">= 0");
  check_field(os, ok, "alpha4", alpha4, finite(alpha4) && alpha4 >= 0, ">= 0");
  check_field(os, ok, "alpha_lateral", alpha_lateral, finite(alpha_lateral) && alpha_lateral >= 0, ">= 0");
  check_field(os, ok, "dispersion_x_m", dispersion_x_m, finite(dispersion_x_m) && dispersion_x_m >= 0,
              ">= 0");
  check_field(os, ok, "dispersion_y_m", dispersion_y_m, finite(dispersion_y_m) && dispersion_y_m >= 0,
              ">= 0");
  check_field(os, ok, "dispersion_theta_rad", dispersion_theta_rad,
              finite(dispersion_theta_rad) && dispersion_theta_rad >= 0, ">= 0");
  check_field(os, ok, "update_min_dist_m", update_min_dist_m,
              finite(update_min_dist_m) && update_min_dist_m >= 0, ">= 0");
  check_field(os, ok, "update_min_angle_rad", update_min_angle_rad,
              finite(update_min_angle_rad) && update_min_angle_rad >= 0, ">= 0");
  check_field(os, ok, "resample_ess_fraction", resample_ess_fraction,
              resample_ess_fraction > 0 && resample_ess_fraction <= 1, "in (0, 1]");
  check_field(os, ok, "init_std_xy_m", init_std_xy_m, finite(init_std_xy_m) && init_std_xy_m >= 0,
              ">= 0");
  check_field(os, ok, "init_std_theta_rad", init_std_theta_rad,
              finite(init_std_theta_rad) && init_std_theta_rad >= 0, ">= 0");
  if (!ok && err) *err = os.str();
  return ok;
}

MonteCarloLocalizer::MonteCarloLocalizer(MclConfig cfg,
                                         std::shared_ptr<const map::OccupancyGrid> grid,
                                         std::shared_ptr<const map::DistanceField> field,
                                         const Eigen::Ref<const Eigen::VectorXf>& scan_angles_rad)
    : cfg_(cfg), grid_(std::move(grid)), field_(std::move(field)) {
  std::string err;
  if (!cfg_.validate(&err)) F1OPE_THROW(ConfigError, "sim.E500", err);
  if (!grid_ || !field_)
    F1OPE_THROW(ConfigError, "sim.E501", "MonteCarloLocalizer: the occupancy grid and the distance "
                "field must both be given (got a null pointer)");
  const auto& gg = grid_->geometry;
  const auto& fg = field_->geometry;
  if (gg.width != fg.width || gg.height != fg.height || gg.resolution != fg.resolution ||
      gg.origin_x != fg.origin_x || gg.origin_y != fg.origin_y || gg.origin_yaw != fg.origin_yaw ||
      field_->dist_m.size() != static_cast<size_t>(fg.width) * static_cast<size_t>(fg.height) ||
      fg.width <= 0 || fg.height <= 0 || !(fg.resolution > 0))
    F1OPE_THROW(ConfigError, "sim.E502", "MonteCarloLocalizer: distance field ", fg.width, "x",
                fg.height, " (", field_->dist_m.size(), " values) does not match the occupancy grid ",
                gg.width, "x", gg.height, " '", grid_->source, "'");
  full_scan_size_ = static_cast<int>(scan_angles_rad.size());
  if (full_scan_size_ < cfg_.num_beams_used)
    F1OPE_THROW(ConfigError, "sim.E503", "MonteCarloLocalizer: MclConfig::num_beams_used = ",
                cfg_.num_beams_used, " exceeds the ", full_scan_size_, " beams of the scan");
  for (int i = 0; i < full_scan_size_; ++i)
    if (!std::isfinite(scan_angles_rad[i]))
      F1OPE_THROW(ConfigError, "sim.E503", "MonteCarloLocalizer: scan angle ", i, " is not finite");
  // Evenly spread beams by index over the full scan (the car's ANGLE_STEP downsampling).
  const int m = cfg_.num_beams_used;
  beam_indices_.resize(static_cast<size_t>(m));
  beam_angles_.resize(m);
  for (int k = 0; k < m; ++k) {
    const int idx = m == 1 ? full_scan_size_ / 2
                           : static_cast<int>(std::lround(static_cast<double>(k) *
                                                          (full_scan_size_ - 1) / (m - 1)));
    beam_indices_[static_cast<size_t>(k)] = idx;
    beam_angles_[k] = scan_angles_rad[idx];
  }
  const double zsum = cfg_.z_hit + cfg_.z_short + cfg_.z_max + cfg_.z_rand;
  w_hit_ = cfg_.z_hit / zsum;
  w_short_ = cfg_.z_short / zsum;
  w_max_ = cfg_.z_max / zsum;
  w_rand_ = cfg_.z_rand / zsum;
  beam_cos_.resize(static_cast<size_t>(m));
  beam_sin_.resize(static_cast<size_t>(m));
  for (int k = 0; k < m; ++k) {
    beam_cos_[static_cast<size_t>(k)] = std::cos(beam_angles_[k]);
    beam_sin_[static_cast<size_t>(k)] = std::sin(beam_angles_[k]);
  }
  if (cfg_.caster == map::CasterKind::kRayMarch)
    raymarch_ = std::make_shared<const map::RayMarchCaster>(field_, static_cast<float>(cfg_.range_max_m));
  else
    bresenham_ = std::make_shared<const map::BresenhamCaster>(grid_, static_cast<float>(cfg_.range_max_m));

  // Normalisers of the truncated hit Gaussian and of the short exponential as functions of z*,
  // tabulated on a fine grid (linear interpolation) to avoid two erf per beam.
  const int nt = kNormTableSize;
  hit_norm_.resize(nt + 1);
  short_norm_.resize(nt + 1);
  const double zmax = cfg_.range_max_m, s = cfg_.sigma_hit_m, lam = cfg_.lambda_short;
  for (int i = 0; i <= nt; ++i) {
    const double zs = zmax * i / nt;
    // eta = 1 / integral_0^zmax N(z; z*, s^2) dz  (Probabilistic Robotics Eq. 6.6)
    const double mass = 0.5 * (std::erf((zmax - zs) / (s * std::sqrt(2.0))) -
                               std::erf((0.0 - zs) / (s * std::sqrt(2.0))));
    hit_norm_[i] = 1.0 / (mass * s * kSqrt2Pi);
    // eta = 1 / (1 - exp(-lambda z*))  (Eq. 6.9); 0 for z* = 0 (no short readings possible)
    short_norm_[i] = zs > 0 ? lam / (1.0 - std::exp(-lam * zs)) : 0.0;
  }
  hit_norm_f_.assign(hit_norm_.begin(), hit_norm_.end());
  short_norm_f_.assign(short_norm_.begin(), short_norm_.end());

  const Eigen::Index n = cfg_.num_particles;
  particles_ = PosesX::Zero(n, 3);
  weights_ = Eigen::VectorXd::Constant(n, 1.0 / static_cast<double>(n));
  log_lik_ = Eigen::VectorXd::Zero(n);
  scratch_ = PosesX::Zero(n, 3);
}

namespace {
Eigen::VectorXf lidar_angles(const map::LidarConfig& lidar) {
  std::string err;
  if (!lidar.validate(&err)) F1OPE_THROW(ConfigError, "sim.E503", "MonteCarloLocalizer: lidar: ", err);
  Eigen::VectorXf a(lidar.num_beams);
  for (int i = 0; i < lidar.num_beams; ++i) a[i] = static_cast<float>(lidar.beam_angle(i));
  return a;
}
}  // namespace

MonteCarloLocalizer::MonteCarloLocalizer(MclConfig cfg,
                                         std::shared_ptr<const map::OccupancyGrid> grid,
                                         std::shared_ptr<const map::DistanceField> field,
                                         const map::LidarConfig& lidar)
    : MonteCarloLocalizer(cfg, std::move(grid), std::move(field), lidar_angles(lidar)) {}

void MonteCarloLocalizer::reset(const Pose2& g, Rng& rng) {
  const Eigen::Index n = particles_.rows();
  for (Eigen::Index i = 0; i < n; ++i) {
    const double ex = rng.normal(), ey = rng.normal(), et = rng.normal();
    particles_(i, 0) = g.x + cfg_.init_std_xy_m * ex;
    particles_(i, 1) = g.y + cfg_.init_std_xy_m * ey;
    particles_(i, 2) = wrap_to_2pi(g.theta + cfg_.init_std_theta_rad * et);
  }
  weights_.setConstant(1.0 / static_cast<double>(n));
  moved_dist_ = moved_angle_ = 0.0;
  have_update_ = false;
}

void MonteCarloLocalizer::set_particles(const Eigen::Ref<const PosesX>& p) {
  if (p.rows() != particles_.rows())
    F1OPE_THROW(ShapeError, "sim.E505", "MonteCarloLocalizer::set_particles: expected ",
                particles_.rows(), " rows (MclConfig::num_particles), got ", p.rows());
  for (Eigen::Index i = 0; i < p.rows(); ++i) {
    particles_(i, 0) = p(i, 0);
    particles_(i, 1) = p(i, 1);
    particles_(i, 2) = wrap_to_2pi(p(i, 2));
  }
  weights_.setConstant(1.0 / static_cast<double>(p.rows()));
  moved_dist_ = moved_angle_ = 0.0;
  have_update_ = false;
}

void MonteCarloLocalizer::predict(const Pose2& a, const Pose2& b, Rng& rng) {
  // Odometry increment (Probabilistic Robotics Table 5.6), robust to reversing: a backward step
  // is a negative translation along the heading, not a half-turn.
  const double dx = b.x - a.x, dy = b.y - a.y;
  double trans = std::hypot(dx, dy);
  double rot1 = 0.0;
  if (trans > 1e-4) {
    rot1 = wrap_to_pi(std::atan2(dy, dx) - a.theta);
    if (std::abs(rot1) > 0.5 * kPi) {  // moving backwards
      rot1 = wrap_to_pi(rot1 + kPi);
      trans = -trans;
    }
  }
  const double rot2 = wrap_to_pi(b.theta - a.theta - rot1);
  const double t2 = trans * trans, r1 = rot1 * rot1, r2 = rot2 * rot2;
  const double sd_rot1 = std::sqrt(cfg_.alpha1 * r1 + cfg_.alpha2 * t2);
  const double sd_trans = std::sqrt(cfg_.alpha3 * t2 + cfg_.alpha4 * (r1 + r2));
  const double sd_rot2 = std::sqrt(cfg_.alpha1 * r2 + cfg_.alpha2 * t2);
  const double sd_lat = std::sqrt(cfg_.alpha_lateral) * std::abs(trans);
  const Eigen::Index n = particles_.rows();
  for (Eigen::Index i = 0; i < n; ++i) {
    // Fixed draw order per particle: rot1, trans, rot2, dispersion x, y (+ sideways), theta.
    const double h_rot1 = rot1 - sd_rot1 * rng.normal();
    const double h_trans = trans - sd_trans * rng.normal();
    const double h_rot2 = rot2 - sd_rot2 * rng.normal();
    const double ex = cfg_.dispersion_x_m * rng.normal();
    const double ey = std::hypot(cfg_.dispersion_y_m, sd_lat) * rng.normal();
    const double et = cfg_.dispersion_theta_rad * rng.normal();
    const double th = particles_(i, 2);
    const double c = std::cos(th), s = std::sin(th);
    const double ch = std::cos(h_rot1), sh = std::sin(h_rot1);  // heading th + rot1 by angle sum
    particles_(i, 0) += h_trans * (c * ch - s * sh) + c * ex - s * ey;
    particles_(i, 1) += h_trans * (s * ch + c * sh) + s * ex + c * ey;
    particles_(i, 2) = wrap_to_2pi(th + h_rot1 + h_rot2 + et);
  }
  moved_dist_ += std::abs(trans);
  moved_angle_ += std::abs(wrap_to_pi(b.theta - a.theta));
}

double MonteCarloLocalizer::beam_probability(double z, double zs) const {
  const double zmax = cfg_.range_max_m;
  zs = std::clamp(zs, 0.0, zmax);
  const bool is_max = !(z > 0.0) || !std::isfinite(z) || z >= zmax;
  if (is_max) z = zmax;
  // Interpolated normalisers at z*.
  const double u = zs / zmax * kNormTableSize;
  const int i0 = std::min(static_cast<int>(u), kNormTableSize - 1);
  const double f = u - i0;
  const double eta_hit = hit_norm_[i0] + f * (hit_norm_[i0 + 1] - hit_norm_[i0]);
  const double eta_short = short_norm_[i0] + f * (short_norm_[i0 + 1] - short_norm_[i0]);
  const double e = (z - zs) / cfg_.sigma_hit_m;
  double p = w_hit_ * eta_hit * std::exp(-0.5 * e * e);               // Eq. 6.4
  if (z <= zs) p += w_short_ * eta_short * std::exp(-cfg_.lambda_short * z);  // Eq. 6.7
  if (is_max) p += w_max_;                                             // Eq. 6.10 (point mass)
  else p += w_rand_ / zmax;                                            // Eq. 6.11
  return p;
}

void MonteCarloLocalizer::log_likelihoods(const Eigen::Ref<const PosesX>& poses,
                                          const Eigen::Ref<const Eigen::VectorXf>& ranges,
                                          Eigen::Ref<Eigen::VectorXd> out) const {
  if (ranges.size() != full_scan_size_)
    F1OPE_THROW(ShapeError, "sim.E504", "MonteCarloLocalizer: scan has ", ranges.size(),
                " ranges, expected ", full_scan_size_, " (one per scan angle)");
  if (out.size() != poses.rows())
    F1OPE_THROW(ShapeError, "sim.E504", "MonteCarloLocalizer::log_likelihoods: out has ",
                out.size(), " entries, expected ", poses.rows(), " (one per pose)");
  const int m = cfg_.num_beams_used;
  // Measured ranges of the used beams; no-return readings (non-finite, <= 0, >= max) -> max.
  const float zmax = static_cast<float>(cfg_.range_max_m);
  float zbuf[kMaxBeamsOnStack];
  unsigned char maxbuf[kMaxBeamsOnStack];
  std::vector<float> zheap;
  std::vector<unsigned char> maxheap;
  float* z = zbuf;
  unsigned char* is_max = maxbuf;
  if (m > kMaxBeamsOnStack) {
    zheap.resize(static_cast<size_t>(m));
    maxheap.resize(static_cast<size_t>(m));
    z = zheap.data();
    is_max = maxheap.data();
  }
  for (int k = 0; k < m; ++k) {
    const float r = ranges[beam_indices_[static_cast<size_t>(k)]];
    const bool mx = !(r > 0.0f) || !std::isfinite(r) || r >= zmax;
    is_max[k] = mx ? 1 : 0;
    z[k] = mx ? zmax : r;
  }
  // Float kernel of beam_probability() (same formula and tables), then log.
  const float w_hit = static_cast<float>(w_hit_), w_short = static_cast<float>(w_short_);
  const float p_max = static_cast<float>(w_max_), p_rand = static_cast<float>(w_rand_ / cfg_.range_max_m);
  const float inv_sigma = static_cast<float>(1.0 / cfg_.sigma_hit_m);
  const float lam = static_cast<float>(cfg_.lambda_short);
  const float to_bin = static_cast<float>(kNormTableSize / cfg_.range_max_m);
  const float* hit_norm = hit_norm_f_.data();
  const float* short_norm = short_norm_f_.data();
  const double inv_squash = 1.0 / cfg_.squash_factor;
  const double off = cfg_.lidar_offset_x_m;
  const Eigen::Index n = poses.rows();
  const bool par = cfg_.use_openmp && !omp_in_parallel() && n >= 32;
#pragma omp parallel for schedule(static) if (par)
  for (Eigen::Index i = 0; i < n; ++i) {
    float zs_stack[kMaxBeamsOnStack];
    std::vector<float> zs_heap;
    float* expected = zs_stack;
    if (m > kMaxBeamsOnStack) {
      zs_heap.resize(static_cast<size_t>(m));
      expected = zs_heap.data();
    }
    const double th = poses(i, 2);
    double lx = poses(i, 0), ly = poses(i, 1);
    if (off != 0.0) {
      lx += off * std::cos(th);
      ly += off * std::sin(th);
    }
    if (raymarch_)
      raymarch_->cast_fan(static_cast<float>(lx), static_cast<float>(ly), static_cast<float>(th),
                          beam_cos_.data(), beam_sin_.data(), m, expected);
    else
      bresenham_->cast_fan(static_cast<float>(lx), static_cast<float>(ly), static_cast<float>(th),
                           beam_cos_.data(), beam_sin_.data(), m, expected);
    // prod_k p_k in double, one log per 32 beams (p_k >= z_rand / z_max, so no underflow).
    double ll = 0.0, prod = 1.0;
    for (int k = 0; k < m; ++k) {
      const float zs = std::min(std::max(expected[k], 0.0f), zmax);
      const float u = zs * to_bin;
      const int i0 = std::min(static_cast<int>(u), kNormTableSize - 1);
      const float f = u - static_cast<float>(i0);
      const float eta_hit = hit_norm[i0] + f * (hit_norm[i0 + 1] - hit_norm[i0]);
      const float e = (z[k] - zs) * inv_sigma;
      float p = w_hit * eta_hit * std::exp(-0.5f * e * e);                    // Eq. 6.4
      if (z[k] <= zs) {
        const float eta_short = short_norm[i0] + f * (short_norm[i0 + 1] - short_norm[i0]);
        p += w_short * eta_short * std::exp(-lam * z[k]);                     // Eq. 6.7
      }
      p += is_max[k] ? p_max : p_rand;                                        // Eq. 6.10, 6.11
      prod *= static_cast<double>(p);
      if ((k & 31) == 31) {
        ll += std::log(std::max(prod, 1e-300));
        prod = 1.0;
      }
    }
    ll += std::log(std::max(prod, 1e-300));
    out[i] = ll * inv_squash;  // squash: prod p^(1/squash)
  }
}

MclUpdateResult MonteCarloLocalizer::update(const Eigen::Ref<const Eigen::VectorXf>& ranges,
                                            Rng& rng) {
  MclUpdateResult res;
  if (ranges.size() != full_scan_size_)
    F1OPE_THROW(ShapeError, "sim.E504", "MonteCarloLocalizer: scan has ", ranges.size(),
                " ranges, expected ", full_scan_size_, " (one per scan angle)");
  if (have_update_ && moved_dist_ < cfg_.update_min_dist_m &&
      moved_angle_ < cfg_.update_min_angle_rad) {
    res.ess_before = effective_sample_size();
    return res;
  }
  log_likelihoods(particles_, ranges, log_lik_);
  const Eigen::Index n = particles_.rows();
  // w_i <- w_i * L_i, normalised in log space (serial, fixed order).
  double lmax = -std::numeric_limits<double>::infinity();
  double lsum = 0.0, lbest = -std::numeric_limits<double>::infinity();
  for (Eigen::Index i = 0; i < n; ++i) {
    lsum += log_lik_[i];
    lbest = std::max(lbest, log_lik_[i]);
    log_lik_[i] += std::log(weights_[i]);
    lmax = std::max(lmax, log_lik_[i]);
  }
  double total = 0.0;
  for (Eigen::Index i = 0; i < n; ++i) {
    weights_[i] = std::exp(log_lik_[i] - lmax);
    total += weights_[i];
  }
  if (!(total > 0.0) || !std::isfinite(total)) {
    weights_.setConstant(1.0 / static_cast<double>(n));
  } else {
    weights_ /= total;
  }
  res.integrated = true;
  res.mean_log_likelihood = lsum / static_cast<double>(n);
  res.max_log_likelihood = lbest;
  res.ess_before = effective_sample_size();
  if (res.ess_before < cfg_.resample_ess_fraction * static_cast<double>(n)) {
    resample_low_variance(rng);
    res.resampled = true;
  }
  moved_dist_ = moved_angle_ = 0.0;
  have_update_ = true;
  ++num_updates_;
  return res;
}

void MonteCarloLocalizer::resample_low_variance(Rng& rng) {
  // Probabilistic Robotics Table 4.4: one uniform offset, N equally spaced pointers.
  const Eigen::Index n = particles_.rows();
  const double step = 1.0 / static_cast<double>(n);
  const double r = rng.uniform() * step;
  double c = weights_[0];
  Eigen::Index i = 0;
  for (Eigen::Index m = 0; m < n; ++m) {
    const double u = r + static_cast<double>(m) * step;
    while (u > c && i < n - 1) c += weights_[++i];
    scratch_.row(m) = particles_.row(i);
  }
  particles_.swap(scratch_);
  weights_.setConstant(step);
}

Pose2 MonteCarloLocalizer::estimate() const {
  double sx = 0, sy = 0, ss = 0, sc = 0;
  for (Eigen::Index i = 0; i < particles_.rows(); ++i) {
    const double w = weights_[i];
    sx += w * particles_(i, 0);
    sy += w * particles_(i, 1);
    ss += w * std::sin(particles_(i, 2));
    sc += w * std::cos(particles_(i, 2));
  }
  return Pose2{sx, sy, wrap_to_2pi(std::atan2(ss, sc))};
}

Eigen::Matrix3d MonteCarloLocalizer::covariance() const {
  const Pose2 mu = estimate();
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  for (Eigen::Index i = 0; i < particles_.rows(); ++i) {
    const Eigen::Vector3d d(particles_(i, 0) - mu.x, particles_(i, 1) - mu.y,
                            wrap_to_pi(particles_(i, 2) - mu.theta));
    cov.noalias() += weights_[i] * d * d.transpose();
  }
  return cov;
}

double MonteCarloLocalizer::effective_sample_size() const {
  double s2 = 0.0;
  for (Eigen::Index i = 0; i < weights_.size(); ++i) s2 += weights_[i] * weights_[i];
  return 1.0 / s2;
}

}  // namespace f1ope::sim
