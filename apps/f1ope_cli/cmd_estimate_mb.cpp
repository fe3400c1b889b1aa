// `f1ope_cli estimate --method mb|simulation`: model-based OPE (thesis §4.1.6) and its Simulation
// baseline (§4.1.1/§5), registered in the estimate method registry (estimate_registry.hpp).
//
//   mb:         rollouts of the target agent in a trained dynamics model (--model FILE, the
//               train-dynamics output; ope::mb::estimate_model_based);
//   simulation: the same rollouts in the idealised sim world (--world YAML, default the built-in
//               sim world = worlds/sim.yaml defaults; ope::mb::estimate_simulation).
// Starts = the recorded initial states of the target's evaluation trajectories; estimate = mean
// over rollouts of sum_t gamma^t r_t (--reward, --gamma); `std` = std (ddof 0) over rollouts of
// the discounted returns; with --bootstrap B a percentile CI of the mean from B resamples of the
// rollouts. Seeds: target agent j of the eval file (its agent index, so the value does not
// depend on which other targets are selected) rolls out with derive_seed(--seed, j, 0).
// Method settings (--param key=value): horizon (250), batch_size (256), threads (0),
// speed_min (0.5), speed_max (7.0). For mb the lidar beams and Eq. 3.5 cone come from --world
// when given, else from the eval dataset's collection world. Model, world and track are loaded once.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "estimate_registry.hpp"
#include "f1ope/core/error.hpp"
#include "f1ope/core/rng.hpp"
#include "f1ope/data/dataset_map.hpp"
#include "f1ope/eval/methods.hpp"
#include "f1ope/map/track_map.hpp"
#include "f1ope/ope/mb/dynamics_model.hpp"
#include "f1ope/ope/mb/rollout.hpp"
#include "f1ope/ope/mb/simulation_baseline.hpp"
#include "f1ope/ope/start_groups.hpp"
#include "f1ope/sim/world_config.hpp"

