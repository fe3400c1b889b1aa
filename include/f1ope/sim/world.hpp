// The two worlds behind one interface (thesis §3.1.2, §4.1.1): `sim`, the idealised f1tenth_gym
// simulator (exact state, no latency, gym scan noise), and `real`, an emulated F1TENTH car whose
// sim-to-real gap emerges from physics and timing instead of being scripted:
//   (a) latency between the state estimate and the action emission (lognormal + rare spikes);
//       a command takes effect only once emitted, emissions keep their order;
//   (b) best-effort sensors: lidar at ~35 Hz (jittered), IMU at 100 Hz, wheel odometry at 50 Hz;
//       each 20 Hz observation holds whatever arrived last (stale by variable amounts);
//   (c) the pose from localisation: the particle filter of sim/localization.hpp fed by the
//       noisy lidar and the slipping wheel odometry (or a documented correlated-noise fallback);
//       velocities from odometry (thesis_code_differences.md, Decisions), vy = 0 as on the car;
//   (d) IMU noise and bias; lidar range noise and dropouts (max range / 0);
//   (e) first-order servo and motor lags in front of the gym controller;
//   (f) saturating Pacejka tyres, lower friction, front/rear grip balance with lateral load
//       transfer (understeer at the limit; st_dynamics_pacejka); car instances;
//   (g) drivetrain: motor/ESC acceleration and braking limits, rolling and air drag, battery
//       sag (Drivetrain); servo dead band.
// Time: the world clock starts at 0 at reset(); step() advances exactly one agent period.
// Known differences of `sim` from f1tenth_gym, by design: collision is the exact body/map overlap
// (termination.hpp) instead of the gym's iTTC check, and the car is stopped in place rather than
// zeroing state[3:]; reset() does not take the gym's extra physics step; the scan noise stream is
// derived from the episode seed (the gym re-seeds 12345 at every reset).
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <memory>

#include "f1ope/core/frames.hpp"
#include "f1ope/map/track_map.hpp"
#include "f1ope/sim/observation.hpp"
#include "f1ope/sim/vehicle.hpp"
#include "f1ope/sim/world_config.hpp"

namespace f1ope::sim {

/// What happened during one agent period.
struct StepOutcome {
  bool collision = false;     ///< the car body touched the map (car stopped in place)
  bool intervention = false;  ///< request_intervention() was called before this step
  double t_tick = 0.0;        ///< [s] world time when step() was called (the 20 Hz tick)
  double t_emit = 0.0;        ///< [s] emission time of this step's command (>= t_tick)
  double t_end = 0.0;         ///< [s] world time after the step
};

/// Arrival stamps [s] of the data behind the most recent observe() call.
struct ObservationStamps {
  double t_observe = 0.0;  ///< when the observation was assembled (the tick)
  double t_pose = 0.0;     ///< stamp of the pose estimate (the "state estimate" time)
  double t_scan = 0.0;     ///< stamp of the lidar scan
  double t_odom = 0.0;     ///< stamp of the odometry (vx, and omega if from odometry)
  double t_imu = 0.0;      ///< stamp of the IMU sample
};

class World {
 public:
  virtual ~World() = default;
  /// Places the car at `pose` with speed v0 [m/s] (all other state zero), clock 0, previous
  /// targets (0.0 rad, 0.5 m/s); all noise streams derive from `seed`.
  virtual void reset(const Pose2& pose, double v0, std::uint64_t seed) = 0;
  /// Fills row `row` of `out` (must be sized) with what the agent sees now (Table 3.1):
  /// scans, x, y, theta in [0, 2pi), vx, vy, omega, prev_steer/prev_speed = the last targets
  /// given to step(), timestep = steps since reset.
  virtual void observe(ObservationBatch& out, Eigen::Index row) = 0;
  /// Submits absolute targets (steering [rad], speed [m/s]) computed from the last observation
  /// and advances one agent period.
  virtual StepOutcome step(double steer_target, double speed_target) = 0;
  /// Operator intervention (Eq. 3.5): reported by the next step().
  void request_intervention() { intervention_requested_ = true; }

  virtual const StState& true_state() const = 0;
  virtual double time() const = 0;
  virtual const ObservationStamps& stamps() const = 0;
  virtual const WorldConfig& config() const = 0;
  virtual int steps_since_reset() const = 0;
  /// The track the world runs on (grid, distance field, centerline, racelines).
  virtual const std::shared_ptr<const map::TrackMap>& track() const = 0;

 protected:
  bool take_intervention() {
    const bool v = intervention_requested_;
    intervention_requested_ = false;
    return v;
  }
  bool intervention_requested_ = false;
};

/// Builds the world of cfg.type on the given track (grid + distance field used for the lidar,
/// collision and localisation). Throws ConfigError if cfg is invalid.
std::unique_ptr<World> make_world(const WorldConfig& cfg, std::shared_ptr<const map::TrackMap> track);

}  // namespace f1ope::sim
