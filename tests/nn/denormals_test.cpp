// ScopedFlushDenormals: denormal results flush to zero inside the scope, and the previous MXCSR
// modes come back afterwards.
#include "f1ope/nn/denormals.hpp"

#include <gtest/gtest.h>

#include <cfloat>

namespace f1ope::nn {
namespace {

float product(float a, float b) {
  volatile float x = a, y = b;  // keep the multiply at run time
  return x * y;
}

TEST(ScopedFlushDenormals, FlushesAndRestores) {
#ifndef F1OPE_HAVE_MXCSR
  GTEST_SKIP() << "no MXCSR on this architecture";
#else
  ASSERT_FALSE(ScopedFlushDenormals::active());
  const float tiny = FLT_MIN;                 // smallest normal
  EXPECT_GT(product(tiny, 0.25f), 0.0f);      // a denormal result without FTZ
  {
    ScopedFlushDenormals ftz;
    EXPECT_TRUE(ScopedFlushDenormals::active());
    EXPECT_EQ(product(tiny, 0.25f), 0.0f);    // FTZ: denormal result -> 0
    volatile float denormal = 0.0f;
    {
      // DAZ: a denormal input reads as zero. Build one bitwise (arithmetic would flush it).
      const unsigned int bits = 0x00200000u;  // 2^-127 * 0.25 region, exponent 0
      float d;
      static_assert(sizeof d == sizeof bits);
      __builtin_memcpy(&d, &bits, 4);
      denormal = d;
    }
    EXPECT_EQ(product(denormal, 1.0f), 0.0f);
    {
      ScopedFlushDenormals nested;
      EXPECT_TRUE(ScopedFlushDenormals::active());
    }
    EXPECT_TRUE(ScopedFlushDenormals::active());  // the nested scope restored "on"
  }
  EXPECT_FALSE(ScopedFlushDenormals::active());
  EXPECT_GT(product(tiny, 0.25f), 0.0f);
#endif
}

}  // namespace
}  // namespace f1ope::nn
