// Everything the kernel sources (kernels/*.inc) use, included by every variant BEFORE its target
// region: inline functions and templates of Eigen, the standard library and f1ope's headers are
// thereby always compiled for the baseline instruction set, whichever variant instantiates them.
#pragma once

#include <Eigen/Core>
#include <omp.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <utility>
#include <vector>

#if defined(__x86_64__) || defined(_M_X64)
#include <immintrin.h>
#define F1OPE_NN_X86 1
#else
#define F1OPE_NN_X86 0
#endif

#include "f1ope/core/error.hpp"
#include "f1ope/nn/adam.hpp"
#include "f1ope/nn/mlp.hpp"
#include "f1ope/nn/parallel.hpp"
#include "nn/detail/gemm.hpp"
#include "nn/kernels/kernels.hpp"
