// Loading and saving ROS map_server maps (YAML + PGM/PNG image).
//
// YAML keys (map_server): `image` (path relative to the YAML), `resolution` [m/cell],
// `origin: [x, y, yaw]` (pose of the lower-left pixel), `negate` (0/1 or bool),
// `occupied_thresh`, `free_thresh` in [0, 1] with free < occupied, optional `mode`
// (trinary | scale | raw; default trinary).
// Occupancy per pixel value v in [0, 255]: p = (255 - v) / 255 (p = v / 255 when negate);
// p > occupied_thresh -> occupied, p < free_thresh -> free, otherwise unknown. In `scale` mode the
// same thresholds decide free/occupied (the in-between probability has no trinary cell type, so it
// is unknown); in `raw` mode v itself is the occupancy value (0 free, 100 occupied, else unknown;
// negate ignored). Image row 0 is the top of the map; the grid stores row 0 at the bottom, so the
// image is flipped once here (see occupancy_grid.hpp).
//
// Errors: IoError map.E1xx (files), ConfigError map.E2xx (YAML content); each message names the
// file and the problem.
#pragma once

#include <filesystem>
#include <string>

#include "f1ope/map/occupancy_grid.hpp"

namespace f1ope::map {

/// The YAML content of a map_server map, as read (image_path resolved relative to the YAML).
struct MapMetadata {
  std::filesystem::path yaml_path;
  std::filesystem::path image_path;
  double resolution = 0.05;             ///< [m/cell]
  double origin[3] = {0.0, 0.0, 0.0};   ///< x [m], y [m], yaw [rad] of the lower-left pixel
  bool negate = false;
  double occupied_thresh = 0.65;
  double free_thresh = 0.196;
  std::string mode = "trinary";         ///< trinary | scale | raw
};

/// Reads and validates only the YAML (no image). Throws IoError / ConfigError.
MapMetadata load_map_metadata(const std::filesystem::path& yaml);

/// Loads a map YAML and its image into an occupancy grid (row 0 = bottom). Optionally returns
/// the parsed metadata. Throws IoError (missing/unreadable YAML or image, empty image) or
/// ConfigError (missing key, bad resolution/thresholds/origin/mode).
OccupancyGrid load_occupancy_grid(const std::filesystem::path& yaml, MapMetadata* meta = nullptr);

/// Writes `grid` as a trinary PGM (free 254, occupied 0, unknown 205, image row 0 = top) named
/// `image_name` next to `yaml`, and the YAML (resolution, origin incl. yaw, negate 0,
/// occupied_thresh 0.65, free_thresh 0.196, mode trinary). Both files are written atomically;
/// loading the result reproduces the grid exactly. Throws IoError / ConfigError (empty grid).
void save_occupancy_grid(const std::filesystem::path& yaml, const OccupancyGrid& grid,
                         const std::string& image_name);

}  // namespace f1ope::map
