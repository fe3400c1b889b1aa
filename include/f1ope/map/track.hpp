// Closed centerline of a race track with arc-length parameterisation, progress and signed lateral
// offset (thesis §3.3 starting points, §4.5 progress reward; thesis_code_differences.md §4.1).
//
// Points are ordered in the driving direction. Orientation note: the lab track's CSV (and the
// thesis' raceline files, whose TUM headings follow the point order) runs COUNTER-clockwise in the
// REP-103 world frame (y up, as `map render` draws it); the thesis' "clockwise" describes its
// y-down plots. The generated bundled track has the same sense as the lab track. The polyline is
// closed: segment i joins point i and point (i+1) mod N, so there are N segments and
// the last one is the closing segment. s[i] is the arc length at point i (s[0] = 0), length() the
// full lap including the closing segment, progress = s / length() in [0, 1).
#pragma once

#include <Eigen/Core>
#include <cmath>
#include <filesystem>
#include <string>
#include <vector>

#include "f1ope/core/frames.hpp"
#include "f1ope/map/occupancy_grid.hpp"

namespace f1ope::map {

/// Result of projecting a world point onto the centerline.
struct TrackProjection {
  double s_m = 0.0;        ///< [m] arc length of the foot point, in [0, length())
  double progress = 0.0;   ///< s_m / length(), in [0, 1)
  double lateral_m = 0.0;  ///< [m] signed offset of the point, + = left of the driving direction
  int segment = 0;         ///< index of the segment holding the foot point (0..N-1)
  double t = 0.0;          ///< position of the foot point on the segment, in [0, 1]
  double distance_m = 0.0; ///< [m] unsigned distance point -> foot point
};

class Track {
 public:
  Track() = default;

  /// Loads a centerline CSV: columns x_m, y_m[, w_tr_right_m, w_tr_left_m]; lines starting with
  /// '#' are comments; ',' or ';' separated; a header line of non-numeric names is skipped; extra
  /// columns are ignored. A duplicated closing point (last == first) is dropped. Widths that are
  /// missing or zero are inferred from `dist_for_widths` (distance to the wall along the normal)
  /// when given. Throws IoError (unreadable file, bad number) or ConfigError (< 3 points,
  /// zero-length track).
  static Track from_csv(const std::filesystem::path& csv, const DistanceField* dist_for_widths = nullptr);

  /// Builds a track from points in the driving direction. width_right/width_left may be empty
  /// (unknown) or of the same size as x; missing/zero widths are inferred from dist_for_widths
  /// when given. Throws ShapeError (size mismatch) or ConfigError (< 3 points, zero length).
  static Track from_points(Eigen::VectorXd x, Eigen::VectorXd y, Eigen::VectorXd width_right = {},
                           Eigen::VectorXd width_left = {}, const DistanceField* dist_for_widths = nullptr);

  /// Number of points (= number of segments, the polyline is closed).
  int size() const { return static_cast<int>(x_.size()); }
  /// Lap length [m] including the closing segment.
  double length() const { return length_; }

  /// Projection onto the globally nearest segment (ties: lowest index). Uses a uniform bucket grid
  /// over the segments (exact: rings are searched until no closer segment can exist), so it costs
  /// O(segments near the point) instead of O(N).
  TrackProjection project(double x, double y) const;
  /// Projection searching only segments hint, hint+1, ..., hint+window (mod N), the forward
  /// window of the thesis code (thesis_code_differences.md §4.1: window 200 on a 0.1 m resampled line).
  /// window >= N - 1 searches all segments.
  TrackProjection project(double x, double y, int hint_segment, int window) const;
  /// Progress of a point in [0, 1) (global projection).
  double progress(double x, double y) const { return project(x, y).progress; }
  /// Batch progress of N points (row-major N x 2 world x, y [m]) -> N values in [0, 1).
  Eigen::VectorXd progress(const Eigen::Ref<const Eigen::Matrix<double, Eigen::Dynamic, 2, Eigen::RowMajor>>& xy) const;

