// Frames. The world frame is ROS REP-103: x forward/east, y left/north, yaw counter-clockwise,
// metres and radians. Map grids follow map_server: the YAML origin is the pose of the lower-left
// pixel; image row 0 is the TOP of the map, so grid row = height-1-floor(y_map/res).
// Lidar beam angles are in the car frame, 0 = straight ahead, positive to the left.
#pragma once

#include <Eigen/Core>

namespace f1ope {

/// A planar pose in the world frame: x [m], y [m], theta [rad].
struct Pose2 {
  double x = 0.0;
  double y = 0.0;
  double theta = 0.0;
};

/// N poses, one per row: (x [m], y [m], theta [rad]), row-major.
using PosesX = Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor>;
/// N poses in float32, one per row (x, y, theta).
using PosesXf = Eigen::Matrix<float, Eigen::Dynamic, 3, Eigen::RowMajor>;
/// N x beams ranges [m], row-major (one scan per row).
using RangesXf = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

}  // namespace f1ope
