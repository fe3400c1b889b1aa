#include "f1ope/eval/gap_severity.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <nlohmann/json.hpp>
#include <sstream>

#include "f1ope/core/atomic_file.hpp"
#include "f1ope/core/error.hpp"
#include "f1ope/data/collection.hpp"
#include "f1ope/eval/report.hpp"
#include "f1ope/map/render.hpp"
#include "f1ope/sim/world.hpp"
#include "methods_internal.hpp"

namespace f1ope::eval {

namespace {

using ojson = nlohmann::ordered_json;

std::string fixed2(double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.2f", v);
  return buf;
}

double termination_rate(const data::Composition& c) {
  return c.trajectories > 0 ? static_cast<double>(c.terminations) / static_cast<double>(c.trajectories) : 0.0;
}
double mean_length(const data::Composition& c) {
  return c.trajectories > 0 ? static_cast<double>(c.transitions) / static_cast<double>(c.trajectories) : 0.0;
}

data::Composition total(const data::Composition& a, const data::Composition& b) {
  data::Composition t;
  t.trajectories = a.trajectories + b.trajectories;
  t.terminations = a.terminations + b.terminations;
  t.transitions = a.transitions + b.transitions;
  return t;
}

std::vector<std::string> rewards_of(const std::vector<WorldResult>& worlds) {
  std::vector<std::string> out;
  for (const auto& w : worlds)
    for (const auto& r : report_rewards(w.cells))
      if (std::find(out.begin(), out.end(), r) == out.end()) out.push_back(r);
  return out;
}

std::vector<Family> families_of(const std::vector<WorldResult>& worlds) {
  std::vector<Family> out;
  for (const auto& w : worlds)
    for (Family f : report_families(w.cells))
      if (std::find(out.begin(), out.end(), f) == out.end()) out.push_back(f);
  std::sort(out.begin(), out.end());
  return out;
}

// Draws `src` into `dst` at column offset x0 (dst at least as high).
void blit(const map::Image& src, int x0, Image8& dst) {
  for (int y = 0; y < src.height; ++y)
    std::copy_n(&src.bgr[3 * static_cast<std::size_t>(y) * static_cast<std::size_t>(src.width)], 3 * src.width,
                &dst.bgr[3 * (static_cast<std::size_t>(y) * static_cast<std::size_t>(dst.width) + x0)]);
}

map::Polyline true_path(const data::EpisodeLog& log, map::Bgr color, const std::string& label) {
  map::Polyline p;
  p.x = log.true_pose.col(0);
  p.y = log.true_pose.col(1);
  p.color = color;
  p.thickness = 2;
  p.label = label;
  return p;
}

}  // namespace

GapGroup gap_group(const agents::AgentSpec& spec) {
  if (spec.family == agents::AgentFamily::kPurePursuit)
    return spec.pp.lookahead_m < kShortLookaheadM ? GapGroup::kShortLookaheadPp : GapGroup::kOther;
  return spec.ftg.speed_coefficient_m < kFastFtgSpeedCoefficientM ? GapGroup::kFastFtg : GapGroup::kOther;
}

GapGroup gap_group_of_name(const std::string& agent_name) {
  try {
    return gap_group(agents::parse_agent_name(agent_name, false));
  } catch (const Error&) {
    return GapGroup::kOther;
  }
}

std::string gap_group_label(GapGroup g) {
  return g == GapGroup::kShortLookaheadPp ? "short-lookahead PP" : g == GapGroup::kFastFtg ? "fast FTG" : "other";
}

map::Bgr gap_group_color(GapGroup g) {
  if (g == GapGroup::kShortLookaheadPp) return {14, 127, 255};  // tab10 orange
  if (g == GapGroup::kFastFtg) return {44, 160, 44};            // tab10 green
  return {150, 150, 150};
}

std::vector<ScatterPanel> simulation_gap_panels(const std::vector<CellResult>& cells, const std::vector<std::string>& rewards,
                                                const std::filesystem::path& ground_truth, const data::Dataset& eval) {
  std::vector<ScatterPanel> out;
  for (const auto& r : rewards) {
    const auto cell = std::find_if(cells.begin(), cells.end(), [&](const CellResult& c) {
      return c.reward == r && family_of(c.method) == Family::kSimulation;
    });
    if (cell == cells.end()) continue;
    // The shared scatter panel (means over seeds, left-out agents), then the group colours.
    std::vector<CellResult> one = {*cell};
    std::vector<ScatterPanel> p = scatter_panels(one, r, read_ground_truth(ground_truth, r), &eval);
    if (p.empty()) continue;
    ScatterPanel& pan = p.front();
    pan.title = "reward " + r + " (SRC " + (cell->summary.spearman.n ? fixed2(cell->summary.spearman.mean) : "n/a") + ")";
    for (const auto& agent : pan.agents) pan.point_color.push_back(gap_group_color(gap_group_of_name(agent)));
    out.push_back(std::move(pan));
  }
  return out;
}

GapRollout gap_rollout(const sim::WorldConfig& sim_world, const sim::WorldConfig& real_world,
                       const std::shared_ptr<const map::TrackMap>& track, const std::string& agent, int start,
                       std::uint64_t seed) {
  GapRollout g;
  g.agent = agent;
  g.group = gap_group_of_name(agent);
  g.start = start;
  g.seed = seed;
  const auto a = detail::make_target_agent(agent, track);
  auto sim = sim::make_world(sim_world, track);
  g.sim = data::run_episode(*sim, *a, start, seed);
  auto real = sim::make_world(real_world, track);
  g.real = data::run_episode(*real, *a, start, seed);
  return g;
}

std::vector<std::string> gap_group_examples(const data::Dataset& eval) {
  std::vector<std::string> out(2);
  for (const auto& n : eval.agent_names(data::AgentRole::kEval)) {
    const GapGroup g = gap_group_of_name(n);
    if (g == GapGroup::kShortLookaheadPp && out[0].empty()) out[0] = n;
    if (g == GapGroup::kFastFtg && out[1].empty()) out[1] = n;
  }
  return out;
}

Image8 render_gap_rollouts(const std::vector<GapRollout>& rollouts, const map::TrackMap& track, int scale) {
  std::vector<map::Image> panels;
  for (const auto& g : rollouts) {
    map::RenderOptions o;
    o.scale = scale;
    o.draw_racelines = false;
    o.title = gap_group_label(g.group) + ", start " + std::to_string(g.start);  // the agent: report.md
    std::vector<map::Marker> ends;
    for (const auto* log : {&g.sim, &g.real})
      if (log->terminal() && log->length() > 0)
        ends.push_back({log->true_pose(log->length() - 1, 0), log->true_pose(log->length() - 1, 1), {0, 0, 0}, "", NAN, 2});
    panels.push_back(map::render_track(
        track, o,
        {true_path(g.sim, {200, 90, 30}, "sim (" + std::to_string(g.sim.length()) + " steps)"),
         true_path(g.real, {40, 40, 220}, "real (" + std::to_string(g.real.length()) + " steps)")},
        ends));
  }
  Image8 out;
  for (const auto& p : panels) {
    out.width += p.width;
    out.height = std::max(out.height, p.height);
  }
  out.bgr.assign(3 * static_cast<std::size_t>(out.width) * static_cast<std::size_t>(out.height), 255);
  int x0 = 0;
  for (const auto& p : panels) {
    blit(p, x0, out);
    x0 += p.width;
  }
  return out;
}

std::string gap_severity_markdown(const std::vector<WorldResult>& worlds) {
  std::ostringstream os;
  os << "| World | terminations (train / eval / total) | mean length |\n|---|---|---:|\n";
  for (const auto& w : worlds) {
    const data::Composition t = total(w.train, w.eval);
    os << "| " << w.name << " | " << std::lround(100 * termination_rate(w.train)) << " % / "
       << std::lround(100 * termination_rate(w.eval)) << " % / " << std::lround(100 * termination_rate(t)) << " % | "
       << fixed2(mean_length(t)) << " |\n";
  }
  for (const auto& r : rewards_of(worlds)) {
    os << "\n### SRC, reward `" << r << "`\n\n| Family |";
    for (const auto& w : worlds) os << ' ' << w.name << " |";
    os << "\n|---|";
    for (std::size_t i = 0; i < worlds.size(); ++i) os << "---|";
    os << '\n';
    for (Family f : families_of(worlds)) {
      os << "| " << family_name(f) << " |";
      for (const auto& w : worlds) {
        const CellResult* c = best_of_family(w.cells, r, f, Metric::kSrc);
        os << ' ' << (c ? method_display_name(c->method) + " " + format_mean_std(c->summary.spearman) : "n/a") << " |";
      }
      os << '\n';
    }
  }
  return os.str();
}

BarChart gap_severity_chart(const std::vector<WorldResult>& worlds) {
  BarChart chart;
  chart.title = "Estimator quality vs gap severity: SRC of the best method of each family, per reward and world";
  chart.y_label = "SRC, mean +- std over seeds";
  chart.src_axis = true;
  const std::vector<Family> fams = families_of(worlds);
  for (Family f : fams) chart.legend.push_back({family_name(f), family_color(f)});
  for (const auto& r : rewards_of(worlds))
    for (const auto& w : worlds) {
      BarGroup g{r + ": " + w.name, {}};
      for (Family f : fams)
        if (const CellResult* c = best_of_family(w.cells, r, f, Metric::kSrc))
          g.bars.push_back({method_display_name(c->method), c->summary.spearman, family_color(f)});
      chart.groups.push_back(std::move(g));
    }
  return chart;
}

std::filesystem::path write_gap_severity_report(const std::filesystem::path& dir,
                                                const std::vector<WorldResult>& worlds, const BenchmarkConfig& cfg) {
  const std::filesystem::path png = dir / "gap_severity.png";
  write_png(png, render_bar_chart(gap_severity_chart(worlds)));
  ojson j;
  j["format"] = "f1ope.benchmark.gap_severity.v1";
  j["profile"] = cfg.profile;
  j["worlds"] = ojson::array();
  for (const auto& w : worlds) {
    const data::Composition t = total(w.train, w.eval);
    ojson e;
    e["world"] = w.world;
    e["name"] = w.name;
    e["report"] = "worlds/" + w.name + "/report.md";
    e["terminations"] = {{"train", termination_rate(w.train)}, {"eval", termination_rate(w.eval)}, {"total", termination_rate(t)}};
    e["mean_length"] = mean_length(t);
    ojson src = ojson::object();
    for (const auto& c : w.cells)
      src[c.method][c.reward] = c.summary.spearman.n ? ojson(c.summary.spearman.mean) : ojson(nullptr);
    e["spearman"] = src;
    j["worlds"].push_back(e);
  }
  std::ostringstream md;
  md << "# f1ope benchmark over " << worlds.size() << " worlds\n\n"
     << "Profile `" << cfg.profile << "` run once per world: each world collects its own dataset (same protocol "
     << "and seed) and has its own report. The worlds of a gap-severity family differ only in physical parameters "
     << "(docs/worlds.md), so the tables show how each estimator family copes with a larger sim-to-real gap.\n\n";
  for (const auto& w : worlds) md << "- `" << w.world << "`: [worlds/" << w.name << "/report.md](worlds/" << w.name << "/report.md)\n";
  md << "\n## Estimator quality vs gap severity\n\nBest method of each family per reward (SRC mean ± std over "
     << "seeds), and each world's dataset statistics (Table 3.4).\n\n"
     << gap_severity_markdown(worlds) << "\n![Estimator quality vs gap severity](gap_severity.png)\n";
  write_file_atomically(dir / "gap_severity.json", j.dump(2) + "\n");
  write_file_atomically(dir / "report.md", md.str());
  return png;
}

}  // namespace f1ope::eval
