// nn training speed: forward + Gaussian-NLL loss + backward + Adam steps per second for the
// dynamics MLP of thesis_code_differences.md §7.3 (9 -> 4 x 256 -> 14, batch 256), and the achieved FLOP
// rate as a fraction of plain Eigen GEMMs of exactly the same shapes measured in the same run.
//
// FLOPs per step (2 m n k per GEMM): forward 5 GEMMs (W x), backward 5 weight-gradient GEMMs
// (delta x^T) and 4 input-gradient GEMMs (W^T delta; none below the first layer).
// Anchors (issue 6): Eigen sgemm ~250 GFLOP/s on 256 x 263 x 256 at 2 threads; PyTorch CPU
// trains this MLP at 348 steps/s; target >= 700 steps/s at 2 threads.
// Counters of BM_DynamicsTrainStep: steps/s (wall), frac_of_gemm (FLOP rate / plain Eigen GEMMs
// of the same shapes, BM_GemmSameShapes; > 1 because the step uses f1ope's own kernels),
// frac_of_kernels (/ those kernels alone, BM_KernelSameShapes), cpu_ms/thread (CPU time per step
// and thread, including OpenMP spin-waiting; on a loaded machine run with OMP_WAIT_POLICY=passive).
#include <benchmark/benchmark.h>

#include <Eigen/Core>

#include <omp.h>

#include <chrono>
#include <ctime>
#include <map>
#include <vector>

#include "f1ope/core/rng.hpp"
#include "f1ope/nn/adam.hpp"
#include "f1ope/nn/denormals.hpp"
#include "nn/detail/gemm.hpp"
#include "f1ope/nn/loss.hpp"
#include "f1ope/nn/mlp.hpp"
#include "f1ope/nn/parallel.hpp"

