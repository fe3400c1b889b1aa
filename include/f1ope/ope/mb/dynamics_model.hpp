// Learned dynamics models of model-based OPE (thesis §4.1, Table 4.1; thesis_code_differences.md §7):
// Naive Model (MSE / LL), Delta Model (MSE / LL, Eq. 4.4), Autoregressive Model (Alg. 4.1/4.2),
// Autoregressive Delta Model (§4.1.5), each optionally an ensemble trained on per-batch bootstrap
// resamples (§7.4), with a batch predict(states, actions) -> next states.
//
// State (7, thesis Table 4.2 order, see StateIndex): [x, y, sin theta, cos theta, v_x, v_y,
// omega] in world units (m, m, -, -, m/s, m/s, rad/s). Action (2): the absolute command
// [steer (rad), speed (m/s)] applied at t. Both are normalised inside with training-set statistics
// (unbiased std floored at 1e-8; sin/cos keep mean 0, std 1 so the unit-circle renormalisation of
// the Delta models is exact in normalised space; §2.3 of the notes). Matrices are column-major
// `dim x n` (one column per transition).
//
// Choices where the text is silent (thesis_code_differences.md §7): log-variance heads with the loss clamp
// [-10, 10] for every LL model (thesis_code_differences.md §7.3); LL losses are the batch mean of the
// summed per-dimension Gaussian NLL; the output clamp to the training-state range (x, y widened by
// 2 normalised units) is applied at prediction time only; inference uses the means.
#pragma once

#include <Eigen/Core>

#include <cstdint>
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include "f1ope/nn/adam.hpp"
#include "f1ope/nn/mlp.hpp"
#include "f1ope/nn/serialize.hpp"

namespace f1ope::ope::mb {

inline constexpr int kStateDim = 7;
inline constexpr int kActionDim = 2;
/// Row of each state component (thesis Table 4.2 order).
enum StateIndex : int { kX = 0, kY = 1, kSin = 2, kCos = 3, kVx = 4, kVy = 5, kOmega = 6 };

/// Models of Table 4.1.
enum class ModelType { kNmMse, kNmLl, kDmMse, kDmLl, kAm, kAdm };
/// "nm-mse", "nm-ll", "dm-mse", "dm-ll", "am", "adm".
std::string to_string(ModelType t);
/// Inverse of to_string; throws ConfigError (ope.E101) naming the value.
ModelType parse_model_type(const std::string& name);

/// Training transitions in world units: states_{t}, absolute actions a_t, states_{t+1}.
struct Transitions {
  Eigen::MatrixXf states;       ///< 7 x N
  Eigen::MatrixXf actions;      ///< 2 x N
  Eigen::MatrixXf next_states;  ///< 7 x N
};

/// Documented size limits (docs/errors.md, "Input limits"): a request beyond them is refused
/// instead of allocating for hours.
inline constexpr int kMaxEnsemble = 64;
inline constexpr int kMaxHiddenWidth = 8192;
inline constexpr int kMaxHiddenLayers = 16;

struct DynamicsTrainOptions {
  int steps = 10000;                         ///< gradient steps (§4.1.2)
  int batch_size = 256;                      ///< transitions per step
  int ensemble = 1;                          ///< members; >1 trains on bootstrap resamples (§7.4)
  std::uint64_t seed = 0;                    ///< all randomness derives from it
  std::vector<int> hidden = {256, 256, 256, 256};
  nn::AdamOptions adam = {1e-3, 0.9, 0.999, 1e-8, 1e-4, false};  ///< torch Adam, L2 wd 1e-4
  nn::InitScheme init = nn::InitScheme::kOrthogonal;             ///< as the thesis code
  float dt = 1.0f / 20.0f;                   ///< Eq. 4.4 time step (20 Hz)
  float xy_clamp_margin = 2.0f;              ///< widening of the x, y output clamp (normalised)
  int threads = 0;                           ///< OpenMP threads (0 = default); never changes results
  /// Called after every step with (step index, loss averaged over members).
  std::function<void(int, double)> on_step;

