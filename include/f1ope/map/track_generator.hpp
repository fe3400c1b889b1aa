// Procedural lab-sized race circuits (the bundled map maps/lab_circuit): a closed corridor of
// 1.8-2.6 m width (like the lab map Infsaal3) inside an ~11 x 9 m hall, with sweeping and sharp
// turns and one narrower section, driven in the lab track's sense (counter-clockwise in the world frame, y up; the
// thesis' "clockwise" refers to y-down plots, see track.hpp). Walls are occupied cells; the area inside the loop is occupied and
// the outside is unknown. Deterministic by seed.
#pragma once

#include <cstdint>
#include <string>

#include "f1ope/map/occupancy_grid.hpp"
#include "f1ope/map/track.hpp"

namespace f1ope::map {

/// Documented size limit of a generated map (cells).
inline constexpr double kMaxGeneratedCells = 1e8;

struct TrackGeneratorOptions {
  double width_m = 11.0;          ///< [m] map extent along x
  double height_m = 9.0;          ///< [m] map extent along y
  double resolution = 0.05;       ///< [m/cell]
  double border_m = 0.25;         ///< [m] unknown margin between the map edge and the outer wall
  double wall_thickness_m = 0.1;  ///< [m] occupied wall band
  // Widths match the lab map Infsaal3 (inscribed-circle diameter along its centerline from the
  // EDT: min 1.85 / median 2.25 / max 2.91 m; maps/lab_circuit/README.md).
  double width_min_m = 1.9;       ///< [m] corridor width range outside the narrow section
  double width_max_m = 2.9;
  double narrow_width_m = 1.8;    ///< [m] width of the narrow section
  double narrow_length_m = 1.2;   ///< [m] length of the narrow section
  int num_control_points = 10;    ///< control points of the random closed curve
  double centerline_spacing_m = 0.05;  ///< [m] spacing of the output centerline
  int max_attempts = 2000;        ///< candidate curves tried before giving up (EstimationError)

  [[nodiscard]] bool validate(std::string* error) const;
};

struct GeneratedTrack {
  OccupancyGrid grid;   ///< origin (0, 0, 0), row 0 at the bottom
  Track track;          ///< centerline (lab track's sense) with the true corridor widths
  std::uint64_t seed = 0;
  int attempts = 0;     ///< candidate curves tried
};

/// Generates a circuit. Throws ConfigError on invalid options, EstimationError if no valid
/// circuit was found within max_attempts.
GeneratedTrack generate_track(std::uint64_t seed, const TrackGeneratorOptions& options = {});

}  // namespace f1ope::map
