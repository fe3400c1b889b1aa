// Track-side throughput of the map module: centerline projection (global and the thesis' forward
// window), batch progress (1 and 2 OpenMP threads), raceline generation, track generation and
// rendering, on the lab map (skipped when ../shared is absent) and a generated circuit.
#include <benchmark/benchmark.h>
#include <omp.h>

#include <filesystem>

#include "f1ope/core/rng.hpp"
#include "f1ope/map/distance_field.hpp"
#include "f1ope/map/racelines.hpp"
#include "f1ope/map/render.hpp"
#include "f1ope/map/track_generator.hpp"
#include "f1ope/map/track_map.hpp"

namespace fs = std::filesystem;
using namespace f1ope::map;

namespace {

const TrackMap* lab_map() {
  static const std::unique_ptr<TrackMap> m = [] {
    const fs::path yaml = fs::path(F1OPE_SHARED_DIR) / "maps/Infsaal3/Infsaal3_map.yaml";
    return fs::exists(yaml) ? std::make_unique<TrackMap>(load_track_map(yaml)) : nullptr;
  }();
  return m.get();
}

// Points near the centerline (lateral noise 0.3 m), fixed seed.
Eigen::Matrix<double, Eigen::Dynamic, 2, Eigen::RowMajor> sample_points(const Track& t, int n) {
  f1ope::Rng rng(42);
  Eigen::Matrix<double, Eigen::Dynamic, 2, Eigen::RowMajor> xy(n, 2);
  for (int k = 0; k < n; ++k) {
    const auto p = t.pose_at(rng.uniform());
    xy(k, 0) = p.x + rng.normal(0, 0.3);
    xy(k, 1) = p.y + rng.normal(0, 0.3);
  }
  return xy;
}

void BM_ProjectGlobal(benchmark::State& st) {
  const TrackMap* m = lab_map();
  if (!m) return st.SkipWithError("../shared/maps/Infsaal3 absent");
  const auto xy = sample_points(m->track, 4096);
  int k = 0;
  for (auto _ : st) {
    benchmark::DoNotOptimize(m->track.project(xy(k, 0), xy(k, 1)));
    k = (k + 1) & 4095;
  }
  st.SetItemsProcessed(st.iterations());
  st.counters["segments"] = m->track.size();
}
BENCHMARK(BM_ProjectGlobal);

void BM_ProjectWindow200(benchmark::State& st) {
  const TrackMap* m = lab_map();
  if (!m) return st.SkipWithError("../shared/maps/Infsaal3 absent");
  // A trajectory along the centerline: consecutive points 0.05 m apart, hint = last segment.
  const int n = 4096;
  int hint = m->track.project(m->track.x()[0], m->track.y()[0]).segment, k = 0;
  for (auto _ : st) {
    const auto p = m->track.pose_at_s(0.05 * k);
    const auto r = m->track.project(p.x + 0.1, p.y, hint, 200);
    hint = r.segment;
    benchmark::DoNotOptimize(r);
    k = (k + 1) % n;
  }
  st.SetItemsProcessed(st.iterations());
}
BENCHMARK(BM_ProjectWindow200);

void BM_BatchProgress(benchmark::State& st) {
  const TrackMap* m = lab_map();
  if (!m) return st.SkipWithError("../shared/maps/Infsaal3 absent");
  const auto xy = sample_points(m->track, 20000);
  omp_set_num_threads(static_cast<int>(st.range(0)));
  for (auto _ : st) benchmark::DoNotOptimize(m->track.progress(xy));
  st.SetItemsProcessed(st.iterations() * xy.rows());
  omp_set_num_threads(omp_get_num_procs());
}
BENCHMARK(BM_BatchProgress)->Arg(1)->Arg(2)->UseRealTime()->Unit(benchmark::kMillisecond);

void BM_GenerateRacelinesLab(benchmark::State& st) {
  const TrackMap* m = lab_map();
  if (!m) return st.SkipWithError("../shared/maps/Infsaal3 absent");
  for (auto _ : st) benchmark::DoNotOptimize(generate_racelines(m->track, *m->dist, RacelineOptions{}));
}
BENCHMARK(BM_GenerateRacelinesLab)->Unit(benchmark::kMillisecond);

void BM_GenerateTrack(benchmark::State& st) {
  omp_set_num_threads(1);
  for (auto _ : st) benchmark::DoNotOptimize(generate_track(11));
  omp_set_num_threads(omp_get_num_procs());
}
BENCHMARK(BM_GenerateTrack)->Unit(benchmark::kMillisecond);

void BM_RenderLab(benchmark::State& st) {
  const TrackMap* m = lab_map();
  if (!m) return st.SkipWithError("../shared/maps/Infsaal3 absent");
  for (auto _ : st) benchmark::DoNotOptimize(render_track(*m, RenderOptions{}));
}
BENCHMARK(BM_RenderLab)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
