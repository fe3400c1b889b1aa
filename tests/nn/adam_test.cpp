// Adam / AdamW: one and two steps against hand-computed values, weight decay variants, state
// keyed by slots, option validation and errors.
#include "f1ope/nn/adam.hpp"

#include <gtest/gtest.h>

#include <cmath>

#include "f1ope/core/error.hpp"
#include "support/test_util.hpp"

namespace f1ope::nn {
namespace {

// Textbook Adam (Kingma & Ba, Alg. 1) in double, written independently of the implementation:
// m_hat = m / (1 - b1^t), v_hat = v / (1 - b2^t), p -= lr m_hat / (sqrt(v_hat) + eps).
struct RefAdam {
  double lr, b1 = 0.9, b2 = 0.999, eps = 1e-8, wd = 0.0;
  bool decoupled = false;
  double m = 0, v = 0;
  int t = 0;
  double step(double p, double g) {
    ++t;
    if (decoupled)
      p -= lr * wd * p;
    else
      g += wd * p;
    m = b1 * m + (1 - b1) * g;
    v = b2 * v + (1 - b2) * g * g;
    const double mh = m / (1 - std::pow(b1, t)), vh = v / (1 - std::pow(b2, t));
    return p - lr * mh / (std::sqrt(vh) + eps);
  }
};

TEST(Adam, OneAndTwoStepsByHand) {
  AdamOptions o;
  o.lr = 0.1;
  const Adam adam(o);
  VectorXf p(1), g(1);
  p << 1.0f;
  AdamState s(1);
  // Step 1: m = 0.05, v = 0.00025, m_hat = 0.5, v_hat = 0.25 -> p = 1 - 0.1 * 0.5 / (0.5 + 1e-8).
  g << 0.5f;
  adam.step(p, g, s);
  EXPECT_NEAR(p(0), 1.0 - 0.1 * 0.5 / (0.5 + 1e-8), 1e-7);
  EXPECT_NEAR(s.m()(0), 0.05, 1e-8);
  EXPECT_NEAR(s.v()(0), 0.00025, 1e-10);
  // Step 2, g = -0.25: m = 0.045 - 0.025 = 0.02, v = 0.00024975 + 0.0000625 = 0.00031225,
  // m_hat = 0.02 / 0.19, v_hat = 0.00031225 / 0.001999 -> p = 0.9 - 0.1 * 0.105263 / 0.395225.
  g << -0.25f;
  adam.step(p, g, s);
  EXPECT_NEAR(s.m()(0), 0.02, 1e-8);
  EXPECT_NEAR(s.v()(0), 0.00031225, 1e-10);
  const double expect2 = 0.9 - 0.1 * (0.02 / 0.19) / (std::sqrt(0.00031225 / 0.001999) + 1e-8);
  EXPECT_NEAR(p(0), expect2, 2e-7);
  EXPECT_NEAR(p(0), 0.873366, 1e-6);
  EXPECT_EQ(s.step_count(), 2);
}

TEST(Adam, EpsIsOutsideTheSquareRoot) {
  // With a tiny gradient the first step is lr * g / (|g| + eps): eps outside the sqrt gives
  // 1e-8 / (1e-8 + 1e-8) = 0.5 lr; inside (sqrt(g^2 + eps)) it would be ~1e-4 lr.
  AdamOptions o;
  o.lr = 1.0;
  const Adam adam(o);
  VectorXf p = VectorXf::Zero(1), g = VectorXf::Constant(1, 1e-8f);
  AdamState s(1);
  adam.step(p, g, s);
  EXPECT_NEAR(p(0), -0.5, 1e-6);
}

TEST(Adam, L2AndDecoupledWeightDecayMatchReference) {
  for (bool decoupled : {false, true}) {
    AdamOptions o;
    o.lr = 0.01;
    o.weight_decay = 0.5;
    o.decoupled_weight_decay = decoupled;
    const Adam adam(o);
    RefAdam ref{0.01};
    ref.wd = 0.5;
    ref.decoupled = decoupled;
    VectorXf p(1), g(1);
    p << 2.0f;
    double pr = 2.0;
    AdamState s(1);
    const float grads[3] = {0.3f, -0.1f, 0.7f};
    for (float gi : grads) {
      g << gi;
      adam.step(p, g, s);
      pr = ref.step(pr, gi);
      EXPECT_NEAR(p(0), pr, 1e-6) << (decoupled ? "AdamW" : "Adam");
    }
  }
  // One AdamW step by hand: p = 2 (1 - 0.01 * 0.5) = 1.99, then minus lr * sign(g) ~ 0.01.
  AdamOptions o;
  o.lr = 0.01;
  o.weight_decay = 0.5;
  o.decoupled_weight_decay = true;
  VectorXf p = VectorXf::Constant(1, 2.0f), g = VectorXf::Constant(1, 0.3f);
  AdamState s(1);
  Adam(o).step(p, g, s);
  EXPECT_NEAR(p(0), 1.99 - 0.01 * 0.3 / (0.3 + 1e-8), 1e-6);
  // The same step as Adam (L2): g' = 0.3 + 0.5 * 2 = 1.3, p = 2 - 0.01.
  o.decoupled_weight_decay = false;
  p << 2.0f;
  AdamState s2(1);
  Adam(o).step(p, g, s2);
  EXPECT_NEAR(p(0), 2.0 - 0.01 * 1.3 / (1.3 + 1e-8), 1e-6);
}

TEST(Adam, LargeVectorElementwiseAndZeroGradient) {
  // Above the parallel threshold; every entry must follow the scalar reference independently.
  const Eigen::Index n = 100000;
  VectorXf p(n), g(n);
  for (Eigen::Index i = 0; i < n; ++i) {
    p(i) = static_cast<float>(i % 7) - 3.0f;
    g(i) = (i % 5 == 0) ? 0.0f : static_cast<float>((i % 11) - 5) * 0.1f;
  }
  const VectorXf p0 = p;
  AdamOptions o;
  o.lr = 0.05;
  AdamState s(n);
  Adam(o).step(p, g, s);
  for (Eigen::Index i = 0; i < n; i += 997) {
    RefAdam ref{0.05};
    EXPECT_NEAR(p(i), ref.step(p0(i), g(i)), 1e-6) << i;
  }
  EXPECT_EQ(p(0), p0(0));  // zero gradient, no decay: no move
}

TEST(Adam, MlpStepChecksSlotLayout) {
  Mlp net(MlpShape{2, {3}, 1}, 1);
  AdamState s(net);
  const VectorXf g = VectorXf::Ones(net.num_params());
  const VectorXf p0 = net.params();
  Adam().step(net, g, s);
  EXPECT_TRUE(((p0 - net.params()).array() > 0).all());
  Mlp other(MlpShape{4, {2}, 1}, 1);  // 13 parameters as well, other slots
  ASSERT_EQ(other.num_params(), net.num_params());
  EXPECT_THROW_MSG(Adam().step(other, g, s), ShapeError, "[f1ope.nn.E012]");
  VectorXf short_g(3);
  EXPECT_THROW_MSG(Adam().step(net, short_g, s), ShapeError, "[f1ope.nn.E011] Adam::step: params 13, grad 3");
  // A copied network (reallocated storage) keeps working with the same state: keyed by slot.
  Mlp copy = net;
  Adam().step(copy, g, s);
  EXPECT_EQ(s.step_count(), 2);
}

TEST(AdamOptions, Validation) {
  std::string err;
  AdamOptions o;
  EXPECT_TRUE(o.validate(&err));
  o.beta2 = 1.0;
  EXPECT_FALSE(o.validate(&err));
  EXPECT_EQ(err, "Invalid configuration. AdamOptions::beta2 = 1. Violated constraint: beta2 in [0, 1)");
  EXPECT_THROW_MSG(Adam{o}, ConfigError, "[f1ope.nn.E010] Invalid configuration. AdamOptions::beta2");
  o = AdamOptions{};
  o.lr = -1;
  EXPECT_THROW_MSG(Adam{o}, ConfigError, "AdamOptions::lr = -1");
  o = AdamOptions{};
  o.eps = 0;
  EXPECT_THROW_MSG(Adam{o}, ConfigError, "AdamOptions::eps");
  o = AdamOptions{};
  o.weight_decay = -1e-4;
  EXPECT_THROW_MSG(Adam{o}, ConfigError, "AdamOptions::weight_decay");
}

}  // namespace
}  // namespace f1ope::nn
