// Tests of the world YAML loader: bundled files equal the documented defaults; every bad input
// gives an error naming the file and key.
#include "f1ope/sim/world_config.hpp"

#include <gtest/gtest.h>

#include <fstream>
#include <regex>
#include <sstream>

#include "f1ope/core/error.hpp"
#include "support/test_util.hpp"

namespace f1ope::sim {
namespace {

TEST(WorldConfig, BundledSimYamlEqualsGymDefaults) {
  const WorldConfig c = load_world_config(test::source_path("worlds/sim.yaml"));
  EXPECT_EQ(c.type, WorldType::kSim);
  EXPECT_DOUBLE_EQ(c.physics_dt_s, 0.01);
  EXPECT_EQ(c.substeps, 5);
  EXPECT_DOUBLE_EQ(c.agent_period_s(), 0.05);
  EXPECT_EQ(c.max_steps, 250);
  EXPECT_DOUBLE_EQ(c.vehicle.mu, 1.0489);
  EXPECT_DOUBLE_EQ(c.vehicle.C_Sr, 5.4562);
  EXPECT_DOUBLE_EQ(c.vehicle.length, 0.58);
  EXPECT_EQ(c.lidar.num_beams, 1080);
  EXPECT_NEAR(c.lidar.angle_min_rad, -2.35, 1e-12);
  EXPECT_NEAR(c.lidar.angle_increment_rad * 1079, 4.7, 1e-12);
  EXPECT_DOUBLE_EQ(c.lidar.range_noise_std_m, 0.01);
  EXPECT_EQ(c.cone.rule, ConeRule::kThesis);
  EXPECT_DOUBLE_EQ(c.cone.threshold_m, 0.3);
  EXPECT_TRUE(c.body_collision);
}

TEST(WorldConfig, BundledRealYamlEqualsRealDefaults) {
  const WorldConfig c = load_world_config(test::source_path("worlds/real.yaml"));
  const WorldConfig d = WorldConfig::real_defaults();
  EXPECT_EQ(c.type, WorldType::kReal);
  EXPECT_DOUBLE_EQ(c.physics_dt_s, d.physics_dt_s);
  EXPECT_EQ(c.substeps, d.substeps);
  EXPECT_DOUBLE_EQ(c.latency.median_s, d.latency.median_s);
  EXPECT_DOUBLE_EQ(c.latency.spike_prob, d.latency.spike_prob);
  EXPECT_DOUBLE_EQ(c.sensors.lidar_hz, d.sensors.lidar_hz);
  EXPECT_DOUBLE_EQ(c.sensors.odom_slip_gain, d.sensors.odom_slip_gain);
  EXPECT_EQ(c.sensors.omega_from_imu, d.sensors.omega_from_imu);
  EXPECT_EQ(c.sensors.filter_yaw_from_imu, d.sensors.filter_yaw_from_imu);
  EXPECT_EQ(c.sensors.filter_odom_extrapolation, d.sensors.filter_odom_extrapolation);
  EXPECT_TRUE(c.sensors.filter_odom_extrapolation);
  EXPECT_DOUBLE_EQ(c.localization.mcl.alpha_lateral, d.localization.mcl.alpha_lateral);
  EXPECT_DOUBLE_EQ(c.actuators.speed_tau_s, d.actuators.speed_tau_s);
  EXPECT_EQ(c.tyre.model, TyreModel::kPacejka);
  EXPECT_DOUBLE_EQ(c.tyre.mu_scale, d.tyre.mu_scale);
  EXPECT_EQ(c.localization.model, LocalizationConfig::Model::kMcl);
  EXPECT_EQ(c.localization.mcl.num_particles, d.localization.mcl.num_particles);
  EXPECT_DOUBLE_EQ(c.lidar.range_noise_std_m, d.lidar.range_noise_std_m);
  EXPECT_DOUBLE_EQ(c.car_spread.mu_rel, d.car_spread.mu_rel);
  EXPECT_DOUBLE_EQ(c.tyre.pacejka.front_mu_rel, d.tyre.pacejka.front_mu_rel);
  EXPECT_DOUBLE_EQ(c.tyre.pacejka.front_cs_rel, d.tyre.pacejka.front_cs_rel);
  EXPECT_DOUBLE_EQ(c.tyre.pacejka.load_sensitivity, d.tyre.pacejka.load_sensitivity);
  EXPECT_DOUBLE_EQ(c.tyre.pacejka.roll_share_front, d.tyre.pacejka.roll_share_front);
  EXPECT_DOUBLE_EQ(c.drivetrain.accel_max_mps2, d.drivetrain.accel_max_mps2);
  EXPECT_DOUBLE_EQ(c.drivetrain.brake_max_mps2, d.drivetrain.brake_max_mps2);
  EXPECT_DOUBLE_EQ(c.drivetrain.battery_sag_rel, d.drivetrain.battery_sag_rel);
  EXPECT_DOUBLE_EQ(c.actuators.steer_deadband_rad, d.actuators.steer_deadband_rad);
}

TEST(WorldConfig, GapSeverityFamilyDiffersOnlyInPhysicalParameters) {
  const WorldConfig mild = load_world_config(test::source_path("worlds/real-mild.yaml"));
  const WorldConfig real = load_world_config(test::source_path("worlds/real.yaml"));
  const WorldConfig harsh = load_world_config(test::source_path("worlds/real-harsh.yaml"));
  // Same timing, sensors and localisation ...
  for (const WorldConfig* w : {&mild, &harsh}) {
    EXPECT_DOUBLE_EQ(w->latency.median_s, real.latency.median_s);
    EXPECT_DOUBLE_EQ(w->sensors.lidar_hz, real.sensors.lidar_hz);
    EXPECT_EQ(w->localization.mcl.num_particles, real.localization.mcl.num_particles);
    EXPECT_EQ(w->physics_dt_s, real.physics_dt_s);
  }
  // ... the gap grows with the front-axle grip deficit and the drivetrain limits.
  EXPECT_GT(mild.tyre.pacejka.front_mu_rel, real.tyre.pacejka.front_mu_rel);
  EXPECT_GT(real.tyre.pacejka.front_mu_rel, harsh.tyre.pacejka.front_mu_rel);
  EXPECT_GT(mild.tyre.pacejka.front_cs_rel, real.tyre.pacejka.front_cs_rel);
  EXPECT_GT(real.tyre.pacejka.front_cs_rel, harsh.tyre.pacejka.front_cs_rel);
  EXPECT_GE(mild.tyre.mu_scale, real.tyre.mu_scale);
  EXPECT_GE(real.tyre.mu_scale, harsh.tyre.mu_scale);
}

TEST(WorldConfig, OverridesAreRead) {
  const WorldConfig c = parse_world_config(
      "type: real\nlatency: {median_s: 0.08, spike_prob: 0}\nlocalization: {model: noise}\n"
      "sensors: {omega_source: imu, filter_yaw_source: odom, filter_odom_extrapolation: false}\n"
      "tyre: {model: linear, front_mu_rel: 0.6, front_cs_rel: 0.7, load_sensitivity: 0.2, track_m: 0.3, roll_share_front: 0.7}\n"
      "drivetrain: {accel_max_mps2: 3, brake_max_mps2: 4, rolling_resistance: 0.01, drag_area_m2: 0.03,\n"
      "  speed_max_mps: 4.5, battery_sag_rel: 0.1}\nactuators: {steer_deadband_rad: 0.004}\n"
      "car_instance: 3\ntermination: {cone: thesis-code}\n",
      "t.yaml");
  EXPECT_DOUBLE_EQ(c.tyre.pacejka.front_mu_rel, 0.6);
  EXPECT_DOUBLE_EQ(c.tyre.pacejka.front_cs_rel, 0.7);
  EXPECT_DOUBLE_EQ(c.tyre.pacejka.load_sensitivity, 0.2);
  EXPECT_DOUBLE_EQ(c.tyre.pacejka.track_m, 0.3);
  EXPECT_DOUBLE_EQ(c.tyre.pacejka.roll_share_front, 0.7);
  EXPECT_DOUBLE_EQ(c.drivetrain.accel_max_mps2, 3.0);
  EXPECT_DOUBLE_EQ(c.drivetrain.brake_max_mps2, 4.0);
  EXPECT_DOUBLE_EQ(c.drivetrain.rolling_resistance, 0.01);
  EXPECT_DOUBLE_EQ(c.drivetrain.drag_area_m2, 0.03);
  EXPECT_DOUBLE_EQ(c.drivetrain.speed_max_mps, 4.5);
  EXPECT_DOUBLE_EQ(c.drivetrain.battery_sag_rel, 0.1);
  EXPECT_DOUBLE_EQ(c.actuators.steer_deadband_rad, 0.004);
  const CarInstance car = make_car_instance(c);
  EXPECT_TRUE(car.drivetrain.enabled);
  EXPECT_DOUBLE_EQ(car.drivetrain.accel_max, 3.0);
  EXPECT_DOUBLE_EQ(car.drivetrain.drag_per_mass, 0.5 * kAirDensity * 0.03 / car.vehicle.m);
  EXPECT_FALSE(c.sensors.filter_yaw_from_imu);  // the default is imu
  EXPECT_FALSE(c.sensors.filter_odom_extrapolation);
  EXPECT_DOUBLE_EQ(c.latency.median_s, 0.08);
  EXPECT_DOUBLE_EQ(c.latency.spike_prob, 0.0);
  EXPECT_EQ(c.localization.model, LocalizationConfig::Model::kNoise);
  EXPECT_TRUE(c.sensors.omega_from_imu);
  EXPECT_EQ(c.tyre.model, TyreModel::kLinear);
  EXPECT_EQ(c.car_instance, 3);
  EXPECT_EQ(c.cone.rule, ConeRule::kThesisCode);
}

TEST(WorldConfig, BadFilesNameFileAndKey) {
  EXPECT_THROW_MSG(parse_world_config("physics: {dt_s: 0.01}\n", "w.yaml"), ConfigError,
                   "[f1ope.sim.E106] w.yaml: missing required key 'type'");
  EXPECT_THROW_MSG(parse_world_config("type: mars\n", "w.yaml"), ConfigError,
                   "[f1ope.sim.E107] w.yaml: type: unknown world type 'mars'");
  EXPECT_THROW_MSG(parse_world_config("type: real\nlatency: {median_s: -1}\n", "worlds/real.yaml"), ConfigError,
                   "[f1ope.sim.E104] worlds/real.yaml: latency.median_s must be > 0, got -1");
  EXPECT_THROW_MSG(parse_world_config("type: sim\nphysics: {dt_s: 0.01, substep: 5}\n", "w.yaml"), ConfigError,
                   "[f1ope.sim.E101] w.yaml: unknown key 'physics.substep'");
  EXPECT_THROW_MSG(parse_world_config("type: sim\nfoo: 1\n", "w.yaml"), ConfigError,
                   "[f1ope.sim.E101] w.yaml: unknown key 'foo'");
  EXPECT_THROW_MSG(parse_world_config("type: sim\nlatency: {median_s: 0.1}\n", "w.yaml"), ConfigError,
                   "[f1ope.sim.E101] w.yaml: key 'latency' is only valid for type real");
  EXPECT_THROW_MSG(parse_world_config("type: real\nsensors: {filter_yaw_source: gps}\n", "w.yaml"), ConfigError,
                   "[f1ope.sim.E108] w.yaml: sensors.filter_yaw_source: unknown value 'gps' (expected imu or odom)");
  EXPECT_THROW_MSG(parse_world_config("type: real\nlocalization: {mcl: {alpha_lateral: -1}}\n", "w.yaml"),
                   ConfigError, "alpha_lateral");
  EXPECT_THROW_MSG(parse_world_config("type: sim\nvehicle: {mu: fast}\n", "w.yaml"), ConfigError,
                   "[f1ope.sim.E103] w.yaml: vehicle.mu has the wrong type (expected number)");
  EXPECT_THROW_MSG(parse_world_config("type: sim\nvehicle: {m: 0}\n", "w.yaml"), ConfigError,
                   "[f1ope.sim.E105] w.yaml: vehicle: VehicleParams::m = 0: must be > 0");
  EXPECT_THROW_MSG(parse_world_config("type: real\nlatency: {spike_min_s: 0.3, spike_max_s: 0.1}\n", "w.yaml"),
                   ConfigError, "latency.spike_max_s must be >= latency.spike_min_s, got 0.1");
  EXPECT_THROW_MSG(parse_world_config("type: real\nsensors: {dropout_max_prob: 1.5}\n", "w.yaml"), ConfigError,
                   "sensors.dropout_max_prob must be in [0, 1], got 1.5");
  EXPECT_THROW_MSG(parse_world_config("type: real\nlocalization: {model: gps}\n", "w.yaml"), ConfigError,
                   "[f1ope.sim.E108] w.yaml: localization.model: unknown value 'gps'");
  EXPECT_THROW_MSG(parse_world_config("type: real\ndrivetrain: {accel_max_mps2: 0}\n", "w.yaml"), ConfigError,
                   "[f1ope.sim.E104] w.yaml: drivetrain.accel_max_mps2 must be in (0, 100], got 0");
  EXPECT_THROW_MSG(parse_world_config("type: real\ndrivetrain: {battery_sag_rel: 0.9}\n", "w.yaml"), ConfigError,
                   "drivetrain.battery_sag_rel must be in [0, 0.5], got 0.9");
  EXPECT_THROW_MSG(parse_world_config("type: real\ndrivetrain: {torque: 1}\n", "w.yaml"), ConfigError,
                   "[f1ope.sim.E101] w.yaml: unknown key 'drivetrain.torque'");
  EXPECT_THROW_MSG(parse_world_config("type: sim\ndrivetrain: {accel_max_mps2: 3}\n", "w.yaml"), ConfigError,
                   "key 'drivetrain' is only valid for type real");
  EXPECT_THROW_MSG(parse_world_config("type: real\ntyre: {front_mu_rel: 0}\n", "w.yaml"), ConfigError,
                   "[f1ope.sim.E105] w.yaml: tyre: PacejkaTyre::front_mu_rel = 0: must be in (0, 1.5]");
  EXPECT_THROW_MSG(parse_world_config("type: real\ntyre: {load_sensitivity: 1}\n", "w.yaml"), ConfigError,
                   "PacejkaTyre::load_sensitivity = 1: must be in [0, 1)");
  EXPECT_THROW_MSG(parse_world_config("type: real\nactuators: {steer_deadband_rad: -0.1}\n", "w.yaml"),
                   ConfigError, "actuators.steer_deadband_rad must be in [0, 0.1], got -0.1");
  EXPECT_THROW_MSG(parse_world_config("type: real\ncar_instance: -2\n", "w.yaml"), ConfigError,
                   "car_instance must be >= 0, got -2");
  EXPECT_THROW_MSG(parse_world_config("type: sim\ntermination: {cone: wide}\n", "w.yaml"), ConfigError,
                   "[f1ope.sim.E010] w.yaml: termination.cone: unknown cone rule 'wide'");
  EXPECT_THROW_MSG(parse_world_config("type: sim\nphysics: [1, 2]\n", "w.yaml"), ConfigError,
                   "[f1ope.sim.E102] w.yaml: physics must be a mapping");
  EXPECT_THROW_MSG(parse_world_config("type: [sim\n", "w.yaml"), ConfigError, "[f1ope.sim.E102] w.yaml: YAML syntax error");
  EXPECT_THROW_MSG(load_world_config("/nonexistent/w.yaml"), IoError, "[f1ope.sim.E100] /nonexistent/w.yaml");
}

TEST(WorldConfig, CarInstancesDifferDeterministically) {
  WorldConfig c = WorldConfig::real_defaults();
  const CarInstance nominal = make_car_instance(c);
  EXPECT_DOUBLE_EQ(nominal.vehicle.mu, 1.0489 * 0.60);  // gym mu x tyre.mu_scale
  EXPECT_DOUBLE_EQ(nominal.steer_offset_rad, 0.0);
  c.car_instance = 1;
  const CarInstance a1 = make_car_instance(c), a1b = make_car_instance(c);
  c.car_instance = 2;
  const CarInstance a2 = make_car_instance(c);
  EXPECT_EQ(a1.vehicle.mu, a1b.vehicle.mu);
  EXPECT_EQ(a1.steer_offset_rad, a1b.steer_offset_rad);
  EXPECT_NE(a1.vehicle.mu, a2.vehicle.mu);
  EXPECT_NE(a1.vehicle.C_Sf, a2.vehicle.C_Sf);
  // Within the documented spreads.
  for (const CarInstance* a : {&a1, &a2}) {
    EXPECT_LE(std::abs(a->vehicle.mu / nominal.vehicle.mu - 1.0), c.car_spread.mu_rel);
    EXPECT_LE(std::abs(a->vehicle.m / nominal.vehicle.m - 1.0), c.car_spread.mass_rel);
    EXPECT_LE(std::abs(a->steer_offset_rad), c.car_spread.steer_offset_rad);
    EXPECT_LE(std::abs(a->steer_tau_s / nominal.steer_tau_s - 1.0), c.car_spread.tau_rel);
  }
}

}  // namespace
}  // namespace f1ope::sim

