// GEMM kernels of one instruction-set variant (included by kernels/variant_*.cpp inside its
// target region; see kernels/kernels.hpp). Every C element is one sequential FMA chain over k.
namespace f1ope::nn::F1OPE_NN_ISA_NS::detail {
using namespace ::f1ope::nn::detail;

namespace {

#ifdef F1OPE_NN_FAST_GEMM

using V = Simd::V;
using Mask = Simd::Mask;
constexpr int kW = Simd::kWidth;
constexpr int kMr = 2 * kW;      // rows of a register block (2 vectors)
constexpr int kNr = Simd::kNr;   // columns of a register block
constexpr int kKc = 256;  // k-panel depth (measured: 256 beats 128 and 64 on the 256 x 256 x 128 shapes)

// One kMr x kNr (or smaller) block of C over the k range of `a`/`b`. MV = number of kW-row
// vectors, the last one holding `rem` rows (masked loads and stores when Tail; AVX2's masked
// loads cost 3-7 % of the kernel rate when used for full vectors). load_c: continue the partial
// sums stored in C; final: apply the epilogue.
template <int MV, int NR, bool BColMajor, bool Tail>
inline void block(int K, const float* a, std::ptrdiff_t lda, const float* b, std::ptrdiff_t bs, float* c,
                  std::ptrdiff_t ldc, GemmEpilogue ep, const float* aux, int rem, bool load_c, bool final) {
  const Mask mask = Simd::mask(rem);
  V acc[MV][NR];
  if (load_c) {
#pragma GCC unroll 12
    for (int j = 0; j < NR; ++j)
#pragma GCC unroll 2
      for (int v = 0; v < MV; ++v)
        acc[v][j] = Tail && v + 1 == MV ? Simd::load(c + j * ldc + kW * v, mask) : Simd::load(c + j * ldc + kW * v);
  } else {
#pragma GCC unroll 12
    for (int j = 0; j < NR; ++j)
#pragma GCC unroll 2
      for (int v = 0; v < MV; ++v) acc[v][j] = Simd::zero();
  }
#pragma GCC unroll 2  // measured: ~8% faster training step than no unrolling (4 is not better)
  for (int k = 0; k < K; ++k) {
    const float* ak = a + k * lda;
    V av[MV];
#pragma GCC unroll 2
    for (int v = 0; v < MV; ++v) av[v] = Tail && v + 1 == MV ? Simd::load(ak + kW * v, mask) : Simd::load(ak + kW * v);
#pragma GCC unroll 12
    for (int j = 0; j < NR; ++j) {
      const V bb = Simd::broadcast(BColMajor ? b[j * bs + k] : b[k * bs + j]);
#pragma GCC unroll 2
      for (int v = 0; v < MV; ++v) acc[v][j] = Simd::fmadd(av[v], bb, acc[v][j]);
    }
  }
  if (final && (ep == GemmEpilogue::kBias || ep == GemmEpilogue::kBiasRelu)) {
#pragma GCC unroll 2
    for (int v = 0; v < MV; ++v) {
      const V bias = Tail && v + 1 == MV ? Simd::load(aux + kW * v, mask) : Simd::load(aux + kW * v);
#pragma GCC unroll 12
      for (int j = 0; j < NR; ++j) {
        acc[v][j] = Simd::add(acc[v][j], bias);
        if (ep == GemmEpilogue::kBiasRelu) acc[v][j] = Simd::max(acc[v][j], Simd::zero());
      }
    }
  }
  if (final && ep == GemmEpilogue::kReluMask) {
#pragma GCC unroll 12
    for (int j = 0; j < NR; ++j)
#pragma GCC unroll 2
      for (int v = 0; v < MV; ++v) {
        const float* xp = aux + j * ldc + kW * v;
        const V x = Tail && v + 1 == MV ? Simd::load(xp, mask) : Simd::load(xp);
        acc[v][j] = Simd::keep_where_positive(x, acc[v][j]);
      }
  }
#pragma GCC unroll 12
  for (int j = 0; j < NR; ++j)
#pragma GCC unroll 2
    for (int v = 0; v < MV; ++v) {
      float* cp = c + j * ldc + kW * v;
      if (Tail && v + 1 == MV)
        Simd::store(cp, acc[v][j], mask);
      else
        Simd::store(cp, acc[v][j]);
    }
}

template <int MV, bool BColMajor>
using BlockFn = void (*)(int, const float*, std::ptrdiff_t, const float*, std::ptrdiff_t, float*, std::ptrdiff_t,
                         GemmEpilogue, const float*, int, bool, bool);

template <int MV, bool BColMajor, bool Tail, int... NR>
constexpr auto make_table(std::integer_sequence<int, NR...>) {
  return std::array<BlockFn<MV, BColMajor>, sizeof...(NR)>{&block<MV, NR + 1, BColMajor, Tail>...};
}

// Row-major B of one k panel (kn x N, row stride bs) copied into kNr-column strips, each kn x kNr
// row-major (zero-padded): a register block then reads kNr consecutive floats per k instead of
// touching kn cache lines for kNr floats each (weight gradients: the panel is reused by every row
// block). Thread-local, grown on demand.
const float* pack_row_major_panel(int kn, int N, const float* b, std::ptrdiff_t bs) {
  thread_local std::vector<float> buf;
  const int strips = (N + kNr - 1) / kNr;
  buf.resize(static_cast<std::size_t>(strips) * kNr * kn);
  float* out = buf.data();
  for (int s = 0; s < strips; ++s) {
    const int j0 = s * kNr, cols = std::min(kNr, N - j0);
    for (int k = 0; k < kn; ++k, out += kNr) {
      const float* row = b + k * bs + j0;
      for (int j = 0; j < kNr; ++j) out[j] = j < cols ? row[j] : 0.0f;
    }
  }
  return buf.data();
}

template <bool BColMajor>
void gemm_simd(int M, int N, int K, const float* a, std::ptrdiff_t lda, const float* b, std::ptrdiff_t bs,
               float* c, std::ptrdiff_t ldc, GemmEpilogue ep, const float* aux) {
  static constexpr auto t1 = make_table<1, BColMajor, true>(std::make_integer_sequence<int, kNr>{});
  static constexpr auto t2 = make_table<2, BColMajor, true>(std::make_integer_sequence<int, kNr>{});
  static constexpr auto f1 = make_table<1, BColMajor, false>(std::make_integer_sequence<int, kNr>{});
  static constexpr auto f2 = make_table<2, BColMajor, false>(std::make_integer_sequence<int, kNr>{});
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
    std::ptrdiff_t bsk = bs;  // B's stride within this k panel
    if (!BColMajor && Simd::kPackRowMajorB) {
      bk = pack_row_major_panel(kn, N, bk, bs);
      bsk = kNr;
    }
    for (int i0 = 0; i0 < M; i0 += kMr) {
      const int rows = std::min(kMr, M - i0);
      const int mv = rows > kW ? 2 : 1;
      const int rem = rows - kW * (mv - 1);
      const float* ai = ak + i0;
      float* ci = c + i0;
      const float* auxi = aux == nullptr ? nullptr : aux + i0;
      for (int j0 = 0; j0 < N; j0 += kNr) {
        const int cols = std::min(kNr, N - j0);
        const float* bj = BColMajor                ? bk + static_cast<std::ptrdiff_t>(j0) * bs
                          : Simd::kPackRowMajorB ? bk + static_cast<std::ptrdiff_t>(j0) * kn
                                                 : bk + j0;
        float* cj = ci + static_cast<std::ptrdiff_t>(j0) * ldc;
        const float* auxj = ep == GemmEpilogue::kReluMask ? auxi + static_cast<std::ptrdiff_t>(j0) * ldc : auxi;
        const auto& table = rem == kW ? (mv == 2 ? f2 : f1) : (mv == 2 ? t2 : t1);
        table[static_cast<std::size_t>(cols - 1)](kn, ai, lda, bj, bsk, cj, ldc, ep, auxj, rem, load_c, final);
      }
    }
  }
}

#endif  // F1OPE_NN_FAST_GEMM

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
          std::ptrdiff_t b_j, float* c, std::ptrdiff_t ldc, GemmEpilogue ep, const float* aux = nullptr) {
  if (M <= 0 || N <= 0) return;
#ifdef F1OPE_NN_FAST_GEMM
  if (b_k == 1)
    gemm_simd<true>(M, N, K, a, lda, b, b_j, c, ldc, ep, aux);
  else
    gemm_simd<false>(M, N, K, a, lda, b, b_k, c, ldc, ep, aux);
#else
  gemm_scalar(M, N, K, a, lda, b, b_k, b_j, c, ldc, ep, aux);
#endif
}

void transpose(int rows, int cols, const float* in, float* out, std::ptrdiff_t ldo) {
  int j0 = 0;
#ifdef F1OPE_NN_FAST_GEMM
  // 8 x 8 AVX register transposes (unpack / shuffle / lane permute).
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

}  // namespace f1ope::nn::F1OPE_NN_ISA_NS::detail
