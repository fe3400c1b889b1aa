// `f1ope_cli estimate`: off-policy estimates of evaluation agents, a view over the library's
// method registry (eval/registry.hpp). Every registered method runs here under the name and with
// the settings it has in `benchmark` (one job per target agent through eval::run_method), so both
// give the same numbers for the same settings and seed.
//
// Settings: the flags below are the common settings (--gamma, --variant, --radius, ...); method
// settings come through `--set KEY=VALUE` with the keys of a profile's params (`--set
// fqe_steps=2000`, `--set params.fqe_steps=2000` alike; `f1ope_cli methods` lists them). Methods
// with a trained artifact (MB, FQE, DR) train it in-process (cached per run; under --models DIR
// across runs, as the benchmark's <out>/models) unless --model FILE gives one.
// IS extras: --diagnostics (per-step ESS / alive mass / hazard / survival) and --dump-weights
// (cumulative log-ratios).
#include <algorithm>
#include <cmath>
#include <iomanip>
#include <iostream>
#include <map>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include "command_registry.hpp"
#include "f1ope/core/atomic_file.hpp"
#include "f1ope/core/error.hpp"
#include "f1ope/data/dataset.hpp"
#include "f1ope/data/dataset_set.hpp"
#include "f1ope/data/start_states.hpp"
#include "f1ope/agents/policy_family.hpp"
#include "f1ope/eval/benchmark.hpp"
#include "f1ope/eval/job_cache.hpp"
#include "f1ope/eval/methods.hpp"
#include "f1ope/eval/metrics.hpp"
#include "f1ope/eval/registry.hpp"
#include "f1ope/ope/is/estimators.hpp"
#include "f1ope/ope/is/evaluation.hpp"
#include "f1ope/ope/trajectory_batch.hpp"
#include "settings_options.hpp"