  /// Point on the centerline at a progress (any real value, wrapped into [0, 1)) with the heading
  /// of the driving direction (segment direction) [rad, REP-103, in (-pi, pi]].
  Pose2 pose_at(double progress) const;
  /// Point at arc length s [m] (wrapped).
  Pose2 pose_at_s(double s_m) const;
  /// Left/right width [m] at a progress (linear interpolation between points).
  double width_left_at(double progress) const;
  double width_right_at(double progress) const;

  /// n start poses evenly spaced along the centerline (thesis §3.3): pose k at progress k/n,
  /// start 0 at progress 0, heading along the driving direction. Throws ConfigError if n < 1.
  std::vector<Pose2> start_points(int n = 10) const;

  /// Signed enclosed area [m^2] by the shoelace formula in the world frame: > 0 for a loop that
  /// runs counter-clockwise with y up (the lab track and the bundled track).
  double signed_area() const;
  /// Clockwise in the REP-103 world frame (y up). False for the lab and the bundled track.
  bool clockwise() const { return signed_area() < 0.0; }

  /// The same track with points in the opposite order (driving direction reversed).
  Track reversed() const;
  /// The same track resampled at (about) uniform arc-length spacing [m] by linear interpolation
  /// (widths interpolated too). spacing_m > 0 else ConfigError.
  Track resampled(double spacing_m) const;

  const Eigen::VectorXd& x() const { return x_; }
  const Eigen::VectorXd& y() const { return y_; }
  /// [m] arc length at each point, s()[0] = 0.
  const Eigen::VectorXd& s() const { return s_; }
  /// [m] widths to the left/right boundary at each point (0 when unknown).
  const Eigen::VectorXd& width_left() const { return w_left_; }
  const Eigen::VectorXd& width_right() const { return w_right_; }
  /// True if every point has positive left and right widths.
  bool has_widths() const;
  /// CSV it was loaded from (empty if built from points).
  const std::filesystem::path& source() const { return source_; }

 private:
  void finalize(const DistanceField* dist_for_widths);
  void build_buckets();
  TrackProjection project_segment(double px, double py, int i) const;
  TrackProjection finish(TrackProjection p, double px, double py) const;

  Eigen::VectorXd x_, y_, s_, w_left_, w_right_;
  Eigen::VectorXd seg_dx_, seg_dy_, seg_len_, seg_inv_len2_;
  // Bucket grid over segment bounding boxes: bucket (bx, by) holds
  // bucket_items_[bucket_start_[k] .. bucket_start_[k+1]) with k = by * bucket_nx_ + bx.
  double bucket_x0_ = 0, bucket_y0_ = 0, bucket_size_ = 1;
  int bucket_nx_ = 0, bucket_ny_ = 0;
  std::vector<int> bucket_start_, bucket_items_;
  double length_ = 0.0;
  std::filesystem::path source_;
};

/// Sequential progress along one trajectory, as the thesis code computes it (thesis_code_differences.md
/// §4.1): reset() projects onto the globally nearest segment, update() searches only the forward
/// window of segments starting at the previous one (there: 200 segments of 0.1 m = 20 m), so a
/// car never jumps to a nearby other part of the track. The window is given in metres and
/// converted with the mean segment length. Holds a pointer: the track must outlive the tracker.
class ProgressTracker {
 public:
  explicit ProgressTracker(const Track& track, double window_m = 20.0)
      : track_(&track),
        window_(static_cast<int>(std::ceil(window_m / (track.length() / track.size()) - 1e-9))) {}
  /// Global projection; starts a new trajectory.
  TrackProjection reset(double x, double y) { return last_ = track_->project(x, y); }
  /// Forward-window projection from the previous segment (reset() first).
  TrackProjection update(double x, double y) { return last_ = track_->project(x, y, last_.segment, window_); }
  const TrackProjection& last() const { return last_; }
  int window_segments() const { return window_; }

 private:
  const Track* track_;
  int window_;
  TrackProjection last_;
};

/// Distance [m] from (x, y) to the nearest wall along the unit direction (dx, dy), by sphere
/// tracing on the distance field, capped at max_m. Used to infer track widths.
double wall_distance_along(const DistanceField& dist, double x, double y, double dx, double dy, double max_m = 10.0);

}  // namespace f1ope::map
