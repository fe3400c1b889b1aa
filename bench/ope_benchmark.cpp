// Timing of every IS estimator on the thesis's problem size: 480 behaviour trajectories x 250
// steps (§4.3; anchor: the authors' numpy TPDWIS 0.24-0.42 s per call, PDWIS about the same, WIS
// 9.5 ms; target <= 0.5 ms per call). Run: build/<you>/bench/ope_benchmark --benchmark_repetitions=5
#include <benchmark/benchmark.h>

#include "f1ope/core/rng.hpp"
#include "f1ope/ope/is/estimators.hpp"
#include "f1ope/ope/start_groups.hpp"

namespace {

using namespace f1ope::ope;

// Log-ratios drift down like Fig. 4.1 (cumulative ratios far below 1e-100 at t = 250); about a
// third of the trajectories crash at a uniform step, the rest are truncated at 250.
const TrajectoryBatch& thesis_sized_batch() {
  static const TrajectoryBatch b = [] {
    constexpr int n = 480, h = 250;
    TrajectoryBatch x;
    x.log_ratio.resize(n, h);
    x.rewards.resize(n, h);
    x.termination_index.resize(n);
    x.gamma = 0.99;
    f1ope::Rng rng(2024);
    for (int i = 0; i < n; ++i) {
      const double drift = rng.uniform(-2.0, 0.0);
      for (int t = 0; t < h; ++t) {
        x.log_ratio(i, t) = rng.normal(drift, 0.5);
        x.rewards(i, t) = rng.uniform(0.0, 1.0);
      }
      x.termination_index(i) = rng.uniform() < 0.35 ? static_cast<int>(rng.uniform_index(h)) : h - 1;
    }
    return x;
  }();
  return b;
}

void BM_Estimator(benchmark::State& state, is::Method m, is::Variant v) {
  const TrajectoryBatch& b = thesis_sized_batch();
  is::Options opt;
  opt.variant = v;
  for (auto _ : state) {
    const is::EstimateResult r = is::estimate(m, b, opt);
    benchmark::DoNotOptimize(r.value);
  }
}

// Reference: one elementwise exp over the 480 x 250 matrix (the floor of any log-space
// estimator), to read the estimator timings against on a loaded machine.
void BM_ReferenceExpSweep(benchmark::State& state) {
  const TrajectoryBatch& b = thesis_sized_batch();
  for (auto _ : state) {
    const double s = b.log_ratio.array().exp().sum();
    benchmark::DoNotOptimize(s);
  }
}

void BM_Diagnostics(benchmark::State& state) {
  const TrajectoryBatch& b = thesis_sized_batch();
  for (auto _ : state) {
    const auto d = is::step_diagnostics(b);
    benchmark::DoNotOptimize(d.survival.data());
  }
}

void BM_BootstrapTpdwis(benchmark::State& state) {
  const TrajectoryBatch& b = thesis_sized_batch();
  RowSet all(480);
  for (int i = 0; i < 480; ++i) all[static_cast<std::size_t>(i)] = i;
  const std::vector<RowSet> groups = {all};
  BootstrapOptions o;
  o.n_resamples = static_cast<int>(state.range(0));
  for (auto _ : state) {
    const auto r = bootstrap_over_starts(
        groups, [&](const RowSet& rows) -> std::optional<double> { return is::tpdwis(b.subset(rows)).value; }, o);
    benchmark::DoNotOptimize(r.ci_low);
  }
}

}  // namespace

#define F1OPE_BENCH(name, m, v) BENCHMARK_CAPTURE(BM_Estimator, name, m, v)->Unit(benchmark::kMicrosecond)
F1OPE_BENCH(is, is::Method::kIs, is::Variant::kEquations);
F1OPE_BENCH(pdis, is::Method::kPdis, is::Variant::kEquations);
F1OPE_BENCH(wis, is::Method::kWis, is::Variant::kEquations);
F1OPE_BENCH(phwis, is::Method::kPhwis, is::Variant::kEquations);
F1OPE_BENCH(phwis_thesis_code, is::Method::kPhwis, is::Variant::kThesisCode);
F1OPE_BENCH(hphwis, is::Method::kHphwis, is::Variant::kEquations);
F1OPE_BENCH(hphwis_thesis_code, is::Method::kHphwis, is::Variant::kThesisCode);
F1OPE_BENCH(pdwis_c, is::Method::kPdwisC, is::Variant::kEquations);
F1OPE_BENCH(pdwis_mean, is::Method::kPdwisMean, is::Variant::kEquations);
F1OPE_BENCH(pdwis_zero, is::Method::kPdwisZero, is::Variant::kEquations);
F1OPE_BENCH(tpdwis, is::Method::kTpdwis, is::Variant::kEquations);
F1OPE_BENCH(tpdwis_thesis_code, is::Method::kTpdwis, is::Variant::kThesisCode);
BENCHMARK(BM_ReferenceExpSweep)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_Diagnostics)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_BootstrapTpdwis)->Arg(200)->Unit(benchmark::kMillisecond);

BENCHMARK_MAIN();
