// The f1tenth_gym vehicle (branch v1.0.0, thesis_code_differences.md §6): the CommonRoad single-track
// (ST) model that switches to a kinematic model below 0.5 m/s, its input constraints, the
// speed/steer controller that turns target steering angle and target speed into steering velocity
// and acceleration, classic RK4 over any f, the 2-step steering FIFO, and yaw wrapping. This is
// the physics of the idealised `sim` world (thesis §4.1.1). The emulated `real` world reuses it
// with a saturating (Pacejka) lateral tyre force instead of the linear cornering stiffness
// (st_dynamics_pacejka), lower grip and actuator lag (see world.hpp).
//
// State layout (StIdx): [x, y, delta (steer), v, yaw, yaw rate, slip beta]; world frame REP-103,
// metres, radians, m/s; the state point is the centre of gravity. Input u = [steering velocity
// (rad/s), longitudinal acceleration (m/s^2)].
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <string>

#include "f1ope/core/math.hpp"

namespace f1ope::sim {

/// Index of each component of the single-track state.
enum StIdx : int { kX = 0, kY = 1, kDelta = 2, kV = 3, kYaw = 4, kYawRate = 5, kSlip = 6 };
/// Single-track state [x, y, delta, v, yaw, yaw_rate, slip] (see StIdx).
using StState = Eigen::Matrix<double, 7, 1>;
/// Single-track input [steering velocity rad/s, acceleration m/s^2].
using StInput = Eigen::Vector2d;

constexpr double kGravity = 9.81;          ///< [m/s^2] as in f1tenth_gym.
constexpr double kKinematicSwitchV = 0.5;  ///< [m/s] |v| below which the kinematic model is used.

/// Vehicle parameters; defaults are f1tenth_gym's default_config (thesis_code_differences.md §6.1).
struct VehicleParams {
  double mu = 1.0489;       ///< surface friction coefficient [-]
  double C_Sf = 4.718;      ///< front cornering stiffness [1/rad] (normalised by the axle load)
  double C_Sr = 5.4562;     ///< rear cornering stiffness [1/rad]
  double lf = 0.15875;      ///< CoG to front axle [m]
  double lr = 0.17145;      ///< CoG to rear axle [m]
  double h = 0.074;         ///< CoG height [m]
  double m = 3.74;          ///< mass [kg]
  double I = 0.04712;       ///< yaw moment of inertia [kg m^2]
  double s_min = -0.4189;   ///< min steering angle [rad]
  double s_max = 0.4189;    ///< max steering angle [rad]
  double sv_min = -3.2;     ///< min steering velocity [rad/s]
  double sv_max = 3.2;      ///< max steering velocity [rad/s]
  double v_switch = 7.319;  ///< speed above which acceleration is power-limited [m/s]
  double a_max = 9.51;      ///< max |acceleration| [m/s^2]
  double v_min = -5.0;      ///< min speed [m/s]
  double v_max = 20.0;      ///< max speed [m/s]
  double width = 0.31;      ///< body width [m]
  double length = 0.58;     ///< body length [m]

