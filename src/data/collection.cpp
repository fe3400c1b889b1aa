// The §3.3 collection protocol (see collection.hpp).
#include "f1ope/data/collection.hpp"

#include <omp.h>

#include <algorithm>
#include <cmath>
#include <exception>
#include <fstream>
#include <iomanip>
#include <sstream>

#include "f1ope/agents/pure_pursuit.hpp"
#include "f1ope/core/atomic_file.hpp"
#include "f1ope/core/error.hpp"
#include "f1ope/core/math.hpp"
#include "f1ope/core/rng.hpp"
#include "f1ope/sim/termination.hpp"

namespace f1ope::data {
namespace {

// Single-row agent calls inside an episode must not open an OpenMP team per call (the overhead
// dominates and stalls on a loaded machine): this thread's nthreads ICV is 1 for the episode.
class SerialOpenMpScope {
 public:
  SerialOpenMpScope() : prev_(omp_get_max_threads()) { omp_set_num_threads(1); }
  ~SerialOpenMpScope() { omp_set_num_threads(prev_); }
  SerialOpenMpScope(const SerialOpenMpScope&) = delete;
  SerialOpenMpScope& operator=(const SerialOpenMpScope&) = delete;

 private:
  int prev_;
};

// Signed arc length from b to a, wrapped into [-L/2, L/2).
double arc_diff(double a, double b, double length) {
  double d = std::fmod(a - b, length);
  if (d < -0.5 * length) d += length;
  if (d >= 0.5 * length) d -= length;
  return d;
}

void shrink(EpisodeLog& log, Eigen::Index n) {
  auto& o = log.obs;
  o.scans.conservativeResize(n, sim::kNumRays);
  o.x.conservativeResize(n); o.y.conservativeResize(n); o.theta.conservativeResize(n);
  o.vx.conservativeResize(n); o.vy.conservativeResize(n); o.omega.conservativeResize(n);
  o.prev_steer.conservativeResize(n); o.prev_speed.conservativeResize(n); o.timestep.conservativeResize(n);
  log.delta_actions.conservativeResize(n, 2);
  log.abs_actions.conservativeResize(n, 2);
  log.log_prob.conservativeResize(n, 2);
  log.t_state.conservativeResize(n);
  log.t_action.conservativeResize(n);
  log.true_pose.conservativeResize(n, 3);
}

}  // namespace

bool CollectionOptions::validate(std::string* error) const {
  std::ostringstream os;
  auto fail = [&](const char* f, double v, const char* c) {
    os << "CollectionOptions::" << f << " = " << v << ": " << c;
    if (error) *error = os.str();
    return false;
  };
  if (num_start_points < 1) return fail("num_start_points", num_start_points, "must be >= 1");
  if (!(approach_distance_m > 0)) return fail("approach_distance_m", approach_distance_m, "must be > 0");
  if (!(approach_speed > 0)) return fail("approach_speed", approach_speed, "must be > 0");
  if (!(approach_lookahead_m > 0)) return fail("approach_lookahead_m", approach_lookahead_m, "must be > 0");
  if (!(approach_tolerance_m > 0)) return fail("approach_tolerance_m", approach_tolerance_m, "must be > 0");
  if (max_approach_steps < 1) return fail("max_approach_steps", max_approach_steps, "must be >= 1");
  if (hold_steps < 0) return fail("hold_steps", hold_steps, "must be >= 0");
  if (!(hold_speed > 0)) return fail("hold_speed", hold_speed, "must be > 0");
  if (max_steps < 0) return fail("max_steps", max_steps, "must be >= 0");
  if (!(speed_command_max > speed_command_min)) return fail("speed_command_max", speed_command_max, "must be > speed_command_min");
  return true;
}

EpisodeLog run_episode(sim::World& world, const agents::StochasticAgent& agent, int start, std::uint64_t seed,
                       const CollectionOptions& opt) {
  std::string err;
  if (!opt.validate(&err)) F1OPE_THROW(ConfigError, "data.E601", "collection options: ", err);
  if (start < 0 || start >= opt.num_start_points)
    F1OPE_THROW(ConfigError, "data.E601", "start index ", start, " out of range [0, ", opt.num_start_points - 1, "]");
  const SerialOpenMpScope serial;  // also keeps nested regions of a parallel run_episodes serial

  const map::TrackMap& tm = *world.track();
  const map::Track& track = tm.track;
  const double L = track.length();
  const Pose2 start_pose = track.start_points(opt.num_start_points)[static_cast<size_t>(start)];
  const double s_start = track.project(start_pose.x, start_pose.y).s_m;

  // 1. approach along the centerline with a deterministic Pure Pursuit.
  agents::PurePursuitParams ppp;
  ppp.raceline = "centerline";
  ppp.lookahead_m = opt.approach_lookahead_m;
  ppp.speed_scale = 1.0;
  const agents::PurePursuit pp(ppp, tm.raceline("centerline"));
  const Pose2 p0 = track.pose_at_s(s_start - opt.approach_distance_m);
  world.reset(p0, opt.hold_speed, derive_seed(seed, 0));  // the gym fork starts at 0.5 m/s
  sim::ObservationBatch one;
  one.resize(1);
  int k = 0;
  for (;; ++k) {
    world.observe(one, 0);
    const double s = track.project(one.x[0], one.y[0]).s_m;
    if (arc_diff(s, s_start, L) >= -opt.approach_tolerance_m) break;
    if (k >= opt.max_approach_steps)
      F1OPE_THROW(EstimationError, "data.E602", "start ", start, ": approach did not reach the start point within ",
                  opt.max_approach_steps, " steps");
    const auto tgt = pp.target(one.x[0], one.y[0], one.theta[0]);
    if (world.step(tgt.steer, opt.approach_speed).collision)
      F1OPE_THROW(EstimationError, "data.E602", "start ", start, ": collision while approaching the start point");
  }
  // 2. hold 0.5 m/s, neutral steering.
  for (int h = 0; h < opt.hold_steps; ++h) {
    if (world.step(sim::kInitialPrevSteer, opt.hold_speed).collision)
      F1OPE_THROW(EstimationError, "data.E602", "start ", start, ": collision while holding before the start");
  }

  // 3. record.
  const int max_steps = opt.max_steps > 0 ? opt.max_steps : world.config().max_steps;
  EpisodeLog log;
  log.start_index = start;
  log.agent_name = agent.name();
  log.obs.resize(max_steps);
  log.delta_actions.resize(max_steps, 2);
  log.abs_actions.resize(max_steps, 2);
  log.log_prob.resize(max_steps, 2);
  log.t_state.resize(max_steps);
  log.t_action.resize(max_steps);
  log.true_pose.resize(max_steps, 3);
  Rng rng(derive_seed(seed, 1));
  double prev_steer = sim::kInitialPrevSteer, prev_speed = sim::kInitialPrevSpeed;
  sim::ActionsX delta(1, 2);
  agents::LogProbsX lp(1, 2);
  log.end = EpisodeEnd::kTruncated;
  Eigen::Index t = 0;
  for (; t < max_steps; ++t) {
    world.observe(one, 0);
    one.timestep[0] = static_cast<int>(t);
    one.prev_steer[0] = prev_steer;
    one.prev_speed[0] = prev_speed;
    log.obs.set_row(t, one, 0);
    const auto& s = world.true_state();
    log.true_pose.row(t) << s[sim::kX], s[sim::kY], wrap_to_2pi(s[sim::kYaw]);
    log.t_state[t] = world.stamps().t_pose;
    agent.sample(one, rng, &delta, &lp);
    const agents::AbsoluteCommand cmd = agents::absolute_command(prev_steer, prev_speed, delta(0, 0), delta(0, 1),
                                                                 opt.speed_command_min, opt.speed_command_max);
    const double steer = cmd.steer, speed = cmd.speed;
    log.delta_actions.row(t) = delta.row(0);
    log.abs_actions.row(t) << steer, speed;
    log.log_prob.row(t) = lp.row(0);
    if (sim::cone_terminated(one.scans.row(0).data(), world.config().cone)) {
      log.end = EpisodeEnd::kConeSafety;
      log.t_action[t] = world.stamps().t_observe;  // never emitted: the car brakes at the tick
      prev_steer = steer;  // the final observation's previous action is the last command
      prev_speed = speed;
      ++t;
      break;
    }
    const sim::StepOutcome o = world.step(steer, speed);
    log.t_action[t] = o.t_emit;
    prev_steer = steer;
    prev_speed = speed;
    if (o.collision || o.intervention) {
      log.end = o.collision ? EpisodeEnd::kCollision : EpisodeEnd::kIntervention;
      ++t;
      break;
    }
  }
  shrink(log, t);
  // The observation after the last action (Minari's final observation). After a cone stop the
  // command was never executed, so this is the state at the same tick. Observing after the
  // episode cannot change its rows, and every episode has its own seed.
  log.final_obs.resize(1);
  world.observe(log.final_obs, 0);
  log.final_obs.timestep[0] = static_cast<int>(t);
  log.final_obs.prev_steer[0] = prev_steer;
  log.final_obs.prev_speed[0] = prev_speed;
  return log;
}

std::vector<EpisodeLog> run_episode_jobs(const sim::WorldConfig& cfg, std::shared_ptr<const map::TrackMap> track,
                                         const std::vector<EpisodeJob>& jobs, const CollectionOptions& options,
                                         int threads, const std::function<void()>& on_done) {
  const int n = static_cast<int>(jobs.size());
  std::vector<EpisodeLog> out(jobs.size());
  std::vector<std::exception_ptr> errors(jobs.size());
  const int nt = threads > 0 ? threads : omp_get_max_threads();
#pragma omp parallel num_threads(nt)
  {
    std::unique_ptr<sim::World> world;
    try {
      world = sim::make_world(cfg, track);
    } catch (...) {
      // reported per episode below
    }
#pragma omp for schedule(dynamic, 1)
    for (int i = 0; i < n; ++i) {
      const EpisodeJob& j = jobs[static_cast<size_t>(i)];
      try {
        if (!world) world = sim::make_world(cfg, track);  // rethrows the construction error
        out[static_cast<size_t>(i)] = run_episode(*world, *j.agent, j.start, j.seed, options);
      } catch (...) {
        errors[static_cast<size_t>(i)] = std::current_exception();
      }
      if (on_done) on_done();
    }
  }
  for (const auto& e : errors)
    if (e) std::rethrow_exception(e);
  return out;
}

std::vector<EpisodeLog> run_episodes(const sim::WorldConfig& cfg, std::shared_ptr<const map::TrackMap> track,
                                     const agents::StochasticAgent& agent, const std::vector<EpisodeRequest>& requests,
                                     const CollectionOptions& options, int threads) {
  std::vector<EpisodeJob> jobs;
  for (const auto& r : requests) jobs.push_back({&agent, r.start, r.seed});
  return run_episode_jobs(cfg, std::move(track), jobs, options, threads);
}

EpisodeStats episode_stats(const EpisodeLog& log, const map::Track& reference, double agent_period_s,
                           double reversal_gap_rad, double pose_error_threshold_m) {
  EpisodeStats st;
  const Eigen::Index n = log.length();
  if (n == 0) return st;
  st.duration_s = static_cast<double>(n) * agent_period_s;
  int changes = 0, last_sign = 0;
  // Reversal counting: follow the running extreme in the current direction; a move of at least
  // the gap back from it is one reversal and flips the direction (dir 0: no direction yet).
  int reversals = 0, dir = 0;
  double hi = log.abs_actions(0, 0), lo = hi;
  double sq = 0.0, speed = 0.0, travelled = 0.0, prev_s = 0.0, rate_sq = 0.0;
  for (Eigen::Index t = 0; t < n; ++t) {
    const double steer = log.abs_actions(t, 0);
    const int sign = steer > 0 ? 1 : (steer < 0 ? -1 : 0);
    if (sign != 0) {
      if (last_sign != 0 && sign != last_sign) ++changes;
      last_sign = sign;
    }
    if (dir == 0) {
      hi = std::max(hi, steer);
      lo = std::min(lo, steer);
      if (steer - lo >= reversal_gap_rad) {
        dir = 1;
        hi = steer;
      } else if (hi - steer >= reversal_gap_rad) {
        dir = -1;
        lo = steer;
      }
    } else if (dir > 0) {
      if (steer > hi) {
        hi = steer;
      } else if (hi - steer >= reversal_gap_rad) {
        ++reversals;
        dir = -1;
        lo = steer;
      }
    } else {
      if (steer < lo) {
        lo = steer;
      } else if (steer - lo >= reversal_gap_rad) {
        ++reversals;
        dir = 1;
        hi = steer;
      }
    }
    const auto p = reference.project(log.true_pose(t, 0), log.true_pose(t, 1));
    sq += p.lateral_m * p.lateral_m;
    speed += log.abs_actions(t, 1);
    if (t > 0) {
      travelled += arc_diff(p.s_m, prev_s, reference.length());
      const double r = (steer - log.abs_actions(t - 1, 0)) / agent_period_s;
      rate_sq += r * r;
    }
    prev_s = p.s_m;
  }
  st.steer_sign_changes_per_s = changes / st.duration_s;
  st.steer_reversals_per_s = reversals / st.duration_s;
  st.steer_rate_rms = n > 1 ? std::sqrt(rate_sq / static_cast<double>(n - 1)) : 0.0;
  st.lateral_error_rms_m = std::sqrt(sq / static_cast<double>(n));
  st.mean_speed = speed / static_cast<double>(n);
  st.progress_m = travelled;
  double path = 0.0, err_sq = 0.0;
  for (Eigen::Index t = 0; t < n; ++t) {
    if (t > 0)
      path += std::hypot(log.true_pose(t, 0) - log.true_pose(t - 1, 0), log.true_pose(t, 1) - log.true_pose(t - 1, 1));
    const double e = std::hypot(log.obs.x[t] - log.true_pose(t, 0), log.obs.y[t] - log.true_pose(t, 1));
    err_sq += e * e;
    st.pose_error_max_m = std::max(st.pose_error_max_m, e);
    st.pose_error_steps_over += e > pose_error_threshold_m ? 1 : 0;
  }
  st.mean_true_speed = n > 1 ? path / (static_cast<double>(n - 1) * agent_period_s) : 0.0;
  st.pose_error_rms_m = std::sqrt(err_sq / static_cast<double>(n));
  return st;
}

RolloutSummary summarize_episodes(const std::vector<EpisodeLog>& logs, const map::Track& reference,
                                  double agent_period_s, double reversal_gap_rad, double pose_error_threshold_m) {
  RolloutSummary s;
  double steps = 0.0, err_sq = 0.0, over = 0.0;
  for (const auto& l : logs) {
    if (l.length() == 0) continue;
    const EpisodeStats st = episode_stats(l, reference, agent_period_s, reversal_gap_rad, pose_error_threshold_m);
    ++s.episodes;
    s.terminated += l.terminal() ? 1 : 0;
    s.cone += l.end == EpisodeEnd::kConeSafety ? 1 : 0;
    s.collision += l.end == EpisodeEnd::kCollision ? 1 : 0;
    s.intervention += l.end == EpisodeEnd::kIntervention ? 1 : 0;
    const double n = static_cast<double>(l.length());
    s.mean_length += n;
    s.steer_sign_changes_per_s += st.steer_sign_changes_per_s;
    s.steer_reversals_per_s += st.steer_reversals_per_s;
    s.steer_rate_rms += st.steer_rate_rms;
    s.lateral_error_rms_m += st.lateral_error_rms_m;
    s.mean_speed += st.mean_speed;
    s.mean_true_speed += st.mean_true_speed;
    s.progress_m += st.progress_m;
    steps += n;
    err_sq += st.pose_error_rms_m * st.pose_error_rms_m * n;
    over += st.pose_error_steps_over;
    s.pose_error_max_m = std::max(s.pose_error_max_m, st.pose_error_max_m);
  }
  if (s.episodes == 0) return s;
  const double k = 1.0 / s.episodes;
  s.mean_length *= k;
  s.steer_sign_changes_per_s *= k;
  s.steer_reversals_per_s *= k;
  s.steer_rate_rms *= k;
  s.lateral_error_rms_m *= k;
  s.mean_speed *= k;
  s.mean_true_speed *= k;
  s.progress_m *= k;
  s.pose_error_rms_m = std::sqrt(err_sq / steps);
  s.pose_error_frac_over = over / steps;
  return s;
}

std::vector<EpisodeRequest> round_robin_requests(int n, std::uint64_t seed, int num_start_points) {
  std::vector<EpisodeRequest> r;
  for (int i = 0; i < n; ++i) r.push_back({i % num_start_points, derive_seed(seed, static_cast<std::uint64_t>(i))});
  return r;
}

const char* episode_end_name(EpisodeEnd end) {
  switch (end) {
    case EpisodeEnd::kTruncated: return "truncated";
    case EpisodeEnd::kConeSafety: return "cone";
    case EpisodeEnd::kCollision: return "collision";
    case EpisodeEnd::kIntervention: return "intervention";
    case EpisodeEnd::kTerminal: return "terminal";
  }
  return "unknown";
}

void write_episode_csv(const EpisodeLog& log, const std::string& path) {
  std::ostringstream os;
  os << std::setprecision(17);
  os << "t,x,y,theta,vx,vy,omega,prev_steer,prev_speed,d_steer,d_speed,steer,speed,logp_steer,logp_speed,"
        "t_state,t_action,true_x,true_y,true_theta";
  for (int k = 0; k < sim::kNumRays; ++k) os << ",ray" << k;
  os << '\n';
  const auto& o = log.obs;
  for (Eigen::Index t = 0; t < log.length(); ++t) {
    os << o.timestep[t] << ',' << o.x[t] << ',' << o.y[t] << ',' << o.theta[t] << ',' << o.vx[t] << ',' << o.vy[t]
       << ',' << o.omega[t] << ',' << o.prev_steer[t] << ',' << o.prev_speed[t] << ',' << log.delta_actions(t, 0)
       << ',' << log.delta_actions(t, 1) << ',' << log.abs_actions(t, 0) << ',' << log.abs_actions(t, 1) << ','
       << log.log_prob(t, 0) << ',' << log.log_prob(t, 1) << ',' << log.t_state[t] << ',' << log.t_action[t] << ','
       << log.true_pose(t, 0) << ',' << log.true_pose(t, 1) << ',' << log.true_pose(t, 2);
    for (int k = 0; k < sim::kNumRays; ++k) os << ',' << o.scans(t, k);
    os << '\n';
  }
  os << "# end=" << episode_end_name(log.end) << " start=" << log.start_index << " agent=" << log.agent_name << '\n';
  write_file_atomically(path, os.str());
}

}  // namespace f1ope::data
