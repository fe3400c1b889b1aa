// Small numeric helpers shared by all modules.
#pragma once

#include <cmath>

namespace f1ope {

constexpr double kPi = 3.14159265358979323846;
constexpr double kTwoPi = 2.0 * kPi;

/// Wraps an angle to [0, 2pi).
inline double wrap_to_2pi(double a) {
  a = std::fmod(a, kTwoPi);
  if (a < 0) a += kTwoPi;
  if (a >= kTwoPi) a -= kTwoPi;
  return a;
}
/// Wraps an angle to [-pi, pi).
inline double wrap_to_pi(double a) { return wrap_to_2pi(a + kPi) - kPi; }

inline double deg_to_rad(double d) { return d * kPi / 180.0; }
inline double rad_to_deg(double r) { return r * 180.0 / kPi; }

}  // namespace f1ope
