#include "f1ope/nn/loss.hpp"

#include <cmath>
#include <vector>

#include "f1ope/core/error.hpp"

namespace f1ope::nn {

namespace {
void check_same(const char* fn, const char* a, Eigen::Index ar, Eigen::Index ac, const char* b, Eigen::Index br,
                Eigen::Index bc) {
  if (ar != br || ac != bc)
    F1OPE_THROW(ShapeError, "nn.E020", fn, ": ", a, " is ", ar, "x", ac, " but ", b, " is ", br, "x", bc);
}
double resolve_batch(const char* fn, Eigen::Index batch_total, Eigen::Index cols) {
  const Eigen::Index n = batch_total < 0 ? cols : batch_total;
  if (n <= 0) F1OPE_THROW(ShapeError, "nn.E021", fn, ": batch_total must be > 0, got ", n);
  return static_cast<double>(n);
}
constexpr double kLog2Pi = 1.8378770664093454836;

void check_clamp(const char* fn, const LogVarClamp& clamp) {
  if (clamp.enabled && !(clamp.lo <= clamp.hi))
    F1OPE_THROW(ConfigError, "nn.E022", fn, ": LogVarClamp lo ", clamp.lo, " > hi ", clamp.hi);
}

/// One entry of Eq. 4.3: adds 0.5 [lv~ + (y - mu)^2 exp(-lv~) + log 2 pi] to *sum and writes
/// dL/dmu = (mu - y) / var / N and dL/dlv = (1 - e^2/var) / 2N (0 where the clamp is active).
inline void gaussian_nll_entry(float mu, float lv, float y, const LogVarClamp& clamp, float inv_n, double* sum,
                               float* d_mu, float* d_lv) {
  float lvc = lv;
  bool inside = true;
  if (clamp.enabled) {
    if (lv < clamp.lo) {
      lvc = clamp.lo;
      inside = false;
    } else if (lv > clamp.hi) {
      lvc = clamp.hi;
      inside = false;
    }
  }
  const float e = y - mu;
  const float prec = std::exp(-lvc);
  const float e2p = e * e * prec;
  *sum += 0.5 * (static_cast<double>(lvc) + static_cast<double>(e2p) + kLog2Pi);
  *d_mu = -e * prec * inv_n;
  *d_lv = inside ? 0.5f * (1.0f - e2p) * inv_n : 0.0f;
}
}  // namespace

double mse_loss(const Eigen::Ref<const Eigen::MatrixXf>& pred, const Eigen::Ref<const Eigen::MatrixXf>& target,
                Eigen::Ref<Eigen::MatrixXf> d_pred, Eigen::Index batch_total) {
  check_same("mse_loss", "pred", pred.rows(), pred.cols(), "target", target.rows(), target.cols());
  check_same("mse_loss", "d_pred", d_pred.rows(), d_pred.cols(), "pred", pred.rows(), pred.cols());
  const double denom = resolve_batch("mse_loss", batch_total, pred.cols()) * static_cast<double>(pred.rows());
  const float scale = static_cast<float>(2.0 / denom);
  double sum = 0.0;
  for (Eigen::Index j = 0; j < pred.cols(); ++j)
    for (Eigen::Index i = 0; i < pred.rows(); ++i) {
      const float e = pred(i, j) - target(i, j);
      sum += static_cast<double>(e) * e;
      d_pred(i, j) = scale * e;  // d/dp (p - y)^2 / D = 2 (p - y) / D
    }
  return sum / denom;
}

double l2_sum_loss(const Eigen::Ref<const Eigen::MatrixXf>& pred, const Eigen::Ref<const Eigen::MatrixXf>& target,
                   Eigen::Ref<Eigen::MatrixXf> d_pred) {
  check_same("l2_sum_loss", "pred", pred.rows(), pred.cols(), "target", target.rows(), target.cols());
  check_same("l2_sum_loss", "d_pred", d_pred.rows(), d_pred.cols(), "pred", pred.rows(), pred.cols());
  double sum = 0.0;
  for (Eigen::Index j = 0; j < pred.cols(); ++j)
    for (Eigen::Index i = 0; i < pred.rows(); ++i) {
      const float e = pred(i, j) - target(i, j);
      sum += static_cast<double>(e) * e;
      d_pred(i, j) = 2.0f * e;
    }
  return sum;
}

double gaussian_nll_loss(const Eigen::Ref<const Eigen::MatrixXf>& pred,
                         const Eigen::Ref<const Eigen::MatrixXf>& target, Eigen::Ref<Eigen::MatrixXf> d_pred,
                         Eigen::Index batch_total, LogVarClamp clamp) {
  const Eigen::Index d = target.rows();
  check_same("gaussian_nll_loss", "pred", pred.rows(), pred.cols(), "[mean; logvar] of target", 2 * d,
             target.cols());
  check_same("gaussian_nll_loss", "d_pred", d_pred.rows(), d_pred.cols(), "pred", pred.rows(), pred.cols());
  check_clamp("gaussian_nll_loss", clamp);
  const double n = resolve_batch("gaussian_nll_loss", batch_total, pred.cols());
  const float inv_n = static_cast<float>(1.0 / n);
  double sum = 0.0;
  for (Eigen::Index j = 0; j < pred.cols(); ++j)
    for (Eigen::Index i = 0; i < d; ++i)
      gaussian_nll_entry(pred(i, j), pred(d + i, j), target(i, j), clamp, inv_n, &sum, &d_pred(i, j),
                         &d_pred(d + i, j));
  return sum / n;
}

double masked_gaussian_nll_loss(const Eigen::Ref<const Eigen::MatrixXf>& mean,
                                const Eigen::Ref<const Eigen::MatrixXf>& logvar,
                                const Eigen::Ref<const Eigen::MatrixXf>& target,
                                const Eigen::Ref<const Eigen::MatrixXf>& mask, Eigen::Ref<Eigen::MatrixXf> d_mean,
                                Eigen::Ref<Eigen::MatrixXf> d_logvar, Eigen::Index batch_total, LogVarClamp clamp) {
  const char* fn = "masked_gaussian_nll_loss";
  const Eigen::Index d = mean.rows(), cols = mean.cols();
  check_same(fn, "logvar", logvar.rows(), logvar.cols(), "mean", d, cols);
  check_same(fn, "target", target.rows(), target.cols(), "mean", d, cols);
  check_same(fn, "mask", mask.rows(), mask.cols(), "mean", d, cols);
  check_same(fn, "d_mean", d_mean.rows(), d_mean.cols(), "mean", d, cols);
  check_same(fn, "d_logvar", d_logvar.rows(), d_logvar.cols(), "mean", d, cols);
  check_clamp(fn, clamp);
  const double n = resolve_batch(fn, batch_total, cols);
  const float inv_n = static_cast<float>(1.0 / n);
  double sum = 0.0;
  for (Eigen::Index j = 0; j < cols; ++j)
    for (Eigen::Index i = 0; i < d; ++i) {
      if (mask(i, j) == 0.0f) {
        d_mean(i, j) = d_logvar(i, j) = 0.0f;
        continue;
      }
      gaussian_nll_entry(mean(i, j), logvar(i, j), target(i, j), clamp, inv_n, &sum, &d_mean(i, j), &d_logvar(i, j));
    }
  return sum / n;
}

void log_softmax(const Eigen::Ref<const Eigen::MatrixXf>& logits, Eigen::Ref<Eigen::MatrixXf> out) {
  check_same("log_softmax", "out", out.rows(), out.cols(), "logits", logits.rows(), logits.cols());
  for (Eigen::Index j = 0; j < logits.cols(); ++j) {
    const float m = logits.col(j).maxCoeff();
    double s = 0.0;
    for (Eigen::Index k = 0; k < logits.rows(); ++k) s += std::exp(static_cast<double>(logits(k, j) - m));
    const float lse = m + static_cast<float>(std::log(s));
    out.col(j) = logits.col(j).array() - lse;
  }
}

double cross_entropy_loss(const Eigen::Ref<const Eigen::MatrixXf>& logits,
                          const Eigen::Ref<const Eigen::MatrixXf>& target, Eigen::Ref<Eigen::MatrixXf> d_logits,
                          Eigen::Index batch_total) {
  check_same("cross_entropy_loss", "logits", logits.rows(), logits.cols(), "target", target.rows(), target.cols());
  check_same("cross_entropy_loss", "d_logits", d_logits.rows(), d_logits.cols(), "logits", logits.rows(),
             logits.cols());
  const double n = resolve_batch("cross_entropy_loss", batch_total, logits.cols());
  const float inv_n = static_cast<float>(1.0 / n);
  double sum = 0.0;
  std::vector<double> e(static_cast<size_t>(logits.rows()));  // exp(z_k - max), reused for softmax
  for (Eigen::Index j = 0; j < logits.cols(); ++j) {
    const float m = logits.col(j).maxCoeff();
    double s = 0.0, tsum = 0.0;
    for (Eigen::Index k = 0; k < logits.rows(); ++k) {
      e[static_cast<size_t>(k)] = std::exp(static_cast<double>(logits(k, j) - m));
      s += e[static_cast<size_t>(k)];
      tsum += target(k, j);
    }
    const double lse = static_cast<double>(m) + std::log(s);
    const double inv_s = 1.0 / s;
    for (Eigen::Index k = 0; k < logits.rows(); ++k) {
      const double logp = static_cast<double>(logits(k, j)) - lse;
      sum -= static_cast<double>(target(k, j)) * logp;
      // softmax_k = exp(z_k - max) / s (one exp per entry)
      d_logits(k, j) = static_cast<float>(e[static_cast<size_t>(k)] * inv_s * tsum - target(k, j)) * inv_n;
    }
  }
  return sum / n;
}

}  // namespace f1ope::nn
