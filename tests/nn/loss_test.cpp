// Losses: values against naive double formulas, gradients against central differences of those
// formulas, chunk shares adding up to the full batch, clamp and mask behaviour, stability, shape
// errors.
#include "f1ope/nn/loss.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <limits>
#include <utility>

#include "f1ope/core/error.hpp"
#include "f1ope/core/rng.hpp"
#include "support/test_util.hpp"

namespace f1ope::nn {
namespace {

using Eigen::MatrixXd;
using Eigen::MatrixXf;

MatrixXf random_matrix(int r, int c, std::uint64_t seed, double scale = 1.0) {
  Rng rng(seed);
  MatrixXf m(r, c);
  for (int j = 0; j < c; ++j)
    for (int i = 0; i < r; ++i) m(i, j) = static_cast<float>(scale * rng.normal());
  return m;
}

// Checks d_pred against central differences of `ref` (double) at every entry.
void expect_grad_matches(const MatrixXf& pred, const MatrixXf& d_pred, const std::function<double(const MatrixXd&)>& ref,
                         double tol = 2e-4) {
  const MatrixXd p0 = pred.cast<double>();
  const double h = 1e-6;
  for (Eigen::Index j = 0; j < pred.cols(); ++j)
    for (Eigen::Index i = 0; i < pred.rows(); ++i) {
      MatrixXd pp = p0, pm = p0;
      pp(i, j) += h;
      pm(i, j) -= h;
      const double fd = (ref(pp) - ref(pm)) / (2 * h);
      EXPECT_NEAR(d_pred(i, j), fd, tol * std::max(1.0, std::abs(fd))) << "entry " << i << "," << j;
    }
}

TEST(MseLoss, ValueGradientAndChunks) {
  // Hand value: pred [1 2; 3 4], target [0 2; 5 1] -> errors 1, 0, -2, 3 -> (1 + 0 + 4 + 9) / 4.
  MatrixXf p(2, 2), y(2, 2), d(2, 2);
  p << 1, 2, 3, 4;
  y << 0, 2, 5, 1;
  EXPECT_DOUBLE_EQ(mse_loss(p, y, d), 14.0 / 4.0);
  EXPECT_FLOAT_EQ(d(0, 0), 2.0f * 1.0f / 4.0f);
  EXPECT_FLOAT_EQ(d(1, 0), 2.0f * -2.0f / 4.0f);

  const MatrixXf P = random_matrix(3, 8, 1), Y = random_matrix(3, 8, 2);
  MatrixXf D(3, 8);
  const double l = mse_loss(P, Y, D);
  auto ref = [&](const MatrixXd& q) { return (q - Y.cast<double>()).array().square().sum() / 24.0; };
  EXPECT_NEAR(l, ref(P.cast<double>()), 1e-6 * l);
  expect_grad_matches(P, D, ref);
  // Two chunks normalised by the full batch add up to the full loss and gradient.
  MatrixXf D0(3, 5), D1(3, 3);
  const double l0 = mse_loss(P.leftCols(5), Y.leftCols(5), D0, 8);
  const double l1 = mse_loss(P.rightCols(3), Y.rightCols(3), D1, 8);
  EXPECT_NEAR(l0 + l1, l, 1e-12);
  EXPECT_EQ(D0, D.leftCols(5));
  EXPECT_EQ(D1, D.rightCols(3));
}

TEST(L2SumLoss, ValueAndGradient) {
  MatrixXf p(1, 3), y(1, 3), d(1, 3);
  p << 1, 2, 3;
  y << 2, 2, 0;
  EXPECT_DOUBLE_EQ(l2_sum_loss(p, y, d), 1.0 + 0.0 + 9.0);
  const MatrixXf P = random_matrix(1, 6, 3), Y = random_matrix(1, 6, 4);
  MatrixXf D(1, 6);
  l2_sum_loss(P, Y, D);
  expect_grad_matches(P, D, [&](const MatrixXd& q) { return (q - Y.cast<double>()).array().square().sum(); });
}

double naive_gauss_nll(const MatrixXd& pred, const MatrixXd& y, double lo, double hi, double n) {
  const Eigen::Index d = y.rows();
  double s = 0.0;
  for (Eigen::Index j = 0; j < y.cols(); ++j)
    for (Eigen::Index i = 0; i < d; ++i) {
      const double lv = std::min(std::max(pred(d + i, j), lo), hi);
      const double var = std::exp(lv);
      // -log N(y; mu, var) = 0.5 log(2 pi var) + (y - mu)^2 / (2 var)
      s += 0.5 * std::log(2.0 * M_PI * var) + (y(i, j) - pred(i, j)) * (y(i, j) - pred(i, j)) / (2.0 * var);
    }
  return s / n;
}

TEST(GaussianNllLoss, ValueGradientAndChunks) {
  // Hand value, one entry: mu 1, lv 0 (var 1), y 3 -> 0.5 log(2 pi) + 2.
  MatrixXf p(2, 1), y(1, 1), d(2, 1);
  p << 1, 0;
  y << 3;
  EXPECT_NEAR(gaussian_nll_loss(p, y, d), 0.5 * std::log(2 * M_PI) + 2.0, 1e-6);
  EXPECT_FLOAT_EQ(d(0, 0), -2.0f);                // (mu - y) / var
  EXPECT_FLOAT_EQ(d(1, 0), 0.5f * (1.0f - 4.0f));  // (1 - e^2/var) / 2

  const MatrixXf P = random_matrix(6, 7, 5), Y = random_matrix(3, 7, 6);
  MatrixXf D(6, 7);
  const double l = gaussian_nll_loss(P, Y, D);
  auto ref = [&](const MatrixXd& q) { return naive_gauss_nll(q, Y.cast<double>(), -10, 10, 7); };
  EXPECT_NEAR(l, ref(P.cast<double>()), 1e-6);
  expect_grad_matches(P, D, ref);
  MatrixXf D0(6, 3), D1(6, 4);
  const double l0 = gaussian_nll_loss(P.leftCols(3), Y.leftCols(3), D0, 7);
  const double l1 = gaussian_nll_loss(P.rightCols(4), Y.rightCols(4), D1, 7);
  EXPECT_NEAR(l0 + l1, l, 1e-12);
  EXPECT_EQ(D1, D.rightCols(4));
}

TEST(GaussianNllLoss, LogVarianceClampHasZeroGradientOutside) {
  MatrixXf p(4, 1), y(2, 1), d(4, 1);
  p << 0.5f, -0.5f, -12.0f, 11.0f;  // lv below and above [-10, 10]
  y << 0.4f, 0.0f;
  const double l = gaussian_nll_loss(p, y, d);
  EXPECT_NEAR(l, naive_gauss_nll(p.cast<double>(), y.cast<double>(), -10, 10, 1), 1e-6 * l);
  EXPECT_EQ(d(2, 0), 0.0f);
  EXPECT_EQ(d(3, 0), 0.0f);
  // The mean gradient uses the clamped variance: (mu - y) / exp(-10).
  EXPECT_NEAR(d(0, 0), 0.1 * std::exp(10.0), 1e-3 * 0.1 * std::exp(10.0));
  // Clamp disabled: the log-variance gradient is live and the value unclamped.
  LogVarClamp off;
  off.enabled = false;
  const double l_off = gaussian_nll_loss(p, y, d, -1, off);
  EXPECT_NEAR(l_off, naive_gauss_nll(p.cast<double>(), y.cast<double>(), -1e9, 1e9, 1), 1e-3 * std::abs(l_off));
  EXPECT_NE(d(3, 0), 0.0f);
  // A custom clamp.
  const MatrixXf P = random_matrix(4, 5, 9, 3.0), Y = random_matrix(2, 5, 10);
  MatrixXf D(4, 5);
  gaussian_nll_loss(P, Y, D, -1, LogVarClamp{-1.0f, 1.0f, true});
  expect_grad_matches(P, D, [&](const MatrixXd& q) { return naive_gauss_nll(q, Y.cast<double>(), -1, 1, 5); });
}

TEST(GaussianNllLoss, Errors) {
  MatrixXf p(3, 2), y(2, 2), d(3, 2);
  p.setZero();
  y.setZero();
  EXPECT_THROW_MSG(gaussian_nll_loss(p, y, d), ShapeError,
                   "[f1ope.nn.E020] gaussian_nll_loss: pred is 3x2 but [mean; logvar] of target is 4x2");
  MatrixXf p4 = MatrixXf::Zero(4, 2), d4(4, 2);
  EXPECT_THROW_MSG(gaussian_nll_loss(p4, y, d4, 0), ShapeError, "[f1ope.nn.E021]");
  EXPECT_THROW_MSG(gaussian_nll_loss(p4, y, d4, -1, LogVarClamp{1.0f, -1.0f, true}), ConfigError, "[f1ope.nn.E022]");
  MatrixXf dbad(4, 3);
  EXPECT_THROW_MSG(gaussian_nll_loss(p4, y, dbad), ShapeError, "d_pred is 4x3");
}

// Naive Eq. 4.3 over the entries with mask != 0 (log-variance clamped to [-10, 10]).
double naive_masked_gauss_nll(const MatrixXd& mean, const MatrixXd& logvar, const MatrixXd& y, const MatrixXf& mask,
                              double n) {
  double s = 0.0;
  for (Eigen::Index j = 0; j < y.cols(); ++j)
    for (Eigen::Index i = 0; i < y.rows(); ++i) {
      if (mask(i, j) == 0.0f) continue;
      const double var = std::exp(std::min(std::max(logvar(i, j), -10.0), 10.0));
      s += 0.5 * std::log(2.0 * M_PI * var) + (y(i, j) - mean(i, j)) * (y(i, j) - mean(i, j)) / (2.0 * var);
    }
  return s / n;
}

TEST(MaskedGaussianNllLoss, GradientRespectsMaskAndClamp) {
  MatrixXf mean = random_matrix(3, 6, 11), logvar = random_matrix(3, 6, 12, 2.0);
  const MatrixXf y = random_matrix(3, 6, 13);
  logvar(0, 1) = -12.0f;  // masked in, below the clamp
  logvar(2, 4) = 11.0f;   // masked in, above the clamp
  MatrixXf mask = MatrixXf::Ones(3, 6);
  mask(1, 0) = mask(0, 2) = mask(2, 2) = mask(1, 5) = 0.0f;
  mean(1, 0) = logvar(0, 2) = std::numeric_limits<float>::quiet_NaN();  // masked out: never read
  MatrixXf dm(3, 6), dl(3, 6);
  const double l = masked_gaussian_nll_loss(mean, logvar, y, mask, dm, dl, 8);
  const MatrixXd md = mean.cast<double>(), ld = logvar.cast<double>(), yd = y.cast<double>();
  EXPECT_NEAR(l, naive_masked_gauss_nll(md, ld, yd, mask, 8), 1e-6 * std::abs(l));
  expect_grad_matches(mean, dm, [&](const MatrixXd& q) { return naive_masked_gauss_nll(q, ld, yd, mask, 8); });
  expect_grad_matches(logvar, dl, [&](const MatrixXd& q) { return naive_masked_gauss_nll(md, q, yd, mask, 8); });
  for (auto [i, j] : {std::pair{1, 0}, {0, 2}, {2, 2}, {1, 5}}) {
    EXPECT_EQ(dm(i, j), 0.0f);
    EXPECT_EQ(dl(i, j), 0.0f);
  }
  EXPECT_EQ(dl(0, 1), 0.0f);  // clamp active: no log-variance gradient
  EXPECT_EQ(dl(2, 4), 0.0f);
  EXPECT_NE(dm(0, 1), 0.0f);
}

TEST(MaskedGaussianNllLoss, AllOnesMaskGivesTheUnmaskedBits) {
  const MatrixXf mean = random_matrix(3, 5, 14), logvar = random_matrix(3, 5, 15, 6.0), y = random_matrix(3, 5, 16);
  MatrixXf pred(6, 5), d(6, 5), dm(3, 5), dl(3, 5);
  pred << mean, logvar;
  const double l = gaussian_nll_loss(pred, y, d, 9);
  EXPECT_EQ(masked_gaussian_nll_loss(mean, logvar, y, MatrixXf::Ones(3, 5), dm, dl, 9), l);
  EXPECT_EQ(dm, d.topRows(3));
  EXPECT_EQ(dl, d.bottomRows(3));
}

TEST(MaskedGaussianNllLoss, Errors) {
  const MatrixXf m = MatrixXf::Zero(2, 3);
  MatrixXf d(2, 3), d2(2, 3);
  EXPECT_THROW_MSG(masked_gaussian_nll_loss(m, m, m, MatrixXf::Ones(2, 2), d, d2), ShapeError,
                   "[f1ope.nn.E020] masked_gaussian_nll_loss: mask is 2x2 but mean is 2x3");
  MatrixXf dbad(3, 3);
  EXPECT_THROW_MSG(masked_gaussian_nll_loss(m, m, m, m, d, dbad), ShapeError, "d_logvar is 3x3 but mean is 2x3");
  EXPECT_THROW_MSG(masked_gaussian_nll_loss(m, m, m, m, d, d2, 0), ShapeError, "[f1ope.nn.E021]");
  EXPECT_THROW_MSG(masked_gaussian_nll_loss(m, m, m, m, d, d2, -1, LogVarClamp{1.0f, -1.0f, true}), ConfigError,
                   "[f1ope.nn.E022] masked_gaussian_nll_loss");
}

double naive_ce(const MatrixXd& z, const MatrixXd& t) {
  double s = 0.0;
  for (Eigen::Index j = 0; j < z.cols(); ++j) {
    double norm = 0.0;
    for (Eigen::Index k = 0; k < z.rows(); ++k) norm += std::exp(z(k, j));
    for (Eigen::Index k = 0; k < z.rows(); ++k) s -= t(k, j) * std::log(std::exp(z(k, j)) / norm);
  }
  return s / static_cast<double>(z.cols());
}

TEST(CrossEntropyLoss, ValueGradientAndStability) {
  // Hand value: logits (0, 0) against pmf (1, 0): log 2.
  MatrixXf z(2, 1), t(2, 1), d(2, 1);
  z << 0, 0;
  t << 1, 0;
  EXPECT_NEAR(cross_entropy_loss(z, t, d), std::log(2.0), 1e-7);
  EXPECT_FLOAT_EQ(d(0, 0), -0.5f);
  EXPECT_FLOAT_EQ(d(1, 0), 0.5f);

  const int K = 11, n = 5;
  const MatrixXf Z = random_matrix(K, n, 11, 2.0);
  MatrixXf T = random_matrix(K, n, 12).array().abs().matrix();
  for (int j = 0; j < n; ++j) T.col(j) /= T.col(j).sum();
  T.col(2) *= 0.9f;  // a target that does not sum to one (clamped pmf)
  MatrixXf D(K, n);
  const double l = cross_entropy_loss(Z, T, D);
  auto ref = [&](const MatrixXd& q) { return naive_ce(q, T.cast<double>()); };
  EXPECT_NEAR(l, ref(Z.cast<double>()), 1e-6);
  expect_grad_matches(Z, D, ref);

  // Huge logits: a naive exp overflows, the stable log-softmax does not.
  MatrixXf big(3, 1), tb(3, 1), db(3, 1);
  big << 1000.0f, 0.0f, -1000.0f;
  tb << 0.0f, 1.0f, 0.0f;
  EXPECT_NEAR(cross_entropy_loss(big, tb, db), 1000.0, 1e-3);
  EXPECT_TRUE(db.allFinite());
  EXPECT_NEAR(db(0, 0), 1.0f, 1e-6);
  EXPECT_NEAR(db(1, 0), -1.0f, 1e-6);
  MatrixXf ls(3, 1);
  log_softmax(big, ls);
  EXPECT_NEAR(ls(0, 0), 0.0f, 1e-6);
  EXPECT_NEAR(ls(1, 0), -1000.0f, 1e-3);
  EXPECT_THROW_MSG(cross_entropy_loss(big, MatrixXf(2, 1), db), ShapeError, "cross_entropy_loss: logits is 3x1");
}

}  // namespace
}  // namespace f1ope::nn
