// Benchmark methods fqe-l2 / fqe-dd (thesis §4.2, Eq. 2.6) and dr-is / dr-pdis / dr-wis /
// dr-tpdwis (§4.4, Eq. 4.25-4.26): the FQE model of (variant, reward, target, seed) is a shared
// artifact (methods.hpp); the DR methods reuse the FQE-DD model of the same (reward, target,
// seed) and share its Q / V values, so only the IS step differs between them.
#include <cmath>
#include <filesystem>
#include <iostream>

#include "f1ope/core/atomic_file.hpp"
#include "f1ope/core/error.hpp"
#include "f1ope/core/version.hpp"
#include "f1ope/eval/methods.hpp"
#include "f1ope/map/lidar.hpp"
#include "f1ope/map/track_map.hpp"
#include "f1ope/ope/dr/dr.hpp"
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
  return cache_key({"f1ope.benchmark.fqe-model.v2", code_identity_of(Family::kFqe), in.train_hash, map, ope::fqe::to_string(variant), reward,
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

// Noise-free 54-ray lidar on the benchmark map (§8: FQE next actions and start actions).
std::shared_ptr<const map::Lidar> lidar_artifact(const BenchmarkInputs& in) {
  const auto track = detail::benchmark_track(in);
  return store_of(in).get<map::Lidar>("lidar:" + track->yaml.string(), [&] {
    return std::make_shared<const map::Lidar>(map::LidarConfig{}, track->grid, track->dist);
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
std::shared_ptr<const sim::ObservationBatch> cast_next_obs(const BenchmarkInputs& in) {
  const auto lidar = lidar_artifact(in);
  const auto track = detail::benchmark_track(in);
  return store_of(in).get<sim::ObservationBatch>("next-obs-cast:" + in.train_hash + ":" + track->yaml.string(), [&] {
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

std::shared_ptr<const FqeArtifact> fqe_model_artifact(const BenchmarkInputs& in, const BenchmarkConfig& cfg,
                                                      ope::fqe::Variant variant, const std::string& reward,
                                                      const std::string& target, std::uint64_t seed) {
  ArtifactStore& store = store_of(in);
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
        store.count("loaded:fqe");
        return std::shared_ptr<const FqeArtifact>(a);
      } catch (const std::exception& e) {  // never trusted, never fatal: train again
        std::cerr << "f1ope: warning: ignoring model cache entry (it is retrained): " << e.what() << "\n";
      }
    }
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
    const ope::fqe::ActionSampler sampler = ope::fqe::make_agent_sampler(*agent, *cast_next_obs(in), *features);
    const fs::path ckpt = path.empty() ? fs::path() : fs::path(path.string() + ".ckpt");
    auto a = std::make_shared<FqeArtifact>();
    a->model = ope::fqe::train_fqe(*tr, sampler, opt, seed, ckpt);  // resumes from ckpt if present
    a->features = *features;
    store.count("trained:fqe");
    if (!path.empty()) {
      // The train-fqe file format, so a grid model also serves `estimate --method fqe --model`.
      const ope::fqe::F1tenthFqeInfo info{agent->name(), data::parse_reward(reward), cfg.gamma, variant};
      ope::fqe::save_f1tenth_fqe(path, a->model, info, *features,
                                 {{"cache.key", key},
                                  {"seed", std::to_string(seed)},
                                  {"steps", std::to_string(s.steps)},
                                  {"data", in.train_path.filename().string()},
                                  {"data.hash", in.train_hash},
                                  {"map", portable_path(track->yaml).string()}});
      fs::remove(ckpt, ec);
    }
    return std::shared_ptr<const FqeArtifact>(a);
  });
}

namespace {

EstimatesFile new_file(const BenchmarkConfig& cfg, const Job& job) {
  return make_estimates_file(job.method, cfg.variant, job.reward, cfg.gamma);
}

// FQE estimate (Eq. 2.6) per target: mean over its evaluation starts of Q averaged over
// fqe_n_actions sampled actions, lidar ray-cast at s0 (as `estimate --method fqe`).
EstimatesFile run_fqe_job(ope::fqe::Variant variant, const BenchmarkInputs& in, const BenchmarkConfig& cfg,
                          const Job& job) {
  (void)data::parse_reward(job.reward);
  const FqeSettings s = fqe_settings(cfg);
  const auto track = detail::benchmark_track(in);
  EstimatesFile file = new_file(cfg, job);
  for (const std::string& name : detail::job_targets(in, job)) {
    const auto m = fqe_model_artifact(in, cfg, variant, job.reward, name, job.seed);
    std::vector<Eigen::Index> rows;
    for (const Eigen::Index t : in.eval.agent_trajectories(name))
      rows.push_back(in.eval.trajectories[static_cast<std::size_t>(t)].start);
    const sim::ObservationBatch obs0 = in.eval.obs.select_rows(rows);
    const ope::fqe::MatrixXf s0 = m->features.states(obs0);
    const auto agent = detail::make_target_agent(name, track);
    const ope::fqe::ActionSampler sampler =
        ope::fqe::make_agent_sampler(*agent, obs0, m->features, lidar_artifact(in).get());
    const ope::fqe::FqeEstimate est = ope::fqe::estimate_fqe(m->model, s0, sampler, s.n_actions, job.seed);
    AgentEstimateEntry e;
    e.agent = name;
    e.mean = est.value;
    e.n_starts = static_cast<int>(rows.size());
    e.status = std::isfinite(est.value) ? "ok" : "non-finite";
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

EstimatesFile run_dr_job(const BenchmarkInputs& in, const BenchmarkConfig& cfg, const Job& job) {
  const data::Reward reward = data::parse_reward(job.reward);
  ope::dr::DrOptions opt;
  opt.method = ope::dr::parse_dr_method(job.method);
  opt.is_options.variant = ope::is::parse_variant(cfg.variant);
  opt.is_options.mean_t_start = cfg.t_start;
  opt.n_next_actions = static_cast<int>(detail::param_int(cfg, "dr_n_next_actions", opt.n_next_actions, 1));
  opt.n_initial_actions = static_cast<int>(detail::param_int(cfg, "dr_n_initial_actions", opt.n_initial_actions, 1));
  opt.mask_next_value = detail::param_bool(cfg, "dr_mask_next_value", opt.mask_next_value);
  opt.seed = job.seed;
  const data::Dataset& train = in.train;
  const Eigen::Index n = train.num_trajectories();
  Eigen::VectorXi lengths(n);
  std::vector<Eigen::Index> first_rows(static_cast<std::size_t>(n));
  for (Eigen::Index i = 0; i < n; ++i) {
    lengths(i) = static_cast<int>(train.trajectories[static_cast<std::size_t>(i)].length);
    first_rows[static_cast<std::size_t>(i)] = train.trajectories[static_cast<std::size_t>(i)].start;
  }
  EstimatesFile file = new_file(cfg, job);
  for (const TargetInputs& t : prepare_targets(in, cfg, job)) {
    const std::string fqe_key = fqe_model_key(in, cfg, ope::fqe::Variant::kDistributional, job.reward, t.name, job.seed);
    const std::string key = cache_key({"dr-values", fqe_key, std::to_string(opt.n_next_actions),
                                       std::to_string(opt.n_initial_actions), opt.mask_next_value ? "1" : "0",
                                       std::to_string(job.seed)});
    // Outside the values' computation, so that a worker finding the model busy defers the job.
    const auto m = fqe_model_artifact(in, cfg, ope::fqe::Variant::kDistributional, job.reward, t.name, job.seed);
    const auto v = store_of(in).get<DrValues>(key, [&] {
      auto d = std::make_shared<DrValues>();
      d->batch = ope::build_trajectory_batch(t.target_log_prob, train.log_probs, train.rewards[reward], lengths,
                                             cfg.gamma);
      const ope::fqe::TransitionSet tr = ope::fqe::make_transitions(train, reward, m->features);
      // §10: next actions at the recorded next scans; initial actions at each trajectory's first row.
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
    file.agents.push_back(e);
  }
  return file;
}

}  // namespace

namespace detail {

void register_fqe_methods(std::map<std::string, MethodFn>& fns) {
  fns["fqe-l2"] = [](const BenchmarkInputs& in, const BenchmarkConfig& c, const Job& j) {
    return run_fqe_job(ope::fqe::Variant::kL2, in, c, j);
  };
  fns["fqe-dd"] = [](const BenchmarkInputs& in, const BenchmarkConfig& c, const Job& j) {
    return run_fqe_job(ope::fqe::Variant::kDistributional, in, c, j);
  };
  for (const char* m : {"dr-is", "dr-pdis", "dr-wis", "dr-tpdwis"}) fns[m] = run_dr_job;
}

}  // namespace detail
}  // namespace f1ope::eval
