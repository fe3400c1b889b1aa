// Run-time selection of the nn kernel path (kernels/kernels.hpp) and the dispatching GEMM entry
// points.
#include <cstdlib>
#include <string>

#include "f1ope/core/error.hpp"
#include "f1ope/nn/cpu_dispatch.hpp"
#include "nn/kernels/kernels.hpp"

namespace f1ope::nn::detail {

namespace {

bool cpu_has_avx2_fma() {
#if defined(__x86_64__) && (defined(__GNUC__) || defined(__clang__))
  __builtin_cpu_init();
  return __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma");
#else
  return false;
#endif
}

bool cpu_has_avx512() {
#if defined(__x86_64__) && (defined(__GNUC__) || defined(__clang__))
  __builtin_cpu_init();
  return cpu_has_avx2_fma() && __builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512dq") &&
         __builtin_cpu_supports("avx512bw") && __builtin_cpu_supports("avx512vl");
#else
  return false;
#endif
}

// The best variant the CPU runs, capped by F1OPE_SIMD (avx512 | avx2 | portable).
const KernelTable& select_kernels() {
  int cap = 2;  // 2 avx512, 1 avx2, 0 portable
  if (const char* env = std::getenv("F1OPE_SIMD"); env && *env) {
    const std::string v = env;
    if (v == "avx512")
      cap = 2;
    else if (v == "avx2")
      cap = 1;
    else if (v == "portable")
      cap = 0;
    else
      F1OPE_THROW(ConfigError, "nn.E1001", "environment variable F1OPE_SIMD='", v,
                  "': expected avx512, avx2 or portable (the highest kernel path to use)");
  }
  if (cap >= 2 && kernels_avx512() && cpu_has_avx512()) return *kernels_avx512();
  if (cap >= 1 && kernels_avx2() && cpu_has_avx2_fma()) return *kernels_avx2();
  return *kernels_portable();
}

}  // namespace

const KernelTable& kernels() {
  static const KernelTable& table = select_kernels();
  return table;
}

void gemm(int M, int N, int K, const float* a, std::ptrdiff_t lda, const float* b, std::ptrdiff_t b_k,
          std::ptrdiff_t b_j, float* c, std::ptrdiff_t ldc, GemmEpilogue ep, const float* aux) {
  kernels().gemm(M, N, K, a, lda, b, b_k, b_j, c, ldc, ep, aux);
}

void transpose(int rows, int cols, const float* in, float* out, std::ptrdiff_t ldo) {
  kernels().transpose(rows, cols, in, out, ldo);
}

bool gemm_is_vectorized() { return kernels().vectorized; }

}  // namespace f1ope::nn::detail

namespace f1ope::nn {

const char* kernel_path() { return detail::kernels().name; }

bool train_step_is_feature_parallel() { return detail::kernels().feature_parallel; }

}  // namespace f1ope::nn
