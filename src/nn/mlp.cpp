#include "f1ope/nn/mlp.hpp"

#include <Eigen/QR>

#include <algorithm>
#include <cmath>
#include <sstream>

#include "f1ope/core/error.hpp"
#include "nn/kernels/kernels.hpp"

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


const MatrixXf& forward(const Mlp& net, const Eigen::Ref<const MatrixXf>& X, MlpWorkspace& ws) {
  if (X.rows() != net.input_dim())
    F1OPE_THROW(ShapeError, "nn.E004", "forward: input has ", X.rows(), " rows, network ",
                net.shape().to_string(), " expects ", net.input_dim());
  return detail::kernels().forward(net, X, ws);
}

namespace {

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
  check_backward_inputs(net, d_output, ws);
  if (grad.size() != net.num_params())
    F1OPE_THROW(ShapeError, "nn.E007", "backward: grad has ", grad.size(), " entries, network ",
                net.shape().to_string(), " has ", net.num_params(), " parameters");
  detail::kernels().backward(net, d_output, ws, grad, accumulate, want_input_grad);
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
  detail::kernels().soft_update_range(target, source, tau, offset, len);
}

}  // namespace f1ope::nn
