// Configuration of a world (worlds/sim.yaml, worlds/real.yaml). Every parameter has a documented
// default here; load_world_config() reads a YAML file strictly: unknown keys, wrong types and
// out-of-range values throw ConfigError naming the file and the key path, e.g.
//   [f1ope.sim.E104] worlds/real.yaml: latency.median_s must be > 0, got -1
//
// YAML layout (all sections optional except `type`; real-only sections are rejected for sim):
//   type: sim | real
//   physics:     {dt_s, substeps}                 agent period = dt_s * substeps (0.01 * 5 = 20 Hz)
//   episode:     {max_steps}
//   vehicle:     {mu, C_Sf, C_Sr, lf, lr, h, m, I, s_min, s_max, sv_min, sv_max, v_switch, a_max,
//                 v_min, v_max, width, length}     (f1tenth_gym defaults)
//   lidar:       {num_beams, angle_min_deg, angle_increment_deg, max_range_m, range_noise_std_m}
//   termination: {cone: thesis|thesis-code, threshold_m, half_angle_deg, body_collision}
//   real only:
//   latency:     {median_s, sigma_log, spike_prob, spike_min_s, spike_max_s}
//   sensors:     {lidar_hz, lidar_jitter_s, imu_hz, odom_hz, dropout_max_prob, dropout_zero_prob,
//                 gyro_std, gyro_bias_std, odom_speed_std, odom_speed_scale_std, odom_slip_gain,
//                 omega_source: odom|imu, filter_yaw_source: imu|odom, filter_odom_extrapolation}
//   actuators:   {steer_tau_s, speed_tau_s, steer_deadband_rad, speed_damping}
//   tyre:        {model: pacejka|linear, mu_scale, C, D, E, front_mu_rel, front_cs_rel, load_sensitivity, track_m,
//                 roll_share_front}
//   drivetrain:  {accel_max_mps2, brake_max_mps2, rolling_resistance, drag_area_m2, speed_max_mps,
//                 battery_sag_rel}
//   localization:{model: mcl|noise, pos_std_m, yaw_std_rad, corr_time_s, speed_gain,
//                 mcl: {num_particles, num_beams_used, sigma_hit_m, squash_factor,
//                       alpha1, alpha2, alpha3, alpha4, init_std_xy_m, init_std_theta_rad,
//                       dispersion_x_m, dispersion_y_m, dispersion_theta_rad}}
//   car_instance: k (0 = the nominal car; k >= 1 a deterministic perturbation, see CarSpread)
//   car_spread:  {mu_rel, cs_rel, mass_rel, inertia_rel, steer_offset_rad, tau_rel, odom_scale_rel}
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>

#include "f1ope/map/lidar.hpp"
#include "f1ope/sim/localization.hpp"
#include "f1ope/sim/termination.hpp"
#include "f1ope/sim/vehicle.hpp"

