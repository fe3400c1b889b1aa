#include "f1ope/core/rng.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

using f1ope::Rng;

TEST(Rng, SameSeedSameStream) {
  Rng a(7), b(7);
  for (int i = 0; i < 100; ++i) EXPECT_EQ(a.next_u64(), b.next_u64());
}

TEST(Rng, DerivedSeedsDiffer) {
  EXPECT_NE(f1ope::derive_seed(1, 0), f1ope::derive_seed(1, 1));
  EXPECT_NE(f1ope::derive_seed(1, 0), f1ope::derive_seed(2, 0));
  EXPECT_EQ(f1ope::derive_seed(5, 3, 4), f1ope::derive_seed(f1ope::derive_seed(5, 3), 4));
}

TEST(Rng, UniformAndNormalMoments) {
  Rng r(123);
  const int n = 200000;
  double su = 0, sn = 0, sn2 = 0;
  for (int i = 0; i < n; ++i) {
    const double u = r.uniform();
    ASSERT_GE(u, 0.0);
    ASSERT_LT(u, 1.0);
    su += u;
    const double z = r.normal();
    sn += z;
    sn2 += z * z;
  }
  EXPECT_NEAR(su / n, 0.5, 0.005);
  EXPECT_NEAR(sn / n, 0.0, 0.01);
  EXPECT_NEAR(sn2 / n, 1.0, 0.01);
}

TEST(Rng, UniformIndexCoversRange) {
  Rng r(9);
  std::vector<int> count(7, 0);
  for (int i = 0; i < 7000; ++i) ++count[r.uniform_index(7)];
  for (int c : count) EXPECT_NEAR(c, 1000, 150);
}
