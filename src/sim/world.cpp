// The `sim` and `real` worlds (see world.hpp).
#include "f1ope/sim/world.hpp"

#include <algorithm>
#include <cmath>
#include <deque>

#include "f1ope/core/error.hpp"
#include "f1ope/core/math.hpp"
#include "f1ope/core/rng.hpp"
#include "f1ope/map/lidar.hpp"
#include "f1ope/sim/localization.hpp"
#include "f1ope/sim/termination.hpp"

namespace f1ope::sim {
namespace {

// Table 3.1 preprocessing of one raw scan: beams 0, 20, ..., 1060 clipped to 10 m, / 10.
void preprocess_row(const float* raw, float* out54) {
  for (int k = 0; k < kNumRays; ++k) {
    const float r = raw[k * map::kBeamSubsample];
    out54[k] = std::min(std::max(r, 0.0f), static_cast<float>(kRayRangeMax)) / static_cast<float>(kRayRangeMax);
  }
}

Pose2 pose_of(const StState& s) { return {s[kX], s[kY], s[kYaw]}; }

// Shared parts: map, lidar, vehicle, clock, previous targets.
class WorldBase : public World {
 public:
  WorldBase(const WorldConfig& cfg, std::shared_ptr<const map::TrackMap> track)
      : cfg_(cfg), track_(std::move(track)), lidar_(cfg.lidar, track_->grid, track_->dist) {
    cfg_.validate();
    raw_scan_.resize(cfg_.lidar.num_beams);
    const Eigen::VectorXf& a = lidar_.beam_angles();
    cos_.resize(a.size());
    sin_.resize(a.size());
    for (Eigen::Index i = 0; i < a.size(); ++i) {
      cos_[i] = static_cast<float>(std::cos(static_cast<double>(a[i])));
      sin_[i] = static_cast<float>(std::sin(static_cast<double>(a[i])));
    }
  }
  const StState& true_state() const override { return vehicle_.state(); }
  double time() const override { return static_cast<double>(physics_steps_) * cfg_.physics_dt_s; }
  const ObservationStamps& stamps() const override { return stamps_; }
  const WorldConfig& config() const override { return cfg_; }
  int steps_since_reset() const override { return steps_; }
  const std::shared_ptr<const map::TrackMap>& track() const override { return track_; }

 protected:
  void reset_common(std::uint64_t seed) {
    seed_ = seed;
    physics_steps_ = 0;
    steps_ = 0;
    prev_steer_ = kInitialPrevSteer;
    prev_speed_ = kInitialPrevSpeed;
    stamps_ = {};
    intervention_requested_ = false;
  }
  bool collides() const {
    return cfg_.body_collision &&
           body_collides(*track_->grid, pose_of(vehicle_.state()), cfg_.vehicle.width, cfg_.vehicle.length);
  }
  void fill_common(ObservationBatch& out, Eigen::Index row) const {
    out.prev_steer[row] = prev_steer_;
    out.prev_speed[row] = prev_speed_;
    out.timestep[row] = steps_;
  }

  WorldConfig cfg_;
  std::shared_ptr<const map::TrackMap> track_;
  map::Lidar lidar_;
  Vehicle vehicle_;
  std::uint64_t seed_ = 0;
  std::int64_t physics_steps_ = 0;
  int steps_ = 0;
  double prev_steer_ = kInitialPrevSteer, prev_speed_ = kInitialPrevSpeed;
  ObservationStamps stamps_;
  Eigen::VectorXf raw_scan_, cos_, sin_;

