// Fitted Q-Evaluation (§2.4.2, §4.2, Alg. 2.1; thesis_code_differences.md §8 and Decisions) over a generic
// transition set, so it runs on small synthetic MDPs as well as on F1TENTH datasets.
//
//  - Q(s, a) is an MLP over concat(state features, action features) (F1TENTH: f1tenth.hpp
//    FeatureSet, by default the 8 normalised Table 4.2 + t/250 dims and the 2 normalised
//    absolute-action dims) -> 4 x 256 ReLU -> 1 output (FQE-L2) or K logits (FQE-DD).
//  - FQE-L2 (Eq. 4.5): Q = value_scale * net (value_scale = 1/(1 - gamma) = 100), target
//    y = clamp(r + gamma m Q'(s', a'), v_min, v_max), loss = sum over the batch of (y - Q)^2.
//  - FQE-DD (Eq. 4.6-4.8): softmax over K atoms on [v_min, v_max], the C51 projection of
//    r + gamma m z under the target network's pmf at (s', a'), cross-entropy (mean over batch).
//  - m = 1 - d is the per-transition bootstrap mask (0 at every trajectory end, §8).
//  - Target network Q': copy at init, Polyak update tau = 0.005 after every AdamW step
//    (lr 1e-4, wd 1e-5); the value is read from the target network (thesis_code_differences.md, Decisions).
//  - Mini-batches: each epoch (ceil(N / batch) steps, last batch shorter, like a shuffled
//    DataLoader) visits a fresh permutation; the target policy's next actions a' ~ pi(s') are
//    re-sampled for all transitions at the start of every epoch (§8).
//
// Determinism: every random draw is a function of (seed, counter) only — network init
// Rng(derive_seed(seed, 0)), epoch e's permutation Rng(derive_seed(seed, 1, e)), epoch e's
// next-action sampler seed derive_seed(seed, 2, e) — so the complete "RNG state" of a training
// run is (seed, step). A checkpoint (network, target network, AdamW moments and step count,
// seed, step, options, sampler id, data fingerprint) therefore resumes bit-exactly. The batch split over
// OpenMP threads uses a fixed chunking (nn/parallel.hpp): results are bit-identical for any
// thread count.
#pragma once

#include <Eigen/Core>

#include <cstdint>
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include "f1ope/nn/adam.hpp"
#include "f1ope/nn/mlp.hpp"
#include "f1ope/nn/parallel.hpp"
#include "f1ope/nn/serialize.hpp"
#include "f1ope/ope/fqe/c51.hpp"

namespace f1ope::ope::fqe {

using MatrixXf = Eigen::MatrixXf;
using VectorXf = Eigen::VectorXf;

enum class Variant {
  kL2,              ///< FQE-L2, Eq. 4.5
  kDistributional,  ///< FQE-DD (C51), Eq. 4.6-4.8
};
/// "l2" | "dd".
std::string to_string(Variant v);
/// Inverse of to_string; throws ConfigError (ope.E110).
Variant parse_variant(const std::string& name);

struct FqeOptions {
  Variant variant = Variant::kDistributional;
  std::vector<int> hidden{256, 256, 256, 256};  ///< hidden layer widths (§8: 4 x 256)
  double gamma = 0.99;
  double lr = 1e-4;             ///< AdamW learning rate
  double weight_decay = 1e-5;   ///< AdamW decoupled weight decay
  int batch_size = 256;
  long long num_steps = 200000;  ///< paper; the code read step 190 000 (thesis_code_differences.md §8)
  double tau = 0.005;           ///< Polyak rate of the target network
  float value_scale = 100.0f;   ///< FQE-L2 output scale, 1/(1 - gamma)
  Support support{};            ///< FQE-DD atoms; [v_min, v_max] is also the FQE-L2 target clamp
  long long checkpoint_every = 10000;  ///< train_fqe(): checkpoint period in steps (0 = never)
  int num_threads = 0;                 ///< OpenMP threads (0 = default); never changes results
  Eigen::Index chunk_cols = 128;       ///< batch chunk width of the data-parallel pass (part of the result)
  nn::InitScheme init = nn::InitScheme::kOrthogonal;  ///< §8: orthogonal weights
  /// Identity of everything outside the TransitionSet that changes the numbers, i.e. the
  /// next-action sampler (F1TENTH: f1tenth_sampler_id). Stored in checkpoints; a checkpoint of
  /// another sampler id is refused.
  std::string sampler_id;