  double wheelbase() const { return lf + lr; }
  /// Checks physical sanity; on failure writes "VehicleParams::<field> = <v>: <constraint>".
  [[nodiscard]] bool validate(std::string* error) const;
};

/// Saturating lateral tyre force (Pacejka "magic formula", lateral, pure slip):
///   F_y = mu * F_z * D * sin(C * atan(B a - E (B a - atan(B a)))),
/// with B chosen so that the slope at a = 0 equals the ST model's mu * C_S * F_z, i.e.
/// B = C_S / (C D). Peak force = D * mu * F_z. Pacejka, "Tyre and Vehicle Dynamics", 2012, §4.3.
///
/// Axle grip balance (real car only; the defaults reproduce the plain model): the front axle's
/// peak friction is front_mu_rel * mu and its cornering stiffness front_cs_rel * C_Sf, and each axle loses friction to lateral load transfer on
/// load-sensitive tyres. With a wheel-load change dF = share * m * a_y * h / track between the
/// inner and outer wheel of an axle of load F_z (share = roll_share_front for the front axle,
/// 1 - roll_share_front for the rear) and a linear load sensitivity mu(F) = mu (1 - p (F - F0)/F0)
/// per wheel (F0 = F_z / 2), the axle's peak force is mu F_z (1 - p (dF/F0)^2) (Milliken &
/// Milliken, Race Car Vehicle Dynamics, 1995, ch. 18; Pacejka 2012, §4.3.2 load dependence).
/// A front-heavy roll-stiffness share makes the front saturate first: understeer at the limit.
struct PacejkaTyre {
  double C = 1.3;   ///< shape factor [-] (lateral, typical 1.2..1.4)
  double D = 1.0;   ///< peak factor [-] (peak = D mu F_z)
  double E = 0.3;   ///< curvature factor [-] (< 1)
  double front_mu_rel = 1.0;      ///< front peak friction / rear peak friction [-], (0, 1.5]
  /// Front effective cornering stiffness / the ST model's C_Sf [-], (0, 1.5]: steering-system
  /// compliance (servo saver spring, linkage play, servo holding torque against the aligning
  /// moment) turns the commanded wheel angle into less tyre slip, an understeer gradient in the
  /// linear range (Gillespie, Fundamentals of Vehicle Dynamics, 1992, §6 compliance steer).
  double front_cs_rel = 1.0;
  double load_sensitivity = 0.0;  ///< p [-]: relative friction loss per relative wheel-load change, [0, 1)
  double track_m = 0.29;          ///< track width [m] (Traxxas Slash 4x4: about 0.29 m)
  double roll_share_front = 0.5;  ///< front share of the roll stiffness = of the lateral load transfer, [0, 1]
  [[nodiscard]] bool validate(std::string* error) const;
};

/// Longitudinal drivetrain of the real car, applied to the gym controller's acceleration
/// request (the defaults disable every term, i.e. the gym behaviour):
///   a = clip(a_request, -brake_max, accel_max * supply) - c_rr g tanh(v / 0.05) - k_drag v |v|,
/// with the speed target clipped to speed_max * supply. `supply` is the battery's relative
/// voltage under load (set per episode, 1 = full pack).
struct Drivetrain {
  double accel_max = 1e9;        ///< [m/s^2] motor/ESC (current-limit) and throttle-ramp acceleration limit
  double brake_max = 1e9;        ///< [m/s^2] ESC braking (brake-current) deceleration limit
  double rolling_resistance = 0; ///< c_rr [-]: rolling and drivetrain friction force / weight
  double drag_per_mass = 0;      ///< k_drag = 0.5 rho C_d A / m [1/m]
  double speed_max = 1e9;        ///< [m/s] motor speed limit (ESC ERPM limit / ERPM gain)
  double supply = 1.0;           ///< relative battery voltage under load (0, 1]
  bool enabled = false;
  [[nodiscard]] bool validate(std::string* error) const;
  /// The acceleration actually applied for a controller request `accl` at speed v.
  double apply(double accl, double v) const {
    if (!enabled) return accl;
    const double a = std::min(std::max(accl, -brake_max), accel_max * supply);
    return a - rolling_resistance * kGravity * std::tanh(v / 0.05) - drag_per_mass * v * std::abs(v);
  }
  double speed_target(double speed_cmd) const { return enabled ? std::min(speed_cmd, speed_max * supply) : speed_cmd; }
};

/// Peak-friction factor of one axle from lateral load transfer (see PacejkaTyre): a_y [m/s^2],
/// axle load fz_axle [N], share of the load transfer on this axle, mass m [kg], CoG height h [m].
inline double axle_friction_factor(double a_y, double fz_axle, double share, double m, double h,
                                   const PacejkaTyre& t) {
  if (t.load_sensitivity <= 0.0 || fz_axle <= 0.0) return 1.0;
  const double dF = share * m * std::abs(a_y) * h / t.track_m;  // per-wheel load change [N]
  const double ratio = std::min(dF / (0.5 * fz_axle), 1.0);     // <= 1: the inner wheel lifts
  return 1.0 - t.load_sensitivity * ratio * ratio;
}

/// Steering-velocity constraint (f1tenth_gym steering_constraint): zero at the steering limits
/// when pushing outwards, else clipped to [sv_min, sv_max].
inline double steering_constraint(double delta, double sv, const VehicleParams& p) {
  if ((sv <= 0.0 && delta <= p.s_min) || (sv >= 0.0 && delta >= p.s_max)) return 0.0;
  return std::min(std::max(sv, p.sv_min), p.sv_max);
}

/// Acceleration constraint (f1tenth_gym accl_constraints): power limit a_max v_switch / v above
/// v_switch; zero at the speed limits when pushing outwards; else clipped to [-a_max, pos_limit].
inline double accel_constraint(double v, double accl, const VehicleParams& p) {
  const double pos_limit = v > p.v_switch ? p.a_max * p.v_switch / v : p.a_max;
  if ((v <= p.v_min && accl <= 0.0) || (v >= p.v_max && accl >= 0.0)) return 0.0;
  return std::min(std::max(accl, -p.a_max), pos_limit);
}

/// Kinematic single-track model at the CoG in the 7-state layout (thesis_code_differences.md §6.2 4.,
/// CommonRoad KS with slip), for an already-constrained input u. beta_k = atan(tan(delta) lr/l).
inline StState ks_dynamics_cog(const StState& x, const StInput& u, const VehicleParams& p) {
  const double l = p.wheelbase();
  const double delta = x[kDelta], v = x[kV], psi = x[kYaw], beta = x[kSlip];
  const double sv = u[0], accl = u[1];
  const double tan_d = std::tan(delta), cos_d = std::cos(delta);
  const double beta_k = std::atan(tan_d * p.lr / l);
  const double q = tan_d * tan_d * p.lr / l;
  const double d_beta = p.lr * sv / (l * cos_d * cos_d * (1.0 + q * q));
  StState f;
  f[kX] = v * std::cos(beta_k + psi);
  f[kY] = v * std::sin(beta_k + psi);
  f[kDelta] = sv;
  f[kV] = accl;
  f[kYaw] = v * std::cos(beta_k) * tan_d / l;
  f[kYawRate] = (accl * std::cos(beta) * tan_d - v * std::sin(beta) * d_beta * tan_d +
                 v * std::cos(beta) * sv / (cos_d * cos_d)) / l;
  f[kSlip] = d_beta;
  return f;
}

/// f1tenth_gym vehicle_dynamics_st: applies steering_constraint / accel_constraint to the raw
/// input u, then the kinematic model if |v| < 0.5 m/s, else the dynamic single track
/// (thesis_code_differences.md §6.2 4.; Althoff et al., CommonRoad vehicle models 2017, ST).
inline StState st_dynamics(const StState& x, const StInput& u_raw, const VehicleParams& p) {
  const StInput u(steering_constraint(x[kDelta], u_raw[0], p), accel_constraint(x[kV], u_raw[1], p));
  if (std::abs(x[kV]) < kKinematicSwitchV) return ks_dynamics_cog(x, u, p);
  const double g = kGravity, l = p.wheelbase(), mu = p.mu, m = p.m, I = p.I;
  const double delta = x[kDelta], v = x[kV], psi = x[kYaw], r = x[kYawRate], beta = x[kSlip];
  const double accl = u[1];
  const double fz_f = g * p.lr - accl * p.h;  // front axle load / m * l
  const double fz_r = g * p.lf + accl * p.h;  // rear axle load / m * l
  StState f;
  f[kX] = v * std::cos(beta + psi);
  f[kY] = v * std::sin(beta + psi);
  f[kDelta] = u[0];
  f[kV] = accl;
  f[kYaw] = r;
  f[kYawRate] = -mu * m / (v * I * l) * (p.lf * p.lf * p.C_Sf * fz_f + p.lr * p.lr * p.C_Sr * fz_r) * r +
                mu * m / (I * l) * (p.lr * p.C_Sr * fz_r - p.lf * p.C_Sf * fz_f) * beta +
                mu * m / (I * l) * p.lf * p.C_Sf * fz_f * delta;
  f[kSlip] = (mu / (v * v * l) * (p.C_Sr * fz_r * p.lr - p.C_Sf * fz_f * p.lf) - 1.0) * r -
             mu / (v * l) * (p.C_Sr * fz_r + p.C_Sf * fz_f) * beta + mu / (v * l) * p.C_Sf * fz_f * delta;
  return f;
}

/// Pacejka lateral force [N] for slip angle alpha [rad], normal load fz [N], cornering stiffness
/// c_s [1/rad] (normalised as in the ST model) and friction mu. `peak_rel` scales the peak force
/// (D mu F_z peak_rel) and `stiffness_rel` the slope at alpha = 0 (mu C_S F_z stiffness_rel):
/// B = C_S stiffness_rel / (C D peak_rel).
inline double pacejka_lateral_force(double alpha, double fz, double c_s, double mu, const PacejkaTyre& t,
                                    double peak_rel = 1.0, double stiffness_rel = 1.0) {
  const double b = c_s * stiffness_rel / (t.C * t.D * peak_rel);
  const double ba = b * alpha;
  return mu * peak_rel * fz * t.D * std::sin(t.C * std::atan(ba - t.E * (ba - std::atan(ba))));
}

/// Single track with saturating Pacejka lateral tyre forces (the `real` world's tyres). Same
/// kinematics, load transfer and linearised slip angles as the ST model:
///   alpha_f = delta - beta - lf r / v,  alpha_r = -beta + lr r / v,
///   F_zf = m (g lr - a h) / l,  F_zr = m (g lf + a h) / l,
///   r_dot = (lf F_yf - lr F_yr) / I,  beta_dot = (F_yf + F_yr) / (m v) - r,
/// so that for small slip it reduces exactly to st_dynamics (F_y = mu C_S F_z alpha) when the
/// grip balance is neutral (front_mu_rel = front_cs_rel = 1, load_sensitivity 0); else each axle's
/// peak force is scaled (front_mu_rel, axle_friction_factor with a_y = v r) and the front
/// cornering stiffness by front_cs_rel. Below
/// 0.5 m/s the kinematic model is used, as in st_dynamics. Constraints applied as st_dynamics.
inline StState st_dynamics_pacejka(const StState& x, const StInput& u_raw, const VehicleParams& p,
                                   const PacejkaTyre& tyre) {
  const StInput u(steering_constraint(x[kDelta], u_raw[0], p), accel_constraint(x[kV], u_raw[1], p));
  if (std::abs(x[kV]) < kKinematicSwitchV) return ks_dynamics_cog(x, u, p);
  const double g = kGravity, l = p.wheelbase();
  const double delta = x[kDelta], v = x[kV], psi = x[kYaw], r = x[kYawRate], beta = x[kSlip];
  const double accl = u[1];
  const double fz_f = p.m * (g * p.lr - accl * p.h) / l;
  const double fz_r = p.m * (g * p.lf + accl * p.h) / l;
  const double alpha_f = delta - beta - p.lf * r / v;
  const double alpha_r = -beta + p.lr * r / v;
  // Lateral acceleration for the load transfer from the current state (quasi-steady v r).
  const double a_y = v * r;
  const double peak_f = tyre.front_mu_rel * axle_friction_factor(a_y, fz_f, tyre.roll_share_front, p.m, p.h, tyre);
  const double peak_r = axle_friction_factor(a_y, fz_r, 1.0 - tyre.roll_share_front, p.m, p.h, tyre);
  const double fy_f = pacejka_lateral_force(alpha_f, fz_f, p.C_Sf, p.mu, tyre, peak_f, tyre.front_cs_rel);
  const double fy_r = pacejka_lateral_force(alpha_r, fz_r, p.C_Sr, p.mu, tyre, peak_r);
  StState f;
  f[kX] = v * std::cos(beta + psi);
  f[kY] = v * std::sin(beta + psi);
  f[kDelta] = u[0];
  f[kV] = accl;
  f[kYaw] = r;
  f[kYawRate] = (p.lf * fy_f - p.lr * fy_r) / p.I;
  f[kSlip] = (fy_f + fy_r) / (p.m * v) - r;
  return f;
}

/// f1tenth_gym `pid` controller (thesis_code_differences.md §6.2 2.): target speed and steering angle ->
/// [steering velocity, acceleration] given the current speed v and steering angle delta.
inline StInput speed_steer_controller(double speed_target, double steer_target, double v, double delta,
                                      const VehicleParams& p) {
  const double steer_diff = steer_target - delta;
  const double sv = std::abs(steer_diff) > 1e-4 ? (steer_diff > 0 ? p.sv_max : -p.sv_max) : 0.0;
  const double e = speed_target - v;
  double kp;
  if (v > 0.0) {
    kp = e > 0.0 ? 10.0 * p.a_max / p.v_max : 10.0 * p.a_max / (-p.v_min);
  } else {
    kp = e > 0.0 ? 2.0 * p.a_max / p.v_max : 2.0 * p.a_max / (-p.v_min);
  }
  return StInput(sv, kp * e);
}

/// One classic RK4 step of x_dot = f(x) over dt (the input is held constant: f closes over it).
template <typename F>
StState rk4_step(const F& f, const StState& x, double dt) {
  const StState k1 = f(x);
  const StState k2 = f(StState(x + 0.5 * dt * k1));
  const StState k3 = f(StState(x + 0.5 * dt * k2));
  const StState k4 = f(StState(x + dt * k3));
  return x + dt / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
}

/// One explicit Euler step (for comparisons and tests).
template <typename F>
StState euler_step(const F& f, const StState& x, double dt) {
  return x + dt * f(x);
}

/// f1tenth_gym yaw wrap after each step: one subtraction/addition of 2 pi into [0, 2 pi].
inline void wrap_yaw_gym(StState& x) {
  if (x[kYaw] > kTwoPi) x[kYaw] -= kTwoPi;
  if (x[kYaw] < 0.0) x[kYaw] += kTwoPi;
}

/// Which lateral tyre law integrates the body dynamics.
enum class TyreModel : int { kLinear = 0, kPacejka = 1 };

/// The gym race car at the physics rate: steering FIFO (2 physics steps), speed/steer
/// controller, RK4, yaw wrap (thesis_code_differences.md §6.2 1.-5.). Value type, no allocation.
class Vehicle {
 public:
  static constexpr int kSteerDelaySteps = 2;