namespace {

using f1ope::nn::MatrixXf;
using f1ope::nn::MlpShape;

const MlpShape kShape{9, {256, 256, 256, 256}, 14};
constexpr int kBatch = 256;
constexpr int kChunkCols = 128;

double flops_per_step(const MlpShape& s, int batch) {
  double f = 0.0;
  for (int l = 0; l < s.num_layers(); ++l) {
    const double mnk = 2.0 * s.layer_out(l) * s.layer_in(l) * batch;
    f += mnk;             // forward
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

// Same-shape GEMM rate of this run per thread count (set by BM_GemmSameShapes, which runs first).
std::map<int, double> g_gemm_gflops;
// Same for f1ope's own GEMM kernels (BM_KernelSameShapes).
std::map<int, double> g_kernel_gflops;
using Clock = std::chrono::steady_clock;

double process_cpu_seconds() {
  timespec t{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
  return static_cast<double>(t.tv_sec) + 1e-9 * static_cast<double>(t.tv_nsec);
}

// Only the GEMMs of a training step, same shapes, same batch split over threads, single-threaded
// Eigen products inside: the ceiling the full step can approach.
void BM_GemmSameShapes(benchmark::State& state) {
  const int nt = static_cast<int>(state.range(0));
  omp_set_num_threads(nt);
  Eigen::setNbThreads(1);
  const int L = kShape.num_layers();
  std::vector<MatrixXf> W, X, D;
  for (int l = 0; l < L; ++l) W.push_back(random_matrix(kShape.layer_out(l), kShape.layer_in(l), 10 + l));
  const int nc = kBatch / kChunkCols;
  std::vector<std::vector<MatrixXf>> act(nc), dz(nc), dw(nc), dx(nc);
  for (int c = 0; c < nc; ++c)
    for (int l = 0; l < L; ++l) {
      act[c].push_back(random_matrix(kShape.layer_in(l), kChunkCols, 100 + l));
      dz[c].push_back(random_matrix(kShape.layer_out(l), kChunkCols, 200 + l));
      dw[c].push_back(MatrixXf(kShape.layer_out(l), kShape.layer_in(l)));
      dx[c].push_back(MatrixXf(kShape.layer_in(l), kChunkCols));
    }
  const auto t0 = Clock::now();
  for (auto _ : state) {
#pragma omp parallel for num_threads(nt) schedule(static)
    for (int c = 0; c < nc; ++c) {
      f1ope::nn::ScopedFlushDenormals ftz;
      MatrixXf out;
      for (int l = 0; l < L; ++l) {
        out.resize(kShape.layer_out(l), kChunkCols);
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
  const double f = flops_per_step(kShape, kBatch);
  state.counters["GFLOP/s"] = benchmark::Counter(f * 1e-9, benchmark::Counter::kIsIterationInvariantRate);
  state.counters["threads"] = nt;
  const double secs = std::chrono::duration<double>(Clock::now() - t0).count();
  g_gemm_gflops[nt] = f * 1e-9 * static_cast<double>(state.iterations()) / secs;
}

// The same GEMMs with f1ope's own kernels (nn/detail/gemm.hpp, what forward/backward use when
// AVX-512 is available): the ceiling of the training step with these kernels.
void BM_KernelSameShapes(benchmark::State& state) {
  namespace d = f1ope::nn::detail;
  const int nt = static_cast<int>(state.range(0));
  const int L = kShape.num_layers();
  std::vector<MatrixXf> W;
  for (int l = 0; l < L; ++l) W.push_back(random_matrix(kShape.layer_out(l), kShape.layer_in(l), 10 + l));
  const int nc = kBatch / kChunkCols;
  std::vector<std::vector<MatrixXf>> act(nc), dz(nc), dw(nc), dx(nc), wt(nc);
  for (int c = 0; c < nc; ++c)
    for (int l = 0; l < L; ++l) {
      act[c].push_back(random_matrix(kShape.layer_in(l), kChunkCols, 100 + l));
      dz[c].push_back(random_matrix(kShape.layer_out(l), kChunkCols, 200 + l));
      dw[c].push_back(MatrixXf(kShape.layer_out(l), kShape.layer_in(l)));
      dx[c].push_back(MatrixXf(kShape.layer_in(l), kChunkCols));
      wt[c].push_back(MatrixXf(kShape.layer_in(l) + 16, kShape.layer_out(l)));
    }
  const auto t0 = Clock::now();
  for (auto _ : state) {
#pragma omp parallel for num_threads(nt) schedule(static)
    for (int c = 0; c < nc; ++c) {
      f1ope::nn::ScopedFlushDenormals ftz;
      MatrixXf out;
      for (int l = 0; l < L; ++l) {
        out.resize(kShape.layer_out(l), kChunkCols);
        d::gemm(kShape.layer_out(l), kChunkCols, kShape.layer_in(l), W[l].data(), W[l].rows(), act[c][l].data(), 1,
                act[c][l].rows(), out.data(), out.rows(), d::GemmEpilogue::kStore);
        benchmark::DoNotOptimize(out.data());
      }
      for (int l = L - 1; l >= 0; --l) {
        const int o = kShape.layer_out(l), i = kShape.layer_in(l);
        d::gemm(o, i, kChunkCols, dz[c][l].data(), o, act[c][l].data(), i, 1, dw[c][l].data(), o,
                d::GemmEpilogue::kStore);
        if (l > 0) {  // W^T dZ, including the transpose the backward pass does
          d::transpose(o, i, W[l].data(), wt[c][l].data(), i + 16);
          d::gemm(i, kChunkCols, o, wt[c][l].data(), i + 16, dz[c][l].data(), 1, o, dx[c][l].data(), i,
                  d::GemmEpilogue::kStore);
        }
      }
      benchmark::ClobberMemory();
    }
  }
  const double f = flops_per_step(kShape, kBatch);
  state.counters["GFLOP/s"] = benchmark::Counter(f * 1e-9, benchmark::Counter::kIsIterationInvariantRate);
  state.counters["threads"] = nt;
  const double secs = std::chrono::duration<double>(Clock::now() - t0).count();
  g_kernel_gflops[nt] = f * 1e-9 * static_cast<double>(state.iterations()) / secs;
}

// Anchor: Eigen's own multithreaded sgemm on 256 x 263 x 256.
void BM_EigenSgemmAnchor(benchmark::State& state) {
  const int nt = static_cast<int>(state.range(0));
  Eigen::setNbThreads(nt);
  const MatrixXf a = random_matrix(256, 263, 1), b = random_matrix(263, 256, 2);
  MatrixXf c(256, 256);
  for (auto _ : state) {
    c.noalias() = a * b;
    benchmark::DoNotOptimize(c.data());
    benchmark::ClobberMemory();
  }
  state.counters["GFLOP/s"] =
      benchmark::Counter(2.0 * 256 * 263 * 256 * 1e-9, benchmark::Counter::kIsIterationInvariantRate);
  Eigen::setNbThreads(1);
}

// Full training step: forward, Gaussian NLL (7 means + 7 log-variances), backward, Adam
// (lr 1e-3, wd 1e-4). range(0) = threads, range(1) = untimed warm-up steps before timing (to
// show that the rate holds after denormals would have built up).
void BM_DynamicsTrainStep(benchmark::State& state) {
  const int nt = static_cast<int>(state.range(0));
  const int warmup = static_cast<int>(state.range(1));
  omp_set_num_threads(nt);  // Adam's parallel region too
  f1ope::nn::Mlp net(kShape, 7);
  f1ope::nn::AdamState adam_state(net);
  f1ope::nn::AdamOptions opt;
  opt.lr = 1e-3;
  opt.weight_decay = 1e-4;
  const f1ope::nn::Adam adam(opt);
  // A fixed data set of 16 batches; targets are a smooth nonlinear function of the inputs.
  const int nbatches = 16;
  const MatrixXf X = random_matrix(9, kBatch * nbatches, 3);
  const MatrixXf P = random_matrix(7, 9, 4) * 0.5f;
  const MatrixXf Y = (P * X).array().tanh().matrix();
  f1ope::nn::DataParallelWorkspace dp;
  dp.chunk_cols = kChunkCols;
  long long step = 0;
  double loss = 0.0;
  auto one_step = [&] {
    const int b = static_cast<int>(step % nbatches);
    const auto Xb = X.middleCols(b * kBatch, kBatch);
    const auto Yb = Y.middleCols(b * kBatch, kBatch);
    // The training loops' fused step: chunked forward/backward, reduction + Adam in one region.
    loss = f1ope::nn::train_step_parallel(
        net, Xb,
        [&](const MatrixXf& out, Eigen::Index c0, Eigen::Index n, MatrixXf& d_out) {
          return f1ope::nn::gaussian_nll_loss(out, Yb.middleCols(c0, out.cols()), d_out, n);
        },
        dp, adam, adam_state, nt);
    ++step;
  };
  for (int i = 0; i < warmup; ++i) one_step();
  const double cpu0 = process_cpu_seconds();
  const auto t0 = Clock::now();
  for (auto _ : state) one_step();
  const double secs = std::chrono::duration<double>(Clock::now() - t0).count();
  // CPU time per step and thread (includes OpenMP spin-waiting at the barriers).
  const double cpu_ms_per_thread =
      1e3 * (process_cpu_seconds() - cpu0) / static_cast<double>(state.iterations()) / nt;
  const double f = flops_per_step(kShape, kBatch);
  const double gflops = f * 1e-9 * static_cast<double>(state.iterations()) / secs;
  // frac_of_gemm: achieved FLOP rate / plain Eigen GEMMs of the same shapes (issue 6's figure;
  // above 1 when the own kernels beat Eigen); frac_of_kernels: / f1ope's kernels alone.
  if (g_gemm_gflops.count(nt)) state.counters["frac_of_gemm"] = gflops / g_gemm_gflops[nt];
  if (g_kernel_gflops.count(nt)) state.counters["frac_of_kernels"] = gflops / g_kernel_gflops[nt];
  state.counters["cpu_ms/thread"] = cpu_ms_per_thread;
  state.counters["steps/s"] = benchmark::Counter(1.0, benchmark::Counter::kIsIterationInvariantRate);
  state.counters["GFLOP/s"] = benchmark::Counter(f * 1e-9, benchmark::Counter::kIsIterationInvariantRate);
  state.counters["final_loss"] = loss;
  state.counters["threads"] = nt;
}

}  // namespace

BENCHMARK(BM_GemmSameShapes)->Arg(1)->Arg(2)->UseRealTime()->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_KernelSameShapes)->Arg(1)->Arg(2)->UseRealTime()->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_EigenSgemmAnchor)->Arg(1)->Arg(2)->UseRealTime()->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_DynamicsTrainStep)
    ->Args({1, 0})
    ->Args({2, 0})
    ->Args({2, 3000})
    ->Iterations(4000)
    ->UseRealTime()
    ->Unit(benchmark::kMicrosecond);

BENCHMARK_MAIN();
