// Benchmark methods fqe-l2 / fqe-dd (thesis §4.2, Eq. 2.6) and dr-is / dr-pdis / dr-wis /
// dr-tpdwis (§4.4, Eq. 4.25-4.26): the FQE model of (variant, reward, target, seed) is a shared
// artifact (methods.hpp); the DR methods reuse the FQE-DD model of the same (reward, target,
// seed) and share its Q / V values, so only the IS step differs between them.
#include <cmath>
#include <limits>
#include <optional>
#include <filesystem>
#include <iostream>

#include "f1ope/core/atomic_file.hpp"
#include "f1ope/core/error.hpp"
#include "f1ope/core/version.hpp"
#include "f1ope/eval/methods.hpp"
#include "f1ope/map/lidar.hpp"
#include "f1ope/map/track_map.hpp"
#include "f1ope/ope/dr/dr.hpp"
#include "f1ope/ope/fqe/bootstrap.hpp"
#include "f1ope/ope/fqe/f1tenth.hpp"
#include "f1ope/ope/trajectory_batch.hpp"
#include "methods_internal.hpp"

namespace f1ope::eval {

namespace fs = std::filesystem;
using detail::store_of;

FqeSettings fqe_settings(const BenchmarkConfig& cfg) {
  FqeSettings s;
  s.steps = detail::param_int(cfg, "fqe_steps", s.steps, 1);
  s.batch = static_cast<int>(detail::param_int(cfg, "fqe_batch", s.batch, 1));
  s.lr = detail::param_double(cfg, "fqe_lr", s.lr);
  s.weight_decay = detail::param_double(cfg, "fqe_weight_decay", s.weight_decay);
  s.hidden = detail::param_widths(cfg, "fqe_hidden", s.hidden);
  s.tau = detail::param_double(cfg, "fqe_tau", s.tau);
  s.n_actions = static_cast<int>(detail::param_int(cfg, "fqe_n_actions", s.n_actions, 1));
  s.checkpoint_every = detail::param_int(cfg, "fqe_checkpoint_every", s.checkpoint_every, 0);
  s.features = fqe_feature_set(cfg);
  return s;
}

ope::fqe::FeatureSet fqe_feature_set(const BenchmarkConfig& cfg) {
  try {
    return ope::fqe::parse_feature_set(detail::param_string(cfg, "fqe_features", "table-4.2"));
  } catch (const ConfigError& e) {
    F1OPE_THROW(ConfigError, "eval.E1606", "benchmark config 'params.fqe_features': ", e.what());
  }
}

std::string fqe_model_key(const BenchmarkInputs& in, const BenchmarkConfig& cfg, ope::fqe::Variant variant,
                          const std::string& reward, const std::string& target, std::uint64_t seed) {
  const FqeSettings s = fqe_settings(cfg);
  const std::string map = !in.map_path.empty() ? in.map_path : in.eval.meta.map_path;
  return cache_key({"f1ope.benchmark.fqe-model.v3", code_identity_of(Family::kFqe), in.train_hash, map,
                    map::to_string(detail::cast_lidar_config(in, cfg)), ope::fqe::to_string(variant), reward,
                    target, std::to_string(seed), std::to_string(s.steps), std::to_string(s.batch), detail::fmt17(s.lr),
                    detail::fmt17(s.weight_decay), detail::join_ints(s.hidden), detail::fmt17(s.tau),
                    detail::fmt17(cfg.gamma), ope::fqe::to_string(s.features)});
}

std::string fqe_model_file(const BenchmarkInputs& in, const BenchmarkConfig& cfg, ope::fqe::Variant variant,
                           const std::string& reward, const std::string& target, std::uint64_t seed) {
  return "fqe-" + ope::fqe::to_string(variant) + "-" + reward + "-seed" + std::to_string(seed) + "-" +
         fqe_model_key(in, cfg, variant, reward, target, seed) + ".bin";
}

namespace {

// Noise-free 54-ray lidar on the benchmark map with the collection world's beam fan
// (thesis_code_differences.md §2.2, §8: FQE next actions and start actions).
std::shared_ptr<const map::Lidar> lidar_artifact(const BenchmarkInputs& in, const BenchmarkConfig& cfg) {
  const auto track = detail::benchmark_track(in);
  const map::LidarConfig fan = detail::cast_lidar_config(in, cfg);
  return store_of(in).get<map::Lidar>("lidar:" + track->yaml.string() + ":" + map::to_string(fan), [&] {
    return std::make_shared<const map::Lidar>(fan, track->grid, track->dist);
  });
}

std::shared_ptr<const ope::fqe::F1tenthFeatures> fqe_features(const BenchmarkInputs& in, ope::fqe::FeatureSet set) {
  return store_of(in).get<ope::fqe::F1tenthFeatures>("fqe-features:" + in.train_hash + ":" + to_string(set), [&] {
    return std::make_shared<const ope::fqe::F1tenthFeatures>(ope::fqe::fit_f1tenth_features(in.train, set));
  });
}

std::shared_ptr<const ope::fqe::TransitionSet> fqe_transitions(const BenchmarkInputs& in, const std::string& reward,
                                                               ope::fqe::FeatureSet set) {
  const auto features = fqe_features(in, set);
  const std::string key = "fqe-transitions:" + in.train_hash + ":" + reward + ":" + to_string(set);
  return store_of(in).get<ope::fqe::TransitionSet>(key, [&] {
    return std::make_shared<const ope::fqe::TransitionSet>(
        ope::fqe::make_transitions(in.train, data::parse_reward(reward), *features));
  });
}

std::shared_ptr<const sim::ObservationBatch> next_obs(const BenchmarkInputs& in) {
  return store_of(in).get<sim::ObservationBatch>("next-obs:" + in.train_hash, [&] {
    return std::make_shared<const sim::ObservationBatch>(ope::fqe::next_observations(in.train));
  });
}

// Next observations with their scans replaced by the noise-free ray cast at the logged pose (§8),
// shared by every FQE training (what make_agent_sampler(agent, obs, features, &lidar) computes per call).
std::shared_ptr<const sim::ObservationBatch> cast_next_obs(const BenchmarkInputs& in, const BenchmarkConfig& cfg) {
  const auto lidar = lidar_artifact(in, cfg);
  const auto track = detail::benchmark_track(in);
  const std::string key = "next-obs-cast:" + in.train_hash + ":" + track->yaml.string() + ":" + map::to_string(lidar->config());
  return store_of(in).get<sim::ObservationBatch>(key, [&] {
    auto obs = std::make_shared<sim::ObservationBatch>(*next_obs(in));
    const Eigen::Index n = obs->size();
    PosesX poses(n, 3);
    for (Eigen::Index i = 0; i < n; ++i) poses.row(i) << obs->x(i), obs->y(i), obs->theta(i);
    RangesXf rays(n, sim::kNumRays);
    map::cast_preprocessed(*lidar, poses, rays);
    obs->scans = rays;
    return std::shared_ptr<const sim::ObservationBatch>(obs);
  });
}

}  // namespace

namespace {
std::shared_ptr<const FqeArtifact> fqe_file_artifact(const BenchmarkInputs& in, const std::string& path) {
  return store_of(in).get<FqeArtifact>("fqe-file:" + path, [&] {
    ope::fqe::F1tenthFqeFile file = ope::fqe::load_f1tenth_fqe(path);
    auto art = std::make_shared<FqeArtifact>();
    art->model = std::move(file.model);
    art->features = std::move(file.features);
    art->info = file.info;
    art->map = file.bundle.has_attribute("map") ? file.bundle.attribute("map") : std::string();
    return std::shared_ptr<const FqeArtifact>(art);
  });
}
}  // namespace

std::shared_ptr<const FqeArtifact> train_fqe_model(const BenchmarkInputs& in, const BenchmarkConfig& cfg,
                                                   ope::fqe::Variant variant, const std::string& reward,
                                                   const std::string& target, std::uint64_t seed,
                                                   const fs::path& path,
                                                   const std::function<void(long long, double)>& on_step,
                                                   bool keep_checkpoint) {
  const FqeSettings s = fqe_settings(cfg);
  ope::fqe::FqeOptions opt;
  opt.variant = variant;
  opt.hidden = s.hidden;
  opt.gamma = cfg.gamma;
  opt.lr = s.lr;
  opt.weight_decay = s.weight_decay;
  opt.batch_size = s.batch;
  opt.num_steps = s.steps;
  opt.tau = s.tau;
  opt.checkpoint_every = s.checkpoint_every;
  std::string err;
  if (!opt.validate(&err)) F1OPE_THROW(ConfigError, "eval.E134", "benchmark fqe-", ope::fqe::to_string(variant), ": ", err);
  const auto features = fqe_features(in, s.features);
  const auto tr = fqe_transitions(in, reward, s.features);
  const auto track = detail::benchmark_track(in);
  const auto agent = detail::make_target_agent(target, track);
  opt.sampler_id = ope::fqe::f1tenth_sampler_id(agent->name(), map::track_map_hash(*track), s.features);
  const ope::fqe::ActionSampler sampler = ope::fqe::make_agent_sampler(*agent, *cast_next_obs(in, cfg), *features);
  const fs::path ckpt = path.empty() ? fs::path() : fs::path(path.string() + ".ckpt");
  auto a = std::make_shared<FqeArtifact>();
  a->model = ope::fqe::train_fqe(*tr, sampler, opt, seed, ckpt, on_step);  // resumes from ckpt if present
  a->features = *features;
  if (!path.empty()) {
    // The train-fqe file format, so a grid model also serves `estimate --model`.
    const ope::fqe::F1tenthFqeInfo info{agent->name(), data::parse_reward(reward), cfg.gamma, variant};
    ope::fqe::save_f1tenth_fqe(path, a->model, info, *features,
                               {{"cache.key", fqe_model_key(in, cfg, variant, reward, target, seed)},
                                {"seed", std::to_string(seed)},
                                {"steps", std::to_string(s.steps)},
                                // No absolute paths: the file is byte-identical across machines.
                                {"data", in.train_path.filename().string()},
                                {"data.hash", in.train_hash},
                                {"map", portable_path(track->yaml).string()}});
    std::error_code ec;
    if (!keep_checkpoint) fs::remove(ckpt, ec);
  }
  return a;
}

std::shared_ptr<const FqeArtifact> fqe_model_artifact(const BenchmarkInputs& in, const BenchmarkConfig& cfg,
                                                      ope::fqe::Variant variant, const std::string& reward,
                                                      const std::string& target, std::uint64_t seed) {
  ArtifactStore& store = store_of(in);
  if (!cfg.model.empty()) {  // a given model file (`model`): it must be for this target, reward, gamma, variant
    const auto a = fqe_file_artifact(in, cfg.model);
    const auto agent = detail::make_target_agent(target, detail::benchmark_track(in));
    ope::fqe::check_f1tenth_fqe_matches(a->info, "model " + cfg.model, agent->name(), data::parse_reward(reward),
                                        cfg.gamma);
    if (a->info.variant != variant)
      F1OPE_THROW(ConfigError, "eval.E1509", "model ", cfg.model, " is an FQE-", ope::fqe::to_string(a->info.variant),
                  " model, the method needs FQE-", ope::fqe::to_string(variant));
    return a;
  }
  const std::string key = fqe_model_key(in, cfg, variant, reward, target, seed);
  return store.get<FqeArtifact>("fqe-model:" + key, [&] {
    const fs::path path = store.path_for(fqe_model_file(in, cfg, variant, reward, target, seed));
    std::error_code ec;
    if (!path.empty() && fs::is_regular_file(path, ec)) {
      try {
        ope::fqe::F1tenthFqeFile file = ope::fqe::load_f1tenth_fqe(path);
        if (!file.bundle.has_attribute("cache.key") || file.bundle.attribute("cache.key") != key)
          F1OPE_THROW(IoError, "eval.E1435", "model cache entry ", path.string(), ": not the model of key ", key);
        auto a = std::make_shared<FqeArtifact>();
        a->model = std::move(file.model);
        a->features = std::move(file.features);
        a->info = file.info;
        store.count("loaded:fqe");
        return std::shared_ptr<const FqeArtifact>(a);
      } catch (const std::exception& e) {  // never trusted, never fatal: train again
        std::cerr << "f1ope: warning: ignoring model cache entry (it is retrained): " << e.what() << "\n";
      }
    }
    auto a = train_fqe_model(in, cfg, variant, reward, target, seed, path);
    store.count("trained:fqe");
    return a;
  });
}

namespace {

EstimatesFile new_file(const BenchmarkConfig& cfg, const Job& job) {
  return make_estimates_file(job.method, cfg.variant, job.reward, cfg.gamma, cfg.bootstrap, job.seed, cfg.level);
}

std::optional<ope::BootstrapOptions> bootstrap_options(const BenchmarkConfig& cfg, const Job& job) {
  if (cfg.bootstrap <= 0) return std::nullopt;
  return ope::BootstrapOptions{cfg.bootstrap, job.seed, cfg.level};
}

void set_ci(const ope::BootstrapResult& b, AgentEstimateEntry* e) {
  e->std = b.std;
  e->ci_low = b.ci_low;
  e->ci_high = b.ci_high;
}

// FQE estimate (Eq. 2.6) per target: mean over its evaluation starts of Q averaged over
// fqe_n_actions sampled actions, lidar ray-cast at s0. `variant` empty: the variant of the given
// model file (method `fqe`). With bootstrap B: percentile CI from resampled evaluation starts.
EstimatesFile run_fqe_job(std::optional<ope::fqe::Variant> variant, const BenchmarkInputs& in,
                          const BenchmarkConfig& cfg, const Job& job) {
  (void)data::parse_reward(job.reward);
  const FqeSettings s = fqe_settings(cfg);
  const auto track = detail::benchmark_track(in);
  if (!variant) variant = fqe_file_artifact(in, cfg.model)->info.variant;
  EstimatesFile file = new_file(cfg, job);
  for (const std::string& name : detail::job_targets(in, job)) {
    const auto m = fqe_model_artifact(in, cfg, *variant, job.reward, name, job.seed);
    std::vector<Eigen::Index> rows;
    for (const Eigen::Index t : in.eval.agent_trajectories(name))
      rows.push_back(in.eval.trajectories[static_cast<std::size_t>(t)].start);
    const sim::ObservationBatch obs0 = in.eval.obs.select_rows(rows);
    const ope::fqe::MatrixXf s0 = m->features.states(obs0);
    const auto agent = detail::make_target_agent(name, track);
    const ope::fqe::ActionSampler sampler =
        ope::fqe::make_agent_sampler(*agent, obs0, m->features, lidar_artifact(in, cfg).get());
    const ope::fqe::FqeEstimate est = ope::fqe::estimate_fqe(m->model, s0, sampler, s.n_actions, job.seed);
    AgentEstimateEntry e;
    e.agent = name;
    e.mean = est.value;
    e.n_starts = static_cast<int>(rows.size());
    e.status = std::isfinite(est.value) ? "ok" : "non-finite";
    if (const auto boot = bootstrap_options(cfg, job); boot && std::isfinite(est.value))
      set_ci(ope::fqe::bootstrap_fqe(est, *boot), &e);
    file.agents.push_back(e);
  }
  return file;
}

// Q(s_t, a_t), V(s_{t+1}), masks and V(s_0) of one target's training trajectories under its
// FQE-DD model (Eq. 4.25-4.26), shared by the four dr-* methods.
struct DrValues {
  ope::TrajectoryBatch batch;
  Eigen::MatrixXd q, v_next, mask;
  Eigen::VectorXd v0;
};

ope::dr::DrOptions dr_options(const BenchmarkConfig& cfg, const Job& job) {
  ope::dr::DrOptions opt;
  opt.method = ope::dr::parse_dr_method(job.method);
  opt.is_options.variant = ope::is::parse_variant(cfg.variant);
  opt.is_options.mean_t_start = cfg.t_start;
  opt.n_next_actions = static_cast<int>(detail::param_int(cfg, "dr_n_next_actions", opt.n_next_actions, 1));
  opt.n_initial_actions = static_cast<int>(detail::param_int(cfg, "dr_n_initial_actions", opt.n_initial_actions, 1));
  opt.mask_next_value = detail::param_bool(cfg, "dr_mask_next_value", opt.mask_next_value);
  opt.seed = job.seed;
  return opt;
}

// DR (Eq. 4.26): the IS estimator of the method's suffix on r^_t = r_t + gamma m_t V(s_{t+1}) -
// Q(s_t, a_t) plus the mean initial value of each start group. Next actions at the recorded next
// scans, initial actions at each trajectory's first row. With bootstrap B: percentile CI from
// trajectories resampled within the start groups.
EstimatesFile run_dr_job(const BenchmarkInputs& in, const BenchmarkConfig& cfg, const Job& job) {
  const data::Reward reward = data::parse_reward(job.reward);
  const ope::dr::DrOptions opt = dr_options(cfg, job);
  const data::Dataset& train = in.train;
  const Eigen::Index n = train.num_trajectories();
  std::vector<Eigen::Index> first_rows(static_cast<std::size_t>(n));
  for (Eigen::Index i = 0; i < n; ++i)
    first_rows[static_cast<std::size_t>(i)] = train.trajectories[static_cast<std::size_t>(i)].start;
  EstimatesFile file = new_file(cfg, job);
  for (const TargetInputs& t : prepare_targets(in, cfg, job)) {
    const std::string fqe_key = cfg.model.empty()
                                    ? fqe_model_key(in, cfg, ope::fqe::Variant::kDistributional, job.reward, t.name,
                                                    job.seed)
                                    : "file:" + cfg.model;
    const std::string key =
        cache_key({"dr-values", fqe_key, t.name, job.reward, std::to_string(opt.n_next_actions),
                   std::to_string(opt.n_initial_actions), opt.mask_next_value ? "1" : "0", std::to_string(job.seed),
                   cfg.logprob_clip, detail::fmt17(cfg.gamma)});
    // Outside the values' computation, so that a worker finding the model busy defers the job.
    const auto m = fqe_model_artifact(in, cfg, ope::fqe::Variant::kDistributional, job.reward, t.name, job.seed);
    const auto v = store_of(in).get<DrValues>(key, [&] {
      auto d = std::make_shared<DrValues>();
      d->batch = target_batch(in, cfg, t, reward);
      const ope::fqe::TransitionSet tr = ope::fqe::make_transitions(train, reward, m->features);
      const ope::fqe::ActionSampler next_sampler = ope::fqe::make_agent_sampler(*t.agent, *next_obs(in), m->features);
      const ope::fqe::ActionSampler init_sampler =
          ope::fqe::make_agent_sampler(*t.agent, train.obs.select_rows(first_rows), m->features);
      const ope::dr::DrEstimate est =
          ope::dr::estimate_dr(m->model, d->batch, tr, next_sampler, init_sampler, t.groups, opt);
      d->q = est.q;
      d->v_next = est.v_next;
      d->v0 = est.v0;
      d->mask = Eigen::MatrixXd::Zero(d->q.rows(), d->q.cols());
      Eigen::Index r = 0;
      for (Eigen::Index i = 0; i < n; ++i)
        for (int s = 0; s <= d->batch.termination_index(i); ++s, ++r) d->mask(i, s) = tr.mask(r);
      store_of(in).count("values:dr");
      return std::shared_ptr<const DrValues>(d);
    });
    const ope::dr::DrEstimate est =
        ope::dr::estimate_dr_from_values(v->batch, v->q, v->v_next, v->mask, v->v0, t.groups, opt);  // Eq. 4.26
    AgentEstimateEntry e;
    e.agent = t.name;
    e.mean = est.value;
    e.n_starts = est.average.n_used;
    e.n_excluded = est.average.n_excluded;
    if (est.average.n_used == 0)
      e.status = "undefined";  // every start group's IS part was undefined (empty / zero weight)
    else
      e.status = std::isfinite(est.value) ? "ok" : "non-finite";
    if (const auto boot = bootstrap_options(cfg, job); boot && est.average.n_used > 0)
      set_ci(ope::dr::bootstrap_dr(est, t.groups, opt, *boot), &e);
    file.agents.push_back(e);
  }
  return file;
}

std::vector<SettingSpec> fqe_training_specs() {
  const FqeSettings f;
  const double inf = std::numeric_limits<double>::infinity();
  using detail::param_spec;
  auto features = param_spec("fqe_features", SettingType::kChoice, ope::fqe::to_string(f.features), -inf, inf,
                             "Q-network input: table-4.2 (Table 4.2 state + t/250, normalised absolute action) | "
                             "thesis-code (the thesis code's 10-dim state, raw delta)");
  features.choices = {"table-4.2", "thesis-code"};
  auto ckpt = param_spec("fqe_checkpoint_every", SettingType::kInt, std::to_string(f.checkpoint_every), 0, 1e12,
                         "checkpoint period in steps (0 = only at the end; a killed training resumes)");
  ckpt.in_cache_key = false;
  return {param_spec("fqe_steps", SettingType::kInt, std::to_string(f.steps), 1, 1e12, "FQE AdamW steps (§4.2)"),
          param_spec("fqe_batch", SettingType::kInt, std::to_string(f.batch), 1, 1e9, "transitions per step"),
          param_spec("fqe_lr", SettingType::kDouble, detail::fmt17(f.lr), 0, 1e3, "AdamW learning rate"),
          param_spec("fqe_weight_decay", SettingType::kDouble, detail::fmt17(f.weight_decay), 0, 1e3,
                     "AdamW decoupled weight decay"),
          param_spec("fqe_hidden", SettingType::kIntList, detail::join_ints(f.hidden), 1, 1e6, "hidden layer widths"),
          param_spec("fqe_tau", SettingType::kDouble, detail::fmt17(f.tau), 0, 1, "Polyak rate of the target network"),
          features,
          ckpt,
          detail::seeds_spec("fqe_seeds")};
}

SettingSpec n_actions_spec() {
  return detail::param_spec("fqe_n_actions", SettingType::kInt, std::to_string(FqeSettings{}.n_actions), 1, 1e6,
                            "actions sampled per start in the estimate (Eq. 2.6)");
}

std::vector<SettingSpec> dr_specs() {
  const ope::dr::DrOptions d;
  using detail::param_spec;
  return {param_spec("dr_n_next_actions", SettingType::kInt, std::to_string(d.n_next_actions), 1, 1e6,
                     "N next actions of V(s_{t+1}) (Eq. 4.25)"),
          param_spec("dr_n_initial_actions", SettingType::kInt, std::to_string(d.n_initial_actions), 1, 1e6,
                     "actions per initial state (Eq. 4.26)"),
          param_spec("dr_mask_next_value", SettingType::kBool, d.mask_next_value ? "true" : "false", 0, 1,
                     "mask V(s_{t+1}) by 1 - d_t (false: the thesis code's unmasked self-loop)")};
}

}  // namespace

namespace detail {

void add_fqe_methods(std::vector<MethodInfo>& out) {
  using ope::fqe::Variant;
  const std::pair<Variant, const char*> variants[] = {{Variant::kL2, "FQE-L2"}, {Variant::kDistributional, "FQE-DD"}};
  int order = 0;
  for (const auto& [variant, display] : variants) {
    MethodInfo m;
    m.name = "fqe-" + ope::fqe::to_string(variant);
    m.display = display;
    m.family = Family::kFqe;
    m.order = order++;
    m.doc = variant == Variant::kL2 ? "fitted Q evaluation with an L2 loss (Eq. 4.5)"
                                    : "distributional fitted Q evaluation, C51 (Eq. 4.6-4.8)";
    std::vector<SettingSpec> more = fqe_training_specs();
    more.push_back(n_actions_spec());
    m.settings = settings_of({"gamma", "bootstrap", "level", "world", "model"}, more);
    m.seeds_setting = "fqe_seeds";
    m.needs.training_data = true;
    m.needs.artifact = "fqe-model";
    const Variant v = variant;
    m.run = [v](const BenchmarkInputs& in, const BenchmarkConfig& c, const Job& j) { return run_fqe_job(v, in, c, j); };
    out.push_back(std::move(m));
  }
  {
    MethodInfo m;
    m.name = "fqe";
    m.display = "FQE";
    m.family = Family::kFqe;
    m.order = order++;
    m.doc = "FQE estimate (Eq. 2.6) from a given model file of either variant (`model` = a train-fqe output)";
    m.settings = settings_of({"gamma", "bootstrap", "level", "world", "model"}, {n_actions_spec()});
    m.needs.artifact = "fqe-model";
    m.needs.artifact_file_required = true;
    m.run = [](const BenchmarkInputs& in, const BenchmarkConfig& c, const Job& j) {
      return run_fqe_job(std::nullopt, in, c, j);
    };
    out.push_back(std::move(m));
  }
  const std::pair<const char*, const char*> dr[] = {
      {"dr-is", "DR-IS"}, {"dr-pdis", "DR-PDIS"}, {"dr-wis", "DR-WIS"}, {"dr-tpdwis", "DR-TPDWIS"}};
  order = 0;
  for (const auto& [name, display] : dr) {
    MethodInfo m;
    m.name = name;
    m.display = display;
    m.family = Family::kDr;
    m.order = order++;
    m.doc = std::string("doubly robust ") + (display + 3) + " with the FQE-DD model of the same reward, target, seed (Eq. 4.26)";
    std::vector<SettingSpec> more = fqe_training_specs();
    for (auto& d : dr_specs()) more.push_back(d);
    m.settings = settings_of({"gamma", "variant", "radius", "min_group", "group_fallback", "t_start", "bootstrap",
                              "level", "logprob_clip", "world", "model"},
                             more);
    m.seeds_setting = "fqe_seeds";
    m.needs.training_data = true;
    m.needs.start_groups = true;
    m.needs.artifact = "fqe-model";
    m.run = run_dr_job;
    out.push_back(std::move(m));
  }
}

}  // namespace detail
}  // namespace f1ope::eval
