// `f1ope_cli estimate`: off-policy estimates of evaluation agents from the training dataset.
//
// Structure (extensible): every estimator family registers named methods in the registry of
// estimate_registry.hpp (name -> function of an EstimateContext returning an AgentOutput). This
// file registers the IS family (is, pdis, wis, phwis, hphwis, pdwis-c, pdwis-mean, pdwis-zero,
// tpdwis); model-based, FQE and DR methods register theirs with F1OPE_REGISTER_ESTIMATE_METHOD in
// their own cmd_estimate_<family>.cpp and reuse the start groups built once per target (methods
// marked F1OPE_ESTIMATE_METHOD_WITHOUT_IS_INPUTS — mb, simulation, fqe — get none).
//
// Per target agent (§4.3.6): target log-probs = the target's exact truncated-normal log density of
// every logged training (observation, delta action); start groups = training trajectories starting
// within --radius of each of the target's evaluation starts; estimate = mean over eval starts;
// bootstrap CI by resampling trajectories within groups (--bootstrap B --seed S).
#include <cmath>
#include <fstream>
#include <functional>
#include <iomanip>
#include <iostream>
#include <map>
#include <memory>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include "cli_common.hpp"
#include "command_registry.hpp"
#include "estimate_registry.hpp"
#include "f1ope/agents/agent_spec.hpp"
#include "f1ope/agents/stochastic_agent.hpp"
#include "f1ope/core/atomic_file.hpp"
#include "f1ope/core/error.hpp"
#include "f1ope/data/dataset.hpp"
#include "f1ope/data/dataset_map.hpp"
#include "f1ope/data/dataset_set.hpp"
#include "f1ope/data/hdf5_io.hpp"
#include "f1ope/eval/benchmark.hpp"
#include "f1ope/eval/metrics.hpp"
#include "f1ope/map/track_map.hpp"
#include "f1ope/ope/is/estimators.hpp"
#include "f1ope/ope/is/evaluation.hpp"
#include "f1ope/ope/start_groups.hpp"
#include "f1ope/ope/trajectory_batch.hpp"

