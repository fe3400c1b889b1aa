#include "f1ope/ope/fqe/f1tenth.hpp"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <iomanip>
#include <memory>
#include <sstream>
#include <string>

#include "f1ope/agents/delta_action.hpp"
#include "f1ope/core/error.hpp"
#include "f1ope/core/frames.hpp"
#include "f1ope/core/rng.hpp"
#include "f1ope/ope/mb/transitions.hpp"

namespace f1ope::ope::fqe {

std::string to_string(FeatureSet f) { return f == FeatureSet::kTable42 ? "table-4.2" : "thesis-code"; }

FeatureSet parse_feature_set(const std::string& name) {
  if (name == "table-4.2") return FeatureSet::kTable42;
  if (name == "thesis-code") return FeatureSet::kThesisCode;
  F1OPE_THROW(ConfigError, "ope.E124", "FQE feature set '", name, "': expected one of table-4.2, thesis-code");
}

int state_dim(FeatureSet f) { return f == FeatureSet::kTable42 ? mb::kStateDim + 1 : 10; }

MatrixXf raw_state_features(const sim::ObservationBatch& obs, FeatureSet set) {
  const Eigen::Index n = obs.size();
  MatrixXf f(state_dim(set), n);
  for (Eigen::Index i = 0; i < n; ++i) {
    const auto t = static_cast<float>(obs.timestep(i) / kTimeObsHorizon);  // §2.1: t / 250
    if (set == FeatureSet::kTable42) {
      mb::observation_state(obs, i, f.col(i).data());  // Table 4.2, as the MB models
      f(mb::kStateDim, i) = t;                          // §4.2.2: plus the time obs
      continue;
    }
    f(0, i) = static_cast<float>(obs.x(i));  // §2.1 key order
    f(1, i) = static_cast<float>(obs.y(i));
    f(2, i) = static_cast<float>(std::sin(obs.theta(i)));
    f(3, i) = static_cast<float>(std::cos(obs.theta(i)));
    f(4, i) = static_cast<float>(obs.omega(i));
    f(5, i) = static_cast<float>(obs.vx(i));
    f(6, i) = static_cast<float>(obs.vy(i));
    f(7, i) = static_cast<float>(obs.prev_steer(i));
    f(8, i) = static_cast<float>(obs.prev_speed(i));
    f(9, i) = t;
  }
  return f;
}

MatrixXf absolute_actions(const Eigen::Ref<const Eigen::VectorXd>& prev_steer,
                          const Eigen::Ref<const Eigen::VectorXd>& prev_speed, const sim::ActionsX& delta) {
  const Eigen::Index n = delta.rows();
  if (prev_steer.size() != n || prev_speed.size() != n)
    F1OPE_THROW(ShapeError, "ope.E120", "absolute_actions: ", n, " deltas, ", prev_steer.size(), " / ",
                prev_speed.size(), " previous commands");
  MatrixXf a(2, n);
  for (Eigen::Index i = 0; i < n; ++i) {
    const agents::AbsoluteCommand c = agents::absolute_command(prev_steer(i), prev_speed(i), delta(i, 0), delta(i, 1));
    a(0, i) = static_cast<float>(c.steer);
    a(1, i) = static_cast<float>(c.speed);
  }
  return a;
}

namespace {

// §2.3: per-row mean and unbiased std (torch.std) over all columns, std floored at 1e-8.
nn::Normalizer fit_rows(const Eigen::Ref<const MatrixXf>& raw) {
  nn::Normalizer n;
  n.mean.resize(raw.rows());
  n.std.resize(raw.rows());
  const double cnt = static_cast<double>(raw.cols());
  for (Eigen::Index d = 0; d < raw.rows(); ++d) {
    const Eigen::ArrayXd x = raw.row(d).transpose().cast<double>().array();
    const double mean = x.mean();
    const double var = (x - mean).square().sum() / (cnt - 1.0);  // unbiased (torch.std)
    n.mean(d) = static_cast<float>(mean);
    n.std(d) = static_cast<float>(std::max(std::sqrt(var), 1e-8));
  }
  return n;
}

}  // namespace

nn::Normalizer fit_state_normalizer(const Eigen::Ref<const MatrixXf>& raw) {
  const auto rows = raw.rows();
  if ((rows != state_dim(FeatureSet::kTable42) && rows != state_dim(FeatureSet::kThesisCode)) || raw.cols() < 2)
    F1OPE_THROW(ShapeError, "ope.E120", "fit_state_normalizer: features ", rows, "x", raw.cols(),
                ": expected 8 or 10 x N with N >= 2");
  nn::Normalizer n = fit_rows(raw);
  for (int d : {2, 3}) {  // §2.3: cyclic dims are left as they are
    n.mean(d) = 0.0f;
    n.std(d) = 1.0f;
  }
  return n;
}

MatrixXf F1tenthFeatures::states(const sim::ObservationBatch& obs) const {
  return state.normalize(raw_state_features(obs, set));
}

MatrixXf F1tenthFeatures::actions(const Eigen::Ref<const Eigen::VectorXd>& prev_steer,
                                  const Eigen::Ref<const Eigen::VectorXd>& prev_speed,
                                  const sim::ActionsX& delta) const {
  if (set == FeatureSet::kThesisCode) return delta.transpose().cast<float>();  // §8: raw delta
  return action.normalize(absolute_actions(prev_steer, prev_speed, delta));   // §4.1.3
}

MatrixXf F1tenthFeatures::logged_actions(const data::Dataset& ds) const {
  if (set == FeatureSet::kThesisCode) return ds.actions.transpose().cast<float>();  // §8: raw delta
  return action.normalize(ds.actions_absolute.transpose().cast<float>());          // §4.1.3
}

void F1tenthFeatures::validate(const std::string& what) const {
  const Eigen::Index want_action = set == FeatureSet::kTable42 ? 2 : 0;
  if (state.dim() != state_dim(set) || state.std.size() != state.dim() || action.dim() != want_action ||
      action.std.size() != want_action)
    F1OPE_THROW(ShapeError, "ope.E120", what, ": features ", to_string(set), " have a ", state.dim(),
                "-dim state and a ", action.dim(), "-dim action normaliser, expected ", state_dim(set), " and ",
                want_action);
}

F1tenthFeatures fit_f1tenth_features(const data::Dataset& train, FeatureSet set) {
  F1tenthFeatures f;
  f.set = set;
  f.state = fit_state_normalizer(raw_state_features(train.obs, set));
  if (set == FeatureSet::kTable42)
    f.action = fit_rows(train.actions_absolute.transpose().cast<float>());
  return f;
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

TransitionSet make_transitions(const data::Dataset& ds, data::Reward reward, const F1tenthFeatures& features) {
  std::string err;
  if (!ds.validate(&err)) F1OPE_THROW(ConfigError, "ope.E121", "make_transitions: invalid dataset: ", err);
  features.validate("make_transitions");
  const Eigen::Index n = ds.num_rows();
  TransitionSet t;
  t.states = features.states(ds.obs);
  t.next_states = features.states(next_observations(ds));
  t.actions = features.logged_actions(ds);  // the logged a_t
  t.rewards = ds.rewards[reward].cast<float>();
  if (t.rewards.size() != n)
    F1OPE_THROW(ConfigError, "ope.E121", "make_transitions: reward '", data::reward_name(reward), "' has ",
                t.rewards.size(), " rows, dataset ", n);
  t.mask = Eigen::VectorXf::Ones(n);
  for (const data::TrajectoryInfo& tr : ds.trajectories) t.mask(tr.end_row() - 1) = 0.0f;  // §8
  return t;
}

namespace {

// What a sampler holds: the prepared distribution, the previous commands and the features.
struct SamplerState {
  agents::PreparedActionDistribution dist;
  Eigen::VectorXd prev_steer, prev_speed;
  F1tenthFeatures features;
};

}  // namespace

ActionSampler make_agent_sampler(const agents::StochasticAgent& agent, sim::ObservationBatch obs,
                                 const F1tenthFeatures& features, const map::Lidar* lidar) {
  features.validate("make_agent_sampler");
  if (lidar) {
    const Eigen::Index n = obs.size();
    PosesX poses(n, 3);
    for (Eigen::Index i = 0; i < n; ++i) poses.row(i) << obs.x(i), obs.y(i), obs.theta(i);
    RangesXf rays(n, sim::kNumRays);
    map::cast_preprocessed(*lidar, poses, rays);  // §8: noise-free ray cast at the logged pose
    obs.scans = rays;
  }
  agents::ActionDistribution dist;
  if (!agent.truncated_normal_law(obs, &dist)) {
    // Any other policy: its own sample() at each call (one generator per row, as below).
    auto shared = std::make_shared<const std::pair<sim::ObservationBatch, F1tenthFeatures>>(std::move(obs), features);
    const agents::StochasticAgent* policy = &agent;
    return [shared, policy](std::uint64_t seed, Eigen::Ref<MatrixXf> out) {
      const sim::ObservationBatch& o = shared->first;
      const Eigen::Index n = o.size();
      if (out.rows() != 2 || out.cols() != n)
        F1OPE_THROW(ShapeError, "ope.E120", "agent sampler: out is ", out.rows(), "x", out.cols(), ", expected 2 x ", n);
      std::vector<Rng> rngs(static_cast<std::size_t>(n));
      for (Eigen::Index i = 0; i < n; ++i)
        rngs[static_cast<std::size_t>(i)].reseed(derive_seed(seed, static_cast<std::uint64_t>(i)));
      sim::ActionsX delta(n, 2);
      policy->sample(o, rngs.data(), &delta, nullptr);
      out = shared->second.actions(o.prev_steer, o.prev_speed, delta);
    };
  }
  // The controller ran once here; every call (one per FQE epoch) only draws from the stored
  // truncated normals: bit-identical to agent.sample(obs, rngs, ...), without the controller and
  // the per-distribution constants of each draw.
  std::shared_ptr<const SamplerState> st = std::make_shared<const SamplerState>(
      SamplerState{agents::PreparedActionDistribution(dist), std::move(obs.prev_steer), std::move(obs.prev_speed),
                   features});
  dist = agents::ActionDistribution();
  obs = sim::ObservationBatch();  // not needed any more: free the scans before training
  return [st](std::uint64_t seed, Eigen::Ref<MatrixXf> out) {
    const Eigen::Index n = st->dist.size();
    if (out.rows() != 2 || out.cols() != n)
      F1OPE_THROW(ShapeError, "ope.E120", "agent sampler: out is ", out.rows(), "x", out.cols(), ", expected 2 x ", n);
    std::vector<Rng> rngs(static_cast<std::size_t>(n));
#pragma omp parallel for schedule(static) if (n >= 1024)
    for (Eigen::Index i = 0; i < n; ++i)
      rngs[static_cast<std::size_t>(i)].reseed(derive_seed(seed, static_cast<std::uint64_t>(i)));
    sim::ActionsX delta(n, 2);
    st->dist.sample(rngs.data(), &delta, nullptr);
    out = st->features.actions(st->prev_steer, st->prev_speed, delta);  // the model's action space
  };
}

std::string f1tenth_sampler_id(const std::string& target, const std::string& map_hash, FeatureSet features) {
  return "target=" + target + ";map=" + map_hash + ";features=" + to_string(features);
}

namespace {

const char* const kReservedKeys[] = {"format", "target", "reward", "gamma", "variant", "features"};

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
                      const F1tenthFeatures& features,
                      const std::vector<std::pair<std::string, std::string>>& extra) {
  const std::string src = path.string();
  if (info.variant != model.variant())
    F1OPE_THROW(ConfigError, "ope.E1611", src, ": info.variant = ", to_string(info.variant), " but the model is ",
                to_string(model.variant()));
  if (!(info.gamma > 0.0 && info.gamma <= 1.0))
    F1OPE_THROW(ConfigError, "ope.E1611", src, ": gamma = ", info.gamma, ": must be in (0, 1]");
  try {
    features.validate(src);
  } catch (const ShapeError& e) {
    F1OPE_THROW(ConfigError, "ope.E1611", e.what());
  }
  if (model.state_dim() != state_dim(features.set) || model.action_dim() != 2)
    F1OPE_THROW(ConfigError, "ope.E1611", src, ": the model's state/action dims ", model.state_dim(), "/",
                model.action_dim(), " do not fit the feature set ", to_string(features.set), " (",
                state_dim(features.set), "/2)");
  std::vector<std::pair<std::string, std::string>> attrs;
  for (const auto& kv : extra) {
    for (const char* k : kReservedKeys)
      if (kv.first == k) F1OPE_THROW(ConfigError, "ope.E1611", src, ": extra attribute '", k, "' is reserved");
    attrs.push_back(kv);
  }
  attrs.emplace_back("format", kF1tenthFqeFormat);
  attrs.emplace_back("target", info.target);
  attrs.emplace_back("reward", data::reward_name(info.reward));
  attrs.emplace_back("gamma", fmt17(info.gamma));
  attrs.emplace_back("variant", to_string(info.variant));
  attrs.emplace_back("features", to_string(features.set));
  std::vector<std::pair<std::string, nn::Normalizer>> norms{{"state", features.state}};
  if (features.set == FeatureSet::kTable42) norms.emplace_back("action", features.action);
  model.save(path, attrs, norms);
}

namespace {

// Attributes target, reward, variant and gamma of a v3 file (IoError ope.E122 naming the field).
F1tenthFqeInfo read_info(const nn::ModelBundle& b, const std::string& src) {
  F1tenthFqeInfo info;
  info.target = required_attribute(b, "target", src);
  try {
    info.reward = data::parse_reward(required_attribute(b, "reward", src));
    info.variant = parse_variant(required_attribute(b, "variant", src));
  } catch (const ConfigError& e) {
    F1OPE_THROW(IoError, "ope.E122", src, ": ", e.what());
  }
  const std::string& g = required_attribute(b, "gamma", src);
  char* end = nullptr;
  errno = 0;
  info.gamma = std::strtod(g.c_str(), &end);
  if (g.empty() || end != g.c_str() + g.size() || errno == ERANGE || !(info.gamma > 0.0 && info.gamma <= 1.0))
    F1OPE_THROW(IoError, "ope.E122", src, ": field 'gamma' = '", g, "' is not a discount in (0, 1]");
  return info;
}

// Attribute "features" and its normalisers, checked against the network's dimensions.
F1tenthFeatures read_features(const nn::ModelBundle& b, const FqeModel& m, const std::string& src) {
  F1tenthFeatures f;
  try {
    f.set = parse_feature_set(required_attribute(b, "features", src));
  } catch (const ConfigError& e) {
    F1OPE_THROW(IoError, "ope.E122", src, ": field 'features': ", e.what());
  }
  f.state = b.normalizer("state", src);
  if (f.set == FeatureSet::kTable42) f.action = b.normalizer("action", src);
  const int ds = state_dim(f.set);
  if (m.state_dim() != ds || f.state.dim() != ds || m.action_dim() != 2)
    F1OPE_THROW(IoError, "ope.E122", src, ": state/action dimension ", m.state_dim(), "/", m.action_dim(),
                " (normaliser ", f.state.dim(), "), expected ", ds, "/2 (F1TENTH FQE model, features ",
                to_string(f.set), ")");
  try {
    f.validate(src);
  } catch (const ShapeError& e) {
    F1OPE_THROW(IoError, "ope.E122", e.what());
  }
  return f;
}

}  // namespace

F1tenthFqeFile load_f1tenth_fqe(const std::filesystem::path& path) {
  const std::string src = path.string();
  F1tenthFqeFile f;
  f.model = FqeModel::load(path, &f.bundle);
  const nn::ModelBundle& b = f.bundle;
  if (!b.has_attribute("format"))
    F1OPE_THROW(IoError, "ope.E122", src, ": no field 'format': an FQE model file of an older train-fqe (before ",
                kF1tenthFqeFormat, ", which records target, reward, gamma, variant and features); retrain it with "
                "`f1ope_cli train-fqe`");
  if (b.attribute("format", src) != kF1tenthFqeFormat)
    F1OPE_THROW(IoError, "ope.E122", src, ": field 'format' = '", b.attribute("format", src), "', expected '",
                kF1tenthFqeFormat, "'; retrain it with this version's `f1ope_cli train-fqe`");
  f.info = read_info(b, src);
  if (f.info.variant != f.model.variant())
    F1OPE_THROW(IoError, "ope.E122", src, ": field 'variant' = ", to_string(f.info.variant), " but the network is ",
                to_string(f.model.variant()));
  f.features = read_features(b, f.model, src);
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
