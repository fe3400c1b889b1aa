// F1TENTH adapter of FQE / DR: Dataset rows -> the Q network's normalised state and action
// features (F1tenthFeatures: the thesis text's Table 4.2 state + time obs and normalised absolute
// action, §4.1.3 / §4.2.2, or the thesis code's 10-dim state and raw delta, thesis_code_differences.md §2.1,
// §2.3, §8), transitions with the bootstrap mask and self-looped last next state (§2.4, §8), and
// a next-action sampler that runs the stochastic target agent at given observations, optionally
// with lidar ray-cast from the map at the pose (§8: FQE; §10: DR uses the recorded scans), and
// returns its actions in the model's action space.
#pragma once

#include <Eigen/Core>

#include <filesystem>
#include <string>
#include <utility>
#include <vector>

#include "f1ope/agents/stochastic_agent.hpp"
#include "f1ope/data/dataset.hpp"
#include "f1ope/map/lidar.hpp"
#include "f1ope/nn/serialize.hpp"
#include "f1ope/ope/fqe/fqe.hpp"
#include "f1ope/sim/observation.hpp"

namespace f1ope::ope::fqe {

/// What the Q network sees (docs/ope_mb_fqe.md, "Q-network input"):
///  - kTable42 (default; issue #7 and the thesis text, §4.2.2 = §4.1.3 + time obs): state
///    [x, y, sin theta, cos theta, v_x, v_y, omega, t / 250] (Table 4.2 order, 8 dims), action
///    the absolute command prev + delta (speed clipped as the car wrapper does), both normalised.
///  - kThesisCode (thesis_code_differences.md §2.1, §8): state [x, y, sin theta, cos theta, omega, v_x,
///    v_y, prev_steer, prev_speed, t / 250] (10 dims, normalised), action the raw delta.
enum class FeatureSet { kTable42, kThesisCode };
/// "table-4.2" | "thesis-code".
std::string to_string(FeatureSet f);
/// Inverse of to_string; throws ConfigError (ope.E124) naming the value.
FeatureSet parse_feature_set(const std::string& name);
/// Number of state features: 8 (kTable42) or 10 (kThesisCode).
int state_dim(FeatureSet f);
/// Horizon used for the time observation t / 250 (§2.1).
inline constexpr double kTimeObsHorizon = 250.0;

/// Raw (unnormalised) state features of every row of `obs`: state_dim(set) x N, column-major.
MatrixXf raw_state_features(const sim::ObservationBatch& obs, FeatureSet set);

/// Absolute commands [steer rad, speed m/s] (2 x N) of the deltas (N x 2) taken at previous
/// commands prev_steer / prev_speed (N each): agents::absolute_command, the update of the car
/// wrapper, the data collection and the MB rollouts (§4.1.3: previous action plus delta).
MatrixXf absolute_actions(const Eigen::Ref<const Eigen::VectorXd>& prev_steer,
                          const Eigen::Ref<const Eigen::VectorXd>& prev_speed, const sim::ActionsX& delta);

/// Training-set normaliser of §2.3: per-dimension mean and unbiased std (torch.std) over all
/// columns, std floored at 1e-8; sin and cos dims (2, 3) use mean 0, std 1. Throws ShapeError
/// (ope.E120) on fewer than 2 columns or a row count other than 8 or 10.
nn::Normalizer fit_state_normalizer(const Eigen::Ref<const MatrixXf>& raw_features);

/// The Q network's input transform of one model: the feature set and its training-set
/// statistics. The one place where observations and delta actions become network inputs
/// (make_transitions, make_agent_sampler and through them FQE targets, Eq. 2.6 and DR).
struct F1tenthFeatures {
  FeatureSet set = FeatureSet::kTable42;
  nn::Normalizer state;   ///< state_dim(set) dims (fit_state_normalizer)
  nn::Normalizer action;  ///< kTable42: 2 dims, §2.3 statistics of the logged absolute actions; else empty