  /// Noise-free scan of one pose into raw_scan_ (serial: worlds parallelise over episodes).
  void cast(double x, double y, double theta) {
    lidar_.cast_pose(x, y, theta, cos_.data(), sin_.data(), static_cast<int>(cos_.size()),
                     static_cast<float>(cfg_.lidar.max_range_m), raw_scan_.data());
  }
};

// ---------------------------------------------------------------------------------------------
// sim: the f1tenth_gym as the thesis's "Simulation" baseline (§4.1.1, thesis_code_differences.md §6).
class SimWorld final : public WorldBase {
 public:
  SimWorld(const WorldConfig& cfg, std::shared_ptr<const map::TrackMap> track) : WorldBase(cfg, std::move(track)) {
    vehicle_ = Vehicle(cfg_.vehicle, TyreModel::kLinear);
  }
  void reset(const Pose2& pose, double v0, std::uint64_t seed) override {
    reset_common(seed);
    vehicle_.reset(pose.x, pose.y, wrap_to_2pi(pose.theta), v0);
    num_scans_ = 0;
  }
  void observe(ObservationBatch& out, Eigen::Index row) override {
    const StState& s = vehicle_.state();
    // gym scan: 1080 beams + N(0, 0.01^2) per beam, clipped to [0, max range]; one noise stream
    // per observation.
    cast(s[kX], s[kY], s[kYaw]);
    Rng rng(derive_seed(seed_, static_cast<std::uint64_t>(num_scans_++)));
    const float rmax = static_cast<float>(cfg_.lidar.max_range_m);
    const double sd = cfg_.lidar.range_noise_std_m;
    if (sd > 0) {
      for (Eigen::Index i = 0; i < raw_scan_.size(); ++i)
        raw_scan_[i] = std::min(std::max(raw_scan_[i] + static_cast<float>(rng.normal(0.0, sd)), 0.0f), rmax);
    }
    preprocess_row(raw_scan_.data(), out.scans.row(row).data());
    out.x[row] = s[kX];
    out.y[row] = s[kY];
    out.theta[row] = wrap_to_2pi(s[kYaw]);
    out.vx[row] = s[kV];
    out.vy[row] = 0.0;  // f1tenth_gym "original" observation: linear_vels_y = 0
    out.omega[row] = s[kYawRate];
    fill_common(out, row);
    const double t = time();
    stamps_ = {t, t, t, t, t};
  }
  StepOutcome step(double steer_target, double speed_target) override {
    StepOutcome o;
    o.intervention = take_intervention();
    o.t_tick = o.t_emit = time();
    for (int i = 0; i < cfg_.substeps && !o.collision; ++i) {
      vehicle_.step(steer_target, speed_target, cfg_.physics_dt_s);
      ++physics_steps_;
      if (collides()) {
        o.collision = true;
        vehicle_.stop();
      }
    }
    prev_steer_ = steer_target;
    prev_speed_ = speed_target;
    ++steps_;
    o.t_end = time();
    return o;
  }

 private:
  std::int64_t num_scans_ = 0;
};

// ---------------------------------------------------------------------------------------------
// real: the emulated car (effects (a)-(f) of world.hpp).
class RealWorld final : public WorldBase {
 public:
  RealWorld(const WorldConfig& cfg, std::shared_ptr<const map::TrackMap> track)
      : WorldBase(cfg, std::move(track)), car_(make_car_instance(cfg_)) {
    vehicle_ = Vehicle(car_.vehicle, cfg_.tyre.model, cfg_.tyre.pacejka, car_.drivetrain);
    if (cfg_.localization.model == LocalizationConfig::Model::kMcl) {
      MclConfig mc = cfg_.localization.mcl;
      mc.use_openmp = false;  // one world per thread; parallelism is over episodes
      mcl_ = std::make_unique<MonteCarloLocalizer>(mc, track_->grid, track_->dist,
                                                   lidar_.beam_angles());
    }
    scan_.resize(cfg_.lidar.num_beams);
  }

