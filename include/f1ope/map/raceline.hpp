// A closed reference line with a speed profile (thesis §3.2.2): what Pure Pursuit follows.
// Points are ordered in the driving direction (the CSV order; counter-clockwise in the REP-103
// world frame on both the lab and the bundled track — the thesis plots use y down);
// the last point connects back to the first.
#pragma once

#include <Eigen/Core>
#include <string>

namespace f1ope::map {

struct Raceline {
  std::string name;     ///< "raceline1".."raceline8" or "centerline".
  Eigen::VectorXd x;    ///< [m] world x of each point.
  Eigen::VectorXd y;    ///< [m] world y.
  Eigen::VectorXd v;    ///< [m/s] speed profile at each point.
  Eigen::VectorXd heading;    ///< [rad] optional tangent heading (empty if unknown).
  Eigen::VectorXd curvature;  ///< [1/m] optional signed curvature (empty if unknown).
  Eigen::Index size() const { return x.size(); }
};

}  // namespace f1ope::map
