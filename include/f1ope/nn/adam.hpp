// Adam (Kingma & Ba 2015, arXiv:1412.6980) and AdamW (Loshchilov & Hutter 2019,
// arXiv:1711.05101) with PyTorch's exact semantics (torch.optim.Adam / AdamW, non-amsgrad):
//   Adam:  g <- g + wd * p                      (L2 weight decay added to the gradient)
//   AdamW: p <- p * (1 - lr * wd)                (decoupled, applied before the Adam update)
//   m <- b1 m + (1 - b1) g;  v <- b2 v + (1 - b2) g^2
//   p <- p - (lr / (1 - b1^t)) * m / (sqrt(v) / sqrt(1 - b2^t) + eps)   (eps outside the sqrt)
// Optimiser state is keyed by parameter slot: one (m, v) pair per entry of a flat parameter
// vector (see Mlp), checked against the slot layout it was created for, never by pointer.
#pragma once

#include <Eigen/Core>

#include <string>
#include <vector>

#include "f1ope/core/error.hpp"
#include "f1ope/nn/mlp.hpp"

namespace f1ope::nn {

/// Hyper-parameters. Defaults are torch.optim.Adam's; the thesis MB models use lr 1e-3, wd 1e-4
/// (Adam), FQE uses AdamW lr 1e-4, wd 1e-5 (thesis_code_differences.md §7.5, §8).
struct AdamOptions {
  double lr = 1e-3;
  double beta1 = 0.9;
  double beta2 = 0.999;
  double eps = 1e-8;
  double weight_decay = 0.0;
  bool decoupled_weight_decay = false;  ///< false: Adam (L2 in the gradient); true: AdamW

  /// Ceres-style validation; on failure writes a message naming the field.
  [[nodiscard]] bool validate(std::string* error) const;
};

/// First/second moment estimates and step count of one parameter vector.
class AdamState {
 public:
  AdamState() = default;
  /// State for a parameter vector of `num_params` entries with the given slot layout (may be
  /// empty for a plain vector).
  explicit AdamState(Eigen::Index num_params, std::vector<ParamSlot> slots = {});
  /// State for the parameters of `net`.
  explicit AdamState(const Mlp& net) : AdamState(net.num_params(), net.slots()) {}

  long long step_count() const { return t_; }
  const VectorXf& m() const { return m_; }
  const VectorXf& v() const { return v_; }
  const std::vector<ParamSlot>& slots() const { return slots_; }

  /// Restores saved moments and step count (checkpoint resume). Throws ShapeError (nn.E013) when
  /// m or v do not match the state's size, ConfigError (nn.E1607) on a negative step count,
  /// ConfigError (nn.E1420) on non-finite moments or a negative second moment.
  void restore(const Eigen::Ref<const VectorXf>& m, const Eigen::Ref<const VectorXf>& v, long long t) {
    if (m.size() != m_.size() || v.size() != v_.size())
      F1OPE_THROW(ShapeError, "nn.E013", "AdamState::restore: m ", m.size(), ", v ", v.size(), " entries, state has ",
                  m_.size());
    if (t < 0) F1OPE_THROW(ConfigError, "nn.E1607", "AdamState::restore: step count ", t, " < 0");
    if (!m.allFinite()) F1OPE_THROW(ConfigError, "nn.E1420", "AdamState::restore: first moments are not all finite");
    if (!v.allFinite() || (v.array() < 0.0f).any())
      F1OPE_THROW(ConfigError, "nn.E1420", "AdamState::restore: second moments must be finite and >= 0");
    m_ = m;
    v_ = v;
    t_ = t;
  }

 private:
  friend class Adam;
  VectorXf m_, v_;
  std::vector<ParamSlot> slots_;
  long long t_ = 0;
};

/// Scalars of one update step (bias corrections for step t), for range-wise (fused) updates.
struct AdamStepScalars {
  float one_minus_b1 = 0, b2 = 0, one_minus_b2 = 0, step_size = 0, sqrt_bc2 = 0, eps = 0, wd = 0, decay = 0;
  bool decoupled = false;
};

/// The update rule. Stateless apart from its options, so one Adam can drive many AdamStates.
class Adam {
 public:
  /// Throws ConfigError (nn.E010) on invalid options.
  explicit Adam(AdamOptions options = {});
  const AdamOptions& options() const { return opt_; }
  void set_lr(double lr) { opt_.lr = lr; }

  /// One update of `params` with gradient `grad` (same size as the state). Throws ShapeError
  /// (nn.E011) on a size mismatch. Elementwise (parallel over entries for large vectors, which
  /// cannot change the result); runs with FTZ/DAZ on every thread it uses.
  void step(Eigen::Ref<VectorXf> params, const Eigen::Ref<const VectorXf>& grad, AdamState& state) const;
  /// Same for an Mlp; also checks the slot layout (nn.E012).
  void step(Mlp& net, const Eigen::Ref<const VectorXf>& grad, AdamState& state) const;

  /// Fused updates (see train_step_parallel): begin_step() advances the step count of `state`
  /// and returns the step's scalars; update_range() then applies the update to entries
  /// [offset, offset + len) of params/grad/state. step() is exactly begin_step() followed by
  /// update_range() over blocks, so both paths give bit-identical parameters. Throws like step().
  AdamStepScalars begin_step(Eigen::Index num_params, AdamState& state) const;
  static void update_range(const AdamStepScalars& c, float* params, const float* grad, AdamState& state,
                           Eigen::Index offset, Eigen::Index len);
  /// Checks that `state` was created for the slot layout of `net` (nn.E012).
  static void check_layout(const Mlp& net, const AdamState& state);

 private:
  AdamOptions opt_;
};

}  // namespace f1ope::nn
