// Episode termination (Eq. 3.5, thesis_code_differences.md §3.1): the safety cone on the observed rays,
// truncation after 250 steps, operator intervention, and — beyond the thesis — a collision of the
// car body (a width x length rectangle centred on the pose) with the occupancy map.
#pragma once

#include <Eigen/Core>
#include <string>

#include "f1ope/core/frames.hpp"
#include "f1ope/map/occupancy_grid.hpp"
#include "f1ope/sim/observation.hpp"

namespace f1ope::sim {

constexpr int kMaxEpisodeSteps = 250;  ///< Eq. 3.5 truncation: t = 0..249 (12.5 s at 20 Hz).

/// Which rays and cosine weights the safety cone uses.
enum class ConeRule : int {
  kThesis = 0,      ///< Eq. 3.5 as written: rays with |true angle| <= 50 deg (17..37), cos(true angle)
  kThesisCode = 1,  ///< the benchmark code: rays 17..35 (-50..+40 deg), weights cos(|j-9| * 5 deg)
};
/// "thesis" | "thesis-code" -> ConeRule; throws ConfigError sim.E010 naming `where` otherwise.
ConeRule parse_cone_rule(const std::string& name, const std::string& where);
const char* to_string(ConeRule rule);

/// Safety-cone parameters.
struct ConeConfig {
  ConeRule rule = ConeRule::kThesis;
  double threshold_m = 0.3;     ///< Eq. 3.5: terminate if cos(theta_i) d_i < 0.3 m
  double half_angle_deg = 50.0; ///< Eq. 3.5: rays with |theta_i| <= 50 deg (kThesis only)
};

/// First and last ray index and the cosine weight of each ray in [first, last] for `cfg`
/// (weights has last-first+1 entries). Ray k is at (5k - 135) deg.
void cone_rays(const ConeConfig& cfg, int* first, int* last, Eigen::VectorXf* weights);

/// Eq. 3.5 on one normalised 54-ray scan (range/10 m): true if any cone ray has weight*d < threshold.
bool cone_terminated(const float* scan54, const ConeConfig& cfg = {});

/// Batch Eq. 3.5: scans N x 54 normalised (row-major) -> N flags.
Eigen::Array<bool, Eigen::Dynamic, 1> cone_terminated(const Eigen::Ref<const ScansXf>& scans,
                                                      const ConeConfig& cfg = {});

/// True if the car body (width x length rectangle centred on the pose, long side along theta)
/// overlaps a blocked grid cell (occupied, unknown, or off the map). Exact rectangle/cell
/// overlap by the separating-axis test over the cells of the body's bounding box.
bool body_collides(const map::OccupancyGrid& grid, const Pose2& pose, double width_m, double length_m);

}  // namespace f1ope::sim
