// Data-parallel training: chunked gradients equal the single-pass gradient, are bit-identical for
// any thread count, and a tiny regression trains to low loss.
#include "f1ope/nn/parallel.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <utility>
#include <vector>

#include "f1ope/core/error.hpp"
#include "f1ope/nn/adam.hpp"
#include "nn/detail/gemm.hpp"
#include "f1ope/nn/loss.hpp"
#include "support/test_util.hpp"

namespace f1ope::nn {
namespace {

MatrixXf random_matrix(int r, int c, std::uint64_t seed) {
  Rng rng(seed);
  MatrixXf m(r, c);
  for (int j = 0; j < c; ++j)
    for (int i = 0; i < r; ++i) m(i, j) = static_cast<float>(rng.normal());
  return m;
}

TEST(ChunkPlan, Partition) {
  const ChunkPlan p{300, 128};
  EXPECT_EQ(p.num_chunks(), 3);
  EXPECT_EQ(p.begin(2), 256);
  EXPECT_EQ(p.size(2), 44);
  EXPECT_EQ((ChunkPlan{0, 128}.num_chunks()), 0);
}

auto mse_fn(const MatrixXf& Y) {
  return [&Y](const MatrixXf& out, Eigen::Index c0, Eigen::Index n, MatrixXf& d) {
    return mse_loss(out, Y.middleCols(c0, out.cols()), d, n);
  };
}

TEST(ForwardBackwardParallel, MatchesSinglePassAndIsThreadCountInvariant) {
  const Mlp net(MlpShape{6, {40, 40}, 5}, 3);
  const int n = 301;  // 3 chunks of 100 + a 1-column chunk
  const MatrixXf X = random_matrix(6, n, 4), Y = random_matrix(5, n, 5);
  // Reference: one pass over the whole batch.
  MlpWorkspace ws;
  const MatrixXf out = forward(net, X, ws);
  MatrixXf d(5, n);
  const double l_ref = mse_loss(out, Y, d);
  VectorXf g_ref(net.num_params());
  backward(net, d, ws, g_ref);

  VectorXf g1;
  double l1 = 0;
  for (int threads : {1, 2, 3}) {
    DataParallelWorkspace dp;
    dp.chunk_cols = 100;
    const double l = forward_backward_parallel(net, X, mse_fn(Y), dp, threads);
    EXPECT_NEAR(l, l_ref, 1e-6 * l_ref);
    EXPECT_TRUE(dp.grad.isApprox(g_ref, 1e-4f));
    if (threads == 1) {
      g1 = dp.grad;
      l1 = l;
    } else {
      EXPECT_EQ(dp.grad, g1) << threads << " threads";  // bit-identical
      EXPECT_EQ(l, l1);
    }
    // Reusing the workspace gives the same result again.
    EXPECT_EQ(forward_backward_parallel(net, X, mse_fn(Y), dp, threads), l);
    EXPECT_EQ(dp.grad, g1);
  }
}

TEST(ForwardBackwardParallel, Errors) {
  const Mlp net(MlpShape{3, {4}, 1}, 1);
  const MatrixXf Y = MatrixXf::Zero(1, 4);
  DataParallelWorkspace dp;
  EXPECT_THROW_MSG(forward_backward_parallel(net, MatrixXf::Zero(2, 4), mse_fn(Y), dp), ShapeError, "[f1ope.nn.E030]");
  dp.chunk_cols = 0;
  EXPECT_THROW_MSG(forward_backward_parallel(net, MatrixXf::Zero(3, 4), mse_fn(Y), dp), ConfigError, "[f1ope.nn.E031]");
}

// y = sin(2 x1) + 0.5 x2^2 on [-1.5, 1.5]^2 learnt by a 2-32-32-1 net with Adam: the loss falls
// from the variance of y (~0.55) to below 2e-3; training twice gives identical parameters.
TEST(Training, TinyRegressionReachesLowLossDeterministically) {
  const int n = 512;
  Rng rng(9);
  MatrixXf X(2, n), Y(1, n);
  for (int j = 0; j < n; ++j) {
    X(0, j) = static_cast<float>(rng.uniform(-1.5, 1.5));
    X(1, j) = static_cast<float>(rng.uniform(-1.5, 1.5));
    Y(0, j) = std::sin(2.0f * X(0, j)) + 0.5f * X(1, j) * X(1, j);
  }
  auto train = [&](int threads, double* first_loss) {
    Mlp net(MlpShape{2, {32, 32}, 1}, 1);
    AdamOptions o;
    o.lr = 3e-3;
    const Adam adam(o);
    AdamState s(net);
    DataParallelWorkspace dp;
    dp.chunk_cols = 64;
    double l = 0;
    for (int step = 0; step < 3000; ++step) {
      l = forward_backward_parallel(net, X, mse_fn(Y), dp, threads);
      if (step == 0) *first_loss = l;
      adam.step(net, dp.grad, s);
    }
    MlpWorkspace ws;
    MatrixXf d(1, n);
    const double final_loss = mse_loss(forward(net, X, ws), Y, d);
    EXPECT_LT(final_loss, 2e-3) << "after 3000 steps (" << l << " at the last step)";
    return net;
  };
  double l0a = 0, l0b = 0;
  const Mlp a = train(1, &l0a);
  const Mlp b = train(2, &l0b);
  EXPECT_GT(l0a, 0.1);
  EXPECT_EQ(a.params(), b.params());
}

// The fused step (gradient + Adam + Polyak in one region): the same loss and gradient as
// forward_backward_parallel (up to summation order), exactly the update that Adam::step and
// soft_update make from that gradient, and bit-identical results for 1, 2 and 3 threads. The
// parameter count (6 -> 40 -> 3000 -> 7: 33 287) is no multiple of 16 or of any block size; AdamW
// and L2-Adam both run.
TEST(TrainStepParallel, MatchesSeparateStepsAndIsThreadCountInvariant) {
  const MlpShape shape{6, {40, 3000}, 7};
  const int n = 300;
  const MatrixXf X = random_matrix(6, n, 11), Y = random_matrix(7, n, 12);
  for (bool decoupled : {false, true}) {
    AdamOptions o;
    o.lr = 1e-2;
    o.weight_decay = 1e-3;
    o.decoupled_weight_decay = decoupled;
    const Adam adam(o);
    Mlp first;
    Mlp first_target;
    for (int threads : {1, 2, 3}) {
      Mlp net(shape, 5), target(shape, 6);
      AdamState state(net);
      DataParallelWorkspace dp;
      dp.chunk_cols = 128;
      for (int step = 0; step < 3; ++step) {
        // Reference from the separate calls, starting at the same parameters and moments.
        Mlp ref = net, ref_target = target;
        AdamState ref_state = state;
        DataParallelWorkspace dp_ref;
        dp_ref.chunk_cols = 128;
        const double ref_loss = forward_backward_parallel(ref, X, mse_fn(Y), dp_ref, 1);
        const double loss = train_step_parallel(net, X, mse_fn(Y), dp, adam, state, threads, {&target, 0.05f});
        EXPECT_NEAR(loss, ref_loss, 1e-6 * ref_loss);
        EXPECT_TRUE(dp.grad.isApprox(dp_ref.grad, 1e-4f));
        adam.step(ref, dp.grad, ref_state);  // the update of the fused step's own gradient
        soft_update(ref_target, ref, 0.05f);
        EXPECT_EQ(net.params(), ref.params()) << threads << " threads, decoupled " << decoupled << ", step " << step;
        EXPECT_EQ(target.params(), ref_target.params());
        EXPECT_EQ(state.m(), ref_state.m());
        EXPECT_EQ(state.v(), ref_state.v());
      }
      EXPECT_EQ(state.step_count(), 3);
      if (threads == 1) {
        first = net;
        first_target = target;
      } else {
        EXPECT_EQ(net.params(), first.params()) << threads << " threads";  // bit-identical
        EXPECT_EQ(target.params(), first_target.params());
      }
    }
  }
}

// Golden gradient by a naive second method: every output, delta and weight-gradient element as
// one scalar std::fma chain in index order (what the step's kernels promise), bias gradients as
// plain sums over the batch in column order (per chunk, chunks added in order, when the step is
// chunk-parallel). With the vector kernels the fused step must match this bit for bit for 1, 2
// and 3 threads; the layer sizes (9 -> 50 -> 37 -> 14, 300 columns in
// chunks of 128) are no multiples of the 16-feature blocks the threads split.
TEST(TrainStepParallel, GradientIsTheFixedOrderFmaChain) {
  const MlpShape shape{9, {50, 37}, 14};
  const int n = 300, L = shape.num_layers();
  const MatrixXf X = random_matrix(9, n, 21), Y = random_matrix(14, n, 22);
  const Mlp net0(shape, 23);
  // Naive forward.
  std::vector<MatrixXf> act{X};
  for (int l = 0; l < L; ++l) {
    const auto W = net0.weight(l);
    const auto b = net0.bias(l);
    MatrixXf z(W.rows(), n);
    for (int j = 0; j < n; ++j)
      for (int i = 0; i < W.rows(); ++i) {
        float acc = 0.0f;
        for (int k = 0; k < W.cols(); ++k) acc = std::fma(W(i, k), act.back()(k, j), acc);
        acc += b(i);
        z(i, j) = l + 1 < L ? std::max(acc, 0.0f) : acc;
      }
    act.push_back(z);
  }
  MatrixXf dz(14, n);
  const double loss_ref = mse_loss(act.back(), Y, dz);
  // Naive backward. Weight and bias gradients: one chain over the batch columns of each span,
  // spans added in order; the feature-parallel step has one span (the whole batch), the
  // chunk-parallel step one per 128-column chunk.
  std::vector<std::pair<int, int>> spans;
  if (train_step_is_feature_parallel())
    spans.emplace_back(0, n);
  else
    for (int j0 = 0; j0 < n; j0 += 128) spans.emplace_back(j0, std::min(n, j0 + 128));
  VectorXf g_ref(net0.num_params());
  for (int l = L - 1; l >= 0; --l) {
    const auto W = net0.weight(l);
    const ParamSlot& sw = net0.slots()[static_cast<size_t>(2 * l)];
    const ParamSlot& sb = net0.slots()[static_cast<size_t>(2 * l + 1)];
    const MatrixXf& x = act[static_cast<size_t>(l)];
    for (int k = 0; k < W.cols(); ++k)
      for (int i = 0; i < W.rows(); ++i) {
        float sum = 0.0f;
        for (size_t s = 0; s < spans.size(); ++s) {
          float acc = 0.0f;
          for (int j = spans[s].first; j < spans[s].second; ++j) acc = std::fma(dz(i, j), x(k, j), acc);
          sum = s == 0 ? acc : sum + acc;
        }
        g_ref(sw.offset + static_cast<Eigen::Index>(k) * sw.rows + i) = sum;
      }
    for (int i = 0; i < W.rows(); ++i) {
      float sum = 0.0f;
      for (size_t s = 0; s < spans.size(); ++s) {
        float acc = 0.0f;
        for (int j = spans[s].first; j < spans[s].second; ++j) acc += dz(i, j);
        sum = s == 0 ? acc : sum + acc;
      }
      g_ref(sb.offset + i) = sum;
    }
    if (l == 0) break;
    MatrixXf below(W.cols(), n);
    for (int j = 0; j < n; ++j)
      for (int k = 0; k < W.cols(); ++k) {
        float acc = 0.0f;
        for (int i = 0; i < W.rows(); ++i) acc = std::fma(W(i, k), dz(i, j), acc);
        below(k, j) = x(k, j) > 0.0f ? acc : 0.0f;
      }
    dz = below;
  }
  for (int threads : {1, 2, 3}) {
    Mlp net = net0;
    AdamState state(net);
    DataParallelWorkspace dp;
    dp.chunk_cols = 128;
    const double loss = train_step_parallel(net, X, mse_fn(Y), dp, Adam(), state, threads);
    if (detail::gemm_is_vectorized()) {
      EXPECT_NEAR(loss, loss_ref, 1e-12 * loss_ref);
      EXPECT_EQ(dp.grad, g_ref) << threads << " threads";
    } else {  // portable build: Eigen's products sum in another order
      EXPECT_NEAR(loss, loss_ref, 1e-6 * loss_ref);
      EXPECT_TRUE(dp.grad.isApprox(g_ref, 1e-4f)) << threads << " threads";
    }
  }
}

// predict_parallel equals forward() bit for bit for any thread count and for batches of several
// panels (700 columns in chunks of 128 = 3 panels, the last one partial).
TEST(PredictParallel, EqualsForwardForAnyThreadCount) {
  const Mlp net(MlpShape{12, {64, 40, 64}, 101}, 31);
  const MatrixXf X = random_matrix(12, 700, 32);
  MlpWorkspace ws;
  const MatrixXf ref = forward(net, X, ws);
  for (int threads : {1, 2, 3}) {
    DataParallelWorkspace dp;
    dp.chunk_cols = 128;
    MatrixXf out(101, 700);
    predict_parallel(net, X, out, dp, threads);
    EXPECT_EQ(out, ref) << threads << " threads";
  }
  DataParallelWorkspace dp;
  MatrixXf wrong(100, 700);
  EXPECT_THROW_MSG(predict_parallel(net, X, wrong, dp), ShapeError, "[f1ope.nn.E032]");
}

// Two networks in one step (the Delta Models' A and B): with a loss that separates into a part
// per network, the pair step must give exactly the parameters of two single steps, for 1, 2 and
// 3 threads (layer sizes no multiples of the 16-feature blocks, 300 columns in chunks of 128).
TEST(TrainStepParallelPair, SeparableLossEqualsTwoSingleStepsBitForBit) {
  const MlpShape sa{6, {40, 37}, 5}, sb{6, {30}, 3};
  const int n = 300;
  const MatrixXf X = random_matrix(6, n, 21), Ya = random_matrix(5, n, 22), Yb = random_matrix(3, n, 23);
  AdamOptions o;
  o.lr = 1e-2;
  o.weight_decay = 1e-3;
  const Adam adam(o);
  for (int threads : {1, 2, 3}) {
    Mlp a(sa, 3), b(sb, 4);
    Mlp ra = a, rb = b;
    AdamState st_a(a), st_b(b), rst_a(ra), rst_b(rb);
    DataParallelWorkspace dp_a, dp_b, rdp_a, rdp_b;
    for (int step = 0; step < 2; ++step) {
      const double loss = train_step_parallel_pair(
          a, b, X,
          [&](const MatrixXf& oa, const MatrixXf& ob, Eigen::Index c0, Eigen::Index nn, MatrixXf& da, MatrixXf& db) {
            return mse_loss(oa, Ya.middleCols(c0, oa.cols()), da, nn) +
                   mse_loss(ob, Yb.middleCols(c0, ob.cols()), db, nn);
          },
          dp_a, dp_b, adam, st_a, st_b, threads);
      const double ref_loss = train_step_parallel(ra, X, mse_fn(Ya), rdp_a, adam, rst_a, threads) +
                              train_step_parallel(rb, X, mse_fn(Yb), rdp_b, adam, rst_b, threads);
      EXPECT_NEAR(loss, ref_loss, 1e-6 * ref_loss);
      EXPECT_EQ(a.params(), ra.params()) << threads << " threads, step " << step;
      EXPECT_EQ(b.params(), rb.params()) << threads << " threads, step " << step;
      EXPECT_EQ(st_b.v(), rst_b.v());
    }
    EXPECT_EQ(st_a.step_count(), 2);
    EXPECT_EQ(st_b.step_count(), 2);
  }
}

// A coupled loss, L = 1/(2n) sum (a(x) * b(x) - y)^2 elementwise: the pair step's gradients equal
// the chain rule done by hand on full-batch forward passes (nn::forward / nn::backward), and are
// bit-identical for any thread count.
TEST(TrainStepParallelPair, CoupledLossGradientIsTheChainRule) {
  const MlpShape shape_a{4, {33}, 3}, shape_b{4, {20, 18}, 3};
  const int n = 200;
  const MatrixXf X = random_matrix(4, n, 31), Y = random_matrix(3, n, 32);
  auto coupled = [&](const MatrixXf& oa, const MatrixXf& ob, Eigen::Index c0, Eigen::Index nn, MatrixXf& da,
                     MatrixXf& db) {
    const MatrixXf r = oa.cwiseProduct(ob) - Y.middleCols(c0, oa.cols());
    da = r.cwiseProduct(ob) / static_cast<float>(nn);
    db = r.cwiseProduct(oa) / static_cast<float>(nn);
    return 0.5 * static_cast<double>(r.squaredNorm()) / static_cast<double>(nn);
  };
  // Hand-made reference at the initial parameters.
  const Mlp a0(shape_a, 5), b0(shape_b, 6);
  MlpWorkspace wa, wb;
  const MatrixXf oa = forward(a0, X, wa), ob = forward(b0, X, wb);
  const MatrixXf r = oa.cwiseProduct(ob) - Y;
  VectorXf ga(a0.num_params()), gb(b0.num_params());
  backward(a0, r.cwiseProduct(ob) / static_cast<float>(n), wa, ga);
  backward(b0, r.cwiseProduct(oa) / static_cast<float>(n), wb, gb);
  const double ref_loss = 0.5 * static_cast<double>(r.squaredNorm()) / n;
  VectorXf first_a, first_b;
  for (int threads : {1, 2, 3}) {
    Mlp a = a0, b = b0;
    AdamState st_a(a), st_b(b);
    DataParallelWorkspace dp_a, dp_b;
    const double loss = train_step_parallel_pair(a, b, X, coupled, dp_a, dp_b, Adam(), st_a, st_b, threads);
    EXPECT_NEAR(loss, ref_loss, 1e-5 * ref_loss);
    EXPECT_TRUE(dp_a.grad.isApprox(ga, 1e-4f)) << threads << " threads";
    EXPECT_TRUE(dp_b.grad.isApprox(gb, 1e-4f)) << threads << " threads";
    EXPECT_NE(a.params(), a0.params());  // both networks were updated
    EXPECT_NE(b.params(), b0.params());
    if (threads == 1) {
      first_a = a.params();
      first_b = b.params();
    } else {
      EXPECT_EQ(a.params(), first_a);
      EXPECT_EQ(b.params(), first_b);
    }
  }
}

TEST(TrainStepParallel, Errors) {
  Mlp net(MlpShape{3, {4}, 1}, 1);
  Mlp other(MlpShape{3, {5}, 1}, 1);
  const MatrixXf X = MatrixXf::Zero(3, 4), Y = MatrixXf::Zero(1, 4);
  const Adam adam;
  AdamState state(net), wrong(other);
  DataParallelWorkspace dp;
  EXPECT_THROW_MSG(train_step_parallel(net, X, mse_fn(Y), dp, adam, wrong), ShapeError, "[f1ope.nn.E012]");
  EXPECT_THROW_MSG(train_step_parallel(net, X, mse_fn(Y), dp, adam, state, 1, {&other, 0.5f}), ShapeError,
                   "[f1ope.nn.E002]");
  Mlp same(MlpShape{3, {4}, 1}, 2);
  EXPECT_THROW_MSG(train_step_parallel(net, X, mse_fn(Y), dp, adam, state, 1, {&same, 1.5f}), ConfigError,
                   "[f1ope.nn.E003]");
  EXPECT_EQ(state.step_count(), 0);  // nothing changed on error
}

TEST(TrainStepParallelPair, ErrorsLeaveBothNetworksUnchanged) {
  Mlp a(MlpShape{3, {4}, 1}, 1), b(MlpShape{3, {5}, 2}, 2), other(MlpShape{3, {6}, 2}, 3);
  const MatrixXf X = MatrixXf::Zero(3, 4);
  auto loss = [](const MatrixXf& oa, const MatrixXf& ob, Eigen::Index, Eigen::Index, MatrixXf& da, MatrixXf& db) {
    da.setZero(oa.rows(), oa.cols());
    db.setZero(ob.rows(), ob.cols());
    return 0.0;
  };
  const Adam adam;
  AdamState sa(a), sb(b), wrong(other);
  DataParallelWorkspace dp_a, dp_b;
  const VectorXf a0 = a.params();
  // b's Adam state belongs to another shape: a must not have stepped either.
  EXPECT_THROW_MSG(train_step_parallel_pair(a, b, X, loss, dp_a, dp_b, adam, sa, wrong), ShapeError,
                   "[f1ope.nn.E012]");
  dp_b.chunk_cols = 64;
  EXPECT_THROW_MSG(train_step_parallel_pair(a, b, X, loss, dp_a, dp_b, adam, sa, sb), ConfigError, "[f1ope.nn.E033]");
  EXPECT_EQ(sa.step_count(), 0);
  EXPECT_EQ(sb.step_count(), 0);
  EXPECT_EQ(a.params(), a0);
}

}  // namespace
}  // namespace f1ope::nn
