// GEMM kernels of the MLP core (nn/detail/gemm.hpp) against naive double-precision loops, for
// every epilogue, both B layouts and shapes around the 32 x 12 register blocks and the 256-deep
// k panel; every C entry is one fixed-order chain over k, so a column computed alone equals the
// same column inside a wide product bit for bit.
#include "nn/detail/gemm.hpp"

#include <gtest/gtest.h>

#include <Eigen/Core>

#include <algorithm>
#include <cmath>

#include "f1ope/core/rng.hpp"

namespace f1ope::nn::detail {
namespace {

Eigen::MatrixXf random_matrix(int r, int c, std::uint64_t seed) {
  Rng rng(seed);
  Eigen::MatrixXf m(r, c);
  for (int j = 0; j < c; ++j)
    for (int i = 0; i < r; ++i) m(i, j) = static_cast<float>(rng.normal());
  return m;
}

// Naive reference: C0 (initial C for kAccumulate), A (M x K), B given as K x N.
Eigen::MatrixXd reference(const Eigen::MatrixXf& A, const Eigen::MatrixXf& B, const Eigen::MatrixXf& C0,
                          GemmEpilogue ep, const Eigen::VectorXf& bias, const Eigen::MatrixXf& X) {
  Eigen::MatrixXd c(A.rows(), B.cols());
  for (Eigen::Index j = 0; j < B.cols(); ++j)
    for (Eigen::Index i = 0; i < A.rows(); ++i) {
      double s = ep == GemmEpilogue::kAccumulate ? C0(i, j) : 0.0;
      for (Eigen::Index k = 0; k < A.cols(); ++k) s += static_cast<double>(A(i, k)) * B(k, j);
      if (ep == GemmEpilogue::kBias || ep == GemmEpilogue::kBiasRelu) s += bias(i);
      if (ep == GemmEpilogue::kBiasRelu) s = std::max(s, 0.0);
      if (ep == GemmEpilogue::kReluMask && !(X(i, j) > 0.0f)) s = 0.0;
      c(i, j) = s;
    }
  return c;
}

TEST(Gemm, MatchesNaiveLoopsForAllEpiloguesLayoutsAndShapes) {
  const GemmEpilogue eps[] = {GemmEpilogue::kStore, GemmEpilogue::kAccumulate, GemmEpilogue::kBias,
                              GemmEpilogue::kBiasRelu, GemmEpilogue::kReluMask};
  const int shapes[][3] = {{1, 1, 1},   {14, 13, 9},   {16, 12, 5},  {17, 25, 31}, {32, 24, 0},
                           {33, 11, 40}, {40, 37, 300}, {64, 1, 128}, {5, 30, 257}};
  std::uint64_t seed = 1;
  for (const auto& s : shapes) {
    const int M = s[0], N = s[1], K = s[2];
    const Eigen::MatrixXf A = random_matrix(M, K, seed++), B = random_matrix(K, N, seed++);
    const Eigen::MatrixXf Bt = B.transpose();  // N x K col-major: B(k, j) = Bt[k * N + j]
    const Eigen::MatrixXf C0 = random_matrix(M, N, seed++), X = random_matrix(M, N, seed++);
    const Eigen::VectorXf bias = random_matrix(M, 1, seed++);
    for (GemmEpilogue ep : eps)
      for (bool b_col_major : {true, false}) {
        Eigen::MatrixXf C = C0;
        const float* aux = ep == GemmEpilogue::kReluMask ? X.data() : bias.data();
        if (b_col_major)
          gemm(M, N, K, A.data(), M, B.data(), 1, K, C.data(), M, ep, aux);
        else
          gemm(M, N, K, A.data(), M, Bt.data(), N, 1, C.data(), M, ep, aux);
        const Eigen::MatrixXd ref = reference(A, B, C0, ep, bias, X);
        const double tol = 1e-5 * (K + 1);
        for (int j = 0; j < N; ++j)
          for (int i = 0; i < M; ++i)
            ASSERT_NEAR(C(i, j), ref(i, j), tol) << M << "x" << N << "x" << K << " ep " << static_cast<int>(ep)
                                                 << " b_col_major " << b_col_major << " at " << i << "," << j;
      }
  }
}

TEST(Gemm, LeadingDimensionsAndColumnIndependence) {
  // A and C inside larger buffers (lda, ldc > M); a column computed alone is bit-identical.
  const int M = 45, N = 29, K = 70, lda = 64, ldc = 50;
  const Eigen::MatrixXf Abuf = random_matrix(lda, K, 7), B = random_matrix(K, N, 8);
  Eigen::MatrixXf Cbuf = Eigen::MatrixXf::Constant(ldc, N, 42.0f);
  gemm(M, N, K, Abuf.data(), lda, B.data(), 1, K, Cbuf.data(), ldc, GemmEpilogue::kStore);
  const Eigen::MatrixXf A = Abuf.topRows(M);
  const Eigen::MatrixXd ref = reference(A, B, Eigen::MatrixXf::Zero(M, N), GemmEpilogue::kStore, {}, {});
  EXPECT_LT((Cbuf.topRows(M).cast<double>() - ref).cwiseAbs().maxCoeff(), 1e-4);
  EXPECT_TRUE((Cbuf.bottomRows(ldc - M).array() == 42.0f).all()) << "rows beyond M were written";
  for (int j : {0, 11, 12, 28}) {
    Eigen::VectorXf c(M);
    gemm(M, 1, K, Abuf.data(), lda, B.col(j).data(), 1, K, c.data(), M, GemmEpilogue::kStore);
    EXPECT_EQ(c, Cbuf.col(j).head(M)) << "column " << j;
  }
  // Splitting K into two calls (store, then accumulate) continues the same chain.
  Eigen::MatrixXf C2(M, N);
  gemm(M, N, 30, Abuf.data(), lda, B.data(), 1, K, C2.data(), M, GemmEpilogue::kStore);
  gemm(M, N, K - 30, Abuf.data() + 30 * lda, lda, B.data() + 30, 1, K, C2.data(), M, GemmEpilogue::kAccumulate);
  EXPECT_EQ(C2, Cbuf.topRows(M));
}

TEST(Transpose, MatchesEigenWithPaddedLeadingDimension) {
  for (const auto& s : {std::pair{1, 1}, std::pair{8, 8}, std::pair{13, 21}, std::pair{256, 14}, std::pair{40, 256}}) {
    const Eigen::MatrixXf in = random_matrix(s.first, s.second, 3);
    const int ldo = s.second + 16;
    Eigen::MatrixXf out = Eigen::MatrixXf::Constant(ldo, s.first, -1.0f);
    transpose(s.first, s.second, in.data(), out.data(), ldo);
    EXPECT_EQ(Eigen::MatrixXf(out.topRows(s.second)), Eigen::MatrixXf(in.transpose())) << s.first << "x" << s.second;
    EXPECT_TRUE((out.bottomRows(16).array() == -1.0f).all());
  }
}

}  // namespace
}  // namespace f1ope::nn::detail
