// The stochastic agents of the benchmark (thesis §3.2, §4.3.1; thesis_code_differences.md §1): a
// deterministic controller (Follow-the-Gap or Pure Pursuit) gives absolute targets g; the delta
// scheme (delta_action.hpp) turns them into the mean mu of a delta action with feasible bounds
// [lo, hi] per dim; the emitted delta is drawn from TruncatedNormal(mu, sigma, lo, hi) per dim.
// log_prob is the exact log density of any given delta under this policy: what importance
// sampling needs (the behaviour policy's and every target policy's on the logged actions).
//
// Batch layout: N observations (sim::ObservationBatch), delta actions N x 2 row-major with
// columns [d_steer rad, d_speed m/s], log-probs N x 2 with columns [steer, speed] (NOTE: the
// thesis code orders its log-prob array [speed, steer]; f1ope uses the action order).
// Degenerate intervals (hi <= lo, e.g. previous speed < 0.2 m/s: lo = hi = 0.3) make that dim a
// point mass: the delta is mu and its log-prob is 0 whatever the given action (as the thesis
// code). Agents are stateless and immutable: one instance is shared read-only by all threads;
// batch calls run OpenMP over rows, each row computed independently (results bit-identical
// for any thread count).
#pragma once

#include <Eigen/Core>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "f1ope/agents/agent_spec.hpp"
#include "f1ope/agents/truncated_normal.hpp"
#include "f1ope/core/rng.hpp"
#include "f1ope/map/raceline.hpp"
#include "f1ope/sim/observation.hpp"

namespace f1ope::agents {

/// N x 2 per-dimension log-probabilities, columns [steer, speed].
using LogProbsX = Eigen::Matrix<double, Eigen::Dynamic, 2, Eigen::RowMajor>;

/// Per-dim clip applied before summing (the thesis code's IS script: [-7, 2], "as in DOPE").
struct LogProbClip {
  double lo = -7.0;
  double hi = 2.0;
};

/// The action distribution for a batch: per row and dim, TruncatedNormal(mean, sigma, lo, hi).
struct ActionDistribution {
  sim::ActionsX target;   ///< N x 2 absolute targets g [steer rad, speed m/s]
  sim::ActionsX mean;     ///< N x 2 mu: soft-step delta clipped into [lo, hi]
  sim::ActionsX lo;       ///< N x 2 lower feasible delta bound
  sim::ActionsX hi;       ///< N x 2 upper feasible delta bound
  Eigen::Vector2d sigma;  ///< [sigma_steer, sigma_speed]
  /// True if row i, dim d (0 steer, 1 speed) is a point mass (hi <= lo).
  bool degenerate(Eigen::Index i, int d) const { return !(hi(i, d) > lo(i, d)); }
};

/// An ActionDistribution prepared for many draws at the same rows (FQE re-samples the target's
/// next actions at every epoch, §8): per row and dim the truncated normal with its sampling
/// constants, so a draw costs only its own transcendentals (about half of a one-off draw).
/// sample() is bit-identical to StochasticAgent::sample(dist, rngs, ...) for the same generators
/// (NaN and point-mass dims included). Immutable after construction; thread-safe queries.
class PreparedActionDistribution {
 public:
  PreparedActionDistribution() = default;
  /// OpenMP over rows. Throws ShapeError unless mean, lo and hi have the same number of rows.
  explicit PreparedActionDistribution(const ActionDistribution& dist);
  Eigen::Index size() const { return n_; }
  /// Row i draws from rngs[i] (size() entries); log_prob (per dim) may be null. OpenMP over rows.
  void sample(Rng* rngs, sim::ActionsX* delta, LogProbsX* log_prob) const;

