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
#include <array>
#include <vector>

#include "f1ope/core/error.hpp"
#include "f1ope/nn/adam.hpp"
#include "f1ope/nn/denormals.hpp"
#include "f1ope/nn/cpu_dispatch.hpp"
#include "f1ope/nn/mlp.hpp"

/// Two organisations of train_step_parallel / predict_parallel, chosen at run time by the kernel
/// path (nn/cpu_dispatch.hpp): feature-parallel over the whole batch (the threads split each
/// layer's features; the AVX-512 path) or chunk-parallel (each thread runs whole chunks through the
/// network, then a fixed-order reduction fused with Adam; the AVX2 and portable paths). Both are
/// bit-identical for any thread count but differ from each other in the last bits. Feature-parallel
/// is faster with AVX-512 (measured on a 2-core Xeon VM: 637-643 vs 565-630 steps/s),
/// chunk-parallel with AVX2 (2-core EPYC Zen 3 VM, 512 KB L2 per core, dynamics MLP: 389-452 vs
/// 356-441 steps/s; see docs/nn_performance.md). Nothing here depends on the includer's compiler
/// flags.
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
  // train_step_parallel with the AVX-512 kernels (whole-batch, feature-parallel):
  std::vector<MatrixXf> weights_t;  ///< W_l^T per layer (l >= 1), padded leading dimension
  std::vector<MatrixXf> hidden;     ///< hidden[l] = output of hidden layer l, one batch panel (top rows of a padded matrix)
  std::vector<MatrixXf> dz;         ///< dLoss/dZ of layer l in dz[l % 2] (padded as hidden; the top one gathered from d_out)
  std::vector<MatrixXf> outs;       ///< network output per chunk (what the loss function sees)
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

/// A Polyak-averaged target network updated in the same pass (FQE): after the optimiser update,
/// net <- tau * trained + (1 - tau) * net, exactly as soft_update().
struct PolyakTarget {
  Mlp* net = nullptr;  ///< nullptr: no target network
  float tau = 1.0f;
};