namespace {

using namespace f1ope;
namespace fs = std::filesystem;

/// Parsed `estimate` flags.
struct EstimateArgs {
  std::string method, data, eval, reward, out, diagnostics, dump_weights, map, models, starts = "eval";
  std::vector<std::string> targets;
  bool all_eval = false;
  std::uint64_t seed = 0;
  cli::SettingFlags settings;
};

std::string fmt(double v) {
  std::ostringstream os;
  os << std::setprecision(17) << v;
  return os.str();
}

/// --diagnostics and --dump-weights rows of one IS target.
void is_extras(const eval::BenchmarkInputs& in, const eval::BenchmarkConfig& cfg, const eval::Job& job,
               std::string* diag_csv, std::string* weights_csv) {
  namespace is = ope::is;
  const data::Reward reward = data::parse_reward(job.reward);
  const is::Variant variant = is::parse_variant(cfg.variant);
  for (const eval::TargetInputs& t : eval::prepare_targets(in, cfg, job)) {
    const ope::TrajectoryBatch batch = eval::target_batch(in, cfg, t, reward);
    std::ostringstream os;
    std::map<ope::RowSet, is::StepDiagnostics> cache;
    for (std::size_t s = 0; s < t.groups.size(); ++s) {
      auto it = cache.find(t.groups[s]);
      if (it == cache.end()) it = cache.emplace(t.groups[s], is::step_diagnostics(batch.subset(t.groups[s]), variant)).first;
      const is::StepDiagnostics& d = it->second;
      for (Eigen::Index k = 0; k < d.n_alive.size(); ++k)
        os << t.name << ',' << s << ',' << t.groups[s].size() << ',' << k << ',' << d.n_alive(k) << ','
           << fmt(d.ess_alive(k)) << ',' << fmt(d.ess_constant(k)) << ',' << fmt(d.alive_mass(k)) << ','
           << fmt(d.hazard(k)) << ',' << fmt(d.survival(k)) << '\n';
    }
    *diag_csv += os.str();
    std::ostringstream ws;
    const Eigen::MatrixXd c = is::cumulative_log_ratio(batch);
    for (Eigen::Index i = 0; i < batch.size(); ++i) {
      const auto& info = in.train.trajectories[static_cast<std::size_t>(i)];
      ws << t.name << ',' << i << ',' << in.train.agents[static_cast<std::size_t>(info.agent_id)].name << ','
         << batch.termination_index(i);
      for (Eigen::Index k = 0; k < batch.horizon(); ++k) {
        ws << ',';
        if (k <= batch.termination_index(i)) ws << fmt(c(i, k));
      }
      ws << '\n';
    }
    *weights_csv += ws.str();
  }
}

void write_estimates_csv(const std::string& path, const eval::EstimatesFile& file) {
  std::ostringstream os;
  os << "agent,mean,std,ci_low,ci_high,n_starts,n_excluded,status\n";
  for (const auto& e : file.agents)
    os << e.agent << ',' << (std::isfinite(e.mean) ? fmt(e.mean) : std::string()) << ',' << fmt(e.std) << ','
       << (e.ci_low ? fmt(*e.ci_low) : std::string()) << ',' << (e.ci_high ? fmt(*e.ci_high) : std::string()) << ','
       << e.n_starts << ',' << e.n_excluded << ',' << e.status << '\n';
  write_file_atomically(path, os.str());
}

void run_estimate(const EstimateArgs& a) {
  const eval::MethodInfo& method = eval::find_method(a.method);
  if (a.targets.empty() == !a.all_eval)
    F1OPE_THROW(ConfigError, "cli.E502", "estimate: pass either --target NAME (repeatable) or --all-eval");
  eval::BenchmarkConfig cfg;
  cfg.world.clear();  // estimate: MB rollouts use the built-in sensors unless --world / --set world=
  a.settings.apply(cfg);
  eval::validate_settings(cfg);
  for (std::string key : a.settings.sets) {  // one method: a --set it does not read is a mistake
    key = key.substr(0, key.find('='));
    if (key.rfind("params.", 0) == 0) key = key.substr(7);
    if (!eval::is_param_key(key)) continue;  // a top-level key (validated by apply_override)
    std::vector<std::string> reads;
    for (const auto& s : method.settings)
      if (s.param) reads.push_back(s.key);
    if (std::find(reads.begin(), reads.end(), key) == reads.end() && key != method.seeds_setting) {
      std::string list;
      for (const auto& r : reads) list += (list.empty() ? "" : ", ") + r;
      F1OPE_THROW(ConfigError, "cli.E1513", "--set ", key, ": not a setting of method ", method.name,
                  eval::did_you_mean(key, reads), " (it reads: ", list.empty() ? "no params" : list, ")");
    }
  }
  const data::Reward reward = data::parse_reward(a.reward);
  const bool is_extras_wanted = !a.diagnostics.empty() || !a.dump_weights.empty();
  if (is_extras_wanted && method.family != eval::Family::kIs)
    F1OPE_THROW(ConfigError, "cli.E1510", "--diagnostics / --dump-weights: only for IS methods, not ", method.name);
  if (method.needs.training_data && a.data.empty())
    F1OPE_THROW(ConfigError, "cli.E511", "--method ", method.name, " needs --data (the training dataset",
                method.needs.start_groups ? ": start groups and target log-probs)" : ": it trains its model)");
  const data::StartSet start_set = data::parse_start_set(a.starts);
  if (start_set == data::StartSet::kEval && a.eval.empty())
    F1OPE_THROW(ConfigError, "cli.E1770", "estimate: needs --eval FILE (or --starts behaviour|track with --data)");
  const bool never_driven = start_set != data::StartSet::kEval;
  std::vector<std::string> targets = a.targets;
  eval::BenchmarkInputs in;
  if (never_driven) {
    // A policy never driven (issue 19): its starts come from the behaviour data.
    if (a.all_eval) F1OPE_THROW(ConfigError, "cli.E1770", "--starts ", a.starts, ": pass --target, not --all-eval");
    if (a.data.empty())
      F1OPE_THROW(ConfigError, "cli.E1770", "--starts ", a.starts, ": needs --data (the behaviour data the starts come from)");
    if (!a.eval.empty())
      F1OPE_THROW(ConfigError, "cli.E1770", "--starts ", a.starts, ": the starts replace --eval; drop --eval ", a.eval);
    in = eval::load_dataset_inputs(a.data, fs::path(), a.map);
    for (std::string& t : targets) t = agents::canonical_policy_name(t);  // names or YAML spec files
    in.eval = data::start_states_dataset(in.train, targets, start_set);
    std::string names;
    for (const auto& t : targets) names += t + ";";
    in.data_hash = eval::cache_key({in.train_hash, in.eval.meta.split, names, a.map});
  } else {
    in = eval::load_dataset_inputs(method.needs.training_data ? fs::path(a.data) : fs::path(), a.eval, a.map);
    if (method.needs.training_data) data::check_same_collection({{a.data, &in.train.meta}, {a.eval, &in.eval.meta}});
  }
  in.artifacts = std::make_shared<eval::ArtifactStore>(a.models);
  if (method.needs.start_groups) in.train.require_log_probs("estimate --method " + method.name);
  if (a.all_eval) {
    targets = in.eval.agent_names(data::AgentRole::kEval);
    if (targets.empty()) F1OPE_THROW(ConfigError, "cli.E504", "--all-eval: ", a.eval, " has no agent with role 'eval'");
  }
  std::cout << "estimate: method " << method.name << " (" << eval::family_name(method.family) << "), reward "
            << a.reward << ", gamma " << cfg.gamma << ", ";
  if (method.needs.training_data) std::cout << in.train.num_trajectories() << " training trajectories, ";
  std::cout << targets.size() << " target agent(s), start set " << data::start_set_name(start_set);
  if (never_driven) std::cout << " (" << in.eval.num_trajectories() / static_cast<Eigen::Index>(targets.size()) << " starts)";
  if (cfg.bootstrap > 0) std::cout << ", bootstrap " << cfg.bootstrap << " (seed " << a.seed << ")";
  std::cout << "\n" << std::flush;

  eval::EstimatesFile file = eval::make_estimates_file(method.name, cfg.variant, data::reward_name(reward), cfg.gamma,
                                                       cfg.bootstrap, a.seed, cfg.level);
  file.start_set = data::start_set_name(start_set);
  std::string diag_csv = "agent,start,group_size,t,n_alive,ess_alive,ess_constant,alive_mass,hazard,survival\n";
  std::string weights_csv = "agent,trajectory,behaviour_agent,termination_index";
  Eigen::Index max_len = 0;
  for (const auto& t : in.train.trajectories) max_len = std::max(max_len, t.length);
  for (Eigen::Index t = 0; t < max_len; ++t) weights_csv += ",c" + std::to_string(t);
  weights_csv += "\n";

  for (const std::string& name : targets) {
    if (in.eval.agent_index(name) < 0)
      F1OPE_THROW(ConfigError, "cli.E506", "--target '", name, "': not an agent of ", a.eval,
                  " (a policy without evaluation runs: --starts behaviour or --starts track)");
    if (in.eval.agent_trajectories(name).empty())
      F1OPE_THROW(EstimationError, "cli.E507", "--target '", name, "': no evaluation trajectories in ", a.eval);
    const eval::Job job{method.name, data::reward_name(reward), name, a.seed};
    const eval::EstimatesFile one = eval::run_method(in, cfg, job);
    if (is_extras_wanted) is_extras(in, cfg, job, &diag_csv, &weights_csv);
    for (const auto& e : one.agents) {
      std::cout << "  " << std::left << std::setw(62) << e.agent << std::right << std::setw(14) << std::setprecision(6)
                << e.mean;
      if (e.ci_low) std::cout << "  [" << *e.ci_low << ", " << *e.ci_high << "]";
      std::cout << "  (" << e.n_starts << " starts";
      if (e.n_excluded) std::cout << ", " << e.n_excluded << " excluded";
      if (e.status != "ok") std::cout << ", " << e.status;
      std::cout << ")\n";
      file.agents.push_back(e);
    }
  }
  if (!a.out.empty()) {
    if (fs::path(a.out).extension() == ".csv")
      write_estimates_csv(a.out, file);
    else
      eval::write_estimates(a.out, file);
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
  auto args = std::make_shared<EstimateArgs>();
  std::string names;
  for (const std::string& n : eval::benchmark_methods()) names += (names.empty() ? "" : "|") + n;
  auto* c = root.add_subcommand("estimate", "Off-policy estimates of evaluation agents (§4; `f1ope_cli methods`)");
  c->add_option("--method", args->method, "registered method (or its display name): " + names)->required();
  c->add_option("--data", args->data, "training (behaviour) dataset, train.h5 (methods that need training data)")
      ->check(CLI::ExistingFile);
  c->add_option("--eval", args->eval, "evaluation dataset, eval.h5 (target agents and their start states; --starts eval)")
      ->check(CLI::ExistingFile);
  c->add_option("--target", args->targets,
                "target policy (repeatable): an agent of --eval, or with --starts behaviour|track any policy name or "
                "YAML spec file of a registered family (`f1ope_cli policies`)");
  c->add_option("--starts", args->starts,
                "start states: eval (the target's evaluation trajectories in --eval), behaviour (every training "
                "trajectory's start in --data), track (one per start point of the track, from --data)")
      ->capture_default_str();
  c->add_flag("--all-eval", args->all_eval, "every agent with role eval in --eval");
  c->add_option("--reward", args->reward, "progress|checkpoint|lifetime|min_action")->required();
  c->add_option("--seed", args->seed, "job seed (model training, rollouts, action sampling, bootstrap)")
      ->capture_default_str();
  c->add_option("--map", args->map, "map YAML (racelines, ray casts; default: the dataset's map path)");
  c->add_option("--models", args->models, "directory caching the trained models across runs (default: none)");
  c->add_option("--out", args->out, "estimates file: .json (f1ope.estimates.v1) or .csv");
  c->add_option("--diagnostics", args->diagnostics, "IS: per-step ESS / alive mass / hazard / survival CSV");
  c->add_option("--dump-weights", args->dump_weights, "IS: cumulative log-ratio per training trajectory and step CSV");
  args->settings.add_to(c, /*with_set=*/true);
  c->callback([args] { run_estimate(*args); });
});

}  // namespace
