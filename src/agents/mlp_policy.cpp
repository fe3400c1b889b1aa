#include "f1ope/agents/mlp_policy.hpp"

#include <yaml-cpp/yaml.h>

#include <cmath>
#include <limits>
#include <nlohmann/json.hpp>

#include "f1ope/agents/delta_action.hpp"
#include "f1ope/agents/truncated_normal.hpp"
#include "f1ope/core/atomic_file.hpp"
#include "f1ope/core/data_dir.hpp"
#include "f1ope/core/error.hpp"
#include "../core/yaml_checks.hpp"

namespace f1ope::agents {

namespace {

constexpr int kInputs = sim::kNumRays + 2;  // rays, prev_steer, prev_speed
constexpr const char* kPrefix = "mlp:";
const double kLogSqrt2Pi = 0.5 * std::log(2.0 * M_PI);

std::string scalar(const YAML::Node& root, const std::string& key, const std::string& source) {
  const YAML::Node v = root[key];
  if (!v.IsDefined() || v.IsNull()) F1OPE_THROW(ConfigError, "agents.E1761", source, ": missing key '", key, "'");
  if (!v.IsScalar()) F1OPE_THROW(ConfigError, "agents.E1761", source, ": ", key, " must be a string");
  return v.Scalar();
}

}  // namespace

MlpPolicySpec read_mlp_policy_spec(const std::filesystem::path& yaml) {
  const std::string source = yaml.string();
  YAML::Node root;
  try {
    root = YAML::Load(read_file(yaml));
  } catch (const YAML::Exception& e) {
    F1OPE_THROW(ConfigError, "agents.E1761", source, ": invalid YAML: ", e.what());
  }
  if (!root.IsMap()) F1OPE_THROW(ConfigError, "agents.E1761", source, ": top level must be a mapping");
  ::f1ope::detail::check_unique_keys(root, source, "agents.E1761");
  for (const auto& kv : root) {
    const std::string k = ::f1ope::detail::yaml_key_text(kv.first);
    if (k != "family" && k != "weights" && k != "layers" && k != "activation" && k != "head" && k != "log_std" &&
        k != "description")
      F1OPE_THROW(ConfigError, "agents.E1761", source, ": unknown key '", k,
                  "' (allowed: family, weights, layers, activation, head, log_std, description)");
  }
  MlpPolicySpec s;
  const std::filesystem::path w = scalar(root, "weights", source);
  s.weights = w.is_absolute() ? w : yaml.parent_path() / w;
  const YAML::Node layers = root["layers"];
  if (!layers.IsSequence() || layers.size() == 0)
    F1OPE_THROW(ConfigError, "agents.E1761", source, ": layers must be a non-empty list of layer names");
  for (const auto& l : layers) {
    if (!l.IsScalar()) F1OPE_THROW(ConfigError, "agents.E1761", source, ": layers entries must be names");
    s.layers.push_back(l.Scalar());
  }
  const std::string act = root["activation"] ? scalar(root, "activation", source) : "tanh";
  if (act == "tanh") s.activation = MlpPolicySpec::Activation::kTanh;
  else if (act == "relu") s.activation = MlpPolicySpec::Activation::kRelu;
  else if (act == "elu") s.activation = MlpPolicySpec::Activation::kElu;
  else F1OPE_THROW(ConfigError, "agents.E1761", source, ": activation '", act, "' is not tanh, relu or elu");
  const std::string head = scalar(root, "head", source);
  if (head == "gaussian") s.head = MlpPolicySpec::Head::kGaussian;
  else if (head == "truncated_normal") s.head = MlpPolicySpec::Head::kTruncatedNormal;
  else F1OPE_THROW(ConfigError, "agents.E1761", source, ": head '", head, "' is not gaussian or truncated_normal");
  s.log_std = scalar(root, "log_std", source);
  return s;
}

MlpPolicy::MlpPolicy(std::string name, MlpPolicySpec spec, const TensorMap& tensors)
    : name_(std::move(name)), spec_(std::move(spec)) {
  const std::string file = spec_.weights.string();
  const auto get = [&](const std::string& key, std::vector<std::int64_t> shape) -> const Tensor& {
    const auto it = tensors.find(key);
    if (it == tensors.end()) F1OPE_THROW(ConfigError, "agents.E1762", file, ": no tensor '", key, "'");
    if (it->second.shape != shape) {
      std::string want, got;
      for (auto d : shape) want += (want.empty() ? "" : ", ") + std::to_string(d);
      for (auto d : it->second.shape) got += (got.empty() ? "" : ", ") + std::to_string(d);
      F1OPE_THROW(ConfigError, "agents.E1762", file, ": tensor '", key, "' has shape [", got, "], expected [", want, "]");
    }
    for (double v : it->second.values)
      if (!std::isfinite(v)) F1OPE_THROW(ConfigError, "agents.E1762", file, ": tensor '", key, "' has a non-finite value");
    return it->second;
  };
  std::int64_t in = kInputs;
  const bool out_log_std = spec_.log_std == "output";
  for (std::size_t l = 0; l < spec_.layers.size(); ++l) {
    const std::string& n = spec_.layers[l];
    const auto it = tensors.find(n + ".weight");
    if (it == tensors.end()) F1OPE_THROW(ConfigError, "agents.E1762", file, ": no tensor '", n, ".weight'");
    const bool last = l + 1 == spec_.layers.size();
    const std::int64_t out = last ? (out_log_std ? 4 : 2) : (it->second.shape.empty() ? 0 : it->second.shape[0]);
    const Tensor& w = get(n + ".weight", {out, in});
    const Tensor& b = get(n + ".bias", {out});
    w_.push_back(Eigen::Map<const Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>(
        w.values.data(), out, in));
    b_.push_back(Eigen::Map<const Eigen::VectorXd>(b.values.data(), out));
    in = out;
  }
  if (!out_log_std) {
    const Tensor& s = get(spec_.log_std, {2});
    log_std_ << s.values[0], s.values[1];
  }
}

void MlpPolicy::forward(const sim::ObservationBatch& obs, Eigen::Index i, double mu[2], double log_sigma[2]) const {
  Eigen::VectorXd x(kInputs);
  for (int k = 0; k < sim::kNumRays; ++k) x[k] = obs.scans(i, k);
  x[sim::kNumRays] = obs.prev_steer[i];
  x[sim::kNumRays + 1] = obs.prev_speed[i];
  for (std::size_t l = 0; l < w_.size(); ++l) {
    Eigen::VectorXd y = b_[l];
    y.noalias() += w_[l] * x;  // plain loop order of Eigen's GEMV: same result for any thread count
    if (l + 1 < w_.size()) {
      for (Eigen::Index k = 0; k < y.size(); ++k) {
        double& v = y[k];
        switch (spec_.activation) {
          case MlpPolicySpec::Activation::kTanh: v = std::tanh(v); break;
          case MlpPolicySpec::Activation::kRelu: v = v > 0.0 ? v : 0.0; break;
          case MlpPolicySpec::Activation::kElu: v = v > 0.0 ? v : std::expm1(v); break;
        }
      }
    }
    x = std::move(y);
  }
  mu[0] = x[0];
  mu[1] = x[1];
  log_sigma[0] = x.size() == 4 ? x[2] : log_std_[0];
  log_sigma[1] = x.size() == 4 ? x[3] : log_std_[1];
}

void MlpPolicy::check(const sim::ObservationBatch& obs) const {
  const Eigen::Index n = obs.size();
  F1OPE_CHECK_SIZE("MLP policy observation: scans rows", obs.scans.rows(), n);
  F1OPE_CHECK_SIZE("MLP policy observation: prev_steer rows", obs.prev_steer.size(), n);
  F1OPE_CHECK_SIZE("MLP policy observation: prev_speed rows", obs.prev_speed.size(), n);
}

MlpPolicy::Row MlpPolicy::row(const sim::ObservationBatch& obs, Eigen::Index i) const {
  Row r;
  double log_sigma[2];
  forward(obs, i, r.mu, log_sigma);
  for (int d = 0; d < 2; ++d) r.sigma[d] = std::exp(log_sigma[d]);
  const DeltaLimits lim;
  steer_delta_bounds(obs.prev_steer[i], lim, &r.lo[0], &r.hi[0]);
  speed_delta_bounds(obs.prev_speed[i], lim, &r.lo[1], &r.hi[1]);
  return r;
}

double MlpPolicy::dim_log_prob(const Row& r, int d, double x) const {
  if (std::isnan(x) || std::isnan(r.mu[d])) return std::numeric_limits<double>::quiet_NaN();
  if (spec_.head == MlpPolicySpec::Head::kGaussian) {
    const double z = (x - r.mu[d]) / r.sigma[d];
    return -0.5 * z * z - std::log(r.sigma[d]) - kLogSqrt2Pi;
  }
  if (!(r.hi[d] > r.lo[d])) return 0.0;  // point mass
  return TruncatedNormal(r.mu[d], r.sigma[d], r.lo[d], r.hi[d]).log_prob(x);
}

double MlpPolicy::draw(const Row& r, int d, Rng& rng, double* lp) const {
  double x;
  if (spec_.head == MlpPolicySpec::Head::kGaussian) {
    x = rng.normal(r.mu[d], r.sigma[d]);
  } else if (!(r.hi[d] > r.lo[d])) {
    x = np_clip(r.mu[d], r.lo[d], r.hi[d]);
  } else {
    x = TruncatedNormal(r.mu[d], r.sigma[d], r.lo[d], r.hi[d]).sample(rng);
  }
  *lp = dim_log_prob(r, d, x);
  return x;
}

void MlpPolicy::mean_action(const sim::ObservationBatch& obs, sim::ActionsX* delta) const {
  check(obs);
  const Eigen::Index n = obs.size();
  delta->resize(n, 2);
#pragma omp parallel for schedule(static) if (n >= 64)
  for (Eigen::Index i = 0; i < n; ++i) {
    const Row r = row(obs, i);
    for (int d = 0; d < 2; ++d)
      (*delta)(i, d) = spec_.head == MlpPolicySpec::Head::kGaussian ? r.mu[d] : np_clip(r.mu[d], r.lo[d], r.hi[d]);
  }
}

void MlpPolicy::log_prob(const sim::ObservationBatch& obs, const Eigen::Ref<const sim::ActionsX>& delta,
                         LogProbsX* per_dim) const {
  check(obs);
  const Eigen::Index n = obs.size();
  F1OPE_CHECK_SIZE("MLP policy log_prob: delta rows", delta.rows(), n);
  per_dim->resize(n, 2);
#pragma omp parallel for schedule(static) if (n >= 64)
  for (Eigen::Index i = 0; i < n; ++i) {
    const Row r = row(obs, i);
    for (int d = 0; d < 2; ++d) (*per_dim)(i, d) = dim_log_prob(r, d, delta(i, d));
  }
}

void MlpPolicy::sample(const sim::ObservationBatch& obs, Rng& rng, sim::ActionsX* delta, LogProbsX* log_prob) const {
  check(obs);
  const Eigen::Index n = obs.size();
  delta->resize(n, 2);
  if (log_prob) log_prob->resize(n, 2);
  for (Eigen::Index i = 0; i < n; ++i) {
    const Row r = row(obs, i);
    for (int d = 0; d < 2; ++d) {
      double lp;
      (*delta)(i, d) = draw(r, d, rng, &lp);
      if (log_prob) (*log_prob)(i, d) = lp;
    }
  }
}

void MlpPolicy::sample(const sim::ObservationBatch& obs, Rng* rngs, sim::ActionsX* delta, LogProbsX* log_prob) const {
  check(obs);
  const Eigen::Index n = obs.size();
  delta->resize(n, 2);
  if (log_prob) log_prob->resize(n, 2);
#pragma omp parallel for schedule(static) if (n >= 64)
  for (Eigen::Index i = 0; i < n; ++i) {
    const Row r = row(obs, i);
    for (int d = 0; d < 2; ++d) {
      double lp;
      (*delta)(i, d) = draw(r, d, rngs[i], &lp);
      if (log_prob) (*log_prob)(i, d) = lp;
    }
  }
}

PolicyFamily mlp_policy_family() {
  PolicyFamily f;
  f.id = "mlp";
  f.label = "MLP";
  f.docs = "Stochastic MLP from a state_dict (safetensors or numpy.savez .npz) and a YAML spec of its layer names "
           "(weights, layers, activation tanh|relu|elu, head gaussian|truncated_normal, log_std TENSOR|output); input "
           "54 rays + previous command, output the delta-action mean (docs/policies.md). Name mlp:<yaml path>.";
  f.claims_name = [](const std::string& name) { return name.rfind(kPrefix, 0) == 0; };
  f.canonical_name = [](const std::string& name) {
    const std::filesystem::path p = name.substr(std::char_traits<char>::length(kPrefix));
    read_mlp_policy_spec(p);  // validates
    return std::string(kPrefix) + std::filesystem::absolute(p).lexically_normal().string();
  };
  f.read_yaml = [](const std::string&, const std::filesystem::path& file) {
    read_mlp_policy_spec(file);
    return std::string(kPrefix) + std::filesystem::absolute(file).lexically_normal().string();
  };
  f.make = [](const std::string& name, const PolicyContext&) -> std::unique_ptr<StochasticAgent> {
    const std::filesystem::path p = name.substr(std::char_traits<char>::length(kPrefix));
    MlpPolicySpec spec = read_mlp_policy_spec(p);
    const TensorMap tensors = read_tensor_file(spec.weights);
    return std::make_unique<MlpPolicy>(name, std::move(spec), tensors);
  };
  f.parameters_json = [](const std::string& name) {
    const std::filesystem::path p = name.substr(std::char_traits<char>::length(kPrefix));
    const MlpPolicySpec s = read_mlp_policy_spec(p);
    nlohmann::ordered_json j;
    j["family"] = "mlp";
    j["spec"] = p.string();
    j["weights"] = s.weights.string();
    j["layers"] = s.layers;
    j["head"] = s.head == MlpPolicySpec::Head::kGaussian ? "gaussian" : "truncated_normal";
    j["log_std"] = s.log_std;
    return j.dump();
  };
  return f;
}

}  // namespace f1ope::agents
