// `f1ope_cli estimate --method fqe | dr-is | dr-pdis | dr-wis | dr-tpdwis --model FILE`: FQE
// (Eq. 2.6, §4.2) and doubly robust (Eq. 4.25-4.26, §4.4) estimates with a model trained by
// `f1ope_cli train-fqe`. The model file's target agent, reward and gamma must equal --target /
// --reward / --gamma (ope::fqe::check_f1tenth_fqe_matches; files of an older train-fqe without
// these fields are rejected: retrain).
//
//  - fqe: V = (1/M) sum_e (1/K) sum_k Q(s0_e, a_k), a_k ~ pi(s0_e), over the target's M evaluation
//    starts (first rows of its eval trajectories), states and actions in the model file's feature
//    set (ope::fqe::F1tenthFeatures: its stored normalisers), lidar at s0 ray-cast from the map
//    (as the next actions in training, §8), K = 20 (§8; --param n_actions=K).
//  - dr-*: the IS estimator of the suffix applied to r^_t = r_t + gamma m_t V(s_{t+1}) - Q(s_t, a_t)
//    of the training trajectories plus the mean initial value of each start group (Eq. 4.26);
//    next actions use the recorded next scans (THESIS_CODE_NOTES §10), initial actions the first
//    row of each training trajectory. --param n_next_actions=N (5), n_initial_actions=K (20),
//    mask_next_value=true|false (false: thesis code, DECISIONS.md / dr.hpp).
// Sampling seeds come from --seed. --bootstrap B gives percentile CIs (and std = the std of the
// resampled estimates): fqe resamples the evaluation starts (ope::fqe::bootstrap_fqe), dr-*
// the training trajectories within each start group (ope::dr::bootstrap_dr), both seeded from
// --seed (ope/fqe/bootstrap.hpp). These methods do not use the start groups of IS except dr-*.
#include <Eigen/Core>

#include <cmath>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "cli_common.hpp"
#include "estimate_registry.hpp"
#include "f1ope/core/error.hpp"
#include "f1ope/data/dataset.hpp"
#include "f1ope/map/distance_field.hpp"
#include "f1ope/map/lidar.hpp"
#include "f1ope/map/map_io.hpp"
#include "f1ope/nn/serialize.hpp"
#include "f1ope/ope/dr/dr.hpp"
#include "f1ope/ope/fqe/bootstrap.hpp"
#include "f1ope/ope/fqe/f1tenth.hpp"
#include "f1ope/ope/fqe/fqe.hpp"
#include "f1ope/ope/is/estimators.hpp"
#include "f1ope/ope/trajectory_batch.hpp"
#include "f1ope/sim/observation.hpp"

