// Feature-parallel phases of train_step_parallel (parallel.hpp) of one vectorised instruction-set
// variant (included by kernels/variant_avx512.cpp and variant_avx2.cpp). Every
// phase is called by all threads of one OpenMP team; thread p of P owns the features
// feature_part(dim, P, p) of every layer: the rows of its outputs, the columns of its weights
// (inputs), their gradient and optimiser state, so most operands stay in the thread's own cache.
// The batch is processed in panels of whole chunks; every output element is one fixed-order FMA
// chain (detail::gemm; weight gradients accumulate over the panels in order), so the bits depend
// neither on P nor on the panel width.
#ifdef F1OPE_NN_FAST_GEMM

namespace f1ope::nn::F1OPE_NN_ISA_NS::detail {
using namespace ::f1ope::nn::detail;

namespace {

// Input of layer l within the panel (X's panel for l = 0, else the hidden output below) and its
// leading dimension.
const float* layer_input(const Eigen::Ref<const MatrixXf>& Xp, const DataParallelWorkspace& dp, int l,
                         Eigen::Index* ld) {
  if (l == 0) {
    *ld = Xp.outerStride();
    return Xp.data();
  }
  const MatrixXf& h = dp.hidden[static_cast<size_t>(l - 1)];
  *ld = h.rows();
  return h.data();
}

// Adam (+ Polyak) of the own parameter ranges of layer l: weight columns I, bias rows R.
void update_layer(Mlp& net, DataParallelWorkspace& dp, const FusedUpdate& u, int l, int p, int P) {
  const ParamSlot& sw = net.slots()[static_cast<size_t>(2 * l)];
  const ParamSlot& sb = net.slots()[static_cast<size_t>(2 * l + 1)];
  const FeatureRange I = feature_part(sw.cols, P, p), R = feature_part(sw.rows, P, p);
  float* params = net.mutable_params().data();
  auto update = [&](Eigen::Index off, Eigen::Index len) {
    Adam::update_range(*u.scalars, params, dp.grad.data(), *u.state, off, len);
    if (u.target.net) F1OPE_NN_ISA_NS::soft_update_range(*u.target.net, net, u.target.tau, off, len);
  };
  update(sw.offset + static_cast<Eigen::Index>(I.begin) * sw.rows, static_cast<Eigen::Index>(I.size()) * sw.rows);
  update(sb.offset + R.begin, R.size());
}

}  // namespace

void size_fused_workspace(const Mlp& net, const ChunkPlan& plan, int panel_chunks, DataParallelWorkspace& dp,
                          bool training) {
  const int L = net.num_layers();
  const Eigen::Index cols = std::min<Eigen::Index>(plan.n, panel_chunks * plan.chunk_cols);
  dp.weights_t.resize(static_cast<size_t>(L));
  dp.hidden.resize(static_cast<size_t>(L - 1));
  // One padded leading dimension for all activations and deltas (the ReLU mask of a delta is the
  // activation of the same layer): a stride of 256 floats maps an operand panel to a few L1 sets.
  int rows = 0;
  for (int l = 0; l < L; ++l) rows = std::max(rows, net.shape().layer_out(l));
  rows += 16;
  for (int l = 0; l < L; ++l) {
    const int in = net.shape().layer_in(l), out = net.shape().layer_out(l);
    if (l >= 1) dp.weights_t[static_cast<size_t>(l)].resize(in + 16, out);  // padded: no 256-float stride
    if (l + 1 < L) dp.hidden[static_cast<size_t>(l)].resize(rows, cols);
  }
  // Deltas of two adjacent layers only (layer l in dz[l % 2]): a smaller cache footprint.
  dp.dz.resize(training ? 2 : 0);
  for (MatrixXf& d : dp.dz) d.resize(rows, cols);
  if (!training) return;
  dp.outs.resize(static_cast<size_t>(plan.num_chunks()));
  for (int c = 0; c < plan.num_chunks(); ++c) {
    dp.outs[static_cast<size_t>(c)].resize(net.output_dim(), plan.size(c));
    dp.d_out[static_cast<size_t>(c)].resize(net.output_dim(), plan.size(c));
  }
}

void fused_transpose_own(const Mlp& net, DataParallelWorkspace& dp, int p, int P) {
  // Rows I of W_l^T from the own weight columns (last written by this thread). No barrier: they
  // are read only in the backward pass, after the forward barriers.
  for (int l = 1; l < net.num_layers(); ++l) {
    const FeatureRange I = feature_part(net.shape().layer_in(l), P, p);
    const int out = net.shape().layer_out(l);
    MatrixXf& wt = dp.weights_t[static_cast<size_t>(l)];
    detail::transpose(out, I.size(), net.weight(l).data() + static_cast<Eigen::Index>(I.begin) * out, wt.data() + I.begin,
              wt.rows());
  }
}

void fused_forward_hidden(const Mlp& net, const Eigen::Ref<const MatrixXf>& Xp, DataParallelWorkspace& dp, int p,
                          int P) {
  const int n = static_cast<int>(Xp.cols());
  for (int l = 0; l + 1 < net.num_layers(); ++l) {
    // Own output rows R of layer l: ReLU(W[R, :] x + b[R]).
    const int out = net.shape().layer_out(l), in = net.shape().layer_in(l);
    const FeatureRange R = feature_part(out, P, p);
    Eigen::Index ld = 0;
    const float* x = layer_input(Xp, dp, l, &ld);
    MatrixXf& h = dp.hidden[static_cast<size_t>(l)];
    detail::gemm(R.size(), n, in, net.weight(l).data() + R.begin, out, x, 1, ld, h.data() + R.begin, h.rows(),
         GemmEpilogue::kBiasRelu, net.bias(l).data() + R.begin);
#pragma omp barrier
  }
}

void fused_forward_top(const Mlp& net, const Eigen::Ref<const MatrixXf>& Xp, const DataParallelWorkspace& dp,
                       Eigen::Index col0, int ncols, float* out, Eigen::Index ld_out) {
  const int l = net.num_layers() - 1;
  const int rows = net.shape().layer_out(l), in = net.shape().layer_in(l);
  Eigen::Index ld = 0;
  const float* x = layer_input(Xp, dp, l, &ld) + col0 * ld;
  detail::gemm(rows, ncols, in, net.weight(l).data(), rows, x, 1, ld, out, ld_out, GemmEpilogue::kBias, net.bias(l).data());
}

void fused_backward_panel(Mlp& net, const Eigen::Ref<const MatrixXf>& Xp, DataParallelWorkspace& dp, bool first,
                          const FusedUpdate* last, int p, int P) {
  const int n = static_cast<int>(Xp.cols());
  const GemmEpilogue ep = first ? GemmEpilogue::kStore : GemmEpilogue::kAccumulate;
  for (int l = net.num_layers() - 1; l >= 0; --l) {
#pragma omp barrier
    // dz[l] is complete (the loss, or every thread's rows from the layer above).
    const ParamSlot& sw = net.slots()[static_cast<size_t>(2 * l)];
    const ParamSlot& sb = net.slots()[static_cast<size_t>(2 * l + 1)];
    const int out = sw.rows, in = sw.cols;
    const FeatureRange I = feature_part(in, P, p), R = feature_part(out, P, p);
    const MatrixXf& dz = dp.dz[static_cast<size_t>(l % 2)];
    if (l >= 1) {
      // Own rows of dL/dZ_{l-1} = (W_l^T dZ_l) through the ReLU of layer l-1.
      const MatrixXf& wt = dp.weights_t[static_cast<size_t>(l)];
      const MatrixXf& h = dp.hidden[static_cast<size_t>(l - 1)];
      MatrixXf& below = dp.dz[static_cast<size_t>((l - 1) % 2)];  // same leading dimension as h
      detail::gemm(I.size(), n, out, wt.data() + I.begin, wt.rows(), dz.data(), 1, dz.rows(), below.data() + I.begin,
           below.rows(), GemmEpilogue::kReluMask, h.data() + I.begin);
    }
    // Own weight columns: dL/dW[:, I] (+)= dZ x[I, :]^T, one FMA chain over the batch in order.
    Eigen::Index ld = 0;
    const float* x = layer_input(Xp, dp, l, &ld);
    detail::gemm(out, I.size(), n, dz.data(), dz.rows(), x + I.begin, ld, 1,
         dp.grad.data() + sw.offset + static_cast<Eigen::Index>(I.begin) * out, out, ep);
    // Own bias rows: dL/db[R] (+)= sum over the batch of dZ[R, :], columns in order.
    auto gb = dp.grad.segment(sb.offset + R.begin, R.size());
    if (first) gb.setZero();
    for (int j = 0; j < n; ++j) gb += dz.col(j).segment(R.begin, R.size());
    if (last) update_layer(net, dp, *last, l, p, P);  // while the gradient is hot
  }
}

void fused_zero_step(Mlp& net, DataParallelWorkspace& dp, const FusedUpdate& u, int p, int P) {
  for (int l = 0; l < net.num_layers(); ++l) {
    const ParamSlot& sw = net.slots()[static_cast<size_t>(2 * l)];
    const ParamSlot& sb = net.slots()[static_cast<size_t>(2 * l + 1)];
    const FeatureRange I = feature_part(sw.cols, P, p), R = feature_part(sw.rows, P, p);
    dp.grad.segment(sw.offset + static_cast<Eigen::Index>(I.begin) * sw.rows, static_cast<Eigen::Index>(I.size()) * sw.rows)
        .setZero();
    dp.grad.segment(sb.offset + R.begin, R.size()).setZero();
    update_layer(net, dp, u, l, p, P);
  }
}

}  // namespace f1ope::nn::F1OPE_NN_ISA_NS::detail

#endif  // F1OPE_NN_FAST_GEMM