  /// Ceres-style validation; on failure writes a message naming the field.
  [[nodiscard]] bool validate(std::string* error) const;
};

/// N transitions (s, a, r, m, s'), column-major `features x N`. Features are what the Q network
/// sees (already normalised by the caller).
struct TransitionSet {
  MatrixXf states;       ///< Ds x N
  MatrixXf actions;      ///< Da x N
  VectorXf rewards;      ///< N, r_t (unnormalised)
  VectorXf mask;         ///< N, 1 - d_t in [0, 1] (0: nothing is bootstrapped)
  MatrixXf next_states;  ///< Ds x N, s_{t+1} (any finite value where mask = 0)

  Eigen::Index size() const { return rewards.size(); }
  int state_dim() const { return static_cast<int>(states.rows()); }
  int action_dim() const { return static_cast<int>(actions.rows()); }
  /// Throws ShapeError (ope.E111) on inconsistent shapes or N = 0, ConfigError (ope.E112) on
  /// non-finite values or a mask outside [0, 1]. `what` names the source in the message.
  void validate(const std::string& what = "TransitionSet") const;
  /// CRC-32 over all arrays (guards resuming a checkpoint on other data).
  std::uint32_t fingerprint() const;
};

/// Target-policy action sampler: fills `out` (Da x M) with one action per state of the set the
/// sampler was built for (e.g. all next states s'_i of a TransitionSet, or the initial states).
/// Item i must draw only from Rng(derive_seed(seed, i)) so results do not depend on threads.
/// Actions are in the model's action space. F1TENTH: the stochastic target agent at the logged
/// pose with lidar ray-cast from the map, through fqe::F1tenthFeatures::actions (f1tenth.hpp).
using ActionSampler = std::function<void(std::uint64_t seed, Eigen::Ref<MatrixXf> out)>;

/// A trained Q function (the target network of an FQE run): immutable, thread-safe queries.
class FqeModel {
 public:
  FqeModel() = default;
  FqeModel(Variant variant, nn::Mlp net, int state_dim, int action_dim, float value_scale, Support support);

  Variant variant() const { return variant_; }
  int state_dim() const { return state_dim_; }
  int action_dim() const { return action_dim_; }
  const nn::Mlp& network() const { return net_; }
  const Support& support() const { return support_; }
  float value_scale() const { return value_scale_; }

  /// Q(s, a) for M pairs: states Ds x M, actions Da x M -> out (M). L2: clamp(scale * net,
  /// v_min, v_max); DD: sum_j softmax_j z_j (Eq. 4.6). Throws ShapeError (ope.E113).
  void q_values(const Eigen::Ref<const MatrixXf>& states, const Eigen::Ref<const MatrixXf>& actions,
                Eigen::Ref<VectorXf> out) const;
  VectorXf q_values(const Eigen::Ref<const MatrixXf>& states, const Eigen::Ref<const MatrixXf>& actions) const;

  /// Model file (nn bundle, kind "fqe-l2" | "fqe-dd"); `attributes` are stored alongside (e.g.
  /// target agent, reward) and `normalizers` as named bundle normalisers (e.g. the feature
  /// statistics "state"; read back with bundle->normalizer(name)). Atomic write; load throws
  /// IoError naming the file.
  void save(const std::filesystem::path& path,
            const std::vector<std::pair<std::string, std::string>>& attributes = {},
            const std::vector<std::pair<std::string, nn::Normalizer>>& normalizers = {}) const;
  static FqeModel load(const std::filesystem::path& path, nn::ModelBundle* bundle = nullptr);

 private:
  Variant variant_ = Variant::kDistributional;
  nn::Mlp net_;
  int state_dim_ = 0;
  int action_dim_ = 0;
  float value_scale_ = 100.0f;
  Support support_{};
};

/// FQE-L2 Bellman targets (Eq. 4.5): y_n = clamp(r_n + disc_n * scale * out_n, v_min, v_max),
/// out: 1 x n raw target-network outputs, disc_n = gamma m_n. Writes y (1 x n).
void l2_targets(const Eigen::Ref<const MatrixXf>& target_out, const Eigen::Ref<const VectorXf>& rewards,
                const Eigen::Ref<const VectorXf>& discount, float value_scale, const Support& support,
                Eigen::Ref<MatrixXf> y);

/// One FQE training run. Holds references to `data` and `sampler`, which must outlive it.
class FqeTrainer {
 public:
  /// Throws ConfigError (ope.E114) on invalid options, and TransitionSet::validate's errors.
  FqeTrainer(const TransitionSet& data, ActionSampler next_action_sampler, FqeOptions options, std::uint64_t seed);

