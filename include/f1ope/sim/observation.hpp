// The observation dictionary of Table 3.1 (thesis §3.1.2), batched: one row per sample.
// This is what agents read, what the dataset stores per transition and what rollouts produce.
#pragma once

#include <Eigen/Core>

namespace f1ope::sim {

constexpr int kNumRays = 54;            ///< Normalised rays kept from the 1080-beam scan.
constexpr double kRayRangeMax = 10.0;   ///< [m] clip and normalisation range of the rays.
constexpr double kInitialPrevSteer = 0.0;  ///< [rad] previous steering target at t = 0.
constexpr double kInitialPrevSpeed = 0.5;  ///< [m/s] previous speed target at t = 0.

/// N x 54 normalised scans (range / 10 m clipped to [0, 1]); ray k at angle (5k - 135) deg.
using ScansXf = Eigen::Matrix<float, Eigen::Dynamic, kNumRays, Eigen::RowMajor>;

/// A batch of N observations (Table 3.1). All vectors have length N.
struct ObservationBatch {
  ScansXf scans;              ///< N x 54 normalised lidar rays.
  Eigen::VectorXd x;          ///< [m] pose x (world frame).
  Eigen::VectorXd y;          ///< [m] pose y.
  Eigen::VectorXd theta;      ///< [rad] heading in [0, 2pi).
  Eigen::VectorXd vx;         ///< [m/s] linear velocity x (car frame).
  Eigen::VectorXd vy;         ///< [m/s] linear velocity y (car frame).
  Eigen::VectorXd omega;      ///< [rad/s] angular velocity z.
  Eigen::VectorXd prev_steer; ///< [rad] previous absolute steering target.
  Eigen::VectorXd prev_speed; ///< [m/s] previous absolute speed target.
  Eigen::VectorXi timestep;   ///< step index t (0..250).

  Eigen::Index size() const { return x.size(); }
  /// Allocates all fields for n samples (values uninitialised).
  void resize(Eigen::Index n) {
    scans.resize(n, kNumRays);
    x.resize(n); y.resize(n); theta.resize(n); vx.resize(n); vy.resize(n); omega.resize(n);
    prev_steer.resize(n); prev_speed.resize(n); timestep.resize(n);
  }
  /// Copies row i of src into row j of this batch (every field).
  void set_row(Eigen::Index j, const ObservationBatch& src, Eigen::Index i) {
    scans.row(j) = src.scans.row(i);
    x[j] = src.x[i]; y[j] = src.y[i]; theta[j] = src.theta[i]; vx[j] = src.vx[i]; vy[j] = src.vy[i];
    omega[j] = src.omega[i]; prev_steer[j] = src.prev_steer[i]; prev_speed[j] = src.prev_speed[i];
    timestep[j] = src.timestep[i];
  }
  /// The rows `rows` of this batch, in that order (Eigen indexed views).
  template <typename Rows>
  ObservationBatch select_rows(const Rows& rows) const {
    ObservationBatch o;
    o.scans = scans(rows, Eigen::all);
    o.x = x(rows); o.y = y(rows); o.theta = theta(rows); o.vx = vx(rows); o.vy = vy(rows);
    o.omega = omega(rows); o.prev_steer = prev_steer(rows); o.prev_speed = prev_speed(rows);
    o.timestep = timestep(rows);
    return o;
  }
};

/// N x 2 actions, columns [steer, speed]: delta actions (rad, m/s) or absolute targets.
using ActionsX = Eigen::Matrix<double, Eigen::Dynamic, 2, Eigen::RowMajor>;

}  // namespace f1ope::sim
