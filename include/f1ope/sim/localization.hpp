// Monte-Carlo localisation (particle filter) of the F1TENTH car's stack (thesis §3.1.2: "the
// particle filter computes the pose by ray-casting from each particle in a particle cloud ...
// [WK18]"). The emulated `real` world runs this filter on its noisy lidar scans and noisy
// odometry, so pose-estimation error — and its failures at speed — emerge from sensor noise,
// odometry slip, map mismatch and timing instead of being scripted.
//
// Algorithm (Thrun, Burgard, Fox, "Probabilistic Robotics", 2005, Table 8.2 MCL):
//   predict: every particle is moved by sample_motion_model_odometry (Table 5.6) with noise
//            parameters alpha1..alpha4, plus a small constant dispersion per call (as the car's
//            particle_filter, Walsh & Karaman 2018, adds MOTION_DISPERSION_{X,Y,THETA});
//   update:  every particle casts `num_beams_used` beams of the scan against the map (ray
//            marching on the distance field, no lookup table) and is weighted by the beam model
//            (Table 6.1): p(z|z*) = z_hit p_hit + z_short p_short + z_max p_max + z_rand p_rand.
//            The per-scan likelihood prod_k p(z_k|z*_k) is raised to 1/squash_factor (the car's
//            "squash factor" for correlated beams) and multiplied into the weights;
//   resample: low-variance (systematic) resampling (Table 4.4) when the effective sample size
//            1 / sum w_i^2 falls below resample_ess_fraction * N.
// Determinism: all randomness is drawn from the caller's Rng in a fixed order (particle 0..N-1);
// only the pure weight computation runs in parallel (OpenMP over particles, one double per
// particle, normalisation serial), so results are bit-identical for any thread count.
//
// Budget: the real world updates at the lidar rate (~35 Hz) in every episode. The defaults
// (64 particles x 16 beams = 1024 casts; the ray marcher's 16-lane fan costs ~37 ns per cast on
// the lab map) measured ~65-75 us CPU per predict+update+estimate on one core of a loaded
// 2-core machine (bench/localization_benchmark.cpp): ~40 s CPU for ~580 000 scans. The car's own
// configuration (4000 particles x 60 beams) is available by setting the fields (~11 ms/update).
// The truncation normalisers of p_hit and p_short are tabulated over z* (1000 bins, linear
// interpolation, relative error < 2e-5) so the update needs no erf.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "f1ope/core/frames.hpp"
#include "f1ope/core/rng.hpp"
#include "f1ope/map/lidar.hpp"
#include "f1ope/map/occupancy_grid.hpp"
#include "f1ope/map/raycast.hpp"

namespace f1ope::sim {

/// Parameters of the particle filter. Defaults: the car's beam-model constants (mit-racecar
/// particle_filter: z_hit 0.75, z_short 0.01, z_max 0.07, z_rand 0.12, squash 2.2, max range
/// 10 m) with a particle/beam budget reduced for speed (car: 4000 particles, every 18th beam ~ 60
/// beams). With 64 particles x 16 beams the car's sigma_hit (8 px = 0.4 m on its 0.05 m map) is
/// too flat to pin the pose (static error ~6 cm); sigma_hit 0.1 m gives ~2-3 cm, see the tests.
/// Documented size limit of the particle filter (a larger request is refused, not run for hours).
inline constexpr int kMaxParticles = 100000;

struct MclConfig {
  int num_particles = 64;         ///< N, >= 1.
  /// Beams of the full scan used per update, evenly spread by index, >= 1. Multiples of 16 use
  /// the ray marcher's 16-lane fan fully (18 beams cost as much as 32).
  int num_beams_used = 16;
  double range_max_m = 10.0;      ///< [m] readings >= this (or non-finite / <= 0) count as "max".
  double lidar_offset_x_m = 0.0;  ///< [m] lidar position ahead of the pose reference point.
  /// Caster for the expected ranges: ray marching on the distance field (range_libc "RM", the
  /// fast default) or exact DDA traversal of the grid (slower, for reference runs).
  map::CasterKind caster = map::CasterKind::kRayMarch;

