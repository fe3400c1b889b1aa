#include "f1ope/nn/detail/gemm.hpp"

#include <algorithm>
#include <array>
#include <utility>

#if defined(__AVX512F__)
#include <immintrin.h>
#define F1OPE_NN_AVX512 1
#endif

namespace f1ope::nn::detail {

namespace {

#ifdef F1OPE_NN_AVX512

constexpr int kMr = 32;   // rows of a register block (2 zmm)
constexpr int kNr = 12;   // columns of a register block: 24 accumulators + 2 A + 1 B registers
constexpr int kKc = 256;  // k-panel depth (measured: 256 beats 128 and 64 on the 256 x 256 x 128 shapes)

// One kMr x kNr (or smaller) block of C over the k range of `a`/`b`. MV = number of 16-row
// vectors, the last one masked with `mask`. load_c: continue the partial sums stored in C;
// final: apply the epilogue.
template <int MV, int NR, bool BColMajor>
inline void block(int K, const float* a, std::ptrdiff_t lda, const float* b, std::ptrdiff_t bs, float* c,
                  std::ptrdiff_t ldc, GemmEpilogue ep, const float* aux, __mmask16 mask, bool load_c, bool final) {
  __m512 acc[MV][NR];
  if (load_c) {
#pragma GCC unroll 12
    for (int j = 0; j < NR; ++j)
#pragma GCC unroll 2
      for (int v = 0; v < MV; ++v)
        acc[v][j] = v + 1 == MV ? _mm512_maskz_loadu_ps(mask, c + j * ldc + 16 * v) : _mm512_loadu_ps(c + j * ldc + 16 * v);
  } else {
#pragma GCC unroll 12
    for (int j = 0; j < NR; ++j)
#pragma GCC unroll 2
      for (int v = 0; v < MV; ++v) acc[v][j] = _mm512_setzero_ps();
  }
#pragma GCC unroll 2  // measured: ~8% faster training step than no unrolling (4 is not better)
  for (int k = 0; k < K; ++k) {
    const float* ak = a + k * lda;
    __m512 av[MV];
#pragma GCC unroll 2
    for (int v = 0; v < MV; ++v)
      av[v] = v + 1 == MV ? _mm512_maskz_loadu_ps(mask, ak + 16 * v) : _mm512_loadu_ps(ak + 16 * v);
#pragma GCC unroll 12
    for (int j = 0; j < NR; ++j) {
      const __m512 bb = _mm512_set1_ps(BColMajor ? b[j * bs + k] : b[k * bs + j]);
#pragma GCC unroll 2
      for (int v = 0; v < MV; ++v) acc[v][j] = _mm512_fmadd_ps(av[v], bb, acc[v][j]);
    }
  }
  const __m512 zero = _mm512_setzero_ps();
  if (final && (ep == GemmEpilogue::kBias || ep == GemmEpilogue::kBiasRelu)) {
#pragma GCC unroll 2
    for (int v = 0; v < MV; ++v) {
      const __m512 bias = v + 1 == MV ? _mm512_maskz_loadu_ps(mask, aux + 16 * v) : _mm512_loadu_ps(aux + 16 * v);
#pragma GCC unroll 12
      for (int j = 0; j < NR; ++j) {
        acc[v][j] = _mm512_add_ps(acc[v][j], bias);
        if (ep == GemmEpilogue::kBiasRelu) acc[v][j] = _mm512_max_ps(acc[v][j], zero);
      }
    }
  }
  if (final && ep == GemmEpilogue::kReluMask) {
#pragma GCC unroll 12
    for (int j = 0; j < NR; ++j)
#pragma GCC unroll 2
      for (int v = 0; v < MV; ++v) {
        const float* xp = aux + j * ldc + 16 * v;
        const __m512 x = v + 1 == MV ? _mm512_maskz_loadu_ps(mask, xp) : _mm512_loadu_ps(xp);
        acc[v][j] = _mm512_maskz_mov_ps(_mm512_cmp_ps_mask(x, zero, _CMP_GT_OQ), acc[v][j]);
      }
  }
#pragma GCC unroll 12
  for (int j = 0; j < NR; ++j)
#pragma GCC unroll 2
    for (int v = 0; v < MV; ++v) {
      float* cp = c + j * ldc + 16 * v;
      if (v + 1 == MV)
        _mm512_mask_storeu_ps(cp, mask, acc[v][j]);
      else
        _mm512_storeu_ps(cp, acc[v][j]);
    }
}

template <int MV, bool BColMajor>
using BlockFn = void (*)(int, const float*, std::ptrdiff_t, const float*, std::ptrdiff_t, float*, std::ptrdiff_t,
                         GemmEpilogue, const float*, __mmask16, bool, bool);

template <int MV, bool BColMajor, int... NR>
constexpr auto make_table(std::integer_sequence<int, NR...>) {
  return std::array<BlockFn<MV, BColMajor>, sizeof...(NR)>{&block<MV, NR + 1, BColMajor>...};
}

template <bool BColMajor>
void gemm_avx512(int M, int N, int K, const float* a, std::ptrdiff_t lda, const float* b, std::ptrdiff_t bs,
                 float* c, std::ptrdiff_t ldc, GemmEpilogue ep, const float* aux) {
  static constexpr auto t1 = make_table<1, BColMajor>(std::make_integer_sequence<int, kNr>{});
  static constexpr auto t2 = make_table<2, BColMajor>(std::make_integer_sequence<int, kNr>{});
  if (K == 0) {
    // Empty sum: C = epilogue(0).
    for (int j = 0; j < N; ++j)
      for (int i = 0; i < M; ++i) {
        float& y = c[j * ldc + i];
        switch (ep) {
          case GemmEpilogue::kStore: y = 0.0f; break;
          case GemmEpilogue::kAccumulate: break;
          case GemmEpilogue::kBias: y = aux[i]; break;
          case GemmEpilogue::kBiasRelu: y = std::max(aux[i], 0.0f); break;
          case GemmEpilogue::kReluMask: y = 0.0f; break;
        }
      }
    return;
  }
  for (int k0 = 0; k0 < K; k0 += kKc) {
    const int kn = std::min(kKc, K - k0);
    const bool load_c = k0 > 0 || ep == GemmEpilogue::kAccumulate;
    const bool final = k0 + kn >= K;
    const float* ak = a + static_cast<std::ptrdiff_t>(k0) * lda;
    const float* bk = BColMajor ? b + k0 : b + static_cast<std::ptrdiff_t>(k0) * bs;
    for (int i0 = 0; i0 < M; i0 += kMr) {
      const int rows = std::min(kMr, M - i0);
      const int mv = rows > 16 ? 2 : 1;
      const int rem = rows - 16 * (mv - 1);
      const __mmask16 mask = static_cast<__mmask16>(rem == 16 ? 0xFFFF : (1u << rem) - 1u);
      const float* ai = ak + i0;
      float* ci = c + i0;
      const float* auxi = aux == nullptr ? nullptr : (ep == GemmEpilogue::kReluMask ? aux + i0 : aux + i0);
      for (int j0 = 0; j0 < N; j0 += kNr) {
        const int cols = std::min(kNr, N - j0);
        const float* bj = BColMajor ? bk + static_cast<std::ptrdiff_t>(j0) * bs : bk + j0;
        float* cj = ci + static_cast<std::ptrdiff_t>(j0) * ldc;
        const float* auxj = ep == GemmEpilogue::kReluMask ? auxi + static_cast<std::ptrdiff_t>(j0) * ldc : auxi;
        if (mv == 2)
          t2[static_cast<std::size_t>(cols - 1)](kn, ai, lda, bj, bs, cj, ldc, ep, auxj, mask, load_c, final);
        else
          t1[static_cast<std::size_t>(cols - 1)](kn, ai, lda, bj, bs, cj, ldc, ep, auxj, mask, load_c, final);
      }
    }
  }
}

#endif  // F1OPE_NN_AVX512

// Portable fallback with the same summation order (one sequential chain over k per element).
[[maybe_unused]] void gemm_scalar(int M, int N, int K, const float* a, std::ptrdiff_t lda, const float* b, std::ptrdiff_t b_k,
                 std::ptrdiff_t b_j, float* c, std::ptrdiff_t ldc, GemmEpilogue ep, const float* aux) {
  for (int j = 0; j < N; ++j)
    for (int i = 0; i < M; ++i) {
      float& y = c[j * ldc + i];
      float s = ep == GemmEpilogue::kAccumulate ? y : 0.0f;
      for (int k = 0; k < K; ++k) s += a[k * lda + i] * b[k * b_k + j * b_j];
      switch (ep) {
        case GemmEpilogue::kStore:
        case GemmEpilogue::kAccumulate: y = s; break;
        case GemmEpilogue::kBias: y = s + aux[i]; break;
        case GemmEpilogue::kBiasRelu: y = std::max(s + aux[i], 0.0f); break;
        case GemmEpilogue::kReluMask: y = aux[j * ldc + i] > 0.0f ? s : 0.0f; break;
      }
    }
}

}  // namespace

void gemm(int M, int N, int K, const float* a, std::ptrdiff_t lda, const float* b, std::ptrdiff_t b_k,
          std::ptrdiff_t b_j, float* c, std::ptrdiff_t ldc, GemmEpilogue ep, const float* aux) {
  if (M <= 0 || N <= 0) return;
#ifdef F1OPE_NN_AVX512
  if (b_k == 1)
    gemm_avx512<true>(M, N, K, a, lda, b, b_j, c, ldc, ep, aux);
  else
    gemm_avx512<false>(M, N, K, a, lda, b, b_k, c, ldc, ep, aux);
#else
  gemm_scalar(M, N, K, a, lda, b, b_k, b_j, c, ldc, ep, aux);
#endif
}

void transpose(int rows, int cols, const float* in, float* out, std::ptrdiff_t ldo) {
  int j0 = 0;
#ifdef F1OPE_NN_AVX512
  // 8 x 8 register transposes (unpack / shuffle / lane permute).
  for (; j0 + 8 <= cols; j0 += 8) {
    int i0 = 0;
    for (; i0 + 8 <= rows; i0 += 8) {
      __m256 r[8], t[8];
      for (int c = 0; c < 8; ++c) r[c] = _mm256_loadu_ps(in + static_cast<std::ptrdiff_t>(j0 + c) * rows + i0);
      for (int c = 0; c < 8; c += 2) {
        t[c] = _mm256_unpacklo_ps(r[c], r[c + 1]);
        t[c + 1] = _mm256_unpackhi_ps(r[c], r[c + 1]);
      }
      for (int c = 0; c < 8; c += 4) {
        r[c] = _mm256_shuffle_ps(t[c], t[c + 2], _MM_SHUFFLE(1, 0, 1, 0));
        r[c + 1] = _mm256_shuffle_ps(t[c], t[c + 2], _MM_SHUFFLE(3, 2, 3, 2));
        r[c + 2] = _mm256_shuffle_ps(t[c + 1], t[c + 3], _MM_SHUFFLE(1, 0, 1, 0));
        r[c + 3] = _mm256_shuffle_ps(t[c + 1], t[c + 3], _MM_SHUFFLE(3, 2, 3, 2));
      }
      for (int c = 0; c < 4; ++c) {
        _mm256_storeu_ps(out + (i0 + c) * ldo + j0, _mm256_permute2f128_ps(r[c], r[c + 4], 0x20));
        _mm256_storeu_ps(out + (i0 + c + 4) * ldo + j0,
                         _mm256_permute2f128_ps(r[c], r[c + 4], 0x31));
      }
    }
    for (int j = j0; j < j0 + 8; ++j)
      for (int i = i0; i < rows; ++i)
        out[i * ldo + j] = in[static_cast<std::ptrdiff_t>(j) * rows + i];
  }
#endif
  for (int j = j0; j < cols; ++j)
    for (int i = 0; i < rows; ++i)
      out[i * ldo + j] = in[static_cast<std::ptrdiff_t>(j) * rows + i];
}

bool gemm_is_vectorized() {
#ifdef F1OPE_NN_AVX512
  return true;
#else
  return false;
#endif
}

}  // namespace f1ope::nn::detail