namespace f1ope::sim {

enum class WorldType : int { kSim = 0, kReal = 1 };
const char* to_string(WorldType t);

/// (a) Latency between the state estimate and the action emission (real only): lognormal with
/// the given median and log-std, plus with probability spike_prob a uniform spike.
struct LatencyConfig {
  double median_s = 0.060;     ///< [s] median of the lognormal part (> 0)
  double sigma_log = 0.30;     ///< std of log(latency) (>= 0)
  double spike_prob = 0.04;    ///< probability of a spike per agent step, [0, 1]
  double spike_min_s = 0.15;   ///< [s] spike ~ U(spike_min_s, spike_max_s)
  double spike_max_s = 0.30;   ///< [s] (>= spike_min_s)
};

/// (b, d) Best-effort sensors of the real car.
struct SensorConfig {
  double lidar_hz = 35.0;          ///< lidar scan rate [Hz] (> 0)
  double lidar_jitter_s = 0.004;   ///< each scan period +- U(jitter) [s], < half the period
  double imu_hz = 100.0;           ///< IMU rate [Hz]
  double odom_hz = 50.0;           ///< wheel-odometry (VESC) rate [Hz]
  double dropout_max_prob = 0.003; ///< per beam: returns max range (no echo)
  double dropout_zero_prob = 3e-5; ///< per beam: returns 0 (invalid echo); a 0 in the cone stops the car
  double gyro_std = 0.02;          ///< [rad/s] white gyro noise
  double gyro_bias_std = 0.01;     ///< [rad/s] constant per-episode gyro bias ~ N(0, std)
  double odom_speed_std = 0.02;    ///< [m/s] white wheel-speed noise
  double odom_speed_scale_std = 0.02; ///< relative wheel-radius error per episode ~ N(0, std)
  double odom_slip_gain = 0.02;    ///< [s] wheel speed over-read per m/s^2 of acceleration (slip)
  bool omega_from_imu = false;     ///< omega_source: imu (gyro) | odom (v tan(servo) / wheelbase)
  /// filter_yaw_source: heading increments of the odometry the particle filter predicts with:
  /// odom (v tan(servo) / wheelbase, the VESC odometry) | imu (integrated gyro). The servo rate
  /// follows the direction of travel in a slide, the gyro the body: with wheel odometry (no
  /// lateral velocity) `imu` measured larger position errors at speed in oversteer slides. With
  /// the understeering car (tyre.front_mu_rel < 1) the front slides, the servo rate v tan(delta)/L
  /// overstates the yaw rate 2-3x while the rear grips (small body slip): `imu` (the default, as
  /// an EKF fusing the IMU yaw rate with the wheel speed does) keeps the filter (docs/worlds.md).
  bool filter_yaw_from_imu = true;
  /// filter_odom_extrapolation: predict the filter to the scan's time stamp by extrapolating the
  /// latest odometry sample with its speed and yaw rate (a tf lookup at the scan stamp) instead
  /// of using the up to 1/odom_hz old sample.
  bool filter_odom_extrapolation = true;
};

/// (e) First-order actuator lags in addition to the gym controller.
struct ActuatorConfig {
  double steer_tau_s = 0.05;  ///< [s] steering servo time constant (0 = none)
  double speed_tau_s = 0.12;  ///< [s] motor/speed-controller time constant (0 = none)
  /// [rad] servo dead band: the servo holds its position until the (trimmed) command differs
  /// from it by more than this (hobby servos: 2-4 us of a +-500 us pulse range for +-0.42 rad,
  /// i.e. 0.002-0.004 rad); 0 = none.
  double steer_deadband_rad = 0.003;
  /// Damping ratio zeta of the motor speed loop: 0 = the first-order lag speed_tau_s; > 0 = a
  /// second-order loop with natural frequency 1 / speed_tau_s (zeta < 1 overshoots a step by
  /// exp(-pi zeta / sqrt(1 - zeta^2)), e.g. 0.5 -> 16 %), as a PI speed controller (VESC speed
  /// PID) on the motor's inertia; [0, 2].
  double speed_damping = 0.0;
};

/// (g) Longitudinal drivetrain of the real car: motor/ESC limits, resistances, battery sag.
/// The gym's a_max 9.51 m/s^2 holds in both directions; the F1TENTH stack rate-limits speed
/// commands to 2.5 m/s^2 (f1tenth_system vesc.yaml, throttle_interpolator max_acceleration) and
/// the VESC's current limits bound the motor torque; the VESC speed limit is 23 250 ERPM at
/// 4 614 ERPM per m/s = 5.04 m/s. See docs/worlds.md for the sources and the measured effect.
struct DrivetrainConfig {
  double accel_max_mps2 = 6.0;     ///< [m/s^2] drive limit (current limit, traction), > 0
  double brake_max_mps2 = 6.0;     ///< [m/s^2] braking limit (ESC brake current, traction), > 0
  double rolling_resistance = 0.03; ///< c_rr [-] rolling + drivetrain friction / weight, [0, 0.5]
  double drag_area_m2 = 0.02;      ///< C_d A [m^2] (1:10 body: C_d ~ 0.6-0.9, A ~ 0.025 m^2), [0, 1]
  double speed_max_mps = 5.04;     ///< [m/s] motor speed limit at full battery, > 0
  double battery_sag_rel = 0.08;   ///< per-episode supply voltage ~ U(1 - rel, 1) (3S LiPo 12.6 -> 11.1 V), [0, 0.5]
};
constexpr double kAirDensity = 1.2;  ///< [kg/m^3] at 20 C, sea level

/// (f) Tyres and friction of the real car.
struct TyreConfig {
  TyreModel model = TyreModel::kPacejka;
  double mu_scale = 0.60;     ///< real mu = mu_scale * vehicle.mu (rear axle), (0, 2]
  /// Shape and grip balance (front_mu_rel, front_cs_rel, load_sensitivity, track_m, roll_share_front; see
  /// PacejkaTyre): the real car's defaults.
  PacejkaTyre pacejka = real_car_tyre();
  static PacejkaTyre real_car_tyre() {
    PacejkaTyre t;
    t.front_mu_rel = 0.42;
    t.front_cs_rel = 0.40;
    t.load_sensitivity = 0.3;
    t.track_m = 0.29;
    t.roll_share_front = 0.65;
    return t;
  }
};

/// (c) Pose estimate of the real car.
struct LocalizationConfig {
  enum class Model : int { kMcl = 0, kNoise = 1 };
  Model model = Model::kMcl;
  // model: noise (documented fallback): estimate = true pose at scan time + Ornstein-Uhlenbeck
  // noise (car-frame x/y and yaw) with stationary std * (1 + speed_gain * |v|).
  double pos_std_m = 0.03;
  double yaw_std_rad = 0.02;
  double corr_time_s = 0.3;   ///< OU correlation time (> 0)
  double speed_gain = 0.3;    ///< [s/m] growth of the error std with speed
  MclConfig mcl{};            ///< model: mcl (teammate's particle filter, sim/localization.hpp)
};

/// Relative spreads of the car instances: instance k >= 1 draws each factor uniformly in
/// [1 - rel, 1 + rel] (offsets in [-abs, abs]) from Rng(derive_seed(kCarInstanceSeed, k)).
struct CarSpread {
  double mu_rel = 0.08;
  double cs_rel = 0.10;
  double mass_rel = 0.05;
  double inertia_rel = 0.10;
  double steer_offset_rad = 0.015;  ///< servo trim error
  double tau_rel = 0.25;            ///< actuator time constants
  double odom_scale_rel = 0.03;     ///< wheel-radius calibration error
};
constexpr std::uint64_t kCarInstanceSeed = 0xF1CA5ULL;

struct WorldConfig {
  WorldType type = WorldType::kSim;
  std::string source;           ///< file it was loaded from (for messages), may be empty
  double physics_dt_s = 0.01;   ///< f1tenth_gym timestep
  int substeps = 5;             ///< physics steps per agent step (20 Hz)
  int max_steps = kMaxEpisodeSteps;
  VehicleParams vehicle{};
  map::LidarConfig lidar = default_lidar();
  ConeConfig cone{};
  bool body_collision = true;
  // real only
  LatencyConfig latency{};
  SensorConfig sensors{};
  ActuatorConfig actuators{};
  TyreConfig tyre{};
  DrivetrainConfig drivetrain{};
  LocalizationConfig localization{};
  int car_instance = 0;
  CarSpread car_spread{};

