#include "f1ope/ope/fqe/f1tenth.hpp"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <iomanip>
#include <memory>
#include <sstream>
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
  // The controller runs once here; every call (one per FQE epoch) only draws from the stored
  // truncated normals: bit-identical to agent.sample(obs, rngs, ...), without the controller and
  // the per-distribution constants of each draw.
  std::shared_ptr<const agents::PreparedActionDistribution> prepared;
  {
    agents::ActionDistribution dist;
    agent.action_distribution(obs, &dist);
    obs = sim::ObservationBatch();  // not needed any more: free the scans before training
    prepared = std::make_shared<const agents::PreparedActionDistribution>(dist);
  }
  return [prepared](std::uint64_t seed, Eigen::Ref<MatrixXf> out) {
    const Eigen::Index n = prepared->size();
    if (out.rows() != 2 || out.cols() != n)
      F1OPE_THROW(ShapeError, "ope.E120", "agent sampler: out is ", out.rows(), "x", out.cols(), ", expected 2 x ", n);
    std::vector<Rng> rngs(static_cast<std::size_t>(n));
#pragma omp parallel for schedule(static) if (n >= 1024)
    for (Eigen::Index i = 0; i < n; ++i)
      rngs[static_cast<std::size_t>(i)].reseed(derive_seed(seed, static_cast<std::uint64_t>(i)));
    sim::ActionsX delta(n, 2);
    prepared->sample(rngs.data(), &delta, nullptr);
    out = delta.transpose().cast<float>();
  };
}

std::string f1tenth_sampler_id(const std::string& target, const std::string& map_hash) {
  return "target=" + target + ";map=" + map_hash;
}

namespace {

const char* const kReservedKeys[] = {"format", "target", "reward", "gamma", "variant"};

std::string fmt17(double v) {
  std::ostringstream os;
  os << std::setprecision(17) << v;
  return os.str();
}

const std::string& required_attribute(const nn::ModelBundle& b, const std::string& key, const std::string& src) {
  if (!b.has_attribute(key))
    F1OPE_THROW(IoError, "ope.E122", src, ": field '", key, "' missing from the FQE model file (format ",
                kF1tenthFqeFormat, ")");
  return b.attribute(key, src);
}

}  // namespace

void save_f1tenth_fqe(const std::filesystem::path& path, const FqeModel& model, const F1tenthFqeInfo& info,
                      const nn::Normalizer& state_norm,
                      const std::vector<std::pair<std::string, std::string>>& extra) {
  const std::string src = path.string();
  if (info.variant != model.variant())
    F1OPE_THROW(ConfigError, "ope.E122", src, ": info.variant = ", to_string(info.variant), " but the model is ",
                to_string(model.variant()));
  if (!(info.gamma > 0.0 && info.gamma <= 1.0))
    F1OPE_THROW(ConfigError, "ope.E122", src, ": gamma = ", info.gamma, ": must be in (0, 1]");
  if (state_norm.dim() != kF1tenthStateDim || state_norm.std.size() != kF1tenthStateDim)
    F1OPE_THROW(ConfigError, "ope.E122", src, ": state normaliser has ", state_norm.dim(), " dims, expected ",
                kF1tenthStateDim);
  std::vector<std::pair<std::string, std::string>> attrs;
  for (const auto& kv : extra) {
    for (const char* k : kReservedKeys)
      if (kv.first == k) F1OPE_THROW(ConfigError, "ope.E122", src, ": extra attribute '", k, "' is reserved");
    attrs.push_back(kv);
  }
  attrs.emplace_back("format", kF1tenthFqeFormat);
  attrs.emplace_back("target", info.target);
  attrs.emplace_back("reward", data::reward_name(info.reward));
  attrs.emplace_back("gamma", fmt17(info.gamma));
  attrs.emplace_back("variant", to_string(info.variant));
  model.save(path, attrs, &state_norm);
}

F1tenthFqeFile load_f1tenth_fqe(const std::filesystem::path& path) {
  const std::string src = path.string();
  F1tenthFqeFile f;
  f.model = FqeModel::load(path, &f.bundle);
  const nn::ModelBundle& b = f.bundle;
  if (!b.has_attribute("format"))
    F1OPE_THROW(IoError, "ope.E122", src, ": no field 'format': an FQE model file of an older train-fqe (before ",
                kF1tenthFqeFormat, ", which records target, reward, gamma and variant); retrain it with "
                "`f1ope_cli train-fqe`");
  if (b.attribute("format", src) != kF1tenthFqeFormat)
    F1OPE_THROW(IoError, "ope.E122", src, ": field 'format' = '", b.attribute("format", src), "', expected '",
                kF1tenthFqeFormat, "'; retrain it with this version's `f1ope_cli train-fqe`");
  f.info.target = required_attribute(b, "target", src);
  try {
    f.info.reward = data::parse_reward(required_attribute(b, "reward", src));
    f.info.variant = parse_variant(required_attribute(b, "variant", src));
  } catch (const ConfigError& e) {
    F1OPE_THROW(IoError, "ope.E122", src, ": ", e.what());
  }
  const std::string& g = required_attribute(b, "gamma", src);
  char* end = nullptr;
  errno = 0;
  f.info.gamma = std::strtod(g.c_str(), &end);
  if (g.empty() || end != g.c_str() + g.size() || errno == ERANGE || !(f.info.gamma > 0.0 && f.info.gamma <= 1.0))
    F1OPE_THROW(IoError, "ope.E122", src, ": field 'gamma' = '", g, "' is not a discount in (0, 1]");
  if (f.info.variant != f.model.variant())
    F1OPE_THROW(IoError, "ope.E122", src, ": field 'variant' = ", to_string(f.info.variant), " but the network is ",
                to_string(f.model.variant()));
  f.norm = b.normalizer("state", src);
  if (f.model.state_dim() != kF1tenthStateDim || f.norm.dim() != kF1tenthStateDim || f.model.action_dim() != 2)
    F1OPE_THROW(IoError, "ope.E122", src, ": state/action dimension ", f.model.state_dim(), "/",
                f.model.action_dim(), " (normaliser ", f.norm.dim(), "), expected ", kF1tenthStateDim,
                "/2 (F1TENTH FQE model)");
  return f;
}

void check_f1tenth_fqe_matches(const F1tenthFqeInfo& stored, const std::string& path, const std::string& target,
                               data::Reward reward, double gamma) {
  if (stored.target != target)
    F1OPE_THROW(ConfigError, "ope.E123", path, ": field 'target' = '", stored.target,
                "' differs from the requested target agent '", target, "'");
  if (stored.reward != reward)
    F1OPE_THROW(ConfigError, "ope.E123", path, ": field 'reward' = '", data::reward_name(stored.reward),
                "' differs from the requested reward '", data::reward_name(reward), "'");
  if (!(std::abs(stored.gamma - gamma) <= 1e-12 * std::max(1.0, std::abs(gamma))))
    F1OPE_THROW(ConfigError, "ope.E123", path, ": field 'gamma' = ", fmt17(stored.gamma),
                " differs from the requested gamma = ", fmt17(gamma));
}

}  // namespace f1ope::ope::fqe
