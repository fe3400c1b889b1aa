// `f1ope_cli rollout --model FILE --eval eval.h5 --agent NAME [--png out.png] [--out paths.csv]`:
// model-based rollouts (thesis §4.1.6, ope::mb::rollout_model) of one target agent from the
// recorded initial states of its evaluation trajectories, compared with the recorded paths
// (Fig. 5.6 style: recorded path vs model-predicted path per start, drawn on the map).
// Rollout i uses Rng(derive_seed(--seed, i)). Printed per start: recorded / predicted length,
// how the rollout ended, and the RMS / final position error over the common steps.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <iomanip>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include "f1ope/agents/agent_spec.hpp"
#include "f1ope/agents/policy_family.hpp"
#include "f1ope/agents/stochastic_agent.hpp"
#include "f1ope/core/atomic_file.hpp"
#include "f1ope/core/error.hpp"
#include "f1ope/data/dataset.hpp"
#include "f1ope/data/dataset_map.hpp"
#include "f1ope/data/hdf5_io.hpp"
#include "f1ope/map/render.hpp"
#include "f1ope/map/track_map.hpp"
#include "f1ope/ope/mb/dynamics_model.hpp"
#include "f1ope/ope/mb/rollout.hpp"
#include "f1ope/sim/world_config.hpp"
#include "model_rollout.hpp"

namespace f1ope::cli {

void run_model_rollout(const ModelRolloutArgs& a) {
  if (a.eval.empty()) F1OPE_THROW(ConfigError, "cli.E211", "rollout --model: needs --eval FILE (the starts)");
  const ope::mb::DynamicsModel model = ope::mb::DynamicsModel::load(a.model);
  const data::Dataset eval = data::read_dataset(a.eval);
  const auto tm = data::load_dataset_map(eval.meta, a.map, "rollout --model");
  const auto agent = agents::make_policy(a.agent,
                                         [&](const std::string& n) -> const map::Raceline& { return tm->raceline(n); });
  const ope::mb::RolloutStarts starts = ope::mb::rollout_starts(eval, a.agent);
  ope::mb::RolloutOptions opt;
  opt.seed = a.seed;
  opt.horizon = a.horizon;
  if (!a.world.empty()) opt.use_world_sensors(sim::load_world_config(a.world));
  std::string err;
  if (!opt.validate(&err)) F1OPE_THROW(ConfigError, "cli.E213", "rollout --model: ", err);
  const ope::mb::RolloutResult res = ope::mb::rollout_model(ope::mb::model_step(model), *agent, *tm, starts, opt);

  std::printf("rollout: model %s, eval %s, agent %s, %ld start(s), seed %llu\n", a.model.c_str(), a.eval.c_str(),
              agent->name().c_str(), static_cast<long>(starts.size()), a.seed);
  std::ostringstream csv;
  csv << std::setprecision(9) << "start,trajectory,t,pred_x,pred_y,rec_x,rec_y\n";
  std::vector<map::Polyline> lines;
  std::vector<map::Marker> marks;
  for (Eigen::Index i = 0; i < starts.size(); ++i) {
    const ope::mb::RolloutPath& p = res.paths[static_cast<std::size_t>(i)];
    const Eigen::Index traj = starts.source[static_cast<std::size_t>(i)];
    const data::TrajectoryInfo& info = eval.trajectories[static_cast<std::size_t>(traj)];
    const Eigen::Index L = p.length(), R = info.length, n = std::min(L, R);
    double se = 0.0;
    for (Eigen::Index t = 0; t < n; ++t) {
      const double dx = p.states(0, t) - eval.obs.x(info.start + t), dy = p.states(1, t) - eval.obs.y(info.start + t);
      se += dx * dx + dy * dy;
    }
    const double last_dx = p.states(0, n - 1) - eval.obs.x(info.start + n - 1);
    const double last_dy = p.states(1, n - 1) - eval.obs.y(info.start + n - 1);
    std::printf("  start %ld (trajectory %ld): recorded %ld steps, predicted %ld steps (%s), position error over "
                "%ld common steps: RMS %.3f m, at step %ld %.3f m\n",
                static_cast<long>(i), static_cast<long>(traj), static_cast<long>(R), static_cast<long>(L),
                p.terminated ? "terminated" : "truncated", static_cast<long>(n), std::sqrt(se / static_cast<double>(n)),
                static_cast<long>(n - 1), std::hypot(last_dx, last_dy));
    for (Eigen::Index t = 0; t < std::max(L, R); ++t) {
      csv << i << ',' << traj << ',' << t << ',';
      if (t < L) csv << p.states(0, t) << ',' << p.states(1, t);
      else csv << ',';
      csv << ',';
      if (t < R) csv << eval.obs.x(info.start + t) << ',' << eval.obs.y(info.start + t);
      else csv << ',';
      csv << '\n';
    }
    map::Polyline rec, pred;
    rec.x = eval.obs.x.segment(info.start, R);
    rec.y = eval.obs.y.segment(info.start, R);
    rec.color = {0, 160, 0};
    rec.thickness = 2;
    pred.x = p.states.row(0).transpose().cast<double>();
    pred.y = p.states.row(1).transpose().cast<double>();
    pred.color = {0, 0, 255};
    pred.thickness = 2;
    if (i == 0) {
      rec.label = "recorded";
      pred.label = "model prediction";
    }
    lines.push_back(std::move(rec));
    lines.push_back(std::move(pred));
    marks.push_back({eval.obs.x(info.start), eval.obs.y(info.start), {200, 0, 0}, "start " + std::to_string(i),
                     eval.obs.theta(info.start), 3});
  }
  if (!a.out.empty()) {
    write_file_atomically(a.out, csv.str());
    std::printf("wrote:   %s\n", a.out.c_str());
  }
  if (!a.png.empty()) {
    map::RenderOptions ro;
    ro.draw_racelines = false;
    ro.title = agent->name() + ": recorded vs " + std::filesystem::path(a.model).filename().string();
    map::render_track_png(a.png, *tm, ro, lines, marks);
    std::printf("wrote:   %s\n", a.png.c_str());
  }
}

}  // namespace f1ope::cli
