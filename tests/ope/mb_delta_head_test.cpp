// DeltaHead (Eq. 4.4): forward against explicit matrices, backward against central differences
// of a naive double implementation, for the MSE (h = 1) and LL (h = 2) heads.
#include "f1ope/ope/mb/delta_head.hpp"

#include <gtest/gtest.h>

#include <cmath>

#include "f1ope/core/rng.hpp"

namespace f1ope::ope::mb {
namespace {

using Eigen::MatrixXd;
using Eigen::MatrixXf;

MatrixXf random_matrix(int r, int c, std::uint64_t seed) {
  Rng rng(seed);
  MatrixXf m(r, c);
  for (int j = 0; j < c; ++j)
    for (int i = 0; i < r; ++i) m(i, j) = static_cast<float>(rng.normal());
  return m;
}

// Naive double reference for one column: reshape the outputs into A (h7 x 7), B (h7 x 2) row-major.
void naive(int h, double dt, const MatrixXd& oa, const MatrixXd& ob, const MatrixXd& s, const MatrixXd& a,
           MatrixXd& mean, MatrixXd& logvar) {
  const int rows = 7 * h;
  mean.resize(7, s.cols());
  logvar.resize(7, s.cols());
  for (Eigen::Index c = 0; c < s.cols(); ++c) {
    MatrixXd A(rows, 7), B(rows, 2);
    for (int k = 0; k < rows; ++k) {
      for (int j = 0; j < 7; ++j) A(k, j) = oa(k * 7 + j, c);
      for (int j = 0; j < 2; ++j) B(k, j) = ob(k * 2 + j, c);
    }
    const Eigen::VectorXd dx = A * s.col(c) + B * a.col(c);
    Eigen::VectorXd m = s.col(c) + dt * dx.head(7);
    const double r = std::hypot(m(2), m(3));
    m(2) /= r;
    m(3) /= r;
    mean.col(c) = m;
    if (h == 2) logvar.col(c) = dx.tail(7);
  }
}

TEST(DeltaHead, ForwardAndBackwardMatchNaiveDouble) {
  for (int h : {1, 2}) {
    const int n = 4;
    const float dt = 0.05f;
    const MatrixXf oa = random_matrix(h * 49, n, 1 + h), ob = random_matrix(h * 14, n, 2 + h);
    MatrixXf s = random_matrix(7, n, 3), a = random_matrix(2, n, 4);
    for (int c = 0; c < n; ++c) {  // a unit heading, as in real states
      const float th = 0.7f * static_cast<float>(c) - 1.0f;
      s(2, c) = std::sin(th);
      s(3, c) = std::cos(th);
    }
    const MatrixXf Rm = random_matrix(7, n, 5), Rl = random_matrix(7, n, 6);
    DeltaHead head;
    head.h = h;
    head.dt = dt;
    head.forward(oa, ob, s, a);
    MatrixXd m_ref, lv_ref;
    naive(h, dt, oa.cast<double>(), ob.cast<double>(), s.cast<double>(), a.cast<double>(), m_ref, lv_ref);
    EXPECT_TRUE(head.mean.cast<double>().isApprox(m_ref, 1e-5));
    if (h == 2) {
      EXPECT_TRUE(head.dx.bottomRows(7).cast<double>().isApprox(lv_ref, 1e-5));
    }
    for (int c = 0; c < n; ++c) EXPECT_NEAR(std::hypot(head.mean(2, c), head.mean(3, c)), 1.0, 1e-6);

    // L = sum(Rm .* mean) + sum(Rl .* logvar).
    MatrixXf dA, dB;
    head.backward(Rm, h == 2 ? &Rl : nullptr, s, a, dA, dB);
    auto loss = [&](const MatrixXd& OA, const MatrixXd& OB) {
      MatrixXd m, lv;
      naive(h, dt, OA, OB, s.cast<double>(), a.cast<double>(), m, lv);
      double l = (m.array() * Rm.cast<double>().array()).sum();
      if (h == 2) l += (lv.array() * Rl.cast<double>().array()).sum();
      return l;
    };
    const double eps = 1e-6;
    const MatrixXd OA = oa.cast<double>(), OB = ob.cast<double>();
    Rng pick(7);
    for (int k = 0; k < 40; ++k) {
      const Eigen::Index i = static_cast<Eigen::Index>(pick.uniform_index(static_cast<std::uint64_t>(OA.rows())));
      const Eigen::Index c = static_cast<Eigen::Index>(pick.uniform_index(n));
      MatrixXd p = OA, q = OA;
      p(i, c) += eps;
      q(i, c) -= eps;
      const double fd = (loss(p, OB) - loss(q, OB)) / (2 * eps);
      EXPECT_NEAR(dA(i, c), fd, 1e-4 * std::max(1.0, std::abs(fd))) << "h " << h << " dA " << i << "," << c;
    }
    for (Eigen::Index i = 0; i < OB.rows(); ++i) {
      MatrixXd p = OB, q = OB;
      p(i, 1) += eps;
      q(i, 1) -= eps;
      const double fd = (loss(OA, p) - loss(OA, q)) / (2 * eps);
      EXPECT_NEAR(dB(i, 1), fd, 1e-4 * std::max(1.0, std::abs(fd))) << "h " << h << " dB " << i;
    }
  }
}

}  // namespace
}  // namespace f1ope::ope::mb
