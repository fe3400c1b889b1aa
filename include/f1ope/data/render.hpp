// Dataset trajectories drawn on the map (Fig. 3.8): every trajectory of one or more datasets as a
// polyline in its agent's colour, terminations marked with a black dot, over the track render
// of map/render.hpp (racelines and legend off).
#pragma once

#include <cstddef>
#include <filesystem>
#include <string>
#include <vector>

#include "f1ope/data/dataset.hpp"
#include "f1ope/map/render.hpp"
#include "f1ope/map/track_map.hpp"

namespace f1ope::data {

/// A well-spread colour for index i (golden-ratio hue steps, HSV (h, 0.85, 0.85) -> BGR).
map::Bgr agent_color(std::size_t i);

struct TrajectoryRenderOptions {
  int scale = 4;           ///< output pixels per map cell
  std::string only_agent;  ///< non-empty: draw only this agent's trajectories
  bool true_pose = false;  ///< draw the ground-truth poses instead of the observed (estimated) ones
};

struct TrajectoryRender {
  map::Image image;
  long long trajectories = 0, terminations = 0;
};

/// Colours run over the agents of all datasets in order (dataset 0's agents first). Throws
/// ConfigError (data.E512) when only_agent is set but has no trajectory in the datasets, and
/// the map render's errors (scale < 1).
TrajectoryRender render_trajectories(const std::vector<const Dataset*>& datasets, const map::TrackMap& map,
                                     const TrajectoryRenderOptions& options = {});
/// render_trajectories written as PNG atomically (IoError when it cannot be written).
TrajectoryRender render_trajectories_png(const std::filesystem::path& png, const std::vector<const Dataset*>& datasets,
                                         const map::TrackMap& map, const TrajectoryRenderOptions& options = {});

}  // namespace f1ope::data
