// Racelines for Pure Pursuit (thesis §3.2.2). The thesis used 8 lines from the TUM global
// trajectory optimiser; f1ope generates its own for any track: smoothed offset lines, corner-
// cutting lines of different aggressiveness and a minimum-curvature line, all kept inside the
// free space with a safety margin (distance field), each with a speed profile from curvature and
// lateral/longitudinal acceleration limits. Files: "x_m, y_m, v_mps[, heading_rad, curvature]".
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "f1ope/map/occupancy_grid.hpp"
#include "f1ope/map/raceline.hpp"
#include "f1ope/map/track.hpp"

namespace f1ope::map {

struct RacelineOptions {
  double lat_acc_max = 4.0;     ///< [m/s^2] lateral acceleration limit (lab racelines peak ~4)
  double acc_max = 4.0;         ///< [m/s^2] longitudinal acceleration limit (forward pass)
  double dec_max = 4.0;         ///< [m/s^2] braking limit (backward pass), positive
  double v_max = 5.0;           ///< [m/s] speed cap (agents' max_speed)
  double v_min = 0.5;           ///< [m/s] speed floor (agents' min_speed)
  double spacing_m = 0.05;      ///< [m] point spacing of generated lines
  /// [m] min distance of a generated line to any wall: the Eq. 3.5 cone (0.3 m within +-50 deg)
  /// fires beside a parallel wall closer than 0.3 m * tan(50 deg) = 0.36 m, plus ~0.1 m for
  /// tracking error (the car is 0.31 m wide).
  double safety_margin_m = 0.45;
  double max_offset_m = 1.5;    ///< [m] max lateral offset of a generated line from the centerline (open halls)
  int qp_max_iterations = 5000;  ///< active-set iterations per level of the optimised lines (QP)

  /// False with a message naming the field if a value is invalid.
  [[nodiscard]] bool validate(std::string* error) const;
};

/// The names generate_racelines() produces, in order: "raceline1".."raceline8".
std::vector<std::string> raceline_names();

/// The centerline resampled at options.spacing_m, named "centerline", with speed profile.
Raceline centerline_raceline(const Track& track, const RacelineOptions& options);

/// Exactly 8 distinct closed lines "raceline1".."raceline8" in the centerline's driving direction,
/// each point keeping >= options.safety_margin_m from every wall (distance field; where the track
/// is narrower than twice the margin the line falls back to the centerline), lateral offsets
/// limited to options.max_offset_m, each with heading, curvature and speed profile:
///   1 minimum curvature (box-constrained QP on lateral offsets, exact active-set solve,
///     re-linearised twice), 2 shortest path (lightly curvature-regularised), 3 minimum curvature
///     with margin + 0.3 m, 4 mean of 1 and 2, 5 half of 1's offsets (half corner cut),
///     6 / 7 smoothed left / right offset lines (60 % of the room, <= 0.5 m), 8 half of 2's offsets.
/// Deterministic. Throws ConfigError on invalid options or an empty distance field.
std::vector<Raceline> generate_racelines(const Track& track, const DistanceField& dist, const RacelineOptions& options);

/// Fills heading (direction of the chord p[i-1] -> p[i+1], REP-103) and signed curvature (+ =
/// turning left) of a closed line: Menger curvature of the circle through p[i-1], p[i], p[i+1],
/// averaged over 5 neighbouring points against sampling noise. Throws ConfigError (< 3 points).
void compute_geometry(Raceline& line);

/// Speed profile of a closed line: v_i = min(v_max, sqrt(lat_acc_max / |kappa_i|)), then a forward
/// pass v_{i+1} <= sqrt(v_i^2 + 2 a_max ds) and a backward pass v_i <= sqrt(v_{i+1}^2 + 2 d_max ds),
/// repeated over the seam until periodic, then floored at v_min (the floor wins over the limits).
/// Computes heading/curvature if absent. Throws ConfigError on invalid options / < 3 points.
void compute_speed_profile(Raceline& line, const RacelineOptions& options);

/// Integral of kappa^2 ds over the closed line [1/m].
double total_squared_curvature(const Raceline& line);
/// Lap length [m] of a closed line.
double closed_length(const Raceline& line);

/// Loads a raceline CSV: header "x_m, y_m, v_mps[, heading_rad, curvature_radpm]" (',' or ';',
/// '#' comments), or the thesis' headerless 7-column TUM format (x, y, vx, psi, kappa, s, ax), whose
/// psi (heading - pi/2) is converted to REP-103 heading. Throws IoError naming the file.
Raceline load_raceline_csv(const std::filesystem::path& csv, const std::string& name);
/// Writes "x_m,y_m,v_mps,heading_rad,curvature_radpm" atomically.
void save_raceline_csv(const std::filesystem::path& csv, const Raceline& line);

}  // namespace f1ope::map
