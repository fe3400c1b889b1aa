// Benchmarks of the data module: offline rewards, HDF5 write/read, ground truth.
//   ./data_benchmark --benchmark_repetitions=3 --benchmark_report_aggregates_only=true
#include <benchmark/benchmark.h>

#include <cmath>
#include <filesystem>

#include "f1ope/core/rng.hpp"
#include "f1ope/data/dataset.hpp"
#include "f1ope/data/ground_truth.hpp"
#include "f1ope/data/hdf5_io.hpp"
#include "f1ope/data/rewards.hpp"

using namespace f1ope;

namespace {

constexpr double kRadius = 3.5;  // [m] a 22 m circular lap, like the lab track

/// A circular track with 2200 points (~0.01 m spacing, like Infsaal3's centerline).
const map::Track& circle_track() {
  static const map::Track t = [] {
    const int n = 2200;
    Eigen::VectorXd x(n), y(n);
    for (int i = 0; i < n; ++i) {
      const double a = -2.0 * 3.14159265358979323846 * i / n;  // clockwise
      x(i) = kRadius * std::cos(a);
      y(i) = kRadius * std::sin(a);
    }
    return map::Track::from_points(x, y);
  }();
  return t;
}

/// `trajectories` trajectories of 250 steps driving around the circle at ~2.5 m/s with noise.
data::Dataset make_dataset(int trajectories) {
  std::vector<data::EpisodeLog> eps;
  Rng rng(1);
  for (int e = 0; e < trajectories; ++e) {
    data::EpisodeLog ep;
    const int len = 250;
    ep.obs.resize(len);
    ep.delta_actions.setZero(len, 2);
    ep.abs_actions.setZero(len, 2);
    ep.log_prob.setZero(len, 2);
    ep.t_state.setZero(len);
    ep.t_action.setZero(len);
    ep.true_pose.setZero(len, 3);
    double a = rng.uniform(0, 6.283185307179586);
    for (int t = 0; t < len; ++t) {
      a -= 2.5 * 0.05 / kRadius;
      const double r = kRadius + rng.normal(0, 0.2);
      ep.obs.x(t) = r * std::cos(a);
      ep.obs.y(t) = r * std::sin(a);
      ep.obs.theta(t) = a;
      ep.obs.vx(t) = 2.5;
      ep.obs.vy(t) = 0;
      ep.obs.omega(t) = 0;
      ep.obs.prev_steer(t) = 0;
      ep.obs.prev_speed(t) = 2.5;
      ep.obs.timestep(t) = t;
      for (int k = 0; k < sim::kNumRays; ++k) ep.obs.scans(t, k) = static_cast<float>(rng.uniform());
      ep.abs_actions(t, 0) = rng.normal(-0.1, 0.05);
      ep.log_prob(t, 0) = rng.normal(1, 1);
    }
    ep.end = e % 2 ? data::EpisodeEnd::kCollision : data::EpisodeEnd::kTruncated;
    ep.agent_name = e % 3 ? "a" : "b";
    eps.push_back(std::move(ep));
  }
  return data::Dataset::from_episodes(eps, {{"a", "PP", "{}", data::AgentRole::kEval},
                                            {"b", "FTG", "{}", data::AgentRole::kEval}});
}

void BM_ComputeDatasetRewards(benchmark::State& state) {
  data::Dataset ds = make_dataset(static_cast<int>(state.range(0)));
  for (auto _ : state) {
    data::compute_dataset_rewards(ds, circle_track());
    benchmark::DoNotOptimize(ds.rewards.progress.data());
  }
  state.SetItemsProcessed(state.iterations() * ds.num_rows());
}
BENCHMARK(BM_ComputeDatasetRewards)->Arg(100)->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_WriteDataset(benchmark::State& state) {
  const data::Dataset ds = make_dataset(static_cast<int>(state.range(0)));
  const auto p = std::filesystem::temp_directory_path() / "f1ope_bench_write.h5";
  for (auto _ : state) data::write_dataset(p, ds);
  state.SetItemsProcessed(state.iterations() * ds.num_rows());
  state.counters["file_MB"] = static_cast<double>(std::filesystem::file_size(p)) / 1e6;
  std::filesystem::remove(p);
}
BENCHMARK(BM_WriteDataset)->Arg(200)->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_ReadDataset(benchmark::State& state) {
  const data::Dataset ds = make_dataset(static_cast<int>(state.range(0)));
  const auto p = std::filesystem::temp_directory_path() / "f1ope_bench_read.h5";
  data::write_dataset(p, ds);
  for (auto _ : state) {
    data::Dataset b = data::read_dataset(p);
    benchmark::DoNotOptimize(b.obs.x.data());
  }
  state.SetItemsProcessed(state.iterations() * ds.num_rows());
  std::filesystem::remove(p);
}
BENCHMARK(BM_ReadDataset)->Arg(200)->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_GroundTruth(benchmark::State& state) {
  data::Dataset ds = make_dataset(static_cast<int>(state.range(0)));
  data::compute_dataset_rewards(ds, circle_track());
  for (auto _ : state) benchmark::DoNotOptimize(data::compute_ground_truth(ds));
  state.SetItemsProcessed(state.iterations() * ds.num_rows());
}
BENCHMARK(BM_GroundTruth)->Arg(750)->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace

BENCHMARK_MAIN();
