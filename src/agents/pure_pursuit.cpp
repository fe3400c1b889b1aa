#include "f1ope/agents/pure_pursuit.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "f1ope/core/error.hpp"

namespace f1ope::agents {

double RacelineIndex::squared_distance(double px, double py, double qx, double qy) {
  const double dx = px - qx, dy = py - qy;
  return std::fma(dx, dx, dy * dy);
}

RacelineIndex::RacelineIndex(const Eigen::VectorXd& x, const Eigen::VectorXd& y, double cell_m)
    : x_(x.data(), x.data() + x.size()), y_(y.data(), y.data() + y.size()) {
  const size_t n = x_.size();
  if (n == 0 || y_.size() != n)
    F1OPE_THROW(ConfigError, "agents.E060", "RacelineIndex: need n >= 1 points with x and y of equal length, got ",
                x_.size(), " and ", y_.size());
  for (size_t i = 0; i < n; ++i)
    if (!std::isfinite(x_[i]) || !std::isfinite(y_[i]))
      F1OPE_THROW(ConfigError, "agents.E060", "RacelineIndex: raceline coordinates must be finite (point ", i, ")");
  const auto [xmin, xmax] = std::minmax_element(x_.begin(), x_.end());
  const auto [ymin, ymax] = std::minmax_element(y_.begin(), y_.end());
  ox_ = *xmin;
  oy_ = *ymin;
  const double ext = std::max(*xmax - *xmin, *ymax - *ymin);
  if (cell_m <= 0.0) {
    double len = 0.0;
    for (size_t i = 1; i < n; ++i) len += std::hypot(x_[i] - x_[i - 1], y_[i] - y_[i - 1]);
    const double spacing = n > 1 ? len / static_cast<double>(n - 1) : 0.0;
    cell_m = 20.0 * spacing;
  }
  cell_m = std::max({cell_m, ext / 2048.0, 1e-6});
  if (!std::isfinite(cell_m) || !std::isfinite(ext))
    F1OPE_THROW(ConfigError, "agents.E060", "RacelineIndex: raceline coordinates must be finite");
  cell_ = cell_m;
  w_ = static_cast<long long>(std::floor((*xmax - ox_) / cell_)) + 1;
  h_ = static_cast<long long>(std::floor((*ymax - oy_) / cell_)) + 1;
  std::vector<int> cell_of(n);
  cell_start_.assign(static_cast<size_t>(w_ * h_ + 1), 0);
  for (size_t i = 0; i < n; ++i) {
    const long long cx = std::clamp(static_cast<long long>(std::floor((x_[i] - ox_) / cell_)), 0LL, w_ - 1);
    const long long cy = std::clamp(static_cast<long long>(std::floor((y_[i] - oy_) / cell_)), 0LL, h_ - 1);
    cell_of[i] = static_cast<int>(cy * w_ + cx);
    ++cell_start_[static_cast<size_t>(cell_of[i]) + 1];
  }
  for (size_t c = 1; c < cell_start_.size(); ++c) cell_start_[c] += cell_start_[c - 1];
  items_.resize(n);
  std::vector<int> fill(cell_start_.begin(), cell_start_.end() - 1);
  for (size_t i = 0; i < n; ++i) items_[static_cast<size_t>(fill[static_cast<size_t>(cell_of[i])]++)] = static_cast<int>(i);
}

Eigen::Index RacelineIndex::brute_force_nearest(double qx, double qy) const {
  Eigen::Index best = 0;
  double best_d2 = std::numeric_limits<double>::infinity();
  for (size_t i = 0; i < x_.size(); ++i) {
    const double d2 = squared_distance(x_[i], y_[i], qx, qy);
    if (d2 < best_d2) {
      best_d2 = d2;
      best = static_cast<Eigen::Index>(i);
    }
  }
  return best;
}

Eigen::Index RacelineIndex::nearest(double qx, double qy) const {
  if (x_.empty()) return 0;  // default-constructed index
  if (!std::isfinite(qx) || !std::isfinite(qy)) return brute_force_nearest(qx, qy);
  constexpr double kLim = 1e12;  // keeps cell arithmetic in range for absurd queries
  const long long qcx = static_cast<long long>(std::clamp(std::floor((qx - ox_) / cell_), -kLim, kLim));
  const long long qcy = static_cast<long long>(std::clamp(std::floor((qy - oy_) / cell_), -kLim, kLim));
  if (std::llabs(qcx) > 1000000 || std::llabs(qcy) > 1000000) return brute_force_nearest(qx, qy);
  const long long r0 = std::max({0LL, qcx - (w_ - 1), -qcx, qcy - (h_ - 1), -qcy});
  const long long r_max = std::max({std::llabs(qcx), std::llabs(qcx - (w_ - 1)), std::llabs(qcy), std::llabs(qcy - (h_ - 1))});
  long long best = -1;
  double best_d2 = std::numeric_limits<double>::infinity();
  auto visit_cell = [&](long long cx, long long cy) {
    const size_t c = static_cast<size_t>(cy * w_ + cx);
    for (int k = cell_start_[c]; k < cell_start_[c + 1]; ++k) {
      const int i = items_[static_cast<size_t>(k)];
      const double d2 = squared_distance(x_[static_cast<size_t>(i)], y_[static_cast<size_t>(i)], qx, qy);
      if (d2 < best_d2 || (d2 == best_d2 && i < best)) {
        best_d2 = d2;
        best = i;
      }
    }
  };
  for (long long r = r0; r <= r_max; ++r) {
    if (best >= 0 && r >= 1) {
      // Every point in ring r is farther than (r - 1) cells from q (margin for round-off).
      const double lb = (static_cast<double>(r) - 1.0) * cell_ * (1.0 - 1e-9) - 1e-9;
      if (lb > 0.0 && lb * lb >= best_d2) break;
    }
    if (r == 0) {
      visit_cell(qcx, qcy);
      continue;
    }
    const long long x0 = std::max(0LL, qcx - r), x1 = std::min(w_ - 1, qcx + r);
    for (long long cy : {qcy - r, qcy + r}) {
      if (cy < 0 || cy >= h_) continue;
      for (long long cx = x0; cx <= x1; ++cx) visit_cell(cx, cy);
    }
    const long long y0 = std::max(0LL, qcy - r + 1), y1 = std::min(h_ - 1, qcy + r - 1);
    for (long long cx : {qcx - r, qcx + r}) {
      if (cx < 0 || cx >= w_) continue;
      for (long long cy = y0; cy <= y1; ++cy) visit_cell(cx, cy);
    }
  }
  return static_cast<Eigen::Index>(best < 0 ? 0 : best);
}

PurePursuit::PurePursuit(const PurePursuitParams& params, const map::Raceline& raceline)
    : params_(params), raceline_(raceline) {
  if (raceline.size() < 1 || raceline.y.size() != raceline.x.size() || raceline.v.size() != raceline.x.size())
    F1OPE_THROW(ConfigError, "agents.E060", "raceline '", raceline.name, "': need >= 1 point and x, y, v of equal length (got ",
                raceline.x.size(), ", ", raceline.y.size(), ", ", raceline.v.size(), ")");
  if (params.lookahead_points < 1)
    F1OPE_THROW(ConfigError, "agents.E060", "pure pursuit: lookahead_points = ", params.lookahead_points, " must be >= 1");
  index_ = RacelineIndex(raceline.x, raceline.y);
}

PurePursuitTarget PurePursuit::target(double x, double y, double theta) const {
  PurePursuitTarget out;
  const Eigen::Index n = raceline_.size();
  const Eigen::Index ic = index_.nearest(x, y);
  const double L = params_.lookahead_m;
  const int p = params_.lookahead_points;
  int chosen = 0;  // numpy argmax of an all-false mask -> first candidate
  // d > L decided on squared distances; sqrt only within 1e-12 (relative) of L^2, so the
  // outcome equals sqrt(d2) > L exactly.
  const double l2_lo = L * L * (1.0 - 1e-12), l2_hi = L * L * (1.0 + 1e-12);
  Eigen::Index j = ic;  // = (ic + k) mod n
  for (int k = 0; k < p; ++k, j = (j + 1 == n) ? 0 : j + 1) {
    bool beyond;
    if (k == p - 1) {
      beyond = params_.lookahead_sentinel_m > L;
    } else {
      const double d2 = RacelineIndex::squared_distance(raceline_.x[j], raceline_.y[j], x, y);
      beyond = d2 > l2_hi || (d2 >= l2_lo && std::sqrt(d2) > L);
    }
    if (beyond) {
      chosen = k;
      break;
    }
  }
  j = (ic + chosen) % n;
  const double dx = raceline_.x[j] - x, dy = raceline_.y[j] - y;
  const double c = std::cos(theta), s = std::sin(theta);
  const double xc = c * dx + s * dy, yc = -s * dx + c * dy;  // rotate by -theta into the car frame
  out.alpha = std::atan2(yc, xc);
  out.steer = std::atan(2.0 * params_.wheelbase_m * std::sin(out.alpha) / L);  // Eq. 3.7
  out.speed = raceline_.v[ic] * params_.speed_scale;
  out.closest = ic;
  out.lookahead = j;
  return out;
}

void PurePursuit::targets(const sim::ObservationBatch& obs, sim::ActionsX* out) const {
  const Eigen::Index n = obs.size();
  F1OPE_CHECK_SIZE("pure pursuit: obs.y", obs.y.size(), n);
  F1OPE_CHECK_SIZE("pure pursuit: obs.theta", obs.theta.size(), n);
  out->resize(n, 2);
#pragma omp parallel for schedule(static) if (n >= 64)
  for (Eigen::Index i = 0; i < n; ++i) {
    const PurePursuitTarget t = target(obs.x[i], obs.y[i], obs.theta[i]);
    (*out)(i, 0) = t.steer;
    (*out)(i, 1) = t.speed;
  }
}

}  // namespace f1ope::agents
