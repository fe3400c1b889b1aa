// Finite values and documented size limits of a world configuration (docs/errors.md, "Input
// limits"). Kept apart from the YAML reader (world_config.cpp) so that both change independently.
#include <cmath>
#include <string>
#include <utility>
#include <vector>

#include "f1ope/core/error.hpp"
#include "f1ope/sim/world_config.hpp"

namespace f1ope::sim {

namespace {

/// Upper bounds of the sizes a world may ask for (each beyond them would run for hours).
constexpr int kMaxSubsteps = 1000;
constexpr int kMaxEpisodeStepsLimit = 1000000;

void require_finite(const std::string& source, const std::vector<std::pair<const char*, double>>& fields) {
  for (const auto& [key, v] : fields)
    if (!std::isfinite(v))
      F1OPE_THROW(ConfigError, "sim.E1449", source, ": ", key, " must be a finite number, got ", v);
}

void require_at_most(const std::string& source, const char* key, long long v, long long hi) {
  if (v > hi) F1OPE_THROW(ConfigError, "sim.E1447", source, ": ", key, " = ", v, " exceeds the limit ", hi);
}

}  // namespace

void check_world_limits(const WorldConfig& c) {
  const std::string& s = c.source.empty() ? std::string("world config") : c.source;
  const VehicleParams& v = c.vehicle;
  require_finite(s, {{"physics.dt_s", c.physics_dt_s},
                     {"vehicle.mu", v.mu}, {"vehicle.C_Sf", v.C_Sf}, {"vehicle.C_Sr", v.C_Sr},
                     {"vehicle.lf", v.lf}, {"vehicle.lr", v.lr}, {"vehicle.h", v.h}, {"vehicle.m", v.m},
                     {"vehicle.I", v.I}, {"vehicle.s_min", v.s_min}, {"vehicle.s_max", v.s_max},
                     {"vehicle.sv_min", v.sv_min}, {"vehicle.sv_max", v.sv_max},
                     {"vehicle.v_switch", v.v_switch}, {"vehicle.a_max", v.a_max},
                     {"vehicle.v_min", v.v_min}, {"vehicle.v_max", v.v_max},
                     {"vehicle.width", v.width}, {"vehicle.length", v.length},
                     {"lidar.angle_min", c.lidar.angle_min_rad}, {"lidar.angle_increment", c.lidar.angle_increment_rad},
                     {"lidar.max_range_m", c.lidar.max_range_m}, {"lidar.range_noise_std_m", c.lidar.range_noise_std_m},
                     {"termination.threshold_m", c.cone.threshold_m},
                     {"termination.half_angle_deg", c.cone.half_angle_deg}});
  require_at_most(s, "physics.substeps", c.substeps, kMaxSubsteps);
  require_at_most(s, "episode.max_steps", c.max_steps, kMaxEpisodeStepsLimit);
  require_at_most(s, "lidar.num_beams", c.lidar.num_beams, map::kMaxLidarBeams);
  if (c.type != WorldType::kReal) return;
  const SensorConfig& z = c.sensors;
  const MclConfig& q = c.localization.mcl;
  const CarSpread& sp = c.car_spread;
  require_finite(s, {{"latency.median_s", c.latency.median_s}, {"latency.sigma_log", c.latency.sigma_log},
                     {"latency.spike_prob", c.latency.spike_prob}, {"latency.spike_min_s", c.latency.spike_min_s},
                     {"latency.spike_max_s", c.latency.spike_max_s},
                     {"sensors.lidar_hz", z.lidar_hz}, {"sensors.lidar_jitter_s", z.lidar_jitter_s},
                     {"sensors.imu_hz", z.imu_hz}, {"sensors.odom_hz", z.odom_hz},
                     {"sensors.dropout_max_prob", z.dropout_max_prob}, {"sensors.dropout_zero_prob", z.dropout_zero_prob},
                     {"sensors.gyro_std", z.gyro_std}, {"sensors.gyro_bias_std", z.gyro_bias_std},
                     {"sensors.odom_speed_std", z.odom_speed_std}, {"sensors.odom_speed_scale_std", z.odom_speed_scale_std},
                     {"sensors.odom_slip_gain", z.odom_slip_gain},
                     {"actuators.steer_tau_s", c.actuators.steer_tau_s}, {"actuators.speed_tau_s", c.actuators.speed_tau_s},
                     {"tyre.mu_scale", c.tyre.mu_scale}, {"tyre.C", c.tyre.pacejka.C}, {"tyre.D", c.tyre.pacejka.D},
                     {"tyre.E", c.tyre.pacejka.E},
                     {"localization.pos_std_m", c.localization.pos_std_m},
                     {"localization.yaw_std_rad", c.localization.yaw_std_rad},
                     {"localization.corr_time_s", c.localization.corr_time_s},
                     {"localization.speed_gain", c.localization.speed_gain},
                     {"localization.mcl.sigma_hit_m", q.sigma_hit_m}, {"localization.mcl.squash_factor", q.squash_factor},
                     {"localization.mcl.alpha1", q.alpha1}, {"localization.mcl.alpha2", q.alpha2},
                     {"localization.mcl.alpha3", q.alpha3}, {"localization.mcl.alpha4", q.alpha4},
                     {"localization.mcl.alpha_lateral", q.alpha_lateral},
                     {"localization.mcl.dispersion_x_m", q.dispersion_x_m},
                     {"localization.mcl.dispersion_y_m", q.dispersion_y_m},
                     {"localization.mcl.dispersion_theta_rad", q.dispersion_theta_rad},
                     {"car_spread.mu_rel", sp.mu_rel}, {"car_spread.cs_rel", sp.cs_rel},
                     {"car_spread.mass_rel", sp.mass_rel}, {"car_spread.inertia_rel", sp.inertia_rel},
                     {"car_spread.steer_offset_rad", sp.steer_offset_rad}, {"car_spread.tau_rel", sp.tau_rel},
                     {"car_spread.odom_scale_rel", sp.odom_scale_rel}});
  require_at_most(s, "localization.mcl.num_particles", q.num_particles, kMaxParticles);
  require_at_most(s, "localization.mcl.num_beams_used", q.num_beams_used, c.lidar.num_beams);
}

}  // namespace f1ope::sim
