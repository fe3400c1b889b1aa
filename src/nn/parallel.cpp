// The compiled parts of nn/parallel.hpp: predict_parallel and the entry points of the
// feature-parallel phases, which run on the selected kernel path (kernels/kernels.hpp).
#include "f1ope/nn/parallel.hpp"

#include "nn/kernels/kernels.hpp"

namespace f1ope::nn {

namespace detail {

FeatureRange feature_part(int dim, int parts, int p) {
  // Whole 16-feature blocks (one AVX-512 vector), spread evenly over the parts.
  const long long blocks = (dim + 15) / 16;
  const int b = static_cast<int>(16 * (blocks * p / parts));
  const int e = static_cast<int>(16 * (blocks * (p + 1) / parts));
  return {std::min(b, dim), std::min(e, dim)};
}

void size_fused_workspace(const Mlp& net, const ChunkPlan& plan, int panel_chunks, DataParallelWorkspace& dp,
                          bool training) {
  kernels().size_fused_workspace(net, plan, panel_chunks, dp, training);
}
void fused_transpose_own(const Mlp& net, DataParallelWorkspace& dp, int p, int P) {
  kernels().fused_transpose_own(net, dp, p, P);
}
void fused_forward_hidden(const Mlp& net, const Eigen::Ref<const MatrixXf>& Xp, DataParallelWorkspace& dp, int p,
                          int P) {
  kernels().fused_forward_hidden(net, Xp, dp, p, P);
}
void fused_forward_top(const Mlp& net, const Eigen::Ref<const MatrixXf>& Xp, const DataParallelWorkspace& dp,
                       Eigen::Index col0, int ncols, float* out, Eigen::Index ld_out) {
  kernels().fused_forward_top(net, Xp, dp, col0, ncols, out, ld_out);
}
void fused_backward_panel(Mlp& net, const Eigen::Ref<const MatrixXf>& Xp, DataParallelWorkspace& dp, bool first,
                          const FusedUpdate* last, int p, int P) {
  kernels().fused_backward_panel(net, Xp, dp, first, last, p, P);
}
void fused_zero_step(Mlp& net, DataParallelWorkspace& dp, const FusedUpdate& u, int p, int P) {
  kernels().fused_zero_step(net, dp, u, p, P);
}

}  // namespace detail

void predict_parallel(const Mlp& net, const Eigen::Ref<const MatrixXf>& X, Eigen::Ref<MatrixXf> out,
                      DataParallelWorkspace& dp, int num_threads) {

  const ChunkPlan plan = detail::prepare_chunks(net, X, dp);
  if (out.rows() != net.output_dim() || out.cols() != X.cols())
    F1OPE_THROW(ShapeError, "nn.E032", "predict_parallel: out is ", out.rows(), "x", out.cols(), ", expected ",
                net.output_dim(), "x", X.cols());
  const int nc = plan.num_chunks();
  const int nt = num_threads > 0 ? num_threads : omp_get_max_threads();
  Eigen::setNbThreads(1);
  if (train_step_is_feature_parallel()) {
    const int panel_chunks = static_cast<int>(std::max<Eigen::Index>(1, detail::kPanelCols / plan.chunk_cols));
    const int npanels = (nc + panel_chunks - 1) / panel_chunks;
    detail::size_fused_workspace(net, plan, panel_chunks, dp, false);
#pragma omp parallel num_threads(nt)
    {
      ScopedFlushDenormals ftz;
      const int p = omp_get_thread_num(), P = omp_get_num_threads();
      for (int q = 0; q < npanels; ++q) {
        const int c0 = q * panel_chunks, c1 = std::min(nc, c0 + panel_chunks);
        const Eigen::Index col0 = plan.begin(c0);
        const auto Xp = X.middleCols(col0, plan.begin(c1 - 1) + plan.size(c1 - 1) - col0);
        detail::fused_forward_hidden(net, Xp, dp, p, P);
#pragma omp for schedule(static)
        for (int c = c0; c < c1; ++c)
          detail::fused_forward_top(net, Xp, dp, plan.begin(c) - col0, static_cast<int>(plan.size(c)),
                                    out.data() + plan.begin(c) * out.outerStride(), out.outerStride());
      }
    }
    return;
  }  // feature-parallel; below: chunk-parallel
#pragma omp parallel for num_threads(nt) schedule(static)
  for (int c = 0; c < nc; ++c) {
    ScopedFlushDenormals ftz;
    out.middleCols(plan.begin(c), plan.size(c)) = forward(net, X.middleCols(plan.begin(c), plan.size(c)),
                                                          dp.ws[static_cast<size_t>(c)]);
  }
}

}  // namespace f1ope::nn
