// Per-dimension clipping of log-probabilities before they are summed over the action dimensions.
// The thesis code's IS script clips each dimension to [-7, 2] ("as in DOPE",
// thesis_code_differences.md §9.1); f1ope applies it only when asked (off by default). One
// definition for the agents (behaviour / target log-probs) and the trajectory batch (IS ratios).
#pragma once

#include <algorithm>
#include <cmath>

namespace f1ope {

struct LogProbClip {
  double lo = -7.0;
  double hi = 2.0;
  /// v clipped to [lo, hi]; NaN stays NaN, -inf becomes lo.
  double operator()(double v) const { return std::isnan(v) ? v : std::min(std::max(v, lo), hi); }
};

}  // namespace f1ope