// --- Every input validated (issue 21) ---

namespace f1ope::sim {
namespace {
std::string read_text(const std::string& rel) {
  std::ifstream in(f1ope::test::source_path(rel));
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}
}  // namespace

TEST(WorldConfigBadInput, NaNAndInfinityInEveryNumericParameterAreRefused) {
  // Every numeric line of the bundled real world, then every vehicle and particle-filter key.
  const std::string text = read_text("worlds/real.yaml");
  const std::regex numeric(R"(^(\s*)([A-Za-z_][A-Za-z_0-9]*):\s*(-?[0-9][0-9.eE+-]*)\s*(#.*)?$)");
  std::istringstream lines(text);
  std::string line;
  int n = 0;
  std::vector<std::string> before;
  while (std::getline(lines, line)) before.push_back(line);
  for (std::size_t i = 0; i < before.size(); ++i) {
    std::smatch m;
    if (!std::regex_match(before[i], m, numeric)) continue;
    for (const char* bad : {".nan", ".inf", "-.inf"}) {
      std::string edited;
      for (std::size_t k = 0; k < before.size(); ++k)
        edited += (k == i ? m[1].str() + m[2].str() + ": " + bad : before[k]) + "\n";
      SCOPED_TRACE(before[i]);
      EXPECT_THROW_MSG(parse_world_config(edited, "worlds/real.yaml"), ConfigError, m[2].str());
    }
    ++n;
  }
  EXPECT_GE(n, 40);  // the file's numeric parameters were all visited
  for (const char* key : {"mu", "C_Sf", "C_Sr", "lf", "lr", "h", "m", "I", "s_min", "s_max", "sv_min", "sv_max",
                          "v_switch", "a_max", "v_min", "v_max", "width", "length"})
    EXPECT_THROW_MSG(parse_world_config(std::string("type: sim\nvehicle: {") + key + ": .inf}\n", "w.yaml"),
                     ConfigError, std::string("vehicle.") + key + " must be a finite number");
  for (const char* key : {"sigma_hit_m", "squash_factor", "alpha1", "alpha2", "alpha3", "alpha4", "alpha_lateral",
                          "init_std_xy_m", "init_std_theta_rad", "dispersion_x_m", "dispersion_y_m",
                          "dispersion_theta_rad"})
    EXPECT_THROW_MSG(
        parse_world_config(std::string("type: real\nlocalization: {mcl: {") + key + ": .nan}}\n", "w.yaml"),
        ConfigError, std::string("localization.mcl.") + key + " must be a finite number");
  EXPECT_THROW_MSG(parse_world_config("type: real\nsensors: {odom_slip_gain: .nan}\n", "w.yaml"), ConfigError,
                   "[f1ope.sim.E1444] w.yaml: sensors.odom_slip_gain must be a finite number, got nan");
  EXPECT_THROW_MSG(parse_world_config("type: sim\nvehicle: {v_max: .inf}\n", "w.yaml"), ConfigError,
                   "[f1ope.sim.E1444] w.yaml: vehicle.v_max must be a finite number, got inf");
}

TEST(WorldConfigBadInput, SizesBeyondTheDocumentedLimitsAreRefused) {
  EXPECT_THROW_MSG(parse_world_config("type: sim\nlidar: {num_beams: 100000000}\n", "w.yaml"), ConfigError,
                   "lidar.num_beams = 100000000 exceeds the limit 10000");
  EXPECT_THROW_MSG(parse_world_config("type: sim\nlidar: {num_beams: 1e8}\n", "w.yaml"), ConfigError,
                   "[f1ope.sim.E103] w.yaml: lidar.num_beams has the wrong type (expected integer)");
  EXPECT_THROW_MSG(parse_world_config("type: real\nlocalization: {mcl: {num_particles: 10000000}}\n", "w.yaml"),
                   ConfigError, "localization.mcl.num_particles = 10000000 exceeds the limit 100000");
  EXPECT_THROW_MSG(parse_world_config("type: sim\nphysics: {substeps: 5000}\n", "w.yaml"), ConfigError,
                   "physics.substeps = 5000 exceeds the limit 1000");
  EXPECT_THROW_MSG(parse_world_config("type: sim\nepisode: {max_steps: 2000000}\n", "w.yaml"), ConfigError,
                   "episode.max_steps = 2000000 exceeds the limit 1000000");
  EXPECT_NO_THROW(parse_world_config("type: real\nlocalization: {mcl: {num_particles: 100000}}\n", "w.yaml"));
}

TEST(WorldConfigBadInput, DuplicateKeysAreErrors) {
  EXPECT_THROW_MSG(parse_world_config("type: sim\nphysics: {dt_s: 0.01}\nphysics: {dt_s: 0.02}\n", "w.yaml"),
                   ConfigError, "[f1ope.sim.E1440] w.yaml: duplicate key 'physics' (line 3)");
  EXPECT_THROW_MSG(parse_world_config("type: sim\nvehicle:\n  mu: 1\n  mu: 2\n", "w.yaml"), ConfigError,
                   "duplicate key 'vehicle.mu' (line 4)");
}

TEST(WorldConfigBadInput, ComplexKeyIsAnUnknownKey) {
  EXPECT_THROW_MSG(parse_world_config("type: sim\nvehicle:\n  ? [1, 2]\n  : 3\n", "w.yaml"), ConfigError,
                   "[f1ope.sim.E101] w.yaml: unknown key 'vehicle.<complex key>'");
}

}  // namespace f1ope::sim