  void reset(const Pose2& pose, double v0, std::uint64_t seed) override {
    reset_common(seed);
    rng_latency_.reseed(derive_seed(seed, 1));
    rng_sensor_.reseed(derive_seed(seed, 2));
    rng_loc_.reseed(derive_seed(seed, 3));
    vehicle_.reset(pose.x, pose.y, wrap_to_2pi(pose.theta), v0);
    // (g) battery voltage under load of this episode (its own stream: the others stay as they were).
    Rng rng_battery(derive_seed(seed, 4));
    vehicle_.set_supply(1.0 - cfg_.drivetrain.battery_sag_rel * rng_battery.uniform());
    prev_phys_ = vehicle_.state();
    pending_.clear();
    last_emit_ = 0.0;
    cmd_steer_ = 0.0;
    cmd_speed_ = v0;
    lag_steer_ = 0.0;
    servo_target_ = 0.0;
    lag_speed_ = v0;
    lag_speed_rate_ = 0.0;
    gyro_bias_ = rng_sensor_.normal(0.0, cfg_.sensors.gyro_bias_std);
    odom_scale_ = car_.odom_scale * (1.0 + rng_sensor_.normal(0.0, cfg_.sensors.odom_speed_scale_std));
    // Localisation error starts in its stationary distribution (noise model only).
    const auto& lc = cfg_.localization;
    ou_ << rng_loc_.normal(0.0, lc.pos_std_m), rng_loc_.normal(0.0, lc.pos_std_m),
        rng_loc_.normal(0.0, lc.yaw_std_rad);
    t_pose_ = 0.0;
    // Sensors were running before the episode: one sample of each at t = 0, then free-running
    // clocks with random phase.
    odom_pose_ = pose;
    odom_at_update_ = pose;
    t_odom_ = 0.0;
    sample_imu(0.0);
    sample_odom(0.0, 0.0);
    if (mcl_) mcl_->reset(pose, rng_loc_);
    sample_lidar(0.0, 1.0);
    next_lidar_ = rng_sensor_.uniform(0.0, 1.0 / cfg_.sensors.lidar_hz);
    next_imu_ = rng_sensor_.uniform(0.0, 1.0 / cfg_.sensors.imu_hz);
    next_odom_ = rng_sensor_.uniform(0.0, 1.0 / cfg_.sensors.odom_hz);
  }

  void observe(ObservationBatch& out, Eigen::Index row) override {
    preprocess_row(scan_.data(), out.scans.row(row).data());
    out.x[row] = est_.x;
    out.y[row] = est_.y;
    out.theta[row] = wrap_to_2pi(est_.theta);
    out.vx[row] = odom_v_;
    out.vy[row] = 0.0;  // wheel odometry has no lateral velocity
    out.omega[row] = cfg_.sensors.omega_from_imu ? gyro_ : odom_omega_;
    fill_common(out, row);
    stamps_.t_observe = time();
    stamps_.t_pose = t_pose_;
    stamps_.t_scan = t_scan_;
    stamps_.t_odom = t_odom_;
    stamps_.t_imu = t_imu_;
  }

  StepOutcome step(double steer_target, double speed_target) override {
    StepOutcome o;
    o.intervention = take_intervention();
    o.t_tick = time();
    // (a) latency: lognormal around the median, occasionally a uniform spike; in-order emission.
    const auto& L = cfg_.latency;
    double lat;
    if (rng_latency_.uniform() < L.spike_prob) {
      lat = rng_latency_.uniform(L.spike_min_s, L.spike_max_s);
    } else {
      lat = L.median_s * std::exp(L.sigma_log * rng_latency_.normal());
    }
    o.t_emit = std::max(o.t_tick + lat, last_emit_);
    last_emit_ = o.t_emit;
    pending_.push_back({o.t_emit, steer_target, speed_target});

    const double dt = cfg_.physics_dt_s;
    const double a_steer = car_.steer_tau_s > 0 ? 1.0 - std::exp(-dt / car_.steer_tau_s) : 1.0;
    const double a_speed = car_.speed_tau_s > 0 ? 1.0 - std::exp(-dt / car_.speed_tau_s) : 1.0;
    for (int i = 0; i < cfg_.substeps && !o.collision; ++i) {
      const double t0 = time();
      // A command acts from the first physics step starting at or after its emission.
      while (!pending_.empty() && pending_.front().t <= t0 + 1e-12) {
        cmd_steer_ = pending_.front().steer;
        cmd_speed_ = pending_.front().speed;
        pending_.pop_front();
      }
      // (e) servo and motor lags (exact first-order discretisation), servo trim of this car.
      // Servo dead band: the servo moves only when the command leaves the band around it.
      const double servo_cmd = cmd_steer_ + car_.steer_offset_rad;
      if (std::abs(servo_cmd - servo_target_) > cfg_.actuators.steer_deadband_rad) servo_target_ = servo_cmd;
      lag_steer_ += a_steer * (servo_target_ - lag_steer_);
      const double zeta = cfg_.actuators.speed_damping;
      if (zeta > 0 && car_.speed_tau_s > 0) {
        // Second-order speed loop (natural frequency 1 / tau, damping zeta < 1 overshoots),
        // semi-implicit Euler at the physics rate.
        const double wn = 1.0 / car_.speed_tau_s;
        lag_speed_rate_ += dt * (wn * wn * (cmd_speed_ - lag_speed_) - 2.0 * zeta * wn * lag_speed_rate_);
        lag_speed_ += dt * lag_speed_rate_;
      } else {
        lag_speed_ += a_speed * (cmd_speed_ - lag_speed_);
      }
      prev_phys_ = vehicle_.state();
      vehicle_.step(lag_steer_, lag_speed_, dt);
      ++physics_steps_;
      const double t1 = time();
      process_sensors(t0, t1);
      if (collides()) {
        o.collision = true;
        vehicle_.stop();
      }
    }
    prev_steer_ = steer_target;
    prev_speed_ = speed_target;
    ++steps_;
    o.t_end = time();
    return o;
  }

