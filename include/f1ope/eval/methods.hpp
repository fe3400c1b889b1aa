// Model methods of the benchmark (issue 8): per-target building blocks behind the registered
// simulation / nm-* / dm-* / am / adm / ensembles (thesis §4.1), fqe-l2 / fqe-dd (§4.2) and
// dr-* (§4.4) methods. Models are trained inside the grid as shared artifacts (artifacts.hpp):
//  - dynamics model per (model kind, ensemble size, seed, mb_steps, mb_batch, mb_lr,
//    mb_weight_decay, mb_hidden, train.h5 hash): file models/mb-<method>-seed<S>-<key>.bin
//    (the `train-dynamics --seed S` model), shared by every reward and target;
//  - rollout returns per (model, target, rollout settings, gamma, seed) in memory (all four
//    rewards come from one rollout set, §4.1.6);
//  - FQE model per (variant, reward, target, seed, fqe_* settings incl. fqe_features, gamma, train.h5 hash, map):
//    models/fqe-<variant>-<reward>-seed<S>-<key>.bin (the `train-fqe --seed S` model, with its
//    attributes, so `estimate --method fqe --model FILE` reads it), checkpointed to <file>.ckpt
//    every fqe_checkpoint_every steps, so a killed run resumes inside the training;
//  - DR values Q(s_t, a_t), V(s_{t+1}), V(s_0) per (FQE-DD model, dr_* settings, seed) in memory,
//    shared by the four dr-* methods.
// Seeds: training seed = job seed; rollout seed of eval agent j = derive_seed(seed, j, 0) (as
// `estimate --method mb --seed`); FQE / DR sampling seed = job seed. Results never depend on
// --jobs or the thread count.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "f1ope/eval/benchmark.hpp"
#include "f1ope/nn/serialize.hpp"
#include "f1ope/ope/fqe/f1tenth.hpp"
#include "f1ope/ope/fqe/fqe.hpp"
#include "f1ope/ope/mb/dynamics_model.hpp"

namespace f1ope::eval {

/// Dynamics-model training settings (params.mb_*; thesis defaults §4.1.2).
struct MbSettings {
  int steps = 10000;                           ///< mb_steps
  int batch = 256;                             ///< mb_batch
  double lr = 1e-3;                            ///< mb_lr (Adam)
  double weight_decay = 1e-4;                  ///< mb_weight_decay (L2)
  std::vector<int> hidden{256, 256, 256, 256};  ///< mb_hidden
};
MbSettings mb_settings(const BenchmarkConfig& cfg);

/// Model kind of an MB registry name ("nm-mse" -> (kNmMse, 1), "adm5" -> (kAdm, 5)); false if
/// the name is not a model-based method.
bool mb_method_kind(const std::string& method, ope::mb::ModelType* type, int* ensemble);

/// Cache key and file name (under <out>/models) of a dynamics-model artifact.
std::string dynamics_model_key(const BenchmarkInputs& in, const BenchmarkConfig& cfg, const std::string& method,
                               std::uint64_t seed);
std::string dynamics_model_file(const BenchmarkInputs& in, const BenchmarkConfig& cfg, const std::string& method,
                                std::uint64_t seed);
/// The trained (or loaded) dynamics model of an MB method and seed: once per key per process.
std::shared_ptr<const ope::mb::DynamicsModel> dynamics_model_artifact(const BenchmarkInputs& in,
                                                                      const BenchmarkConfig& cfg,
                                                                      const std::string& method, std::uint64_t seed);

/// Estimates-file entry of one target from its rollouts' discounted returns (n x 4, columns in
/// data::kAllRewards order): mean and std (ddof 0) of the reward's column; with bootstrap B > 0 the
/// percentile CI (level) of the mean from B resamples of the rollouts, resample b drawing from
/// Rng(derive_seed(derive_seed(seed, agent_index, 1), b)) (the rollouts use derive_seed(seed,
/// agent_index, 0), so the streams never coincide). Shared with `estimate --method mb|simulation`.
AgentEstimateEntry rollout_entry(const std::string& agent, const Eigen::MatrixXd& returns, data::Reward reward,
                                 int bootstrap, double level, std::uint64_t seed, int agent_index);

/// FQE training settings (params.fqe_*; thesis defaults §4.2, THESIS_CODE_NOTES §8).
struct FqeSettings {
  long long steps = 200000;                     ///< fqe_steps
  int batch = 256;                              ///< fqe_batch
  double lr = 1e-4;                             ///< fqe_lr (AdamW)
  double weight_decay = 1e-5;                   ///< fqe_weight_decay (decoupled)
  std::vector<int> hidden{256, 256, 256, 256};  ///< fqe_hidden
  double tau = 0.005;                           ///< fqe_tau (Polyak)
  int n_actions = 20;                           ///< fqe_n_actions: actions per start (Eq. 2.6)
  ope::fqe::FeatureSet features = ope::fqe::FeatureSet::kTable42;  ///< fqe_features: table-4.2 | thesis-code
  long long checkpoint_every = 10000;           ///< fqe_checkpoint_every (runtime only)
};
FqeSettings fqe_settings(const BenchmarkConfig& cfg);
/// params.fqe_features (default table-4.2); ConfigError (eval.E1606) on another value.
ope::fqe::FeatureSet fqe_feature_set(const BenchmarkConfig& cfg);

/// A trained FQE model with the feature transform (set and training-set statistics) of its input.
struct FqeArtifact {
  ope::fqe::FqeModel model;
  ope::fqe::F1tenthFeatures features;
};
std::string fqe_model_key(const BenchmarkInputs& in, const BenchmarkConfig& cfg, ope::fqe::Variant variant,
                          const std::string& reward, const std::string& target, std::uint64_t seed);
std::string fqe_model_file(const BenchmarkInputs& in, const BenchmarkConfig& cfg, ope::fqe::Variant variant,
                           const std::string& reward, const std::string& target, std::uint64_t seed);
/// The trained (or loaded / resumed) FQE model: once per key per process.
std::shared_ptr<const FqeArtifact> fqe_model_artifact(const BenchmarkInputs& in, const BenchmarkConfig& cfg,
                                                      ope::fqe::Variant variant, const std::string& reward,
                                                      const std::string& target, std::uint64_t seed);

}  // namespace f1ope::eval
