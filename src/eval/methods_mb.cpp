// Benchmark methods of model-based OPE (thesis §4.1) and the Simulation baseline (§4.1.1): the
// dynamics model is a shared artifact (methods.hpp); per target, one rollout set gives the
// returns of all four rewards (§4.1.6), memoized so the reward jobs share it.
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <iostream>
#include <functional>
#include <limits>

#include "f1ope/core/error.hpp"
#include "f1ope/core/rng.hpp"
#include "f1ope/core/version.hpp"
#include "f1ope/eval/methods.hpp"
#include "f1ope/ope/mb/rollout.hpp"
#include "f1ope/ope/mb/simulation_baseline.hpp"
#include "f1ope/ope/mb/transitions.hpp"
#include "f1ope/sim/world_config.hpp"
#include "methods_internal.hpp"

namespace f1ope::eval {

namespace fs = std::filesystem;
using detail::store_of;

MbSettings mb_settings(const BenchmarkConfig& cfg) {
  MbSettings s;
  s.steps = static_cast<int>(detail::param_int(cfg, "mb_steps", s.steps, 1));
  s.batch = static_cast<int>(detail::param_int(cfg, "mb_batch", s.batch, 1));
  s.lr = detail::param_double(cfg, "mb_lr", s.lr);
  s.weight_decay = detail::param_double(cfg, "mb_weight_decay", s.weight_decay);
  s.hidden = detail::param_widths(cfg, "mb_hidden", s.hidden);
  return s;
}

bool mb_method_kind(const std::string& method, ope::mb::ModelType* type, int* ensemble) {
  std::string base = method;
  int ens = 1;
  if (method == "nm-mse5" || method == "am5" || method == "dm-ll5" || method == "adm5") {
    base = method.substr(0, method.size() - 1);
    ens = 5;
  }
  static const std::vector<std::string> kinds = {"nm-mse", "nm-ll", "dm-mse", "dm-ll", "am", "adm"};
  if (std::find(kinds.begin(), kinds.end(), base) == kinds.end()) return false;
  if (type) *type = ope::mb::parse_model_type(base);
  if (ensemble) *ensemble = ens;
  return true;
}

namespace {

void kind_of(const std::string& method, ope::mb::ModelType* type, int* ensemble) {
  if (!mb_method_kind(method, type, ensemble))
    F1OPE_THROW(ConfigError, "eval.E132", "'", method, "' is not a model-based benchmark method");
}

}  // namespace

std::string dynamics_model_key(const BenchmarkInputs& in, const BenchmarkConfig& cfg, const std::string& method,
                               std::uint64_t seed) {
  ope::mb::ModelType type{};
  int ens = 1;
  kind_of(method, &type, &ens);
  const MbSettings s = mb_settings(cfg);
  return cache_key({"f1ope.benchmark.mb-model.v1", code_identity_of(Family::kModelBased), in.train_hash, ope::mb::to_string(type),
                    std::to_string(ens), std::to_string(seed), std::to_string(s.steps), std::to_string(s.batch),
                    detail::fmt17(s.lr), detail::fmt17(s.weight_decay), detail::join_ints(s.hidden)});
}

std::string dynamics_model_file(const BenchmarkInputs& in, const BenchmarkConfig& cfg, const std::string& method,
                                std::uint64_t seed) {
  return "mb-" + method + "-seed" + std::to_string(seed) + "-" + dynamics_model_key(in, cfg, method, seed) + ".bin";
}

ope::mb::DynamicsModel train_dynamics_model(const BenchmarkInputs& in, const BenchmarkConfig& cfg,
                                            const std::string& method, std::uint64_t seed,
                                            const std::function<void(int, double)>& on_step) {
  ope::mb::ModelType type{};
  int ens = 1;
  kind_of(method, &type, &ens);
  return train_dynamics_model(in, cfg, type, ens, seed, on_step);
}

ope::mb::DynamicsTrainOptions dynamics_train_options(const BenchmarkConfig& cfg, ope::mb::ModelType type, int ens,
                                                     std::uint64_t seed) {
  const MbSettings s = mb_settings(cfg);
  ope::mb::DynamicsTrainOptions opt;
  opt.steps = s.steps;
  opt.batch_size = s.batch;
  opt.ensemble = ens;
  opt.seed = seed;
  opt.hidden = s.hidden;
  opt.adam.lr = s.lr;
  opt.adam.weight_decay = s.weight_decay;
  std::string err;
  if (!opt.validate(&err)) F1OPE_THROW(ConfigError, "eval.E133", "benchmark ", ope::mb::to_string(type), ": ", err);
  return opt;
}

namespace {

// Members [first, first + count) of the (ensemble) model `type` x ens of the config's settings.
ope::mb::DynamicsModel train_members(const BenchmarkInputs& in, const BenchmarkConfig& cfg, ope::mb::ModelType type,
                                     int ens, std::uint64_t seed, int first, int count,
                                     const std::function<void(int, double)>& on_step) {
  ope::mb::DynamicsTrainOptions opt = dynamics_train_options(cfg, type, ens, seed);  // before any data work
  opt.on_step = on_step;
  ArtifactStore& store = store_of(in);
  const auto tr = store.get<ope::mb::Transitions>("mb-transitions:" + in.train_hash, [&] {
    return std::make_shared<const ope::mb::Transitions>(ope::mb::transitions_from_dataset(in.train));
  });
  return ope::mb::DynamicsModel::train_members(type, *tr, opt, first, count);
}

}  // namespace

ope::mb::DynamicsModel train_dynamics_model(const BenchmarkInputs& in, const BenchmarkConfig& cfg,
                                            ope::mb::ModelType type, int ens, std::uint64_t seed,
                                            const std::function<void(int, double)>& on_step) {
  return train_members(in, cfg, type, ens, seed, 0, ens, on_step);
}

ope::mb::DynamicsModel train_dynamics_member(const BenchmarkInputs& in, const BenchmarkConfig& cfg,
                                             const std::string& method, std::uint64_t seed, int member) {
  ope::mb::ModelType type{};
  int ens = 1;
  kind_of(method, &type, &ens);
  return train_members(in, cfg, type, ens, seed, member, 1, {});
}

void put_dynamics_model(const BenchmarkInputs& in, const BenchmarkConfig& cfg, const std::string& method,
                        std::uint64_t seed, const ope::mb::DynamicsModel& model) {
  ArtifactStore& store = store_of(in);
  const fs::path path = store.path_for(dynamics_model_file(in, cfg, method, seed));
  if (!path.empty()) model.save(path);
  (void)store.get<ope::mb::DynamicsModel>("mb-model:" + dynamics_model_key(in, cfg, method, seed),
                                          [&] { return std::make_shared<const ope::mb::DynamicsModel>(model); });
}

std::shared_ptr<const ope::mb::DynamicsModel> dynamics_model_artifact(const BenchmarkInputs& in,
                                                                      const BenchmarkConfig& cfg,
                                                                      const std::string& method, std::uint64_t seed) {
  ArtifactStore& store = store_of(in);
  if (!cfg.model.empty()) {  // a given model file (`model`): loaded once per path, its kind checked
    auto m = store.get<ope::mb::DynamicsModel>("mb-file:" + cfg.model, [&] {
      return std::make_shared<const ope::mb::DynamicsModel>(ope::mb::DynamicsModel::load(cfg.model));
    });
    ope::mb::ModelType type{};
    int ens = 1;
    if (mb_method_kind(method, &type, &ens) && (m->type() != type || m->ensemble_size() != ens))
      F1OPE_THROW(ConfigError, "eval.E1508", "model ", cfg.model, " is a ", ope::mb::to_string(m->type()), " x",
                  m->ensemble_size(), " model, not one of method '", method, "'");
    return m;
  }
  const std::string key = dynamics_model_key(in, cfg, method, seed);
  return store.get<ope::mb::DynamicsModel>("mb-model:" + key, [&] {
    const fs::path path = store.path_for(dynamics_model_file(in, cfg, method, seed));
    std::error_code ec;
    if (!path.empty() && fs::is_regular_file(path, ec)) {
      try {
        auto m = std::make_shared<const ope::mb::DynamicsModel>(ope::mb::DynamicsModel::load(path));
        ope::mb::ModelType type{};
        int ens = 1;
        kind_of(method, &type, &ens);
        if (m->type() != type || m->ensemble_size() != ens)
          F1OPE_THROW(IoError, "eval.E1436", "model cache entry ", path.string(), ": holds a ",
                      ope::mb::to_string(m->type()), " model with ", m->ensemble_size(), " member(s), expected ",
                      method);
        store.count("loaded:mb");
        return m;
      } catch (const std::exception& e) {  // unreadable, corrupt or foreign: never trusted, never fatal
        std::cerr << "f1ope: warning: ignoring model cache entry (it is retrained): " << e.what() << "\n";
      }
    }
    auto m = std::make_shared<const ope::mb::DynamicsModel>(train_dynamics_model(in, cfg, method, seed));
    store.count("trained:mb");
    if (!path.empty()) m->save(path);  // atomic: concurrent machines just rename over each other
    return m;
  });
}

namespace {

// Rollout settings (params.rollout_*, sim_world) of one target.
ope::mb::RolloutOptions rollout_options(const BenchmarkInputs& in, const BenchmarkConfig& cfg, const std::string& target,
                                        std::uint64_t seed) {
  ope::mb::RolloutOptions o;
  o.gamma = cfg.gamma;
  o.horizon = static_cast<int>(detail::param_int(cfg, "rollout_horizon", o.horizon, 1));
  o.batch_size = static_cast<int>(detail::param_int(cfg, "rollout_batch", o.batch_size, 1));
  const int j = in.eval.agent_index(target);
  o.seed = derive_seed(seed, static_cast<std::uint64_t>(std::max(0, j)), 0);  // as `estimate --method mb`
  return o;
}

std::string rollout_text(const ope::mb::RolloutOptions& o) {
  return "h=" + std::to_string(o.horizon) + ";b=" + std::to_string(o.batch_size) + ";g=" + detail::fmt17(o.gamma) +
         ";s=" + std::to_string(o.seed);
}

}  // namespace

AgentEstimateEntry rollout_entry(const std::string& agent, const Eigen::MatrixXd& returns, data::Reward reward,
                                 int bootstrap, double level, std::uint64_t seed, int agent_index) {
  Eigen::Index col = 0;
  for (Eigen::Index c = 0; c < static_cast<Eigen::Index>(data::kAllRewards.size()); ++c)
    if (data::kAllRewards[static_cast<std::size_t>(c)] == reward) col = c;
  const Eigen::VectorXd g = returns.col(col);
  const Eigen::Index n = g.size();
  AgentEstimateEntry e;
  e.agent = agent;
  e.n_starts = static_cast<int>(n);
  // Plain loops, as ope::mb::RolloutResult::mean / stddev (same rounding as the CLI always had).
  double sum = 0.0, ss = 0.0;
  for (Eigen::Index i = 0; i < n; ++i) sum += g(i);
  e.mean = n > 0 ? sum / static_cast<double>(n) : 0.0;
  for (Eigen::Index i = 0; i < n; ++i) ss += (g(i) - e.mean) * (g(i) - e.mean);
  e.std = n > 0 ? std::sqrt(ss / static_cast<double>(n)) : 0.0;
  e.status = std::isfinite(e.mean) ? "ok" : "non-finite";
  const int B = bootstrap;
  if (B > 0 && n > 0) {
    const auto j = static_cast<std::uint64_t>(std::max(0, agent_index));
    std::vector<double> means(static_cast<std::size_t>(B));
    for (int b = 0; b < B; ++b) {
      Rng rng(derive_seed(derive_seed(seed, j, 1), static_cast<std::uint64_t>(b)));
      double s = 0.0;
      for (Eigen::Index i = 0; i < n; ++i) s += g(static_cast<Eigen::Index>(rng.uniform() * static_cast<double>(n)) % n);
      means[static_cast<std::size_t>(b)] = s / static_cast<double>(n);
    }
    std::sort(means.begin(), means.end());
    // Percentile CI (linear interpolation between order statistics).
    const auto q = [&](double p) {
      const double h = p * static_cast<double>(B - 1);
      const auto lo = static_cast<std::size_t>(std::floor(h));
      const std::size_t hi = std::min(lo + 1, means.size() - 1);
      return means[lo] + (h - static_cast<double>(lo)) * (means[hi] - means[lo]);
    };
    e.ci_low = q((1.0 - level) / 2.0);
    e.ci_high = q(1.0 - (1.0 - level) / 2.0);
  }
  return e;
}

namespace {

AgentEstimateEntry job_rollout_entry(const BenchmarkInputs& in, const BenchmarkConfig& cfg, const Job& job,
                                     const std::string& target, const Eigen::MatrixXd& returns) {
  return eval::rollout_entry(target, returns, data::parse_reward(job.reward), cfg.bootstrap, cfg.level, job.seed,
                             in.eval.agent_index(target));
}

EstimatesFile new_file(const BenchmarkConfig& cfg, const Job& job) {
  return make_estimates_file(job.method, cfg.variant, job.reward, cfg.gamma, cfg.bootstrap, job.seed, cfg.level);
}

EstimatesFile run_mb_job(const BenchmarkInputs& in, const BenchmarkConfig& cfg, const Job& job) {
  (void)data::parse_reward(job.reward);
  const std::vector<std::string> targets = detail::job_targets(in, job);
  const auto model = dynamics_model_artifact(in, cfg, job.method, job.seed);
  const std::string model_key =
      cfg.model.empty() ? dynamics_model_key(in, cfg, job.method, job.seed) : "file:" + cfg.model;
  const auto track = detail::benchmark_track(in);
  // Lidar beams and Eq. 3.5 cone of the cast rays: the collection world (rollout_world, else
  // `world`; both empty = the world the eval dataset records), as FQE's casts.
  const std::string world_path = detail::param_string(cfg, "rollout_world", cfg.world);
  const auto world = detail::collection_world(in, world_path);
  EstimatesFile file = new_file(cfg, job);
  for (const std::string& name : targets) {
    ope::mb::RolloutOptions o = rollout_options(in, cfg, name, job.seed);
    o.lidar = world->lidar;
    o.cone = world->cone;
    const std::string key = cache_key({"mb-rollout", model_key, world_path, name, rollout_text(o)});
    const auto returns = store_of(in).get<Eigen::MatrixXd>(key, [&] {
      const auto agent = detail::make_target_agent(name, track);
      const auto est = ope::mb::estimate_model_based(*model, *agent, in.eval, *track, o);
      store_of(in).count("rollouts:mb");
      return std::make_shared<const Eigen::MatrixXd>(est.result.returns);
    });
    file.agents.push_back(job_rollout_entry(in, cfg, job, name, *returns));
  }
  return file;
}

// Simulation baseline: the same rollouts in the idealised world (sim_world; "" = built-in sim).
EstimatesFile run_simulation_job(const BenchmarkInputs& in, const BenchmarkConfig& cfg, const Job& job) {
  (void)data::parse_reward(job.reward);
  const std::vector<std::string> targets = detail::job_targets(in, job);
  const auto track = detail::benchmark_track(in);
  const std::string world_path = detail::param_string(cfg, "sim_world", "");
  const auto world = detail::world_artifact(in, world_path);
  EstimatesFile file = new_file(cfg, job);
  for (const std::string& name : targets) {
    const ope::mb::RolloutOptions o = rollout_options(in, cfg, name, job.seed);
    const std::string key =
        cache_key({"sim-rollout", code_identity_of(Family::kSimulation), in.data_hash, world_path, name, rollout_text(o)});
    const auto returns = store_of(in).get<Eigen::MatrixXd>(key, [&] {
      const auto agent = detail::make_target_agent(name, track);
      const auto est = ope::mb::estimate_simulation(*world, track, *agent, in.eval, o);
      store_of(in).count("rollouts:simulation");
      return std::make_shared<const Eigen::MatrixXd>(est.result.returns);
    });
    file.agents.push_back(job_rollout_entry(in, cfg, job, name, *returns));
  }
  return file;
}

}  // namespace

namespace detail {

namespace {

std::vector<SettingSpec> rollout_specs() {
  const ope::mb::RolloutOptions r;
  return {param_spec("rollout_horizon", SettingType::kInt, std::to_string(r.horizon), 1, 1e6,
                     "max steps per rollout (§4.1.6, Eq. 3.5 truncation)"),
          param_spec("rollout_batch", SettingType::kInt, std::to_string(r.batch_size), 1, 1e6,
                     "rollouts per chunk (memory / speed only)")};
}

SettingSpec rollout_world_spec() {
  return param_spec("rollout_world", SettingType::kString, "", -std::numeric_limits<double>::infinity(),
                    std::numeric_limits<double>::infinity(),
                    "world YAML whose lidar and Eq. 3.5 cone the rollouts use (\"\" = `world`)");
}

std::vector<SettingSpec> mb_specs() {
  const MbSettings m;
  std::vector<SettingSpec> v = {
      param_spec("mb_steps", SettingType::kInt, std::to_string(m.steps), 1, 1e9, "dynamics-model Adam steps (§4.1.2)"),
      param_spec("mb_batch", SettingType::kInt, std::to_string(m.batch), 1, 1e9, "transitions per step"),
      param_spec("mb_lr", SettingType::kDouble, fmt17(m.lr), 0, 1e3, "Adam learning rate"),
      param_spec("mb_weight_decay", SettingType::kDouble, fmt17(m.weight_decay), 0, 1e3, "Adam L2 weight decay"),
      param_spec("mb_hidden", SettingType::kIntList, join_ints(m.hidden), 1, 1e6, "hidden layer widths"),
      rollout_world_spec(), seeds_spec("mb_seeds")};
  for (auto& r : rollout_specs()) v.push_back(r);
  return v;
}

}  // namespace

void add_mb_methods(std::vector<MethodInfo>& out) {
  {
    MethodInfo sim;
    sim.name = "simulation";
    sim.display = "Simulation";
    sim.family = Family::kSimulation;
    sim.doc = "rollouts of the target in the idealised simulator from the eval starts (§4.1.1 baseline)";
    std::vector<SettingSpec> more = rollout_specs();
    more.push_back(param_spec("sim_world", SettingType::kString, "", -std::numeric_limits<double>::infinity(),
                              std::numeric_limits<double>::infinity(),
                              "world YAML of the simulator (\"\" = the built-in sim world)"));
    sim.settings = settings_of({"gamma", "bootstrap", "level"}, more);
    sim.run = run_simulation_job;
    out.push_back(std::move(sim));
  }
  struct Entry {
    const char* name;
    const char* display;
    const char* doc;
  };
  const Entry entries[] = {
      {"nm-mse", "NM(MSE)", "naive model, MSE loss (Table 4.1)"},
      {"nm-ll", "NM(LL)", "naive model, Gaussian log-likelihood loss (Table 4.1)"},
      {"dm-mse", "DM(MSE)", "delta model, MSE loss (Table 4.1)"},
      {"dm-ll", "DM(LL)", "delta model, log-likelihood loss (Table 4.1)"},
      {"am", "AM", "autoregressive model (Table 4.1)"},
      {"adm", "ADM", "autoregressive delta model (Table 4.1)"},
      {"nm-mse5", "NM(MSE)(5)", "ensemble of 5 NM(MSE) on bootstrap resamples"},
      {"am5", "AM(5)", "ensemble of 5 AM"},
      {"dm-ll5", "DM(LL)(5)", "ensemble of 5 DM(LL)"},
      {"adm5", "ADM(5)", "ensemble of 5 ADM"},
  };
  int order = 0;
  for (const Entry& e : entries) {
    MethodInfo m;
    m.name = e.name;
    m.display = e.display;
    m.family = Family::kModelBased;
    m.order = order++;
    m.doc = std::string(e.doc) + ": rollouts of the target in the trained dynamics model (§4.1.6)";
    m.settings = settings_of({"gamma", "bootstrap", "level", "world", "model"}, mb_specs());
    m.seeds_setting = "mb_seeds";
    m.needs.training_data = true;
    m.needs.artifact = "dynamics-model";
    m.run = run_mb_job;
    out.push_back(std::move(m));
  }
  MethodInfo any;
  any.name = "mb";
  any.display = "MB";
  any.family = Family::kModelBased;
  any.order = order;
  any.doc = "rollouts in a given dynamics-model file of any kind (`model` = a train-dynamics output)";
  std::vector<SettingSpec> more = rollout_specs();
  more.push_back(rollout_world_spec());
  any.settings = settings_of({"gamma", "bootstrap", "level", "world", "model"}, more);
  any.needs.artifact = "dynamics-model";
  any.needs.artifact_file_required = true;
  any.run = run_mb_job;
  out.push_back(std::move(any));
}

}  // namespace detail
}  // namespace f1ope::eval