 private:
  struct Dim {
    std::optional<TruncatedNormal> tn;  ///< empty: point mass at `point` (NaN: undefined dim)
    TruncatedNormal::SampleConstants c;
    double point = 0.0;
  };
  Eigen::Index n_ = 0;
  std::vector<Dim> dims_;  ///< 2 per row: [steer, speed]
};

/// Maps a raceline name ("raceline2", "centerline") to the raceline (e.g. TrackMap::raceline).
using RacelineResolver = std::function<const map::Raceline&(const std::string&)>;

/// The policy interface (issue 19: any policy can be a target or a behaviour policy): a stochastic
/// policy over delta actions given the observation (the 54 rays, the pose and the previous
/// command prev_steer/prev_speed of sim::ObservationBatch). Everything downstream (collection,
/// ground truth, IS, MB rollouts, FQE next-action sampling, DR, the benchmark) uses only this.
/// Implementations must be immutable after construction and thread-safe (shared read-only by
/// all threads), and row i of a batch must depend only on row i (and rngs[i]) so that results
/// are bit-identical for any thread count. New families register in policy_family.hpp.
class StochasticAgent {
 public:
  virtual ~StochasticAgent() = default;
  StochasticAgent(const StochasticAgent&) = delete;
  StochasticAgent& operator=(const StochasticAgent&) = delete;

  /// Canonical name (what a dataset records and what make_policy() rebuilds the policy from).
  virtual std::string name() const = 0;
  /// Deterministic delta actions (N x 2), the mode of the stochastic policy.
  virtual void mean_action(const sim::ObservationBatch& obs, sim::ActionsX* delta) const = 0;
  /// Exact per-dim log density of given delta actions (N x 2, columns [steer, speed]); -inf
  /// outside the support, 0 for point-mass dims, NaN if the observation or action is NaN.
  virtual void log_prob(const sim::ObservationBatch& obs, const Eigen::Ref<const sim::ActionsX>& delta,
                        LogProbsX* per_dim) const = 0;
  /// Samples delta actions (N x 2) and their per-dim log-probs (may be null) with one generator
  /// consumed row by row.
  virtual void sample(const sim::ObservationBatch& obs, Rng& rng, sim::ActionsX* delta, LogProbsX* log_prob) const = 0;
  /// Same with one generator per row: row i uses rngs[i] (rngs has N entries).
  virtual void sample(const sim::ObservationBatch& obs, Rng* rngs, sim::ActionsX* delta, LogProbsX* log_prob) const = 0;
  /// Policies whose action law is a per-dim truncated normal over the delta give its parameters
  /// here and return true (FQE then prepares the draws once, PreparedActionDistribution); the
  /// default returns false and FQE calls sample() at each draw.
  virtual bool truncated_normal_law(const sim::ObservationBatch& obs, ActionDistribution* out) const;

  /// log pi(delta | obs) summed over the two dims (N), each dim first clipped to [clip->lo,
  /// clip->hi] when clip is given.
  Eigen::VectorXd log_prob_sum(const sim::ObservationBatch& obs, const Eigen::Ref<const sim::ActionsX>& delta,
                               const LogProbClip* clip = nullptr) const;
  /// Row sums of per-dim log-probs with the optional per-dim clip.
  static Eigen::VectorXd sum_log_probs(const LogProbsX& per_dim, const LogProbClip* clip = nullptr);
  /// Draws from a precomputed truncated-normal distribution (only mean, lo, hi and sigma are
  /// read): one generator consumed row by row (row 0 steer, row 0 speed, row 1 steer, ...;
  /// degenerate dims consume nothing), or one generator per row (OpenMP over rows). Throws
  /// ShapeError unless mean, lo and hi have the same number of rows.
  static void sample(const ActionDistribution& dist, Rng& rng, sim::ActionsX* delta, LogProbsX* log_prob);
  static void sample(const ActionDistribution& dist, Rng* rngs, sim::ActionsX* delta, LogProbsX* log_prob);

