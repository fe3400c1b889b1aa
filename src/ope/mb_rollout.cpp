#include "f1ope/ope/mb/rollout.hpp"

#include <omp.h>

#include <cmath>
#include <memory>
#include <sstream>

#include "f1ope/agents/policy_family.hpp"
#include "f1ope/core/error.hpp"
#include "f1ope/core/math.hpp"
#include "f1ope/core/rng.hpp"
#include "f1ope/ope/mb/transitions.hpp"

namespace f1ope::ope::mb {

namespace {

// Sets the OpenMP thread count for a scope (0 = leave as is).
struct ThreadScope {
  explicit ThreadScope(int n) : saved_(omp_get_max_threads()), active_(n > 0) {
    if (active_) omp_set_num_threads(n);
  }
  ~ThreadScope() {
    if (active_) omp_set_num_threads(saved_);
  }
  int saved_;
  bool active_;
};

template <class T>
bool fail(std::string* error, const char* field, T v, const char* what) {
  if (error) {
    std::ostringstream os;
    os << "RolloutOptions::" << field << " = " << v << ": " << what;
    *error = os.str();
  }
  return false;
}

}  // namespace

bool RolloutOptions::validate(std::string* error) const {
  if (horizon < 1) return fail(error, "horizon", horizon, "must be >= 1");
  if (batch_size < 1) return fail(error, "batch_size", batch_size, "must be >= 1");
  if (!(gamma > 0.0 && gamma <= 1.0)) return fail(error, "gamma", gamma, "must be in (0, 1]");
  if (!(speed_min <= speed_max)) return fail(error, "speed_min", speed_min, "must be <= speed_max");
  if (!(cone.threshold_m >= 0.0)) return fail(error, "cone.threshold_m", cone.threshold_m, "must be >= 0");
  if (threads < 0) return fail(error, "threads", threads, "must be >= 0");
  std::string sub;
  if (!lidar.validate(&sub)) {
    if (error) *error = "RolloutOptions::lidar: " + sub;
    return false;
  }
  if (!reward.validate(&sub)) {
    if (error) *error = "RolloutOptions::reward: " + sub;
    return false;
  }
  return true;
}

StepFunction model_step(const DynamicsModel& model) {
  return [&model](const Eigen::MatrixXf& s, const Eigen::MatrixXf& a) { return model.predict(s, a); };
}

RolloutStarts rollout_starts(const data::Dataset& ds, const std::string& agent) {
  const std::vector<Eigen::Index> trajs = ds.agent_trajectories(agent);
  if (trajs.empty()) F1OPE_THROW(EstimationError, "ope.E132", "rollout_starts: agent '", agent, "' has no trajectory");
  RolloutStarts st;
  const Eigen::Index n = static_cast<Eigen::Index>(trajs.size());
  st.states.resize(kStateDim, n);
  st.prev_actions.resize(2, n);
  st.source = trajs;
  for (Eigen::Index i = 0; i < n; ++i) {
    const Eigen::Index r = ds.trajectories[static_cast<size_t>(trajs[static_cast<size_t>(i)])].start;
    dataset_state(ds, r, st.states.col(i).data());
    st.prev_actions(0, i) = ds.obs.prev_steer[r];
    st.prev_actions(1, i) = ds.obs.prev_speed[r];
  }
  return st;
}

double RolloutResult::mean(data::Reward r) const {
  // Plain loops (Eigen's AVX-512 reductions trip a GCC 12 -Wmaybe-uninitialized false positive).
  const int c = static_cast<int>(r);
  const Eigen::Index n = returns.rows();
  if (n == 0) return 0.0;
  double sum = 0.0;
  for (Eigen::Index i = 0; i < n; ++i) sum += returns(i, c);
  return sum / static_cast<double>(n);
}

double RolloutResult::stddev(data::Reward r) const {
  const int c = static_cast<int>(r);
  const Eigen::Index n = returns.rows();
  if (n == 0) return 0.0;
  const double m = mean(r);
  double ss = 0.0;
  for (Eigen::Index i = 0; i < n; ++i) ss += (returns(i, c) - m) * (returns(i, c) - m);
  return std::sqrt(ss / static_cast<double>(n));  // ddof 0, as the ground-truth files
}

void score_paths(const map::TrackMap& track, const RolloutOptions& options, RolloutResult* result) {
  // Project once onto the (resampled) centerline; compute_rewards then uses it as is.
  const map::Track proj = data::projection_track(track.track, options.reward);
  data::RewardOptions ro = options.reward;
  ro.projection_spacing_m = 0.0;
  const int n = static_cast<int>(result->paths.size());
  result->returns.resize(n, 4);
  std::vector<std::exception_ptr> errors(static_cast<size_t>(n));
#pragma omp parallel for schedule(dynamic)
  for (int i = 0; i < n; ++i) {
    try {
      RolloutPath& p = result->paths[static_cast<size_t>(i)];
      const Eigen::VectorXd x = p.states.row(kX).transpose().cast<double>();
      const Eigen::VectorXd y = p.states.row(kY).transpose().cast<double>();
      const Eigen::VectorXd steer = p.actions.col(0);
      p.rewards = data::compute_rewards(proj, x, y, steer, p.termination, ro);
      for (data::Reward r : data::kAllRewards)
        result->returns(i, static_cast<int>(r)) = data::discounted_return(p.rewards[r], options.gamma);
    } catch (...) {
      errors[static_cast<size_t>(i)] = std::current_exception();
    }
  }
  for (auto& e : errors)
    if (e) std::rethrow_exception(e);
}

void check_rollout_inputs(const char* fn, const RolloutOptions& options, const RolloutStarts& starts,
                          const map::TrackMap* track) {
  std::string err;
  if (!options.validate(&err)) F1OPE_THROW(ConfigError, "ope.E133", fn, ": ", err);
  const Eigen::Index n = starts.size();
  if (starts.states.rows() != kStateDim || starts.prev_actions.rows() != 2 || starts.prev_actions.cols() != n)
    F1OPE_THROW(ShapeError, "ope.E134", fn, ": starts must be 7 x n states and 2 x n previous actions, got ",
                starts.states.rows(), " x ", n, " and ", starts.prev_actions.rows(), " x ", starts.prev_actions.cols());
  if (!starts.states.allFinite() || !starts.prev_actions.allFinite())
    F1OPE_THROW(ShapeError, "ope.E134", fn, ": starts contain non-finite values");
  if (!track) F1OPE_THROW(ConfigError, "ope.E136", fn, ": no track map");
  if (!track->grid || !track->dist)
    F1OPE_THROW(ConfigError, "ope.E136", fn, ": map '", track->yaml.string(),
                "' has no occupancy grid / distance field for ray casting");
}

RolloutResult rollout_model(const StepFunction& step, const agents::StochasticAgent& agent,
                            const map::TrackMap& track, const RolloutStarts& starts, const RolloutOptions& options) {
  check_rollout_inputs("rollout_model", options, starts, &track);
  const Eigen::Index n = starts.size();
  const ThreadScope threads(options.threads);
  const map::Lidar lidar(options.lidar, track.grid, track.dist);
  const int H = options.horizon;

  RolloutResult result;
  result.paths.resize(static_cast<size_t>(n));
  for (Eigen::Index c0 = 0; c0 < n; c0 += options.batch_size) {
    const Eigen::Index m = std::min<Eigen::Index>(options.batch_size, n - c0);
    // Per-rollout state of the chunk (local index j = i - c0).
    std::vector<Rng> rngs;
    rngs.reserve(static_cast<size_t>(m));
    for (Eigen::Index j = 0; j < m; ++j) rngs.emplace_back(derive_seed(options.seed, static_cast<std::uint64_t>(c0 + j)));
    Eigen::MatrixXf state = starts.states.middleCols(c0, m);
    Eigen::MatrixXd prev = starts.prev_actions.middleCols(c0, m);
    // Full-horizon buffers, shrunk at the end.
    std::vector<Eigen::MatrixXf> hs(static_cast<size_t>(m), Eigen::MatrixXf(kStateDim, H));
    std::vector<sim::ActionsX> hd(static_cast<size_t>(m), sim::ActionsX(H, 2));
    std::vector<sim::ActionsX> ha(static_cast<size_t>(m), sim::ActionsX(H, 2));
    std::vector<sim::ScansXf> hr(static_cast<size_t>(m), sim::ScansXf(H, sim::kNumRays));
    std::vector<Eigen::Index> live(static_cast<size_t>(m));
    for (Eigen::Index j = 0; j < m; ++j) live[static_cast<size_t>(j)] = j;

    sim::ObservationBatch obs;
    PosesX poses;
    RangesXf rays;
    sim::ActionsX delta;
    std::vector<Rng> live_rngs;
    for (int t = 0; t < H && !live.empty(); ++t) {
      const Eigen::Index k = static_cast<Eigen::Index>(live.size());
      obs.resize(k);
      poses.resize(k, 3);
      rays.resize(k, sim::kNumRays);
      for (Eigen::Index q = 0; q < k; ++q) {
        const Eigen::Index j = live[static_cast<size_t>(q)];
        const auto s = state.col(j);
        obs.x[q] = s(kX);
        obs.y[q] = s(kY);
        obs.theta[q] = wrap_to_2pi(std::atan2(static_cast<double>(s(kSin)), static_cast<double>(s(kCos))));
        obs.vx[q] = s(kVx);
        obs.vy[q] = s(kVy);
        obs.omega[q] = s(kOmega);
        obs.prev_steer[q] = prev(0, j);
        obs.prev_speed[q] = prev(1, j);
        obs.timestep[q] = t;
        poses.row(q) << obs.x[q], obs.y[q], obs.theta[q];
      }
      map::cast_preprocessed(lidar, poses, rays);  // O(x, y, theta) of §4.1.3, no noise
      obs.scans = rays;
      // Sample with each rollout's own stream (the vector is swapped in and out to keep the
      // per-rollout generator state).
      live_rngs.clear();
      for (Eigen::Index q = 0; q < k; ++q) live_rngs.push_back(rngs[static_cast<size_t>(live[static_cast<size_t>(q)])]);
      agent.sample(obs, live_rngs.data(), &delta, nullptr);
      const auto flags = sim::cone_terminated(obs.scans, options.cone);  // Eq. 3.5
      std::vector<Eigen::Index> next_live;
      std::vector<Eigen::Index> stepped;
      for (Eigen::Index q = 0; q < k; ++q) {
        const Eigen::Index j = live[static_cast<size_t>(q)];
        rngs[static_cast<size_t>(j)] = live_rngs[static_cast<size_t>(q)];
        const agents::AbsoluteCommand cmd =
            agents::absolute_command(prev(0, j), prev(1, j), delta(q, 0), delta(q, 1), options.speed_min, options.speed_max);
        const double steer = cmd.steer, speed = cmd.speed;
        auto& P = result.paths[static_cast<size_t>(c0 + j)];
        hs[static_cast<size_t>(j)].col(t) = state.col(j);
        hd[static_cast<size_t>(j)].row(t) = delta.row(q);
        ha[static_cast<size_t>(j)].row(t) << steer, speed;
        hr[static_cast<size_t>(j)].row(t) = obs.scans.row(q);
        prev(0, j) = steer;
        prev(1, j) = speed;
        if (flags[q] || t == H - 1) {
          P.termination = t;
          P.terminated = flags[q];
        } else {
          stepped.push_back(j);
        }
      }
      if (stepped.empty()) break;
      const Eigen::Index ms = static_cast<Eigen::Index>(stepped.size());
      Eigen::MatrixXf S(kStateDim, ms), A(kActionDim, ms);
      for (Eigen::Index q = 0; q < ms; ++q) {
        const Eigen::Index j = stepped[static_cast<size_t>(q)];
        S.col(q) = state.col(j);
        A(0, q) = static_cast<float>(prev(0, j));
        A(1, q) = static_cast<float>(prev(1, j));
      }
      const Eigen::MatrixXf S1 = step(S, A);  // one (ensemble) model call per step
      if (S1.rows() != kStateDim || S1.cols() != ms)
        F1OPE_THROW(ShapeError, "ope.E134", "rollout_model: step function returned ", S1.rows(), " x ", S1.cols(),
                    ", expected ", kStateDim, " x ", ms);
      for (Eigen::Index q = 0; q < ms; ++q) {
        const Eigen::Index j = stepped[static_cast<size_t>(q)];
        if (!S1.col(q).allFinite())
          F1OPE_THROW(EstimationError, "ope.E135", "rollout_model: the dynamics model predicted a non-finite state for start ",
                      c0 + j, " at step ", t);
        state.col(j) = S1.col(q);
      }
      live = std::move(stepped);
    }
    for (Eigen::Index j = 0; j < m; ++j) {
      auto& P = result.paths[static_cast<size_t>(c0 + j)];
      const Eigen::Index L = P.termination + 1;
      P.states = hs[static_cast<size_t>(j)].leftCols(L);
      P.deltas = hd[static_cast<size_t>(j)].topRows(L);
      P.actions = ha[static_cast<size_t>(j)].topRows(L);
      P.scans = hr[static_cast<size_t>(j)].topRows(L);
    }
  }
  score_paths(track, options, &result);
  return result;
}

AgentRolloutEstimate estimate_model_based(const DynamicsModel& model, const agents::StochasticAgent& agent,
                                          const data::Dataset& eval, const map::TrackMap& track,
                                          const RolloutOptions& options) {
  AgentRolloutEstimate out;
  out.agent = agent.name();
  out.starts = rollout_starts(eval, out.agent);
  out.result = rollout_model(model_step(model), agent, track, out.starts, options);
  return out;
}

std::vector<AgentRolloutEstimate> estimate_model_based(const DynamicsModel& model,
                                                       const std::vector<std::string>& targets,
                                                       const data::Dataset& eval, const map::TrackMap& track,
                                                       const RolloutOptions& options) {
  std::vector<AgentRolloutEstimate> out;
  const agents::RacelineResolver resolver = [&track](const std::string& name) -> const map::Raceline& {
    return track.raceline(name);
  };
  for (size_t k = 0; k < targets.size(); ++k) {
    const auto agent = agents::make_policy(targets[k], resolver);
    RolloutOptions o = options;
    o.seed = derive_seed(options.seed, k);
    out.push_back(estimate_model_based(model, *agent, eval, track, o));
  }
  return out;
}

}  // namespace f1ope::ope::mb
