// Follow-the-Gap (thesis §3.2.1, Table 3.2; exact procedure thesis_code_differences.md §1.3): a purely
// reactive controller on the 54 normalised lidar rays of the observation (ray k at (5k - 135)
// deg, range / 10 m clipped to [0, 1]).
//
// Steering: block the two rays at each edge; for the horizon h = h0, h0 - 0.05, ... (repeated
// double subtraction while h > 0.05) block every ray shorter than h, widen every blocked ray
// (the edge rays included) by gap_blocker rays on each side in a single pass (no cascade), and
// stop at the first h that leaves an unblocked ray. Steer to
// the middle ray floor((L + R)/2) of the contiguous unblocked run that contains the longest
// unblocked ray; if no horizon leaves a ray, go straight (ray 27).
// Speed (Eq. 3.6): v = clip(min(l_mid, k)/k * v_max, v_min, v_max), l_mid = the raw ray 27.
//
// Units: horizon and k are set in metres (thesis_code_differences.md §1.3), act on the normalised scan as
// h0 = horizon_m / 10, k_n = k_m / 10. Ray-vs-horizon comparisons are done in float32 (the scan's
// precision, as numpy did in the thesis code).
#pragma once

#include <Eigen/Core>

#include "f1ope/sim/observation.hpp"

namespace f1ope::agents {

/// FTG parameters (Table 3.2). Ranges validated by validate_agent_spec.
struct FtgParams {
  double speed_coefficient_m = 5.0;  ///< k [m], 4..12 (thesis name strings carry k/10)
  int gap_blocker = 2;               ///< rays blocked next to each blocked ray, 0..10
  double horizon_m = 7.0;            ///< initial horizon [m], 2..8 (name strings carry horizon/10)
};

/// Result of FTG on one scan.
struct FtgTarget {
  double steer = 0.0;       ///< [rad] absolute steering target (5 r - 135) deg
  double speed = 0.0;       ///< [m/s] absolute speed target
  int target_ray = 27;      ///< r, the middle ray of the chosen gap
  int gap_first = 27;       ///< L
  int gap_last = 27;        ///< R
  double horizon = 0.0;     ///< normalised horizon of the pass that found the gap (0 on fallback)
  bool fallback = false;    ///< true when no horizon left a free ray (steer straight)
};

constexpr int kFtgEdgeBlock = 2;  ///< int(54 * 0.05) rays blocked at each edge
constexpr int kFtgMiddleRay = 27; ///< 0 deg

/// FTG on one normalised scan of kNumRays floats. v_min/v_max in m/s.
FtgTarget follow_the_gap(const FtgParams& params, const float* scan, double v_min, double v_max);

/// Batch FTG: scans N x 54 -> targets N x 2 [steer rad, speed m/s] (OpenMP over rows).
void follow_the_gap_targets(const FtgParams& params, const Eigen::Ref<const sim::ScansXf>& scans, double v_min,
                            double v_max, sim::ActionsX* targets);

/// Steering angle [rad] of normalised ray r: r * 20 * 0.25 deg - 3 pi/4.
double ftg_ray_angle(int r);

}  // namespace f1ope::agents