  Vehicle() { state_.setZero(); }
  explicit Vehicle(const VehicleParams& p, TyreModel tyre = TyreModel::kLinear, PacejkaTyre pacejka = {},
                   Drivetrain drive = {})
      : params_(p), tyre_model_(tyre), pacejka_(pacejka), drive_(drive) {
    state_.setZero();
  }
  /// Battery voltage under load for the next steps (Drivetrain::supply).
  void set_supply(double supply) { drive_.supply = supply; }

  /// Gym reset: state zero except x, y, yaw and v; steering buffer cleared.
  void reset(double x, double y, double yaw, double v) {
    state_.setZero();
    state_[kX] = x;
    state_[kY] = y;
    state_[kYaw] = yaw;
    state_[kV] = v;
    fifo_count_ = 0;
  }

  /// One physics step of dt with raw commands (steering angle [rad], speed [m/s]); the drivetrain
  /// (if enabled) limits the speed target and the controller's acceleration.
  void step(double steer_cmd, double speed_cmd, double dt) {
    // 1. steering FIFO: the command from kSteerDelaySteps steps earlier (0 while it fills).
    double steer = 0.0;
    if (fifo_count_ >= kSteerDelaySteps) steer = fifo_[kSteerDelaySteps - 1];
    for (int i = kSteerDelaySteps - 1; i > 0; --i) fifo_[i] = fifo_[i - 1];
    fifo_[0] = steer_cmd;
    if (fifo_count_ < kSteerDelaySteps) ++fifo_count_;
    // 2. controller, 3.-5. constrained dynamics, RK4, yaw wrap.
    StInput u = speed_steer_controller(drive_.speed_target(speed_cmd), steer, state_[kV], state_[kDelta], params_);
    u[1] = drive_.apply(u[1], state_[kV]);
    if (tyre_model_ == TyreModel::kLinear) {
      state_ = rk4_step([&](const StState& s) { return st_dynamics(s, u, params_); }, state_, dt);
    } else {
      state_ = rk4_step([&](const StState& s) { return st_dynamics_pacejka(s, u, params_, pacejka_); }, state_,
                        dt);
    }
    wrap_yaw_gym(state_);
  }

  /// Stops the car in place (v, yaw rate, slip zeroed; the gym zeroes state[3:] on collision, we
  /// keep the yaw so the pose stays meaningful).
  void stop() {
    state_[kV] = 0.0;
    state_[kYawRate] = 0.0;
    state_[kSlip] = 0.0;
  }

  const StState& state() const { return state_; }
  StState& mutable_state() { return state_; }
  const VehicleParams& params() const { return params_; }
  TyreModel tyre_model() const { return tyre_model_; }

 private:
  VehicleParams params_{};
  TyreModel tyre_model_ = TyreModel::kLinear;
  PacejkaTyre pacejka_{};
  Drivetrain drive_{};
  StState state_;
  double fifo_[kSteerDelaySteps] = {};
  int fifo_count_ = 0;
};

}  // namespace f1ope::sim
