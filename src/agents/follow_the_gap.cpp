#include "f1ope/agents/follow_the_gap.hpp"

#include <algorithm>
#include <limits>

#include "f1ope/core/error.hpp"
#include "f1ope/core/math.hpp"

namespace f1ope::agents {

double ftg_ray_angle(int r) { return r * 20.0 * (0.25 * kPi / 180.0) - 0.75 * kPi; }

// The horizon loop of thesis_code_differences.md §1.3 without re-processing the scan per pass: after
// thresholding at h and widening by g, ray i is free iff every ray j in [i - g, i + g] (clipped to
// the scan) is unblocked, i.e. iff w_i := min_j v'_j >= h, with v'_j = -inf on the edge-blocked
// rays. So one windowed minimum decides every pass; the first h with max_i w_i >= h is the pass
// that solves the row, and its free set is {i : w_i >= h}. (Equivalence with the literal
// per-pass procedure is tested in tests/agents/follow_the_gap_test.cpp.)
FtgTarget follow_the_gap(const FtgParams& params, const float* scan, double v_min, double v_max) {
  constexpr int n = sim::kNumRays;
  constexpr float kBlocked = -std::numeric_limits<float>::infinity();
  const int g = params.gap_blocker;
  float v[n];
  for (int j = 0; j < n; ++j) v[j] = (j < kFtgEdgeBlock || j >= n - kFtgEdgeBlock) ? kBlocked : scan[j];
  float w[n];
  float w_max = kBlocked;
  for (int i = 0; i < n; ++i) {
    const int j0 = std::max(0, i - g), j1 = std::min(n - 1, i + g);
    float m = v[j0];
    for (int j = j0 + 1; j <= j1; ++j) m = std::min(m, v[j]);
    w[i] = m;
    w_max = std::max(w_max, m);
  }

  FtgTarget out;
  // Repeated double subtraction exactly as the thesis code (round-off decides the last pass).
  double h = params.horizon_m / 10.0;
  bool solved = false;
  while (h > 0.05) {
    if (w_max >= static_cast<float>(h)) {
      solved = true;
      break;
    }
    h -= 0.05;
  }
  if (solved) {
    const float hf = static_cast<float>(h);
    // m = argmax over free rays of the raw value (first on ties); free rays are > 0 since h > 0.05.
    int m = -1;
    for (int i = 0; i < n; ++i)
      if (w[i] >= hf && (m < 0 || scan[i] > scan[m])) m = i;
    int lo = m, hi = m;
    while (lo > 0 && w[lo - 1] >= hf) --lo;
    while (hi < n - 1 && w[hi + 1] >= hf) ++hi;
    out.gap_first = lo;
    out.gap_last = hi;
    out.target_ray = (lo + hi) / 2;
    out.horizon = h;
  } else {
    out.fallback = true;  // all rays blocked: ray 27 alone forms the gap
    out.gap_first = out.gap_last = out.target_ray = kFtgMiddleRay;
    out.horizon = 0.0;
  }
  out.steer = ftg_ray_angle(out.target_ray);
  // Eq. 3.6 on the raw (un-blocked) middle ray, normalised units.
  const double k = params.speed_coefficient_m / 10.0;
  const double l_mid = static_cast<double>(scan[kFtgMiddleRay]);
  out.speed = std::clamp(std::clamp(l_mid, 0.0, k) / k * v_max, v_min, v_max);
  return out;
}

void follow_the_gap_targets(const FtgParams& params, const Eigen::Ref<const sim::ScansXf>& scans, double v_min,
                            double v_max, sim::ActionsX* targets) {
  const Eigen::Index n = scans.rows();
  targets->resize(n, 2);
#pragma omp parallel for schedule(static) if (n >= 64)
  for (Eigen::Index i = 0; i < n; ++i) {
    const FtgTarget t = follow_the_gap(params, scans.row(i).data(), v_min, v_max);
    (*targets)(i, 0) = t.steer;
    (*targets)(i, 1) = t.speed;
  }
}

}  // namespace f1ope::agents