  /// Ceres-style validation naming the field.
  [[nodiscard]] bool validate(std::string* error) const;
};

/// A trained (ensemble of) dynamics model(s). Immutable after training; predict() is const and
/// thread-safe.
class DynamicsModel {
 public:
  /// Trains `type` on `data`. Throws ShapeError (ope.E102) on inconsistent matrices, ConfigError
  /// (ope.E103) on invalid options or fewer than 2 transitions.
  static DynamicsModel train(ModelType type, const Transitions& data, const DynamicsTrainOptions& options);
  /// Members [first, first + count) of the ensemble train() would train with `options` (same
  /// initialisation, batches and bootstrap streams, §7.4), so a cluster trains each member as a task
  /// of its own: join() of all parts in member order is bit-identical to train(). Throws as train()
  /// and ConfigError (ope.E1700) on a range outside [0, options.ensemble).
  static DynamicsModel train_members(ModelType type, const Transitions& data, const DynamicsTrainOptions& options,
                                     int first, int count);
  /// The ensemble of the members of `parts` in order (train_members outputs of one training).
  /// Throws ConfigError (ope.E1701) on no parts or parts of other kinds, time steps, normalisers or
  /// clamps.
  static DynamicsModel join(const std::vector<DynamicsModel>& parts);

  /// Next states (7 x n, world units) for states (7 x n) and absolute actions (2 x n): the mean
  /// over members of each member's clamped mean prediction. Throws ShapeError (ope.E104).
  /// OpenMP-parallel over (member, 32-column chunk) items with the default thread count (serial
  /// inside an enclosing parallel region); bit-identical for any thread count.
  Eigen::MatrixXf predict(const Eigen::Ref<const Eigen::MatrixXf>& states,
                          const Eigen::Ref<const Eigen::MatrixXf>& actions) const;
  /// One member's prediction (world units).
  Eigen::MatrixXf predict_member(int member, const Eigen::Ref<const Eigen::MatrixXf>& states,
                                 const Eigen::Ref<const Eigen::MatrixXf>& actions) const;

  ModelType type() const { return type_; }
  int ensemble_size() const { return static_cast<int>(members_.size()); }
  float dt() const { return dt_; }
  const nn::Normalizer& state_normalizer() const { return state_norm_; }
  const nn::Normalizer& action_normalizer() const { return action_norm_; }
  /// Output clamp bounds in normalised state space (7 each).
  const Eigen::VectorXf& clamp_lo() const { return clamp_lo_; }
  const Eigen::VectorXf& clamp_hi() const { return clamp_hi_; }

  /// Saves atomically (nn model file, kind "mb-dynamics"); load() rejects other kinds/versions/
  /// corrupt files with IoError naming the file.
  void save(const std::filesystem::path& path) const;
  static DynamicsModel load(const std::filesystem::path& path);

  /// Network input of one Autoregressive-Model pass (Alg. 4.1/4.2), normalised: rows
  /// [s (7), s' with dims >= `dim` zeroed (7), one-hot(dim) (7), a (2)] = 23 x n. For ADM
  /// (`delta` true) the current x, y, sin, cos are zeroed as well and the one-hot of dim 2 also
  /// sets row 3 (sin and cos predicted jointly). Exposed for tests of the masking.
  static Eigen::MatrixXf autoregressive_input(const Eigen::Ref<const Eigen::MatrixXf>& s,
                                              const Eigen::Ref<const Eigen::MatrixXf>& s_next,
                                              const Eigen::Ref<const Eigen::MatrixXf>& a, int dim, bool delta);

  struct Member {
    nn::Mlp a;  ///< the network (NM, AM) or the A network (DM, ADM)
    nn::Mlp b;  ///< the B network (DM, ADM); empty otherwise
  };
  const Member& member(int m) const { return members_[static_cast<size_t>(m)]; }

 private:
  struct PredictWorkspace;
  /// One member's clamped normalised prediction of one column chunk into ws.out.
  void predict_chunk(const Member& m, const Eigen::Ref<const Eigen::MatrixXf>& sn,
                     const Eigen::Ref<const Eigen::MatrixXf>& an, PredictWorkspace& ws) const;
  /// Clamped normalised predictions of members [m0, m1), OpenMP-parallel over (member, column
  /// chunk) items; bit-identical for any thread count.
  std::vector<Eigen::MatrixXf> predict_normalized(int m0, int m1, const Eigen::MatrixXf& sn,
                                                  const Eigen::MatrixXf& an) const;
  ModelType type_ = ModelType::kNmMse;
  float dt_ = 0.05f;
  nn::Normalizer state_norm_, action_norm_;
  Eigen::VectorXf clamp_lo_, clamp_hi_;
  std::vector<Member> members_;
};

}  // namespace f1ope::ope::mb
