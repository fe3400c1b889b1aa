// The kernel table of the nn core (internal). Each instruction-set variant
// (kernels/variant_avx512.cpp, variant_avx2.cpp, variant_portable.cpp) compiles the same kernel
// sources (gemm.inc, mlp.inc, adam.inc, fused.inc) in its own namespace F1OPE_NN_ISA_NS under its
// own target (GCC target pragma after all includes, so no inline function or template shared with
// other translation units is ever compiled for a wider instruction set) and fills one table;
// dispatch.cpp selects a table once per process from the CPU's features and the public entry
// points (nn::forward, detail::gemm, ...) call through it.
#pragma once

#include <Eigen/Core>

#include "f1ope/nn/adam.hpp"
#include "f1ope/nn/mlp.hpp"
#include "f1ope/nn/parallel.hpp"
#include "nn/detail/gemm.hpp"

namespace f1ope::nn::detail {

struct KernelTable {
  const char* name;        ///< "avx512", "avx2", "portable"
  bool vectorized;         ///< AVX-512 or AVX2 + FMA kernels (else Eigen products / scalar loops)
  bool feature_parallel;   ///< train_step_parallel runs feature-parallel on this path
  void (*gemm)(int, int, int, const float*, std::ptrdiff_t, const float*, std::ptrdiff_t, std::ptrdiff_t, float*,
               std::ptrdiff_t, GemmEpilogue, const float*);
  void (*transpose)(int, int, const float*, float*, std::ptrdiff_t);
  const MatrixXf& (*forward)(const Mlp&, const Eigen::Ref<const MatrixXf>&, MlpWorkspace&);
  void (*backward)(const Mlp&, const Eigen::Ref<const MatrixXf>&, MlpWorkspace&, Eigen::Ref<VectorXf>, bool, bool);
  void (*soft_update_range)(Mlp&, const Mlp&, float, Eigen::Index, Eigen::Index);
  void (*adam_update_range)(const AdamStepScalars&, float*, const float*, float*, float*, Eigen::Index,
                            Eigen::Index);
  // Feature-parallel phases (parallel.hpp); nullptr on the portable path.
  void (*size_fused_workspace)(const Mlp&, const ChunkPlan&, int, DataParallelWorkspace&, bool);
  void (*fused_transpose_own)(const Mlp&, DataParallelWorkspace&, int, int);
  void (*fused_forward_hidden)(const Mlp&, const Eigen::Ref<const MatrixXf>&, DataParallelWorkspace&, int, int);
  void (*fused_forward_top)(const Mlp&, const Eigen::Ref<const MatrixXf>&, const DataParallelWorkspace&, Eigen::Index,
                            int, float*, Eigen::Index);
  void (*fused_backward_panel)(Mlp&, const Eigen::Ref<const MatrixXf>&, DataParallelWorkspace&, bool,
                               const FusedUpdate*, int, int);
  void (*fused_zero_step)(Mlp&, DataParallelWorkspace&, const FusedUpdate&, int, int);
};

/// The variants' tables (nullptr for a variant not compiled on this architecture).
const KernelTable* kernels_avx512();
const KernelTable* kernels_avx2();
const KernelTable* kernels_portable();

/// The table in use: selected on the first call (dispatch.cpp).
const KernelTable& kernels();

}  // namespace f1ope::nn::detail
