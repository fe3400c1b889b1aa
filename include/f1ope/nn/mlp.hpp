// Small multilayer perceptrons in plain Eigen (the design card rules out LibTorch): dense layers,
// ReLU between them, float32, hand-written backward.
//
// Layout: activations are column-major `features x batch` matrices, so every layer is one GEMM
// Z = W X + b with W stored `out x in` (PyTorch's nn.Linear layout). All parameters of a network
// live in one contiguous float vector (per layer: W column-major, then b), so optimisers, Polyak
// updates, gradient reductions and serialisation work on flat vectors; a parameter *slot* is a
// (layer, weight|bias) pair identified by its index in `Mlp::slots()`, never by a pointer.
//
// Model/workspace split (Pinocchio style): `Mlp` holds only parameters and is read-only during
// forward/backward; the mutable caches live in `MlpWorkspace`, one per thread / ensemble member.
#pragma once

#include <Eigen/Core>

#include <cstdint>
#include <string>
#include <vector>

#include "f1ope/core/rng.hpp"

namespace f1ope::nn {

using MatrixXf = Eigen::MatrixXf;  ///< column-major float matrix
using VectorXf = Eigen::VectorXf;

/// Layer sizes of an MLP: input -> hidden[0] -> ... -> hidden[k-1] -> output (ReLU after every
/// hidden layer, identity on the output).
struct MlpShape {
  int input = 0;
  std::vector<int> hidden;
  int output = 0;

  int num_layers() const { return static_cast<int>(hidden.size()) + 1; }
  int layer_in(int l) const { return l == 0 ? input : hidden[static_cast<size_t>(l - 1)]; }
  int layer_out(int l) const { return l + 1 == num_layers() ? output : hidden[static_cast<size_t>(l)]; }
  /// Total parameter count.
  Eigen::Index num_params() const;
  /// "9-256-256-14".
  std::string to_string() const;
  bool operator==(const MlpShape& o) const {
    return input == o.input && hidden == o.hidden && output == o.output;
  }
  bool operator!=(const MlpShape& o) const { return !(*this == o); }
};

/// One parameter tensor in the flat vector: `rows x cols` column-major at `offset`.
struct ParamSlot {
  Eigen::Index offset = 0;
  int rows = 0;
  int cols = 0;  ///< 1 for biases
  Eigen::Index size() const { return static_cast<Eigen::Index>(rows) * cols; }
};

/// Weight initialisation schemes.
enum class InitScheme {
  /// PyTorch nn.Linear default: W and b ~ U(-1/sqrt(fan_in), 1/sqrt(fan_in)).
  kUniformFanIn,
  /// Orthogonal W (torch.nn.init.orthogonal_, gain 1) with the default uniform fan-in bias, as
  /// the thesis code uses (thesis_code_differences.md §7.3, §8).
  kOrthogonal,
};

/// Parameters of a dense ReLU network. Cheap to copy (one vector); immutable during forward and
/// backward passes, so one Mlp can be shared by many threads, each with its own MlpWorkspace.
class Mlp {
 public:
  Mlp() = default;
  /// Zero-initialised parameters of the given shape. Throws ConfigError (nn.E001) on sizes < 1.
  explicit Mlp(MlpShape shape);
  /// Parameters initialised from `seed` (deterministic, independent of thread count).
  Mlp(MlpShape shape, std::uint64_t seed, InitScheme scheme = InitScheme::kUniformFanIn);

  /// Re-initialises all parameters with `rng`.
  void init(Rng& rng, InitScheme scheme = InitScheme::kUniformFanIn);

  const MlpShape& shape() const { return shape_; }
  int num_layers() const { return shape_.num_layers(); }
  int input_dim() const { return shape_.input; }
  int output_dim() const { return shape_.output; }
  Eigen::Index num_params() const { return params_.size(); }
  /// Slots in order: layer 0 weight, layer 0 bias, layer 1 weight, ...
  const std::vector<ParamSlot>& slots() const { return slots_; }

  /// Flat parameter vector (see file comment for the layout).
  const VectorXf& params() const { return params_; }
  VectorXf& mutable_params() { return params_; }

  /// Weight of layer l (`out x in`) and bias (`out`), as views into params().
  Eigen::Map<const MatrixXf> weight(int l) const;
  Eigen::Map<MatrixXf> mutable_weight(int l);
  Eigen::Map<const VectorXf> bias(int l) const;
  Eigen::Map<VectorXf> mutable_bias(int l);

 private:
  MlpShape shape_;
  std::vector<ParamSlot> slots_;
  VectorXf params_;
};

/// Mutable caches of one forward/backward pass: the input and post-activation output of every
/// layer, and the back-propagated deltas. Resized on demand; reusing a workspace for the same
/// batch size allocates nothing.
struct MlpWorkspace {
  std::vector<MatrixXf> act;  ///< act[0] = input copy, act[l+1] = output of layer l (features x batch;
                              ///< hidden ones may carry padding rows below the features)
  MatrixXf delta;             ///< dLoss/dZ of the current layer
  MatrixXf delta_prev;        ///< dLoss/dZ of the layer below
  MatrixXf input_grad;        ///< dLoss/dInput (filled when requested)
  MatrixXf weight_t;          ///< scratch: transposed weight of the layer being back-propagated

  /// Network output of the last forward pass (`output x batch`).
  const MatrixXf& output() const { return act.back(); }
};

/// Forward pass: X is `input x batch` (column-major); returns the `output x batch` result, also
/// kept in ws.output(), and caches activations for backward(). Throws ShapeError on a wrong
/// input row count.
const MatrixXf& forward(const Mlp& net, const Eigen::Ref<const MatrixXf>& X, MlpWorkspace& ws);

/// Backward pass for the last forward() with this workspace. `d_output` = dLoss/dOutput,
/// `output x batch`. Writes dLoss/dParams (flat, same layout as params()) into `grad`:
/// overwritten unless `accumulate`, in which case it is added. If `want_input_grad`,
/// ws.input_grad receives dLoss/dX (`input x batch`).
void backward(const Mlp& net, const Eigen::Ref<const MatrixXf>& d_output, MlpWorkspace& ws,
              Eigen::Ref<VectorXf> grad, bool accumulate = false, bool want_input_grad = false);

/// Inference-only forward pass into `out` (`output x batch`), using ws as scratch.
void predict(const Mlp& net, const Eigen::Ref<const MatrixXf>& X, MlpWorkspace& ws,
             Eigen::Ref<MatrixXf> out);

/// Polyak/soft update of a target network: target <- tau * source + (1 - tau) * target
/// (FQE, thesis_code_differences.md §8, tau = 0.005). tau = 1 copies. Throws ShapeError (nn.E002) when
/// the shapes differ and ConfigError (nn.E003) when tau is outside [0, 1].
void soft_update(Mlp& target, const Mlp& source, float tau);
/// The checks of soft_update(): ShapeError (nn.E002) when the shapes differ, ConfigError
/// (nn.E003) when tau is outside [0, 1]. The fused training steps check their targets with it.
void check_soft_update(const Mlp& target, const Mlp& source, float tau);

/// soft_update() of the parameter entries [offset, offset + len) only (fused training steps,
/// parallel over ranges); soft_update() is exactly this over the whole vector. No checks: the
/// caller validates shapes and tau once.
void soft_update_range(Mlp& target, const Mlp& source, float tau, Eigen::Index offset, Eigen::Index len);

}  // namespace f1ope::nn
