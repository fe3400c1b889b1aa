// Strict YAML loading of world configurations (see world_config.hpp for the layout).
#include "f1ope/sim/world_config.hpp"

#include <yaml-cpp/yaml.h>

#include <cmath>
#include <set>
#include <sstream>

#include "f1ope/core/data_dir.hpp"
#include "f1ope/core/atomic_file.hpp"
#include "f1ope/core/error.hpp"
#include "f1ope/core/math.hpp"
#include "f1ope/core/rng.hpp"
#include "../core/yaml_checks.hpp"

namespace f1ope::sim {

const char* to_string(WorldType t) { return t == WorldType::kSim ? "sim" : "real"; }

WorldConfig WorldConfig::real_defaults() {
  WorldConfig c;
  c.type = WorldType::kReal;
  c.physics_dt_s = 0.005;
  c.substeps = 10;
  c.lidar.range_noise_std_m = 0.02;  // Hokuyo UST-10LX: +-40 mm accuracy
  return c;
}

namespace {

// One YAML mapping being read: remembers the keys consumed so that unknown keys can be rejected.
class Section {
 public:
  /// `node` may be absent (present = false): every read then keeps its default.
  Section(YAML::Node node, bool present, std::string source, std::string prefix)
      : node_(std::move(node)), present_(present), source_(std::move(source)), prefix_(std::move(prefix)) {
    if (present_ && node_.IsNull()) present_ = false;  // "key:" with no value = empty section
    if (present_ && !node_.IsMap())
      F1OPE_THROW(ConfigError, "sim.E102", source_, ": ", prefix_.empty() ? "document" : prefix_,
                  " must be a mapping");
  }
  std::string key_path(const std::string& key) const { return prefix_.empty() ? key : prefix_ + "." + key; }
  const std::string& source() const { return source_; }
  bool has(const std::string& key) const {
    const YAML::Node& n = node_;
    return present_ && n[key].IsDefined();
  }

  template <typename T>
  void read(const std::string& key, T* value) {
    used_.insert(key);
    if (!has(key)) return;
    try {
      const YAML::Node& n = node_;
      *value = n[key].as<T>();
    } catch (const YAML::Exception&) {
      F1OPE_THROW(ConfigError, "sim.E103", source_, ": ", key_path(key), " has the wrong type (expected ",
                  type_name<T>(), ")");
    }
    if constexpr (std::is_floating_point_v<T>) {
      if (!std::isfinite(*value))  // .nan / .inf would run as NaN trajectories
        F1OPE_THROW(ConfigError, "sim.E1444", source_, ": ", key_path(key), " must be a finite number, got ", *value);
    }
  }
  std::string read_string(const std::string& key, const std::string& def) {
    std::string v = def;
    read(key, &v);
    return v;
  }
  Section sub(const std::string& key) {
    used_.insert(key);
    const YAML::Node& n = node_;
    return has(key) ? Section(n[key], true, source_, key_path(key)) : Section(YAML::Node(), false, source_, key_path(key));
  }
  /// Rejects keys that were never read.
  void finish() const {
    if (!present_) return;
    for (const auto& kv : node_) {
      const std::string k = ::f1ope::detail::yaml_key_text(kv.first);
      if (!used_.count(k))
        F1OPE_THROW(ConfigError, "sim.E101", source_, ": unknown key '", key_path(k), "'");
    }
  }
  /// Marks keys as consumed without reading (sections rejected elsewhere).
  void forbid(const std::string& key, const std::string& why) const {
    if (has(key)) F1OPE_THROW(ConfigError, "sim.E101", source_, ": key '", key_path(key), "' ", why);
  }

