// Which kernel path the nn core runs on this CPU. The library is compiled once with three variants
// of its kernels (AVX-512, AVX2 + FMA, portable) and picks the best one the CPU supports at the
// first use (a lower one when the environment variable F1OPE_SIMD names it). Nothing in the
// public headers depends on the includer's compiler flags. Results are bit-identical for any
// thread count on one path; which paths give which bits: docs/cpu_dispatch.md.
#pragma once

namespace f1ope::nn {

/// "avx512", "avx2" or "portable": the kernel path in use. Throws ConfigError nn.E1001 when
/// F1OPE_SIMD is set to anything else than these names.
const char* kernel_path();

/// True when train_step_parallel / predict_parallel run feature-parallel (the AVX-512 path), false
/// when chunk-parallel (the weight gradients are then sums of per-chunk chains in chunk order).
bool train_step_is_feature_parallel();

}  // namespace f1ope::nn