  // Beam model mixture (Probabilistic Robotics §6.3). Weights >= 0 with a positive sum; they
  // are divided by their sum (the car's constants sum to 0.95 and its table is renormalised).
  double z_hit = 0.75;
  double z_short = 0.01;
  double z_max = 0.07;
  double z_rand = 0.12;
  double sigma_hit_m = 0.1;       ///< [m] std of the hit Gaussian around the cast range.
  double lambda_short = 0.25;     ///< [1/m] rate of the exponential "short" component.
  double squash_factor = 2.2;     ///< scan likelihood raised to 1/squash_factor, >= 1.

  // Odometry motion model (Probabilistic Robotics Table 5.6): rot1, trans, rot2 noise variances
  // alpha1 rot^2 + alpha2 trans^2 (rotations) and alpha3 trans^2 + alpha4 (rot1^2 + rot2^2) (trans).
  double alpha1 = 0.05;           ///< rotation noise from rotation.
  double alpha2 = 0.05;           ///< rotation noise from translation [rad^2/m^2].
  double alpha3 = 0.05;           ///< translation noise from translation.
  double alpha4 = 0.01;           ///< translation noise from rotation [m^2/rad^2].
  /// Sideways noise from translation: std sqrt(alpha_lateral) |trans| across the particle's
  /// heading. Wheel odometry has no lateral velocity, but a sliding car (slip angle beta) moves
  /// sin(beta) |trans| sideways; without this term the cloud cannot follow a power slide.
  double alpha_lateral = 0.1;
  // Constant dispersion per predict call (car-frame std), keeps a static cloud alive.
  double dispersion_x_m = 0.01;
  double dispersion_y_m = 0.005;
  double dispersion_theta_rad = 0.01;

  /// Skip the sensor update unless the odometry moved at least this far since the last update
  /// (AMCL update_min_d / update_min_a); 0 = update on every scan, as the car's filter does.
  double update_min_dist_m = 0.0;
  double update_min_angle_rad = 0.0;
  double resample_ess_fraction = 0.5;  ///< resample when ESS < fraction * N, in (0, 1].
  double init_std_xy_m = 0.15;         ///< [m] spread of reset() around the guess.
  double init_std_theta_rad = 0.1;     ///< [rad]
  /// Parallelise the weight computation over particles (ignored inside a parallel region and
  /// below 32 particles). Off by default: the worlds run episodes in parallel, and a fork/join
  /// per 30-us update on a loaded machine costs far more than it saves.
  bool use_openmp = false;

  /// True if every field is in range; otherwise false and *err (if given) names the field,
  /// its value and the violated constraint.
  [[nodiscard]] bool validate(std::string* err) const;
};

/// Outcome of one sensor update (data, not an error).
struct MclUpdateResult {
  bool integrated = false;    ///< false: skipped by update_min_dist_m / update_min_angle_rad.
  bool resampled = false;
  double ess_before = 0.0;    ///< effective sample size after weighting, before resampling.
  double mean_log_likelihood = 0.0;  ///< mean over particles of the (squashed) scan log-likelihood.
  double max_log_likelihood = 0.0;   ///< best particle's (squashed) scan log-likelihood.
};

/// The particle filter. Model/data split: the map and caster are shared and immutable; the
/// particle set is the mutable state. Copyable (copies share the map).
class MonteCarloLocalizer {
 public:
  /// grid/field: the map the filter localises against (same geometry; the field is what the
  /// ray marcher steps on). scan_angles_rad: angle of every beam of the FULL scan (car frame,
  /// 0 = ahead, positive left), in the order of the ranges passed to update(); the filter uses
  /// num_beams_used of them, evenly spaced by index. Throws ConfigError (sim.E500..E503) for an
  /// invalid config, ShapeError/ConfigError for missing maps or too few beams.
  MonteCarloLocalizer(MclConfig cfg, std::shared_ptr<const map::OccupancyGrid> grid,
                      std::shared_ptr<const map::DistanceField> field,
                      const Eigen::Ref<const Eigen::VectorXf>& scan_angles_rad);
  /// Same, with the scan angles of a lidar configuration (beam i at lidar.beam_angle(i)).
  MonteCarloLocalizer(MclConfig cfg, std::shared_ptr<const map::OccupancyGrid> grid,
                      std::shared_ptr<const map::DistanceField> field,
                      const map::LidarConfig& lidar);

