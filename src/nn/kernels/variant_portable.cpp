// Portable variant of the nn kernels (kernels/kernels.hpp): Eigen's products and scalar loops,
// compiled for the library's baseline instruction set; runs on any CPU.
#include "nn/kernels/variant_prelude.hpp"

#define F1OPE_NN_ISA_NS isa_portable
#define F1OPE_NN_ISA_NAME "portable"
#define F1OPE_NN_TABLE_FN kernels_portable
#include "nn/kernels/gemm.inc"
#include "nn/kernels/mlp.inc"
#include "nn/kernels/adam.inc"
#include "nn/kernels/table.inc"
