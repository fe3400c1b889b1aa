// The delta-action scheme shared by all agents (thesis §3.1.2, §3.2; thesis_code_differences.md §1.1).
// An agent computes a deterministic ABSOLUTE target g (steering angle [rad] or speed [m/s]);
// what it emits is a bounded DELTA to the previous absolute command c:
//   d = g - c (d := 1e-4 if |d| <= 1e-8),   Delta = sign(d) * min(M, M * exp(-lambda / |d|)),
// M = max_delta = 0.3, lambda = exp_decay = 0.1 (|d| = 0.1 -> 0.110, |d| = 1 -> 0.271).
// The feasible interval of the delta keeps the next command inside the car's limits:
//   speed: lo = clip(v_min - v, -M, M),  hi = min(M, v_max - v)
//   steer: lo = -min(M, s_max + delta),  hi = min(M, s_max - delta),  s_max = 0.4189 rad,
// and the mean of the stochastic action is the soft step clipped into [lo, hi].
#pragma once

#include <algorithm>
#include <cmath>

namespace f1ope::agents {

/// Limits of the delta-action scheme (defaults: the thesis's agents).
struct DeltaLimits {
  double max_delta = 0.3;     ///< M: cap of |delta| for both dims (rad, m/s)
  double exp_decay = 0.1;     ///< lambda of the soft step
  double max_steer = 0.4189;  ///< s_max [rad]: steering range [-s_max, s_max] (hard-coded in the thesis code)
  double v_min = 0.5;         ///< [m/s] minimum speed command
  double v_max = 5.0;         ///< [m/s] maximum speed command
};

/// Soft-saturating step Delta(d) = sign(d) min(M, M exp(-lambda/|d|)); d ~ 0 counts as +1e-4.
inline double soft_delta(double d, const DeltaLimits& lim) {
  if (std::fabs(d) <= 1e-8) d = 1e-4;  // numpy isclose(d, 0) with atol 1e-8
  const double mag = std::min(lim.max_delta, lim.max_delta * std::exp(-lim.exp_decay / std::fabs(d)));
  return d > 0 ? mag : -mag;
}

/// Feasible interval of the steering delta given the previous steering command [rad].
inline void steer_delta_bounds(double prev_steer, const DeltaLimits& lim, double* lo, double* hi) {
  *lo = -std::min(lim.max_delta, lim.max_steer + prev_steer);
  *hi = std::min(lim.max_delta, lim.max_steer - prev_steer);
}

/// Feasible interval of the speed delta given the previous speed command v [m/s].
inline void speed_delta_bounds(double v, const DeltaLimits& lim, double* lo, double* hi) {
  *lo = std::clamp(lim.v_min - v, -lim.max_delta, lim.max_delta);
  *hi = std::min(lim.max_delta, lim.v_max - v);
}

/// [m/s] speed-command range of the car wrapper (thesis_code_differences.md §1.6).
inline constexpr double kSpeedCommandMin = 0.5;
inline constexpr double kSpeedCommandMax = 7.0;

/// An absolute command [steer rad, speed m/s].
struct AbsoluteCommand {
  double steer = 0.0;
  double speed = 0.0;
};

/// The command a delta produces (thesis_code_differences.md §1.6; §4.1.3 "previous action plus the delta
/// action"): steer = prev + delta (not clipped), speed = clip(prev + delta, speed_min, speed_max).
/// Used by the data collection, the MB rollouts and the FQE features.
inline AbsoluteCommand absolute_command(double prev_steer, double prev_speed, double d_steer, double d_speed,
                                        double speed_min = kSpeedCommandMin, double speed_max = kSpeedCommandMax) {
  return {prev_steer + d_steer, std::clamp(prev_speed + d_speed, speed_min, speed_max)};
}

/// numpy.clip semantics (lo > hi yields hi).
inline double np_clip(double x, double lo, double hi) { return std::min(std::max(x, lo), hi); }

}  // namespace f1ope::agents