  /// Draws N particles around the guess (Gaussian, init_std_*), equal weights.
  void reset(const Pose2& initial_guess, Rng& rng);
  /// Sets the particle set explicitly (N x 3, world frame, theta any value); equal weights.
  /// Throws ShapeError if the row count differs from num_particles.
  void set_particles(const Eigen::Ref<const PosesX>& particles);

  /// Moves every particle by the odometry increment odom_prev -> odom_now (both in the odometry
  /// frame, e.g. integrated wheel speed and steering), Table 5.6 plus dispersion.
  void predict(const Pose2& odom_prev, const Pose2& odom_now, Rng& rng);

  /// Weights the particles by a full scan (ranges [m], one per scan angle given at
  /// construction) and resamples if the ESS is low. Throws ShapeError on a size mismatch.
  MclUpdateResult update(const Eigen::Ref<const Eigen::VectorXf>& ranges_full_scan, Rng& rng);

  /// Weighted mean pose; theta by circular mean, in [0, 2pi).
  Pose2 estimate() const;
  /// Weighted covariance of (x, y, theta) about estimate() (theta residuals wrapped).
  Eigen::Matrix3d covariance() const;
  /// 1 / sum w_i^2 of the current normalised weights.
  double effective_sample_size() const;

  /// Pure sensor model: squashed scan log-likelihood of each pose (N x 3) for a full scan.
  /// out must have N entries. This is the parallel kernel of update(); exposed for tests.
  void log_likelihoods(const Eigen::Ref<const PosesX>& poses,
                       const Eigen::Ref<const Eigen::VectorXf>& ranges_full_scan,
                       Eigen::Ref<Eigen::VectorXd> out) const;
  /// Beam-model density p(z | z*) of one reading z given the expected range z* (both [m]).
  double beam_probability(double z, double z_expected) const;

  const MclConfig& config() const { return cfg_; }
  const PosesX& particles() const { return particles_; }        ///< N x 3, theta in [0, 2pi).
  const Eigen::VectorXd& weights() const { return weights_; }   ///< N, sums to 1.
  const std::vector<int>& beam_indices() const { return beam_indices_; }  ///< used scan indices.
  std::int64_t num_updates() const { return num_updates_; }     ///< integrated updates so far.

 private:
  void resample_low_variance(Rng& rng);

  MclConfig cfg_;
  std::shared_ptr<const map::OccupancyGrid> grid_;
  std::shared_ptr<const map::DistanceField> field_;
  std::shared_ptr<const map::RayMarchCaster> raymarch_;   // one of the two, per cfg_.caster
  std::shared_ptr<const map::BresenhamCaster> bresenham_;
  std::vector<int> beam_indices_;   // indices into the full scan
  Eigen::VectorXf beam_angles_;     // their angles [rad]
  std::vector<float> beam_cos_, beam_sin_;  // car-frame beam direction tables for cast_fan
  double w_hit_ = 0, w_short_ = 0, w_max_ = 0, w_rand_ = 0;  // mixture weights / their sum
  static constexpr int kNormTableSize = 1000;  // z* bins of the beam-model normalisers
  std::vector<double> hit_norm_;    // eta_hit(z*) / (sigma sqrt(2 pi)), kNormTableSize + 1 values
  std::vector<double> short_norm_;  // lambda / (1 - exp(-lambda z*))
  std::vector<float> hit_norm_f_, short_norm_f_;  // float copies for the update kernel
  int full_scan_size_ = 0;
  PosesX particles_;
  Eigen::VectorXd weights_;
  Eigen::VectorXd log_lik_;         // workspace, N
  PosesX scratch_;                  // workspace for resampling, N x 3
  double moved_dist_ = 0.0;         // odometry motion since the last integrated update
  double moved_angle_ = 0.0;
  bool have_update_ = false;
  std::int64_t num_updates_ = 0;
};

}  // namespace f1ope::sim
