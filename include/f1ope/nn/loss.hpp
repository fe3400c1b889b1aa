// Training losses with their gradients, over column-major `features x batch` matrices.
//
// Every loss takes `batch_total`: the size of the whole mini-batch the reduction divides by. When
// a batch is split into column chunks (one per thread), each chunk call returns its share of the
// loss and its share of the gradient, and the shares add up to the full-batch values. Pass -1
// (default) to use pred.cols(). `d_pred` receives dLoss/dPred (same shape as pred; overwritten).
// Loss values are accumulated in double.
#pragma once

#include <Eigen/Core>

namespace f1ope::nn {

/// Mean squared error, mean over batch and dimensions (Eq. 4.1; torch MSELoss 'mean'):
/// L = sum_ij (p_ij - y_ij)^2 / (rows * batch_total). pred, target: `d x n`.
double mse_loss(const Eigen::Ref<const Eigen::MatrixXf>& pred, const Eigen::Ref<const Eigen::MatrixXf>& target,
                Eigen::Ref<Eigen::MatrixXf> d_pred, Eigen::Index batch_total = -1);

/// Sum of squared errors over the batch (FQE-L2, Eq. 4.5 / thesis_code_differences.md §8):
/// L = sum_ij (p_ij - y_ij)^2.
double l2_sum_loss(const Eigen::Ref<const Eigen::MatrixXf>& pred, const Eigen::Ref<const Eigen::MatrixXf>& target,
                   Eigen::Ref<Eigen::MatrixXf> d_pred);

/// Clamp of the log-variance head inside the Gaussian NLL (thesis_code_differences.md §7.3: [-10, 10]; the
/// clamp's gradient is zero outside the interval, like torch.clamp).
struct LogVarClamp {
  float lo = -10.0f;
  float hi = 10.0f;
  bool enabled = true;
};

/// Diagonal Gaussian negative log-likelihood with a mean head and a log-variance head (Eq. 4.3;
/// the code's log-variance parameterisation, thesis_code_differences.md §7.3), mean over the batch, sum
/// over dimensions, including the 0.5 log(2 pi) constant (torch Normal.log_prob):
///   L = (1/batch_total) sum_n sum_j 0.5 [ lv~_jn + (y_jn - mu_jn)^2 exp(-lv~_jn) + log 2 pi ],
///   lv~ = clamp(lv, lo, hi).
/// pred: `2d x n`, rows 0..d-1 the means mu, rows d..2d-1 the log-variances lv; target: `d x n`.
double gaussian_nll_loss(const Eigen::Ref<const Eigen::MatrixXf>& pred,
                         const Eigen::Ref<const Eigen::MatrixXf>& target, Eigen::Ref<Eigen::MatrixXf> d_pred,
                         Eigen::Index batch_total = -1, LogVarClamp clamp = {});

/// gaussian_nll_loss() with the means and log-variances as separate `d x n` matrices and a mask
/// (`d x n`): only entries with mask != 0 add to the loss and get a gradient; d_mean and d_logvar
/// are 0 elsewhere. For heads that predict a subset of the dims per column (ADM, Alg. 4.2). Every
/// entry uses gaussian_nll_loss's arithmetic, so an all-ones mask gives its bits.
double masked_gaussian_nll_loss(const Eigen::Ref<const Eigen::MatrixXf>& mean,
                                const Eigen::Ref<const Eigen::MatrixXf>& logvar,
                                const Eigen::Ref<const Eigen::MatrixXf>& target,
                                const Eigen::Ref<const Eigen::MatrixXf>& mask, Eigen::Ref<Eigen::MatrixXf> d_mean,
                                Eigen::Ref<Eigen::MatrixXf> d_logvar, Eigen::Index batch_total = -1,
                                LogVarClamp clamp = {});

/// Categorical cross-entropy of logits against a target pmf (FQE-DD, Eq. 4.8), mean over the
/// batch: L = -(1/batch_total) sum_n sum_k t_kn log softmax(z_n)_k, with a numerically stable
/// log-softmax (max subtracted). Gradient: softmax(z_n) * sum_k t_kn - t_n (the target need not
/// sum to one exactly). logits, target: `K x n`.
double cross_entropy_loss(const Eigen::Ref<const Eigen::MatrixXf>& logits,
                          const Eigen::Ref<const Eigen::MatrixXf>& target, Eigen::Ref<Eigen::MatrixXf> d_logits,
                          Eigen::Index batch_total = -1);

/// Stable log-softmax of each column of `logits` into `out` (same shape).
void log_softmax(const Eigen::Ref<const Eigen::MatrixXf>& logits, Eigen::Ref<Eigen::MatrixXf> out);

}  // namespace f1ope::nn
