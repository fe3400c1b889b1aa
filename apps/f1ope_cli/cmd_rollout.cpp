// `f1ope_cli rollout`: one §3.3 collection episode of an agent in a world, written as CSV (and
// optionally drawn on the map).
#include <cstdio>
#include <iostream>
#include <memory>

#include "command_registry.hpp"
#include "f1ope/agents/agent_spec.hpp"
#include "f1ope/agents/policy_family.hpp"
#include "f1ope/agents/stochastic_agent.hpp"
#include "f1ope/core/error.hpp"
#include "f1ope/data/collection.hpp"
#include "f1ope/map/render.hpp"
#include "f1ope/map/track_map.hpp"
#include "f1ope/sim/world.hpp"
#include "f1ope/sim/world_config.hpp"
#include "model_rollout.hpp"


namespace {

struct RolloutArgs {
  std::string world, map, agent, out, png, model, eval;
  int start = 0;
  unsigned long long seed = 0;
  int car_instance = -1;
  int episodes = 0;     // --episodes N: N episodes (start i % 10, seed derive_seed(seed, i))
  bool summary = false;
  int jobs = 0;
  std::string reference;
};

// `rollout --episodes N --summary`: driving and localisation figures of N episodes.
void run_summary(const RolloutArgs& a, const f1ope::sim::WorldConfig& cfg,
                 const std::shared_ptr<const f1ope::map::TrackMap>& tm, const f1ope::agents::StochasticAgent& agent) {
  using namespace f1ope;
  const int n = a.episodes > 0 ? a.episodes : 1;
  std::string ref = a.reference;
  if (ref.empty()) {  // a Pure Pursuit agent's own raceline, else the centerline
    const auto* tn = dynamic_cast<const agents::TruncatedNormalDeltaAgent*>(&agent);
    ref = tn && tn->spec().family == agents::AgentFamily::kPurePursuit ? tn->spec().pp.raceline : "centerline";
  }
  const map::Raceline& line = tm->raceline(ref);
  const map::Track reference = map::Track::from_points(line.x, line.y);
  const auto logs = data::run_episodes(cfg, tm, agent, data::round_robin_requests(n, a.seed), {}, a.jobs);
  const data::RolloutSummary s = data::summarize_episodes(logs, reference, cfg.agent_period_s());
  std::printf("summary: world %s (%s), map %s, agent %s, %d episodes (start i %% 10, seed derive_seed(%llu, i))\n",
              a.world.c_str(), sim::to_string(cfg.type), a.map.c_str(), agent.name().c_str(), s.episodes, a.seed);
  std::printf("  terminated              %d (cone %d, collision %d, intervention %d)\n", s.terminated, s.cone,
              s.collision, s.intervention);
  std::printf("  mean length             %.1f steps\n", s.mean_length);
  std::printf("  steer sign changes      %.2f /s\n", s.steer_sign_changes_per_s);
  std::printf("  steer reversals         %.2f /s (>= 0.05 rad)\n", s.steer_reversals_per_s);
  std::printf("  steer rate RMS          %.2f rad/s\n", s.steer_rate_rms);
  std::printf("  lateral error RMS       %.3f m (true pose vs %s)\n", s.lateral_error_rms_m, ref.c_str());
  std::printf("  speed command / true    %.2f / %.2f m/s\n", s.mean_speed, s.mean_true_speed);
  std::printf("  progress                %.1f m\n", s.progress_m);
  std::printf("  pose error RMS / max    %.3f / %.3f m, steps > 0.3 m: %.1f %%\n", s.pose_error_rms_m,
              s.pose_error_max_m, 100.0 * s.pose_error_frac_over);
}

void run_rollout(const RolloutArgs& a) {
  using namespace f1ope;
  if (!a.model.empty()) {
    if (a.start != 0 || a.car_instance >= 0)
      F1OPE_THROW(ConfigError, "cli.E210", "rollout --model: --start/--car-instance do not apply (starts come "
                                           "from --eval)");
    cli::run_model_rollout({a.model, a.eval, a.map, a.agent, a.out, a.png, a.world, a.seed, 250});
    return;
  }
  if (a.world.empty() || a.map.empty() || (a.out.empty() && !a.summary))
    F1OPE_THROW(ConfigError, "cli.E202", "rollout: --world, --map and --out (or --summary) are required (unless --model)");
  sim::WorldConfig cfg = sim::load_world_config(a.world);
  if (a.car_instance >= 0) {
    if (cfg.type != sim::WorldType::kReal)
      F1OPE_THROW(ConfigError, "cli.E201", "--car-instance: only valid with a real world, ", a.world, " is ",
                  sim::to_string(cfg.type));
    cfg.car_instance = a.car_instance;
  }
  auto tm = std::make_shared<const map::TrackMap>(map::load_track_map(a.map));
  auto agent = agents::make_policy(a.agent, [&](const std::string& n) -> const map::Raceline& { return tm->raceline(n); });
  if (a.summary) {
    run_summary(a, cfg, tm, *agent);
    return;
  }
  if (a.episodes > 0) F1OPE_THROW(ConfigError, "cli.E203", "rollout --episodes: needs --summary");
  auto world = sim::make_world(cfg, tm);
  const data::EpisodeLog log = data::run_episode(*world, *agent, a.start, a.seed);
  data::write_episode_csv(log, a.out);
  const data::EpisodeStats st = data::episode_stats(log, tm->track, cfg.agent_period_s());
  std::printf("rollout: world %s (%s), map %s, agent %s, start %d, seed %llu\n", a.world.c_str(),
              sim::to_string(cfg.type), a.map.c_str(), agent->name().c_str(), a.start, a.seed);
  std::printf("steps:   %ld (%.2f s), end: %s\n", static_cast<long>(log.length()), st.duration_s,
              data::episode_end_name(log.end));
  std::printf("driving: progress %.2f m, mean speed command %.2f m/s, centerline lateral RMS %.3f m, "
              "steering sign changes %.2f /s\n",
              st.progress_m, st.mean_speed, st.lateral_error_rms_m, st.steer_sign_changes_per_s);
  std::printf("wrote:   %s\n", a.out.c_str());
  if (!a.png.empty()) {
    map::Polyline truth, seen;
    truth.x = log.true_pose.col(0);
    truth.y = log.true_pose.col(1);
    truth.color = {0, 0, 255};
    truth.thickness = 2;
    truth.label = "true path";
    seen.x = log.obs.x;
    seen.y = log.obs.y;
    seen.color = {255, 128, 0};
    seen.label = "observed pose";
    std::vector<map::Marker> marks;
    const Eigen::Index T = log.length() - 1;
    marks.push_back({log.true_pose(0, 0), log.true_pose(0, 1), {0, 160, 0}, "engage", log.true_pose(0, 2), 3});
    marks.push_back({log.true_pose(T, 0), log.true_pose(T, 1), {0, 0, 200}, data::episode_end_name(log.end),
                     log.true_pose(T, 2), 3});
    map::RenderOptions ro;
    ro.draw_racelines = false;
    ro.title = agent->name() + " in " + sim::to_string(cfg.type);
    map::render_track_png(a.png, *tm, ro, {truth, seen}, marks);
    std::printf("wrote:   %s\n", a.png.c_str());
  }
}

}  // namespace