namespace {

using namespace f1ope;
namespace fs = std::filesystem;

using cli::AgentOutput;
using cli::EstimateArgs;
using cli::EstimateContext;

void add_method(const std::string& name, cli::EstimateMethodFn fn) {
  cli::estimate_method_registry()[name] = std::move(fn);
}

std::string fmt(double v) {
  std::ostringstream os;
  os << std::setprecision(17) << v;
  return os.str();
}

ope::TrajectoryBatch build_batch(const EstimateContext& ctx) {
  std::optional<ope::LogProbClip> clip;
  if (!ctx.args.logprob_clip.empty()) {
    const auto v = cli::parse_doubles(ctx.args.logprob_clip, "--logprob-clip", 2);
    clip = ope::LogProbClip{v[0], v[1]};
  }
  Eigen::VectorXi lengths(ctx.train.num_trajectories());
  for (Eigen::Index i = 0; i < lengths.size(); ++i)
    lengths(i) = static_cast<int>(ctx.train.trajectories[static_cast<std::size_t>(i)].length);
  return ope::build_trajectory_batch(ctx.target_log_prob, ctx.train.log_probs, ctx.train.rewards[ctx.reward], lengths,
                                     ctx.args.gamma, clip);
}

AgentOutput run_is(ope::is::Method m, EstimateContext& ctx) {
  namespace is = ope::is;
  const ope::TrajectoryBatch batch = build_batch(ctx);
  is::Options opt;
  opt.variant = is::parse_variant(ctx.args.variant);
  opt.mean_t_start = ctx.args.t_start;
  std::optional<ope::BootstrapOptions> boot;
  if (ctx.args.bootstrap > 0) boot = ope::BootstrapOptions{ctx.args.bootstrap, ctx.args.seed, ctx.args.level};
  const is::AgentEstimate a = is::estimate_agent(m, batch, ctx.groups, opt, boot);

  AgentOutput out;
  out.entry = eval::to_estimate_entry(ctx.target, a);
  if (!ctx.args.diagnostics.empty()) {
    std::ostringstream os;
    std::map<ope::RowSet, is::StepDiagnostics> cache;
    for (std::size_t s = 0; s < ctx.groups.size(); ++s) {
      auto it = cache.find(ctx.groups[s]);
      if (it == cache.end())
        it = cache.emplace(ctx.groups[s], is::step_diagnostics(batch.subset(ctx.groups[s]), opt.variant)).first;
      const is::StepDiagnostics& d = it->second;
      for (Eigen::Index t = 0; t < d.n_alive.size(); ++t)
        os << ctx.target << ',' << s << ',' << ctx.groups[s].size() << ',' << t << ',' << d.n_alive(t) << ','
           << fmt(d.ess_alive(t)) << ',' << fmt(d.ess_constant(t)) << ',' << fmt(d.alive_mass(t)) << ','
           << fmt(d.hazard(t)) << ',' << fmt(d.survival(t)) << '\n';
    }
    out.diagnostics_csv = os.str();
  }
  if (!ctx.args.dump_weights.empty()) {
    std::ostringstream os;
    const Eigen::MatrixXd c = is::cumulative_log_ratio(batch);
    for (Eigen::Index i = 0; i < batch.size(); ++i) {
      const auto& info = ctx.train.trajectories[static_cast<std::size_t>(i)];
      os << ctx.target << ',' << i << ',' << ctx.train.agents[static_cast<std::size_t>(info.agent_id)].name << ','
         << batch.termination_index(i);
      for (Eigen::Index t = 0; t < batch.horizon(); ++t) {
        os << ',';
        if (t <= batch.termination_index(i)) os << fmt(c(i, t));
      }
      os << '\n';
    }
    out.weights_csv = os.str();
  }
  return out;
}

void register_is_methods() {
  for (ope::is::Method m : ope::is::all_methods())
    add_method(ope::is::to_string(m), [m](EstimateContext& ctx) { return run_is(m, ctx); });
}

Eigen::MatrixXd trajectory_starts(const data::Dataset& ds, const std::vector<Eigen::Index>& trajectories) {
  Eigen::MatrixXd s(static_cast<Eigen::Index>(trajectories.size()), 2);
  for (std::size_t k = 0; k < trajectories.size(); ++k) {
    const Eigen::Index r = ds.trajectories[static_cast<std::size_t>(trajectories[k])].start;
    s(static_cast<Eigen::Index>(k), 0) = ds.obs.x(r);
    s(static_cast<Eigen::Index>(k), 1) = ds.obs.y(r);
  }
  return s;
}

void run_estimate(const EstimateArgs& a) {
  auto& reg = cli::estimate_method_registry();
  const auto mit = reg.find(a.method);
  if (mit == reg.end()) {
    std::string names;
    for (const auto& [k, v] : reg) names += (names.empty() ? "" : "|") + k;
    F1OPE_THROW(ConfigError, "cli.E501", "--method '", a.method, "': unknown (valid: ", names, ")");
  }
  if (a.targets.empty() == !a.all_eval)
    F1OPE_THROW(ConfigError, "cli.E502", "estimate: pass either --target NAME (repeatable) or --all-eval");
  (void)ope::is::parse_variant(a.variant);  // validate early
  const data::Reward reward = data::parse_reward(a.reward);
  ope::StartGroupOptions gopt;
  gopt.radius = a.radius;
  gopt.min_size = a.min_group;
  if (a.group_fallback == "error")
    gopt.fallback = ope::GroupFallback::kError;
  else if (a.group_fallback == "nearest")
    gopt.fallback = ope::GroupFallback::kNearest;
  else
    F1OPE_THROW(ConfigError, "cli.E503", "--group-fallback '", a.group_fallback, "': must be error|nearest");

  const bool uses_is_inputs = cli::estimate_methods_without_is_inputs().count(a.method) == 0;
  if (uses_is_inputs && a.data.empty())
    F1OPE_THROW(ConfigError, "cli.E511", "--method ", a.method,
                " needs --data (the training dataset: start groups and target log-probs)");
  // Methods without IS inputs (mb, simulation, fqe) read only --eval; --data is then not needed.
  const data::Dataset train = uses_is_inputs ? data::read_dataset(a.data) : data::Dataset{};
  const data::Dataset eval = data::read_dataset(a.eval);
  if (uses_is_inputs) {
    data::check_same_collection({{a.data, &train.meta}, {a.eval, &eval.meta}});
    train.require_log_probs("estimate --method " + a.method);
  }
  std::vector<std::string> targets = a.targets;
  if (a.all_eval) {
    targets = eval.agent_names(data::AgentRole::kEval);
    if (targets.empty())
      F1OPE_THROW(ConfigError, "cli.E504", "--all-eval: ", a.eval, " has no agent with role 'eval'");
  }
  // Training starts, once.
  std::vector<Eigen::Index> all_train(static_cast<std::size_t>(train.num_trajectories()));
  for (std::size_t i = 0; i < all_train.size(); ++i) all_train[i] = static_cast<Eigen::Index>(i);
  const Eigen::MatrixXd train_starts = trajectory_starts(train, all_train);

  std::shared_ptr<const map::TrackMap> track;  // loaded on the first Pure Pursuit target
  const agents::RacelineResolver resolver = [&](const std::string& name) -> const map::Raceline& {
    if (!track) {
      track = data::load_dataset_map(eval.meta, a.map, "estimate (Pure Pursuit target)");
    }
    return track->raceline(name);
  };

  std::cout << "estimate: method " << a.method << " (variant " << a.variant << "), reward " << a.reward << ", gamma "
            << a.gamma << ", ";
  if (uses_is_inputs) std::cout << train.num_trajectories() << " training trajectories, ";
  std::cout << targets.size() << " target agent(s)";
  if (a.bootstrap > 0) std::cout << ", bootstrap " << a.bootstrap << " (seed " << a.seed << ")";
  std::cout << "\n";

  eval::EstimatesFile file = eval::make_estimates_file(a.method, a.variant, a.reward, a.gamma, a.bootstrap, a.seed, a.level);
  std::string diag_csv = "agent,start,group_size,t,n_alive,ess_alive,ess_constant,alive_mass,hazard,survival\n";
  std::string weights_csv = "agent,trajectory,behaviour_agent,termination_index";
  Eigen::Index max_len = 0;
  for (const auto& t : train.trajectories) max_len = std::max(max_len, t.length);
  for (Eigen::Index t = 0; t < max_len; ++t) weights_csv += ",c" + std::to_string(t);
  weights_csv += "\n";

  for (const std::string& name : targets) {
    if (eval.agent_index(name) < 0)
      F1OPE_THROW(ConfigError, "cli.E506", "--target '", name, "': not an agent of ", a.eval);
    const std::vector<Eigen::Index> eval_traj = eval.agent_trajectories(name);
    if (eval_traj.empty())
      F1OPE_THROW(EstimationError, "cli.E507", "--target '", name, "': no evaluation trajectories in ", a.eval);
    const agents::AgentSpec spec = agents::resolve_agent_spec(name);
    const std::unique_ptr<agents::StochasticAgent> agent = agents::make_agent(spec, resolver);
    EstimateContext ctx{a, train, eval, name, *agent, reward, {}, trajectory_starts(eval, eval_traj), {}};
    if (uses_is_inputs) {  // start groups and target log-probs: IS and DR only (estimate_registry.hpp)
      try {
        ctx.groups = ope::group_by_start(train_starts, ctx.eval_starts, gopt);
      } catch (const EstimationError& e) {
        F1OPE_THROW(EstimationError, "cli.E508", "target '", name, "': ", e.what());
      }
      agents::LogProbsX lp;
      agent->log_prob(train.obs, train.actions, &lp);
      ctx.target_log_prob = lp;
      if (ctx.target_log_prob.hasNaN())
        F1OPE_THROW(EstimationError, "cli.E509", "target '", name, "': NaN target log-prob on the training data of ",
                    a.data);
    }
    AgentOutput o = mit->second(ctx);
    diag_csv += o.diagnostics_csv;
    weights_csv += o.weights_csv;
    const auto& e = o.entry;
    std::cout << "  " << std::left << std::setw(62) << name << std::right << std::setw(14) << std::setprecision(6)
              << e.mean;
    if (e.ci_low) std::cout << "  [" << *e.ci_low << ", " << *e.ci_high << "]";
    std::cout << "  (" << e.n_starts << " starts";
    if (e.n_excluded) std::cout << ", " << e.n_excluded << " excluded";
    if (e.status != "ok") std::cout << ", " << e.status;
    std::cout << ")\n";
    file.agents.push_back(o.entry);
  }

  if (!a.out.empty()) {
    if (fs::path(a.out).extension() == ".csv") {
      std::ostringstream os;
      os << "agent,mean,std,ci_low,ci_high,n_starts,n_excluded,status\n";
      for (const auto& e : file.agents)
        os << e.agent << ',' << (std::isfinite(e.mean) ? fmt(e.mean) : std::string()) << ',' << fmt(e.std) << ','
           << (e.ci_low ? fmt(*e.ci_low) : std::string()) << ',' << (e.ci_high ? fmt(*e.ci_high) : std::string())
           << ',' << e.n_starts << ',' << e.n_excluded << ',' << e.status << '\n';
      write_file_atomically(a.out, os.str());
    } else {
      eval::write_estimates(a.out, file);
    }
    std::cout << "wrote " << a.out << "\n";
  }
  if (!a.diagnostics.empty()) {
    write_file_atomically(a.diagnostics, diag_csv);
    std::cout << "wrote " << a.diagnostics << "\n";
  }
  if (!a.dump_weights.empty()) {
    write_file_atomically(a.dump_weights, weights_csv);
    std::cout << "wrote " << a.dump_weights << "\n";
  }
}

F1OPE_REGISTER_COMMANDS(50, [](CLI::App& root) {
  register_is_methods();
  auto args = std::make_shared<EstimateArgs>();
  std::string names;
  for (const auto& [k, v] : cli::estimate_method_registry()) names += (names.empty() ? "" : "|") + k;
  auto* c = root.add_subcommand("estimate", "Off-policy estimates of evaluation agents from training data (§4)");
  c->add_option("--method", args->method, "estimator: " + names)->required();
  c->add_option("--data", args->data, "training (behaviour) dataset, train.h5 (IS and DR methods; not read by mb, simulation, fqe)")
      ->check(CLI::ExistingFile);
  c->add_option("--eval", args->eval, "evaluation dataset, eval.h5 (target agents and their start states)")
      ->required()
      ->check(CLI::ExistingFile);
  c->add_option("--target", args->targets, "target agent name (repeatable)");
  c->add_flag("--all-eval", args->all_eval, "every agent with role eval in --eval");
  c->add_option("--reward", args->reward, "progress|checkpoint|lifetime|min_action")->required();
  c->add_option("--gamma", args->gamma, "discount")->capture_default_str();
  c->add_option("--variant", args->variant, "equations|thesis-code (TPDWIS survival, PHWIS/HPHWIS; DECISIONS.md)")
      ->capture_default_str();
  c->add_option("--logprob-clip", args->logprob_clip, "per-dim log-prob clip 'lo,hi' before summing (thesis code: -7,2)");
  c->add_option("--t-start", args->t_start, "PDWIS (Mean) t_start")->capture_default_str();
  c->add_option("--radius", args->radius, "r_start [m] of the start grouping (§4.3.6)")->capture_default_str();
  c->add_option("--min-group", args->min_group, "minimum trajectories per start group")->capture_default_str();
  c->add_option("--group-fallback", args->group_fallback, "error|nearest (nearest: the --min-group nearest starts)")
      ->capture_default_str();
  c->add_option("--bootstrap", args->bootstrap, "bootstrap resamples for the CI (0 = none)")->capture_default_str();
  c->add_option("--seed", args->seed, "bootstrap seed (mb/simulation: also the rollout seed; fqe/dr-*: also the action-sampling seed)")->capture_default_str();
  c->add_option("--level", args->level, "CI level")->capture_default_str();
  c->add_option("--map", args->map, "map YAML (racelines of Pure Pursuit targets; default: the dataset's map path)");
  c->add_option("--model", args->model, "trained model file (model-based, FQE and DR methods)");
  c->add_option("--world", args->world, "world YAML of --method simulation (default: the built-in sim world)");
  c->add_option("--out", args->out, "estimates file: .json (f1ope.estimates.v1) or .csv");
  c->add_option("--diagnostics", args->diagnostics, "per-step ESS / alive mass / hazard / survival CSV");
  c->add_option("--dump-weights", args->dump_weights, "cumulative log-ratio per training trajectory and step CSV");
  auto params = std::make_shared<std::vector<std::string>>();
  c->add_option("--param", *params, "method-specific setting key=value (repeatable; non-IS methods)");
  c->callback([args, params] {
    for (const std::string& kv : *params) {
      const auto eq = kv.find('=');
      if (eq == std::string::npos || eq == 0)
        F1OPE_THROW(ConfigError, "cli.E510", "--param '", kv, "': expected key=value");
      args->params[kv.substr(0, eq)] = kv.substr(eq + 1);
    }
    run_estimate(*args);
  });
});

}  // namespace