namespace {

using namespace f1ope;
using cli::AgentOutput;
using cli::EstimateContext;

/// Method settings from --param (unknown keys are an error so that typos do not go unnoticed).
struct FqeParams {
  int n_actions = 20;          ///< fqe: actions per start (§8)
  int n_next_actions = 5;      ///< dr: N of Eq. 4.25
  int n_initial_actions = 20;  ///< dr: actions per initial state, Eq. 4.26
  bool mask_next_value = true;
};

int parse_positive_int(const std::string& key, const std::string& v) {
  std::size_t pos = 0;
  long long n = 0;
  try {
    n = std::stoll(v, &pos);
  } catch (const std::exception&) {
    pos = 0;
  }
  if (pos != v.size() || v.empty() || n < 1 || n > 1000000)
    F1OPE_THROW(ConfigError, "cli.E546", "--param ", key, "=", v, ": expected an integer in [1, 1000000]");
  return static_cast<int>(n);
}

FqeParams parse_params(const EstimateContext& ctx, bool dr) {
  FqeParams p;
  for (const auto& [k, v] : ctx.args.params) {
    if (!dr && k == "n_actions") {
      p.n_actions = parse_positive_int(k, v);
    } else if (dr && k == "n_next_actions") {
      p.n_next_actions = parse_positive_int(k, v);
    } else if (dr && k == "n_initial_actions") {
      p.n_initial_actions = parse_positive_int(k, v);
    } else if (dr && k == "mask_next_value") {
      if (v != "true" && v != "false")
        F1OPE_THROW(ConfigError, "cli.E546", "--param mask_next_value=", v, ": expected true|false");
      p.mask_next_value = v == "true";
    } else {
      F1OPE_THROW(ConfigError, "cli.E1603", "--param '", k, "': not a setting of --method ", ctx.args.method,
                  " (valid: ", dr ? "n_next_actions, n_initial_actions, mask_next_value" : "n_actions", ")");
    }
  }
  return p;
}

using LoadedModel = ope::fqe::F1tenthFqeFile;

/// Loads --model and checks that it was trained for this target agent, reward and gamma
/// (ope.E122 on an old / foreign file, ope.E123 naming the mismatched field).
LoadedModel load_model(const EstimateContext& ctx) {
  const std::string& path = ctx.args.model;
  if (path.empty())
    F1OPE_THROW(ConfigError, "cli.E540", "--method ", ctx.args.method,
                " needs --model FILE (a model written by `f1ope_cli train-fqe`)");
  LoadedModel m = ope::fqe::load_f1tenth_fqe(path);
  ope::fqe::check_f1tenth_fqe_matches(m.info, "--model " + path, ctx.agent.name(), ctx.reward, ctx.args.gamma);
  return m;
}

/// --bootstrap B -> options (seed = --seed; the resamples use their own stream, bootstrap.hpp).
std::optional<ope::BootstrapOptions> bootstrap_options(const EstimateContext& ctx) {
  if (ctx.args.bootstrap <= 0) return std::nullopt;
  return ope::BootstrapOptions{ctx.args.bootstrap, ctx.args.seed, ctx.args.level};
}

void set_ci(const ope::BootstrapResult& b, eval::AgentEstimateEntry* e) {
  e->std = b.std;
  e->ci_low = b.ci_low;
  e->ci_high = b.ci_high;
}

AgentOutput run_fqe(EstimateContext& ctx) {
  const FqeParams p = parse_params(ctx, false);
  const LoadedModel m = load_model(ctx);
  // Map for the lidar ray cast at s0: --map, else the model's training map, else the eval dataset's.
  std::string map_path = ctx.args.map;
  if (map_path.empty() && m.bundle.has_attribute("map")) map_path = m.bundle.attribute("map");
  if (map_path.empty()) map_path = ctx.eval.meta.map_path;
  if (map_path.empty())
    F1OPE_THROW(ConfigError, "cli.E1602", "--method fqe: no map for the lidar ray cast at the start states: pass --map");
  auto grid = std::make_shared<const map::OccupancyGrid>(map::load_occupancy_grid(map_path));
  auto dist = std::make_shared<const map::DistanceField>(map::compute_distance_field(*grid));
  const map::Lidar lidar(map::LidarConfig{}, grid, dist);

  std::vector<Eigen::Index> rows;
  for (const Eigen::Index t : ctx.eval.agent_trajectories(ctx.target))
    rows.push_back(ctx.eval.trajectories[static_cast<std::size_t>(t)].start);
  const sim::ObservationBatch obs0 = ctx.eval.obs.select_rows(rows);
  const ope::fqe::MatrixXf s0 = m.features.states(obs0);
  const ope::fqe::ActionSampler sampler = ope::fqe::make_agent_sampler(ctx.agent, obs0, m.features, &lidar);
  const ope::fqe::FqeEstimate est = ope::fqe::estimate_fqe(m.model, s0, sampler, p.n_actions, ctx.args.seed);  // Eq. 2.6

  AgentOutput out;
  out.entry.agent = ctx.target;
  out.entry.mean = est.value;
  out.entry.n_starts = static_cast<int>(rows.size());
  out.entry.status = std::isfinite(est.value) ? "ok" : "non-finite";
  if (const auto boot = bootstrap_options(ctx); boot && std::isfinite(est.value))
    set_ci(ope::fqe::bootstrap_fqe(est, *boot), &out.entry);  // resamples the evaluation starts
  return out;
}

AgentOutput run_dr(const std::string& method, EstimateContext& ctx) {
  const FqeParams p = parse_params(ctx, true);
  const LoadedModel m = load_model(ctx);
  const data::Dataset& train = ctx.train;

  std::optional<ope::LogProbClip> clip;
  if (!ctx.args.logprob_clip.empty()) {
    const auto v = cli::parse_doubles(ctx.args.logprob_clip, "--logprob-clip", 2);
    clip = ope::LogProbClip{v[0], v[1]};
  }
  const Eigen::Index n = train.num_trajectories();
  Eigen::VectorXi lengths(n);
  std::vector<Eigen::Index> first_rows(static_cast<std::size_t>(n));
  Eigen::Index row = 0;
  for (Eigen::Index i = 0; i < n; ++i) {
    const auto& info = train.trajectories[static_cast<std::size_t>(i)];
    // estimate_dr expects the transitions of trajectory i back to back in trajectory order.
    if (info.start != row)
      F1OPE_THROW(ConfigError, "cli.E548", "--data ", ctx.args.data, ": trajectory ", i, " starts at row ", info.start,
                  ", expected ", row, " (rows must be stored trajectory after trajectory)");
    lengths(i) = static_cast<int>(info.length);
    first_rows[static_cast<std::size_t>(i)] = info.start;
    row += info.length;
  }
  const ope::TrajectoryBatch batch = ope::build_trajectory_batch(ctx.target_log_prob, train.log_probs,
                                                                 train.rewards[ctx.reward], lengths, ctx.args.gamma, clip);
  const ope::fqe::TransitionSet tr = ope::fqe::make_transitions(train, ctx.reward, m.features);
  // §10: next actions at the recorded next scans; initial actions at each trajectory's first row.
  const ope::fqe::ActionSampler next_sampler =
      ope::fqe::make_agent_sampler(ctx.agent, ope::fqe::next_observations(train), m.features);
  const ope::fqe::ActionSampler init_sampler =
      ope::fqe::make_agent_sampler(ctx.agent, train.obs.select_rows(first_rows), m.features);

  ope::dr::DrOptions opt;
  opt.method = ope::dr::parse_dr_method(method);
  opt.is_options.variant = ope::is::parse_variant(ctx.args.variant);
  opt.is_options.mean_t_start = ctx.args.t_start;
  opt.n_next_actions = p.n_next_actions;
  opt.n_initial_actions = p.n_initial_actions;
  opt.mask_next_value = p.mask_next_value;
  opt.seed = ctx.args.seed;
  const ope::dr::DrEstimate est =
      ope::dr::estimate_dr(m.model, batch, tr, next_sampler, init_sampler, ctx.groups, opt);  // Eq. 4.26

  AgentOutput out;
  out.entry.agent = ctx.target;
  out.entry.mean = est.value;
  out.entry.n_starts = est.average.n_used;
  out.entry.n_excluded = est.average.n_excluded;
  if (est.average.n_used == 0)
    out.entry.status = "undefined";  // every start group's IS part was undefined (empty / zero weight)
  else
    out.entry.status = std::isfinite(est.value) ? "ok" : "non-finite";
  if (const auto boot = bootstrap_options(ctx); boot && est.average.n_used > 0)
    set_ci(ope::dr::bootstrap_dr(est, ctx.groups, opt, *boot), &out.entry);  // trajectories within groups
  return out;
}

F1OPE_REGISTER_ESTIMATE_METHOD("fqe", run_fqe);
F1OPE_ESTIMATE_METHOD_WITHOUT_IS_INPUTS("fqe");  // Eq. 2.6 needs only the eval starts
F1OPE_REGISTER_ESTIMATE_METHOD("dr-is", [](EstimateContext& ctx) { return run_dr("dr-is", ctx); });
F1OPE_REGISTER_ESTIMATE_METHOD("dr-pdis", [](EstimateContext& ctx) { return run_dr("dr-pdis", ctx); });
F1OPE_REGISTER_ESTIMATE_METHOD("dr-wis", [](EstimateContext& ctx) { return run_dr("dr-wis", ctx); });
F1OPE_REGISTER_ESTIMATE_METHOD("dr-tpdwis", [](EstimateContext& ctx) { return run_dr("dr-tpdwis", ctx); });

}  // namespace
