// AVX2 + FMA variant of the nn kernels (kernels/kernels.hpp): the kernel sources compiled in namespace
// isa_avx2 under a target pragma placed after every include.
#include "nn/kernels/variant_prelude.hpp"

#if F1OPE_NN_X86
#define F1OPE_NN_ISA_NS isa_avx2
#define F1OPE_NN_ISA_NAME "avx2"
#define F1OPE_NN_TABLE_FN kernels_avx2
#define F1OPE_NN_FAST_GEMM 1

#if defined(__clang__)
#pragma clang attribute push(__attribute__((target("avx2,fma"))), apply_to = function)
#else
#pragma GCC push_options
#pragma GCC target("avx2,fma")
#endif
#include "nn/detail/simd.hpp"
#include "nn/kernels/gemm.inc"
#include "nn/kernels/mlp.inc"
#include "nn/kernels/adam.inc"
#include "nn/kernels/fused.inc"
#if defined(__clang__)
#pragma clang attribute pop
#else
#pragma GCC pop_options
#endif
#include "nn/kernels/table.inc"
#else
namespace f1ope::nn::detail {
const KernelTable* kernels_avx2() { return nullptr; }
}  // namespace f1ope::nn::detail
#endif