  double agent_period_s() const { return physics_dt_s * substeps; }
  /// The gym scan: 1080 beams over 4.7 rad (angle_min -2.35 rad), 30 m, noise std 0.01 m.
  static map::LidarConfig default_lidar() {
    map::LidarConfig c;
    c.num_beams = 1080;
    c.angle_min_rad = -2.35;
    c.angle_increment_rad = 4.7 / 1079.0;
    c.max_range_m = 30.0;
    c.range_noise_std_m = 0.01;
    return c;
  }
  /// Defaults of the emulated real car (type real without overrides): physics dt 0.005 s x 10.
  static WorldConfig real_defaults();
  /// Throws ConfigError (sim.E1xx) naming `source` and the field when a value is invalid.
  void validate() const;
};

/// Finite values and documented size limits of every field (world_config_limits.cpp): throws
/// ConfigError sim.E1449 (non-finite) / sim.E1447 (beyond a limit) naming `cfg.source` and the
/// key. Called by WorldConfig::validate(); also for configs built in code.
void check_world_limits(const WorldConfig& cfg);

/// Reads a world YAML (layout above). Throws IoError sim.E100 if unreadable, ConfigError sim.E1xx
/// for syntax errors, a missing `type`, unknown types/keys, wrong types and invalid values.
WorldConfig load_world_config(const std::filesystem::path& yaml);
/// Same from YAML text; `source` names it in messages.
WorldConfig parse_world_config(const std::string& yaml_text, const std::string& source);

/// Vehicle parameters, steering trim and actuator taus of car instance k (k = 0: nominal).
struct CarInstance {
  VehicleParams vehicle;
  Drivetrain drivetrain;  ///< real only (disabled for sim); supply set per episode
  double steer_offset_rad = 0.0;
  double steer_tau_s = 0.0;
  double speed_tau_s = 0.0;
  double odom_scale = 1.0;  ///< wheel-odometry calibration factor
};
CarInstance make_car_instance(const WorldConfig& cfg);

}  // namespace f1ope::sim
