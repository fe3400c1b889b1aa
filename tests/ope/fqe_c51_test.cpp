// C51 projection (thesis_code_differences.md §8) against hand-computed cases.
#include "f1ope/ope/fqe/c51.hpp"

#include <gtest/gtest.h>

#include "f1ope/core/error.hpp"
#include "f1ope/core/rng.hpp"
#include "support/test_util.hpp"

namespace {

using f1ope::ope::fqe::c51_project;
using f1ope::ope::fqe::softmax_columns;
using f1ope::ope::fqe::Support;
using Eigen::MatrixXf;
using Eigen::VectorXf;

// 11 atoms 0, 1, ..., 10 (dz = 1) keep the hand arithmetic readable.
const Support kSmall{0.0f, 10.0f, 11};

MatrixXf project(const VectorXf& p, float r, float disc, const Support& s = kSmall) {
  MatrixXf out(s.num_atoms, 1);
  c51_project(p, VectorXf::Constant(1, r), VectorXf::Constant(1, disc), s, out);
  return out;
}

VectorXf point_mass(int j, int K = 11) {
  VectorXf p = VectorXf::Zero(K);
  p(j) = 1.0f;
  return p;
}

TEST(C51Project, DefaultSupportIsTheThesisOne) {
  const Support s;
  EXPECT_EQ(s.num_atoms, 101);
  EXPECT_FLOAT_EQ(s.delta(), 1.0f);
  EXPECT_FLOAT_EQ(s.atom(0), 0.0f);
  EXPECT_FLOAT_EQ(s.atom(100), 100.0f);
  EXPECT_FLOAT_EQ(s.atoms()(37), 37.0f);
}

TEST(C51Project, TargetOnAnAtomKeepsAllMassThere) {
  // z = 3, r = 2, disc = 1: T z = 5 exactly -> l == u = 5 gets everything (the [l == u] term).
  const MatrixXf out = project(point_mass(3), 2.0f, 1.0f);
  for (int j = 0; j < 11; ++j) EXPECT_FLOAT_EQ(out(j, 0), j == 5 ? 1.0f : 0.0f) << j;
}

TEST(C51Project, TargetBetweenAtomsSplitsLinearly) {
  // p(2) = 0.25, p(6) = 0.75, r = 0.5, disc = 0.75:
  //   T z_2 = 0.5 + 1.5 = 2.0 -> atom 2 (on an atom);  T z_6 = 0.5 + 4.5 = 5.0 -> atom 5.
  //   With disc = 0.8: T z_2 = 2.1 -> 0.9 to 2, 0.1 to 3; T z_6 = 5.3 -> 0.7 to 5, 0.3 to 6.
  VectorXf p = VectorXf::Zero(11);
  p(2) = 0.25f;
  p(6) = 0.75f;
  const MatrixXf a = project(p, 0.5f, 0.75f);
  EXPECT_NEAR(a(2, 0), 0.25f, 1e-6f);
  EXPECT_NEAR(a(5, 0), 0.75f, 1e-6f);
  const MatrixXf b = project(p, 0.5f, 0.8f);
  EXPECT_NEAR(b(2, 0), 0.9f * 0.25f, 1e-5f);
  EXPECT_NEAR(b(3, 0), 0.1f * 0.25f, 1e-5f);
  EXPECT_NEAR(b(5, 0), 0.7f * 0.75f, 1e-5f);
  EXPECT_NEAR(b(6, 0), 0.3f * 0.75f, 1e-5f);
  EXPECT_NEAR(b.sum(), 1.0f, 1e-6f);
  for (int j : {0, 1, 4, 7, 8, 9, 10}) EXPECT_EQ(b(j, 0), 0.0f) << j;
}

TEST(C51Project, TargetsBeyondBothEndsAreClampedToTheEdgeAtoms) {
  VectorXf p = VectorXf::Constant(11, 1.0f / 11.0f);
  const MatrixXf hi = project(p, 20.0f, 0.9f);  // r + 0.9 z >= 20 > 10 for all z
  EXPECT_NEAR(hi(10, 0), 1.0f, 1e-6f);
  EXPECT_NEAR(hi.topRows(10).sum(), 0.0f, 1e-7f);
  const MatrixXf lo = project(p, -5.0f, 0.2f);  // r + 0.2 z <= -3 < 0 for all z
  EXPECT_NEAR(lo(0, 0), 1.0f, 1e-6f);
  EXPECT_NEAR(lo.bottomRows(10).sum(), 0.0f, 1e-7f);
  // Partly beyond: r = 8, disc = 0.5: z = 0..4 -> 8, 8.5, 9, 9.5, 10; z >= 5 -> clamped to 10.
  const MatrixXf part = project(p, 8.0f, 0.5f);
  const float w = 1.0f / 11.0f;
  EXPECT_NEAR(part(8, 0), w * (1.0f + 0.5f), 1e-6f);
  EXPECT_NEAR(part(9, 0), w * (0.5f + 1.0f + 0.5f), 1e-6f);
  EXPECT_NEAR(part(10, 0), w * (0.5f + 1.0f + 6.0f), 1e-6f);
}

TEST(C51Project, TerminalTransitionIsThePointMassAtTheReward) {
  // disc = 0 (mask 0): whatever the next-state pmf, the target is r projected: 3.25 -> 0.75 / 0.25.
  f1ope::Rng rng(3);
  VectorXf p(11);
  for (int j = 0; j < 11; ++j) p(j) = static_cast<float>(rng.uniform(0.1, 1.0));
  p /= p.sum();
  const MatrixXf out = project(p, 3.25f, 0.0f);
  EXPECT_NEAR(out(3, 0), 0.75f, 1e-6f);
  EXPECT_NEAR(out(4, 0), 0.25f, 1e-6f);
  EXPECT_NEAR(out.sum(), 1.0f, 1e-6f);
}

TEST(C51Project, MassIsConservedAndTheMeanIsExactInsideTheSupport) {
  // Naive second method: linear interpolation preserves E[Z] = r + disc E[z] when nothing clamps.
  const Support s;  // 101 atoms on [0, 100]
  f1ope::Rng rng(11);
  const int n = 64;
  MatrixXf p(101, n), out(101, n);
  VectorXf r(n), d(n);
  for (int c = 0; c < n; ++c) {
    for (int j = 0; j < 101; ++j) p(j, c) = static_cast<float>(j < 60 ? rng.uniform() : 0.0);
    p.col(c) /= p.col(c).sum();
    r(c) = static_cast<float>(rng.uniform(0.0, 1.5));
    d(c) = c % 5 == 0 ? 0.0f : 0.99f;
  }
  c51_project(p, r, d, s, out);
  const VectorXf z = s.atoms();
  for (int c = 0; c < n; ++c) {
    EXPECT_NEAR(out.col(c).sum(), 1.0f, 1e-5f) << c;
    double mean_in = 0.0;
    for (int j = 0; j < 101; ++j) mean_in += static_cast<double>(p(j, c)) * j;
    const double expected = r(c) + d(c) * mean_in;
    EXPECT_NEAR(out.col(c).dot(z), expected, 1e-3) << c;
    EXPECT_GE(out.col(c).minCoeff(), 0.0f);
  }
}

TEST(C51Project, SoftmaxColumnsMatchesTheDefinition) {
  MatrixXf logits(3, 2);
  logits << 0.0f, 1000.0f, 1.0f, 1000.0f, 2.0f, 999.0f;
  MatrixXf out(3, 2);
  softmax_columns(logits, out);
  const double e0 = 1.0, e1 = std::exp(1.0), e2 = std::exp(2.0), s = e0 + e1 + e2;
  EXPECT_NEAR(out(0, 0), e0 / s, 1e-6);
  EXPECT_NEAR(out(2, 0), e2 / s, 1e-6);
  const double t = 2.0 + std::exp(-1.0);  // stable for huge logits
  EXPECT_NEAR(out(0, 1), 1.0 / t, 1e-6);
  EXPECT_NEAR(out(2, 1), std::exp(-1.0) / t, 1e-6);
}

TEST(C51Project, RejectsBadShapesAndSupports) {
  MatrixXf out(11, 1);
  EXPECT_THROW_MSG(c51_project(MatrixXf::Zero(10, 1), VectorXf::Zero(1), VectorXf::Zero(1), kSmall, out),
                   f1ope::ShapeError, "[f1ope.ope.E1608]");
  EXPECT_THROW_MSG(c51_project(MatrixXf::Zero(11, 1), VectorXf::Zero(2), VectorXf::Zero(1), kSmall, out),
                   f1ope::ShapeError, "[f1ope.ope.E1608]");
  const Support bad_atoms{0.0f, 10.0f, 1};
  EXPECT_THROW_MSG(c51_project(MatrixXf::Zero(1, 1), VectorXf::Zero(1), VectorXf::Zero(1), bad_atoms, out),
                   f1ope::ConfigError, "Support::num_atoms = 1");
  const Support bad_range{5.0f, 5.0f, 11};
  EXPECT_THROW_MSG(c51_project(MatrixXf::Zero(11, 1), VectorXf::Zero(1), VectorXf::Zero(1), bad_range, out),
                   f1ope::ConfigError, "[f1ope.ope.E1609]");
  MatrixXf wrong(3, 3);
  EXPECT_THROW_MSG(softmax_columns(MatrixXf::Zero(2, 3), wrong), f1ope::ShapeError, "[f1ope.ope.E1608]");
}

}  // namespace
