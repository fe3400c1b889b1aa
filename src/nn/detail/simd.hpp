// Vector operations of the nn kernels (internal, not installed; included by the kernel variants
// src/nn/kernels/variant_*.cpp inside their target region). One type, Simd, over AVX-512
// (F1OPE_NN_AVX512) or AVX2 + FMA (F1OPE_NN_FAST_GEMM alone), in the variant's own namespace
// F1OPE_NN_ISA_NS so that the variants never share an inline definition: the GEMM register
// blocks, Adam and the Polyak update are written once against it. Every lane does the same IEEE
// operation whatever the vector width, and a range's masked tail runs the same arithmetic as its
// body, so an entry's result never depends on where a range (a thread's share) starts or ends.
// No include guard: included once per variant TU.

#ifdef F1OPE_NN_FAST_GEMM
namespace f1ope::nn::F1OPE_NN_ISA_NS::detail {

#if defined(F1OPE_NN_AVX512)
struct Simd {
  using V = __m512;
  using Mask = __mmask16;
  static constexpr int kWidth = 16;
  static constexpr int kNr = 12;  // 24 accumulators + 2 A + 1 B of 32 zmm registers
  static constexpr bool kPackRowMajorB = false;  // not measured on AVX-512: kept unpacked
  static Mask mask(int rem) { return static_cast<Mask>(rem == 16 ? 0xFFFF : (1u << rem) - 1u); }
  static V zero() { return _mm512_setzero_ps(); }
  static V load(const float* p) { return _mm512_loadu_ps(p); }
  static V load(const float* p, Mask m) { return _mm512_maskz_loadu_ps(m, p); }
  static void store(float* p, V x) { _mm512_storeu_ps(p, x); }
  static void store(float* p, V x, Mask m) { _mm512_mask_storeu_ps(p, m, x); }
  static V broadcast(float x) { return _mm512_set1_ps(x); }
  static V fmadd(V a, V b, V c) { return _mm512_fmadd_ps(a, b, c); }
  static V add(V a, V b) { return _mm512_add_ps(a, b); }
  static V sub(V a, V b) { return _mm512_sub_ps(a, b); }
  static V mul(V a, V b) { return _mm512_mul_ps(a, b); }
  static V div(V a, V b) { return _mm512_div_ps(a, b); }
  static V sqrt(V a) { return _mm512_sqrt_ps(a); }
  static V max(V a, V b) { return _mm512_max_ps(a, b); }
  static V keep_where_positive(V x, V y) {
    return _mm512_maskz_mov_ps(_mm512_cmp_ps_mask(x, zero(), _CMP_GT_OQ), y);
  }
};
#else
struct Simd {
  using V = __m256;
  using Mask = __m256i;
  static constexpr int kWidth = 8;
  static constexpr int kNr = 6;  // 12 accumulators + 2 A + 1 B of 16 ymm registers
  static constexpr bool kPackRowMajorB = true;  // measured (Zen 3): weight gradients ~20 % faster
  static Mask mask(int rem) {
    return _mm256_cmpgt_epi32(_mm256_set1_epi32(rem), _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7));
  }
  static V zero() { return _mm256_setzero_ps(); }
  static V load(const float* p) { return _mm256_loadu_ps(p); }
  static V load(const float* p, Mask m) { return _mm256_maskload_ps(p, m); }
  static void store(float* p, V x) { _mm256_storeu_ps(p, x); }
  static void store(float* p, V x, Mask m) { _mm256_maskstore_ps(p, m, x); }
  static V broadcast(float x) { return _mm256_set1_ps(x); }
  static V fmadd(V a, V b, V c) { return _mm256_fmadd_ps(a, b, c); }
  static V add(V a, V b) { return _mm256_add_ps(a, b); }
  static V sub(V a, V b) { return _mm256_sub_ps(a, b); }
  static V mul(V a, V b) { return _mm256_mul_ps(a, b); }
  static V div(V a, V b) { return _mm256_div_ps(a, b); }
  static V sqrt(V a) { return _mm256_sqrt_ps(a); }
  static V max(V a, V b) { return _mm256_max_ps(a, b); }
  static V keep_where_positive(V x, V y) {
    return _mm256_and_ps(_mm256_cmp_ps(x, zero(), _CMP_GT_OQ), y);
  }
};
#endif

}  // namespace f1ope::nn::F1OPE_NN_ISA_NS::detail
#endif
