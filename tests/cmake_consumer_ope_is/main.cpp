// A downstream program that links only f1ope::ope_is (Eigen only): ordinary IS (Eq. 2.11) and
// TPDWIS on hand-made arrays, checked against the formulas evaluated here.
#include <f1ope/ope/is/estimators.hpp>
#include <f1ope/ope/trajectory_batch.hpp>

#include <cmath>
#include <iostream>

int main() {
  using namespace f1ope::ope;
  // Three trajectories of two steps; per-step log-probs [steer, speed] of target and behaviour.
  const int n = 3;
  Eigen::MatrixXd target(6, 2), behaviour(6, 2);
  target << -1.0, -0.5, -0.8, -0.6, -1.2, -0.4, -0.9, -0.9, -1.1, -0.3, -0.7, -0.8;
  behaviour << -0.9, -0.6, -0.8, -0.8, -1.0, -0.5, -0.9, -0.7, -1.0, -0.4, -0.9, -0.6;
  Eigen::VectorXd rewards(6);
  rewards << 1.0, 0.5, 0.2, 0.7, 1.5, 0.1;
  const Eigen::VectorXi lengths = Eigen::VectorXi::Constant(n, 2);
  const double gamma = 0.9;
  const TrajectoryBatch b = build_trajectory_batch(target, behaviour, rewards, lengths, gamma);

  // Eq. 2.11: (1/n) sum_i prod_t rho_it * sum_t gamma^t r_it.
  double is_ref = 0.0;
  for (int i = 0; i < n; ++i) {
    double log_w = 0.0, ret = 0.0;
    for (int t = 0; t < 2; ++t) {
      const int r = 2 * i + t;
      log_w += target.row(r).sum() - behaviour.row(r).sum();
      ret += std::pow(gamma, t) * rewards(r);
    }
    is_ref += std::exp(log_w) * ret / n;
  }
  // Without terminations (equal lengths) TPDWIS is per-decision WIS: sum_t gamma^t sum_i w_it r_it / sum_i w_it.
  double tpdwis_ref = 0.0;
  for (int t = 0; t < 2; ++t) {
    double num = 0.0, den = 0.0;
    for (int i = 0; i < n; ++i) {
      double log_w = 0.0;
      for (int u = 0; u <= t; ++u) log_w += target.row(2 * i + u).sum() - behaviour.row(2 * i + u).sum();
      num += std::exp(log_w) * rewards(2 * i + t);
      den += std::exp(log_w);
    }
    tpdwis_ref += std::pow(gamma, t) * num / den;
  }
  const double is_value = is::estimate(is::Method::kIs, b).value;
  const double tpdwis_value = is::estimate(is::Method::kTpdwis, b).value;
  std::cout.precision(17);
  std::cout << "IS " << is_value << " (formula " << is_ref << "), TPDWIS " << tpdwis_value << " (formula "
            << tpdwis_ref << ")\n";
  const bool ok = std::abs(is_value - is_ref) < 1e-12 * std::abs(is_ref) &&
                  std::abs(tpdwis_value - tpdwis_ref) < 1e-12 * std::abs(tpdwis_ref);
  return ok ? 0 : 1;
}
