// Track rendering to PNG (OpenCV behind the compiled seam): occupancy grid, centerline,
// racelines (one colour each, legend), numbered start points with heading arrows, plus any extra
// polylines and markers (trajectories, terminations) drawn on top.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <filesystem>
#include <limits>
#include <string>
#include <vector>

#include "f1ope/map/track_map.hpp"

namespace f1ope::map {

/// 8-bit colour in OpenCV's B, G, R order.
struct Bgr {
  std::uint8_t b = 0, g = 0, r = 0;
};

/// A world-frame polyline [m] to draw.
struct Polyline {
  Eigen::VectorXd x, y;
  Bgr color{0, 0, 255};
  int thickness = 1;          ///< [px]
  bool closed = false;
  std::string label;          ///< shown in the legend when non-empty
};

/// A world-frame point marker [m] with an optional heading arrow and text label.
struct Marker {
  double x = 0.0, y = 0.0;
  Bgr color{0, 0, 255};
  std::string label;
  double heading = std::numeric_limits<double>::quiet_NaN();  ///< [rad] arrow if finite
  int radius = 3;             ///< [px] at scale 1 (multiplied by scale)
};

struct RenderOptions {
  int scale = 4;                  ///< output pixels per map cell
  bool draw_centerline = true;
  bool draw_racelines = true;
  bool draw_start_points = true;
  bool draw_legend = true;
  int num_start_points = 10;
  std::string title;              ///< drawn top-left when non-empty
};

/// An 8-bit BGR image, row-major, row 0 at the top.
struct Image {
  int width = 0, height = 0;
  std::vector<std::uint8_t> bgr;  ///< size width*height*3
  Bgr at(int col, int row) const {
    const size_t i = (static_cast<size_t>(row) * width + col) * 3;
    return {bgr[i], bgr[i + 1], bgr[i + 2]};
  }
};

/// Colour of raceline k (0-based, 0 = "centerline").
Bgr raceline_color(int k);

/// World point -> continuous pixel coordinates in a render at `scale`.
void world_to_pixel(const GridGeometry& g, int scale, double x, double y, double* px, double* py);

/// Renders the map with everything enabled in options plus the extra polylines and markers.
Image render_track(const TrackMap& map, const RenderOptions& options, const std::vector<Polyline>& extra = {},
                   const std::vector<Marker>& markers = {});

/// Renders and writes a PNG atomically. Throws IoError if it cannot be written, ConfigError if
/// scale < 1.
void render_track_png(const std::filesystem::path& png, const TrackMap& map, const RenderOptions& options,
                      const std::vector<Polyline>& extra = {}, const std::vector<Marker>& markers = {});

/// Writes any Image as PNG atomically.
void write_png(const std::filesystem::path& png, const Image& image);

}  // namespace f1ope::map
