#include "f1ope/nn/adam.hpp"

#include <omp.h>

#ifdef __AVX512F__
#include <immintrin.h>
#endif

#include <algorithm>
#include <cmath>
#include <sstream>

#include "f1ope/core/error.hpp"
#include "f1ope/nn/denormals.hpp"

namespace f1ope::nn {

bool AdamOptions::validate(std::string* error) const {
  auto fail = [&](const char* field, double value, const char* constraint) {
    if (error) {
      std::ostringstream os;
      os << "Invalid configuration. AdamOptions::" << field << " = " << value << ". Violated constraint: " << field
         << " " << constraint;
      *error = os.str();
    }
    return false;
  };
  if (!(lr >= 0.0) || !std::isfinite(lr)) return fail("lr", lr, ">= 0");
  if (!(beta1 >= 0.0 && beta1 < 1.0)) return fail("beta1", beta1, "in [0, 1)");
  if (!(beta2 >= 0.0 && beta2 < 1.0)) return fail("beta2", beta2, "in [0, 1)");
  if (!(eps > 0.0)) return fail("eps", eps, "> 0");
  if (!(weight_decay >= 0.0) || !std::isfinite(weight_decay)) return fail("weight_decay", weight_decay, ">= 0");
  return true;
}

AdamState::AdamState(Eigen::Index num_params, std::vector<ParamSlot> slots)
    : m_(VectorXf::Zero(num_params)), v_(VectorXf::Zero(num_params)), slots_(std::move(slots)) {}

Adam::Adam(AdamOptions options) : opt_(options) {
  std::string err;
  if (!opt_.validate(&err)) F1OPE_THROW(ConfigError, "nn.E010", err);
}

AdamStepScalars Adam::begin_step(Eigen::Index num_params, AdamState& s) const {
  if (num_params != s.m_.size())
    F1OPE_THROW(ShapeError, "nn.E011", "Adam::step: params/grad ", num_params, " entries, optimiser state ", s.m_.size(),
                " entries");
  ++s.t_;
  const double t = static_cast<double>(s.t_);
  AdamStepScalars c;
  // Coefficients computed in double and rounded once, as torch passes Python floats to float ops.
  c.one_minus_b1 = static_cast<float>(1.0 - opt_.beta1);
  c.b2 = static_cast<float>(opt_.beta2);
  c.one_minus_b2 = static_cast<float>(1.0 - opt_.beta2);
  const double bc1 = 1.0 - std::pow(opt_.beta1, t);
  const double bc2 = 1.0 - std::pow(opt_.beta2, t);
  // torch: step_size = lr / bc1; denom = sqrt(v) / sqrt(bc2) + eps.
  c.step_size = static_cast<float>(opt_.lr / bc1);
  c.sqrt_bc2 = static_cast<float>(std::sqrt(bc2));
  c.eps = static_cast<float>(opt_.eps);
  c.wd = static_cast<float>(opt_.weight_decay);
  c.decay = static_cast<float>(1.0 - opt_.lr * opt_.weight_decay);
  c.decoupled = opt_.decoupled_weight_decay;
  return c;
}

void Adam::update_range(const AdamStepScalars& c, float* params, const float* grad, AdamState& s, Eigen::Index off,
                        Eigen::Index len) {
#ifdef __AVX512F__
  // One instruction sequence for every entry (full vectors and the tail share the masked code),
  // so the result of an entry cannot depend on where a range starts or ends.
  float* P = params + off;
  const float* G = grad + off;
  float* M = s.m_.data() + off;
  float* V = s.v_.data() + off;
  const __m512 one_minus_b1 = _mm512_set1_ps(c.one_minus_b1), b2 = _mm512_set1_ps(c.b2),
               one_minus_b2 = _mm512_set1_ps(c.one_minus_b2), step_size = _mm512_set1_ps(c.step_size),
               sqrt_bc2 = _mm512_set1_ps(c.sqrt_bc2), eps = _mm512_set1_ps(c.eps), wd = _mm512_set1_ps(c.wd),
               decay = _mm512_set1_ps(c.decay);
  for (Eigen::Index i = 0; i < len; i += 16) {
    const __mmask16 k = len - i >= 16 ? static_cast<__mmask16>(0xFFFF) : static_cast<__mmask16>((1u << (len - i)) - 1u);
    __m512 p = _mm512_maskz_loadu_ps(k, P + i), g = _mm512_maskz_loadu_ps(k, G + i);
    __m512 m = _mm512_maskz_loadu_ps(k, M + i), v = _mm512_maskz_loadu_ps(k, V + i);
    if (c.decoupled)
      p = _mm512_mul_ps(p, decay);  // AdamW: p *= 1 - lr * wd
    else
      g = _mm512_add_ps(g, _mm512_mul_ps(wd, p));  // Adam: L2 weight decay in the gradient, g' = g + wd p
    m = _mm512_add_ps(m, _mm512_mul_ps(one_minus_b1, _mm512_sub_ps(g, m)));  // torch: exp_avg.lerp_(grad, 1 - beta1)
    v = _mm512_add_ps(_mm512_mul_ps(b2, v), _mm512_mul_ps(one_minus_b2, _mm512_mul_ps(g, g)));
    const __m512 denom = _mm512_add_ps(_mm512_div_ps(_mm512_sqrt_ps(v), sqrt_bc2), eps);
    p = _mm512_sub_ps(p, _mm512_div_ps(_mm512_mul_ps(step_size, m), denom));
    _mm512_mask_storeu_ps(P + i, k, p);
    _mm512_mask_storeu_ps(M + i, k, m);
    _mm512_mask_storeu_ps(V + i, k, v);
  }
#else
  // Vectorised Eigen array expressions (a scalar loop with std::sqrt does not vectorise without
  // -fno-math-errno). Elementwise, so the range split and the thread split cannot change the result.
  Eigen::Map<Eigen::ArrayXf> P(params + off, len);
  const Eigen::Map<const Eigen::ArrayXf> G(grad + off, len);
  Eigen::Map<Eigen::ArrayXf> M(s.m_.data() + off, len);
  Eigen::Map<Eigen::ArrayXf> V(s.v_.data() + off, len);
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

void Adam::step(Eigen::Ref<VectorXf> params, const Eigen::Ref<const VectorXf>& grad, AdamState& s) const {
  if (params.size() != s.m_.size() || grad.size() != s.m_.size())
    F1OPE_THROW(ShapeError, "nn.E011", "Adam::step: params ", params.size(), ", grad ", grad.size(),
                ", optimiser state ", s.m_.size(), " entries");
  const AdamStepScalars c = begin_step(params.size(), s);
  const Eigen::Index n = params.size();
  // Cache-sized blocks, FTZ/DAZ on every thread.
  constexpr Eigen::Index kBlock = 4096;
  const Eigen::Index nblocks = (n + kBlock - 1) / kBlock;
  float* p = params.data();
  const float* g = grad.data();
#pragma omp parallel if (n >= 65536 && !omp_in_parallel())
  {
    ScopedFlushDenormals ftz;
#pragma omp for schedule(static)
    for (Eigen::Index blk = 0; blk < nblocks; ++blk) {
      const Eigen::Index off = blk * kBlock;
      update_range(c, p, g, s, off, std::min(kBlock, n - off));
    }
  }
}

void Adam::check_layout(const Mlp& net, const AdamState& s) {
  if (!s.slots_.empty()) {
    bool same = s.slots_.size() == net.slots().size();
    for (size_t i = 0; same && i < s.slots_.size(); ++i)
      same = s.slots_[i].offset == net.slots()[i].offset && s.slots_[i].rows == net.slots()[i].rows &&
             s.slots_[i].cols == net.slots()[i].cols;
    if (!same)
      F1OPE_THROW(ShapeError, "nn.E012", "Adam::step: optimiser state was created for another slot layout than network ",
                  net.shape().to_string());
  }
}

void Adam::step(Mlp& net, const Eigen::Ref<const VectorXf>& grad, AdamState& s) const {
  check_layout(net, s);
  step(net.mutable_params(), grad, s);
}

}  // namespace f1ope::nn
