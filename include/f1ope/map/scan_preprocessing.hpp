// The lidar preprocessing of thesis Table 3.1 (thesis_code_differences.md §1.6, §2.2): of a raw
// scan keep beams 0, 20, ..., 1060 (54 rays), clip each at 10 m and divide by 10. The one home of
// these constants and of the per-row rule; map/lidar.hpp has the batch forms, sim/observation.hpp
// the observation layout built on them.
#pragma once

#include <algorithm>

namespace f1ope::map {

constexpr int kPreprocessedRays = 54;      ///< rays kept per scan
constexpr int kBeamSubsample = 20;         ///< every 20th beam
constexpr double kPreprocessRange = 10.0;  ///< [m] clip and normalisation range

/// out54[k] = clip(raw[20 k], 0, 10) / 10 for k = 0..53; raw holds at least 1061 beams.
inline void preprocess_scan_row(const float* raw, float* out54) {
  const float r = static_cast<float>(kPreprocessRange);
  for (int k = 0; k < kPreprocessedRays; ++k) out54[k] = std::clamp(raw[k * kBeamSubsample], 0.0f, r) / r;
}

}  // namespace f1ope::map