  /// Normalised state features (state_dim(set) x N) of every row of `obs`.
  MatrixXf states(const sim::ObservationBatch& obs) const;
  /// Network actions (2 x N) of deltas (N x 2) taken at previous commands prev_steer / prev_speed:
  /// kTable42 the normalised absolute_actions, kThesisCode the raw deltas.
  MatrixXf actions(const Eigen::Ref<const Eigen::VectorXd>& prev_steer,
                   const Eigen::Ref<const Eigen::VectorXd>& prev_speed, const sim::ActionsX& delta) const;
  /// Network actions of the logged rows of `ds`: kTable42 the normalised recorded absolute commands
  /// (Dataset::actions_absolute, what the car was sent), kThesisCode the raw logged deltas.
  MatrixXf logged_actions(const data::Dataset& ds) const;
  /// Throws ShapeError (ope.E120) naming `what` when a normaliser does not fit the set.
  void validate(const std::string& what) const;
};

/// Fits `set`'s statistics on a training set (all rows): the state normaliser on
/// raw_state_features, for kTable42 the action normaliser (§2.3, no cyclic dims) on the recorded
/// absolute commands (Dataset::actions_absolute). Throws fit_state_normalizer's errors.
F1tenthFeatures fit_f1tenth_features(const data::Dataset& train, FeatureSet set);

/// Observations of the next rows: row r -> row r + 1 of the same trajectory, the last row of each
/// trajectory -> itself (self-loop, §2.4).
sim::ObservationBatch next_observations(const data::Dataset& ds);

/// All transitions of `ds` (rows in dataset order): states = features.states(ds.obs), actions =
/// features.logged_actions(ds), rewards =
/// ds.rewards[reward], mask = 0 on the last row of every trajectory (crash or truncation, §8) and 1
/// elsewhere, next_states = features.states(next_observations). Throws ShapeError (ope.E120) when
/// the features are inconsistent, ConfigError (ope.E121) on an invalid dataset.
TransitionSet make_transitions(const data::Dataset& ds, data::Reward reward, const F1tenthFeatures& features);

/// Sampler of target-agent actions at the N observations `obs` (copied), in the model's action
/// space: features.actions of the sampled deltas at the observations' previous commands. Item i
/// uses Rng(derive_seed(seed, i)); out is 2 x N (float). If `lidar` is given, the observations'
/// scans are replaced once by the noise-free 54-ray cast at (x, y, theta) (map::cast_preprocessed).
/// For a policy with a truncated-normal law (the thesis agents: agent.truncated_normal_law) the
/// distribution is computed and prepared once here (agents::PreparedActionDistribution: the
/// controller does not run per call); each call only draws from it, bit-identical to
/// agent.sample(obs, rngs, ...). That sampler keeps no reference to `agent` and holds 2 N
/// prepared truncated normals (~190 bytes per row) and the previous commands. Any other policy is
/// sampled by its own agent.sample(obs, rngs, ...) at each call: that sampler keeps the
/// observations and a reference to `agent`, which must outlive it. Throws ShapeError (ope.E120) on inconsistent features.
ActionSampler make_agent_sampler(const agents::StochasticAgent& agent, sim::ObservationBatch obs,
                                 const F1tenthFeatures& features, const map::Lidar* lidar = nullptr);

/// FqeOptions::sampler_id of an F1TENTH FQE training: "target=<agent name>;map=<map content
/// hash>;features=<feature set>" (map::track_map_hash of the map the lidar is ray-cast on and the
/// racelines come from).
std::string f1tenth_sampler_id(const std::string& target, const std::string& map_hash, FeatureSet features);

/// Format tag of an F1TENTH FQE model file (`f1ope_cli train-fqe` output), bundle attribute
/// "format". Version 3 records the feature set and the action normaliser, version 2 what the model
/// was trained for (F1tenthFqeInfo); older files are rejected with a version error (ope.E122):
/// retrain them.
inline constexpr const char* kF1tenthFqeFormat = "f1ope.fqe-f1tenth.v3";

/// What an F1TENTH FQE model was trained for; stored as the bundle attributes "target",
/// "reward", "gamma" (%.17g, round-trips exactly) and "variant" (l2 | dd).
struct F1tenthFqeInfo {
  std::string target;                        ///< target agent name (StochasticAgent::name())
  data::Reward reward = data::Reward::kProgress;
  double gamma = data::kDefaultGamma;         ///< discount of the Bellman targets (FqeOptions::gamma)
  Variant variant = Variant::kDistributional;  ///< FQE-L2 / FQE-DD
};

/// An F1TENTH FQE model file: Q model, training info, the feature transform and the whole
/// bundle (other attributes, e.g. seed, steps, data, map).
struct F1tenthFqeFile {
  FqeModel model;
  F1tenthFqeInfo info;
  F1tenthFeatures features;
  nn::ModelBundle bundle;
};

/// Writes `model` with the format tag, `info`, the feature set (attribute "features") and its
/// normalisers ("state"; "action" for kTable42) and `extra` attributes (must not use the reserved
/// keys format/target/reward/gamma/variant/features). Throws ConfigError (ope.E1611) when
/// info.variant differs from model.variant(), a key is reserved, gamma is not in (0, 1], or the
/// features do not fit the model's dimensions; IoError on write.
void save_f1tenth_fqe(const std::filesystem::path& path, const FqeModel& model, const F1tenthFqeInfo& info,
                      const F1tenthFeatures& features,
                      const std::vector<std::pair<std::string, std::string>>& extra = {});

/// Loads a file written by save_f1tenth_fqe. Throws IoError (FqeModel::load's errors, and
/// ope.E122 naming the file and field on a missing / other format tag (older train-fqe: retrain),
/// a missing or unparsable target / reward / gamma / variant / features, a variant that differs
/// from the network's, or normalisers / state / action dims that do not fit the feature set).
F1tenthFqeFile load_f1tenth_fqe(const std::filesystem::path& path);

/// Throws ConfigError (ope.E123) naming `path` and the field (target, reward or gamma) when the
/// model was trained for another target agent, reward or discount than the estimate asks for
/// (gamma compared to a relative 1e-12).
void check_f1tenth_fqe_matches(const F1tenthFqeInfo& stored, const std::string& path, const std::string& target,
                               data::Reward reward, double gamma);

}  // namespace f1ope::ope::fqe