  long long step() const { return step_; }
  std::uint64_t seed() const { return seed_; }
  const FqeOptions& options() const { return opt_; }
  const nn::Mlp& network() const { return net_; }
  const nn::Mlp& target_network() const { return target_; }
  const nn::AdamState& optimizer_state() const { return adam_state_; }
  long long steps_per_epoch() const;

  /// One gradient step; returns its loss (L2: batch sum; DD: batch mean).
  double train_step();
  /// Runs until step() == min(step() + n, options().num_steps); calls on_step(step, loss) after
  /// every step if given. Returns the mean loss of the steps run (0 if none).
  double train(long long n, const std::function<void(long long, double)>& on_step = {});

  /// The current Q estimate (target network, thesis_code_differences.md, Decisions).
  FqeModel model() const;

  /// Checkpoint = nn bundle (kind "fqe-checkpoint", format 2): q, q_target, AdamW m/v/t, step,
  /// seed, options, sampler id, data fingerprint. Atomic write.
  void save_checkpoint(const std::filesystem::path& path) const;
  /// Restores a checkpoint of the SAME run: throws IoError on unreadable files or another format
  /// (format 1 had no sampler id) and ConfigError (ope.E115, naming the file and the field) when
  /// variant, network shape, hyper-parameters, seed, sampler id or data differ, or when the
  /// checkpoint's step is beyond options().num_steps.
  void load_checkpoint(const std::filesystem::path& path);

 private:
  void begin_epoch(long long epoch);

  const TransitionSet& data_;
  ActionSampler sampler_;
  FqeOptions opt_;
  std::uint64_t seed_;
  nn::Mlp net_, target_;
  nn::Adam adam_;
  nn::AdamState adam_state_;
  long long step_ = 0;
  // Per-epoch state (a pure function of seed and epoch).
  long long epoch_ = -1;
  std::vector<Eigen::Index> perm_;
  MatrixXf next_actions_;  // Da x N
  // Scratch.
  MatrixXf x_, xn_, y_;
  VectorXf r_, disc_;
  nn::DataParallelWorkspace target_dp_;  // predict_parallel of the target network
  MatrixXf target_q_;                     // Q_theta'(s', a') of the batch
  std::vector<MatrixXf> target_probs_;  // per chunk: softmax of the target network (FQE-DD)
  nn::DataParallelWorkspace dp_;
};

/// Trains to options.num_steps, writing `checkpoint` every options.checkpoint_every steps (and
/// at the end) if a path is given; resumes from it when the file exists. on_step as in
/// FqeTrainer::train. Returns the final model (target network).
FqeModel train_fqe(const TransitionSet& data, const ActionSampler& next_action_sampler, const FqeOptions& options,
                   std::uint64_t seed, const std::filesystem::path& checkpoint = {},
                   const std::function<void(long long, double)>& on_step = {});

struct FqeEstimate {
  double value = 0.0;            ///< Eq. 2.6: mean over starts and sampled actions
  Eigen::VectorXd per_start;     ///< M: mean over the n_actions draws of Q(s0_m, a)
  Eigen::VectorXd per_draw;      ///< n_actions: mean over starts of draw k (the code's 20 means)
};

/// Eq. 2.6: V = (1/M) sum_m (1/K) sum_k Q(s0_m, a_k), a_k ~ pi(s0_m), K = n_actions (20, §8).
/// initial_states: Ds x M; initial_sampler(seed_k, out Da x M) draws one action per start, with
/// seed_k = derive_seed(seed, k). Throws ShapeError (ope.E113), ConfigError (ope.E116) on
/// n_actions < 1 or M = 0.
FqeEstimate estimate_fqe(const FqeModel& model, const Eigen::Ref<const MatrixXf>& initial_states,
                         const ActionSampler& initial_sampler, int n_actions = 20, std::uint64_t seed = 0);

}  // namespace f1ope::ope::fqe
