#include "f1ope/ope/mb/simulation_baseline.hpp"

#include <omp.h>

#include <algorithm>
#include <cmath>
#include <exception>

#include "f1ope/agents/policy_family.hpp"
#include "f1ope/core/error.hpp"
#include "f1ope/core/rng.hpp"

namespace f1ope::ope::mb {

RolloutResult rollout_simulation(const sim::WorldConfig& world_cfg, std::shared_ptr<const map::TrackMap> track,
                                 const agents::StochasticAgent& agent, const RolloutStarts& starts,
                                 const RolloutOptions& options) {
  check_rollout_inputs("rollout_simulation", options, starts, track.get());
  const Eigen::Index n = starts.size();
  const int H = options.horizon;
  RolloutResult result;
  result.paths.resize(static_cast<size_t>(n));
  std::vector<std::exception_ptr> errors(static_cast<size_t>(n));
  const int nt = options.threads > 0 ? options.threads : omp_get_max_threads();
#pragma omp parallel num_threads(nt)
  {
    std::unique_ptr<sim::World> world;
    std::exception_ptr make_error;
    try {
      world = sim::make_world(world_cfg, track);
    } catch (...) {
      make_error = std::current_exception();
    }
    sim::ObservationBatch one;
    one.resize(1);
    sim::ActionsX delta(1, 2);
#pragma omp for schedule(dynamic)
    for (Eigen::Index i = 0; i < n; ++i) {
      if (make_error) {
        errors[static_cast<size_t>(i)] = make_error;
        continue;
      }
      try {
        const std::uint64_t s = derive_seed(options.seed, static_cast<std::uint64_t>(i));
        const auto s0 = starts.states.col(i);
        const Pose2 pose{s0(kX), s0(kY), std::atan2(static_cast<double>(s0(kSin)), static_cast<double>(s0(kCos)))};
        world->reset(pose, s0(kVx), derive_seed(s, 0));
        Rng rng(derive_seed(s, 1));
        double prev_steer = starts.prev_actions(0, i), prev_speed = starts.prev_actions(1, i);
        RolloutPath& P = result.paths[static_cast<size_t>(i)];
        P.states.resize(kStateDim, H);
        P.deltas.resize(H, 2);
        P.actions.resize(H, 2);
        P.scans.resize(H, sim::kNumRays);
        P.terminated = false;
        P.termination = H - 1;
        for (int t = 0; t < H; ++t) {
          world->observe(one, 0);
          one.timestep[0] = t;
          one.prev_steer[0] = prev_steer;
          one.prev_speed[0] = prev_speed;
          agent.sample(one, rng, &delta, nullptr);
          const agents::AbsoluteCommand cmd = agents::absolute_command(prev_steer, prev_speed, delta(0, 0), delta(0, 1),
                                                                       options.speed_min, options.speed_max);
          const double steer = cmd.steer, speed = cmd.speed;
          float* st = P.states.col(t).data();
          st[kX] = static_cast<float>(one.x[0]);
          st[kY] = static_cast<float>(one.y[0]);
          st[kSin] = static_cast<float>(std::sin(one.theta[0]));
          st[kCos] = static_cast<float>(std::cos(one.theta[0]));
          st[kVx] = static_cast<float>(one.vx[0]);
          st[kVy] = static_cast<float>(one.vy[0]);
          st[kOmega] = static_cast<float>(one.omega[0]);
          P.deltas.row(t) = delta.row(0);
          P.actions.row(t) << steer, speed;
          P.scans.row(t) = one.scans.row(0);
          if (sim::cone_terminated(one.scans.row(0).data(), options.cone)) {  // Eq. 3.5
            P.terminated = true;
            P.termination = t;
            break;
          }
          if (t == H - 1) break;
          const sim::StepOutcome o = world->step(steer, speed);
          prev_steer = steer;
          prev_speed = speed;
          if (o.collision || o.intervention) {
            P.terminated = true;
            P.termination = t;
            break;
          }
        }
        const Eigen::Index L = P.termination + 1;
        P.states = P.states.leftCols(L).eval();
        P.deltas = P.deltas.topRows(L).eval();
        P.actions = P.actions.topRows(L).eval();
        P.scans = P.scans.topRows(L).eval();
      } catch (...) {
        errors[static_cast<size_t>(i)] = std::current_exception();
      }
    }
  }
  for (auto& e : errors)
    if (e) std::rethrow_exception(e);
  score_paths(*track, options, &result);
  return result;
}

AgentRolloutEstimate estimate_simulation(const sim::WorldConfig& world, std::shared_ptr<const map::TrackMap> track,
                                         const agents::StochasticAgent& agent, const data::Dataset& eval,
                                         const RolloutOptions& options) {
  AgentRolloutEstimate out;
  out.agent = agent.name();
  out.starts = rollout_starts(eval, out.agent);
  out.result = rollout_simulation(world, std::move(track), agent, out.starts, options);
  return out;
}

std::vector<AgentRolloutEstimate> estimate_simulation(const sim::WorldConfig& world,
                                                      std::shared_ptr<const map::TrackMap> track,
                                                      const std::vector<std::string>& targets,
                                                      const data::Dataset& eval, const RolloutOptions& options) {
  std::vector<AgentRolloutEstimate> out;
  const agents::RacelineResolver resolver = [&track](const std::string& name) -> const map::Raceline& {
    return track->raceline(name);
  };
  for (size_t k = 0; k < targets.size(); ++k) {
    const auto agent = agents::make_policy(targets[k], resolver);
    RolloutOptions o = options;
    o.seed = derive_seed(options.seed, k);
    out.push_back(estimate_simulation(world, track, *agent, eval, o));
  }
  return out;
}

}  // namespace f1ope::ope::mb