 private:
  struct Command {
    double t, steer, speed;
  };

  // True state linearly interpolated at time t in [t0, t1] of the last physics step.
  StState state_at(double frac) const {
    const StState& a = prev_phys_;
    const StState& b = vehicle_.state();
    StState s = a + frac * (b - a);
    s[kYaw] = a[kYaw] + frac * wrap_to_pi(b[kYaw] - a[kYaw]);
    return s;
  }

  // Handles every sensor event in (t0, t1] in time order.
  void process_sensors(double t0, double t1) {
    const double dt = t1 - t0;
    for (;;) {
      const double t_next = std::min({next_lidar_, next_imu_, next_odom_});
      if (t_next > t1) break;
      const double frac = std::clamp((t_next - t0) / dt, 0.0, 1.0);
      if (t_next == next_odom_) {
        sample_odom(t_next, frac);
        next_odom_ += 1.0 / cfg_.sensors.odom_hz;
      } else if (t_next == next_imu_) {
        sample_imu(t_next);
        next_imu_ += 1.0 / cfg_.sensors.imu_hz;
      } else {
        sample_lidar(t_next, frac);
        const double j = cfg_.sensors.lidar_jitter_s;
        next_lidar_ += 1.0 / cfg_.sensors.lidar_hz + (j > 0 ? rng_sensor_.uniform(-j, j) : 0.0);
      }
    }
  }

  // (c) wheel odometry: wheel speed with calibration error, slip under acceleration and noise;
  // yaw rate from the servo command (v tan(delta) / wheelbase) as the VESC odometry computes it.
  void sample_odom(double t, double frac) {
    const StState s = state_at(frac);
    const double accel = (vehicle_.state()[kV] - prev_phys_[kV]) / cfg_.physics_dt_s;
    const double v_w = odom_scale_ * (s[kV] + cfg_.sensors.odom_slip_gain * accel) +
                       rng_sensor_.normal(0.0, cfg_.sensors.odom_speed_std);
    const double omega = v_w * std::tan(lag_steer_ - car_.steer_offset_rad) / car_.vehicle.wheelbase();
    // The filter's odometry frame: wheel speed with heading increments from the servo angle
    // (default) or from the gyro (sensors.filter_yaw_source: imu).
    const double w_pose = cfg_.sensors.filter_yaw_from_imu ? gyro_ : omega;
    const double h = t - t_odom_;
    odom_pose_.theta += w_pose * h;
    odom_pose_.x += v_w * std::cos(odom_pose_.theta) * h;
    odom_pose_.y += v_w * std::sin(odom_pose_.theta) * h;
    odom_v_ = v_w;
    odom_omega_ = omega;
    odom_pose_omega_ = w_pose;
    t_odom_ = t;
  }

  // (d) gyro: true yaw rate + per-episode bias + white noise.
  void sample_imu(double t) {
    gyro_ = vehicle_.state()[kYawRate] + gyro_bias_ + rng_sensor_.normal(0.0, cfg_.sensors.gyro_std);
    t_imu_ = t;
  }

