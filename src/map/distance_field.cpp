// Euclidean distance transform (OpenCV) of an occupancy grid, in metres.
#include "f1ope/map/distance_field.hpp"

#include <limits>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "f1ope/core/error.hpp"

namespace f1ope::map {

DistanceField compute_distance_field(const OccupancyGrid& grid) {
  const GridGeometry& geo = grid.geometry;
  if (geo.width <= 0 || geo.height <= 0 ||
      grid.cells.size() != static_cast<size_t>(geo.width) * static_cast<size_t>(geo.height))
    F1OPE_THROW(ConfigError, "map.E220", "distance field of ", grid.source.empty() ? "<grid>" : grid.source,
                ": grid is empty or has ", grid.cells.size(), " cells for ", geo.width, " x ", geo.height);
  // distanceTransform measures the distance to the nearest ZERO pixel: blocked cells -> 0.
  cv::Mat src(geo.height, geo.width, CV_8U);
  bool any_blocked = false;
  for (int r = 0; r < geo.height; ++r) {
    std::uint8_t* px = src.ptr<std::uint8_t>(r);
    for (int c = 0; c < geo.width; ++c) {
      const bool b = grid.at(c, r) != Occupancy::kFree;
      any_blocked |= b;
      px[c] = b ? 0 : 255;
    }
  }
  DistanceField df;
  df.geometry = geo;
  df.dist_m.assign(grid.cells.size(), std::numeric_limits<float>::infinity());
  if (!any_blocked) return df;
  cv::Mat dst;
  cv::distanceTransform(src, dst, cv::DIST_L2, cv::DIST_MASK_PRECISE, CV_32F);
  const float res = static_cast<float>(geo.resolution);
  for (int r = 0; r < geo.height; ++r) {
    const float* d = dst.ptr<float>(r);
    for (int c = 0; c < geo.width; ++c) df.dist_m[static_cast<size_t>(geo.index(c, r))] = d[c] * res;
  }
  return df;
}

}  // namespace f1ope::map
