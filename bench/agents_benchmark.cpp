// Agents: batch log_prob on 100 000 logged rows (what IS/DR run over the dataset), sampling, and
// the Pure Pursuit nearest-point lookup (grid vs brute force) on a ~2200-point raceline.
//   build/<you>/bench/agents_benchmark --benchmark_repetitions=5 --benchmark_report_aggregates_only
#include <benchmark/benchmark.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "f1ope/agents.hpp"
#include "f1ope/core/math.hpp"

namespace {

using namespace f1ope::agents;

// The lab raceline if ../shared is present, else a synthetic closed loop of the same size.
const f1ope::map::Raceline& raceline() {
  static const f1ope::map::Raceline line = [] {
    f1ope::map::Raceline r;
    r.name = "raceline2";
    std::vector<double> xs, ys, vs;
    std::ifstream in(std::filesystem::path(F1OPE_SHARED_DIR) / "maps/Infsaal3/Infsaal3_raceline_.csv");
    std::string row;
    while (std::getline(in, row)) {
      std::stringstream ss(row);
      std::string a, b, c;
      std::getline(ss, a, ',');
      std::getline(ss, b, ',');
      std::getline(ss, c, ',');
      xs.push_back(std::stod(a));
      ys.push_back(std::stod(b));
      vs.push_back(std::stod(c));
    }
    if (xs.size() < 100) {
      xs.clear(), ys.clear(), vs.clear();
      for (int i = 0; i < 2200; ++i) {
        const double phi = -2 * f1ope::kPi * i / 2200;
        xs.push_back(5 + 4 * std::cos(phi));
        ys.push_back(4 + 2.5 * std::sin(phi) + 0.5 * std::sin(3 * phi));
        vs.push_back(3.0 + std::sin(phi));
      }
    }
    const auto n = static_cast<Eigen::Index>(xs.size());
    r.x = Eigen::Map<Eigen::VectorXd>(xs.data(), n);
    r.y = Eigen::Map<Eigen::VectorXd>(ys.data(), n);
    r.v = Eigen::Map<Eigen::VectorXd>(vs.data(), n);
    return r;
  }();
  return line;
}

// N observations near the raceline with corridor-like scans, and logged-like deltas.
struct Data {
  f1ope::sim::ObservationBatch obs;
  f1ope::sim::ActionsX delta;
};
const Data& data(Eigen::Index n) {
  static Data d = [n] {
    Data out;
    const auto& line = raceline();
    f1ope::Rng rng(1);
    out.obs.resize(n);
    out.delta.resize(n, 2);
    for (Eigen::Index i = 0; i < n; ++i) {
      const auto k = static_cast<Eigen::Index>(rng.uniform_index(static_cast<std::uint64_t>(line.size())));
      out.obs.x[i] = line.x[k] + 0.3 * rng.normal();
      out.obs.y[i] = line.y[k] + 0.3 * rng.normal();
      out.obs.theta[i] = rng.uniform(0, f1ope::kTwoPi);
      out.obs.vx[i] = out.obs.vy[i] = out.obs.omega[i] = 0;
      out.obs.prev_steer[i] = rng.uniform(-0.4, 0.4);
      out.obs.prev_speed[i] = rng.uniform(0.5, 5.0);
      out.obs.timestep[i] = 0;
      double v = rng.uniform();
      for (int j = 0; j < 54; ++j) {
        v = std::min(1.0, std::max(0.02, v + 0.2 * (rng.uniform() - 0.5)));
        out.obs.scans(i, j) = static_cast<float>(v);
      }
      out.delta(i, 0) = rng.uniform(-0.3, 0.3);
      out.delta(i, 1) = rng.uniform(-0.3, 0.3);
    }
    return out;
  }();
  return d;
}

std::unique_ptr<TruncatedNormalDeltaAgent> agent(bool pp) {
  if (!pp) return make_agent(parse_agent_name("StochasticContinousFTGAgent_0.5_2_0.7_0.03_0.1_5.0_0.3_0.5"));
  return make_agent(parse_agent_name("pure_pursuit2_0.6_1.0_raceline2_0.3_0.5"),
                    [](const std::string&) -> const f1ope::map::Raceline& { return raceline(); });
}

void BM_LogProb(benchmark::State& state, bool pp) {
  const Data& d = data(100000);
  const auto a = agent(pp);
  LogProbsX lp;
  for (auto _ : state) {
    a->log_prob(d.obs, d.delta, &lp);
    benchmark::DoNotOptimize(lp.data());
  }
  state.SetItemsProcessed(state.iterations() * d.obs.size());
}
BENCHMARK_CAPTURE(BM_LogProb, ftg_100k, false)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK_CAPTURE(BM_LogProb, pure_pursuit_100k, true)->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_Sample(benchmark::State& state, bool pp) {
  const Data& d = data(100000);
  const auto a = agent(pp);
  f1ope::sim::ActionsX delta;
  LogProbsX lp;
  f1ope::Rng rng(2);
  for (auto _ : state) {
    a->sample(d.obs, rng, &delta, &lp);
    benchmark::DoNotOptimize(delta.data());
  }
  state.SetItemsProcessed(state.iterations() * d.obs.size());
}
BENCHMARK_CAPTURE(BM_Sample, ftg_100k, false)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK_CAPTURE(BM_Sample, pure_pursuit_100k, true)->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_Nearest(benchmark::State& state, bool brute) {
  const auto& line = raceline();
  const RacelineIndex index(line.x, line.y);
  const Data& d = data(100000);
  Eigen::Index i = 0, sum = 0;
  for (auto _ : state) {
    const double qx = d.obs.x[i], qy = d.obs.y[i];
    sum += brute ? index.brute_force_nearest(qx, qy) : index.nearest(qx, qy);
    i = (i + 1) % d.obs.size();
  }
  benchmark::DoNotOptimize(sum);
  state.SetLabel(std::to_string(line.size()) + " points");
}
BENCHMARK_CAPTURE(BM_Nearest, grid, false);
BENCHMARK_CAPTURE(BM_Nearest, brute_force, true);

// Single-observation call, as a world stepping one car at 20 Hz does.
void BM_SampleOneRow(benchmark::State& state, bool pp) {
  const Data& big = data(100000);
  f1ope::sim::ObservationBatch one;
  one.resize(1);
  one.scans.row(0) = big.obs.scans.row(0);
  one.x[0] = big.obs.x[0];
  one.y[0] = big.obs.y[0];
  one.theta[0] = big.obs.theta[0];
  one.prev_steer[0] = big.obs.prev_steer[0];
  one.prev_speed[0] = big.obs.prev_speed[0];
  const auto a = agent(pp);
  f1ope::sim::ActionsX delta;
  LogProbsX lp;
  f1ope::Rng rng(3);
  for (auto _ : state) {
    a->sample(one, rng, &delta, &lp);
    benchmark::DoNotOptimize(delta.data());
  }
}
BENCHMARK_CAPTURE(BM_SampleOneRow, ftg, false);
BENCHMARK_CAPTURE(BM_SampleOneRow, pure_pursuit, true);

}  // namespace

BENCHMARK_MAIN();
