// Dataset trajectories on the map (Fig. 3.8): polylines in agent colours at the world_to_pixel
// positions, terminations counted and marked, the agent filter, distinct agent colours.
#include "f1ope/data/render.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <set>
#include <tuple>

#include "data/synthetic_dataset.hpp"
#include "f1ope/core/atomic_file.hpp"
#include "f1ope/core/error.hpp"
#include "support/test_util.hpp"

using namespace f1ope;

namespace {

// small_episodes with every episode far off the map except episode 0 (agent 0), which runs
// along y = 4 from x = 2 to x = 6 (inside the 11 m x 9 m lab_circuit map).
data::Dataset line_dataset() {
  std::vector<data::EpisodeLog> eps = test::small_episodes();
  for (std::size_t e = 0; e < eps.size(); ++e) {
    const Eigen::Index n = eps[e].obs.x.size();
    for (Eigen::Index t = 0; t < n; ++t) {
      eps[e].obs.x(t) = e == 0 ? 2.0 + 4.0 * t / static_cast<double>(n - 1) : -100.0;
      eps[e].obs.y(t) = e == 0 ? 4.0 : -100.0;
    }
  }
  data::DatasetMetadata meta;
  meta.split = "train";
  return data::Dataset::from_episodes(eps, test::small_agents(), meta);
}

}  // namespace

TEST(DataRender, AgentColorsAreDistinct) {
  std::set<std::tuple<int, int, int>> seen;
  for (std::size_t i = 0; i < 12; ++i) {
    const map::Bgr c = data::agent_color(i);
    seen.insert({c.b, c.g, c.r});
  }
  EXPECT_EQ(seen.size(), 12u);
}

TEST(DataRender, TrajectoryPixelsCountsAndFilter) {
  const map::TrackMap tm = map::load_track_map(test::source_path("maps/lab_circuit/lab_circuit.yaml"));
  const data::Dataset ds = line_dataset();
  long long terminal = 0;
  for (Eigen::Index i = 0; i < ds.num_trajectories(); ++i) terminal += ds.trajectory(i).terminal();
  data::TrajectoryRenderOptions opt;
  opt.scale = 2;
  const data::TrajectoryRender r = data::render_trajectories({&ds}, tm, opt);
  EXPECT_EQ(r.trajectories, ds.num_trajectories());
  EXPECT_EQ(r.terminations, terminal);
  // The midpoint of episode 0's line (x = 4, y = 4) is drawn in agent 0's colour.
  double px = 0, py = 0;
  map::world_to_pixel(tm.grid->geometry, opt.scale, 4.0, 4.0, &px, &py);
  const map::Bgr want = data::agent_color(static_cast<std::size_t>(ds.trajectory(0).info.agent_id));
  // Anti-aliased 1-px line: the closest pixel of the 3 x 3 neighbourhood is within 15 levels per
  // channel on average of the agent colour (the map behind is grey/white).
  int best = 1 << 30;
  for (int dy = -1; dy <= 1; ++dy)
    for (int dx = -1; dx <= 1; ++dx) {
      const map::Bgr got = r.image.at(static_cast<int>(std::lround(px)) + dx, static_cast<int>(std::lround(py)) + dy);
      best = std::min(best, std::abs(got.b - want.b) + std::abs(got.g - want.g) + std::abs(got.r - want.r));
    }
  EXPECT_LE(best, 45);
  // Far from any trajectory (x = 4, y = 8: top free band of the map) there is no agent colour.
  map::world_to_pixel(tm.grid->geometry, opt.scale, 4.0, 8.5, &px, &py);
  const map::Bgr bg = r.image.at(static_cast<int>(px), static_cast<int>(py));
  EXPECT_GT(std::abs(bg.b - want.b) + std::abs(bg.g - want.g) + std::abs(bg.r - want.r), 60);
  // Only one agent; an unknown one is an error naming it.
  opt.only_agent = ds.agents[2].name;
  long long n2 = 0;
  for (Eigen::Index i = 0; i < ds.num_trajectories(); ++i) n2 += ds.trajectory(i).info.agent_id == 2;
  EXPECT_EQ(data::render_trajectories({&ds}, tm, opt).trajectories, n2);
  opt.only_agent = "nobody";
  EXPECT_THROW(data::render_trajectories({&ds}, tm, opt), ConfigError);
  // PNG written atomically.
  const auto png = test::temp_dir("data_render") / "t.png";
  opt.only_agent.clear();
  data::render_trajectories_png(png, {&ds}, tm, opt);
  EXPECT_EQ(read_file(png).substr(0, 8), std::string("\x89PNG\r\n\x1a\n", 8));
}
