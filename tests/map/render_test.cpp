#include "f1ope/map/render.hpp"

#include <gtest/gtest.h>

#include <fstream>

#include "f1ope/core/error.hpp"
#include "support/test_util.hpp"

using namespace f1ope::map;

namespace {

// 40 x 30 cell map (0.1 m): free inside a 1-cell occupied border, unknown in the left column.
TrackMap tiny_map() {
  auto g = std::make_shared<OccupancyGrid>();
  g->geometry.width = 40;
  g->geometry.height = 30;
  g->geometry.resolution = 0.1;
  g->geometry.origin_x = -1.0;
  g->geometry.origin_y = 2.0;
  g->cells.assign(40 * 30, Occupancy::kFree);
  for (int r = 0; r < 30; ++r)
    for (int c = 0; c < 40; ++c) {
      if (r == 0 || r == 29 || c == 1 || c == 39) g->cells[static_cast<size_t>(r * 40 + c)] = Occupancy::kOccupied;
      if (c == 0) g->cells[static_cast<size_t>(r * 40 + c)] = Occupancy::kUnknown;
    }
  TrackMap m;
  m.grid = g;
  Eigen::VectorXd x(4), y(4);
  x << -0.5, 2.5, 2.5, -0.5;
  y << 2.5, 2.5, 4.5, 4.5;
  m.track = Track::from_points(x, y);
  return m;
}

bool same(Bgr a, Bgr b) { return a.b == b.b && a.g == b.g && a.r == b.r; }

}  // namespace

TEST(Render, WorldToPixelByHand) {
  GridGeometry g;
  g.width = 40;
  g.height = 30;
  g.resolution = 0.1;
  g.origin_x = -1.0;
  g.origin_y = 2.0;
  double px, py;
  world_to_pixel(g, 4, -1.0, 2.0, &px, &py);  // lower-left corner of the map -> bottom-left pixel
  EXPECT_DOUBLE_EQ(px, 0.0);
  EXPECT_DOUBLE_EQ(py, 120.0);
  world_to_pixel(g, 4, 0.0, 4.0, &px, &py);  // 10 cells right, 20 up
  EXPECT_NEAR(px, 40.0, 1e-9);
  EXPECT_NEAR(py, 40.0, 1e-9);
}

TEST(Render, GridColoursAndSize) {
  const TrackMap m = tiny_map();
  RenderOptions o;
  o.scale = 3;
  o.draw_centerline = o.draw_start_points = o.draw_legend = false;
  const Image im = render_track(m, o);
  EXPECT_EQ(im.width, 120);
  EXPECT_EQ(im.height, 90);
  EXPECT_TRUE(same(im.at(60, 45), Bgr{255, 255, 255}));  // free
  EXPECT_TRUE(same(im.at(4, 45), Bgr{40, 40, 40}));      // occupied column c = 1
  EXPECT_TRUE(same(im.at(1, 45), Bgr{170, 170, 170}));   // unknown column c = 0
  EXPECT_TRUE(same(im.at(60, 1), Bgr{40, 40, 40}));      // top row = grid row 29
}

TEST(Render, CenterlineStartPointsAndExtras) {
  const TrackMap m = tiny_map();
  RenderOptions o;
  o.scale = 4;
  o.draw_legend = false;
  o.draw_start_points = false;
  // Centerline bottom edge y = 2.5 -> pixel row (30 - 5) * 4 = 100; x = 1.0 -> column 80.
  Image im = render_track(m, o);
  EXPECT_TRUE(same(im.at(80, 100), raceline_color(0)));
  // Extra polyline (vertical at x = 1.5, green) and a labelled marker (blue).
  Polyline pl;
  pl.x = Eigen::Vector2d(1.5, 1.5);
  pl.y = Eigen::Vector2d(3.0, 4.0);
  pl.color = Bgr{0, 255, 0};
  pl.thickness = 3;
  Marker mk;
  mk.x = 0.0;
  mk.y = 3.5;
  mk.color = Bgr{255, 0, 0};
  mk.radius = 3;
  im = render_track(m, o, {pl}, {mk});
  EXPECT_TRUE(same(im.at(100, 80), Bgr{0, 255, 0}));  // end (1.5, 3.0): row (30 - 10) * 4 = 80
  // middle (1.5, 3.5): row (30 - 15) * 4 = 60
  EXPECT_TRUE(same(im.at(100, 60), Bgr{0, 255, 0}));
  EXPECT_TRUE(same(im.at(40, 60), Bgr{255, 0, 0}));  // marker centre (0, 3.5) -> (40, 60)
  // Start points drawn: pixel of start 0 at (-0.5, 2.5) -> (20, 100) takes the start colour.
  o.draw_start_points = true;
  im = render_track(m, o);
  EXPECT_TRUE(same(im.at(20, 100), Bgr{0, 0, 200}));
}

TEST(Render, WritesPngAtomically) {
  const TrackMap m = tiny_map();
  const auto p = f1ope::test::temp_dir("render") / "sub" / "track.png";
  render_track_png(p, m, RenderOptions{});
  std::ifstream in(p, std::ios::binary);
  char sig[8] = {};
  in.read(sig, 8);
  EXPECT_EQ(std::string(sig + 1, 3), "PNG");
  EXPECT_GT(std::filesystem::file_size(p), 100u);
}

TEST(Render, Errors) {
  const TrackMap m = tiny_map();
  RenderOptions o;
  o.scale = 0;
  EXPECT_THROW_MSG(render_track(m, o), f1ope::ConfigError, "map.E901");
  TrackMap empty;
  EXPECT_THROW_MSG(render_track(empty, RenderOptions{}), f1ope::ConfigError, "map.E902");
  EXPECT_THROW_MSG(write_png("/tmp/x.png", Image{}), f1ope::ConfigError, "map.E903");
  EXPECT_THROW_MSG(render_track_png("/proc/nonexistent_dir/x.png", m, RenderOptions{}), f1ope::IoError, "map.E905");
}
