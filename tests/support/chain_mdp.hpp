// A small episodic chain MDP with a known target value, shared by the FQE and DR tests:
// states 0..3 plus an absorbing terminal 4; action 1 advances with reward 1 (reaching 4 ends the
// episode), action 0 stays with reward 0.25 (s + 1); target pi(1 | s) = 0.3 + 0.1 s; gamma = 0.8.
#pragma once

#include <array>

namespace f1ope::test::chain {

constexpr int kStates = 4;
constexpr double kGamma = 0.8;
inline double p_target(int s) { return 0.3 + 0.1 * s; }
inline double reward(int s, int a) { return a == 1 ? 1.0 : 0.25 * (s + 1); }

/// Exact Q(s, a) and V(s) of the target policy (V of the terminal = 0).
struct TrueQ {
  std::array<std::array<double, 2>, kStates + 1> q{};
  std::array<double, kStates + 1> v{};
};

/// Policy evaluation by fixed-point iteration (converged far below test tolerances).
inline TrueQ value_iteration() {
  TrueQ t;
  for (int it = 0; it < 5000; ++it) {
    for (int s = 0; s < kStates; ++s) {
      t.q[s][1] = 1.0 + kGamma * (s + 1 == kStates ? 0.0 : t.v[s + 1]);
      t.q[s][0] = reward(s, 0) + kGamma * t.v[s];
    }
    for (int s = 0; s < kStates; ++s) t.v[s] = p_target(s) * t.q[s][1] + (1 - p_target(s)) * t.q[s][0];
  }
  return t;
}

}  // namespace f1ope::test::chain
