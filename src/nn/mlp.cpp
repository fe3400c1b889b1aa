#include "f1ope/nn/mlp.hpp"

#include <Eigen/QR>

#include <algorithm>
#include <cmath>
#include <sstream>

#include "f1ope/core/error.hpp"
#include "f1ope/nn/detail/gemm.hpp"
#include "f1ope/nn/detail/simd.hpp"

namespace f1ope::nn {

Eigen::Index MlpShape::num_params() const {
  Eigen::Index n = 0;
  for (int l = 0; l < num_layers(); ++l)
    n += static_cast<Eigen::Index>(layer_out(l)) * (layer_in(l) + 1);
  return n;
}

std::string MlpShape::to_string() const {
  std::ostringstream os;
  os << input;
  for (int h : hidden) os << '-' << h;
  os << '-' << output;
  return os.str();
}

Mlp::Mlp(MlpShape shape) : shape_(std::move(shape)) {
  if (shape_.input < 1 || shape_.output < 1)
    F1OPE_THROW(ConfigError, "nn.E001", "MlpShape ", shape_.to_string(), ": input and output sizes must be >= 1");
  for (int h : shape_.hidden)
    if (h < 1) F1OPE_THROW(ConfigError, "nn.E001", "MlpShape ", shape_.to_string(), ": hidden sizes must be >= 1");
  Eigen::Index off = 0;
  for (int l = 0; l < shape_.num_layers(); ++l) {
    const int out = shape_.layer_out(l), in = shape_.layer_in(l);
    slots_.push_back({off, out, in});
    off += static_cast<Eigen::Index>(out) * in;
    slots_.push_back({off, out, 1});
    off += out;
  }
  params_ = VectorXf::Zero(off);
}

Mlp::Mlp(MlpShape shape, std::uint64_t seed, InitScheme scheme) : Mlp(std::move(shape)) {
  Rng rng(seed);
  init(rng, scheme);
}

namespace {
// torch.nn.init.orthogonal_ (Saxe et al. 2014, arXiv:1312.6120): QR of a Gaussian matrix, with
// the signs of R's diagonal folded into Q so the result is uniform on the orthogonal group.
void orthogonal_fill(Eigen::Map<MatrixXf> w, Rng& rng) {
  const Eigen::Index rows = w.rows(), cols = w.cols();
  const bool transpose = rows < cols;
  const Eigen::Index m = transpose ? cols : rows, n = transpose ? rows : cols;
  Eigen::MatrixXd a(m, n);
  for (Eigen::Index j = 0; j < n; ++j)
    for (Eigen::Index i = 0; i < m; ++i) a(i, j) = rng.normal();
  Eigen::HouseholderQR<Eigen::MatrixXd> qr(a);
  Eigen::MatrixXd q = qr.householderQ() * Eigen::MatrixXd::Identity(m, n);
  const Eigen::MatrixXd& r = qr.matrixQR();
  for (Eigen::Index j = 0; j < n; ++j)
    if (r(j, j) < 0) q.col(j) = -q.col(j);
  if (transpose)
    w = q.transpose().cast<float>();
  else
    w = q.cast<float>();
}
}  // namespace

void Mlp::init(Rng& rng, InitScheme scheme) {
  for (int l = 0; l < num_layers(); ++l) {
    const double bound = 1.0 / std::sqrt(static_cast<double>(shape_.layer_in(l)));
    auto w = mutable_weight(l);
    if (scheme == InitScheme::kOrthogonal) {
      orthogonal_fill(w, rng);
    } else {
      for (Eigen::Index j = 0; j < w.cols(); ++j)
        for (Eigen::Index i = 0; i < w.rows(); ++i) w(i, j) = static_cast<float>(rng.uniform(-bound, bound));
    }
    auto b = mutable_bias(l);
    for (Eigen::Index i = 0; i < b.size(); ++i) b(i) = static_cast<float>(rng.uniform(-bound, bound));
  }
}

Eigen::Map<const MatrixXf> Mlp::weight(int l) const {
  const ParamSlot& s = slots_[static_cast<size_t>(2 * l)];
  return Eigen::Map<const MatrixXf>(params_.data() + s.offset, s.rows, s.cols);
}
Eigen::Map<MatrixXf> Mlp::mutable_weight(int l) {
  const ParamSlot& s = slots_[static_cast<size_t>(2 * l)];
  return Eigen::Map<MatrixXf>(params_.data() + s.offset, s.rows, s.cols);
}
Eigen::Map<const VectorXf> Mlp::bias(int l) const {
  const ParamSlot& s = slots_[static_cast<size_t>(2 * l + 1)];
  return Eigen::Map<const VectorXf>(params_.data() + s.offset, s.rows);
}
Eigen::Map<VectorXf> Mlp::mutable_bias(int l) {
  const ParamSlot& s = slots_[static_cast<size_t>(2 * l + 1)];
  return Eigen::Map<VectorXf>(params_.data() + s.offset, s.rows);
}

#ifdef F1OPE_NN_FAST_GEMM
namespace {
constexpr int kActPad = 16;  // extra rows of the hidden activation matrices (see forward)
}  // namespace
#endif

const MatrixXf& forward(const Mlp& net, const Eigen::Ref<const MatrixXf>& X, MlpWorkspace& ws) {
  if (X.rows() != net.input_dim())
    F1OPE_THROW(ShapeError, "nn.E004", "forward: input has ", X.rows(), " rows, network ",
                net.shape().to_string(), " expects ", net.input_dim());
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

/// Shape checks of backward: ws holds a forward pass of net and d_output matches its output.
/// Returns the batch size.
Eigen::Index check_backward_inputs(const Mlp& net, const Eigen::Ref<const MatrixXf>& d_output,
                                   const MlpWorkspace& ws) {
  const int L = net.num_layers();
  if (ws.act.size() != static_cast<size_t>(L + 1) || ws.act[0].rows() != net.input_dim())
    F1OPE_THROW(ShapeError, "nn.E005", "backward: workspace does not hold a forward pass of network ",
                net.shape().to_string());
  const Eigen::Index n = ws.act[0].cols();
  if (d_output.rows() != net.output_dim() || d_output.cols() != n)
    F1OPE_THROW(ShapeError, "nn.E006", "backward: d_output is ", d_output.rows(), "x", d_output.cols(),
                ", expected ", net.output_dim(), "x", n);
  return n;
}

}  // namespace

void backward(const Mlp& net, const Eigen::Ref<const MatrixXf>& d_output, MlpWorkspace& ws,
              Eigen::Ref<VectorXf> grad, bool accumulate, bool want_input_grad) {
  const int L = net.num_layers();
  const Eigen::Index n = check_backward_inputs(net, d_output, ws);
  if (grad.size() != net.num_params())
    F1OPE_THROW(ShapeError, "nn.E007", "backward: grad has ", grad.size(), " entries, network ",
                net.shape().to_string(), " has ", net.num_params(), " parameters");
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


void predict(const Mlp& net, const Eigen::Ref<const MatrixXf>& X, MlpWorkspace& ws, Eigen::Ref<MatrixXf> out) {
  const MatrixXf& y = forward(net, X, ws);
  if (out.rows() != y.rows() || out.cols() != y.cols())
    F1OPE_THROW(ShapeError, "nn.E008", "predict: out is ", out.rows(), "x", out.cols(), ", expected ", y.rows(),
                "x", y.cols());
  out = y;
}

void check_soft_update(const Mlp& target, const Mlp& source, float tau) {
  if (target.shape() != source.shape())
    F1OPE_THROW(ShapeError, "nn.E002", "soft_update: target ", target.shape().to_string(), " vs source ",
                source.shape().to_string());
  if (!(tau >= 0.0f && tau <= 1.0f))
    F1OPE_THROW(ConfigError, "nn.E003", "soft_update: tau must be in [0, 1], got ", tau);
}

void soft_update(Mlp& target, const Mlp& source, float tau) {
  check_soft_update(target, source, tau);
  // Same 4096-entry ranges as the fused step (train_step_parallel), so both give identical bits.
  constexpr Eigen::Index kBlock = 4096;
  const Eigen::Index n = target.num_params();
  for (Eigen::Index off = 0; off < n; off += kBlock) soft_update_range(target, source, tau, off, std::min(kBlock, n - off));
}

void soft_update_range(Mlp& target, const Mlp& source, float tau, Eigen::Index offset, Eigen::Index len) {
  // theta' <- tau theta + (1 - tau) theta'
#ifdef F1OPE_NN_FAST_GEMM
  // One arithmetic sequence for every entry (full vectors and the masked tail): results
  // independent of the range split.
  using detail::Simd;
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

}  // namespace f1ope::nn
