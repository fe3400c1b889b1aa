// F1TENTH adapter of FQE / DR: Dataset rows -> the 10-dim normalised Q-network state features,
// transitions with the bootstrap mask and self-looped last next state (THESIS_CODE_NOTES §2.1,
// §2.3, §2.4, §8), and a next-action sampler that runs the stochastic target agent at given
// observations, optionally with lidar ray-cast from the map at the pose (§8: FQE; §10: DR uses
// the recorded scans).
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

/// Number of state features: [x, y, sin theta, cos theta, omega, vx, vy, prev_steer, prev_speed,
/// t / 250] (§2.1 key order, time obs last).
inline constexpr int kF1tenthStateDim = 10;
/// Horizon used for the time observation t / 250 (§2.1).
inline constexpr double kTimeObsHorizon = 250.0;

/// Raw (unnormalised) state features of every row of `obs`: 10 x N, column-major.
MatrixXf raw_state_features(const sim::ObservationBatch& obs);

/// Training-set normaliser of §2.3: per-dimension mean and unbiased std (torch.std) over all
/// columns, std floored at 1e-8; sin and cos dims (2, 3) use mean 0, std 1. Throws ShapeError
/// (ope.E120) on fewer than 2 columns or a row count != 10.
nn::Normalizer fit_state_normalizer(const Eigen::Ref<const MatrixXf>& raw_features);

/// Observations of the next rows: row r -> row r + 1 of the same trajectory, the last row of each
/// trajectory -> itself (self-loop, §2.4).
sim::ObservationBatch next_observations(const data::Dataset& ds);

/// All transitions of `ds` (rows in dataset order): states = norm(raw features of row r),
/// actions = the raw delta actions (2 x N, §8: not normalised), rewards = ds.rewards[reward],
/// mask = 0 on the last row of every trajectory (crash or truncation, §8) and 1 elsewhere,
/// next_states = norm(features of next_observations). Throws ShapeError (ope.E120) when the
/// normaliser's dimension is not 10, ConfigError (ope.E121) on an invalid dataset.
TransitionSet make_transitions(const data::Dataset& ds, data::Reward reward, const nn::Normalizer& norm);

/// Sampler of target-agent delta actions at the N observations `obs` (copied): item i uses
/// Rng(derive_seed(seed, i)); out is 2 x N (float). If `lidar` is given, the observations' scans
/// are replaced once by the noise-free 54-ray cast at (x, y, theta) (map::cast_preprocessed).
/// The agent's action distribution is computed and prepared once here
/// (agents::PreparedActionDistribution: the controller does not run per call); each call only
/// draws from it, bit-identical to agent.sample(obs, rngs, ...). The sampler keeps no reference
/// to `agent` and holds 2 N prepared truncated normals (~190 bytes per row), not the observations.
ActionSampler make_agent_sampler(const agents::StochasticAgent& agent, sim::ObservationBatch obs,
                                 const map::Lidar* lidar = nullptr);

/// FqeOptions::sampler_id of an F1TENTH FQE training: "target=<agent name>;map=<map content
/// hash>" (map::track_map_hash of the map the lidar is ray-cast on and the racelines come from).
std::string f1tenth_sampler_id(const std::string& target, const std::string& map_hash);

/// Format tag of an F1TENTH FQE model file (`f1ope_cli train-fqe` output), bundle attribute
/// "format". Version 2 records what the model was trained for (F1tenthFqeInfo); files without it
/// (older train-fqe) are rejected with a version error (ope.E122): retrain them.
inline constexpr const char* kF1tenthFqeFormat = "f1ope.fqe-f1tenth.v2";

/// What an F1TENTH FQE model was trained for; stored as the bundle attributes "target",
/// "reward", "gamma" (%.17g, round-trips exactly) and "variant" (l2 | dd).
struct F1tenthFqeInfo {
  std::string target;                        ///< target agent name (StochasticAgent::name())
  data::Reward reward = data::Reward::kProgress;
  double gamma = data::kDefaultGamma;         ///< discount of the Bellman targets (FqeOptions::gamma)
  Variant variant = Variant::kDistributional;  ///< FQE-L2 / FQE-DD
};

/// An F1TENTH FQE model file: Q model, training info, the "state" feature normaliser (10 dims)
/// and the whole bundle (other attributes, e.g. seed, steps, data, map).
struct F1tenthFqeFile {
  FqeModel model;
  F1tenthFqeInfo info;
  nn::Normalizer norm;
  nn::ModelBundle bundle;
};

/// Writes `model` with the format tag, `info`, `state_norm` (stored as normaliser "state") and
/// `extra` attributes (must not use the reserved keys format/target/reward/gamma/variant).
/// Throws ConfigError (ope.E122) when info.variant differs from model.variant(), a key is
/// reserved, gamma is not in (0, 1] or the normaliser is not 10-dimensional; IoError on write.
void save_f1tenth_fqe(const std::filesystem::path& path, const FqeModel& model, const F1tenthFqeInfo& info,
                      const nn::Normalizer& state_norm,
                      const std::vector<std::pair<std::string, std::string>>& extra = {});

/// Loads a file written by save_f1tenth_fqe. Throws IoError (FqeModel::load's errors, and
/// ope.E122 naming the file and field on a missing / other format tag (older train-fqe: retrain),
/// a missing or unparsable target / reward / gamma / variant, a variant that differs from the
/// network's, or state / action dims other than 10 / 2).
F1tenthFqeFile load_f1tenth_fqe(const std::filesystem::path& path);

/// Throws ConfigError (ope.E123) naming `path` and the field (target, reward or gamma) when the
/// model was trained for another target agent, reward or discount than the estimate asks for
/// (gamma compared to a relative 1e-12).
void check_f1tenth_fqe_matches(const F1tenthFqeInfo& stored, const std::string& path, const std::string& target,
                               data::Reward reward, double gamma);

}  // namespace f1ope::ope::fqe