 private:
  template <typename T>
  static const char* type_name() {
    if constexpr (std::is_same_v<T, bool>) return "true/false";
    else if constexpr (std::is_integral_v<T>) return "integer";
    else if constexpr (std::is_floating_point_v<T>) return "number";
    else return "string";
  }
  YAML::Node node_;
  bool present_ = false;
  std::string source_, prefix_;
  std::set<std::string> used_;
};

// Range checks with uniform messages: "<file>: <key> must be <constraint>, got <value>".
struct Checker {
  const std::string& source;
  template <typename T>
  void require(bool ok, const std::string& key, const char* constraint, T value) const {
    if (!ok) F1OPE_THROW(ConfigError, "sim.E104", source, ": ", key, " must be ", constraint, ", got ", value);
  }
};

void read_vehicle(Section s, VehicleParams* p) {
  s.read("mu", &p->mu); s.read("C_Sf", &p->C_Sf); s.read("C_Sr", &p->C_Sr);
  s.read("lf", &p->lf); s.read("lr", &p->lr); s.read("h", &p->h); s.read("m", &p->m); s.read("I", &p->I);
  s.read("s_min", &p->s_min); s.read("s_max", &p->s_max); s.read("sv_min", &p->sv_min);
  s.read("sv_max", &p->sv_max); s.read("v_switch", &p->v_switch); s.read("a_max", &p->a_max);
  s.read("v_min", &p->v_min); s.read("v_max", &p->v_max); s.read("width", &p->width);
  s.read("length", &p->length);
  s.finish();
}

}  // namespace

void WorldConfig::validate() const {
  check_world_limits(*this);
  const Checker c{source};
  c.require(physics_dt_s > 0 && physics_dt_s <= 0.05, "physics.dt_s", "in (0, 0.05]", physics_dt_s);
  c.require(substeps >= 1, "physics.substeps", ">= 1", substeps);
  c.require(max_steps >= 1, "episode.max_steps", ">= 1", max_steps);
  std::string err;
  if (!vehicle.validate(&err)) F1OPE_THROW(ConfigError, "sim.E105", source, ": vehicle: ", err);
  if (!lidar.validate(&err)) F1OPE_THROW(ConfigError, "sim.E105", source, ": lidar: ", err);
  c.require(lidar.num_beams >= 1061, "lidar.num_beams", ">= 1061 (54 rays are taken every 20th beam)",
            lidar.num_beams);
  c.require(cone.threshold_m >= 0, "termination.threshold_m", ">= 0", cone.threshold_m);
  c.require(cone.half_angle_deg >= 0 && cone.half_angle_deg <= 135, "termination.half_angle_deg", "in [0, 135]",
            cone.half_angle_deg);
  if (type != WorldType::kReal) return;
  c.require(latency.median_s > 0, "latency.median_s", "> 0", latency.median_s);
  c.require(latency.sigma_log >= 0, "latency.sigma_log", ">= 0", latency.sigma_log);
  c.require(latency.spike_prob >= 0 && latency.spike_prob <= 1, "latency.spike_prob", "in [0, 1]",
            latency.spike_prob);
  c.require(latency.spike_min_s >= 0, "latency.spike_min_s", ">= 0", latency.spike_min_s);
  c.require(latency.spike_max_s >= latency.spike_min_s, "latency.spike_max_s", ">= latency.spike_min_s",
            latency.spike_max_s);
  c.require(sensors.lidar_hz > 0, "sensors.lidar_hz", "> 0", sensors.lidar_hz);
  c.require(sensors.lidar_jitter_s >= 0 && sensors.lidar_jitter_s < 0.5 / sensors.lidar_hz,
            "sensors.lidar_jitter_s", "in [0, half the lidar period)", sensors.lidar_jitter_s);
  c.require(sensors.imu_hz > 0, "sensors.imu_hz", "> 0", sensors.imu_hz);
  c.require(sensors.odom_hz > 0, "sensors.odom_hz", "> 0", sensors.odom_hz);
  c.require(sensors.dropout_max_prob >= 0 && sensors.dropout_max_prob <= 1, "sensors.dropout_max_prob",
            "in [0, 1]", sensors.dropout_max_prob);
  c.require(sensors.dropout_zero_prob >= 0 && sensors.dropout_zero_prob + sensors.dropout_max_prob <= 1,
            "sensors.dropout_zero_prob", "in [0, 1 - dropout_max_prob]", sensors.dropout_zero_prob);
  c.require(sensors.gyro_std >= 0, "sensors.gyro_std", ">= 0", sensors.gyro_std);
  c.require(sensors.gyro_bias_std >= 0, "sensors.gyro_bias_std", ">= 0", sensors.gyro_bias_std);
  c.require(sensors.odom_speed_std >= 0, "sensors.odom_speed_std", ">= 0", sensors.odom_speed_std);
  c.require(sensors.odom_speed_scale_std >= 0, "sensors.odom_speed_scale_std", ">= 0",
            sensors.odom_speed_scale_std);
  c.require(actuators.steer_tau_s >= 0, "actuators.steer_tau_s", ">= 0", actuators.steer_tau_s);
  c.require(actuators.speed_tau_s >= 0, "actuators.speed_tau_s", ">= 0", actuators.speed_tau_s);
  c.require(actuators.steer_deadband_rad >= 0 && actuators.steer_deadband_rad <= 0.1, "actuators.steer_deadband_rad",
            "in [0, 0.1]", actuators.steer_deadband_rad);
  c.require(actuators.speed_damping >= 0 && actuators.speed_damping <= 2, "actuators.speed_damping", "in [0, 2]",
            actuators.speed_damping);
  const auto& d = drivetrain;
  c.require(d.accel_max_mps2 > 0 && d.accel_max_mps2 <= 100, "drivetrain.accel_max_mps2", "in (0, 100]",
            d.accel_max_mps2);
  c.require(d.brake_max_mps2 > 0 && d.brake_max_mps2 <= 100, "drivetrain.brake_max_mps2", "in (0, 100]",
            d.brake_max_mps2);
  c.require(d.rolling_resistance >= 0 && d.rolling_resistance <= 0.5, "drivetrain.rolling_resistance", "in [0, 0.5]",
            d.rolling_resistance);
  c.require(d.drag_area_m2 >= 0 && d.drag_area_m2 <= 1, "drivetrain.drag_area_m2", "in [0, 1]", d.drag_area_m2);
  c.require(d.speed_max_mps > 0 && d.speed_max_mps <= 100, "drivetrain.speed_max_mps", "in (0, 100]",
            d.speed_max_mps);
  c.require(d.battery_sag_rel >= 0 && d.battery_sag_rel <= 0.5, "drivetrain.battery_sag_rel", "in [0, 0.5]",
            d.battery_sag_rel);
  c.require(tyre.mu_scale > 0 && tyre.mu_scale <= 2, "tyre.mu_scale", "in (0, 2]", tyre.mu_scale);
  if (!tyre.pacejka.validate(&err)) F1OPE_THROW(ConfigError, "sim.E105", source, ": tyre: ", err);
  c.require(localization.pos_std_m >= 0, "localization.pos_std_m", ">= 0", localization.pos_std_m);
  c.require(localization.yaw_std_rad >= 0, "localization.yaw_std_rad", ">= 0", localization.yaw_std_rad);
  c.require(localization.corr_time_s > 0, "localization.corr_time_s", "> 0", localization.corr_time_s);
  c.require(localization.speed_gain >= 0, "localization.speed_gain", ">= 0", localization.speed_gain);
  if (!localization.mcl.validate(&err)) F1OPE_THROW(ConfigError, "sim.E105", source, ": localization.mcl: ", err);
  c.require(car_instance >= 0, "car_instance", ">= 0", car_instance);
  const auto rel_ok = [](double r) { return r >= 0 && r < 1; };
  c.require(rel_ok(car_spread.mu_rel), "car_spread.mu_rel", "in [0, 1)", car_spread.mu_rel);
  c.require(rel_ok(car_spread.cs_rel), "car_spread.cs_rel", "in [0, 1)", car_spread.cs_rel);
  c.require(rel_ok(car_spread.mass_rel), "car_spread.mass_rel", "in [0, 1)", car_spread.mass_rel);
  c.require(rel_ok(car_spread.inertia_rel), "car_spread.inertia_rel", "in [0, 1)", car_spread.inertia_rel);
  c.require(car_spread.steer_offset_rad >= 0, "car_spread.steer_offset_rad", ">= 0", car_spread.steer_offset_rad);
  c.require(rel_ok(car_spread.tau_rel), "car_spread.tau_rel", "in [0, 1)", car_spread.tau_rel);
  c.require(rel_ok(car_spread.odom_scale_rel), "car_spread.odom_scale_rel", "in [0, 1)",
            car_spread.odom_scale_rel);
}

WorldConfig parse_world_config(const std::string& yaml_text, const std::string& source) {
  YAML::Node root;
  try {
    root = YAML::Load(yaml_text);
  } catch (const YAML::Exception& e) {
    F1OPE_THROW(ConfigError, "sim.E102", source, ": YAML syntax error: ", e.what());
  }
  if (!root.IsMap()) F1OPE_THROW(ConfigError, "sim.E102", source, ": document must be a mapping");
  ::f1ope::detail::check_unique_keys(root, source, "sim.E1440");
  Section top(root, true, source, "");
  if (!top.has("type")) F1OPE_THROW(ConfigError, "sim.E106", source, ": missing required key 'type' (sim or real)");
  const std::string type = top.read_string("type", "");
  WorldConfig cfg;
  if (type == "sim") {
    cfg.type = WorldType::kSim;
  } else if (type == "real") {
    cfg = WorldConfig::real_defaults();
  } else {
    F1OPE_THROW(ConfigError, "sim.E107", source, ": type: unknown world type '", type, "' (expected sim or real)");
  }
  cfg.source = source;
  {
    Section s = top.sub("physics");
    s.read("dt_s", &cfg.physics_dt_s);
    s.read("substeps", &cfg.substeps);
    s.finish();
  }
  {
    Section s = top.sub("episode");
    s.read("max_steps", &cfg.max_steps);
    s.finish();
  }
  read_vehicle(top.sub("vehicle"), &cfg.vehicle);
  {
    Section s = top.sub("lidar");
    double amin = rad_to_deg(cfg.lidar.angle_min_rad), ainc = rad_to_deg(cfg.lidar.angle_increment_rad);
    s.read("num_beams", &cfg.lidar.num_beams);
    s.read("angle_min_deg", &amin);
    s.read("angle_increment_deg", &ainc);
    s.read("max_range_m", &cfg.lidar.max_range_m);
    s.read("range_noise_std_m", &cfg.lidar.range_noise_std_m);
    cfg.lidar.angle_min_rad = deg_to_rad(amin);
    cfg.lidar.angle_increment_rad = deg_to_rad(ainc);
    s.finish();
  }
  {
    Section s = top.sub("termination");
    const std::string cone = s.read_string("cone", to_string(cfg.cone.rule));
    cfg.cone.rule = parse_cone_rule(cone, source + ": termination.cone");
    s.read("threshold_m", &cfg.cone.threshold_m);
    s.read("half_angle_deg", &cfg.cone.half_angle_deg);
    s.read("body_collision", &cfg.body_collision);
    s.finish();
  }
  if (cfg.type == WorldType::kSim) {
    for (const char* k : {"latency", "sensors", "actuators", "tyre", "drivetrain", "localization", "car_instance",
                          "car_spread"})
      top.forbid(k, "is only valid for type real");
  } else {
    {
      Section s = top.sub("latency");
      s.read("median_s", &cfg.latency.median_s);
      s.read("sigma_log", &cfg.latency.sigma_log);
      s.read("spike_prob", &cfg.latency.spike_prob);
      s.read("spike_min_s", &cfg.latency.spike_min_s);
      s.read("spike_max_s", &cfg.latency.spike_max_s);
      s.finish();
    }
    {
      Section s = top.sub("sensors");
      auto& z = cfg.sensors;
      s.read("lidar_hz", &z.lidar_hz); s.read("lidar_jitter_s", &z.lidar_jitter_s);
      s.read("imu_hz", &z.imu_hz); s.read("odom_hz", &z.odom_hz);
      s.read("dropout_max_prob", &z.dropout_max_prob); s.read("dropout_zero_prob", &z.dropout_zero_prob);
      s.read("gyro_std", &z.gyro_std); s.read("gyro_bias_std", &z.gyro_bias_std);
      s.read("odom_speed_std", &z.odom_speed_std); s.read("odom_speed_scale_std", &z.odom_speed_scale_std);
      s.read("odom_slip_gain", &z.odom_slip_gain);
      const std::string om = s.read_string("omega_source", z.omega_from_imu ? "imu" : "odom");
      if (om != "imu" && om != "odom")
        F1OPE_THROW(ConfigError, "sim.E108", source, ": sensors.omega_source: unknown value '", om,
                    "' (expected odom or imu)");
      z.omega_from_imu = om == "imu";
      const std::string fy = s.read_string("filter_yaw_source", z.filter_yaw_from_imu ? "imu" : "odom");
      if (fy != "imu" && fy != "odom")
        F1OPE_THROW(ConfigError, "sim.E108", source, ": sensors.filter_yaw_source: unknown value '", fy,
                    "' (expected imu or odom)");
      z.filter_yaw_from_imu = fy == "imu";
      s.read("filter_odom_extrapolation", &z.filter_odom_extrapolation);
      s.finish();
    }
    {
      Section s = top.sub("actuators");
      s.read("steer_tau_s", &cfg.actuators.steer_tau_s);
      s.read("speed_tau_s", &cfg.actuators.speed_tau_s);
      s.read("steer_deadband_rad", &cfg.actuators.steer_deadband_rad);
      s.read("speed_damping", &cfg.actuators.speed_damping);
      s.finish();
    }
    {
      Section s = top.sub("drivetrain");
      auto& d = cfg.drivetrain;
      s.read("accel_max_mps2", &d.accel_max_mps2); s.read("brake_max_mps2", &d.brake_max_mps2);
      s.read("rolling_resistance", &d.rolling_resistance); s.read("drag_area_m2", &d.drag_area_m2);
      s.read("speed_max_mps", &d.speed_max_mps); s.read("battery_sag_rel", &d.battery_sag_rel);
      s.finish();
    }
    {
      Section s = top.sub("tyre");
      const std::string m = s.read_string("model", cfg.tyre.model == TyreModel::kPacejka ? "pacejka" : "linear");
      if (m != "pacejka" && m != "linear")
        F1OPE_THROW(ConfigError, "sim.E108", source, ": tyre.model: unknown value '", m,
                    "' (expected pacejka or linear)");
      cfg.tyre.model = m == "pacejka" ? TyreModel::kPacejka : TyreModel::kLinear;
      s.read("mu_scale", &cfg.tyre.mu_scale);
      s.read("C", &cfg.tyre.pacejka.C);
      s.read("D", &cfg.tyre.pacejka.D);
      s.read("E", &cfg.tyre.pacejka.E);
      s.read("front_mu_rel", &cfg.tyre.pacejka.front_mu_rel);
      s.read("front_cs_rel", &cfg.tyre.pacejka.front_cs_rel);
      s.read("load_sensitivity", &cfg.tyre.pacejka.load_sensitivity);
      s.read("track_m", &cfg.tyre.pacejka.track_m);
      s.read("roll_share_front", &cfg.tyre.pacejka.roll_share_front);
      s.finish();
    }
    {
      Section s = top.sub("localization");
      auto& l = cfg.localization;
      const std::string m = s.read_string("model", l.model == LocalizationConfig::Model::kMcl ? "mcl" : "noise");
      if (m != "mcl" && m != "noise")
        F1OPE_THROW(ConfigError, "sim.E108", source, ": localization.model: unknown value '", m,
                    "' (expected mcl or noise)");
      l.model = m == "mcl" ? LocalizationConfig::Model::kMcl : LocalizationConfig::Model::kNoise;
      s.read("pos_std_m", &l.pos_std_m); s.read("yaw_std_rad", &l.yaw_std_rad);
      s.read("corr_time_s", &l.corr_time_s); s.read("speed_gain", &l.speed_gain);
      Section q = s.sub("mcl");
      q.read("num_particles", &l.mcl.num_particles); q.read("num_beams_used", &l.mcl.num_beams_used);
      q.read("sigma_hit_m", &l.mcl.sigma_hit_m); q.read("squash_factor", &l.mcl.squash_factor);
      q.read("alpha1", &l.mcl.alpha1); q.read("alpha2", &l.mcl.alpha2);
      q.read("alpha3", &l.mcl.alpha3); q.read("alpha4", &l.mcl.alpha4);
      q.read("alpha_lateral", &l.mcl.alpha_lateral);
      q.read("init_std_xy_m", &l.mcl.init_std_xy_m); q.read("init_std_theta_rad", &l.mcl.init_std_theta_rad);
      q.read("dispersion_x_m", &l.mcl.dispersion_x_m); q.read("dispersion_y_m", &l.mcl.dispersion_y_m);
      q.read("dispersion_theta_rad", &l.mcl.dispersion_theta_rad);
      q.finish();
      s.finish();
    }
    top.read("car_instance", &cfg.car_instance);
    {
      Section s = top.sub("car_spread");
      auto& c = cfg.car_spread;
      s.read("mu_rel", &c.mu_rel); s.read("cs_rel", &c.cs_rel); s.read("mass_rel", &c.mass_rel);
      s.read("inertia_rel", &c.inertia_rel); s.read("steer_offset_rad", &c.steer_offset_rad);
      s.read("tau_rel", &c.tau_rel); s.read("odom_scale_rel", &c.odom_scale_rel);
      s.finish();
    }
  }
  top.finish();
  cfg.validate();
  return cfg;
}

WorldConfig load_world_config(const std::filesystem::path& yaml) {
  std::string text;
  try {
    text = read_file(resolve_data_path(yaml));  // relative: the working directory, then the data dirs
  } catch (const IoError& e) {
    F1OPE_THROW(IoError, "sim.E100", yaml.string(), ": cannot read world file (", e.what(), ")");
  }
  return parse_world_config(text, yaml.string());
}

CarInstance make_car_instance(const WorldConfig& cfg) {
  CarInstance car;
  car.vehicle = cfg.vehicle;
  car.steer_tau_s = cfg.actuators.steer_tau_s;
  car.speed_tau_s = cfg.actuators.speed_tau_s;
  if (cfg.type == WorldType::kReal) car.vehicle.mu *= cfg.tyre.mu_scale;
  const auto fill_drivetrain = [&]() {
    if (cfg.type != WorldType::kReal) return;
    const auto& d = cfg.drivetrain;
    car.drivetrain.enabled = true;
    car.drivetrain.accel_max = d.accel_max_mps2;
    car.drivetrain.brake_max = d.brake_max_mps2;
    car.drivetrain.rolling_resistance = d.rolling_resistance;
    car.drivetrain.drag_per_mass = 0.5 * kAirDensity * d.drag_area_m2 / car.vehicle.m;
    car.drivetrain.speed_max = d.speed_max_mps;
  };
  if (cfg.type != WorldType::kReal || cfg.car_instance == 0) {
    fill_drivetrain();
    return car;
  }
  Rng rng(derive_seed(kCarInstanceSeed, static_cast<std::uint64_t>(cfg.car_instance)));
  const auto& s = cfg.car_spread;
  const auto factor = [&](double rel) { return 1.0 + rel * rng.uniform(-1.0, 1.0); };
  car.vehicle.mu *= factor(s.mu_rel);
  car.vehicle.C_Sf *= factor(s.cs_rel);
  car.vehicle.C_Sr *= factor(s.cs_rel);
  car.vehicle.m *= factor(s.mass_rel);
  car.vehicle.I *= factor(s.inertia_rel);
  car.steer_offset_rad = s.steer_offset_rad * rng.uniform(-1.0, 1.0);
  car.steer_tau_s *= factor(s.tau_rel);
  car.speed_tau_s *= factor(s.tau_rel);
  car.odom_scale = factor(s.odom_scale_rel);
  fill_drivetrain();  // after the mass draw: drag per mass of this car
  return car;
}

}  // namespace f1ope::sim
