// Lidar ray-casting throughput: rays/s of each caster, 1 and 2 OpenMP threads, 1080-beam scans
// (and the 54-ray thesis fast path) on the lab map (skipped when ../shared is absent), the bundled
// track maps/lab_circuit (when generated) and a synthetic oval track (always).
//   anchors (one core, lab map, 1080 beams): f1tenth_gym numba 11.6 M rays/s, range_libc RM 11-16 M.
#include <benchmark/benchmark.h>
#include <omp.h>

#include <chrono>
#include <cmath>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "f1ope/core/rng.hpp"
#include "f1ope/map/distance_field.hpp"
#include "f1ope/map/lidar.hpp"
#include "f1ope/map/map_io.hpp"

namespace fs = std::filesystem;
using namespace f1ope::map;

namespace {

struct BenchMap {
  std::string name;
  std::shared_ptr<const OccupancyGrid> grid;
  std::shared_ptr<const DistanceField> dist;
  f1ope::PosesX poses;  // random free poses, fixed seed
};

// Oval ring track, 11 x 9 m at 0.05 m, corridor ~1.5 m: a stand-in when no bundled track exists.
OccupancyGrid synthetic_oval() {
  OccupancyGrid g;
  g.geometry.width = 220;
  g.geometry.height = 180;
  g.geometry.resolution = 0.05;
  g.cells.resize(220 * 180);
  for (int r = 0; r < 180; ++r)
    for (int c = 0; c < 220; ++c) {
      const double x = (c + 0.5 - 110) / 100.0, y = (r + 0.5 - 90) / 80.0;
      const double rho = std::sqrt(x * x + y * y);
      g.cells[static_cast<size_t>(r * 220 + c)] = (rho > 0.62 && rho < 0.98) ? Occupancy::kFree : Occupancy::kOccupied;
    }
  return g;
}

BenchMap make_map(const std::string& name, OccupancyGrid grid) {
  BenchMap m;
  m.name = name;
  m.grid = std::make_shared<const OccupancyGrid>(std::move(grid));
  m.dist = std::make_shared<const DistanceField>(compute_distance_field(*m.grid));
  const int n = 1024;
  m.poses.resize(n, 3);
  f1ope::Rng rng(42);
  const auto& geo = m.grid->geometry;
  for (int i = 0; i < n;) {
    const double x = geo.origin_x + rng.uniform(0.0, geo.width_m()), y = geo.origin_y + rng.uniform(0.0, geo.height_m());
    if (m.dist->at_world(x, y) < 0.15f) continue;  // at least 15 cm from walls, like a car
    m.poses.row(i++) << x, y, rng.uniform(-3.14159, 3.14159);
  }
  return m;
}

void bm_scan(benchmark::State& state, const BenchMap* m, CasterKind kind, int threads) {
  Lidar lidar(LidarConfig{}, m->grid, m->dist, kind);
  f1ope::RangesXf out(m->poses.rows(), lidar.config().num_beams);
  omp_set_num_threads(threads);
  double wall = 0.0;
  for (auto _ : state) {
    const auto t0 = std::chrono::steady_clock::now();
    lidar.scan(m->poses, out);
    benchmark::DoNotOptimize(out.data());
    benchmark::ClobberMemory();
    wall += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  }
  const double rays = static_cast<double>(m->poses.rows()) * lidar.config().num_beams;
  // Per CPU-second of the whole process (MeasureProcessCPUTime): the per-core throughput.
  state.counters["rays/cpu_s"] = benchmark::Counter(rays, benchmark::Counter::kIsIterationInvariantRate);
  state.counters["rays/wall_s"] = rays * static_cast<double>(state.iterations()) / wall;
  double sum = 0.0;
  for (Eigen::Index i = 0; i < out.size(); ++i) sum += out.data()[i];
  state.counters["mean_range_m"] = sum / static_cast<double>(out.size());
}

void bm_preprocessed(benchmark::State& state, const BenchMap* m, CasterKind kind, int threads) {
  Lidar lidar(LidarConfig{}, m->grid, m->dist, kind);
  f1ope::RangesXf out(m->poses.rows(), kPreprocessedRays);
  omp_set_num_threads(threads);
  double wall = 0.0;
  for (auto _ : state) {
    const auto t0 = std::chrono::steady_clock::now();
    cast_preprocessed(lidar, m->poses, out);
    benchmark::DoNotOptimize(out.data());
    benchmark::ClobberMemory();
    wall += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  }
  const double rays = static_cast<double>(m->poses.rows()) * kPreprocessedRays;
  // Per CPU-second of the whole process (MeasureProcessCPUTime): the per-core throughput.
  state.counters["rays/cpu_s"] = benchmark::Counter(rays, benchmark::Counter::kIsIterationInvariantRate);
  state.counters["rays/wall_s"] = rays * static_cast<double>(state.iterations()) / wall;
}

}  // namespace

int main(int argc, char** argv) {
  static std::vector<BenchMap> maps;
  const fs::path lab = fs::path(F1OPE_SHARED_DIR) / "maps/Infsaal3/Infsaal3_map.yaml";
  if (fs::exists(lab)) maps.push_back(make_map("lab_Infsaal3", load_occupancy_grid(lab)));
  const fs::path bundled = fs::path(F1OPE_SOURCE_DIR) / "maps/lab_circuit/lab_circuit.yaml";
  if (fs::exists(bundled)) maps.push_back(make_map("lab_circuit", load_occupancy_grid(bundled)));
  maps.push_back(make_map("synthetic_oval", synthetic_oval()));
  for (const BenchMap& m : maps)
    for (CasterKind kind : {CasterKind::kRayMarch, CasterKind::kBresenham})
      for (int threads : {1, 2}) {
        const std::string tag = m.name + "/" + to_string(kind) + "/threads:" + std::to_string(threads);
        benchmark::RegisterBenchmark(("scan1080/" + tag).c_str(), bm_scan, &m, kind, threads)
            ->Unit(benchmark::kMillisecond)->MeasureProcessCPUTime();
        benchmark::RegisterBenchmark(("preprocessed54/" + tag).c_str(), bm_preprocessed, &m, kind, threads)
            ->Unit(benchmark::kMillisecond)->MeasureProcessCPUTime();
      }
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
