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
#include <filesystem>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "f1ope/eval/benchmark.hpp"
#include "f1ope/nn/serialize.hpp"
#include "f1ope/ope/fqe/f1tenth.hpp"
#include "f1ope/ope/fqe/fqe.hpp"
#include "f1ope/ope/mb/dynamics_model.hpp"
#include "f1ope/ope/trajectory_batch.hpp"

namespace f1ope::eval {

/// Dynamics-model training settings (params.mb_*; thesis defaults §4.1.2).
/// Defaults: ope::mb::DynamicsTrainOptions (the paper's, §4.1.2).
struct MbSettings {
  int steps = ope::mb::DynamicsTrainOptions{}.steps;                ///< mb_steps
  int batch = ope::mb::DynamicsTrainOptions{}.batch_size;           ///< mb_batch
  double lr = ope::mb::DynamicsTrainOptions{}.adam.lr;              ///< mb_lr (Adam)
  double weight_decay = ope::mb::DynamicsTrainOptions{}.adam.weight_decay;  ///< mb_weight_decay (L2)
  std::vector<int> hidden = ope::mb::DynamicsTrainOptions{}.hidden;  ///< mb_hidden
};
MbSettings mb_settings(const BenchmarkConfig& cfg);

/// Importance-sampling batch of one target's training trajectories for a reward (§4.3): target
/// vs behaviour log-probs (clipped by `logprob_clip` when set), rewards, lengths, gamma. Shared by
/// the IS and DR methods and `estimate --diagnostics / --dump-weights`.
ope::TrajectoryBatch target_batch(const BenchmarkInputs& in, const BenchmarkConfig& cfg, const TargetInputs& target,
                                  data::Reward reward);

/// Model kind of an MB registry name ("nm-mse" -> (kNmMse, 1), "adm5" -> (kAdm, 5)); false if
/// the name is not a model-based method.
bool mb_method_kind(const std::string& method, ope::mb::ModelType* type, int* ensemble);

/// Cache key and file name (under <out>/models) of a dynamics-model artifact.
std::string dynamics_model_key(const BenchmarkInputs& in, const BenchmarkConfig& cfg, const std::string& method,
                               std::uint64_t seed);
std::string dynamics_model_file(const BenchmarkInputs& in, const BenchmarkConfig& cfg, const std::string& method,
                                std::uint64_t seed);
/// Trains the dynamics model of an MB method and seed with the config's mb_* settings (the service
/// behind `train-dynamics` and the grid's artifacts, so both give the same model).
ope::mb::DynamicsModel train_dynamics_model(const BenchmarkInputs& in, const BenchmarkConfig& cfg,
                                            const std::string& method, std::uint64_t seed,
                                            const std::function<void(int, double)>& on_step = {});
/// The training options of a model kind, ensemble size and seed from the config's mb_* settings,
/// validated (ConfigError eval.E133 naming the setting); cheap, so front ends call it before they
/// load any data (`train-dynamics --ensemble 1000000` fails at once).
ope::mb::DynamicsTrainOptions dynamics_train_options(const BenchmarkConfig& cfg, ope::mb::ModelType type,
                                                     int ensemble, std::uint64_t seed);
/// Same for a model kind and any ensemble size (`train-dynamics --model KIND --ensemble N`).
ope::mb::DynamicsModel train_dynamics_model(const BenchmarkInputs& in, const BenchmarkConfig& cfg,
                                            ope::mb::ModelType type, int ensemble, std::uint64_t seed,
                                            const std::function<void(int, double)>& on_step = {});
/// Member `member` of the ensemble of an MB method and seed, trained alone (a cluster task): the
/// join of all members (ope::mb::DynamicsModel::join) is the model train_dynamics_model trains.
ope::mb::DynamicsModel train_dynamics_member(const BenchmarkInputs& in, const BenchmarkConfig& cfg,
                                             const std::string& method, std::uint64_t seed, int member);
/// Stores a model as the artifact of (method, seed): its file under the store's folder (atomic) and
/// the in-process entry dynamics_model_artifact returns.
void put_dynamics_model(const BenchmarkInputs& in, const BenchmarkConfig& cfg, const std::string& method,
                        std::uint64_t seed, const ope::mb::DynamicsModel& model);
/// The dynamics model of an MB method and seed: the file `cfg.model` when set (its kind must be
/// the method's: ConfigError eval.E1508), else trained or loaded from the store, once per key per
/// process.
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

/// FQE training settings (params.fqe_*; thesis defaults §4.2, docs/thesis_code_differences.md §8).
/// Training defaults: ope::fqe::FqeOptions (the paper's, §4.2).
struct FqeSettings {
  long long steps = ope::fqe::FqeOptions{}.num_steps;            ///< fqe_steps
  int batch = ope::fqe::FqeOptions{}.batch_size;                 ///< fqe_batch
  double lr = ope::fqe::FqeOptions{}.lr;                         ///< fqe_lr (AdamW)
  double weight_decay = ope::fqe::FqeOptions{}.weight_decay;     ///< fqe_weight_decay (decoupled)
  std::vector<int> hidden = ope::fqe::FqeOptions{}.hidden;       ///< fqe_hidden
  double tau = ope::fqe::FqeOptions{}.tau;                       ///< fqe_tau (Polyak)
  int n_actions = 20;                                            ///< fqe_n_actions: actions per start (Eq. 2.6, §8)
  ope::fqe::FeatureSet features = ope::fqe::FeatureSet::kTable42;  ///< fqe_features: table-4.2 | thesis-code
  long long checkpoint_every = ope::fqe::FqeOptions{}.checkpoint_every;  ///< fqe_checkpoint_every (runtime only)
};
FqeSettings fqe_settings(const BenchmarkConfig& cfg);
/// params.fqe_features (default table-4.2); ConfigError (eval.E1606) on another value.
ope::fqe::FeatureSet fqe_feature_set(const BenchmarkConfig& cfg);

/// A trained FQE model with the feature transform (set and training-set statistics) of its input.
struct FqeArtifact {
  ope::fqe::FqeModel model;
  ope::fqe::F1tenthFeatures features;
  ope::fqe::F1tenthFqeInfo info;  ///< what it was trained for (target, reward, gamma, variant)
  std::string map;                ///< map YAML it was trained on ("" = unknown)
};
std::string fqe_model_key(const BenchmarkInputs& in, const BenchmarkConfig& cfg, ope::fqe::Variant variant,
                          const std::string& reward, const std::string& target, std::uint64_t seed);
std::string fqe_model_file(const BenchmarkInputs& in, const BenchmarkConfig& cfg, ope::fqe::Variant variant,
                           const std::string& reward, const std::string& target, std::uint64_t seed);
/// Trains the FQE model of (variant, reward, target, seed) with the config's fqe_* settings and
/// writes it to `path` in the train-fqe file format (checkpoints in <path>.ckpt; a killed training
/// resumes from it; removed after the save unless `keep_checkpoint`). The service behind `train-fqe`
/// and the grid's artifacts, so both write the same bytes for the same settings.
std::shared_ptr<const FqeArtifact> train_fqe_model(const BenchmarkInputs& in, const BenchmarkConfig& cfg,
                                                   ope::fqe::Variant variant, const std::string& reward,
                                                   const std::string& target, std::uint64_t seed,
                                                   const std::filesystem::path& path,
                                                   const std::function<void(long long, double)>& on_step = {},
                                                   bool keep_checkpoint = false);
/// The FQE model: the file `cfg.model` when set (trained for this target, reward, gamma and
/// variant, else ConfigError), else trained (or loaded / resumed) in the store, once per key per
/// process.
std::shared_ptr<const FqeArtifact> fqe_model_artifact(const BenchmarkInputs& in, const BenchmarkConfig& cfg,
                                                      ope::fqe::Variant variant, const std::string& reward,
                                                      const std::string& target, std::uint64_t seed);

}  // namespace f1ope::eval
