#include "f1ope/agents/stochastic_agent.hpp"

#include <cmath>
#include <limits>

#include "f1ope/core/error.hpp"

namespace f1ope::agents {

// --- TruncatedNormalDeltaAgent ---------------------------------------------------------------

void TruncatedNormalDeltaAgent::check_observation(const sim::ObservationBatch& obs) const {
  const Eigen::Index n = obs.size();
  F1OPE_CHECK_SIZE("agent observation: prev_steer rows", obs.prev_steer.size(), n);
  F1OPE_CHECK_SIZE("agent observation: prev_speed rows", obs.prev_speed.size(), n);
}

TruncatedNormalDeltaAgent::RowDistribution TruncatedNormalDeltaAgent::row_distribution(const sim::ObservationBatch& obs,
                                                                   Eigen::Index i) const {
  const DeltaLimits& lim = spec_.limits;
  RowDistribution r;
  target_row(obs, i, &r.target[0], &r.target[1]);
  const double steer = obs.prev_steer[i];
  const double speed = current_speed(obs.prev_speed[i]);
  steer_delta_bounds(steer, lim, &r.lo[0], &r.hi[0]);
  speed_delta_bounds(speed, lim, &r.lo[1], &r.hi[1]);
  // §1.1: soft step of d = g - c, clipped into the feasible interval -> mean.
  r.mean[0] = np_clip(soft_delta(r.target[0] - steer, lim), r.lo[0], r.hi[0]);
  r.mean[1] = np_clip(soft_delta(r.target[1] - speed, lim), r.lo[1], r.hi[1]);
  return r;
}

double TruncatedNormalDeltaAgent::dim_log_prob(const RowDistribution& r, int d, double x) const {
  if (std::isnan(x) || std::isnan(r.mean[d]) || std::isnan(r.lo[d]) || std::isnan(r.hi[d]))
    return std::numeric_limits<double>::quiet_NaN();
  if (!(r.hi[d] > r.lo[d])) return 0.0;  // point mass (thesis_code_differences.md §1.2)
  return TruncatedNormal::unchecked(r.mean[d], sigma(d), r.lo[d], r.hi[d]).log_prob(x);
}

namespace {

// One draw of dim d of row i of a distribution (the single sampling code path): NaN parameters
// give NaN, a point mass (hi <= lo) gives mu with log-prob 0 and consumes nothing.
double dim_sample(const ActionDistribution& dist, Eigen::Index i, int d, Rng& rng, double* log_prob) {
  const double mean = dist.mean(i, d), lo = dist.lo(i, d), hi = dist.hi(i, d);
  if (std::isnan(mean) || std::isnan(lo) || std::isnan(hi)) {
    *log_prob = std::numeric_limits<double>::quiet_NaN();
    return std::numeric_limits<double>::quiet_NaN();
  }
  if (!(hi > lo)) {
    *log_prob = 0.0;
    return mean;
  }
  const TruncatedNormal tn = TruncatedNormal::unchecked(mean, dist.sigma[d], lo, hi);
  const double x = tn.sample(rng);
  *log_prob = tn.log_prob(x);
  return x;
}

void check_distribution(const ActionDistribution& dist) {
  const Eigen::Index n = dist.mean.rows();
  F1OPE_CHECK_SIZE("agent sample: distribution lo rows", dist.lo.rows(), n);
  F1OPE_CHECK_SIZE("agent sample: distribution hi rows", dist.hi.rows(), n);
}

}  // namespace

// --- PreparedActionDistribution ------------------------------------------------------------

PreparedActionDistribution::PreparedActionDistribution(const ActionDistribution& dist) {
  check_distribution(dist);
  n_ = dist.mean.rows();
  dims_.resize(static_cast<std::size_t>(2 * n_));
#pragma omp parallel for schedule(static) if (n_ >= 64)
  for (Eigen::Index i = 0; i < n_; ++i)
    for (int d = 0; d < 2; ++d) {
      Dim& x = dims_[static_cast<std::size_t>(2 * i + d)];
      const double mean = dist.mean(i, d), lo = dist.lo(i, d), hi = dist.hi(i, d);
      // The cases of dim_sample, in its order.
      if (std::isnan(mean) || std::isnan(lo) || std::isnan(hi)) {
        x.point = std::numeric_limits<double>::quiet_NaN();
      } else if (!(hi > lo)) {
        x.point = mean;
      } else {
        x.tn = TruncatedNormal::unchecked(mean, dist.sigma[d], lo, hi);
        x.c = x.tn->sample_constants();
      }
    }
}

void PreparedActionDistribution::sample(Rng* rngs, sim::ActionsX* delta, LogProbsX* log_prob) const {
  delta->resize(n_, 2);
  if (log_prob) log_prob->resize(n_, 2);
#pragma omp parallel for schedule(static) if (n_ >= 64)
  for (Eigen::Index i = 0; i < n_; ++i)
    for (int d = 0; d < 2; ++d) {
      const Dim& x = dims_[static_cast<std::size_t>(2 * i + d)];
      double v, lp;
      if (x.tn) {
        v = x.tn->sample(rngs[i], x.c);
        lp = x.tn->log_prob(v);
      } else {
        v = x.point;
        lp = std::isnan(v) ? v : 0.0;
      }
      (*delta)(i, d) = v;
      if (log_prob) (*log_prob)(i, d) = lp;
    }
}

void TruncatedNormalDeltaAgent::targets(const sim::ObservationBatch& obs, sim::ActionsX* out) const {
  check_observation(obs);
  const Eigen::Index n = obs.size();
  out->resize(n, 2);
#pragma omp parallel for schedule(static) if (n >= 64)
  for (Eigen::Index i = 0; i < n; ++i) target_row(obs, i, &(*out)(i, 0), &(*out)(i, 1));
}

void TruncatedNormalDeltaAgent::action_distribution(const sim::ObservationBatch& obs, ActionDistribution* out) const {
  check_observation(obs);
  const Eigen::Index n = obs.size();
  out->target.resize(n, 2);
  out->mean.resize(n, 2);
  out->lo.resize(n, 2);
  out->hi.resize(n, 2);
  out->sigma = Eigen::Vector2d(spec_.noise.sigma_steer, spec_.noise.sigma_speed);
#pragma omp parallel for schedule(static) if (n >= 64)
  for (Eigen::Index i = 0; i < n; ++i) {
    const RowDistribution r = row_distribution(obs, i);
    for (int d = 0; d < 2; ++d) {
      out->target(i, d) = r.target[d];
      out->mean(i, d) = r.mean[d];
      out->lo(i, d) = r.lo[d];
      out->hi(i, d) = r.hi[d];
    }
  }
}

void TruncatedNormalDeltaAgent::mean_action(const sim::ObservationBatch& obs, sim::ActionsX* delta) const {
  check_observation(obs);
  const Eigen::Index n = obs.size();
  delta->resize(n, 2);
#pragma omp parallel for schedule(static) if (n >= 64)
  for (Eigen::Index i = 0; i < n; ++i) {
    const RowDistribution r = row_distribution(obs, i);
    (*delta)(i, 0) = r.mean[0];
    (*delta)(i, 1) = r.mean[1];
  }
}

void TruncatedNormalDeltaAgent::sample(const sim::ObservationBatch& obs, Rng& rng, sim::ActionsX* delta,
                             LogProbsX* log_prob) const {
  ActionDistribution dist;
  action_distribution(obs, &dist);
  sample(dist, rng, delta, log_prob);
}

void TruncatedNormalDeltaAgent::sample(const sim::ObservationBatch& obs, Rng* rngs, sim::ActionsX* delta,
                             LogProbsX* log_prob) const {
  ActionDistribution dist;
  action_distribution(obs, &dist);
  sample(dist, rngs, delta, log_prob);
}

void StochasticAgent::sample(const ActionDistribution& dist, Rng& rng, sim::ActionsX* delta, LogProbsX* log_prob) {
  check_distribution(dist);
  const Eigen::Index n = dist.mean.rows();
  delta->resize(n, 2);
  if (log_prob) log_prob->resize(n, 2);
  for (Eigen::Index i = 0; i < n; ++i)
    for (int d = 0; d < 2; ++d) {
      double lp;
      (*delta)(i, d) = dim_sample(dist, i, d, rng, &lp);
      if (log_prob) (*log_prob)(i, d) = lp;
    }
}

void StochasticAgent::sample(const ActionDistribution& dist, Rng* rngs, sim::ActionsX* delta, LogProbsX* log_prob) {
  check_distribution(dist);
  const Eigen::Index n = dist.mean.rows();
  delta->resize(n, 2);
  if (log_prob) log_prob->resize(n, 2);
#pragma omp parallel for schedule(static) if (n >= 64)
  for (Eigen::Index i = 0; i < n; ++i)
    for (int d = 0; d < 2; ++d) {
      double lp;
      (*delta)(i, d) = dim_sample(dist, i, d, rngs[i], &lp);
      if (log_prob) (*log_prob)(i, d) = lp;
    }
}

void TruncatedNormalDeltaAgent::log_prob(const sim::ObservationBatch& obs, const Eigen::Ref<const sim::ActionsX>& delta,
                               LogProbsX* per_dim) const {
  check_observation(obs);
  const Eigen::Index n = obs.size();
  F1OPE_CHECK_SIZE("agent log_prob: delta rows", delta.rows(), n);
  per_dim->resize(n, 2);
#pragma omp parallel for schedule(static) if (n >= 64)
  for (Eigen::Index i = 0; i < n; ++i) {
    const RowDistribution r = row_distribution(obs, i);
    (*per_dim)(i, 0) = dim_log_prob(r, 0, delta(i, 0));
    (*per_dim)(i, 1) = dim_log_prob(r, 1, delta(i, 1));
  }
}

bool StochasticAgent::truncated_normal_law(const sim::ObservationBatch&, ActionDistribution*) const { return false; }

bool TruncatedNormalDeltaAgent::truncated_normal_law(const sim::ObservationBatch& obs, ActionDistribution* out) const {
  action_distribution(obs, out);
  return true;
}

Eigen::VectorXd StochasticAgent::sum_log_probs(const LogProbsX& per_dim, const LogProbClip* clip) {
  const Eigen::Index n = per_dim.rows();
  Eigen::VectorXd out(n);
  for (Eigen::Index i = 0; i < n; ++i) {
    double s = 0.0;
    for (int d = 0; d < 2; ++d) {
      double v = per_dim(i, d);
      if (clip && !std::isnan(v)) v = std::min(std::max(v, clip->lo), clip->hi);
      s += v;
    }
    out[i] = s;
  }
  return out;
}

Eigen::VectorXd StochasticAgent::log_prob_sum(const sim::ObservationBatch& obs,
                                              const Eigen::Ref<const sim::ActionsX>& delta,
                                              const LogProbClip* clip) const {
  LogProbsX per_dim;
  log_prob(obs, delta, &per_dim);
  return sum_log_probs(per_dim, clip);
}

// --- Follow-the-Gap -------------------------------------------------------------------------

FollowTheGapAgent::FollowTheGapAgent(const AgentSpec& spec) : TruncatedNormalDeltaAgent(spec) {
  if (spec.family != AgentFamily::kFollowTheGap)
    F1OPE_THROW(ConfigError, "agents.E030", "FollowTheGapAgent: spec family is ", family_name(spec.family));
  if (!(spec.ftg.speed_coefficient_m > 0.0) || spec.ftg.gap_blocker < 0)
    F1OPE_THROW(ConfigError, "agents.E030", "FollowTheGapAgent: need speed_coefficient_m > 0 and gap_blocker >= 0");
}

void FollowTheGapAgent::check_observation(const sim::ObservationBatch& obs) const {
  TruncatedNormalDeltaAgent::check_observation(obs);
  F1OPE_CHECK_SIZE("FTG observation: scans rows", obs.scans.rows(), obs.size());
}

void FollowTheGapAgent::target_row(const sim::ObservationBatch& obs, Eigen::Index i, double* steer,
                                   double* speed) const {
  const FtgTarget t = follow_the_gap(spec().ftg, obs.scans.row(i).data(), spec().limits.v_min, spec().limits.v_max);
  *steer = t.steer;
  *speed = t.speed;
}

double FollowTheGapAgent::current_speed(double prev_speed) const {
  return np_clip(prev_speed, 0.0, spec().limits.v_max);  // §1.3: FTG clips the previous speed first
}

// --- Pure Pursuit ---------------------------------------------------------------------------

PurePursuitAgent::PurePursuitAgent(const AgentSpec& spec, const map::Raceline& raceline)
    : TruncatedNormalDeltaAgent(spec), controller_(spec.pp, raceline) {
  if (spec.family != AgentFamily::kPurePursuit)
    F1OPE_THROW(ConfigError, "agents.E030", "PurePursuitAgent: spec family is ", family_name(spec.family));
  if (!(spec.pp.lookahead_m > 0.0))
    F1OPE_THROW(ConfigError, "agents.E030", "PurePursuitAgent: need lookahead_m > 0");
}

void PurePursuitAgent::check_observation(const sim::ObservationBatch& obs) const {
  TruncatedNormalDeltaAgent::check_observation(obs);
  F1OPE_CHECK_SIZE("PP observation: y rows", obs.y.size(), obs.size());
  F1OPE_CHECK_SIZE("PP observation: theta rows", obs.theta.size(), obs.size());
}

void PurePursuitAgent::target_row(const sim::ObservationBatch& obs, Eigen::Index i, double* steer,
                                  double* speed) const {
  const PurePursuitTarget t = controller_.target(obs.x[i], obs.y[i], obs.theta[i]);
  *steer = t.steer;
  *speed = t.speed;
}

std::unique_ptr<TruncatedNormalDeltaAgent> make_agent(const AgentSpec& spec, const RacelineResolver& racelines) {
  if (spec.family == AgentFamily::kFollowTheGap) return std::make_unique<FollowTheGapAgent>(spec);
  if (!racelines)
    F1OPE_THROW(ConfigError, "agents.E030", "agent '", agent_name(spec), "': Pure Pursuit needs a raceline resolver for '",
                spec.pp.raceline, "'");
  return std::make_unique<PurePursuitAgent>(spec, racelines(spec.pp.raceline));
}

}  // namespace f1ope::agents