  // (b, d) one lidar scan at the interpolated true pose with range noise and dropouts, then the
  // pose estimate (c) at the scan time.
  void sample_lidar(double t, double frac) {
    const StState s = state_at(frac);
    cast(s[kX], s[kY], s[kYaw]);
    const auto& z = cfg_.sensors;
    const float rmax = static_cast<float>(cfg_.lidar.max_range_m);
    for (int i = 0; i < cfg_.lidar.num_beams; ++i) {
      const double u = rng_sensor_.uniform();
      float r;
      if (u < z.dropout_max_prob) {
        r = rmax;
      } else if (u < z.dropout_max_prob + z.dropout_zero_prob) {
        r = 0.0f;
      } else {
        r = raw_scan_[i] + static_cast<float>(rng_sensor_.normal(0.0, cfg_.lidar.range_noise_std_m));
        r = std::min(std::max(r, 0.0f), rmax);
      }
      scan_[i] = r;
    }
    t_scan_ = t;
    if (mcl_) {
      Pose2 odom_now = odom_pose_;
      if (cfg_.sensors.filter_odom_extrapolation) {  // odometry at the scan stamp
        const double h = std::max(t - t_odom_, 0.0);
        odom_now.theta += odom_pose_omega_ * h;
        odom_now.x += odom_v_ * std::cos(odom_now.theta) * h;
        odom_now.y += odom_v_ * std::sin(odom_now.theta) * h;
      }
      mcl_->predict(odom_at_update_, odom_now, rng_loc_);
      mcl_->update(scan_, rng_loc_);
      odom_at_update_ = odom_now;
      est_ = mcl_->estimate();
    } else {
      // Fallback: Ornstein-Uhlenbeck error (car frame x/y, yaw), std growing with speed.
      const auto& l = cfg_.localization;
      const double h = std::max(t - t_pose_, 0.0);
      const double rho = std::exp(-h / l.corr_time_s), q = std::sqrt(std::max(1.0 - rho * rho, 0.0));
      const double gain = 1.0 + l.speed_gain * std::abs(s[kV]);
      const double stds[3] = {l.pos_std_m, l.pos_std_m, l.yaw_std_rad};
      for (int k = 0; k < 3; ++k) ou_[k] = rho * ou_[k] + q * stds[k] * rng_loc_.normal();
      const double c = std::cos(s[kYaw]), sn = std::sin(s[kYaw]);
      est_.x = s[kX] + gain * (c * ou_[0] - sn * ou_[1]);
      est_.y = s[kY] + gain * (sn * ou_[0] + c * ou_[1]);
      est_.theta = s[kYaw] + gain * ou_[2];
    }
    t_pose_ = t;
  }

  CarInstance car_;
  std::unique_ptr<MonteCarloLocalizer> mcl_;
  Rng rng_latency_, rng_sensor_, rng_loc_;
  StState prev_phys_ = StState::Zero();
  std::deque<Command> pending_;
  double last_emit_ = 0.0;
  double cmd_steer_ = 0.0, cmd_speed_ = 0.0, lag_steer_ = 0.0, lag_speed_ = 0.0, servo_target_ = 0.0;
  double lag_speed_rate_ = 0.0;
  double gyro_bias_ = 0.0, odom_scale_ = 1.0;
  Eigen::Vector3d ou_ = Eigen::Vector3d::Zero();
  double next_lidar_ = 0.0, next_imu_ = 0.0, next_odom_ = 0.0;
  Eigen::VectorXf scan_;
  Pose2 est_, odom_pose_, odom_at_update_;
  double odom_v_ = 0.0, odom_omega_ = 0.0, odom_pose_omega_ = 0.0, gyro_ = 0.0;
  double t_pose_ = 0.0, t_scan_ = 0.0, t_odom_ = 0.0, t_imu_ = 0.0;
};

}  // namespace

std::unique_ptr<World> make_world(const WorldConfig& cfg, std::shared_ptr<const map::TrackMap> track) {
  if (!track || !track->grid || !track->dist)
    F1OPE_THROW(ConfigError, "sim.E120", "make_world: the track map has no grid or distance field");
  if (cfg.type == WorldType::kSim) return std::make_unique<SimWorld>(cfg, std::move(track));
  return std::make_unique<RealWorld>(cfg, std::move(track));
}

}  // namespace f1ope::sim
