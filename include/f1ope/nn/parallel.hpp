// Data-parallel forward/backward of one MLP over a mini-batch. Eigen's own multithreaded GEMM is
// slower than single-threaded on these small shapes (2.7x on the K = 11 first layer), so the
// batch is split into column chunks instead, each chunk run single-threaded by one OpenMP thread
// with its own workspace and gradient buffer. The chunking depends only on the batch size (never
// on the thread count) and chunk gradients are summed in chunk order, so the result is
// bit-identical for any number of threads. FTZ/DAZ is set on every thread of the region.
#pragma once

#include <Eigen/Core>

#include <omp.h>

#include <algorithm>
#include <vector>

#include "f1ope/core/error.hpp"
#include "f1ope/nn/denormals.hpp"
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
};

/// Parameter-range granularity of the parallel gradient reduction.
inline constexpr Eigen::Index kReduceBlock = 16384;

/// Forward + loss + backward of `net` on X (`input x n`), split into chunks run in parallel on
/// `num_threads` OpenMP threads (0 = omp default). `loss_fn(out_chunk, col_begin, n, d_out_chunk)`
/// computes the chunk's share of the loss (normalised by the full batch n, see loss.hpp) and
/// writes dLoss/dOutput into d_out_chunk (`output x chunk`, a MatrixXf&). Returns the total loss;
/// dLoss/dParams is left in dp.grad.
template <class LossFn>
double forward_backward_parallel(const Mlp& net, const Eigen::Ref<const MatrixXf>& X, LossFn&& loss_fn,
                                 DataParallelWorkspace& dp, int num_threads = 0) {
  if (X.rows() != net.input_dim())
    F1OPE_THROW(ShapeError, "nn.E030", "forward_backward_parallel: input has ", X.rows(), " rows, network ",
                net.shape().to_string(), " expects ", net.input_dim());
  if (dp.chunk_cols < 1)
    F1OPE_THROW(ConfigError, "nn.E031", "DataParallelWorkspace::chunk_cols must be >= 1, got ", dp.chunk_cols);
  const ChunkPlan plan{X.cols(), dp.chunk_cols};
  const int nc = plan.num_chunks();
  dp.ws.resize(static_cast<size_t>(nc));
  dp.grads.resize(static_cast<size_t>(nc));
  dp.d_out.resize(static_cast<size_t>(nc));
  dp.losses.assign(static_cast<size_t>(nc), 0.0);
  const Eigen::Index np = net.num_params();
  dp.grad.resize(np);
  const int nt = num_threads > 0 ? num_threads : omp_get_max_threads();
  const Eigen::Index nblocks = (np + kReduceBlock - 1) / kReduceBlock;
  Eigen::setNbThreads(1);  // never nest Eigen's GEMM threads inside ours
#pragma omp parallel num_threads(nt)
  {
    ScopedFlushDenormals ftz;
#pragma omp for schedule(static)
    for (int c = 0; c < nc; ++c) {
      const auto uc = static_cast<size_t>(c);
      const MatrixXf& out = forward(net, X.middleCols(plan.begin(c), plan.size(c)), dp.ws[uc]);
      dp.d_out[uc].resize(out.rows(), out.cols());
      dp.losses[uc] = loss_fn(out, plan.begin(c), plan.n, dp.d_out[uc]);
      dp.grads[uc].resize(np);
      backward(net, dp.d_out[uc], dp.ws[uc], dp.grads[uc]);
    }
    // Fixed-order reduction (chunk 0 + chunk 1 + ...), parallel over parameter blocks.
#pragma omp for schedule(static)
    for (Eigen::Index b = 0; b < nblocks; ++b) {
      const Eigen::Index off = b * kReduceBlock, len = std::min(kReduceBlock, np - off);
      auto g = dp.grad.segment(off, len);
      if (nc == 0) {
        g.setZero();
        continue;
      }
      g = dp.grads[0].segment(off, len);
      for (int c = 1; c < nc; ++c) g += dp.grads[static_cast<size_t>(c)].segment(off, len);
    }
  }
  double loss = 0.0;
  for (double l : dp.losses) loss += l;
  return loss;
}

}  // namespace f1ope::nn
