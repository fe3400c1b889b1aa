// The Delta Model's output head (thesis Eq. 4.4; thesis_code_differences.md §7.3), shared by DM (MSE/LL)
// and ADM: the A and B networks output, per column, the row-major entries of matrices
// A (h*7 x 7) and B (h*7 x 2) (h = 2 for LL models, whose second half of dx is the
// log-variance), and
//   dx = A s + B a,   mean = renorm_{sin,cos}(s + dt dx[0:7]),   logvar = dx[7:14] (no dt),
// where renorm scales (sin, cos) to unit length. All quantities are normalised, `dim x n`
// column-major. backward() is the hand-written adjoint, checked by finite differences in
// tests/ope/mb_delta_head_test.cpp.
#pragma once

#include <Eigen/Core>

#include <cmath>

namespace f1ope::ope::mb {

struct DeltaHead {
  static constexpr int kS = 7;  ///< state dim
  static constexpr int kA = 2;  ///< action dim
  static constexpr int kSinRow = 2, kCosRow = 3;
  int h = 1;           ///< 1: mean only (MSE); 2: mean and log-variance (LL)
  float dt = 0.05f;    ///< Eq. 4.4 time step
  Eigen::MatrixXf dx;    ///< h*7 x n
  Eigen::MatrixXf pre;   ///< s + dt dx[0:7] before the renormalisation, 7 x n
  Eigen::MatrixXf mean;  ///< 7 x n

  /// outA: (h*7*7) x n, outB: (h*7*2) x n, s: 7 x n, a: 2 x n.
  void forward(const Eigen::Ref<const Eigen::MatrixXf>& outA, const Eigen::Ref<const Eigen::MatrixXf>& outB,
               const Eigen::Ref<const Eigen::MatrixXf>& s, const Eigen::Ref<const Eigen::MatrixXf>& a) {
    const Eigen::Index n = s.cols();
    const int rows = h * kS;
    dx.resize(rows, n);
    for (Eigen::Index c = 0; c < n; ++c)
      for (int k = 0; k < rows; ++k) {
        float acc = 0.0f;
        for (int j = 0; j < kS; ++j) acc += outA(k * kS + j, c) * s(j, c);
        for (int j = 0; j < kA; ++j) acc += outB(k * kA + j, c) * a(j, c);
        dx(k, c) = acc;
      }
    pre = s + dt * dx.topRows(kS);
    mean = pre;
    for (Eigen::Index c = 0; c < n; ++c) {
      const float r = std::sqrt(pre(kSinRow, c) * pre(kSinRow, c) + pre(kCosRow, c) * pre(kCosRow, c));
      if (r > 0.0f) {
        mean(kSinRow, c) = pre(kSinRow, c) / r;
        mean(kCosRow, c) = pre(kCosRow, c) / r;
      }
    }
  }

  /// Adjoint of the last forward(): d_mean (7 x n) and, for h = 2, d_logvar (7 x n) ->
  /// dA = dL/doutA, dB = dL/doutB. s, a as in forward().
  void backward(const Eigen::Ref<const Eigen::MatrixXf>& d_mean, const Eigen::MatrixXf* d_logvar,
                const Eigen::Ref<const Eigen::MatrixXf>& s, const Eigen::Ref<const Eigen::MatrixXf>& a,
                Eigen::MatrixXf& dA, Eigen::MatrixXf& dB) const {
    const Eigen::Index n = s.cols();
    const int rows = h * kS;
    Eigen::MatrixXf ddx(rows, n);
    for (Eigen::Index c = 0; c < n; ++c) {
      Eigen::Matrix<float, kS, 1> dp = d_mean.col(c);
      // q = u / |u|: dL/du = (dq - q (q . dq)) / |u|.
      const float r = std::sqrt(pre(kSinRow, c) * pre(kSinRow, c) + pre(kCosRow, c) * pre(kCosRow, c));
      if (r > 0.0f) {
        const float q0 = mean(kSinRow, c), q1 = mean(kCosRow, c);
        const float g0 = d_mean(kSinRow, c), g1 = d_mean(kCosRow, c);
        const float dot = q0 * g0 + q1 * g1;
        dp(kSinRow) = (g0 - q0 * dot) / r;
        dp(kCosRow) = (g1 - q1 * dot) / r;
      }
      ddx.block<kS, 1>(0, c) = dt * dp;
      if (h == 2) ddx.block<kS, 1>(kS, c) = d_logvar->col(c);
    }
    dA.resize(rows * kS, n);
    dB.resize(rows * kA, n);
    for (Eigen::Index c = 0; c < n; ++c)
      for (int k = 0; k < rows; ++k) {
        for (int j = 0; j < kS; ++j) dA(k * kS + j, c) = ddx(k, c) * s(j, c);
        for (int j = 0; j < kA; ++j) dB(k * kA + j, c) = ddx(k, c) * a(j, c);
      }
  }
};

}  // namespace f1ope::ope::mb