 protected:
  StochasticAgent() = default;
};

/// The thesis's agents (§3.2, §4.3.1): a deterministic controller gives absolute targets g, the
/// delta scheme (delta_action.hpp) gives the mean and feasible interval of the delta, and the
/// delta is TruncatedNormal(mu, sigma, lo, hi) per dim. Follow-the-Gap and Pure Pursuit derive
/// from it; so can any family with a deterministic target controller.
class TruncatedNormalDeltaAgent : public StochasticAgent {
 public:
  using StochasticAgent::sample;
  const AgentSpec& spec() const { return spec_; }
  /// Canonical thesis-style name (agent_name(spec())).
  std::string name() const override { return agent_name(spec_); }

  /// Deterministic absolute targets, N x 2 [steer rad, speed m/s].
  void targets(const sim::ObservationBatch& obs, sim::ActionsX* out) const;
  /// Targets and truncated-normal parameters per row.
  void action_distribution(const sim::ObservationBatch& obs, ActionDistribution* out) const;
  bool truncated_normal_law(const sim::ObservationBatch& obs, ActionDistribution* out) const override;
  void mean_action(const sim::ObservationBatch& obs, sim::ActionsX* delta) const override;
  /// Bit-identical to sample(action_distribution(obs), ...) for the same generators.
  void sample(const sim::ObservationBatch& obs, Rng& rng, sim::ActionsX* delta, LogProbsX* log_prob) const override;
  void sample(const sim::ObservationBatch& obs, Rng* rngs, sim::ActionsX* delta, LogProbsX* log_prob) const override;
  void log_prob(const sim::ObservationBatch& obs, const Eigen::Ref<const sim::ActionsX>& delta,
                LogProbsX* per_dim) const override;

 protected:
  explicit TruncatedNormalDeltaAgent(AgentSpec spec) : spec_(std::move(spec)) {}
  /// Absolute targets for row i.
  virtual void target_row(const sim::ObservationBatch& obs, Eigen::Index i, double* steer, double* speed) const = 0;
  /// The previous speed the delta scheme uses (FTG: clipped to [0, v_max]; PP: raw).
  virtual double current_speed(double prev_speed) const = 0;
  /// Throws ShapeError unless the fields this agent reads have N rows.
  virtual void check_observation(const sim::ObservationBatch& obs) const;

 private:
  struct RowDistribution {
    double target[2], mean[2], lo[2], hi[2];
  };
  RowDistribution row_distribution(const sim::ObservationBatch& obs, Eigen::Index i) const;
  double dim_log_prob(const RowDistribution& r, int d, double x) const;
  double sigma(int d) const { return d == 0 ? spec_.noise.sigma_steer : spec_.noise.sigma_speed; }

  AgentSpec spec_;
};

/// Follow-the-Gap agent (reads obs.scans, prev_steer, prev_speed).
class FollowTheGapAgent final : public TruncatedNormalDeltaAgent {
 public:
  explicit FollowTheGapAgent(const AgentSpec& spec);

 protected:
  void target_row(const sim::ObservationBatch& obs, Eigen::Index i, double* steer, double* speed) const override;
  double current_speed(double prev_speed) const override;
  void check_observation(const sim::ObservationBatch& obs) const override;
};

/// Pure Pursuit agent (reads obs.x, y, theta, prev_steer, prev_speed).
class PurePursuitAgent final : public TruncatedNormalDeltaAgent {
 public:
  PurePursuitAgent(const AgentSpec& spec, const map::Raceline& raceline);
  const PurePursuit& controller() const { return controller_; }

 protected:
  void target_row(const sim::ObservationBatch& obs, Eigen::Index i, double* steer, double* speed) const override;
  double current_speed(double prev_speed) const override { return prev_speed; }
  void check_observation(const sim::ObservationBatch& obs) const override;

 private:
  PurePursuit controller_;
};

/// Builds the agent of a spec. Pure Pursuit resolves spec.pp.raceline through `racelines`
/// (ConfigError agents.E030 if no resolver is given); the raceline is copied into the agent.
/// (Any registered family by name or YAML file: make_policy in policy_family.hpp.)
std::unique_ptr<TruncatedNormalDeltaAgent> make_agent(const AgentSpec& spec, const RacelineResolver& racelines = {});

}  // namespace f1ope::agents
