// Cost of the Monte-Carlo localisation (sim/localization.hpp) on the lab map Infsaal3: one
// filter step (predict + update incl. resampling when the ESS is low) per lidar scan, as the
// emulated real world runs it at ~35 Hz. Budget: the benchmark dataset (~330 000 agent steps at
// 20 Hz = ~580 000 scans at 35 Hz) must build in ~30 s on 2 cores => well under 50 us per step.
// Args: {num_particles, num_beams_used, caster (0 ray marching, 1 DDA)}. The car's own setting (4000 x 60) is included for
// reference. Single-threaded (use_openmp = false, the default): worlds parallelise episodes.
//
// Run: build/<you>/bench/localization_benchmark --benchmark_repetitions=5
//      --benchmark_report_aggregates_only=true
#include <benchmark/benchmark.h>

#include <cmath>
#include <fstream>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include "f1ope/core/math.hpp"
#include "f1ope/core/rng.hpp"
#include "f1ope/map/distance_field.hpp"
#include "f1ope/map/lidar.hpp"
#include "f1ope/map/map_io.hpp"
#include "f1ope/sim/localization.hpp"

namespace {

using f1ope::Pose2;
using f1ope::PosesX;
using f1ope::RangesXf;

struct LabMap {
  std::shared_ptr<const f1ope::map::OccupancyGrid> grid;
  std::shared_ptr<const f1ope::map::DistanceField> field;
  f1ope::map::LidarConfig lidar;
  std::vector<Pose2> path;   // poses along the centreline, 5 cm apart
  RangesXf scans;            // one noisy 1080-beam scan per pose
};

const LabMap& lab_map() {
  static const LabMap m = [] {
    LabMap lm;
    const std::string dir = std::string(F1OPE_SHARED_DIR) + "/maps/Infsaal3/";
    lm.grid = std::make_shared<const f1ope::map::OccupancyGrid>(
        f1ope::map::load_occupancy_grid(dir + "Infsaal3_map.yaml"));
    lm.field = std::make_shared<const f1ope::map::DistanceField>(
        f1ope::map::compute_distance_field(*lm.grid));
    std::ifstream in(dir + "Infsaal3_centerline.csv");
    std::vector<double> xs, ys;
    std::string line;
    while (std::getline(in, line)) {
      std::stringstream ss(line);
      double x, y;
      char c;
      if (ss >> x >> c >> y) xs.push_back(x), ys.push_back(y);
    }
    for (size_t i = 0; i + 5 < xs.size(); i += 5)
      lm.path.push_back(Pose2{xs[i], ys[i], std::atan2(ys[i + 5] - ys[i], xs[i + 5] - xs[i])});
    lm.lidar.range_noise_std_m = 0.02;
    f1ope::map::Lidar lidar(lm.lidar, lm.grid, lm.field);
    PosesX poses(static_cast<Eigen::Index>(lm.path.size()), 3);
    for (size_t i = 0; i < lm.path.size(); ++i)
      poses.row(static_cast<Eigen::Index>(i)) << lm.path[i].x, lm.path[i].y, lm.path[i].theta;
    lm.scans.resize(poses.rows(), lm.lidar.num_beams);
    lidar.scan_noisy(poses, 7, lm.scans);
    return lm;
  }();
  return m;
}

f1ope::sim::MclConfig config(const benchmark::State& st) {
  f1ope::sim::MclConfig c;
  c.num_particles = static_cast<int>(st.range(0));
  c.num_beams_used = static_cast<int>(st.range(1));
  if (st.range(2) == 1) c.caster = f1ope::map::CasterKind::kBresenham;
  return c;
}

// predict + update along the centreline (the filter tracks the moving car).
void BM_MclStep(benchmark::State& st) {
  const LabMap& m = lab_map();
  f1ope::sim::MonteCarloLocalizer mcl(config(st), m.grid, m.field, m.lidar);
  f1ope::Rng rng(1);
  mcl.reset(m.path[0], rng);
  size_t i = 0;
  double err = 0.0;
  std::int64_t n = 0, resampled = 0;
  for (auto _ : st) {
    const size_t j = (i + 1) % m.path.size();
    if (j == 0) mcl.reset(m.path[0], rng);
    else mcl.predict(m.path[i], m.path[j], rng);
    const auto r = mcl.update(m.scans.row(static_cast<Eigen::Index>(j)).transpose(), rng);
    resampled += r.resampled ? 1 : 0;
    const Pose2 e = mcl.estimate();
    benchmark::DoNotOptimize(e);
    err += std::hypot(e.x - m.path[j].x, e.y - m.path[j].y);
    ++n;
    i = j;
  }
  st.counters["mean_err_m"] = err / static_cast<double>(n);
  st.counters["resample_frac"] = static_cast<double>(resampled) / static_cast<double>(n);
  st.counters["casts"] = static_cast<double>(st.range(0) * st.range(1));
  st.counters["ns_per_cast"] = benchmark::Counter(
      static_cast<double>(n) * static_cast<double>(st.range(0) * st.range(1)),
      benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
}
BENCHMARK(BM_MclStep)
    ->Args({64, 16, 0})
    ->Args({96, 16, 0})
    ->Args({96, 18, 0})
    ->Args({96, 32, 0})
    ->Args({128, 16, 0})
    ->Args({96, 16, 1})
    ->Args({96, 32, 1})
    ->Args({4000, 60, 0})
    ->Unit(benchmark::kMicrosecond);

// The pure sensor-model kernel: expected ranges by ray marching + beam model for N poses.
void BM_MclLogLikelihoods(benchmark::State& st) {
  const LabMap& m = lab_map();
  f1ope::sim::MonteCarloLocalizer mcl(config(st), m.grid, m.field, m.lidar);
  f1ope::Rng rng(2);
  mcl.reset(m.path[10], rng);
  Eigen::VectorXd out(mcl.particles().rows());
  const Eigen::VectorXf scan = m.scans.row(10).transpose();
  for (auto _ : st) {
    mcl.log_likelihoods(mcl.particles(), scan, out);
    benchmark::DoNotOptimize(out.data());
  }
}
BENCHMARK(BM_MclLogLikelihoods)->Args({96, 16, 0})->Args({96, 16, 1})->Unit(benchmark::kMicrosecond);

// The odometry motion model alone (6 normals per particle).
void BM_MclPredict(benchmark::State& st) {
  const LabMap& m = lab_map();
  f1ope::sim::MonteCarloLocalizer mcl(config(st), m.grid, m.field, m.lidar);
  f1ope::Rng rng(3);
  mcl.reset(m.path[0], rng);
  for (auto _ : st) {
    mcl.predict(m.path[0], m.path[1], rng);
    benchmark::DoNotOptimize(mcl.particles().data());
  }
}
BENCHMARK(BM_MclPredict)->Args({96, 16, 0})->Unit(benchmark::kMicrosecond);

// Ray-casting alone for 96 poses x 16 beams: maplidar's lockstep fan vs one cast() per beam.
void BM_CastFanVsScalar(benchmark::State& st) {
  const LabMap& m = lab_map();
  f1ope::map::RayMarchCaster rm(m.field, 10.0f);
  f1ope::map::BresenhamCaster br(m.grid, 10.0f);
  const int nb = 16;
  std::vector<float> ca(nb), sa(nb), out(nb), ang(nb);
  for (int k = 0; k < nb; ++k) {
    ang[k] = static_cast<float>(-2.35 + 4.7 * k / (nb - 1));
    ca[k] = std::cos(ang[k]);
    sa[k] = std::sin(ang[k]);
  }
  double total = 0;
  size_t i = 0;
  for (auto _ : st) {
    const Pose2& p = m.path[i];
    i = (i + 7) % m.path.size();
    const float x = static_cast<float>(p.x), y = static_cast<float>(p.y), th = static_cast<float>(p.theta);
    if (st.range(0) == 0) rm.cast_fan(x, y, th, ca.data(), sa.data(), nb, out.data());
    else if (st.range(0) == 1) for (int k = 0; k < nb; ++k) out[k] = rm.cast(x, y, th + ang[k]);
    else br.cast_fan(x, y, th, ca.data(), sa.data(), nb, out.data());
    for (float v : out) total += v;
    benchmark::DoNotOptimize(out.data());
  }
  st.counters["mean_range_m"] = total / (static_cast<double>(st.iterations()) * nb);
  st.counters["ns_per_cast"] = benchmark::Counter(static_cast<double>(st.iterations()) * nb,
      benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
}
BENCHMARK(BM_CastFanVsScalar)->Arg(0)->Arg(1)->Arg(2);

}  // namespace

BENCHMARK_MAIN();
