// Euclidean distance transform of an occupancy grid (OpenCV distanceTransform, DIST_L2,
// DIST_MASK_PRECISE: exact EDT between cell centres).
#pragma once

#include "f1ope/map/occupancy_grid.hpp"

namespace f1ope::map {

/// Distance [m] from each cell centre to the centre of the nearest blocked (occupied or unknown)
/// cell; 0 in blocked cells. Cells outside the grid are NOT treated as obstacles here (the map
/// border is not a wall); callers that need "off-map = blocked" handle it themselves (the ray
/// marcher does). A grid without any blocked cell gets +infinity everywhere. Same geometry and
/// storage (row 0 = bottom) as the grid. Throws ConfigError for an empty grid or a cell count
/// that does not match the geometry.
DistanceField compute_distance_field(const OccupancyGrid& grid);

}  // namespace f1ope::map
