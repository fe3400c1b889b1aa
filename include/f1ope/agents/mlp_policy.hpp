// Stochastic MLP policies from outside C++ (issue 19): a PyTorch-style state_dict saved as
// safetensors or .npz (numpy.savez; agents/tensor_file.hpp) plus a small YAML spec of its layer
// names, evaluated by f1ope without PyTorch. Registered as the policy family `mlp`.
//
// Network: input x = [54 normalised rays, prev_steer rad, prev_speed m/s] (56, the observation
// of Table 3.1 the thesis agents see plus the previous command); Linear layers in the order of
// `layers` (<name>.weight [out, in], <name>.bias [out], y = W x + b, PyTorch's nn.Linear), the
// activation between them, none after the last. Output: the mean mu of the delta action
// [d_steer rad, d_speed m/s] (the dataset's action convention, §3.1.2), and with
// `log_std: output` also its log standard deviations (last layer 4 outputs: mu_steer, mu_speed,
// log_std_steer, log_std_speed); otherwise `log_std` names a state-independent tensor of 2.
// Head per dimension:
//   gaussian:         delta ~ N(mu, sigma^2) (unbounded);
//   truncated_normal: delta ~ TruncatedNormal(mu, sigma, lo, hi) on the feasible interval of the
//                     delta scheme (delta_action.hpp, the thesis limits), a point mass at
//                     clip(mu, lo, hi) when the interval is empty — as the thesis agents.
// mean_action is the mode: mu (gaussian) or clip(mu, lo, hi) (truncated_normal).
//
// YAML spec (paths relative to the YAML file):
//   family: mlp
//   weights: policy.safetensors        # or policy.npz (stored members)
//   layers: [net.0, net.2, net.4]
//   activation: tanh                   # tanh | relu | elu
//   head: truncated_normal             # gaussian | truncated_normal
//   log_std: log_std                   # a tensor name, or "output"
// The policy's canonical name is "mlp:<absolute path of the YAML file>".
#pragma once

#include <Eigen/Core>
#include <filesystem>
#include <string>
#include <vector>

#include "f1ope/agents/policy_family.hpp"
#include "f1ope/agents/tensor_file.hpp"

namespace f1ope::agents {

struct MlpPolicySpec {
  enum class Activation { kTanh, kRelu, kElu };
  enum class Head { kGaussian, kTruncatedNormal };
  std::filesystem::path weights;     ///< resolved path of the tensor file
  std::vector<std::string> layers;   ///< Linear layer names in order
  Activation activation = Activation::kTanh;
  Head head = Head::kTruncatedNormal;
  std::string log_std = "log_std";   ///< tensor name, or "output"
};

/// Reads a spec YAML (ConfigError agents.E1761 naming the file and key).
MlpPolicySpec read_mlp_policy_spec(const std::filesystem::path& yaml);

class MlpPolicy final : public StochasticAgent {
 public:
  /// Checks the tensors against the spec: ConfigError agents.E1762 naming the tensor (missing,
  /// wrong shape, non-finite value).
  MlpPolicy(std::string name, MlpPolicySpec spec, const TensorMap& tensors);

  std::string name() const override { return name_; }
  void mean_action(const sim::ObservationBatch& obs, sim::ActionsX* delta) const override;
  void log_prob(const sim::ObservationBatch& obs, const Eigen::Ref<const sim::ActionsX>& delta,
                LogProbsX* per_dim) const override;
  void sample(const sim::ObservationBatch& obs, Rng& rng, sim::ActionsX* delta, LogProbsX* log_prob) const override;
  void sample(const sim::ObservationBatch& obs, Rng* rngs, sim::ActionsX* delta, LogProbsX* log_prob) const override;

  /// Network output of row i: mu and log sigma per dim [steer, speed].
  void forward(const sim::ObservationBatch& obs, Eigen::Index i, double mu[2], double log_sigma[2]) const;

 private:
  struct Row {
    double mu[2], sigma[2], lo[2], hi[2];
  };
  Row row(const sim::ObservationBatch& obs, Eigen::Index i) const;
  double draw(const Row& r, int d, Rng& rng, double* lp) const;
  double dim_log_prob(const Row& r, int d, double x) const;
  void check(const sim::ObservationBatch& obs) const;

  std::string name_;
  MlpPolicySpec spec_;
  std::vector<Eigen::MatrixXd> w_;
  std::vector<Eigen::VectorXd> b_;
  Eigen::Vector2d log_std_ = Eigen::Vector2d::Zero();  ///< when spec_.log_std names a tensor
};

/// The registration of the `mlp` family (built in; names "mlp:<yaml path>").
PolicyFamily mlp_policy_family();

}  // namespace f1ope::agents
