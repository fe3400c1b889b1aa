// Everything about one track, loaded from a map_server YAML: occupancy grid, distance field,
// centerline (Track) and the 9 racelines the agents refer to ("centerline", "raceline1".."8").
#pragma once

#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "f1ope/map/occupancy_grid.hpp"
#include "f1ope/map/raceline.hpp"
#include "f1ope/map/racelines.hpp"
#include "f1ope/map/track.hpp"

namespace f1ope::map {

struct TrackMap {
  std::shared_ptr<const OccupancyGrid> grid;
  std::shared_ptr<const DistanceField> dist;
  Track track;
  std::vector<Raceline> racelines;  ///< "centerline" first, then "raceline1".."raceline8"
  std::filesystem::path yaml;
  std::filesystem::path centerline_csv;
  bool racelines_generated = false; ///< true if any raceline was generated in memory (no CSV)

  /// The raceline of that name; throws ConfigError listing the available names.
  const Raceline& raceline(const std::string& name) const;
  std::vector<std::string> raceline_names() const;
};

/// Centerline CSV next to a map YAML: <stem>_centerline.csv, else with "_map" stripped from the
/// stem (Infsaal3_map.yaml -> Infsaal3_centerline.csv), else centerline.csv is NOT used (it is a
/// raceline). Returns empty if none exists.
std::filesystem::path find_centerline_csv(const std::filesystem::path& yaml);

/// Throws ConfigError map.E1448 when a centerline point lies off the grid or in a blocked cell.
void check_centerline_on_map(const Track& track, const OccupancyGrid& grid, const std::filesystem::path& yaml,
                             const std::filesystem::path& csv);

/// Loads grid + distance field (map_io), the centerline (widths from the distance field where the
/// CSV has none) and the racelines: each of <dir>/centerline.csv, <dir>/raceline1..8.csv that
/// exists is loaded, any missing one is generated in memory with `options`. Throws
/// IoError/ConfigError naming the file; ConfigError map.E1448 when the map contradicts its
/// centerline (check_centerline_on_map).
TrackMap load_track_map(const std::filesystem::path& yaml, const RacelineOptions& options = {});

/// Content hash (FNV-1a 64, hex) of everything a dataset depends on: the map YAML, its image, the
/// centerline CSV and every raceline CSV next to the YAML (a generated raceline enters by name).
/// A dataset stores it (DatasetMetadata::map_hash) so a changed map is detected. Throws IoError
/// when a file cannot be read.
std::string track_map_hash(const TrackMap& tm);

}  // namespace f1ope::map
