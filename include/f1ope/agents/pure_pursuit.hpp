// Pure Pursuit (thesis §3.2.2, Eq. 3.7, Table 3.3; exact procedure thesis_code_differences.md §1.4) with
// the two dev-HEAD defects of the thesis code fixed (every sample uses its own lookahead point;
// given actions are honoured by the agent's log_prob). Stateless per sample:
//   1. i_c = argmin_i |p_i - (x, y)| over ALL raceline points (first index on ties);
//   2. candidates i_c, i_c + 1, ..., i_c + 199 (mod N); distances to the car with the last one
//      forced to 10 m; the target is the first candidate with distance > L (L = lookahead_m);
//   3. alpha = atan2 of the target in the car frame; delta* = atan(2 l_wb sin(alpha) / L),
//      l_wb = 0.3 m (L, not the actual point distance, as in Eq. 3.7);
//   4. v* = v[i_c] * speed_scale (speed of the CLOSEST point; not clipped here).
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

#include "f1ope/map/raceline.hpp"
#include "f1ope/sim/observation.hpp"

namespace f1ope::agents {

/// Pure Pursuit parameters (Table 3.3). Ranges validated by validate_agent_spec.
struct PurePursuitParams {
  std::string raceline = "raceline2";  ///< "raceline1".."raceline8" or "centerline"
  double speed_scale = 0.6;            ///< speed scaling coefficient, 0.3..1.0
  double lookahead_m = 1.0;            ///< L [m], 0.3..1.4 (Table 3.3 says 0.5..1.4; the eval set uses 0.3)
  double wheelbase_m = 0.3;            ///< l_wb [m]
  int lookahead_points = 200;          ///< candidates searched after the closest point
  double lookahead_sentinel_m = 10.0;  ///< distance forced on the last candidate
};

/// Exact nearest-point lookup on a raceline: a uniform grid with ring search. nearest() returns
/// exactly the index brute_force_nearest() returns (lexicographic minimum of (squared distance,
/// index)), for any query point, on or off the raceline. Squared distances use one fused
/// formula everywhere (fma(dx, dx, dy * dy)) so both agree bit for bit. Immutable, thread-safe.
class RacelineIndex {
 public:
  RacelineIndex() = default;
  /// Builds the grid over (x, y) (n >= 1 points). cell_m <= 0 picks a cell of ~20 point spacings.
  RacelineIndex(const Eigen::VectorXd& x, const Eigen::VectorXd& y, double cell_m = 0.0);

  /// Index of the nearest point (first on ties).
  Eigen::Index nearest(double qx, double qy) const;
  /// The same by scanning all points (reference).
  Eigen::Index brute_force_nearest(double qx, double qy) const;

  Eigen::Index size() const { return static_cast<Eigen::Index>(x_.size()); }
  double cell_size() const { return cell_; }
  /// Squared distance used for the argmin.
  static double squared_distance(double px, double py, double qx, double qy);

 private:
  std::vector<double> x_, y_;
  double cell_ = 1.0, ox_ = 0.0, oy_ = 0.0;
  long long w_ = 0, h_ = 0;
  std::vector<int> cell_start_;  ///< CSR: points of cell c are items_[cell_start_[c] .. cell_start_[c+1])
  std::vector<int> items_;
};

/// One Pure Pursuit decision.
struct PurePursuitTarget {
  double steer = 0.0;        ///< [rad] delta*
  double speed = 0.0;        ///< [m/s] v[i_c] * speed_scale
  Eigen::Index closest = 0;  ///< i_c
  Eigen::Index lookahead = 0;///< index of the lookahead point
  double alpha = 0.0;        ///< [rad] bearing of the lookahead point in the car frame
};

/// A Pure Pursuit controller bound to one raceline (copied; the controller owns its data).
class PurePursuit {
 public:
  /// Throws ConfigError (agents.E060) if the raceline is empty or x/y/v sizes differ.
  PurePursuit(const PurePursuitParams& params, const map::Raceline& raceline);

  /// Target for a pose (x, y [m], theta [rad], world frame).
  PurePursuitTarget target(double x, double y, double theta) const;
  /// Batch: poses from obs.x/y/theta -> targets N x 2 [steer rad, speed m/s] (OpenMP over rows).
  void targets(const sim::ObservationBatch& obs, sim::ActionsX* out) const;

  const PurePursuitParams& params() const { return params_; }
  const map::Raceline& raceline() const { return raceline_; }
  const RacelineIndex& index() const { return index_; }

 private:
  PurePursuitParams params_;
  map::Raceline raceline_;
  RacelineIndex index_;
};

}  // namespace f1ope::agents
