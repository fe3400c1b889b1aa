#include "f1ope/map/racelines.hpp"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <iomanip>
#include <sstream>
#include <Eigen/Sparse>

#include "csv_util.hpp"
#include "f1ope/core/atomic_file.hpp"
#include "f1ope/core/error.hpp"
#include "f1ope/core/math.hpp"

namespace f1ope::map {

bool RacelineOptions::validate(std::string* error) const {
  auto fail = [&](const std::string& m) {
    if (error) *error = "Invalid RacelineOptions: " + m;
    return false;
  };
  if (!(lat_acc_max > 0)) return fail("lat_acc_max must be > 0");
  if (!(acc_max > 0)) return fail("acc_max must be > 0");
  if (!(dec_max > 0)) return fail("dec_max must be > 0");
  if (!(v_min > 0)) return fail("v_min must be > 0");
  if (!(v_max >= v_min)) return fail("v_max must be >= v_min");
  if (!(spacing_m > 0)) return fail("spacing_m must be > 0");
  if (!(safety_margin_m >= 0)) return fail("safety_margin_m must be >= 0");
  if (qp_max_iterations < 1) return fail("qp_max_iterations must be >= 1");
  if (!(max_offset_m > 0)) return fail("max_offset_m must be > 0");
  return true;
}

std::vector<std::string> raceline_names() {
  std::vector<std::string> n;
  for (int k = 1; k <= 8; ++k) n.push_back("raceline" + std::to_string(k));
  return n;
}

namespace {

void check_options(const RacelineOptions& o) {
  std::string err;
  if (!o.validate(&err)) F1OPE_THROW(ConfigError, "map.E601", err);
}

/// Bilinear interpolation of the distance field between cell centres [m] (0 off the map).
double dist_bilinear(const DistanceField& d, double x, double y) {
  const auto& g = d.geometry;
  double cx, cy;
  g.world_to_map_cells(x, y, &cx, &cy);
  const double fx = cx - 0.5, fy = cy - 0.5;
  const int c0 = static_cast<int>(std::floor(fx)), r0 = static_cast<int>(std::floor(fy));
  const double ax = fx - c0, ay = fy - r0;
  auto at = [&](int c, int r) -> double {
    if (c < 0 || r < 0 || c >= g.width || r >= g.height) return 0.0;
    const double v = d.at(c, r);
    return std::isfinite(v) ? v : 1e3;
  };
  return (1 - ax) * (1 - ay) * at(c0, r0) + ax * (1 - ay) * at(c0 + 1, r0) + (1 - ax) * ay * at(c0, r0 + 1) +
         ax * ay * at(c0 + 1, r0 + 1);
}

/// A closed reference polyline with unit left normals and the feasible lateral interval
/// [lo, hi] of every point (offset d along the normal keeps >= margin from walls).
struct Corridor {
  Eigen::VectorXd cx, cy, nx, ny, lo, hi;
  int size() const { return static_cast<int>(cx.size()); }
};

Corridor make_corridor(const Track& track, double spacing, const DistanceField& dist, double margin, double max_offset) {
  const Track t = track.resampled(spacing);
  const int n = t.size();
  Corridor c;
  c.cx = t.x();
  c.cy = t.y();
  c.nx.resize(n);
  c.ny.resize(n);
  c.lo.resize(n);
  c.hi.resize(n);
  const double res = dist.geometry.resolution;
  const double need = margin + 0.5 * res;  // field is centre-to-centre: wall surface is half a cell closer
  const double step = std::min(0.02, 0.4 * res);
  for (int i = 0; i < n; ++i) {
    const int p = (i + n - 1) % n, q = (i + 1) % n;
    double tx = c.cx[q] - c.cx[p], ty = c.cy[q] - c.cy[p];
    const double l = std::hypot(tx, ty);
    tx /= l;
    ty /= l;
    c.nx[i] = -ty;
    c.ny[i] = tx;
    auto ok = [&](double d) { return dist_bilinear(dist, c.cx[i] + d * c.nx[i], c.cy[i] + d * c.ny[i]) >= need; };
    if (!ok(0.0)) {
      c.lo[i] = c.hi[i] = 0.0;  // too narrow for the margin: stay on the centerline
      continue;
    }
    double h = 0.0;
    while (h + step <= max_offset && ok(h + step)) h += step;
    double lo = 0.0;
    while (lo - step >= -max_offset && ok(lo - step)) lo -= step;
    c.lo[i] = lo;
    c.hi[i] = h;
  }
  return c;
}

/// Linear interpolation of a periodic sequence sampled at k/n, evaluated at k'/m.
Eigen::VectorXd resample_periodic(const Eigen::VectorXd& v, int m) {
  const int n = static_cast<int>(v.size());
  Eigen::VectorXd out(m);
  for (int k = 0; k < m; ++k) {
    const double f = static_cast<double>(k) * n / m;
    const int i = static_cast<int>(std::floor(f));
    const double a = f - i;
    out[k] = (1 - a) * v[i % n] + a * v[(i + 1) % n];
  }
  return out;
}

/// max_i |v_i| (a loop: Eigen's vectorised redux trips GCC 12's -Wmaybe-uninitialized on AVX-512).
double max_abs(const Eigen::VectorXd& v) {
  double m = 0.0;
  for (Eigen::Index i = 0; i < v.size(); ++i) m = std::max(m, std::abs(v[i]));
  return m;
}

/// Box-constrained QP on the lateral offsets d (p_i = c_i + d_i n_i):
///   min_d  w2 sum_i |p_{i-1} - 2 p_i + p_{i+1}|^2 + w1 sum_i |p_{i+1} - p_i|^2,  lo <= d <= hi.
/// w2 = 1, w1 = 0 is the discrete minimum-curvature problem (sum kappa^2 ds, kappa ~ |second
/// difference| / ds^2, as in the TUM optimiser the thesis used, Heilmeier et al. 2019); w1 = 1,
/// w2 = 0 the shortest path. Solved exactly by a primal active-set method (Nocedal & Wright 2006,
/// Alg. 16.3) with sparse LDL^T solves of the free block; `d` is the feasible warm start.
void solve_offsets(const Corridor& c, double w2, double w1, int max_iterations, Eigen::VectorXd& d) {
  using Sp = Eigen::SparseMatrix<double>;
  const int n = c.size();
  auto periodic_diff = [n](int order) {
    std::vector<Eigen::Triplet<double>> t;
    for (int i = 0; i < n; ++i) {
      if (order == 2) {
        t.emplace_back(i, (i + n - 1) % n, 1.0);
        t.emplace_back(i, i, -2.0);
        t.emplace_back(i, (i + 1) % n, 1.0);
      } else {
        t.emplace_back(i, i, -1.0);
        t.emplace_back(i, (i + 1) % n, 1.0);
      }
    }
    Sp m(n, n);
    m.setFromTriplets(t.begin(), t.end());
    return m;
  };
  Sp H(n, n);
  Eigen::VectorXd g0 = Eigen::VectorXd::Zero(n);
  const Sp NX = Sp(c.nx.asDiagonal()), NY = Sp(c.ny.asDiagonal());
  for (int order : {1, 2}) {
    const double w = order == 2 ? w2 : w1;
    if (w <= 0) continue;
    const Sp D = periodic_diff(order);
    const Sp AX = D * NX, AY = D * NY;
    H += w * (Sp(AX.transpose() * AX) + Sp(AY.transpose() * AY));
    g0 += w * (AX.transpose() * (D * c.cx) + AY.transpose() * (D * c.cy));
  }
  // Tiny ridge: the Hessian is positive definite but ill-conditioned on nearly straight parts.
  for (int i = 0; i < n; ++i) H.coeffRef(i, i) += 1e-12;
  H.makeCompressed();
  // Active set: -1 at lower, +1 at upper bound, 0 free; fixed points (lo == hi) stay active.
  std::vector<int> state(static_cast<size_t>(n), 0);
  for (int i = 0; i < n; ++i) {
    d[i] = std::clamp(d[i], c.lo[i], c.hi[i]);
    if (c.lo[i] == c.hi[i] || d[i] <= c.lo[i]) state[static_cast<size_t>(i)] = -1;
    else if (d[i] >= c.hi[i]) state[static_cast<size_t>(i)] = 1;
  }
  std::vector<int> free_idx, pos(static_cast<size_t>(n));
  for (int it = 0; it < max_iterations; ++it) {
    free_idx.clear();
    for (int i = 0; i < n; ++i)
      if (state[static_cast<size_t>(i)] == 0) {
        pos[static_cast<size_t>(i)] = static_cast<int>(free_idx.size());
        free_idx.push_back(i);
      }
    const int nf = static_cast<int>(free_idx.size());
    Eigen::VectorXd step = Eigen::VectorXd::Zero(n);
    if (nf > 0) {
      // Newton step on the free block: H_FF (d_F + p_F) = -(g0 + H d)_F restricted, i.e.
      // H_FF p_F = -grad_F with grad = H d + g0.
      const Eigen::VectorXd grad = H * d + g0;
      std::vector<Eigen::Triplet<double>> t;
      Eigen::VectorXd rhs(nf);
      for (int k = 0; k < nf; ++k) rhs[k] = -grad[free_idx[static_cast<size_t>(k)]];
      for (int col = 0; col < H.outerSize(); ++col) {
        if (state[static_cast<size_t>(col)] != 0) continue;
        for (Sp::InnerIterator e(H, col); e; ++e)
          if (state[static_cast<size_t>(e.row())] == 0)
            t.emplace_back(pos[static_cast<size_t>(e.row())], pos[static_cast<size_t>(col)], e.value());
      }
      Sp HF(nf, nf);
      HF.setFromTriplets(t.begin(), t.end());
      Eigen::SimplicialLDLT<Sp> ldlt(HF);
      if (ldlt.info() != Eigen::Success) break;
      const Eigen::VectorXd pf = ldlt.solve(rhs);
      for (int k = 0; k < nf; ++k) step[free_idx[static_cast<size_t>(k)]] = pf[k];
    }
    if (max_abs(step) > 1e-12) {
      // Longest feasible step along p (<= 1); a blocking bound joins the active set.
      double alpha = 1.0;
      int block = -1;
      for (int i : free_idx) {
        const double p = step[i];
        if (p < 0 && d[i] + p < c.lo[i]) {
          const double a = (c.lo[i] - d[i]) / p;
          if (a < alpha) alpha = a, block = i;
        } else if (p > 0 && d[i] + p > c.hi[i]) {
          const double a = (c.hi[i] - d[i]) / p;
          if (a < alpha) alpha = a, block = i;
        }
      }
      d += alpha * step;
      if (block >= 0) {
        state[static_cast<size_t>(block)] = step[block] < 0 ? -1 : 1;
        d[block] = step[block] < 0 ? c.lo[block] : c.hi[block];
        continue;
      }
    }
    // Stationary on the free set: release the active bound with the most wrong-signed multiplier.
    const Eigen::VectorXd grad = H * d + g0;
    int release = -1;
    double worst = 1e-10 * (1.0 + max_abs(grad));
    for (int i = 0; i < n; ++i) {
      const int st = state[static_cast<size_t>(i)];
      if (st == 0 || c.lo[i] == c.hi[i]) continue;
      const double v = st < 0 ? -grad[i] : grad[i];  // > 0: moving inwards lowers E
      if (v > worst) worst = v, release = i;
    }
    if (release < 0) break;  // KKT point = global optimum (convex QP)
    state[static_cast<size_t>(release)] = 0;
  }
  for (int i = 0; i < n; ++i) d[i] = std::clamp(d[i], c.lo[i], c.hi[i]);
}

/// Coarse-to-fine solve: levels of spacing spacing*2^k (coarsest with >= 24 points), each
/// warm-started from the previous level (few active-set changes on the fine levels).
Eigen::VectorXd solve_multilevel(const Track& track, const DistanceField& dist, double spacing, double margin,
                                 double max_offset, double w2, double w1, int iterations, Corridor* fine_out) {
  std::vector<double> levels;
  for (double h = spacing; track.length() / h >= 24.0; h *= 2.0) levels.push_back(h);
  if (levels.empty()) levels.push_back(spacing);
  std::reverse(levels.begin(), levels.end());
  Eigen::VectorXd d;
  Corridor c;
  for (double h : levels) {
    c = make_corridor(track, h, dist, margin, max_offset);
    d = d.size() == 0 ? Eigen::VectorXd::Zero(c.size()) : resample_periodic(d, c.size());
    solve_offsets(c, w2, w1, iterations, d);
  }
  if (fine_out) *fine_out = c;
  return d;
}

/// Offsets along the normals of corridor c where they cross the closed polyline (x, y): the
/// crossing nearest to the corridor point within [lo, hi] (+ a cell of slack), clipped.
Eigen::VectorXd offsets_on(const Corridor& c, const Eigen::VectorXd& x, const Eigen::VectorXd& y,
                           const Eigen::VectorXd& fallback) {
  const int n = c.size(), m = static_cast<int>(x.size());
  Eigen::VectorXd d = fallback;
  for (int i = 0; i < n; ++i) {
    double best = 1e18;
    for (int j = 0; j < m; ++j) {
      const int k = (j + 1) % m;
      // Solve c_i + t n_i = p_j + u (p_k - p_j), u in [0, 1].
      const double ex = x[k] - x[j], ey = y[k] - y[j];
      const double den = c.nx[i] * (-ey) - c.ny[i] * (-ex);
      if (std::abs(den) < 1e-12) continue;
      const double rx = x[j] - c.cx[i], ry = y[j] - c.cy[i];
      const double t = (rx * (-ey) - ry * (-ex)) / den;
      const double u = (c.nx[i] * ry - c.ny[i] * rx) / den;
      if (u < 0 || u > 1 || t < c.lo[i] - 0.05 || t > c.hi[i] + 0.05) continue;
      if (std::abs(t) < std::abs(best)) best = t;
    }
    if (best < 1e17) d[i] = std::clamp(best, c.lo[i], c.hi[i]);
  }
  return d;
}

/// An optimised line: its own points plus its offsets on the centerline's fine corridor.
struct OptimisedLine {
  Eigen::VectorXd x, y;  ///< points of the last QP pass (smooth)
  Eigen::VectorXd d;     ///< the same line as offsets along the centerline corridor's normals
  Corridor corridor;     ///< centerline corridor of that margin
};

/// Optimised line with re-linearisation: the fixed-normal QP measures curvature by second
/// differences of points whose spacing shrinks on the inside of turns, so the solution is used
/// as the new reference line and the QP solved again around it (`passes` times).
OptimisedLine solve_relinearised(const Track& track, const DistanceField& dist, double spacing, double margin,
                                 double max_offset, double w2, double w1, int iterations, int passes) {
  OptimisedLine out;
  const Eigen::VectorXd d0 =
      solve_multilevel(track, dist, spacing, margin, max_offset, w2, w1, iterations, &out.corridor);
  const Corridor& c0 = out.corridor;
  out.x = c0.cx + d0.cwiseProduct(c0.nx);
  out.y = c0.cy + d0.cwiseProduct(c0.ny);
  for (int p = 0; p < passes; ++p) {
    const Track ref = Track::from_points(out.x, out.y).resampled(spacing);
    Corridor c;
    const Eigen::VectorXd d = solve_multilevel(ref, dist, spacing, margin, max_offset, w2, w1, iterations, &c);
    out.x = c.cx + d.cwiseProduct(c.nx);
    out.y = c.cy + d.cwiseProduct(c.ny);
  }
  out.d = passes > 0 ? offsets_on(c0, out.x, out.y, d0) : d0;
  return out;
}

/// Periodic Laplacian smoothing of offsets with clipping to the corridor.
void smooth_offsets(const Corridor& c, int passes, Eigen::VectorXd& d) {
  const int n = c.size();
  Eigen::VectorXd tmp(n);
  for (int p = 0; p < passes; ++p) {
    for (int i = 0; i < n; ++i) tmp[i] = 0.25 * d[(i + n - 1) % n] + 0.5 * d[i] + 0.25 * d[(i + 1) % n];
    for (int i = 0; i < n; ++i) d[i] = std::clamp(tmp[i], c.lo[i], c.hi[i]);
  }
}

Raceline line_from_offsets(const Corridor& c, const Eigen::VectorXd& d, const std::string& name,
                           const RacelineOptions& o) {
  const int n = c.size();
  Eigen::VectorXd x(n), y(n);
  for (int i = 0; i < n; ++i) {
    x[i] = c.cx[i] + d[i] * c.nx[i];
    y[i] = c.cy[i] + d[i] * c.ny[i];
  }
  // Kept at the corridor samples (no re-spacing: linear resampling would put kinks into the
  // optimised curvature); the spacing varies with the offset by the factor (1 - d kappa).
  Raceline r;
  r.name = name;
  r.x = x;
  r.y = y;
  compute_speed_profile(r, o);
  return r;
}

}  // namespace

void compute_geometry(Raceline& line) {
  const int n = static_cast<int>(line.size());
  if (n < 3) F1OPE_THROW(ConfigError, "map.E602", "raceline '", line.name, "' needs >= 3 points, got ", n);
  line.heading.resize(n);
  Eigen::VectorXd k(n);
  for (int i = 0; i < n; ++i) {
    const int p = (i + n - 1) % n, q = (i + 1) % n;
    const double ax = line.x[i] - line.x[p], ay = line.y[i] - line.y[p];
    const double bx = line.x[q] - line.x[i], by = line.y[q] - line.y[i];
    const double cx = line.x[q] - line.x[p], cy = line.y[q] - line.y[p];
    line.heading[i] = std::atan2(cy, cx);
    // Menger curvature of the circle through p, i, q; sign + = left turn.
    const double den = std::hypot(ax, ay) * std::hypot(bx, by) * std::hypot(cx, cy);
    k[i] = den > 0 ? 2.0 * (ax * by - ay * bx) / den : 0.0;
  }
  // 5-point periodic moving average: discretisation noise of sampled lines.
  line.curvature.resize(n);
  for (int i = 0; i < n; ++i) {
    double s = 0;
    for (int o = -2; o <= 2; ++o) s += k[((i + o) % n + n) % n];
    line.curvature[i] = s / 5.0;
  }
}

void compute_speed_profile(Raceline& line, const RacelineOptions& o) {
  check_options(o);
  const int n = static_cast<int>(line.size());
  if (n < 3) F1OPE_THROW(ConfigError, "map.E602", "raceline '", line.name, "' needs >= 3 points, got ", n);
  if (line.curvature.size() != n || line.heading.size() != n) compute_geometry(line);
  Eigen::VectorXd ds(n);
  for (int i = 0; i < n; ++i) {
    const int q = (i + 1) % n;
    ds[i] = std::hypot(line.x[q] - line.x[i], line.y[q] - line.y[i]);
  }
  Eigen::VectorXd v(n);
  for (int i = 0; i < n; ++i) {
    const double k = std::abs(line.curvature[i]);
    v[i] = k > 1e-12 ? std::min(o.v_max, std::sqrt(o.lat_acc_max / k)) : o.v_max;  // a_lat = v^2 kappa
  }
  // Periodic forward (acceleration) and backward (braking) passes until nothing changes.
  for (int sweep = 0; sweep < 8; ++sweep) {
    bool changed = false;
    for (int k = 0; k < n; ++k) {
      const int i = k, q = (k + 1) % n;
      const double lim = std::sqrt(v[i] * v[i] + 2.0 * o.acc_max * ds[i]);
      if (v[q] > lim + 1e-12) {
        v[q] = lim;
        changed = true;
      }
    }
    for (int k = n - 1; k >= 0; --k) {
      const int i = k, q = (k + 1) % n;
      const double lim = std::sqrt(v[q] * v[q] + 2.0 * o.dec_max * ds[i]);
      if (v[i] > lim + 1e-12) {
        v[i] = lim;
        changed = true;
      }
    }
    if (!changed) break;
  }
  for (int i = 0; i < n; ++i) v[i] = std::max(v[i], o.v_min);
  line.v = v;
}

double closed_length(const Raceline& line) {
  const int n = static_cast<int>(line.size());
  double l = 0;
  for (int i = 0; i < n; ++i) {
    const int q = (i + 1) % n;
    l += std::hypot(line.x[q] - line.x[i], line.y[q] - line.y[i]);
  }
  return l;
}

double total_squared_curvature(const Raceline& line) {
  Raceline tmp = line;
  if (tmp.curvature.size() != tmp.size()) compute_geometry(tmp);
  const int n = static_cast<int>(tmp.size());
  double e = 0;
  for (int i = 0; i < n; ++i) {
    const int p = (i + n - 1) % n, q = (i + 1) % n;
    const double ds = 0.5 * (std::hypot(tmp.x[q] - tmp.x[i], tmp.y[q] - tmp.y[i]) +
                             std::hypot(tmp.x[i] - tmp.x[p], tmp.y[i] - tmp.y[p]));
    e += tmp.curvature[i] * tmp.curvature[i] * ds;
  }
  return e;
}

Raceline centerline_raceline(const Track& track, const RacelineOptions& o) {
  check_options(o);
  const Track t = track.resampled(o.spacing_m);
  Raceline r;
  r.name = "centerline";
  r.x = t.x();
  r.y = t.y();
  compute_speed_profile(r, o);
  return r;
}

std::vector<Raceline> generate_racelines(const Track& track, const DistanceField& dist, const RacelineOptions& o) {
  check_options(o);
  if (dist.dist_m.empty()) F1OPE_THROW(ConfigError, "map.E603", "generate_racelines: empty distance field");
  const int it = o.qp_max_iterations;
  const double m = o.safety_margin_m;
  const OptimisedLine mc = solve_relinearised(track, dist, o.spacing_m, m, o.max_offset_m, 1.0, 0.0, it, 2);
  // Shortest path with a light curvature term (w2 h^-2 scaled) so contact points are rounded.
  const double w2_sp = 0.5 / (o.spacing_m * o.spacing_m) * 0.05;
  const OptimisedLine sp = solve_relinearised(track, dist, o.spacing_m, m, o.max_offset_m, w2_sp, 1.0, it, 0);
  const OptimisedLine wide = solve_relinearised(track, dist, o.spacing_m, m + 0.3, o.max_offset_m, 1.0, 0.0, it, 2);
  const Corridor& c = mc.corridor;
  const int n = c.size();
  auto clipped = [&](Eigen::VectorXd d) {
    for (int i = 0; i < n; ++i) d[i] = std::clamp(d[i], c.lo[i], c.hi[i]);
    return d;
  };
  auto from_points = [&](const OptimisedLine& l, const std::string& name) {
    Raceline r;
    r.name = name;
    r.x = l.x;
    r.y = l.y;
    compute_speed_profile(r, o);
    return r;
  };
  std::vector<Raceline> out;
  out.push_back(from_points(mc, "raceline1"));                                     // minimum curvature
  out.push_back(line_from_offsets(c, sp.d, "raceline2", o));                       // shortest path
  out.push_back(from_points(wide, "raceline3"));                                   // min curvature, wide margin
  Eigen::VectorXd d4 = clipped(0.5 * (mc.d + sp.d));                               // compromise
  smooth_offsets(c, 10, d4);
  out.push_back(line_from_offsets(c, d4, "raceline4", o));
  Eigen::VectorXd d5 = clipped(0.5 * mc.d);                                        // half corner cut
  smooth_offsets(c, 20, d5);
  out.push_back(line_from_offsets(c, d5, "raceline5", o));
  Eigen::VectorXd dl(n), dr(n);
  for (int i = 0; i < n; ++i) {
    dl[i] = std::min(0.6 * c.hi[i], 0.5);   // left offset line
    dr[i] = std::max(0.6 * c.lo[i], -0.5);  // right offset line
  }
  smooth_offsets(c, 200, dl);
  smooth_offsets(c, 200, dr);
  out.push_back(line_from_offsets(c, dl, "raceline6", o));
  out.push_back(line_from_offsets(c, dr, "raceline7", o));
  Eigen::VectorXd d8 = clipped(0.5 * sp.d);                                             // half shortcut
  smooth_offsets(c, 20, d8);
  out.push_back(line_from_offsets(c, d8, "raceline8", o));
  return out;
}

Raceline load_raceline_csv(const std::filesystem::path& csv, const std::string& name) {
  const auto t = detail::read_numeric_csv(csv, "map.E604", "map.E605");
  const int n = static_cast<int>(t.rows.size());
  if (n < 3) F1OPE_THROW(IoError, "map.E606", "raceline CSV ", csv.string(), ": needs >= 3 points, got ", n);
  int cx = 0, cy = 1, cv = 2, ch = -1, ck = -1;
  bool tum = false;
  if (!t.header.empty()) {
    cx = detail::find_column(t, {"x_m", "x"});
    cy = detail::find_column(t, {"y_m", "y"});
    cv = detail::find_column(t, {"v_mps", "vx_mps", "v", "vx"});
    ch = detail::find_column(t, {"heading_rad", "heading"});
    ck = detail::find_column(t, {"curvature_radpm", "kappa_radpm", "curvature", "kappa"});
    const int psi = detail::find_column(t, {"psi_rad", "psi"});
    if (ch < 0 && psi >= 0) {
      ch = psi;
      tum = true;
    }
    if (cx < 0 || cy < 0 || cv < 0)
      F1OPE_THROW(IoError, "map.E607", "raceline CSV ", csv.string(), ": header lacks x_m, y_m or v_mps");
  } else if (t.rows[0].size() >= 7) {
    ch = 3;  // thesis/TUM 7 columns: x, y, vx, psi, kappa, s, ax
    ck = 4;
    tum = true;
  } else if (t.rows[0].size() >= 5) {
    ch = 3;
    ck = 4;
  }
  Raceline r;
  r.name = name;
  r.x.resize(n);
  r.y.resize(n);
  r.v.resize(n);
  if (ch >= 0) r.heading.resize(n);
  if (ck >= 0) r.curvature.resize(n);
  const int need = std::max({cx, cy, cv, ch, ck}) + 1;
  for (int i = 0; i < n; ++i) {
    const auto& row = t.rows[static_cast<size_t>(i)];
    if (static_cast<int>(row.size()) < need)
      F1OPE_THROW(IoError, "map.E608", "raceline CSV ", csv.string(), " line ", t.line_numbers[static_cast<size_t>(i)],
                  ": expected ", need, " columns, got ", row.size());
    r.x[i] = row[static_cast<size_t>(cx)];
    r.y[i] = row[static_cast<size_t>(cy)];
    r.v[i] = row[static_cast<size_t>(cv)];
    if (!std::isfinite(r.x[i]) || !std::isfinite(r.y[i]) || !std::isfinite(r.v[i]) || r.v[i] < 0)
      F1OPE_THROW(IoError, "map.E609", "raceline CSV ", csv.string(), " line ", t.line_numbers[static_cast<size_t>(i)],
                  ": non-finite coordinate or negative/non-finite speed");
    // TUM psi is measured from the y axis: heading = psi + pi/2.
    if (ch >= 0) r.heading[i] = tum ? wrap_to_pi(row[static_cast<size_t>(ch)] + kPi / 2) : row[static_cast<size_t>(ch)];
    if (ck >= 0) r.curvature[i] = row[static_cast<size_t>(ck)];
  }
  return r;
}

void save_raceline_csv(const std::filesystem::path& csv, const Raceline& line) {
  const Eigen::Index n = line.size();
  if (line.y.size() != n || line.v.size() != n)
    F1OPE_THROW(ShapeError, "map.E610", "raceline '", line.name, "': x, y, v sizes differ");
  Raceline l = line;
  if (l.heading.size() != n || l.curvature.size() != n) compute_geometry(l);
  std::ostringstream os;
  os << "# f1ope raceline '" << line.name << "' (closed loop, driving direction)\n";
  os << "x_m,y_m,v_mps,heading_rad,curvature_radpm\n";
  os << std::setprecision(10);
  for (Eigen::Index i = 0; i < n; ++i)
    os << l.x[i] << ',' << l.y[i] << ',' << l.v[i] << ',' << l.heading[i] << ',' << l.curvature[i] << '\n';
  write_file_atomically(csv, os.str());
}

}  // namespace f1ope::map
