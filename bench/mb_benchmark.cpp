// Model-based OPE rollouts (ope/mb/rollout.hpp) on the lab map Infsaal3: 64 starts spread along
// the centerline, FTG target agent, horizon 250. Two step functions: a kinematic unicycle (the
// rollout machinery alone: observation, 54-ray casting, agent sampling, Eq. 3.5, rewards) and an
// ADM(5) 4 x 256 DynamicsModel (one ensemble predict call per step). Counter "steps/s" = rollout
// steps (states visited, all rollouts) per second. The 50-start ADM(5) variant switches Eq. 3.5 off
// (cone threshold 0) so every rollout runs the full 250 steps; its argument is the thread count.
// Run: build/<you>/bench/mb_benchmark --benchmark_repetitions=3
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#include <benchmark/benchmark.h>

#include <cmath>
#include <filesystem>
#include <memory>

#include "f1ope/agents/agent_spec.hpp"
#include "f1ope/core/rng.hpp"
#include "f1ope/map/track_map.hpp"
#include "f1ope/ope/mb/rollout.hpp"
#include "f1ope/ope/mb/simulation_baseline.hpp"

namespace {

using namespace f1ope;
using namespace f1ope::ope::mb;

const std::filesystem::path kMap = std::filesystem::path(F1OPE_SHARED_DIR) / "maps/Infsaal3/Infsaal3_map.yaml";

const std::shared_ptr<const map::TrackMap>& lab() {
  static const std::shared_ptr<const map::TrackMap> t = std::make_shared<map::TrackMap>(map::load_track_map(kMap));
  return t;
}

RolloutStarts starts(int n) {
  const map::Track& tr = lab()->track;
  RolloutStarts st;
  st.states.resize(7, n);
  st.prev_actions.resize(2, n);
  for (int i = 0; i < n; ++i) {
    const Pose2 p = tr.pose_at_s(tr.length() * i / n);
    st.states.col(i) << static_cast<float>(p.x), static_cast<float>(p.y), static_cast<float>(std::sin(p.theta)),
        static_cast<float>(std::cos(p.theta)), 1.0f, 0.0f, 0.0f;
    st.prev_actions.col(i) << 0.0, 0.5;
    st.source.push_back(-1);
  }
  return st;
}

Eigen::MatrixXf unicycle(const Eigen::MatrixXf& s, const Eigen::MatrixXf& a) {
  Eigen::MatrixXf n = s;
  for (Eigen::Index i = 0; i < s.cols(); ++i) {
    const float th = std::atan2(s(kSin, i), s(kCos, i));
    const float v = a(1, i), w = v * std::tan(a(0, i)) / 0.33f;
    n(kX, i) += 0.05f * v * std::cos(th);
    n(kY, i) += 0.05f * v * std::sin(th);
    n(kSin, i) = std::sin(th + 0.05f * w);
    n(kCos, i) = std::cos(th + 0.05f * w);
    n(kVx, i) = v;
    n(kOmega, i) = w;
  }
  return n;
}

const DynamicsModel& adm5() {
  static const DynamicsModel m = [] {
    const RolloutStarts st = starts(512);
    Rng rng(1);
    Transitions tr;
    tr.states = st.states;
    tr.actions.resize(2, 512);
    for (int i = 0; i < 512; ++i)
      tr.actions.col(i) << static_cast<float>(rng.uniform(-0.3, 0.3)), static_cast<float>(rng.uniform(0.5, 3));
    tr.next_states = unicycle(tr.states, tr.actions);
    DynamicsTrainOptions o;
    o.steps = 50;
    o.ensemble = 5;
    return DynamicsModel::train(ModelType::kAdm, tr, o);
  }();
  return m;
}

void run(benchmark::State& state, const StepFunction& step, int n = 64, const RolloutOptions& opt = {}) {
  if (!std::filesystem::exists(kMap)) {
    state.SkipWithError("lab map absent");
    return;
  }
  const auto agent = agents::make_agent(agents::parse_agent_name("StochasticContinousFTGAgent_0.5_2_0.7_0.03_0.1_5.0_0.3_0.5"));
  const RolloutStarts st = starts(n);
  double steps = 0;
  for (auto _ : state) {
    const RolloutResult r = rollout_model(step, *agent, *lab(), st, opt);
    for (const auto& p : r.paths) steps += static_cast<double>(p.length());
    benchmark::DoNotOptimize(r.returns.data());
  }
  state.counters["steps/s"] = benchmark::Counter(steps, benchmark::Counter::kIsRate);
  state.counters["mean_len"] = steps / static_cast<double>(state.iterations()) / static_cast<double>(n);
}

void BM_RolloutUnicycle64(benchmark::State& state) { run(state, unicycle); }
void BM_RolloutAdm5_64(benchmark::State& state) {
  if (!std::filesystem::exists(kMap)) {
    state.SkipWithError("lab map absent");
    return;
  }
  run(state, model_step(adm5()));
}
void BM_RolloutAdm5_50x250(benchmark::State& state) {
  if (!std::filesystem::exists(kMap)) {
    state.SkipWithError("lab map absent");
    return;
  }
  RolloutOptions opt;
  opt.cone.threshold_m = 0.0;  // never terminates: 250 predict calls of 50 columns per iteration
  opt.threads = static_cast<int>(state.range(0));
  run(state, model_step(adm5()), 50, opt);
}
void BM_SimulationBaseline64(benchmark::State& state) {
  if (!std::filesystem::exists(kMap)) {
    state.SkipWithError("lab map absent");
    return;
  }
  const auto agent = agents::make_agent(agents::parse_agent_name("StochasticContinousFTGAgent_0.5_2_0.7_0.03_0.1_5.0_0.3_0.5"));
  const RolloutStarts st = starts(64);
  RolloutOptions opt;
  double steps = 0;
  for (auto _ : state) {
    const RolloutResult r = rollout_simulation(sim::WorldConfig{}, lab(), *agent, st, opt);
    for (const auto& p : r.paths) steps += static_cast<double>(p.length());
    benchmark::DoNotOptimize(r.returns.data());
  }
  state.counters["steps/s"] = benchmark::Counter(steps, benchmark::Counter::kIsRate);
  state.counters["mean_len"] = steps / static_cast<double>(state.iterations()) / 64.0;
}

BENCHMARK(BM_RolloutUnicycle64)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_RolloutAdm5_64)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_RolloutAdm5_50x250)->Arg(1)->Arg(2)->Unit(benchmark::kSecond)->UseRealTime();
BENCHMARK(BM_SimulationBaseline64)->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace

BENCHMARK_MAIN();