namespace {

using namespace f1ope;
using cli::AgentOutput;
using cli::EstimateContext;

/// Track of the rollouts: --map, else the eval file's map path; cached per path.
std::shared_ptr<const map::TrackMap> rollout_track(const EstimateContext& ctx) {
  static std::map<std::string, std::shared_ptr<const map::TrackMap>> cache;
  const std::string what = "estimate --method " + ctx.args.method;
  const std::string path = data::dataset_map_path(ctx.eval.meta, ctx.args.map, what);
  auto it = cache.find(path);
  if (it == cache.end()) it = cache.emplace(path, data::load_dataset_map(ctx.eval.meta, path, what)).first;
  return it->second;
}

const sim::WorldConfig& world_config(const EstimateContext& ctx) {
  static std::map<std::string, sim::WorldConfig> cache;
  auto it = cache.find(ctx.args.world);
  if (it == cache.end())
    it = cache.emplace(ctx.args.world, ctx.args.world.empty() ? sim::WorldConfig{} : sim::load_world_config(ctx.args.world))
             .first;
  return it->second;
}

const ope::mb::DynamicsModel& dynamics_model(const EstimateContext& ctx) {
  static std::map<std::string, std::shared_ptr<const ope::mb::DynamicsModel>> cache;
  if (ctx.args.model.empty())
    F1OPE_THROW(ConfigError, "cli.E542", "--method mb: needs --model FILE (a train-dynamics model)");
  auto it = cache.find(ctx.args.model);
  if (it == cache.end())
    it = cache
             .emplace(ctx.args.model,
                      std::make_shared<const ope::mb::DynamicsModel>(ope::mb::DynamicsModel::load(ctx.args.model)))
             .first;
  return *it->second;
}

long long param_int(const EstimateContext& ctx, const std::string& key, const std::string& v) {
  std::size_t used = 0;
  long long x = 0;
  try {
    x = std::stoll(v, &used);
  } catch (const std::exception&) {
    used = 0;
  }
  if (used == 0 || used != v.size())
    F1OPE_THROW(ConfigError, "cli.E543", "--param ", key, "=", v, ": expected an integer (method ", ctx.args.method,
                ")");
  return x;
}

double param_double(const EstimateContext& ctx, const std::string& key, const std::string& v) {
  std::size_t used = 0;
  double x = 0;
  try {
    x = std::stod(v, &used);
  } catch (const std::exception&) {
    used = 0;
  }
  if (used == 0 || used != v.size() || !std::isfinite(x))
    F1OPE_THROW(ConfigError, "cli.E543", "--param ", key, "=", v, ": expected a finite number (method ",
                ctx.args.method, ")");
  return x;
}

ope::mb::RolloutOptions rollout_options(const EstimateContext& ctx) {
  ope::mb::RolloutOptions o;
  o.gamma = ctx.args.gamma;
  const int j = ctx.eval.agent_index(ctx.target);
  o.seed = derive_seed(ctx.args.seed, static_cast<std::uint64_t>(j < 0 ? 0 : j), 0);  // rollout streams
  for (const auto& [k, v] : ctx.args.params) {
    if (k == "horizon")
      o.horizon = static_cast<int>(param_int(ctx, k, v));
    else if (k == "batch_size")
      o.batch_size = static_cast<int>(param_int(ctx, k, v));
    else if (k == "threads")
      o.threads = static_cast<int>(param_int(ctx, k, v));
    else if (k == "speed_min")
      o.speed_min = param_double(ctx, k, v);
    else if (k == "speed_max")
      o.speed_max = param_double(ctx, k, v);
    else
      F1OPE_THROW(ConfigError, "cli.E544", "--param ", k, ": unknown for --method ", ctx.args.method,
                  " (valid: horizon, batch_size, threads, speed_min, speed_max)");
  }
  std::string err;
  if (!o.validate(&err)) F1OPE_THROW(ConfigError, "cli.E545", "--method ", ctx.args.method, ": ", err);
  return o;
}

/// Entry from the rollout returns of one target (eval::rollout_entry, shared with the benchmark):
/// mean, std over rollouts, and with --bootstrap B the percentile CI of the mean.
AgentOutput to_output(const EstimateContext& ctx, const ope::mb::AgentRolloutEstimate& est) {
  AgentOutput out;
  out.entry = eval::rollout_entry(ctx.target, est.result.returns, ctx.reward, ctx.args.bootstrap, ctx.args.level,
                                  ctx.args.seed, ctx.eval.agent_index(ctx.target));
  out.entry.n_starts = static_cast<int>(est.starts.size());
  return out;
}

AgentOutput run_mb(EstimateContext& ctx) {
  const ope::mb::DynamicsModel& model = dynamics_model(ctx);
  const auto track = rollout_track(ctx);
  ope::mb::RolloutOptions o = rollout_options(ctx);
  // Lidar fan and Eq. 3.5 cone of the casts: --world, else the eval dataset's collection world.
  o.use_world_sensors(ctx.args.world.empty() ? data::dataset_world(ctx.eval.meta, "") : world_config(ctx));
  return to_output(ctx, ope::mb::estimate_model_based(model, ctx.agent, ctx.eval, *track, o));
}

AgentOutput run_simulation(EstimateContext& ctx) {
  const auto track = rollout_track(ctx);
  const sim::WorldConfig& w = world_config(ctx);
  const ope::mb::RolloutOptions o = rollout_options(ctx);
  return to_output(ctx, ope::mb::estimate_simulation(w, track, ctx.agent, ctx.eval, o));
}

F1OPE_REGISTER_ESTIMATE_METHOD("mb", run_mb);
F1OPE_REGISTER_ESTIMATE_METHOD("simulation", run_simulation);
F1OPE_ESTIMATE_METHOD_WITHOUT_IS_INPUTS("mb");  // rollouts from the eval starts only
F1OPE_ESTIMATE_METHOD_WITHOUT_IS_INPUTS("simulation");

}  // namespace
