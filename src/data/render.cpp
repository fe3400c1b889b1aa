#include "f1ope/data/render.hpp"

#include <cmath>
#include <cstdint>

#include "f1ope/core/error.hpp"

namespace f1ope::data {

map::Bgr agent_color(std::size_t i) {
  const double h = std::fmod(0.11 + 0.61803398875 * static_cast<double>(i), 1.0) * 6.0;
  const double s = 0.85, v = 0.85;
  const int sector = static_cast<int>(h);
  const double f = h - sector, p = v * (1 - s), q = v * (1 - s * f), t = v * (1 - s * (1 - f));
  double r = v, g = t, b = p;
  switch (sector) {
    case 0: r = v, g = t, b = p; break;
    case 1: r = q, g = v, b = p; break;
    case 2: r = p, g = v, b = t; break;
    case 3: r = p, g = q, b = v; break;
    case 4: r = t, g = p, b = v; break;
    default: r = v, g = p, b = q; break;
  }
  auto c = [](double x) { return static_cast<std::uint8_t>(std::lround(255.0 * x)); };
  return {c(b), c(g), c(r)};
}

namespace {

struct Drawing {
  std::vector<map::Polyline> lines;
  std::vector<map::Marker> marks;
  map::RenderOptions opt;
  long long drawn = 0, terms = 0;
};

Drawing collect(const std::vector<const Dataset*>& datasets, const TrajectoryRenderOptions& o) {
  Drawing d;
  std::size_t color_index = 0;
  for (const Dataset* ds : datasets) {
    std::vector<map::Bgr> colors;
    for (std::size_t a = 0; a < ds->agents.size(); ++a) colors.push_back(agent_color(color_index++));
    if (!o.only_agent.empty() && ds->agent_index(o.only_agent) < 0) continue;
    for (Eigen::Index i = 0; i < ds->num_trajectories(); ++i) {
      const auto v = ds->trajectory(i);
      const auto& ag = ds->agents[static_cast<std::size_t>(v.info.agent_id)];
      if (!o.only_agent.empty() && ag.name != o.only_agent) continue;
      map::Polyline pl;
      pl.x = o.true_pose ? Eigen::VectorXd(v.true_pose().col(0)) : Eigen::VectorXd(v.x());
      pl.y = o.true_pose ? Eigen::VectorXd(v.true_pose().col(1)) : Eigen::VectorXd(v.y());
      pl.color = colors[static_cast<std::size_t>(v.info.agent_id)];
      ++d.drawn;
      if (v.terminal()) {  // Fig. 3.8: terminations marked
        map::Marker m;
        m.x = pl.x(v.length() - 1);
        m.y = pl.y(v.length() - 1);
        m.color = {0, 0, 0};
        m.radius = 2;
        d.marks.push_back(m);
        ++d.terms;
      }
      d.lines.push_back(std::move(pl));
    }
  }
  if (!o.only_agent.empty() && d.drawn == 0)
    F1OPE_THROW(ConfigError, "data.E512", "--agent: '", o.only_agent, "' has no trajectories in the given files");
  d.opt.scale = o.scale;
  d.opt.draw_racelines = false;
  d.opt.draw_legend = false;
  d.opt.title = std::to_string(d.drawn) + " trajectories, " + std::to_string(d.terms) + " terminations (dots), " +
                (o.true_pose ? "true poses" : "observed poses");
  return d;
}

}  // namespace

TrajectoryRender render_trajectories(const std::vector<const Dataset*>& datasets, const map::TrackMap& map,
                                     const TrajectoryRenderOptions& options) {
  const Drawing d = collect(datasets, options);
  TrajectoryRender r;
  r.image = map::render_track(map, d.opt, d.lines, d.marks);
  r.trajectories = d.drawn;
  r.terminations = d.terms;
  return r;
}

TrajectoryRender render_trajectories_png(const std::filesystem::path& png, const std::vector<const Dataset*>& datasets,
                                         const map::TrackMap& map, const TrajectoryRenderOptions& options) {
  TrajectoryRender r = render_trajectories(datasets, map, options);
  map::write_png(png, r.image);
  return r;
}

}  // namespace f1ope::data
