// Delta-action scheme (thesis_code_differences.md §1.1): soft step values and feasible bounds, by hand.
#include "f1ope/agents/delta_action.hpp"

#include <gtest/gtest.h>

#include <cmath>

namespace {

using f1ope::agents::DeltaLimits;
using f1ope::agents::soft_delta;

TEST(DeltaAction, SoftStepValues) {
  const DeltaLimits lim;
  // 0.3 * exp(-0.1 / 0.1) = 0.3 / e = 0.110364; 0.3 * exp(-0.1) = 0.271451.
  EXPECT_NEAR(soft_delta(0.1, lim), 0.110364, 1e-6);
  EXPECT_NEAR(soft_delta(-0.1, lim), -0.110364, 1e-6);
  EXPECT_NEAR(soft_delta(1.0, lim), 0.271451, 1e-6);
  EXPECT_NEAR(soft_delta(-1.0, lim), -0.271451, 1e-6);
  // 0.3 * exp(-0.1 / 0.05) = 0.3 e^-2 = 0.0406006.
  EXPECT_NEAR(soft_delta(0.05, lim), 0.0406006, 1e-7);
  // Never above the cap, approaching it for large |d|: 0.3 e^-0.001 = 0.2997001.
  EXPECT_NEAR(soft_delta(100.0, lim), 0.2997001, 1e-7);
  EXPECT_LT(soft_delta(1e9, lim), 0.3 + 1e-15);
  // d ~ 0 counts as +1e-4: 0.3 e^-1000 = 0, with positive sign.
  EXPECT_EQ(soft_delta(0.0, lim), 0.0);
  EXPECT_FALSE(std::signbit(soft_delta(-1e-9, lim)));
  // Different M and lambda: 0.2 * exp(-0.5 / 0.5) = 0.0735759.
  DeltaLimits other;
  other.max_delta = 0.2;
  other.exp_decay = 0.5;
  EXPECT_NEAR(soft_delta(0.5, other), 0.0735759, 1e-7);
}

TEST(DeltaAction, SteerBounds) {
  const DeltaLimits lim;
  double lo, hi;
  f1ope::agents::steer_delta_bounds(0.0, lim, &lo, &hi);
  EXPECT_DOUBLE_EQ(lo, -0.3);
  EXPECT_DOUBLE_EQ(hi, 0.3);
  f1ope::agents::steer_delta_bounds(0.3, lim, &lo, &hi);  // hi = 0.4189 - 0.3
  EXPECT_DOUBLE_EQ(lo, -0.3);
  EXPECT_NEAR(hi, 0.1189, 1e-15);
  f1ope::agents::steer_delta_bounds(-0.4189, lim, &lo, &hi);  // at the left limit
  EXPECT_NEAR(lo, 0.0, 1e-15);
  EXPECT_DOUBLE_EQ(hi, 0.3);
}

TEST(DeltaAction, SpeedBounds) {
  const DeltaLimits lim;
  double lo, hi;
  f1ope::agents::speed_delta_bounds(0.5, lim, &lo, &hi);  // at v_min: [0, 0.3]
  EXPECT_DOUBLE_EQ(lo, 0.0);
  EXPECT_DOUBLE_EQ(hi, 0.3);
  f1ope::agents::speed_delta_bounds(0.6, lim, &lo, &hi);  // [-0.1, 0.3]
  EXPECT_NEAR(lo, -0.1, 1e-15);
  EXPECT_DOUBLE_EQ(hi, 0.3);
  f1ope::agents::speed_delta_bounds(4.9, lim, &lo, &hi);  // [-0.3, 0.1]
  EXPECT_DOUBLE_EQ(lo, -0.3);
  EXPECT_NEAR(hi, 0.1, 1e-15);
  f1ope::agents::speed_delta_bounds(0.1, lim, &lo, &hi);  // below 0.2 m/s: degenerate [0.3, 0.3]
  EXPECT_DOUBLE_EQ(lo, 0.3);
  EXPECT_DOUBLE_EQ(hi, 0.3);
  f1ope::agents::speed_delta_bounds(3.0, lim, &lo, &hi);
  EXPECT_DOUBLE_EQ(lo, -0.3);
  EXPECT_DOUBLE_EQ(hi, 0.3);
}

TEST(DeltaAction, NumpyClipSemantics) {
  EXPECT_EQ(f1ope::agents::np_clip(0.5, -0.3, 0.3), 0.3);
  EXPECT_EQ(f1ope::agents::np_clip(-0.5, -0.3, 0.3), -0.3);
  EXPECT_EQ(f1ope::agents::np_clip(0.1, -0.3, 0.3), 0.1);
  EXPECT_EQ(f1ope::agents::np_clip(0.1, 0.3, -0.2), -0.2);  // lo > hi -> hi, as numpy
}

}  // namespace