F1OPE_REGISTER_COMMANDS(20, [](CLI::App& root) {
  auto args = std::make_shared<RolloutArgs>();
  CLI::App* c = root.add_subcommand("rollout", "Run one collection episode (thesis §3.3) and write its trajectory");
  c->add_option("--world", args->world, "world YAML (worlds/sim.yaml or worlds/real.yaml); required without --model; with --model: its lidar beams and Eq. 3.5 cone");
  c->add_option("--map", args->map, "map YAML (ROS map_server format, with centerline); required without --model");
  c->add_option("--agent", args->agent, "thesis agent name string or agent spec YAML")->required();
  c->add_option("--start", args->start, "start point 0..9 (thesis §3.3)")->capture_default_str();
  c->add_option("--seed", args->seed, "episode seed (world and agent noise derive from it)")->capture_default_str();
  c->add_option("--out", args->out, "output trajectory CSV (--model: predicted/recorded paths CSV, optional)");
  c->add_option("--model", args->model, "dynamics model (train-dynamics): roll out from the --eval starts instead");
  c->add_option("--eval", args->eval, "with --model: dataset whose --agent trajectories give the starts");
  c->add_option("--png", args->png, "also draw the path on the map to this PNG");
  c->add_option("--car-instance", args->car_instance, "real world only: car instance k (overrides the YAML)");
  c->add_option("--episodes", args->episodes, "with --summary: number of episodes (start i % 10, seed derive_seed(seed, i))");
  c->add_flag("--summary", args->summary, "print driving/localisation figures of --episodes episodes (no CSV)");
  c->add_option("--jobs", args->jobs, "with --summary: OpenMP threads (0 = default); never changes the figures");
  c->add_option("--reference", args->reference, "with --summary: line for the lateral error (default: the PP "
                                                 "agent's raceline, else centerline)");
  c->callback([args] { run_rollout(*args); });
});
