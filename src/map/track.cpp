#include "f1ope/map/track.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "csv_util.hpp"
#include "f1ope/core/error.hpp"
#include "f1ope/core/math.hpp"

namespace f1ope::map {

namespace {
bool is_blocked_world(const DistanceField& dist, double x, double y) {
  int c, r;
  if (!dist.geometry.world_to_cell(x, y, &c, &r)) return true;
  return !(dist.at(c, r) > 0.0f);
}
}  // namespace

double wall_distance_along(const DistanceField& dist, double x, double y, double dx, double dy, double max_m) {
  const double n = std::hypot(dx, dy);
  if (!(n > 0.0) || dist.dist_m.empty()) return 0.0;
  dx /= n;
  dy /= n;
  const double res = dist.geometry.resolution;
  if (is_blocked_world(dist, x, y)) return 0.0;
  // Sphere tracing: the field holds centre-to-centre distances, so a step of d - 0.75 res never
  // jumps over a blocked cell; the boundary is then refined by bisection on the blocked test.
  double t_free = 0.0, t = 0.0;
  for (int it = 0; it < 100000; ++it) {
    const double px = x + t * dx, py = y + t * dy;
    if (is_blocked_world(dist, px, py)) break;
    t_free = t;
    if (t >= max_m) return max_m;
    double d = dist.at_world(px, py);
    if (!std::isfinite(d)) d = max_m;
    t = std::min(max_m, t + std::max(d - 0.75 * res, 0.25 * res));
  }
  double lo = t_free, hi = t;
  for (int it = 0; it < 30 && hi - lo > 1e-4; ++it) {
    const double mid = 0.5 * (lo + hi);
    (is_blocked_world(dist, x + mid * dx, y + mid * dy) ? hi : lo) = mid;
  }
  return 0.5 * (lo + hi);
}

Track Track::from_csv(const std::filesystem::path& csv, const DistanceField* dist_for_widths) {
  const auto t = detail::read_numeric_csv(csv, "map.E501", "map.E502");
  int cx = detail::find_column(t, {"x_m", "x"});
  int cy = detail::find_column(t, {"y_m", "y"});
  int cr = detail::find_column(t, {"w_tr_right_m", "w_right_m", "w_right"});
  int cl = detail::find_column(t, {"w_tr_left_m", "w_left_m", "w_left"});
  if (cx < 0) cx = 0;
  if (cy < 0) cy = 1;
  if (t.header.empty()) {
    cr = 2;
    cl = 3;
  }
  const int n = static_cast<int>(t.rows.size());
  Eigen::VectorXd x(n), y(n), wr = Eigen::VectorXd::Zero(n), wl = Eigen::VectorXd::Zero(n);
  for (int i = 0; i < n; ++i) {
    const auto& row = t.rows[static_cast<size_t>(i)];
    const int need = std::max(cx, cy) + 1;
    if (static_cast<int>(row.size()) < need)
      F1OPE_THROW(IoError, "map.E503", "centerline CSV ", csv.string(), " line ", t.line_numbers[static_cast<size_t>(i)],
                  ": expected at least ", need, " columns (x_m, y_m), got ", row.size());
    x[i] = row[static_cast<size_t>(cx)];
    y[i] = row[static_cast<size_t>(cy)];
    if (cr >= 0 && cr < static_cast<int>(row.size())) wr[i] = row[static_cast<size_t>(cr)];
    if (cl >= 0 && cl < static_cast<int>(row.size())) wl[i] = row[static_cast<size_t>(cl)];
    if (!std::isfinite(x[i]) || !std::isfinite(y[i]) || !std::isfinite(wr[i]) || !std::isfinite(wl[i]))
      F1OPE_THROW(IoError, "map.E504", "centerline CSV ", csv.string(), " line ", t.line_numbers[static_cast<size_t>(i)],
                  ": non-finite value");
    if (wr[i] < 0.0 || wl[i] < 0.0)
      F1OPE_THROW(ConfigError, "map.E505", "centerline CSV ", csv.string(), " line ", t.line_numbers[static_cast<size_t>(i)],
                  ": negative track width");
  }
  Track tr;
  try {
    tr = from_points(std::move(x), std::move(y), std::move(wr), std::move(wl), dist_for_widths);
  } catch (const ConfigError& e) {
    F1OPE_THROW(ConfigError, "map.E506", "centerline CSV ", csv.string(), ": ", e.what());
  }
  tr.source_ = csv;
  return tr;
}

Track Track::from_points(Eigen::VectorXd x, Eigen::VectorXd y, Eigen::VectorXd width_right, Eigen::VectorXd width_left,
                         const DistanceField* dist_for_widths) {
  F1OPE_CHECK_SIZE("Track::from_points y", y.size(), x.size());
  if (width_right.size() == 0) width_right = Eigen::VectorXd::Zero(x.size());
  if (width_left.size() == 0) width_left = Eigen::VectorXd::Zero(x.size());
  F1OPE_CHECK_SIZE("Track::from_points width_right", width_right.size(), x.size());
  F1OPE_CHECK_SIZE("Track::from_points width_left", width_left.size(), x.size());
  // Drop consecutive duplicates and a duplicated closing point.
  std::vector<int> keep;
  for (int i = 0; i < x.size(); ++i) {
    if (!std::isfinite(x[i]) || !std::isfinite(y[i]))
      F1OPE_THROW(ConfigError, "map.E507", "track point ", i, " is not finite");
    if (!keep.empty() && std::hypot(x[i] - x[keep.back()], y[i] - y[keep.back()]) < 1e-9) continue;
    keep.push_back(i);
  }
  while (keep.size() > 1 && std::hypot(x[keep.back()] - x[keep.front()], y[keep.back()] - y[keep.front()]) < 1e-9)
    keep.pop_back();
  if (keep.size() < 3)
    F1OPE_THROW(ConfigError, "map.E508", "a track needs at least 3 distinct points, got ", keep.size());
  Track t;
  const int n = static_cast<int>(keep.size());
  t.x_.resize(n);
  t.y_.resize(n);
  t.w_left_.resize(n);
  t.w_right_.resize(n);
  for (int i = 0; i < n; ++i) {
    t.x_[i] = x[keep[static_cast<size_t>(i)]];
    t.y_[i] = y[keep[static_cast<size_t>(i)]];
    t.w_right_[i] = width_right[keep[static_cast<size_t>(i)]];
    t.w_left_[i] = width_left[keep[static_cast<size_t>(i)]];
  }
  t.finalize(dist_for_widths);
  return t;
}

void Track::finalize(const DistanceField* dist) {
  const int n = size();
  seg_dx_.resize(n);
  seg_dy_.resize(n);
  seg_len_.resize(n);
  seg_inv_len2_.resize(n);
  s_.resize(n);
  double acc = 0.0;
  for (int i = 0; i < n; ++i) {
    const int j = (i + 1) % n;
    seg_dx_[i] = x_[j] - x_[i];
    seg_dy_[i] = y_[j] - y_[i];
    seg_len_[i] = std::hypot(seg_dx_[i], seg_dy_[i]);
    seg_inv_len2_[i] = 1.0 / (seg_dx_[i] * seg_dx_[i] + seg_dy_[i] * seg_dy_[i]);
    s_[i] = acc;
    acc += seg_len_[i];
  }
  length_ = acc;
  if (!(length_ > 0.0)) F1OPE_THROW(ConfigError, "map.E509", "track has zero length");
  build_buckets();
  if (dist) {
    for (int i = 0; i < n; ++i) {
      if (w_left_[i] > 0.0 && w_right_[i] > 0.0) continue;
      // Normal from the mean direction of the two adjacent segments.
      const int p = (i + n - 1) % n;
      double tx = seg_dx_[i] / seg_len_[i] + seg_dx_[p] / seg_len_[p];
      double ty = seg_dy_[i] / seg_len_[i] + seg_dy_[p] / seg_len_[p];
      if (std::hypot(tx, ty) < 1e-12) {
        tx = seg_dx_[i];
        ty = seg_dy_[i];
      }
      if (!(w_left_[i] > 0.0)) w_left_[i] = wall_distance_along(*dist, x_[i], y_[i], -ty, tx);
      if (!(w_right_[i] > 0.0)) w_right_[i] = wall_distance_along(*dist, x_[i], y_[i], ty, -tx);
    }
  }
}

bool Track::has_widths() const {
  return size() > 0 && (w_left_.array() > 0.0).all() && (w_right_.array() > 0.0).all();
}

TrackProjection Track::project_segment(double px, double py, int i) const {
  TrackProjection p;
  p.segment = i;
  const double t = std::clamp(((px - x_[i]) * seg_dx_[i] + (py - y_[i]) * seg_dy_[i]) * seg_inv_len2_[i], 0.0, 1.0);
  p.t = t;
  p.distance_m = std::hypot(px - (x_[i] + t * seg_dx_[i]), py - (y_[i] + t * seg_dy_[i]));
  return p;
}

namespace {
/// Squared distance point -> segment i and the foot parameter (hot loop of the projections).
inline double seg_dist2(const double* x, const double* y, const double* dx, const double* dy, const double* il2,
                        double px, double py, int i, double* t_out) {
  const double ex = px - x[i], ey = py - y[i];
  const double t = std::clamp((ex * dx[i] + ey * dy[i]) * il2[i], 0.0, 1.0);
  const double fx = ex - t * dx[i], fy = ey - t * dy[i];
  *t_out = t;
  return fx * fx + fy * fy;
}
}  // namespace

void Track::build_buckets() {
  const int n = size();
  // Plain loops (Eigen's vectorised min/max redux trips GCC 12's -Wmaybe-uninitialized on AVX-512).
  double x0 = x_[0], x1 = x_[0], y0 = y_[0], y1 = y_[0];
  for (int i = 1; i < n; ++i) {
    x0 = std::min(x0, x_[i]);
    x1 = std::max(x1, x_[i]);
    y0 = std::min(y0, y_[i]);
    y1 = std::max(y1, y_[i]);
  }
  // ~4 segments per bucket on average, buckets not smaller than 5 cm; at most ~64k buckets.
  const double area = std::max((x1 - x0) * (y1 - y0), 1e-6);
  double b = std::max(0.05, std::sqrt(area * 4.0 / std::max(n, 1)));
  b = std::max(b, std::sqrt(area / 65536.0));
  bucket_size_ = b;
  bucket_x0_ = x0;
  bucket_y0_ = y0;
  bucket_nx_ = std::max(1, static_cast<int>(std::floor((x1 - x0) / b)) + 1);
  bucket_ny_ = std::max(1, static_cast<int>(std::floor((y1 - y0) / b)) + 1);
  const size_t nb = static_cast<size_t>(bucket_nx_) * static_cast<size_t>(bucket_ny_);
  std::vector<std::vector<int>> lists(nb);
  for (int i = 0; i < n; ++i) {
    const int j = (i + 1) % n;
    const int bx0 = static_cast<int>((std::min(x_[i], x_[j]) - x0) / b), bx1 = static_cast<int>((std::max(x_[i], x_[j]) - x0) / b);
    const int by0 = static_cast<int>((std::min(y_[i], y_[j]) - y0) / b), by1 = static_cast<int>((std::max(y_[i], y_[j]) - y0) / b);
    for (int by = std::max(by0, 0); by <= std::min(by1, bucket_ny_ - 1); ++by)
      for (int bx = std::max(bx0, 0); bx <= std::min(bx1, bucket_nx_ - 1); ++bx)
        lists[static_cast<size_t>(by) * bucket_nx_ + bx].push_back(i);
  }
  bucket_start_.assign(nb + 1, 0);
  bucket_items_.clear();
  for (size_t k = 0; k < nb; ++k) {
    bucket_start_[k] = static_cast<int>(bucket_items_.size());
    bucket_items_.insert(bucket_items_.end(), lists[k].begin(), lists[k].end());
  }
  bucket_start_[nb] = static_cast<int>(bucket_items_.size());
}

TrackProjection Track::finish(TrackProjection p, double px, double py) const {
  const int i = p.segment;
  double s = s_[i] + p.t * seg_len_[i];
  if (s >= length_) s -= length_;
  p.s_m = s;
  p.progress = s / length_;
  if (p.progress >= 1.0) p.progress = 0.0;
  // Signed by the cross product of the segment direction and the offset: + = left.
  const double cross = seg_dx_[i] * (py - y_[i]) - seg_dy_[i] * (px - x_[i]);
  p.lateral_m = cross >= 0.0 ? p.distance_m : -p.distance_m;
  return p;
}

TrackProjection Track::project(double x, double y) const {
  const int n = size();
  if (n == 0) F1OPE_THROW(ConfigError, "map.E510", "projection onto an empty track");
  const double* X = x_.data(); const double* Y = y_.data();
  const double* DX = seg_dx_.data(); const double* DY = seg_dy_.data(); const double* IL = seg_inv_len2_.data();
  double best = std::numeric_limits<double>::infinity(), best_t = 0.0;
  int best_i = -1;
  auto consider = [&](int i) {
    double t;
    const double d2 = seg_dist2(X, Y, DX, DY, IL, x, y, i, &t);
    if (d2 < best || (d2 == best && i < best_i)) {
      best = d2;
      best_i = i;
      best_t = t;
    }
  };
  // Bucket of the point, clamped to the grid. After rings 0..r are searched, every unvisited
  // segment lies entirely in buckets at Chebyshev distance >= r + 1, i.e. >= r * b away from
  // the point (also when the point is outside the grid), so the search stops once the best
  // distance is below r * b (strictly, so ties still resolve to the lowest index).
  const int cx = std::clamp(static_cast<int>(std::floor((x - bucket_x0_) / bucket_size_)), 0, bucket_nx_ - 1);
  const int cy = std::clamp(static_cast<int>(std::floor((y - bucket_y0_) / bucket_size_)), 0, bucket_ny_ - 1);
  const int max_ring = std::max(bucket_nx_, bucket_ny_);
  for (int r = 0; r <= max_ring; ++r) {
    for (int by = cy - r; by <= cy + r; ++by) {
      if (by < 0 || by >= bucket_ny_) continue;
      const bool edge_row = (by == cy - r || by == cy + r);
      const int step = (edge_row || r == 0) ? 1 : 2 * r;  // inner rows: only the two edge columns
      for (int bx = cx - r; bx <= cx + r; bx += step) {
        if (bx < 0 || bx >= bucket_nx_) continue;
        const size_t k = static_cast<size_t>(by) * bucket_nx_ + bx;
        for (int q = bucket_start_[k]; q < bucket_start_[k + 1]; ++q) consider(bucket_items_[static_cast<size_t>(q)]);
      }
    }
    if (best_i >= 0 && std::sqrt(best) < r * bucket_size_) break;
  }
  TrackProjection p;
  p.segment = best_i;
  p.t = best_t;
  p.distance_m = std::sqrt(best);
  return finish(p, x, y);
}

TrackProjection Track::project(double x, double y, int hint_segment, int window) const {
  const int n = size();
  if (n == 0) F1OPE_THROW(ConfigError, "map.E510", "projection onto an empty track");
  const int w = std::clamp(window, 0, n - 1);
  int start = hint_segment % n;
  if (start < 0) start += n;
  const double* X = x_.data(); const double* Y = y_.data();
  const double* DX = seg_dx_.data(); const double* DY = seg_dy_.data(); const double* IL = seg_inv_len2_.data();
  double best = std::numeric_limits<double>::infinity(), best_t = 0.0;
  int best_i = start;
  for (int k = 0; k <= w; ++k) {
    int i = start + k;
    if (i >= n) i -= n;
    double t;
    const double d2 = seg_dist2(X, Y, DX, DY, IL, x, y, i, &t);
    if (d2 < best) {
      best = d2;
      best_i = i;
      best_t = t;
    }
  }
  TrackProjection p;
  p.segment = best_i;
  p.t = best_t;
  p.distance_m = std::sqrt(best);
  return finish(p, x, y);
}

Eigen::VectorXd Track::progress(
    const Eigen::Ref<const Eigen::Matrix<double, Eigen::Dynamic, 2, Eigen::RowMajor>>& xy) const {
  Eigen::VectorXd out(xy.rows());
  const Eigen::Index n = xy.rows();
#pragma omp parallel for schedule(static) if (n > 256)
  for (Eigen::Index k = 0; k < n; ++k) out[k] = project(xy(k, 0), xy(k, 1)).progress;
  return out;
}

Pose2 Track::pose_at_s(double s) const {
  s = std::fmod(s, length_);
  if (s < 0) s += length_;
  const int n = size();
  // Last point with s_[i] <= s.
  int i = static_cast<int>(std::upper_bound(s_.data(), s_.data() + n, s) - s_.data()) - 1;
  i = std::clamp(i, 0, n - 1);
  const double t = std::clamp((s - s_[i]) / seg_len_[i], 0.0, 1.0);
  return Pose2{x_[i] + t * seg_dx_[i], y_[i] + t * seg_dy_[i], std::atan2(seg_dy_[i], seg_dx_[i])};
}

Pose2 Track::pose_at(double progress) const { return pose_at_s(progress * length_); }

namespace {
double interp_width(const Track& t, const Eigen::VectorXd& w, double progress) {
  const int n = t.size();
  double s = std::fmod(progress, 1.0);
  if (s < 0) s += 1.0;
  s *= t.length();
  int i = static_cast<int>(std::upper_bound(t.s().data(), t.s().data() + n, s) - t.s().data()) - 1;
  i = std::clamp(i, 0, n - 1);
  const int j = (i + 1) % n;
  const double seg = (j == 0 ? t.length() : t.s()[j]) - t.s()[i];
  const double a = seg > 0 ? std::clamp((s - t.s()[i]) / seg, 0.0, 1.0) : 0.0;
  return (1 - a) * w[i] + a * w[j];
}
}  // namespace

double Track::width_left_at(double progress) const { return interp_width(*this, w_left_, progress); }
double Track::width_right_at(double progress) const { return interp_width(*this, w_right_, progress); }

std::vector<Pose2> Track::start_points(int n) const {
  if (n < 1) F1OPE_THROW(ConfigError, "map.E511", "number of start points must be >= 1, got ", n);
  std::vector<Pose2> out;
  out.reserve(static_cast<size_t>(n));
  for (int k = 0; k < n; ++k) out.push_back(pose_at(static_cast<double>(k) / n));  // §3.3
  return out;
}

double Track::signed_area() const {
  double a = 0.0;
  const int n = size();
  for (int i = 0; i < n; ++i) {
    const int j = (i + 1) % n;
    a += x_[i] * y_[j] - x_[j] * y_[i];
  }
  return 0.5 * a;
}

Track Track::reversed() const {
  const int n = size();
  Eigen::VectorXd x(n), y(n), wl(n), wr(n);
  for (int k = 0; k < n; ++k) {
    const int i = (n - k) % n;  // keeps point 0 as the start
    x[k] = x_[i];
    y[k] = y_[i];
    wl[k] = w_right_[i];
    wr[k] = w_left_[i];
  }
  Track t = from_points(x, y, wr, wl, nullptr);
  t.source_ = source_;
  return t;
}

Track Track::resampled(double spacing_m) const {
  if (!(spacing_m > 0.0)) F1OPE_THROW(ConfigError, "map.E512", "resampling spacing must be > 0, got ", spacing_m);
  const int m = std::max(3, static_cast<int>(std::lround(length_ / spacing_m)));
  Eigen::VectorXd x(m), y(m), wl(m), wr(m);
  for (int k = 0; k < m; ++k) {
    const double p = static_cast<double>(k) / m;
    const Pose2 q = pose_at(p);
    x[k] = q.x;
    y[k] = q.y;
    wl[k] = width_left_at(p);
    wr[k] = width_right_at(p);
  }
  Track t = from_points(x, y, wr, wl, nullptr);
  t.source_ = source_;
  return t;
}

}  // namespace f1ope::map
