// The kernel table of one variant (included by kernels/variant_*.cpp after its target region: the
// table itself is built with the baseline instruction set, so asking for it is safe on any CPU).
namespace f1ope::nn::detail {

const KernelTable* F1OPE_NN_TABLE_FN() {
  namespace k = ::f1ope::nn::F1OPE_NN_ISA_NS;
  static const KernelTable table = {
      F1OPE_NN_ISA_NAME,
#ifdef F1OPE_NN_FAST_GEMM
      true,
#else
      false,
#endif
#ifdef F1OPE_NN_AVX512
      true,
#else
      false,
#endif
      &k::detail::gemm,
      &k::detail::transpose,
      &k::forward,
      &k::backward,
      &k::soft_update_range,
      &k::adam_update_range,
#ifdef F1OPE_NN_FAST_GEMM
      &k::detail::size_fused_workspace,
      &k::detail::fused_transpose_own,
      &k::detail::fused_forward_hidden,
      &k::detail::fused_forward_top,
      &k::detail::fused_backward_panel,
      &k::detail::fused_zero_step,
#else
      nullptr, nullptr, nullptr, nullptr, nullptr, nullptr,
#endif
  };
  return &table;
}

}  // namespace f1ope::nn::detail
