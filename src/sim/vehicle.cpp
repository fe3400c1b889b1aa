// Validation of the vehicle and tyre parameter structs.
#include "f1ope/sim/vehicle.hpp"

#include <sstream>

namespace f1ope::sim {
namespace {
bool fail(std::string* error, const char* type, const char* field, double value, const char* constraint) {
  if (error) {
    std::ostringstream os;
    os << type << "::" << field << " = " << value << ": " << constraint;
    *error = os.str();
  }
  return false;
}
}  // namespace

bool VehicleParams::validate(std::string* error) const {
  const char* t = "VehicleParams";
  if (!(mu > 0.0)) return fail(error, t, "mu", mu, "must be > 0");
  if (!(C_Sf > 0.0)) return fail(error, t, "C_Sf", C_Sf, "must be > 0");
  if (!(C_Sr > 0.0)) return fail(error, t, "C_Sr", C_Sr, "must be > 0");
  if (!(lf > 0.0)) return fail(error, t, "lf", lf, "must be > 0");
  if (!(lr > 0.0)) return fail(error, t, "lr", lr, "must be > 0");
  if (!(h >= 0.0)) return fail(error, t, "h", h, "must be >= 0");
  if (!(m > 0.0)) return fail(error, t, "m", m, "must be > 0");
  if (!(I > 0.0)) return fail(error, t, "I", I, "must be > 0");
  if (!(s_min < 0.0)) return fail(error, t, "s_min", s_min, "must be < 0");
  if (!(s_max > 0.0)) return fail(error, t, "s_max", s_max, "must be > 0");
  if (!(sv_min < 0.0)) return fail(error, t, "sv_min", sv_min, "must be < 0");
  if (!(sv_max > 0.0)) return fail(error, t, "sv_max", sv_max, "must be > 0");
  if (!(v_switch > 0.0)) return fail(error, t, "v_switch", v_switch, "must be > 0");
  if (!(a_max > 0.0)) return fail(error, t, "a_max", a_max, "must be > 0");
  if (!(v_min < 0.0)) return fail(error, t, "v_min", v_min, "must be < 0");
  if (!(v_max > 0.0)) return fail(error, t, "v_max", v_max, "must be > 0");
  if (!(width > 0.0)) return fail(error, t, "width", width, "must be > 0");
  if (!(length > 0.0)) return fail(error, t, "length", length, "must be > 0");
  return true;
}

bool PacejkaTyre::validate(std::string* error) const {
  const char* t = "PacejkaTyre";
  if (!(C > 0.0 && C < 2.0)) return fail(error, t, "C", C, "must be in (0, 2)");
  if (!(D > 0.0 && D <= 2.0)) return fail(error, t, "D", D, "must be in (0, 2]");
  if (!(E < 1.0 && E > -5.0)) return fail(error, t, "E", E, "must be in (-5, 1)");
  if (!(front_mu_rel > 0.0 && front_mu_rel <= 1.5)) return fail(error, t, "front_mu_rel", front_mu_rel, "must be in (0, 1.5]");
  if (!(front_cs_rel > 0.0 && front_cs_rel <= 1.5)) return fail(error, t, "front_cs_rel", front_cs_rel, "must be in (0, 1.5]");
  if (!(load_sensitivity >= 0.0 && load_sensitivity < 1.0))
    return fail(error, t, "load_sensitivity", load_sensitivity, "must be in [0, 1)");
  if (!(track_m > 0.05 && track_m <= 1.0)) return fail(error, t, "track_m", track_m, "must be in (0.05, 1]");
  if (!(roll_share_front >= 0.0 && roll_share_front <= 1.0))
    return fail(error, t, "roll_share_front", roll_share_front, "must be in [0, 1]");
  return true;
}

bool Drivetrain::validate(std::string* error) const {
  const char* t = "Drivetrain";
  if (!(accel_max > 0.0 && accel_max <= 1e9)) return fail(error, t, "accel_max", accel_max, "must be in (0, 1e9]");
  if (!(brake_max > 0.0 && brake_max <= 1e9)) return fail(error, t, "brake_max", brake_max, "must be in (0, 1e9]");
  if (!(rolling_resistance >= 0.0 && rolling_resistance <= 0.5))
    return fail(error, t, "rolling_resistance", rolling_resistance, "must be in [0, 0.5]");
  if (!(drag_per_mass >= 0.0 && drag_per_mass <= 1.0))
    return fail(error, t, "drag_per_mass", drag_per_mass, "must be in [0, 1]");
  if (!(speed_max > 0.0 && speed_max <= 1e9)) return fail(error, t, "speed_max", speed_max, "must be in (0, 1e9]");
  if (!(supply > 0.0 && supply <= 1.0)) return fail(error, t, "supply", supply, "must be in (0, 1]");
  return true;
}

}  // namespace f1ope::sim
