#include "f1ope/ope/fqe/f1tenth.hpp"

#include <cmath>
#include <memory>
#include <string>

#include "f1ope/core/error.hpp"
#include "f1ope/core/frames.hpp"
#include "f1ope/core/rng.hpp"

namespace f1ope::ope::fqe {

MatrixXf raw_state_features(const sim::ObservationBatch& obs) {
  const Eigen::Index n = obs.size();
  MatrixXf f(kF1tenthStateDim, n);
  for (Eigen::Index i = 0; i < n; ++i) {
    f(0, i) = static_cast<float>(obs.x(i));
    f(1, i) = static_cast<float>(obs.y(i));
    f(2, i) = static_cast<float>(std::sin(obs.theta(i)));
    f(3, i) = static_cast<float>(std::cos(obs.theta(i)));
    f(4, i) = static_cast<float>(obs.omega(i));
    f(5, i) = static_cast<float>(obs.vx(i));
    f(6, i) = static_cast<float>(obs.vy(i));
    f(7, i) = static_cast<float>(obs.prev_steer(i));
    f(8, i) = static_cast<float>(obs.prev_speed(i));
    f(9, i) = static_cast<float>(obs.timestep(i) / kTimeObsHorizon);  // §2.1: t / 250
  }
  return f;
}

nn::Normalizer fit_state_normalizer(const Eigen::Ref<const MatrixXf>& raw) {
  if (raw.rows() != kF1tenthStateDim || raw.cols() < 2)
    F1OPE_THROW(ShapeError, "ope.E120", "fit_state_normalizer: features ", raw.rows(), "x", raw.cols(),
                ": expected 10 x N with N >= 2");
  nn::Normalizer n;
  n.mean.resize(kF1tenthStateDim);
  n.std.resize(kF1tenthStateDim);
  const double cnt = static_cast<double>(raw.cols());
  for (int d = 0; d < kF1tenthStateDim; ++d) {
    const Eigen::ArrayXd x = raw.row(d).transpose().cast<double>().array();
    const double mean = x.mean();
    const double var = (x - mean).square().sum() / (cnt - 1.0);  // unbiased (torch.std)
    n.mean(d) = static_cast<float>(mean);
    n.std(d) = static_cast<float>(std::max(std::sqrt(var), 1e-8));
  }
  for (int d : {2, 3}) {  // §2.3: cyclic dims are left as they are
    n.mean(d) = 0.0f;
    n.std(d) = 1.0f;
  }
  return n;
}

sim::ObservationBatch next_observations(const data::Dataset& ds) {
  const Eigen::Index n = ds.num_rows();
  sim::ObservationBatch o;
  o.resize(n);
  for (const data::TrajectoryInfo& tr : ds.trajectories)
    for (Eigen::Index r = tr.start; r < tr.end_row(); ++r) {
      const Eigen::Index s = r + 1 < tr.end_row() ? r + 1 : r;  // §2.4: self-loop on the last row
      o.scans.row(r) = ds.obs.scans.row(s);
      o.x(r) = ds.obs.x(s);
      o.y(r) = ds.obs.y(s);
      o.theta(r) = ds.obs.theta(s);
      o.vx(r) = ds.obs.vx(s);
      o.vy(r) = ds.obs.vy(s);
      o.omega(r) = ds.obs.omega(s);
      o.prev_steer(r) = ds.obs.prev_steer(s);
      o.prev_speed(r) = ds.obs.prev_speed(s);
      o.timestep(r) = ds.obs.timestep(s);
    }
  return o;
}

TransitionSet make_transitions(const data::Dataset& ds, data::Reward reward, const nn::Normalizer& norm) {
  std::string err;
  if (!ds.validate(&err)) F1OPE_THROW(ConfigError, "ope.E121", "make_transitions: invalid dataset: ", err);
  if (norm.dim() != kF1tenthStateDim || norm.std.size() != kF1tenthStateDim)
    F1OPE_THROW(ShapeError, "ope.E120", "make_transitions: normaliser has ", norm.dim(), " dims, expected 10");
  const Eigen::Index n = ds.num_rows();
  TransitionSet t;
  t.states = norm.normalize(raw_state_features(ds.obs));
  t.next_states = norm.normalize(raw_state_features(next_observations(ds)));
  t.actions = ds.actions.transpose().cast<float>();
  t.rewards = ds.rewards[reward].cast<float>();
  if (t.rewards.size() != n)
    F1OPE_THROW(ConfigError, "ope.E121", "make_transitions: reward '", data::reward_name(reward), "' has ",
                t.rewards.size(), " rows, dataset ", n);
  t.mask = Eigen::VectorXf::Ones(n);
  for (const data::TrajectoryInfo& tr : ds.trajectories) t.mask(tr.end_row() - 1) = 0.0f;  // §8
  return t;
}

ActionSampler make_agent_sampler(const agents::StochasticAgent& agent, sim::ObservationBatch obs,
                                 const map::Lidar* lidar) {
  if (lidar) {
    const Eigen::Index n = obs.size();
    PosesX poses(n, 3);
    for (Eigen::Index i = 0; i < n; ++i) poses.row(i) << obs.x(i), obs.y(i), obs.theta(i);
    RangesXf rays(n, sim::kNumRays);
    map::cast_preprocessed(*lidar, poses, rays);  // §8: noise-free ray cast at the logged pose
    obs.scans = rays;
  }
  auto shared = std::make_shared<const sim::ObservationBatch>(std::move(obs));
  return [&agent, shared](std::uint64_t seed, Eigen::Ref<MatrixXf> out) {
    const Eigen::Index n = shared->size();
    if (out.rows() != 2 || out.cols() != n)
      F1OPE_THROW(ShapeError, "ope.E120", "agent sampler: out is ", out.rows(), "x", out.cols(), ", expected 2 x ", n);
    std::vector<Rng> rngs;
    rngs.reserve(static_cast<std::size_t>(n));
    for (Eigen::Index i = 0; i < n; ++i) rngs.emplace_back(derive_seed(seed, static_cast<std::uint64_t>(i)));
    sim::ActionsX delta(n, 2);
    agent.sample(*shared, rngs.data(), &delta, nullptr);
    out = delta.transpose().cast<float>();
  };
}

}  // namespace f1ope::ope::fqe
