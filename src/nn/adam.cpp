#include "f1ope/nn/adam.hpp"

#include <omp.h>

#include <algorithm>
#include <cmath>
#include <sstream>

#include "f1ope/core/error.hpp"
#include "f1ope/nn/denormals.hpp"
#include "nn/kernels/kernels.hpp"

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
  detail::kernels().adam_update_range(c, params, grad, s.m_.data(), s.v_.data(), off, len);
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
