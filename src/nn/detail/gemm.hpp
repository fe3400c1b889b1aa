// Single-threaded float GEMM kernels for the MLP core (internal, not installed). Eigen's general product packs
// both operands on every call, which costs a large share of the time on the small shapes of a
// training step (256 x 256 x 128 per chunk); these kernels read the operands in place, keep a
// 32 x 12 block of C in AVX-512 registers (16 x 6 with AVX2 + FMA) and fuse the layer epilogues
// (bias, ReLU, ReLU mask) into the store. Every C element is one sequential FMA chain over
// k = 0..K-1, so the result depends neither on M, N, the block position, the batch split nor the
// vector width (AVX-512 and AVX2 give the same bits). On a CPU without AVX2 + FMA a portable
// scalar fallback with the same summation order is used. The variant is chosen at run time
// (kernels/kernels.hpp); these entry points dispatch to it.
#pragma once

#include <cstddef>

namespace f1ope::nn::detail {

/// What happens to the accumulated product before it is stored into C.
enum class GemmEpilogue {
  kStore,       ///< C = A B
  kAccumulate,  ///< C += A B
  kBias,        ///< C = A B + bias (bias: M entries, broadcast over columns)
  kBiasRelu,    ///< C = max(A B + bias, 0)
  kReluMask,    ///< C = (X > 0) ? A B : 0, X an M x N col-major matrix (ldx = ldc)
};

/// C (M x N, col-major, leading dimension ldc) = A B with epilogue. A is M x K col-major (lda).
/// B is addressed as B(k, j) = b[k * b_k + j * b_j]; exactly one of b_k, b_j must be 1 (B col-major
/// or B row-major / B^T col-major). `aux` is the bias (kBias, kBiasRelu) or X (kReluMask).
/// C must not alias A, B or aux.
void gemm(int M, int N, int K, const float* a, std::ptrdiff_t lda, const float* b, std::ptrdiff_t b_k,
          std::ptrdiff_t b_j, float* c, std::ptrdiff_t ldc, GemmEpilogue ep, const float* aux = nullptr);

/// out (cols x rows, col-major, leading dimension ldo >= cols) = in^T, in rows x cols col-major.
void transpose(int rows, int cols, const float* in, float* out, std::ptrdiff_t ldo);

/// True when the selected kernel path is vectorised (AVX-512 or AVX2 + FMA).
bool gemm_is_vectorized();

}  // namespace f1ope::nn::detail
