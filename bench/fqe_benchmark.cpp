// FQE training speed: full training steps per second (mini-batch gather, target-network forward,
// Bellman target / C51 projection, forward + loss + backward, AdamW, Polyak update) for FQE-L2
// and FQE-DD with the paper network (12 -> 4 x 256 -> 1 | 101, batch 256), and the achieved
// FLOP rate as a fraction of plain Eigen GEMMs of exactly the same shapes measured in the same run.
//
// FLOPs per step (2 m n k per GEMM): online network forward (5 GEMMs), weight gradients (5),
// input gradients of the layers above the first (4), target network forward (5).
// Anchors (issue 7, this kind of machine, 2 threads): PyTorch CPU FQE-DD 127 steps/s as the
// thesis wrote it, 230 lean, FQE-L2 285. Target: FQE-DD >= 400 steps/s at 2 threads.
#include <benchmark/benchmark.h>

#include <Eigen/Core>

#include <omp.h>

#include <chrono>
#include <ctime>
#include <map>
#include <vector>

#include "f1ope/core/rng.hpp"
#include "f1ope/nn/denormals.hpp"
#include "f1ope/ope/fqe/fqe.hpp"

namespace {

using f1ope::nn::MatrixXf;
using f1ope::nn::MlpShape;
using f1ope::ope::fqe::Variant;
using Clock = std::chrono::steady_clock;

double process_cpu_seconds() {
  timespec t{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
  return static_cast<double>(t.tv_sec) + 1e-9 * static_cast<double>(t.tv_nsec);
}

constexpr int kStateDim = 10, kActionDim = 2, kBatch = 256, kChunkCols = 128, kN = 20000;

MlpShape shape_of(Variant v) { return MlpShape{kStateDim + kActionDim, {256, 256, 256, 256}, v == Variant::kL2 ? 1 : 101}; }

double flops_per_step(const MlpShape& s, int batch) {
  double f = 0.0;
  for (int l = 0; l < s.num_layers(); ++l) {
    const double mnk = 2.0 * s.layer_out(l) * s.layer_in(l) * batch;
    f += 2.0 * mnk;       // online forward + target forward
    f += mnk;             // dW
    if (l > 0) f += mnk;  // dX
  }
  return f;
}

MatrixXf random_matrix(int r, int c, std::uint64_t seed) {
  f1ope::Rng rng(seed);
  MatrixXf m(r, c);
  for (int j = 0; j < c; ++j)
    for (int i = 0; i < r; ++i) m(i, j) = static_cast<float>(rng.normal());
  return m;
}

std::map<std::pair<int, int>, double> g_gemm_gflops;  // (variant, threads) -> GFLOP/s

// Only the GEMMs of a step (same shapes, same chunking, single-threaded Eigen inside).
void BM_GemmSameShapes(benchmark::State& state) {
  const Variant v = static_cast<Variant>(state.range(0));
  const int nt = static_cast<int>(state.range(1));
  const MlpShape s = shape_of(v);
  Eigen::setNbThreads(1);
  const int L = s.num_layers(), nc = kBatch / kChunkCols;
  std::vector<MatrixXf> W;
  for (int l = 0; l < L; ++l) W.push_back(random_matrix(s.layer_out(l), s.layer_in(l), 10 + l));
  std::vector<std::vector<MatrixXf>> act(nc), dz(nc), dw(nc), dx(nc);
  for (int c = 0; c < nc; ++c)
    for (int l = 0; l < L; ++l) {
      act[c].push_back(random_matrix(s.layer_in(l), kChunkCols, 100 + l));
      dz[c].push_back(random_matrix(s.layer_out(l), kChunkCols, 200 + l));
      dw[c].push_back(MatrixXf(s.layer_out(l), s.layer_in(l)));
      dx[c].push_back(MatrixXf(s.layer_in(l), kChunkCols));
    }
  const auto t0 = Clock::now();
  for (auto _ : state) {
#pragma omp parallel for num_threads(nt) schedule(static)
    for (int c = 0; c < nc; ++c) {
      f1ope::nn::ScopedFlushDenormals ftz;
      MatrixXf out;
      for (int rep = 0; rep < 2; ++rep)  // online + target forward
        for (int l = 0; l < L; ++l) {
          out.resize(s.layer_out(l), kChunkCols);
          out.noalias() = W[l] * act[c][l];
          benchmark::DoNotOptimize(out.data());
        }
      for (int l = L - 1; l >= 0; --l) {
        dw[c][l].noalias() = dz[c][l] * act[c][l].transpose();
        if (l > 0) dx[c][l].noalias() = W[l].transpose() * dz[c][l];
      }
      benchmark::ClobberMemory();
    }
  }
  const double f = flops_per_step(s, kBatch);
  const double secs = std::chrono::duration<double>(Clock::now() - t0).count();
  g_gemm_gflops[{static_cast<int>(v), nt}] = f * 1e-9 * static_cast<double>(state.iterations()) / secs;
  state.counters["GFLOP/s"] = benchmark::Counter(f * 1e-9, benchmark::Counter::kIsIterationInvariantRate);
  state.counters["threads"] = nt;
}

// Full FQE training steps on a synthetic 20 000-transition set; range(0) = variant (0 L2, 1 DD),
// range(1) = threads. The next-action sampler (re-run every epoch = 79 steps) draws Gaussians.
void BM_FqeTrainStep(benchmark::State& state) {
  const Variant v = static_cast<Variant>(state.range(0));
  const int nt = static_cast<int>(state.range(1));
  omp_set_num_threads(nt);
  f1ope::ope::fqe::TransitionSet d;
  d.states = random_matrix(kStateDim, kN, 1);
  d.next_states = random_matrix(kStateDim, kN, 2);
  d.actions = random_matrix(kActionDim, kN, 3) * 0.1f;
  d.rewards = (random_matrix(1, kN, 4).transpose().array().abs() * 0.5f).matrix();
  d.mask = Eigen::VectorXf::Ones(kN);
  for (int i = 0; i < kN; i += 250) d.mask(i) = 0.0f;
  auto sampler = [](std::uint64_t seed, Eigen::Ref<MatrixXf> out) {
    for (Eigen::Index i = 0; i < out.cols(); ++i) {
      f1ope::Rng rng(f1ope::derive_seed(seed, static_cast<std::uint64_t>(i)));
      for (Eigen::Index k = 0; k < out.rows(); ++k) out(k, i) = static_cast<float>(0.1 * rng.normal());
    }
  };
  f1ope::ope::fqe::FqeOptions o;
  o.variant = v;
  o.num_threads = nt;
  o.num_steps = 1LL << 40;
  f1ope::ope::fqe::FqeTrainer tr(d, sampler, o, 1);
  for (int i = 0; i < 20; ++i) tr.train_step();  // warm-up (allocations)
  double loss = 0.0;
  const double cpu0 = process_cpu_seconds();
  const auto t0 = Clock::now();
  for (auto _ : state) loss = tr.train_step();
  const double secs = std::chrono::duration<double>(Clock::now() - t0).count();
  // CPU time per step and thread (includes OpenMP spin-waiting at the barriers).
  state.counters["cpu_ms/thread"] = 1e3 * (process_cpu_seconds() - cpu0) / static_cast<double>(state.iterations()) / nt;
  const double f = flops_per_step(shape_of(v), kBatch);
  const double gflops = f * 1e-9 * static_cast<double>(state.iterations()) / secs;
  const auto key = std::make_pair(static_cast<int>(v), nt);
  // Achieved FLOP rate / plain Eigen GEMMs of the same shapes (above 1 when the own kernels win).
  if (g_gemm_gflops.count(key)) state.counters["frac_of_gemm"] = gflops / g_gemm_gflops[key];
  state.counters["steps/s"] = benchmark::Counter(1.0, benchmark::Counter::kIsIterationInvariantRate);
  state.counters["GFLOP/s"] = benchmark::Counter(f * 1e-9, benchmark::Counter::kIsIterationInvariantRate);
  state.counters["loss"] = loss;
  state.counters["threads"] = nt;
}

// The C51 projection alone (101 atoms x batch 256), single thread.
void BM_C51Project(benchmark::State& state) {
  const f1ope::ope::fqe::Support sup;
  MatrixXf logits = random_matrix(101, kBatch, 5), p(101, kBatch), out(101, kBatch);
  f1ope::ope::fqe::softmax_columns(logits, p);
  const Eigen::VectorXf r = (random_matrix(kBatch, 1, 6).array().abs()).matrix();
  const Eigen::VectorXf disc = Eigen::VectorXf::Constant(kBatch, 0.99f);
  for (auto _ : state) {
    f1ope::ope::fqe::c51_project(p, r, disc, sup, out);
    benchmark::DoNotOptimize(out.data());
  }
}

}  // namespace

BENCHMARK(BM_C51Project)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_GemmSameShapes)->ArgsProduct({{0, 1}, {1, 2}})->UseRealTime()->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_FqeTrainStep)
    ->ArgsProduct({{0, 1}, {1, 2}})
    ->Iterations(300)
    ->UseRealTime()
    ->Unit(benchmark::kMicrosecond);

BENCHMARK_MAIN();
