// Tests of the f1tenth_gym single-track vehicle. Reference derivatives are recomputed here from
// the equations of thesis_code_differences.md §6.2 in a deliberately naive, independent form.
#include "f1ope/sim/vehicle.hpp"

#include <gtest/gtest.h>

#include <array>
#include <cmath>

namespace f1ope::sim {
namespace {

using Arr7 = std::array<double, 7>;

// Naive reference: constants spelled out as literals (f1tenth_gym default_config).
constexpr double MU = 1.0489, CSF = 4.718, CSR = 5.4562, LF = 0.15875, LR = 0.17145, H = 0.074,
                 M = 3.74, II = 0.04712, G = 9.81;

double clip(double v, double lo, double hi) { return v < lo ? lo : (v > hi ? hi : v); }

Arr7 reference_derivative(const Arr7& s, double sv_raw, double a_raw) {
  // constraints
  double sv;
  if ((sv_raw <= 0 && s[2] <= -0.4189) || (sv_raw >= 0 && s[2] >= 0.4189)) sv = 0;
  else sv = clip(sv_raw, -3.2, 3.2);
  double plim = s[3] > 7.319 ? 9.51 * 7.319 / s[3] : 9.51;
  double a;
  if ((s[3] <= -5.0 && a_raw <= 0) || (s[3] >= 20.0 && a_raw >= 0)) a = 0;
  else a = clip(a_raw, -9.51, plim);
  const double L = LF + LR;
  Arr7 d{};
  if (std::fabs(s[3]) < 0.5) {
    const double bk = std::atan(std::tan(s[2]) * LR / L);
    d[0] = s[3] * std::cos(bk + s[4]);
    d[1] = s[3] * std::sin(bk + s[4]);
    d[2] = sv;
    d[3] = a;
    d[4] = s[3] * std::cos(bk) * std::tan(s[2]) / L;
    const double tt = std::pow(std::tan(s[2]), 2) * LR / L;
    d[6] = LR * sv / (L * std::pow(std::cos(s[2]), 2) * (1 + tt * tt));
    d[5] = (1 / L) * (a * std::cos(s[6]) * std::tan(s[2]) - s[3] * std::sin(s[6]) * d[6] * std::tan(s[2]) +
                      s[3] * std::cos(s[6]) * sv / std::pow(std::cos(s[2]), 2));
    return d;
  }
  const double v = s[3], r = s[5], b = s[6], del = s[2];
  const double A = G * LR - a * H, B = G * LF + a * H;
  d[0] = v * std::cos(b + s[4]);
  d[1] = v * std::sin(b + s[4]);
  d[2] = sv;
  d[3] = a;
  d[4] = r;
  d[5] = -MU * M / (v * II * L) * (LF * LF * CSF * A + LR * LR * CSR * B) * r +
         MU * M / (II * L) * (LR * CSR * B - LF * CSF * A) * b + MU * M / (II * L) * LF * CSF * A * del;
  d[6] = (MU / (v * v * L) * (CSR * B * LR - CSF * A * LF) - 1) * r - MU / (v * L) * (CSR * B + CSF * A) * b +
         MU / (v * L) * CSF * A * del;
  return d;
}

StState to_state(const Arr7& a) {
  StState s;
  for (int i = 0; i < 7; ++i) s[i] = a[static_cast<size_t>(i)];
  return s;
}

struct Case {
  Arr7 s;
  double sv, a;
};

TEST(Vehicle, DerivativesMatchNaiveReferenceTable) {
  const Case cases[] = {
      {{0, 0, 0, 0, 0, 0, 0}, 0, 0},                     // at rest
      {{1, 2, 0.1, 0.3, 1.0, 0.05, 0.02}, 1.0, 2.0},     // kinematic branch
      {{0, 0, -0.2, -0.4, 5.0, -0.1, -0.01}, -2.0, -3.0},// kinematic, reversing
      {{0, 0, 0.05, 0.5, 0.0, 0.0, 0.0}, 0.0, 1.0},      // exactly at the switch -> ST
      {{3, -1, 0.1, 2.0, 0.5, 0.3, 0.05}, 3.0, 4.0},     // ST
      {{0, 0, -0.3, 5.0, 4.0, -1.0, -0.1}, -5.0, -12.0}, // ST, clipped sv and a
      {{0, 0, 0.4189, 3.0, 2.0, 0.8, 0.0}, 1.0, 0.0},    // steering at max, pushing out -> sv 0
      {{0, 0, -0.4189, 3.0, 2.0, -0.8, 0.0}, 1.0, 0.0},  // at min, pushing in -> allowed
      {{0, 0, 0.0, 10.0, 0.0, 0.0, 0.0}, 0.0, 9.0},      // power limited above v_switch
      {{0, 0, 0.0, 20.0, 0.0, 0.0, 0.0}, 0.0, 1.0},      // at v_max, accelerating -> 0
      {{0, 0, 0.2, 8.0, 6.0, 2.0, 0.2}, -1.0, -9.0},     // fast cornering
  };
  const VehicleParams p;
  for (const auto& c : cases) {
    const Arr7 ref = reference_derivative(c.s, c.sv, c.a);
    const StState got = st_dynamics(to_state(c.s), StInput(c.sv, c.a), p);
    for (int i = 0; i < 7; ++i)
      EXPECT_NEAR(got[i], ref[static_cast<size_t>(i)], 1e-12 * (1 + std::fabs(ref[static_cast<size_t>(i)])))
          << "component " << i << " state v=" << c.s[3];
  }
}

TEST(Vehicle, ConstraintsByHand) {
  const VehicleParams p;
  EXPECT_DOUBLE_EQ(steering_constraint(0.0, 5.0, p), 3.2);
  EXPECT_DOUBLE_EQ(steering_constraint(0.0, -5.0, p), -3.2);
  EXPECT_DOUBLE_EQ(steering_constraint(0.4189, 1.0, p), 0.0);
  EXPECT_DOUBLE_EQ(steering_constraint(0.4189, -1.0, p), -1.0);
  EXPECT_DOUBLE_EQ(accel_constraint(10.0, 9.0, p), 9.51 * 7.319 / 10.0);
  EXPECT_DOUBLE_EQ(accel_constraint(1.0, 20.0, p), 9.51);
  EXPECT_DOUBLE_EQ(accel_constraint(1.0, -20.0, p), -9.51);
  EXPECT_DOUBLE_EQ(accel_constraint(-5.0, -1.0, p), 0.0);
}

TEST(Vehicle, ControllerGainsByHand) {
  const VehicleParams p;
  // v > 0, accelerating: 10 * 9.51 / 20 = 4.755 per m/s error.
  StInput u = speed_steer_controller(2.0, 0.1, 1.0, 0.0, p);
  EXPECT_DOUBLE_EQ(u[0], 3.2);
  EXPECT_NEAR(u[1], 4.755, 1e-12);
  // v > 0, braking: 10 * 9.51 / 5 = 19.02 per m/s.
  u = speed_steer_controller(1.0, -0.1, 2.0, 0.0, p);
  EXPECT_DOUBLE_EQ(u[0], -3.2);
  EXPECT_NEAR(u[1], -19.02, 1e-12);
  // v <= 0: 2 a_max / v_max = 0.951, 2 a_max / 5 = 3.804.
  u = speed_steer_controller(1.0, 0.00005, 0.0, 0.0, p);
  EXPECT_DOUBLE_EQ(u[0], 0.0);  // |diff| <= 1e-4 -> no steering velocity
  EXPECT_NEAR(u[1], 0.951, 1e-12);
  u = speed_steer_controller(-1.0, 0.0, 0.0, 0.0, p);
  EXPECT_NEAR(u[1], -3.804, 1e-12);
}

TEST(Vehicle, Rk4MatchesTinyStepEulerWithFourthOrderError) {
  // Against a 200000-substep Euler "exact" solution, one RK4 step of 0.01 s has a local error of
  // O(h^5): small, and about 32x smaller for h/2 (two half steps: ~16x).
  const VehicleParams p;
  for (double v : {0.3, 1.5, 4.0}) {
    StState x0;
    x0 << 1.0, -2.0, 0.15, v, 0.7, 0.4, 0.03;
    const StInput u(1.5, 2.0);
    auto f = [&](const StState& s) { return st_dynamics(s, u, p); };
    const StState rk = rk4_step(f, x0, 0.01);
    const StState rk_half = rk4_step(f, rk4_step(f, x0, 0.005), 0.005);
    StState e = x0;
    const int n = 200000;
    for (int i = 0; i < n; ++i) e = euler_step(f, e, 0.01 / n);
    const double err = (rk - e).norm(), err_half = (rk_half - e).norm();
    EXPECT_LT(err, 5e-4) << "v=" << v;
    // Euler's own O(h) error (~1e-7 here) floors the ratio; demand clearly better than 3rd order.
    if (err > 1e-6) {
      EXPECT_GT(err / err_half, 8.0) << "v=" << v;
    }
  }
}

TEST(Vehicle, KinematicAndSingleTrackAgreeNearSwitchingSpeed) {
  // At low speed the ST model's steady state must approach the kinematic one: start ST at the
  // kinematic slip/yaw rate slightly above 0.5 m/s, hold speed and steering, and compare.
  const VehicleParams p;
  const double l = p.wheelbase(), delta = 0.2, v = 0.52;
  const double bk = std::atan(std::tan(delta) * p.lr / l);
  const double rk = v * std::cos(bk) * std::tan(delta) / l;
  StState x;
  x << 0, 0, delta, v, 0, rk, bk;
  auto f = [&](const StState& s) { return st_dynamics(s, StInput(0.0, 0.0), p); };
  for (int i = 0; i < 300; ++i) x = rk4_step(f, x, 0.01);
  EXPECT_NEAR(x[kYawRate], rk, 0.05 * rk);
  EXPECT_NEAR(x[kSlip], bk, 0.1 * std::fabs(bk));
  // Instantaneous position/heading rates agree to O(dv) across the switch.
  const double rk_switch = 0.5 * std::cos(bk) * std::tan(delta) / l;
  StState below;
  below << 0, 0, delta, 0.4999, 0.3, rk_switch, bk;
  StState above = below;
  above[kV] = 0.5001;
  const StState fk = st_dynamics(below, StInput(0, 0), p), fs = st_dynamics(above, StInput(0, 0), p);
  EXPECT_NEAR(fk[kX], fs[kX], 1e-3);
  EXPECT_NEAR(fk[kY], fs[kY], 1e-3);
  EXPECT_NEAR(fk[kYaw], fs[kYaw], 1e-3);
}

TEST(Vehicle, PacejkaReducesToLinearForSmallSlipAndSaturates) {
  const VehicleParams p;
  const PacejkaTyre t;
  StState x;
  x << 0, 0, 1e-4, 3.0, 0.2, 1e-4, 1e-5;
  const StState lin = st_dynamics(x, StInput(0.5, 1.0), p);
  const StState pac = st_dynamics_pacejka(x, StInput(0.5, 1.0), p, t);
  for (int i = 0; i < 7; ++i) EXPECT_NEAR(pac[i], lin[i], 1e-6 * (1 + std::fabs(lin[i]))) << i;
  // Force law: slope mu C_S F_z at 0, peak D mu F_z (reached where C atan(...) = pi/2).
  const double fz = 10.0, cs = 4.718, mu = 0.8;
  const double slope = (pacejka_lateral_force(1e-7, fz, cs, mu, t) - pacejka_lateral_force(-1e-7, fz, cs, mu, t)) / 2e-7;
  EXPECT_NEAR(slope, mu * cs * fz, 1e-4);
  double peak = 0;
  for (double a = 0; a < 1.5; a += 1e-4) peak = std::max(peak, pacejka_lateral_force(a, fz, cs, mu, t));
  EXPECT_NEAR(peak, t.D * mu * fz, 1e-6);
  EXPECT_LT(pacejka_lateral_force(0.5, fz, cs, mu, t), mu * cs * fz * 0.5);  // below linear
}

TEST(Vehicle, NeutralGripBalanceLeavesThePacejkaModelUnchanged) {
  // front_mu_rel 1 and load_sensitivity 0 are the plain Pacejka model, bit for bit.
  const VehicleParams p;
  PacejkaTyre plain, neutral;
  neutral.track_m = 0.4;
  neutral.roll_share_front = 0.9;  // no effect while load_sensitivity = 0
  StState x;
  x << 0, 0, 0.3, 3.0, 0.2, 2.0, 0.05;
  const StState a = st_dynamics_pacejka(x, StInput(0.5, 1.0), p, plain);
  const StState b = st_dynamics_pacejka(x, StInput(0.5, 1.0), p, neutral);
  for (int i = 0; i < 7; ++i) EXPECT_EQ(a[i], b[i]) << i;
}

TEST(Vehicle, AxleFrictionFactorFromLateralLoadTransfer) {
  // Hand computation: dF = share m a_y h / track = 0.65 * 3.74 * 5 * 0.074 / 0.29 = 3.1016 N,
  // F0 = 19.0 / 2 = 9.5 N, factor = 1 - p (dF / F0)^2 with p = 0.3.
  PacejkaTyre t;
  t.load_sensitivity = 0.3;
  t.track_m = 0.29;
  const double dF = 0.65 * 3.74 * 5.0 * 0.074 / 0.29;
  EXPECT_NEAR(axle_friction_factor(5.0, 19.0, 0.65, 3.74, 0.074, t), 1.0 - 0.3 * std::pow(dF / 9.5, 2), 1e-15);
  EXPECT_DOUBLE_EQ(axle_friction_factor(-5.0, 19.0, 0.65, 3.74, 0.074, t),
                   axle_friction_factor(5.0, 19.0, 0.65, 3.74, 0.074, t));  // symmetric in a_y
  // Inner wheel lifted: the ratio saturates at 1.
  EXPECT_DOUBLE_EQ(axle_friction_factor(500.0, 19.0, 1.0, 3.74, 0.074, t), 1.0 - 0.3);
  t.load_sensitivity = 0.0;
  EXPECT_DOUBLE_EQ(axle_friction_factor(5.0, 19.0, 0.65, 3.74, 0.074, t), 1.0);
}

// Steady cornering at constant speed and steering, integrated until it settles: yaw rate [rad/s].
double settled_yaw_rate(const PacejkaTyre& t, double v, double delta) {
  VehicleParams p;
  p.mu = 0.787;
  StState x;
  x << 0, 0, delta, v, 0, 0, 0;
  for (int i = 0; i < 4000; ++i)
    x = rk4_step([&](const StState& s) { return st_dynamics_pacejka(s, StInput(0, 0), p, t); }, x, 0.001);
  return x[kYawRate];
}

TEST(Vehicle, WeakFrontAxleUndersteersAtTheLimitOnly) {
  PacejkaTyre neutral, weak_front, compliant;
  weak_front.front_mu_rel = 0.45;
  compliant.front_cs_rel = 0.45;
  // Far below the grip limit (1 m/s, 0.1 rad: a_y ~ 0.3 m/s^2) the balance does not matter ...
  const double slow_n = settled_yaw_rate(neutral, 1.0, 0.1), slow_w = settled_yaw_rate(weak_front, 1.0, 0.1);
  EXPECT_NEAR(slow_w, slow_n, 0.01 * slow_n);
  // ... at the limit (4 m/s, 0.3 rad asks for ~ 45 m/s^2) the front saturates: the car turns less
  // ("drifts to the outside"), and its lateral acceleration v r stays near the front's grip.
  const double fast_n = settled_yaw_rate(neutral, 4.0, 0.3), fast_w = settled_yaw_rate(weak_front, 4.0, 0.3);
  EXPECT_LT(fast_w, 0.75 * fast_n);
  EXPECT_LT(4.0 * fast_w, 0.45 * 0.787 * kGravity * 1.05);
  // Steering compliance (a softer front) understeers already in the linear range: steady state
  // r = v delta / (L + K v^2) with K > 0 grows as the front stiffness drops.
  EXPECT_LT(settled_yaw_rate(compliant, 1.0, 0.1), 0.97 * slow_n);
}

TEST(Vehicle, DrivetrainLimitsAccelerationAndAddsResistance) {
  Drivetrain d;
  EXPECT_DOUBLE_EQ(d.apply(9.0, 2.0), 9.0);  // disabled: the gym's request unchanged
  EXPECT_DOUBLE_EQ(d.speed_target(7.0), 7.0);
  d.enabled = true;
  d.accel_max = 6.0;
  d.brake_max = 5.0;
  d.rolling_resistance = 0.03;
  d.drag_per_mass = 0.5 * 1.2 * 0.02 / 3.74;
  d.speed_max = 5.04;
  d.supply = 0.9;
  const double resist = 0.03 * kGravity * std::tanh(2.0 / 0.05) + d.drag_per_mass * 4.0;
  EXPECT_DOUBLE_EQ(d.apply(9.0, 2.0), 6.0 * 0.9 - resist);
  EXPECT_DOUBLE_EQ(d.apply(-9.0, 2.0), -5.0 - resist);
  EXPECT_DOUBLE_EQ(d.apply(1.0, 2.0), 1.0 - resist);
  EXPECT_DOUBLE_EQ(d.apply(0.0, 0.0), 0.0);  // no creep at standstill
  EXPECT_DOUBLE_EQ(d.speed_target(7.0), 5.04 * 0.9);
  EXPECT_DOUBLE_EQ(d.speed_target(3.0), 3.0);
  // A car with the limited drivetrain gains at most accel_max * supply * t.
  Vehicle limited(VehicleParams{}, TyreModel::kPacejka, PacejkaTyre{}, d), gym(VehicleParams{});
  limited.reset(0, 0, 0, 1.0);
  gym.reset(0, 0, 0, 1.0);
  for (int i = 0; i < 20; ++i) {
    limited.step(0.0, 5.0, 0.01);
    gym.step(0.0, 5.0, 0.01);
  }
  EXPECT_LT(limited.state()[kV], 1.0 + 0.2 * 6.0 * 0.9 + 1e-9);
  EXPECT_GT(gym.state()[kV], 1.0 + 0.2 * 6.0);  // the gym's 9.51 m/s^2
  std::string err;
  EXPECT_TRUE(d.validate(&err));
  d.supply = 0.0;
  EXPECT_FALSE(d.validate(&err));
  EXPECT_NE(err.find("Drivetrain::supply"), std::string::npos);
}

TEST(Vehicle, SteeringFifoDelaysTwoPhysicsSteps) {
  Vehicle car{VehicleParams{}};
  car.reset(0, 0, 0, 1.0);
  car.step(0.3, 1.0, 0.01);  // used: 0
  EXPECT_DOUBLE_EQ(car.state()[kDelta], 0.0);
  car.step(0.3, 1.0, 0.01);  // used: 0
  EXPECT_DOUBLE_EQ(car.state()[kDelta], 0.0);
  car.step(0.3, 1.0, 0.01);  // used: 0.3 -> sv = 3.2 for 0.01 s
  EXPECT_NEAR(car.state()[kDelta], 0.032, 1e-12);
}

TEST(Vehicle, YawWrapsIntoZeroTwoPi) {
  StState x = StState::Zero();
  x[kYaw] = kTwoPi + 0.1;
  wrap_yaw_gym(x);
  EXPECT_NEAR(x[kYaw], 0.1, 1e-12);
  x[kYaw] = -0.1;
  wrap_yaw_gym(x);
  EXPECT_NEAR(x[kYaw], kTwoPi - 0.1, 1e-12);
  // A car turning left through yaw 0 stays in [0, 2pi].
  Vehicle car{VehicleParams{}};
  car.reset(0, 0, kTwoPi - 0.01, 2.0);
  for (int i = 0; i < 200; ++i) {
    car.step(0.3, 2.0, 0.01);
    ASSERT_GE(car.state()[kYaw], 0.0);
    ASSERT_LE(car.state()[kYaw], kTwoPi);
  }
}

TEST(Vehicle, ParamsValidateNamesTheField) {
  VehicleParams p;
  std::string err;
  EXPECT_TRUE(p.validate(&err));
  p.m = -1;
  EXPECT_FALSE(p.validate(&err));
  EXPECT_EQ(err, "VehicleParams::m = -1: must be > 0");
}

}  // namespace
}  // namespace f1ope::sim