namespace detail {
/// Features [begin, end) of a layer dimension owned by part p of P: whole 16-feature blocks
/// spread evenly (a part may be empty).
struct FeatureRange {
  int begin = 0, end = 0;
  int size() const { return end - begin; }
};
FeatureRange feature_part(int dim, int parts, int p);

/// What the optimiser pass of the fused step applies to each owned parameter range.
struct FusedUpdate {
  const AdamStepScalars* scalars = nullptr;
  AdamState* state = nullptr;
  PolyakTarget target;
};

/// Batch columns per panel of the fused step (rounded to whole chunks): the panel's activations
/// and deltas stay in the two cores' caches.
inline constexpr Eigen::Index kPanelCols = 256;

// Phases of the feature-parallel train_step_parallel (src/nn/kernels/fused.inc, dispatched to the
// selected vector kernel path; only called when train_step_is_feature_parallel()). Sizing runs
// serially before the region; the others are called by every thread p of a team of P, and the
// forward/backward ones contain the team's barriers.
void size_fused_workspace(const Mlp& net, const ChunkPlan& plan, int panel_chunks, DataParallelWorkspace& dp,
                          bool training = true);
void fused_transpose_own(const Mlp& net, DataParallelWorkspace& dp, int p, int P);
void fused_forward_hidden(const Mlp& net, const Eigen::Ref<const MatrixXf>& Xp, DataParallelWorkspace& dp, int p,
                          int P);
/// Output layer for the panel columns [col0, col0 + ncols) into `out` (leading dimension ld_out).
void fused_forward_top(const Mlp& net, const Eigen::Ref<const MatrixXf>& Xp, const DataParallelWorkspace& dp,
                       Eigen::Index col0, int ncols, float* out, Eigen::Index ld_out);
/// `last` given: the optimiser update of each own range right after its gradient is complete.
void fused_backward_panel(Mlp& net, const Eigen::Ref<const MatrixXf>& Xp, DataParallelWorkspace& dp, bool first,
                          const FusedUpdate* last, int p, int P);
/// Empty batch: zero gradient, then the update.
void fused_zero_step(Mlp& net, DataParallelWorkspace& dp, const FusedUpdate& u, int p, int P);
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

/// One network of a joint training step: the network, its workspace, its Adam state and an
/// optional Polyak target.
struct TrainSlot {
  Mlp* net = nullptr;
  DataParallelWorkspace* dp = nullptr;
  AdamState* state = nullptr;
  PolyakTarget target{};
};


namespace detail {
inline void check_train_slot(const TrainSlot& s) {
  Adam::check_layout(*s.net, *s.state);
  if (s.target.net) check_soft_update(*s.target.net, *s.net, s.target.tau);
}

/// The training step of N networks that see the same input X and one joint loss:
/// loss_fn(outs, col_begin, n, d_outs) gets the N output chunks (std::array<const MatrixXf*, N>)
/// and writes the N gradients dLoss/dOutput (std::array<MatrixXf*, N>). Each network is then
/// updated as by its own train_step_parallel. The loss is recorded in slots[0].dp->losses.
template <std::size_t N, class LossFn>
double train_step_joint(const std::array<TrainSlot, N>& slots, const Eigen::Ref<const MatrixXf>& X, LossFn& loss_fn,
                        const Adam& adam, int num_threads) {
  // Every check before any state changes (begin_step advances the Adam step count).
  for (std::size_t i = 0; i < N; ++i) {
    check_train_slot(slots[i]);
    if (slots[i].dp->chunk_cols != slots[0].dp->chunk_cols)
      F1OPE_THROW(ConfigError, "nn.E033", "train_step_parallel_pair: the workspaces split the batch into ",
                  slots[0].dp->chunk_cols, " and ", slots[i].dp->chunk_cols, " columns per chunk; they must agree");
  }
  ChunkPlan plan;
  std::array<AdamStepScalars, N> sc;
  for (std::size_t i = 0; i < N; ++i) plan = prepare_chunks(*slots[i].net, X, *slots[i].dp);
  for (std::size_t i = 0; i < N; ++i) sc[i] = adam.begin_step(slots[i].net->num_params(), *slots[i].state);
  const int nc = plan.num_chunks();
  const int nt = num_threads > 0 ? num_threads : omp_get_max_threads();
  Eigen::setNbThreads(1);
  auto chunk_loss = [&](int c, const std::array<const MatrixXf*, N>& outs) {
    std::array<MatrixXf*, N> d;
    for (std::size_t i = 0; i < N; ++i) {
      d[i] = &slots[i].dp->d_out[static_cast<size_t>(c)];
      d[i]->resize(outs[i]->rows(), outs[i]->cols());
    }
    slots[0].dp->losses[static_cast<size_t>(c)] = loss_fn(outs, plan.begin(c), plan.n, d);
  };
  if (train_step_is_feature_parallel()) {
    const int panel_chunks = static_cast<int>(std::max<Eigen::Index>(1, kPanelCols / plan.chunk_cols));
    const int npanels = (nc + panel_chunks - 1) / panel_chunks;
    std::array<FusedUpdate, N> fu;
    for (std::size_t i = 0; i < N; ++i) {
      size_fused_workspace(*slots[i].net, plan, panel_chunks, *slots[i].dp);
      fu[i] = FusedUpdate{&sc[i], slots[i].state, slots[i].target};
    }
#pragma omp parallel num_threads(nt)
    {
      ScopedFlushDenormals ftz;
      const int p = omp_get_thread_num(), P = omp_get_num_threads();
      for (const TrainSlot& s : slots) fused_transpose_own(*s.net, *s.dp, p, P);
      for (int q = 0; q < npanels; ++q) {
        const int c0 = q * panel_chunks, c1 = std::min(nc, c0 + panel_chunks);
        const Eigen::Index col0 = plan.begin(c0);
        const auto Xp = X.middleCols(col0, plan.begin(c1 - 1) + plan.size(c1 - 1) - col0);
        for (const TrainSlot& s : slots) fused_forward_hidden(*s.net, Xp, *s.dp, p, P);
#pragma omp for schedule(static) nowait
        for (int c = c0; c < c1; ++c) {
          const auto uc = static_cast<size_t>(c);
          const Eigen::Index cc = plan.begin(c) - col0;
          std::array<const MatrixXf*, N> outs;
          for (std::size_t i = 0; i < N; ++i) {
            DataParallelWorkspace& dp = *slots[i].dp;
            fused_forward_top(*slots[i].net, Xp, dp, cc, static_cast<int>(plan.size(c)), dp.outs[uc].data(),
                              slots[i].net->output_dim());
            outs[i] = &dp.outs[uc];
          }
          chunk_loss(c, outs);
          for (const TrainSlot& s : slots)
            s.dp->dz[static_cast<size_t>((s.net->num_layers() - 1) % 2)].block(0, cc, s.net->output_dim(), plan.size(c)) =
                s.dp->d_out[uc];
        }
        for (std::size_t i = 0; i < N; ++i)
          fused_backward_panel(*slots[i].net, Xp, *slots[i].dp, q == 0, q + 1 == npanels ? &fu[i] : nullptr, p, P);
      }
      if (npanels == 0)
        for (std::size_t i = 0; i < N; ++i) fused_zero_step(*slots[i].net, *slots[i].dp, fu[i], p, P);
    }
    return sum_losses(*slots[0].dp);
  }  // feature-parallel; below: chunk-parallel
#pragma omp parallel num_threads(nt)
  {
    ScopedFlushDenormals ftz;
#pragma omp for schedule(static)
    for (int c = 0; c < nc; ++c) {
      const auto uc = static_cast<size_t>(c);
      std::array<const MatrixXf*, N> outs;
      for (std::size_t i = 0; i < N; ++i)
        outs[i] = &forward(*slots[i].net, X.middleCols(plan.begin(c), plan.size(c)), slots[i].dp->ws[uc]);
      chunk_loss(c, outs);
      for (const TrainSlot& s : slots) {
        s.dp->grads[uc].resize(s.net->num_params());
        backward(*s.net, s.dp->d_out[uc], s.dp->ws[uc], s.dp->grads[uc]);
      }
    }
    for (std::size_t i = 0; i < N; ++i) {
      const TrainSlot& s = slots[i];
      float* params = s.net->mutable_params().data();
      const Eigen::Index np = s.net->num_params();
      const Eigen::Index nblocks = (np + kFusedBlock - 1) / kFusedBlock;
#pragma omp for schedule(static)
      for (Eigen::Index b = 0; b < nblocks; ++b) {
        const Eigen::Index off = b * kFusedBlock, len = std::min(kFusedBlock, np - off);
        reduce_range(*s.dp, nc, off, len);
        Adam::update_range(sc[i], params, s.dp->grad.data(), *s.state, off, len);
        if (s.target.net) soft_update_range(*s.target.net, *s.net, s.target.tau, off, len);
      }
    }
  }
  return sum_losses(*slots[0].dp);
}
}  // namespace detail

/// One complete training step in one OpenMP region: forward + loss + backward of every chunk (as
/// forward_backward_parallel), the gradient, the Adam update (adam.step) and, if given, the
/// Polyak update of `target` (soft_update(*target.net, net, target.tau)). dp.grad holds the
/// gradient afterwards. The loss function may read networks the step updates (e.g. the target
/// network of a Bellman target): all chunks finish before any parameter changes.
///
/// When train_step_is_feature_parallel() (the AVX-512 path) the step runs feature-parallel over the
/// whole batch: thread p of P owns the features
/// detail::feature_part(dim, P, p) of every layer, i.e.
/// the rows of the layer outputs it computes, the weight columns (inputs) whose gradient, Adam
/// moments and Polyak update it forms, and the matching rows of W^T, so weights, moments and
/// activations mostly stay in the thread's own cache; the threads meet at one barrier per layer
/// and direction. Every output, delta and gradient element is one fixed-order FMA chain (the
/// weight gradients over all batch columns in order), so the result is bit-identical for any
/// thread count (it differs in the last bits from forward_backward_parallel's chunk-wise sums).
/// The loss function still sees the output chunk by chunk. Otherwise the step is
/// forward_backward_parallel() followed by the reduction fused with Adam (+ Polyak).
/// Throws like the separate calls.
template <class LossFn>
double train_step_parallel(Mlp& net, const Eigen::Ref<const MatrixXf>& X, LossFn&& loss_fn, DataParallelWorkspace& dp,
                           const Adam& adam, AdamState& state, int num_threads = 0, PolyakTarget target = {}) {
  auto joint = [&](const std::array<const MatrixXf*, 1>& o, Eigen::Index c0, Eigen::Index n,
                   const std::array<MatrixXf*, 1>& d) { return loss_fn(*o[0], c0, n, *d[0]); };
  return detail::train_step_joint<1>({TrainSlot{&net, &dp, &state, target}}, X, joint, adam, num_threads);
}

/// The training step of two networks a and b that read the same input X and meet in one loss
/// (the Delta Models' A(s~, a) and B(s~, a) of Eq. 4.4): loss_fn(out_a, out_b, col_begin, n,
/// d_out_a, d_out_b) for each chunk, then both networks are updated as by train_step_parallel
/// (the same fused step, feature- or chunk-parallel as that; bit-identical for any thread count).
template <class LossFn>
double train_step_parallel_pair(Mlp& a, Mlp& b, const Eigen::Ref<const MatrixXf>& X, LossFn&& loss_fn,
                                DataParallelWorkspace& dp_a, DataParallelWorkspace& dp_b, const Adam& adam,
                                AdamState& state_a, AdamState& state_b, int num_threads = 0) {
  auto joint = [&](const std::array<const MatrixXf*, 2>& o, Eigen::Index c0, Eigen::Index n,
                   const std::array<MatrixXf*, 2>& d) { return loss_fn(*o[0], *o[1], c0, n, *d[0], *d[1]); };
  return detail::train_step_joint<2>({TrainSlot{&a, &dp_a, &state_a}, TrainSlot{&b, &dp_b, &state_b}}, X, joint,
                                     adam, num_threads);
}

/// Inference of `net` on X (`input x n`) into out (`output x n`) on `num_threads` OpenMP threads
/// (0 = omp default), organised like train_step_parallel (feature-parallel over batch panels with
/// the AVX-512 kernels, else chunk-parallel forward()). Every entry equals forward()'s bit for bit,
/// for any thread count. Used for the Bellman targets of FQE. Throws ShapeError on wrong shapes.
void predict_parallel(const Mlp& net, const Eigen::Ref<const MatrixXf>& X, Eigen::Ref<MatrixXf> out,
                      DataParallelWorkspace& dp, int num_threads = 0);

}  // namespace f1ope::nn
