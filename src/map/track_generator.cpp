#include "f1ope/map/track_generator.hpp"

#include <algorithm>
#include <cmath>
#include <vector>

#include "f1ope/core/error.hpp"
#include "f1ope/core/math.hpp"
#include "f1ope/core/rng.hpp"

namespace f1ope::map {

bool TrackGeneratorOptions::validate(std::string* error) const {
  auto fail = [&](const std::string& m) {
    if (error) *error = "Invalid TrackGeneratorOptions: " + m;
    return false;
  };
  if (!(resolution > 0)) return fail("resolution must be > 0");
  if (!(width_m >= 4.0 && height_m >= 4.0)) return fail("width_m and height_m must be >= 4 m");
  if (!(std::isfinite(width_m) && std::isfinite(height_m) && std::isfinite(resolution)))
    return fail("width_m, height_m and resolution must be finite");
  // Documented size limit: at most kMaxGeneratedCells cells (1e8 = 400 MB of cells, minutes).
  if (width_m / resolution * (height_m / resolution) > kMaxGeneratedCells)
    return fail("width_m x height_m / resolution^2 exceeds " + std::to_string(static_cast<long long>(kMaxGeneratedCells)) +
                " cells");
  if (!(border_m >= 0)) return fail("border_m must be >= 0");
  if (!(wall_thickness_m >= resolution)) return fail("wall_thickness_m must be >= resolution");
  if (!(width_min_m > 0 && width_max_m >= width_min_m)) return fail("need 0 < width_min_m <= width_max_m");
  if (!(narrow_width_m > 0 && narrow_width_m <= width_min_m)) return fail("need 0 < narrow_width_m <= width_min_m");
  if (!(narrow_length_m >= 0)) return fail("narrow_length_m must be >= 0");
  if (num_control_points < 6) return fail("num_control_points must be >= 6");
  if (!(centerline_spacing_m > 0 && centerline_spacing_m <= 0.5)) return fail("centerline_spacing_m must be in (0, 0.5]");
  if (max_attempts < 1) return fail("max_attempts must be >= 1");
  return true;
}

namespace {

struct Candidate {
  std::vector<double> x, y, w;  // dense closed curve (uniform spacing) and full corridor width
  double spacing = 0;
};

/// Periodic uniform cubic B-spline through (approximating) the control polygon.
void bspline_closed(const std::vector<double>& cx, const std::vector<double>& cy, int per_span,
                    std::vector<double>* x, std::vector<double>* y) {
  const int n = static_cast<int>(cx.size());
  x->clear();
  y->clear();
  for (int i = 0; i < n; ++i) {
    const int i0 = (i + n - 1) % n, i1 = i, i2 = (i + 1) % n, i3 = (i + 2) % n;
    for (int k = 0; k < per_span; ++k) {
      const double t = static_cast<double>(k) / per_span, t2 = t * t, t3 = t2 * t;
      const double b0 = (1 - 3 * t + 3 * t2 - t3) / 6, b1 = (4 - 6 * t2 + 3 * t3) / 6;
      const double b2 = (1 + 3 * t + 3 * t2 - 3 * t3) / 6, b3 = t3 / 6;
      x->push_back(b0 * cx[i0] + b1 * cx[i1] + b2 * cx[i2] + b3 * cx[i3]);
      y->push_back(b0 * cy[i0] + b1 * cy[i1] + b2 * cy[i2] + b3 * cy[i3]);
    }
  }
}

/// Resamples a closed polyline at uniform arc length (about `spacing`).
void resample_closed(std::vector<double>& x, std::vector<double>& y, double spacing) {
  Eigen::Map<Eigen::VectorXd> ex(x.data(), static_cast<Eigen::Index>(x.size()));
  Eigen::Map<Eigen::VectorXd> ey(y.data(), static_cast<Eigen::Index>(y.size()));
  const Track t = Track::from_points(ex, ey).resampled(spacing);
  x.assign(t.x().data(), t.x().data() + t.size());
  y.assign(t.y().data(), t.y().data() + t.size());
}

std::vector<double> curvature_closed(const std::vector<double>& x, const std::vector<double>& y) {
  const int n = static_cast<int>(x.size());
  std::vector<double> k(static_cast<size_t>(n));
  for (int i = 0; i < n; ++i) {
    const int p = (i + n - 1) % n, q = (i + 1) % n;
    const double ax = x[i] - x[p], ay = y[i] - y[p], bx = x[q] - x[i], by = y[q] - y[i];
    const double cxx = x[q] - x[p], cyy = y[q] - y[p];
    const double den = std::hypot(ax, ay) * std::hypot(bx, by) * std::hypot(cxx, cyy);
    k[static_cast<size_t>(i)] = den > 0 ? 2.0 * (ax * by - ay * bx) / den : 0.0;
  }
  return k;
}

double signed_area(const std::vector<double>& x, const std::vector<double>& y) {
  double a = 0;
  const size_t n = x.size();
  for (size_t i = 0; i < n; ++i) a += x[i] * y[(i + 1) % n] - x[(i + 1) % n] * y[i];
  return 0.5 * a;
}

/// One random candidate circuit; returns false if it violates a constraint.
enum Reject { kLength, kNoTurns, kNoStraight, kNoNarrow, kTurnMix, kTooTight, kOutside, kOverlap, kNumReject };
const char* const kRejectNames[] = {"length", "no turns", "no straight", "no room for the narrow section",
                                    "turn mix", "too tight", "outside the hall", "corridors overlap"};

constexpr double kStraightKappa = 0.3;  // [1/m] |kappa| below this counts as straight
constexpr double kInnerEdgeRadius = 0.25;  // [m] min radius of the inner corridor edge (Infsaal3: ~0.15-0.3)

/// [m] centerline radius after curvature limiting: the narrowest corridor keeps kInnerEdgeRadius.
double min_radius(const TrackGeneratorOptions& o) { return std::max(0.95, 0.5 * o.narrow_width_m + kInnerEdgeRadius + 0.05); }

bool make_candidate(Rng& rng, const TrackGeneratorOptions& o, Candidate* out, int* reason) {
  const double W = o.width_m, H = o.height_m;
  const double cx0 = W / 2, cy0 = H / 2;
  const double reach = o.border_m + o.wall_thickness_m + o.width_max_m / 2 + 0.1;
  const double A = W / 2 - reach, B = H / 2 - reach;
  const int K = o.num_control_points;
  const double r_min = min_radius(o);
  // Control polygon: jittered angles, radii a random fraction of the rectangle's radius; some
  // points doubled (a doubled B-spline control point makes a sharp corner).
  std::vector<double> px, py;
  for (int k = 0; k < K; ++k) {
    const double th = kTwoPi * (k + rng.uniform(-0.3, 0.3)) / K;
    const double c = std::cos(th), s = std::sin(th);
    const double rr = std::min(A / std::max(std::abs(c), 1e-9), B / std::max(std::abs(s), 1e-9));
    const double f = rng.uniform() < 0.3 ? rng.uniform(0.2, 0.55) : rng.uniform(0.85, 1.2);
    const double r = rr * f;
    px.push_back(cx0 + r * c);
    py.push_back(cy0 + r * s);
    if (rng.uniform() < 0.5) {
      px.push_back(px.back());
      py.push_back(py.back());
    }
  }
  std::vector<double> x, y;
  bspline_closed(px, py, 400, &x, &y);
  const double h = 0.05;  // working spacing
  double l0 = 0;  // reject short (or degenerate, in small halls) curves before resampling
  for (size_t i = 0; i < x.size(); ++i) l0 += std::hypot(x[(i + 1) % x.size()] - x[i], y[(i + 1) % x.size()] - y[i]);
  if (l0 < 18.0) return *reason = kLength, false;
  resample_closed(x, y, h);
  if (signed_area(x, y) < 0) {  // same sense as the lab track: CCW in the world frame (see track.hpp)
    std::reverse(x.begin() + 1, x.end());
    std::reverse(y.begin() + 1, y.end());
  }
  // Curvature limiting: local Laplacian smoothing where the radius (over +-0.25 m) is below
  // r_min, so corners become sharp-but-drivable turns instead of rejections.
  for (int pass = 0; pass < 60; ++pass) {
    const int m = static_cast<int>(x.size());
    const auto k0 = curvature_closed(x, y);
    std::vector<char> mark(static_cast<size_t>(m), 0);
    bool any = false;
    for (int i = 0; i < m; ++i) {
      double a = 0;
      for (int o2 = -5; o2 <= 5; ++o2) a += k0[static_cast<size_t>(((i + o2) % m + m) % m)];
      if (std::abs(a / 11) > 1.0 / r_min) {
        any = true;
        for (int o2 = -12; o2 <= 12; ++o2) mark[static_cast<size_t>(((i + o2) % m + m) % m)] = 1;
      }
    }
    if (!any) break;
    for (int rep = 0; rep < 5; ++rep) {
      std::vector<double> nx(x), ny(y);
      for (int i = 0; i < m; ++i) {
        if (!mark[static_cast<size_t>(i)]) continue;
        const size_t p = static_cast<size_t>((i + m - 1) % m), q = static_cast<size_t>((i + 1) % m);
        nx[static_cast<size_t>(i)] = 0.5 * x[static_cast<size_t>(i)] + 0.25 * (x[p] + x[q]);
        ny[static_cast<size_t>(i)] = 0.5 * y[static_cast<size_t>(i)] + 0.25 * (y[p] + y[q]);
      }
      x.swap(nx);
      y.swap(ny);
    }
    resample_closed(x, y, h);
  }
  const int n = static_cast<int>(x.size());
  const double L = n * h;
  if (L < 18.0 || L > 40.0) return *reason = kLength, false;
  const auto kap = curvature_closed(x, y);
  // Smooth curvature over +-0.25 m for turn classification.
  std::vector<double> ks(static_cast<size_t>(n));
  for (int i = 0; i < n; ++i) {
    double a = 0;
    for (int o2 = -5; o2 <= 5; ++o2) a += kap[static_cast<size_t>(((i + o2) % n + n) % n)];
    ks[static_cast<size_t>(i)] = std::abs(a / 11);
  }
  // Width profile: smooth random Fourier series in [width_min, width_max].
  std::vector<double> w(static_cast<size_t>(n));
  {
    double ph[3], am[3];
    for (int m = 0; m < 3; ++m) {
      ph[m] = rng.uniform(0, kTwoPi);
      am[m] = rng.uniform(0.5, 1.0);
    }
    for (int i = 0; i < n; ++i) {
      double v = 0, norm = 0;
      for (int m = 0; m < 3; ++m) {
        v += am[m] * std::sin((m + 1) * kTwoPi * i / n + ph[m]);
        norm += am[m];
      }
      w[static_cast<size_t>(i)] = o.width_min_m + (o.width_max_m - o.width_min_m) * 0.5 * (1 + v / norm);
    }
  }
  // Straights (|kappa| < kStraightKappa): the longest one gets the start, the narrow section goes on
  // another one that is long enough (or the second half of the longest).
  std::vector<std::pair<int, int>> straights;  // (start index, length in points)
  {
    int first_bend = -1;
    for (int i = 0; i < n; ++i)
      if (ks[static_cast<size_t>(i)] >= kStraightKappa) {
        first_bend = i;
        break;
      }
    if (first_bend < 0) return *reason = kNoTurns, false;
    int run_start = -1;
    for (int k = 1; k <= n; ++k) {
      const int i = (first_bend + k) % n;
      const bool st = ks[static_cast<size_t>(i)] < kStraightKappa;
      if (st && run_start < 0) run_start = k;
      if ((!st || k == n) && run_start >= 0) {
        straights.emplace_back((first_bend + run_start) % n, k - run_start);
        run_start = -1;
      }
    }
  }
  std::sort(straights.begin(), straights.end(), [](auto a, auto b) { return a.second > b.second; });
  if (straights.empty() || straights[0].second * h < 1.5) return *reason = kNoStraight, false;
  const int nl = static_cast<int>(std::ceil(o.narrow_length_m / h));
  const int ramp = static_cast<int>(std::ceil(0.8 / h));
  // Narrow section: the window of nl + 2 ramps with the smallest peak curvature, away from the
  // start/finish straight (centre of the longest straight).
  const int start_idx = (straights[0].first + straights[0].second / 2) % n;
  int narrow_start = -1;
  {
    const int len = nl + 2 * ramp;
    double best = 1e18;
    for (int a = 0; a < n; ++a) {
      const int mid = (a + len / 2) % n;
      const int sep = std::min(std::abs(mid - start_idx), n - std::abs(mid - start_idx));
      if (sep * h < 0.5 * len * h + 1.5) continue;
      double peak = 0;
      for (int k = 0; k < len; ++k) peak = std::max(peak, ks[static_cast<size_t>((a + k) % n)]);
      if (peak < best) {
        best = peak;
        narrow_start = (a + ramp) % n;
      }
    }
    if (narrow_start < 0 || best > 0.6) return *reason = kNoNarrow, false;
  }
  for (int k = -ramp; k < nl + ramp; ++k) {
    const int i = ((narrow_start + k) % n + n) % n;
    double a = 1.0;  // 1 = fully narrow; cosine ramps of 0.8 m on both sides
    if (k < 0) a = 0.5 * (1 - std::cos(kPi * (k + ramp) / ramp));
    if (k >= nl) a = 0.5 * (1 + std::cos(kPi * (k - nl + 1) / ramp));
    w[static_cast<size_t>(i)] = (1 - a) * w[static_cast<size_t>(i)] + a * o.narrow_width_m;
  }
  // Turn classification: runs of |kappa| > 1/3 m; sharp if the peak radius < min radius + 0.35 m.
  int sharp = 0, sweeping = 0;
  {
    bool in = false;
    double peak = 0;
    const int s0 = straights[0].first;
    for (int k = 0; k <= n; ++k) {
      const int i = (s0 + k) % n;
      const double kv = ks[static_cast<size_t>(i)];
      if (kv > 1.0 / 3.0 && k < n) {
        in = true;
        peak = std::max(peak, kv);
      } else if (in) {
        (peak > 1.0 / (r_min + 0.35) ? sharp : sweeping) += 1;
        in = false;
        peak = 0;
      }
    }
  }
  if (sharp < 2 || sweeping < 2) return *reason = kTurnMix, false;
  // Drivable and non-degenerate corridor: the inner edge keeps a radius >= kInnerEdgeRadius, by
  // narrowing the corridor in tight turns (never below the narrow width).
  for (int i = 0; i < n; ++i) {
    const double r = 1.0 / std::max(ks[static_cast<size_t>(i)], 1e-9);
    if (r < 0.5 * o.narrow_width_m + kInnerEdgeRadius) return *reason = kTooTight, false;
    w[static_cast<size_t>(i)] = std::min(w[static_cast<size_t>(i)], 2.0 * (r - kInnerEdgeRadius));
  }
  // Slope limit |dw/ds| <= 0.25 by periodic min-passes (only ever narrows): steep width changes
  // would make the rasterised edge (nearest centerline point's width) differ from the nominal one.
  for (int sweep = 0; sweep < 3; ++sweep) {
    for (int k = 1; k <= n; ++k) {
      const size_t i = static_cast<size_t>(k % n), p = static_cast<size_t>(k - 1);
      w[i] = std::min(w[i], w[p] + 0.25 * h);
    }
    for (int k = n - 2; k >= -1; --k) {
      const size_t i = static_cast<size_t>((k + n) % n), q = static_cast<size_t>((k + 1 + n) % n);
      w[i] = std::min(w[i], w[q] + 0.25 * h);
    }
  }
  // Inside the hall.
  for (int i = 0; i < n; ++i) {
    const double m = w[static_cast<size_t>(i)] / 2 + o.wall_thickness_m + o.border_m;
    if (x[static_cast<size_t>(i)] < m || x[static_cast<size_t>(i)] > W - m || y[static_cast<size_t>(i)] < m ||
        y[static_cast<size_t>(i)] > H - m)
      return *reason = kOutside, false;
  }
  // Corridors of distant parts of the loop must not touch (room for two walls between them).
  for (int i = 0; i < n; ++i) {
    for (int j = i + 1; j < n; ++j) {
      const int arc = std::min(j - i, n - (j - i));
      const double wi = w[static_cast<size_t>(i)], wj = w[static_cast<size_t>(j)];
      if (arc * h < 1.5 * (wi + wj) + 0.5) continue;
      const double d = std::hypot(x[static_cast<size_t>(i)] - x[static_cast<size_t>(j)], y[static_cast<size_t>(i)] - y[static_cast<size_t>(j)]);
      if (d < (wi + wj) / 2 + 2 * o.wall_thickness_m + 0.15) return *reason = kOverlap, false;
    }
  }
  // Start/finish in the middle of the longest straight.
  std::rotate(x.begin(), x.begin() + start_idx, x.end());
  std::rotate(y.begin(), y.begin() + start_idx, y.end());
  std::rotate(w.begin(), w.begin() + start_idx, w.end());
  out->x = std::move(x);
  out->y = std::move(y);
  out->w = std::move(w);
  out->spacing = h;
  return true;
}

bool point_in_polygon(const std::vector<double>& x, const std::vector<double>& y, double px, double py) {
  bool in = false;
  const size_t n = x.size();
  for (size_t i = 0, j = n - 1; i < n; j = i++) {
    if ((y[i] > py) != (y[j] > py) && px < (x[j] - x[i]) * (py - y[i]) / (y[j] - y[i]) + x[i]) in = !in;
  }
  return in;
}

}  // namespace

GeneratedTrack generate_track(std::uint64_t seed, const TrackGeneratorOptions& o) {
  std::string err;
  if (!o.validate(&err)) F1OPE_THROW(ConfigError, "map.E801", err);
  Candidate c;
  int attempt = 0;
  bool ok = false;
  int rejects[kNumReject] = {};
  for (; attempt < o.max_attempts && !ok; ++attempt) {
    Rng rng(derive_seed(seed, static_cast<std::uint64_t>(attempt)));  // one stream per attempt
    int reason = 0;
    ok = make_candidate(rng, o, &c, &reason);
    if (!ok) ++rejects[reason];
  }
  if (!ok) {
    std::string why;
    for (int r = 0; r < kNumReject; ++r)
      if (rejects[r]) why += std::string(why.empty() ? "" : ", ") + kRejectNames[r] + " " + std::to_string(rejects[r]);
    F1OPE_THROW(EstimationError, "map.E802", "generate_track: no valid circuit for seed ", seed, " within ",
                o.max_attempts, " attempts (rejected: ", why, ")");
  }
  GeneratedTrack g;
  g.seed = seed;
  g.attempts = attempt;
  auto& geo = g.grid.geometry;
  geo.resolution = o.resolution;
  geo.width = static_cast<int>(std::lround(o.width_m / o.resolution));
  geo.height = static_cast<int>(std::lround(o.height_m / o.resolution));
  g.grid.cells.assign(static_cast<size_t>(geo.width) * geo.height, Occupancy::kUnknown);
  const int n = static_cast<int>(c.x.size());
  // Rasterise: distance of each cell centre to the centerline polyline vs the local half width.
#pragma omp parallel for schedule(static)
  for (int row = 0; row < geo.height; ++row) {
    for (int col = 0; col < geo.width; ++col) {
      double wx, wy;
      geo.cell_to_world(col, row, &wx, &wy);
      double best = 1e18, best_w = 0;
      for (int i = 0; i < n; ++i) {
        const int j = (i + 1) % n;
        const double dx = c.x[static_cast<size_t>(j)] - c.x[static_cast<size_t>(i)];
        const double dy = c.y[static_cast<size_t>(j)] - c.y[static_cast<size_t>(i)];
        double t = ((wx - c.x[static_cast<size_t>(i)]) * dx + (wy - c.y[static_cast<size_t>(i)]) * dy) / (dx * dx + dy * dy);
        t = std::clamp(t, 0.0, 1.0);
        const double ex = c.x[static_cast<size_t>(i)] + t * dx - wx, ey = c.y[static_cast<size_t>(i)] + t * dy - wy;
        const double d2 = ex * ex + ey * ey;
        if (d2 < best) {
          best = d2;
          best_w = (1 - t) * c.w[static_cast<size_t>(i)] + t * c.w[static_cast<size_t>(j)];
        }
      }
      const double d = std::sqrt(best);
      Occupancy v;
      if (d <= best_w / 2) v = Occupancy::kFree;
      else if (d <= best_w / 2 + o.wall_thickness_m) v = Occupancy::kOccupied;
      else v = point_in_polygon(c.x, c.y, wx, wy) ? Occupancy::kOccupied : Occupancy::kUnknown;
      g.grid.cells[static_cast<size_t>(geo.index(col, row))] = v;
    }
  }
  // Output centerline at the requested spacing with the true half widths.
  Eigen::VectorXd ex = Eigen::Map<const Eigen::VectorXd>(c.x.data(), n);
  Eigen::VectorXd ey = Eigen::Map<const Eigen::VectorXd>(c.y.data(), n);
  Eigen::VectorXd hw = Eigen::Map<const Eigen::VectorXd>(c.w.data(), n) / 2.0;
  g.track = Track::from_points(ex, ey, hw, hw).resampled(o.centerline_spacing_m);
  return g;
}

}  // namespace f1ope::map
