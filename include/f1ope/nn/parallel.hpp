// Data-parallel forward/backward of one MLP over a mini-batch. Eigen's own multithreaded GEMM is
// slower than single-threaded on these small shapes (2.7x on the K = 11 first layer), so the
// batch is split into column chunks instead, each chunk run single-threaded by one OpenMP thread
// with its own workspace and gradient buffer. The chunking depends only on the batch size (never
// on the thread count) and chunk gradients are summed in chunk order, so the result is
// bit-identical for any number of threads. FTZ/DAZ is set on every thread of the region.
// train_step_parallel() is the whole training step (gradient + Adam + optional Polyak target) in
// one region; the training loops (dynamics models, FQE) use it.
#pragma once

#include <Eigen/Core>

#include <omp.h>

#include <algorithm>
#include <vector>

#include "f1ope/core/error.hpp"
#include "f1ope/nn/adam.hpp"
#include "f1ope/nn/denormals.hpp"
#include "f1ope/nn/detail/gemm.hpp"
#include "f1ope/nn/mlp.hpp"

namespace f1ope::nn {

/// Fixed partition of `n` batch columns into chunks of `chunk_cols` (the last may be shorter).
struct ChunkPlan {
  Eigen::Index n = 0;
  Eigen::Index chunk_cols = 128;
  int num_chunks() const { return n == 0 ? 0 : static_cast<int>((n + chunk_cols - 1) / chunk_cols); }
  Eigen::Index begin(int c) const { return static_cast<Eigen::Index>(c) * chunk_cols; }
  Eigen::Index size(int c) const { return std::min(chunk_cols, n - begin(c)); }
};

/// Per-chunk scratch of forward_backward_parallel(); reuse it across steps (no allocation once
/// warmed up for a batch size).
struct DataParallelWorkspace {
  Eigen::Index chunk_cols = 128;  ///< columns per chunk; part of the numerical result
  std::vector<MlpWorkspace> ws;
  std::vector<VectorXf> grads;
  std::vector<MatrixXf> d_out;
  std::vector<double> losses;
  VectorXf grad;  ///< reduced dLoss/dParams of the last call
  std::vector<MatrixXf> weights_t;  ///< train_step_parallel: W^T per layer, shared by all chunks
};

/// Parameter-range granularity of the parallel gradient reduction.
inline constexpr Eigen::Index kReduceBlock = 16384;
/// Range granularity of the fused reduce + Adam (+ Polyak) pass of train_step_parallel; the same
/// ranges as Adam::step and soft_update use, so the fused and separate paths agree bit for bit.
inline constexpr Eigen::Index kFusedBlock = 4096;

namespace detail {
// Shared by forward_backward_parallel and train_step_parallel: checks and sizes the workspace.
inline ChunkPlan prepare_chunks(const Mlp& net, const Eigen::Ref<const MatrixXf>& X, DataParallelWorkspace& dp) {
  if (X.rows() != net.input_dim())
    F1OPE_THROW(ShapeError, "nn.E030", "forward_backward_parallel: input has ", X.rows(), " rows, network ",
                net.shape().to_string(), " expects ", net.input_dim());
  if (dp.chunk_cols < 1)
    F1OPE_THROW(ConfigError, "nn.E031", "DataParallelWorkspace::chunk_cols must be >= 1, got ", dp.chunk_cols);
  const ChunkPlan plan{X.cols(), dp.chunk_cols};
  const auto nc = static_cast<size_t>(plan.num_chunks());
  dp.ws.resize(nc);
  dp.grads.resize(nc);
  dp.d_out.resize(nc);
  dp.losses.assign(nc, 0.0);
  dp.grad.resize(net.num_params());
  return plan;
}

// Forward + loss + backward of chunk c into dp.grads[c] (single-threaded products inside).
template <class LossFn>
void chunk_pass(const Mlp& net, const Eigen::Ref<const MatrixXf>& X, LossFn& loss_fn, DataParallelWorkspace& dp,
                const ChunkPlan& plan, int c) {
  const auto uc = static_cast<size_t>(c);
  const MatrixXf& out = forward(net, X.middleCols(plan.begin(c), plan.size(c)), dp.ws[uc]);
  dp.d_out[uc].resize(out.rows(), out.cols());
  dp.losses[uc] = loss_fn(out, plan.begin(c), plan.n, dp.d_out[uc]);
  dp.grads[uc].resize(net.num_params());
  backward(net, dp.d_out[uc], dp.ws[uc], dp.grads[uc]);
}

// Fixed-order reduction (chunk 0 + chunk 1 + ...) of the entries [off, off + len) into dp.grad.
inline void reduce_range(DataParallelWorkspace& dp, int nc, Eigen::Index off, Eigen::Index len) {
  auto g = dp.grad.segment(off, len);
  if (nc == 0) {
    g.setZero();
    return;
  }
  g = dp.grads[0].segment(off, len);
  for (int c = 1; c < nc; ++c) g += dp.grads[static_cast<size_t>(c)].segment(off, len);
}

inline double sum_losses(const DataParallelWorkspace& dp) {
  double loss = 0.0;
  for (double l : dp.losses) loss += l;
  return loss;
}
}  // namespace detail

/// Forward + loss + backward of `net` on X (`input x n`), split into chunks run in parallel on
/// `num_threads` OpenMP threads (0 = omp default). `loss_fn(out_chunk, col_begin, n, d_out_chunk)`
/// computes the chunk's share of the loss (normalised by the full batch n, see loss.hpp) and
/// writes dLoss/dOutput into d_out_chunk (`output x chunk`, a MatrixXf&). Returns the total loss;
/// dLoss/dParams is left in dp.grad.
template <class LossFn>
double forward_backward_parallel(const Mlp& net, const Eigen::Ref<const MatrixXf>& X, LossFn&& loss_fn,
                                 DataParallelWorkspace& dp, int num_threads = 0) {
  const ChunkPlan plan = detail::prepare_chunks(net, X, dp);
  const int nc = plan.num_chunks();
  const Eigen::Index np = net.num_params();
  const int nt = num_threads > 0 ? num_threads : omp_get_max_threads();
  const Eigen::Index nblocks = (np + kReduceBlock - 1) / kReduceBlock;
  Eigen::setNbThreads(1);  // never nest Eigen's GEMM threads inside ours
#pragma omp parallel num_threads(nt)
  {
    ScopedFlushDenormals ftz;
#pragma omp for schedule(static)
    for (int c = 0; c < nc; ++c) detail::chunk_pass(net, X, loss_fn, dp, plan, c);
#pragma omp for schedule(static)
    for (Eigen::Index b = 0; b < nblocks; ++b) {
      const Eigen::Index off = b * kReduceBlock;
      detail::reduce_range(dp, nc, off, std::min(kReduceBlock, np - off));
    }
  }
  return detail::sum_losses(dp);
}

/// A Polyak-averaged target network updated in the same pass (FQE): after the optimiser update,
/// net <- tau * trained + (1 - tau) * net, exactly as soft_update().
struct PolyakTarget {
  Mlp* net = nullptr;  ///< nullptr: no target network
  float tau = 1.0f;
};

/// One complete training step in one OpenMP region: forward + loss + backward of every chunk (as
/// forward_backward_parallel), the gradient, the Adam update (adam.step) and, if given, the
/// Polyak update of `target` (soft_update(*target.net, net, target.tau)). dp.grad holds the
/// gradient afterwards. The loss function may read networks the step updates (e.g. the target
/// network of a Bellman target): all chunks finish before any parameter changes.
///
/// With the AVX-512 kernels (F1OPE_NN_FAST_GEMM) the step is organised for two cores: the W^T of
/// every layer is formed once per step (not per chunk); chunks run forward and propagate only the
/// deltas; then the weight gradients are formed by parameter column block over the whole batch
/// (one FMA chain over all batch columns in order, so no chunk reduction pass) and each block is
/// updated by Adam/Polyak while it is hot in cache. Every gradient entry is one fixed-order sum
/// over the batch, so the result is bit-identical for any thread count and any schedule (it
/// differs in the last bits from forward_backward_parallel's chunk-wise sums). Without AVX-512 it
/// is forward_backward_parallel() followed by the reduction fused with Adam (+ Polyak).
/// Throws like the separate calls.
template <class LossFn>
double train_step_parallel(Mlp& net, const Eigen::Ref<const MatrixXf>& X, LossFn&& loss_fn, DataParallelWorkspace& dp,
                           const Adam& adam, AdamState& state, int num_threads = 0, PolyakTarget target = {}) {
  Adam::check_layout(net, state);
  if (target.net) {
    if (target.net->shape() != net.shape())
      F1OPE_THROW(ShapeError, "nn.E002", "soft_update: target ", target.net->shape().to_string(), " vs source ",
                  net.shape().to_string());
    if (!(target.tau >= 0.0f && target.tau <= 1.0f))
      F1OPE_THROW(ConfigError, "nn.E003", "soft_update: tau must be in [0, 1], got ", target.tau);
  }
  const ChunkPlan plan = detail::prepare_chunks(net, X, dp);
  const int nc = plan.num_chunks();
  const Eigen::Index np = net.num_params();
  const AdamStepScalars sc = adam.begin_step(np, state);
  const int nt = num_threads > 0 ? num_threads : omp_get_max_threads();
  float* params = net.mutable_params().data();
  auto update = [&](Eigen::Index off, Eigen::Index len) {
    Adam::update_range(sc, params, dp.grad.data(), state, off, len);
    if (target.net) soft_update_range(*target.net, net, target.tau, off, len);
  };
  Eigen::setNbThreads(1);
#ifdef F1OPE_NN_FAST_GEMM
  const int L = net.num_layers();
  dp.weights_t.resize(static_cast<size_t>(L));
  // Gradient tasks: (layer, first W column, column count), count 0 = the layer's bias.
  constexpr int kCols = 48;  // a multiple of the kernels' 12-column register block
  struct Task {
    int layer, col0, ncols;
  };
  std::vector<Task> tasks;
  for (int l = 0; l < L; ++l) {
    const int in = net.shape().layer_in(l);
    for (int j0 = 0; j0 < in; j0 += kCols) tasks.push_back({l, j0, std::min(kCols, in - j0)});
    tasks.push_back({l, 0, 0});
  }
  const int ntasks = static_cast<int>(tasks.size());
#pragma omp parallel num_threads(nt)
  {
    ScopedFlushDenormals ftz;
#pragma omp for schedule(dynamic, 1)
    for (int l = 1; l < L; ++l) transpose_weight(net, l, dp.weights_t[static_cast<size_t>(l)]);
#pragma omp for schedule(static)
    for (int c = 0; c < nc; ++c) {
      const auto uc = static_cast<size_t>(c);
      const MatrixXf& out = forward(net, X.middleCols(plan.begin(c), plan.size(c)), dp.ws[uc]);
      dp.d_out[uc].resize(out.rows(), out.cols());
      dp.losses[uc] = loss_fn(out, plan.begin(c), plan.n, dp.d_out[uc]);
      backward_deltas(net, dp.d_out[uc], dp.ws[uc], dp.weights_t);
    }
    // Any schedule gives the same bits: each task owns its parameter range.
#pragma omp for schedule(dynamic, 1)
    for (int t = 0; t < ntasks; ++t) {
      const Task& tk = tasks[static_cast<size_t>(t)];
      const int l = tk.layer;
      const ParamSlot& sw = net.slots()[static_cast<size_t>(2 * l)];
      const ParamSlot& sb = net.slots()[static_cast<size_t>(2 * l + 1)];
      const int out = sw.rows, in = sw.cols;
      auto dz = [&](int c) -> const MatrixXf& {
        return l + 1 == L ? dp.d_out[static_cast<size_t>(c)] : dp.ws[static_cast<size_t>(c)].deltas[static_cast<size_t>(l)];
      };
      if (tk.ncols > 0) {
        // dL/dW[:, j0:j0+nj] = sum over the batch of dZ x^T (chunks in order, one FMA chain).
        const Eigen::Index off = sw.offset + static_cast<Eigen::Index>(tk.col0) * out;
        const Eigen::Index len = static_cast<Eigen::Index>(tk.ncols) * out;
        float* g = dp.grad.data() + off;
        if (nc == 0) dp.grad.segment(off, len).setZero();
        for (int c = 0; c < nc; ++c) {
          const MatrixXf& x = dp.ws[static_cast<size_t>(c)].act[static_cast<size_t>(l)];
          nn::detail::gemm(out, tk.ncols, static_cast<int>(x.cols()), dz(c).data(), out, x.data() + tk.col0, in, 1, g,
                           out, c == 0 ? nn::detail::GemmEpilogue::kStore : nn::detail::GemmEpilogue::kAccumulate);
        }
        update(off, len);
      } else {
        // dL/db = sum over the batch of dZ, columns in order.
        auto gb = dp.grad.segment(sb.offset, sb.rows);
        gb.setZero();
        for (int c = 0; c < nc; ++c) {
          const MatrixXf& d = dz(c);
          for (Eigen::Index j = 0; j < d.cols(); ++j) gb += d.col(j);
        }
        update(sb.offset, sb.rows);
      }
    }
  }
#else
  const Eigen::Index nblocks = (np + kFusedBlock - 1) / kFusedBlock;
#pragma omp parallel num_threads(nt)
  {
    ScopedFlushDenormals ftz;
#pragma omp for schedule(static)
    for (int c = 0; c < nc; ++c) detail::chunk_pass(net, X, loss_fn, dp, plan, c);
#pragma omp for schedule(static)
    for (Eigen::Index b = 0; b < nblocks; ++b) {
      const Eigen::Index off = b * kFusedBlock, len = std::min(kFusedBlock, np - off);
      detail::reduce_range(dp, nc, off, len);
      update(off, len);
    }
  }
#endif
  return detail::sum_losses(dp);
}

}  // namespace f1ope::nn
