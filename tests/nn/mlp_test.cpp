// Mlp: layout, init, forward against a naive double loop, finite-difference gradient check of
// every layer (weights, biases, inputs), soft update.
#include "f1ope/nn/mlp.hpp"

#include <gtest/gtest.h>

#include <cmath>

#include "f1ope/core/error.hpp"
#include "support/test_util.hpp"

namespace f1ope::nn {
namespace {

MatrixXf random_matrix(int r, int c, std::uint64_t seed, double scale = 1.0) {
  Rng rng(seed);
  MatrixXf m(r, c);
  for (int j = 0; j < c; ++j)
    for (int i = 0; i < r; ++i) m(i, j) = static_cast<float>(scale * rng.normal());
  return m;
}

// Naive reference: explicit loops in double over the parameters read from the flat vector with
// the documented layout (per layer: W column-major out x in, then b).
Eigen::MatrixXd naive_forward(const MlpShape& s, const Eigen::VectorXd& p, const Eigen::MatrixXd& X) {
  Eigen::MatrixXd a = X;
  Eigen::Index off = 0;
  for (int l = 0; l < s.num_layers(); ++l) {
    const int in = s.layer_in(l), out = s.layer_out(l);
    Eigen::MatrixXd z(out, a.cols());
    for (Eigen::Index n = 0; n < a.cols(); ++n)
      for (int o = 0; o < out; ++o) {
        double acc = p(off + static_cast<Eigen::Index>(in) * out + o);  // bias
        for (int i = 0; i < in; ++i) acc += p(off + static_cast<Eigen::Index>(i) * out + o) * a(i, n);
        z(o, n) = (l + 1 < s.num_layers()) ? std::max(acc, 0.0) : acc;
      }
    off += static_cast<Eigen::Index>(out) * (in + 1);
    a = z;
  }
  return a;
}

TEST(MlpShape, CountsAndSlots) {
  const MlpShape s{3, {4}, 2};
  EXPECT_EQ(s.num_params(), 4 * 3 + 4 + 2 * 4 + 2);
  EXPECT_EQ(s.to_string(), "3-4-2");
  Mlp net(s);
  ASSERT_EQ(net.slots().size(), 4u);
  EXPECT_EQ(net.slots()[0].offset, 0);
  EXPECT_EQ(net.slots()[1].offset, 12);
  EXPECT_EQ(net.slots()[2].offset, 16);
  EXPECT_EQ(net.slots()[3].offset, 24);
  EXPECT_EQ(net.slots()[2].rows, 2);
  EXPECT_EQ(net.slots()[2].cols, 4);
  // weight(l) is a column-major view into the flat vector.
  net.mutable_params()(16 + 1 * 2 + 1) = 5.0f;  // layer 1, row 1, col 1
  EXPECT_EQ(net.weight(1)(1, 1), 5.0f);
  net.mutable_bias(0)(3) = -2.0f;
  EXPECT_EQ(net.params()(12 + 3), -2.0f);
}

TEST(Mlp, RejectsBadShape) {
  EXPECT_THROW_MSG(Mlp(MlpShape{0, {4}, 2}), ConfigError, "[f1ope.nn.E001] MlpShape 0-4-2");
  EXPECT_THROW_MSG(Mlp(MlpShape{3, {0}, 2}), ConfigError, "hidden sizes must be >= 1");
}

TEST(Mlp, UniformFanInInitBoundsAndSeed) {
  const MlpShape s{16, {64}, 4};
  const Mlp a(s, 42), b(s, 42), c(s, 43);
  EXPECT_EQ(a.params(), b.params());
  EXPECT_NE(a.params(), c.params());
  for (int l = 0; l < a.num_layers(); ++l) {
    const float bound = 1.0f / std::sqrt(static_cast<float>(s.layer_in(l)));
    EXPECT_LE(a.weight(l).cwiseAbs().maxCoeff(), bound);
    EXPECT_LE(a.bias(l).cwiseAbs().maxCoeff(), bound);
    // A uniform on [-b, b] has std b / sqrt(3); 1024 or 256 samples -> within 10%.
    const Eigen::ArrayXf w = a.weight(l).reshaped().array();
    const double sd = std::sqrt((w - w.mean()).square().mean());
    EXPECT_NEAR(sd, bound / std::sqrt(3.0), 0.1 * bound / std::sqrt(3.0));
  }
}

TEST(Mlp, OrthogonalInit) {
  const MlpShape s{9, {32, 32}, 5};
  const Mlp net(s, 3, InitScheme::kOrthogonal);
  // 32x9: orthonormal columns; 32x32: orthogonal; 5x32: orthonormal rows.
  EXPECT_TRUE((net.weight(0).transpose() * net.weight(0)).isApprox(MatrixXf::Identity(9, 9), 1e-5f));
  EXPECT_TRUE((net.weight(1).transpose() * net.weight(1)).isApprox(MatrixXf::Identity(32, 32), 1e-5f));
  EXPECT_TRUE((net.weight(2) * net.weight(2).transpose()).isApprox(MatrixXf::Identity(5, 5), 1e-5f));
  const float bound = 1.0f / std::sqrt(32.0f);
  EXPECT_LE(net.bias(2).cwiseAbs().maxCoeff(), bound);
}

TEST(Mlp, ForwardMatchesNaiveLoops) {
  const MlpShape s{5, {7, 6}, 3};
  const Mlp net(s, 11);
  const MatrixXf X = random_matrix(5, 9, 12);
  MlpWorkspace ws;
  const MatrixXf Y = forward(net, X, ws);
  const Eigen::MatrixXd ref = naive_forward(s, net.params().cast<double>(), X.cast<double>());
  ASSERT_EQ(Y.rows(), 3);
  ASSERT_EQ(Y.cols(), 9);
  for (int j = 0; j < 9; ++j)
    for (int i = 0; i < 3; ++i) EXPECT_NEAR(Y(i, j), ref(i, j), 1e-5);
  MatrixXf out(3, 9);
  predict(net, X, ws, out);
  EXPECT_EQ(out, Y);
  EXPECT_THROW_MSG(forward(net, random_matrix(4, 2, 1), ws), ShapeError, "[f1ope.nn.E004] forward: input has 4 rows");
  MatrixXf bad(2, 9);
  EXPECT_THROW_MSG(predict(net, X, ws, bad), ShapeError, "nn.E008");
}

// Central differences in double on the naive reference of L = sum(R .* net(X)), against the
// float hand-written backward, at random parameter indices of every slot and at input entries.
TEST(Mlp, BackwardMatchesFiniteDifferences) {
  const MlpShape s{5, {8, 7, 6}, 4};
  const Mlp net(s, 21);
  const int n = 6;
  const MatrixXf X = random_matrix(5, n, 22);
  const MatrixXf R = random_matrix(4, n, 23);
  MlpWorkspace ws;
  forward(net, X, ws);
  VectorXf grad(net.num_params());
  backward(net, R, ws, grad, false, true);

  const Eigen::VectorXd p0 = net.params().cast<double>();
  const Eigen::MatrixXd Xd = X.cast<double>(), Rd = R.cast<double>();
  auto loss_at = [&](const Eigen::VectorXd& p, const Eigen::MatrixXd& x) {
    return (naive_forward(s, p, x).array() * Rd.array()).sum();
  };
  const double h = 1e-5;
  Rng pick(24);
  int checked = 0;
  for (const ParamSlot& slot : net.slots()) {
    for (int k = 0; k < 8; ++k) {
      const Eigen::Index idx = slot.offset + static_cast<Eigen::Index>(pick.uniform_index(slot.size()));
      Eigen::VectorXd pp = p0, pm = p0;
      pp(idx) += h;
      pm(idx) -= h;
      const double fd = (loss_at(pp, Xd) - loss_at(pm, Xd)) / (2 * h);
      EXPECT_NEAR(grad(idx), fd, 1e-4 * std::max(1.0, std::abs(fd))) << "param " << idx;
      ++checked;
    }
  }
  for (int k = 0; k < 10; ++k) {
    const int i = static_cast<int>(pick.uniform_index(5)), j = static_cast<int>(pick.uniform_index(n));
    Eigen::MatrixXd xp = Xd, xm = Xd;
    xp(i, j) += h;
    xm(i, j) -= h;
    const double fd = (loss_at(p0, xp) - loss_at(p0, xm)) / (2 * h);
    EXPECT_NEAR(ws.input_grad(i, j), fd, 1e-4 * std::max(1.0, std::abs(fd)));
  }
  EXPECT_EQ(checked, 8 * 8);
}

TEST(Mlp, BackwardAccumulatesAndChecksShapes) {
  const MlpShape s{3, {4}, 2};
  const Mlp net(s, 5);
  const MatrixXf X = random_matrix(3, 4, 6), R = random_matrix(2, 4, 7);
  MlpWorkspace ws;
  VectorXf g1(net.num_params()), g2 = VectorXf::Ones(net.num_params());
  forward(net, X, ws);
  backward(net, R, ws, g1);
  forward(net, X, ws);
  backward(net, R, ws, g2, /*accumulate=*/true);
  EXPECT_TRUE(g2.isApprox(g1 + VectorXf::Ones(net.num_params())));
  EXPECT_THROW_MSG(backward(net, random_matrix(3, 4, 1), ws, g1), ShapeError, "[f1ope.nn.E006] backward: d_output is 3x4");
  VectorXf small(3);
  EXPECT_THROW_MSG(backward(net, R, ws, small), ShapeError, "[f1ope.nn.E007]");
  MlpWorkspace empty;
  EXPECT_THROW_MSG(backward(net, R, empty, g1), ShapeError, "[f1ope.nn.E005]");
}

TEST(Mlp, SoftUpdate) {
  const MlpShape s{2, {3}, 1};
  Mlp target(s, 1);
  const Mlp source(s, 2);
  const VectorXf t0 = target.params();
  soft_update(target, source, 0.25f);
  for (Eigen::Index i = 0; i < t0.size(); ++i)
    EXPECT_FLOAT_EQ(target.params()(i), 0.25f * source.params()(i) + 0.75f * t0(i));
  soft_update(target, source, 1.0f);
  EXPECT_EQ(target.params(), source.params());
  EXPECT_THROW_MSG(soft_update(target, Mlp(MlpShape{2, {4}, 1}), 0.5f), ShapeError,
                   "[f1ope.nn.E002] soft_update: target 2-3-1 vs source 2-4-1");
  EXPECT_THROW_MSG(soft_update(target, source, 1.5f), ConfigError, "[f1ope.nn.E003]");
}

}  // namespace
}  // namespace f1ope::nn
