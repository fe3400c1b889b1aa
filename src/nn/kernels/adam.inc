// Adam::update_range of one instruction-set variant (included by kernels/variant_*.cpp).
namespace f1ope::nn::F1OPE_NN_ISA_NS {

void adam_update_range(const AdamStepScalars& c, float* params, const float* grad, float* m, float* v,
                       Eigen::Index off, Eigen::Index len) {
#ifdef F1OPE_NN_FAST_GEMM
  // One arithmetic sequence (`lanes`) for every entry, full vectors and the masked tail alike, so
  // the result of an entry cannot depend on where a range starts or ends (the fused step's ranges
  // depend on the thread count; Eigen's scalar peeling would be contracted differently from its
  // packets). Only the tail uses masked loads/stores (slow on AVX2).
  using Simd = detail::Simd;
  float* P = params + off;
  const float* G = grad + off;
  float* M = m + off;
  float* V = v + off;
  const Simd::V one_minus_b1 = Simd::broadcast(c.one_minus_b1), b2 = Simd::broadcast(c.b2),
                one_minus_b2 = Simd::broadcast(c.one_minus_b2), step_size = Simd::broadcast(c.step_size),
                sqrt_bc2 = Simd::broadcast(c.sqrt_bc2), eps = Simd::broadcast(c.eps), wd = Simd::broadcast(c.wd),
                decay = Simd::broadcast(c.decay);
  auto lanes = [&](Simd::V& p, Simd::V g, Simd::V& m, Simd::V& v) {
    if (c.decoupled)
      p = Simd::mul(p, decay);  // AdamW: p *= 1 - lr * wd
    else
      g = Simd::add(g, Simd::mul(wd, p));  // Adam: L2 weight decay in the gradient, g' = g + wd p
    m = Simd::add(m, Simd::mul(one_minus_b1, Simd::sub(g, m)));  // torch: exp_avg.lerp_(grad, 1 - beta1)
    v = Simd::add(Simd::mul(b2, v), Simd::mul(one_minus_b2, Simd::mul(g, g)));
    const Simd::V denom = Simd::add(Simd::div(Simd::sqrt(v), sqrt_bc2), eps);
    p = Simd::sub(p, Simd::div(Simd::mul(step_size, m), denom));
  };
  Eigen::Index i = 0;
  for (; i + Simd::kWidth <= len; i += Simd::kWidth) {
    Simd::V p = Simd::load(P + i), m = Simd::load(M + i), v = Simd::load(V + i);
    lanes(p, Simd::load(G + i), m, v);
    Simd::store(P + i, p);
    Simd::store(M + i, m);
    Simd::store(V + i, v);
  }
  if (i < len) {
    const Simd::Mask k = Simd::mask(static_cast<int>(len - i));
    Simd::V p = Simd::load(P + i, k), m = Simd::load(M + i, k), v = Simd::load(V + i, k);
    lanes(p, Simd::load(G + i, k), m, v);
    Simd::store(P + i, p, k);
    Simd::store(M + i, m, k);
    Simd::store(V + i, v, k);
  }
#else
  // Vectorised Eigen array expressions (a scalar loop with std::sqrt does not vectorise without
  // -fno-math-errno). Elementwise, so the range split and the thread split cannot change the result.
  Eigen::Map<Eigen::ArrayXf> P(params + off, len);
  const Eigen::Map<const Eigen::ArrayXf> G(grad + off, len);
  Eigen::Map<Eigen::ArrayXf> M(m + off, len);
  Eigen::Map<Eigen::ArrayXf> V(v + off, len);
  if (c.decoupled) {
    P *= c.decay;                     // AdamW: p *= 1 - lr * wd
    M += c.one_minus_b1 * (G - M);  // torch: exp_avg.lerp_(grad, 1 - beta1)
    V = c.b2 * V + c.one_minus_b2 * G.square();
  } else {
    // Adam: L2 weight decay in the gradient, g' = g + wd p.
    M += c.one_minus_b1 * ((G + c.wd * P) - M);
    V = c.b2 * V + c.one_minus_b2 * (G + c.wd * P).square();
  }
  P -= c.step_size * M / (V.sqrt() / c.sqrt_bc2 + c.eps);
#endif
}

}  // namespace f1ope::nn::F1OPE_NN_ISA_NS
