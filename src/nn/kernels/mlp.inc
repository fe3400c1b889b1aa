// forward / backward / soft_update_range of one instruction-set variant (included by
// kernels/variant_*.cpp; the shape checks are done by the dispatching entry points in mlp.cpp).
namespace f1ope::nn::F1OPE_NN_ISA_NS {

#ifdef F1OPE_NN_FAST_GEMM
namespace {
constexpr int kActPad = 16;  // extra rows of the hidden activation matrices (see forward)
}  // namespace
#endif

const MatrixXf& forward(const Mlp& net, const Eigen::Ref<const MatrixXf>& X, MlpWorkspace& ws) {
  const int L = net.num_layers();
  ws.act.resize(static_cast<size_t>(L + 1));
  ws.act[0] = X;
  for (int l = 0; l < L; ++l) {
    MatrixXf& z = ws.act[static_cast<size_t>(l + 1)];
#ifdef F1OPE_NN_FAST_GEMM
    // Z = W x + b, fused with the ReLU of hidden layers. Hidden activations are the top rows of
    // a matrix with a padded leading dimension (kActPad): a stride of 256 floats would map an
    // operand panel to a few L1 sets.
    const int out = net.shape().layer_out(l);
    z.resize(l + 1 < L ? out + kActPad : out, X.cols());
    const MatrixXf& x = ws.act[static_cast<size_t>(l)];
    const auto w = net.weight(l);
    detail::gemm(out, static_cast<int>(x.cols()), static_cast<int>(w.cols()), w.data(), w.rows(), x.data(), 1,
                 x.rows(), z.data(), z.rows(),
                 l + 1 < L ? detail::GemmEpilogue::kBiasRelu : detail::GemmEpilogue::kBias, net.bias(l).data());
#else
    z.resize(net.shape().layer_out(l), X.cols());
    z.noalias() = net.weight(l) * ws.act[static_cast<size_t>(l)];
    const auto b = net.bias(l);
    if (l + 1 < L)
      z = (z.colwise() + b).cwiseMax(0.0f);  // hidden layer: ReLU(W x + b)
    else
      z.colwise() += b;  // output layer: identity
#endif
  }
  return ws.act.back();
}

namespace {

#ifdef F1OPE_NN_FAST_GEMM
// W^T of layer l into `out` ((in + 16) x out).
void transpose_weight(const Mlp& net, int l, MatrixXf& out) {
  // Padded leading dimension: a power-of-two stride would alias in L1 (4K aliasing in the
  // transpose, set conflicts in the GEMM's A panel); measured 2.4x faster transpose.
  const auto w = net.weight(l);
  const auto in = static_cast<int>(w.cols()), o = static_cast<int>(w.rows());
  out.resize(in + 16, o);
  detail::transpose(o, in, w.data(), out.data(), out.rows());
}
#endif


}  // namespace

void backward(const Mlp& net, const Eigen::Ref<const MatrixXf>& d_output, MlpWorkspace& ws,
              Eigen::Ref<VectorXf> grad, bool accumulate, bool want_input_grad) {
  const int L = net.num_layers();
  const Eigen::Index n = ws.act[0].cols();  // shapes checked by nn::backward
#ifdef F1OPE_NN_FAST_GEMM
  // dZ of the current layer: d_output itself for the top layer (no copy), then ws.delta.
  const float* dz = d_output.data();
  Eigen::Index ldz = d_output.outerStride();
  for (int l = L - 1; l >= 0; --l) {
    const ParamSlot& sw = net.slots()[static_cast<size_t>(2 * l)];
    const ParamSlot& sb = net.slots()[static_cast<size_t>(2 * l + 1)];
    const MatrixXf& x = ws.act[static_cast<size_t>(l)];  // x.rows() >= in: padded below the top
    const int out = sw.rows, in = sw.cols, nn = static_cast<int>(n);
    // dL/dW = dZ x^T (B(k, j) = x(j, k)), dL/db = sum over the batch of dZ (in column order).
    detail::gemm(out, in, nn, dz, ldz, x.data(), x.rows(), 1, grad.data() + sw.offset, out,
                 accumulate ? detail::GemmEpilogue::kAccumulate : detail::GemmEpilogue::kStore);
    Eigen::Map<VectorXf> gb(grad.data() + sb.offset, sb.rows);
    if (!accumulate) gb.setZero();
    for (int j = 0; j < nn; ++j) gb += Eigen::Map<const VectorXf>(dz + j * ldz, out);
    if (l == 0 && !want_input_grad) break;
    // dL/dx = W^T dZ; below a hidden layer also through its ReLU (x > 0 <=> pre-activation > 0).
    transpose_weight(net, l, ws.weight_t);
    MatrixXf& dst = l > 0 ? ws.delta_prev : ws.input_grad;
    dst.resize(x.rows(), n);  // the ReLU mask x and dst share a leading dimension
    detail::gemm(in, nn, out, ws.weight_t.data(), ws.weight_t.rows(), dz, 1, ldz, dst.data(), dst.rows(),
                 l > 0 ? detail::GemmEpilogue::kReluMask : detail::GemmEpilogue::kStore, x.data());
    if (l > 0) {
      ws.delta.swap(ws.delta_prev);
      dz = ws.delta.data();
      ldz = ws.delta.rows();
    }
  }
#else
  ws.delta = d_output;
  for (int l = L - 1; l >= 0; --l) {
    const ParamSlot& sw = net.slots()[static_cast<size_t>(2 * l)];
    const ParamSlot& sb = net.slots()[static_cast<size_t>(2 * l + 1)];
    Eigen::Map<MatrixXf> gw(grad.data() + sw.offset, sw.rows, sw.cols);
    Eigen::Map<VectorXf> gb(grad.data() + sb.offset, sb.rows);
    const MatrixXf& x = ws.act[static_cast<size_t>(l)];
    // dL/dW = delta x^T, dL/db = sum over the batch of delta.
    if (accumulate) {
      gw.noalias() += ws.delta * x.transpose();
      gb += ws.delta.rowwise().sum();
    } else {
      gw.noalias() = ws.delta * x.transpose();
      gb = ws.delta.rowwise().sum();
    }
    if (l > 0) {
      // dL/dx = W^T delta, then through the ReLU of layer l-1 (x > 0 <=> pre-activation > 0).
      ws.delta_prev.resize(x.rows(), n);
      ws.delta_prev.noalias() = net.weight(l).transpose() * ws.delta;
      ws.delta_prev = (x.array() > 0.0f).select(ws.delta_prev, 0.0f);
      ws.delta.swap(ws.delta_prev);
    } else if (want_input_grad) {
      ws.input_grad.resize(x.rows(), n);
      ws.input_grad.noalias() = net.weight(0).transpose() * ws.delta;
    }
  }
#endif
}

void soft_update_range(Mlp& target, const Mlp& source, float tau, Eigen::Index offset, Eigen::Index len) {
  // theta' <- tau theta + (1 - tau) theta'
#ifdef F1OPE_NN_FAST_GEMM
  // One arithmetic sequence for every entry (full vectors and the masked tail): results
  // independent of the range split.
  using Simd = detail::Simd;
  float* t = target.mutable_params().data() + offset;
  const float* src = source.params().data() + offset;
  const Simd::V a = Simd::broadcast(tau), b = Simd::broadcast(1.0f - tau);
  auto lanes = [&](Simd::V x, Simd::V y) { return Simd::add(Simd::mul(a, x), Simd::mul(b, y)); };
  Eigen::Index i = 0;
  for (; i + Simd::kWidth <= len; i += Simd::kWidth) Simd::store(t + i, lanes(Simd::load(src + i), Simd::load(t + i)));
  if (i < len) {
    const Simd::Mask k = Simd::mask(static_cast<int>(len - i));
    Simd::store(t + i, lanes(Simd::load(src + i, k), Simd::load(t + i, k)), k);
  }
#else
  auto t = target.mutable_params().segment(offset, len);
  t = tau * source.params().segment(offset, len) + (1.0f - tau) * t;
#endif
}


}  // namespace f1ope::nn::F1OPE_NN_ISA_NS
