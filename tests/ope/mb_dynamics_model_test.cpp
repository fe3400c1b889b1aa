// Model-based dynamics models: a Delta Model recovers a known linear system; the autoregressive
// input masking and training loss of Alg. 4.2; ensembles and their per-batch bootstrap;
// determinism across thread counts (training and the parallel predict); save/load; errors.
#include "f1ope/ope/mb/dynamics_model.hpp"

#include <gtest/gtest.h>
#include <omp.h>

#include <cmath>

#include "f1ope/core/atomic_file.hpp"
#include "f1ope/core/error.hpp"
#include "f1ope/core/rng.hpp"
#include "nn/detail/gemm.hpp"
#include "f1ope/ope/mb/delta_head.hpp"
#include "support/test_util.hpp"

namespace f1ope::ope::mb {
namespace {

using Eigen::MatrixXf;

constexpr float kDt = 0.05f;

// A linear system in world units, heading fixed (sin 0.6, cos 0.8):
//   x' = x + dt vx, y' = y + dt vy, vx' = vx + dt (-0.5 vx + 2 speed),
//   vy' = vy + dt (-vy + 0.3 omega), omega' = omega + dt (-2 omega + 3 steer).
Eigen::Matrix<float, 7, 7> system_m() {
  Eigen::Matrix<float, 7, 7> M = Eigen::Matrix<float, 7, 7>::Zero();
  M(kX, kVx) = 1.0f;
  M(kY, kVy) = 1.0f;
  M(kVx, kVx) = -0.5f;
  M(kVy, kVy) = -1.0f;
  M(kVy, kOmega) = 0.3f;
  M(kOmega, kOmega) = -2.0f;
  return M;
}
Eigen::Matrix<float, 7, 2> system_n() {
  Eigen::Matrix<float, 7, 2> N = Eigen::Matrix<float, 7, 2>::Zero();
  N(kVx, 1) = 2.0f;
  N(kOmega, 0) = 3.0f;
  return N;
}

Transitions linear_system(int n, std::uint64_t seed) {
  Rng rng(seed);
  Transitions t;
  t.states.resize(7, n);
  t.actions.resize(2, n);
  for (int j = 0; j < n; ++j) {
    t.states.col(j) << static_cast<float>(rng.uniform(-5, 5)), static_cast<float>(rng.uniform(-3, 3)), 0.6f, 0.8f,
        static_cast<float>(rng.uniform(0, 4)), static_cast<float>(rng.uniform(-2, 2)),
        static_cast<float>(rng.uniform(-2, 2));
    t.actions.col(j) << static_cast<float>(rng.uniform(-0.4, 0.4)), static_cast<float>(rng.uniform(0.5, 5));
  }
  t.next_states = t.states + kDt * (system_m() * t.states + system_n() * t.actions);
  return t;
}

DynamicsTrainOptions small_options(int steps) {
  DynamicsTrainOptions o;
  o.steps = steps;
  o.batch_size = 128;
  o.hidden = {32, 32};
  o.seed = 5;
  o.dt = kDt;
  return o;
}

TEST(DynamicsModel, DeltaModelRecoversLinearSystem) {
  const Transitions train = linear_system(8000, 1), test = linear_system(300, 2);
  DynamicsTrainOptions o = small_options(6000);
  o.hidden = {64, 64};
  o.adam.weight_decay = 0.0;
  o.threads = 1;  // same bits for any count; one thread is ~1 s, two stall on a loaded machine
  double first = 0, last = 0;
  o.on_step = [&](int step, double loss) {
    if (step == 0) first = loss;
    last = loss;
  };
  const DynamicsModel m = DynamicsModel::train(ModelType::kDmMse, train, o);
  EXPECT_LT(last, 0.05 * first);
  const MatrixXf pred = m.predict(test.states, test.actions);
  // The one-step change is predicted to within 10% (RMS) in every dimension that changes.
  const MatrixXf true_delta = test.next_states - test.states, err = pred - test.next_states;
  for (int r : {kX, kY, kVx, kVy, kOmega}) {
    const double rms_delta = std::sqrt(true_delta.row(r).squaredNorm() / 300.0);
    const double rms_err = std::sqrt(err.row(r).squaredNorm() / 300.0);
    EXPECT_LT(rms_err, 0.1 * rms_delta) << "row " << r;
  }
  EXPECT_NEAR(pred.row(kSin).cwiseAbs().maxCoeff(), 0.6f, 1e-4f);  // renormalised, unchanged heading
  // The learnt dynamics: central-difference Jacobian [dF/ds, dF/da] of predict, averaged over 10
  // test states, vs [I + dt M, dt N]. Tolerance 0.0075 = half the smallest effect of the system
  // (omega -> v_y coupling dt 0.3 = 0.015; v_x damping 1 - dt 0.5 = 0.975 vs 1): a model without
  // the coupling or the damping fails. Measured error with this seed: 0.0019 (seeds 5-8: <= 0.005).
  Eigen::Matrix<float, 7, 9> J_true;
  J_true << Eigen::Matrix<float, 7, 7>::Identity() + kDt * system_m(), kDt * system_n();
  Eigen::Matrix<float, 7, 9> J = Eigen::Matrix<float, 7, 9>::Zero();
  const float h = 0.05f;
  const int inputs[] = {kX, kY, kVx, kVy, kOmega, 7, 8};  // 7, 8: steer, speed
  for (int k = 0; k < 10; ++k)
    for (int j : inputs) {
      MatrixXf sp = test.states.col(k), sm = sp, ap = test.actions.col(k), am = ap;
      (j < 7 ? sp(j, 0) : ap(j - 7, 0)) += h;
      (j < 7 ? sm(j, 0) : am(j - 7, 0)) -= h;
      J.col(j) += (m.predict(sp, ap) - m.predict(sm, am)) / (2 * h * 10);
    }
  for (int j : inputs)
    for (int i : {kX, kY, kVx, kVy, kOmega}) EXPECT_NEAR(J(i, j), J_true(i, j), 0.0075) << "dF_" << i << "/d_" << j;
}

TEST(DynamicsModel, AutoregressiveInputMasksLaterDimensions) {
  MatrixXf s(7, 2), sn(7, 2), a(2, 2);
  for (int j = 0; j < 2; ++j)
    for (int i = 0; i < 7; ++i) {
      s(i, j) = 1.0f + i + 10.0f * j;
      sn(i, j) = 100.0f + i + 10.0f * j;
    }
  a << 7, 8, 9, 10;
  for (int dim = 0; dim < 7; ++dim) {
    const MatrixXf x = DynamicsModel::autoregressive_input(s, sn, a, dim, false);
    ASSERT_EQ(x.rows(), 23);
    for (int j = 0; j < 2; ++j) {
      for (int i = 0; i < 7; ++i) {
        EXPECT_EQ(x(i, j), s(i, j));
        // Alg. 4.2 line 5: s' with elements from dim onwards set to 0.
        EXPECT_EQ(x(7 + i, j), i < dim ? sn(i, j) : 0.0f) << "dim " << dim << " row " << i;
        EXPECT_EQ(x(14 + i, j), i == dim ? 1.0f : 0.0f);
      }
      EXPECT_EQ(x(21, j), a(0, j));
      EXPECT_EQ(x(22, j), a(1, j));
    }
  }
  // ADM: current x, y, sin, cos zeroed; sin and cos predicted jointly at dim 2.
  const MatrixXf x = DynamicsModel::autoregressive_input(s, sn, a, kSin, true);
  for (int i = 0; i < 4; ++i) EXPECT_EQ(x(i, 1), 0.0f);
  for (int i = 4; i < 7; ++i) EXPECT_EQ(x(i, 1), s(i, 1));
  EXPECT_EQ(x(7 + kY, 0), sn(kY, 0));
  EXPECT_EQ(x(7 + kSin, 0), 0.0f);
  EXPECT_EQ(x(7 + kCos, 0), 0.0f);
  EXPECT_EQ(x(14 + kSin, 0), 1.0f);
  EXPECT_EQ(x(14 + kCos, 0), 1.0f);
  EXPECT_EQ(x.block(14, 0, 7, 1).sum(), 2.0f);
}

// Alg. 4.2 training loss of member 0 at its initial parameters, computed naively: pass i sees s
// (ADM: x, y, sin, cos zeroed), the TRUE next-state dims < i and zeros for the later ones,
// one-hot(i) and a, and is scored by the Gaussian NLL (Eq. 4.3) of dim i only (ADM: sin and cos
// jointly at i = 2, no pass for cos; the delta head of Eq. 4.4). Mean over the transitions.
double naive_autoregressive_loss(const DynamicsModel& m, const Transitions& d) {
  const bool adm = m.type() == ModelType::kAdm;
  const MatrixXf s = m.state_normalizer().normalize(d.states), sn = m.state_normalizer().normalize(d.next_states);
  const MatrixXf a = m.action_normalizer().normalize(d.actions);
  const Eigen::Index n = s.cols();
  nn::MlpWorkspace wa, wb;
  DeltaHead head;
  head.h = 2;
  head.dt = m.dt();
  double loss = 0.0;
  for (int i = 0; i < 7; ++i) {
    if (adm && i == kCos) continue;
    MatrixXf x = MatrixXf::Zero(23, n);
    for (Eigen::Index j = 0; j < n; ++j) {
      for (int r = 0; r < 7; ++r) {
        x(r, j) = adm && r < 4 ? 0.0f : s(r, j);
        x(7 + r, j) = r < i ? sn(r, j) : 0.0f;
      }
      x(14 + i, j) = 1.0f;
      if (adm && i == kSin) x(14 + kCos, j) = 1.0f;
      x(21, j) = a(0, j);
      x(22, j) = a(1, j);
    }
    MatrixXf mean = MatrixXf::Zero(7, n), logvar = MatrixXf::Zero(7, n);
    if (adm) {
      head.forward(nn::forward(m.member(0).a, x, wa), nn::forward(m.member(0).b, x, wb), s, a);
      mean = head.mean;
      logvar = head.dx.bottomRows(7);
    } else {
      const MatrixXf& out = nn::forward(m.member(0).a, x, wa);  // [mean; log-variance] of dim i
      mean.row(i) = out.row(0);
      logvar.row(i) = out.row(1);
    }
    const int last = adm && i == kSin ? int{kCos} : i;
    for (int r = i; r <= last; ++r)
      for (Eigen::Index j = 0; j < n; ++j) {
        const double lv = std::min(10.0, std::max(-10.0, static_cast<double>(logvar(r, j))));
        const double e = static_cast<double>(sn(r, j)) - mean(r, j);
        loss += 0.5 * (lv + e * e * std::exp(-lv) + std::log(2.0 * M_PI));
      }
  }
  return loss / static_cast<double>(n);
}

TEST(DynamicsModel, AutoregressiveTrainingUsesTrueNextStatesAndScoresOnlyThePassDims) {
  const Transitions d = linear_system(64, 14);
  for (ModelType t : {ModelType::kAm, ModelType::kAdm}) {
    DynamicsTrainOptions o = small_options(0);
    o.batch_size = 64;  // the first batch is a permutation of all transitions; the loss is a mean
    const DynamicsModel init = DynamicsModel::train(t, d, o);
    double first = -1.0;
    o.steps = 1;
    o.on_step = [&](int, double loss) { first = loss; };
    (void)DynamicsModel::train(t, d, o);
    const double ref = naive_autoregressive_loss(init, d);
    EXPECT_NEAR(first, ref, 1e-5 * std::abs(ref)) << to_string(t);
  }
}

TEST(DynamicsModel, EveryModelTrainsAndPredictsInsideTheClamp) {
  const Transitions train = linear_system(1000, 3), test = linear_system(50, 4);
  for (ModelType t : {ModelType::kNmMse, ModelType::kNmLl, ModelType::kDmMse, ModelType::kDmLl, ModelType::kAm,
                      ModelType::kAdm}) {
    DynamicsTrainOptions o = small_options(400);
    double first = 0, last = 0;
    o.on_step = [&](int step, double loss) {
      if (step < 10) first += loss / 10;
      if (step >= 390) last += loss / 10;
    };
    const DynamicsModel m = DynamicsModel::train(t, train, o);
    EXPECT_LT(last, first) << to_string(t);
    const MatrixXf p = m.predict(test.states, test.actions);
    ASSERT_TRUE(p.allFinite()) << to_string(t);
    const MatrixXf pn = m.state_normalizer().normalize(p);
    for (int r = 0; r < 7; ++r) {
      EXPECT_GE(pn.row(r).minCoeff(), m.clamp_lo()(r) - 1e-4f) << to_string(t);
      EXPECT_LE(pn.row(r).maxCoeff(), m.clamp_hi()(r) + 1e-4f) << to_string(t);
    }
    // Prediction beats "no change" on the velocity rows after a short training.
    const double err = (p - test.next_states).bottomRows(3).squaredNorm();
    const double base = (test.states - test.next_states).bottomRows(3).squaredNorm();
    EXPECT_LT(err, base) << to_string(t);
  }
}

TEST(DynamicsModel, OutputClampRange) {
  const Transitions train = linear_system(500, 7);
  DynamicsTrainOptions o = small_options(1);
  const DynamicsModel m = DynamicsModel::train(ModelType::kNmMse, train, o);
  const MatrixXf sn = m.state_normalizer().normalize(train.states);
  const MatrixXf nn_ = m.state_normalizer().normalize(train.next_states);
  const float lo_x = std::min(sn.row(kX).minCoeff(), nn_.row(kX).minCoeff());
  EXPECT_FLOAT_EQ(m.clamp_lo()(kX), lo_x - 2.0f);  // x, y widened by 2 normalised units
  const float hi_vx = std::max(sn.row(kVx).maxCoeff(), nn_.row(kVx).maxCoeff());
  EXPECT_FLOAT_EQ(m.clamp_hi()(kVx), hi_vx);
  // sin and cos are not normalised (mean 0, std 1).
  EXPECT_EQ(m.state_normalizer().mean(kSin), 0.0f);
  EXPECT_EQ(m.state_normalizer().std(kCos), 1.0f);
  // Far-out inputs are clamped.
  MatrixXf s = train.states.col(0), a = train.actions.col(0);
  s(kVx, 0) = 1e4f;
  const MatrixXf p = m.state_normalizer().normalize(m.predict(s, a));
  EXPECT_LE(p(kVx, 0), m.clamp_hi()(kVx) + 1e-5f);
}

TEST(DynamicsModel, EnsembleMembersDifferAndAverageIsDeterministic) {
  const Transitions train = linear_system(600, 5), test = linear_system(20, 6);
  DynamicsTrainOptions o = small_options(100);
  o.ensemble = 3;
  o.threads = 1;
  const DynamicsModel a = DynamicsModel::train(ModelType::kDmLl, train, o);
  o.threads = 2;
  const DynamicsModel b = DynamicsModel::train(ModelType::kDmLl, train, o);
  ASSERT_EQ(a.ensemble_size(), 3);
  EXPECT_NE(a.member(0).a.params(), a.member(1).a.params());
  const MatrixXf p0 = a.predict_member(0, test.states, test.actions);
  const MatrixXf p1 = a.predict_member(1, test.states, test.actions);
  const MatrixXf p2 = a.predict_member(2, test.states, test.actions);
  EXPECT_GT((p0 - p1).cwiseAbs().maxCoeff(), 1e-4f);
  const MatrixXf avg = a.predict(test.states, test.actions);
  EXPECT_TRUE(avg.isApprox((p0 + p1 + p2) / 3.0f, 1e-4f));
  EXPECT_EQ(avg, b.predict(test.states, test.actions));  // bit-identical for 1 and 2 threads
  for (int k = 0; k < 3; ++k) EXPECT_EQ(a.member(k).b.params(), b.member(k).b.params());
  o.seed = 6;
  const DynamicsModel c = DynamicsModel::train(ModelType::kDmLl, train, o);
  EXPECT_NE(avg, c.predict(test.states, test.actions));
}

// Naive second method for predict(): every member over all columns at once (no chunks, no
// threads), Alg. 4.1 pass by pass for AM/ADM, clamped, summed in member order and averaged.
MatrixXf naive_member(const DynamicsModel& m, const DynamicsModel::Member& mem, const MatrixXf& s, const MatrixXf& a) {
  const ModelType t = m.type();
  const bool delta = t == ModelType::kDmMse || t == ModelType::kDmLl || t == ModelType::kAdm;
  nn::MlpWorkspace wa, wb;
  DeltaHead head;
  head.h = t == ModelType::kDmMse ? 1 : 2;
  head.dt = m.dt();
  auto clamp = [&](MatrixXf& out, int r, const MatrixXf& v) {
    out.row(r) = v.cwiseMax(m.clamp_lo()(r)).cwiseMin(m.clamp_hi()(r));
  };
  MatrixXf out = MatrixXf::Zero(7, s.cols());
  if (t == ModelType::kAm || t == ModelType::kAdm) {
    for (int i = 0; i < 7; ++i) {
      if (t == ModelType::kAdm && i == kCos) continue;  // predicted with sin
      const MatrixXf x = DynamicsModel::autoregressive_input(s, out, a, i, delta);
      if (t == ModelType::kAm) {
        clamp(out, i, nn::forward(mem.a, x, wa).row(0));
        continue;
      }
      head.forward(nn::forward(mem.a, x, wa), nn::forward(mem.b, x, wb), s, a);
      clamp(out, i, head.mean.row(i));
      if (i == kSin) clamp(out, kCos, head.mean.row(kCos));
    }
  } else {
    MatrixXf x(9, s.cols());
    x << s, a;
    if (delta) x.topRows(4).setZero();  // Eq. 4.4 s~
    if (delta) {
      head.forward(nn::forward(mem.a, x, wa), nn::forward(mem.b, x, wb), s, a);
      out = head.mean;
    } else {
      out = nn::forward(mem.a, x, wa).topRows(7);
    }
  }
  for (int r = 0; r < 7; ++r) clamp(out, r, out.row(r));
  return out;
}

MatrixXf naive_predict(const DynamicsModel& m, const MatrixXf& states, const MatrixXf& actions) {
  const MatrixXf s = m.state_normalizer().normalize(states), a = m.action_normalizer().normalize(actions);
  MatrixXf sum = MatrixXf::Zero(7, s.cols());
  for (int k = 0; k < m.ensemble_size(); ++k) sum += naive_member(m, m.member(k), s, a);
  return m.state_normalizer().denormalize(sum / static_cast<float>(m.ensemble_size()));
}

void expect_same_as_unchunked(const MatrixXf& got, const MatrixXf& naive, const std::string& what) {
  if (f1ope::nn::detail::gemm_is_vectorized()) {
    // The project's GEMM sums every output element in one k-ordered FMA chain, independent of the
    // column count, so the chunked result equals the unchunked one exactly.
    EXPECT_EQ(got, naive) << what;
  } else {
    EXPECT_TRUE(got.isApprox(naive, 1e-5f)) << what;  // Eigen's products may depend on the column count
  }
}

TEST(DynamicsModel, ParallelPredictIsBitIdenticalForAnyThreadCountAndMatchesNaiveAverage) {
  // 75 columns = predict chunks of 32, 32 and 11; 3 members: 9 work items.
  const Transitions train = linear_system(300, 10), test = linear_system(75, 11);
  const int saved = omp_get_max_threads();
  for (ModelType t : {ModelType::kNmMse, ModelType::kNmLl, ModelType::kDmMse, ModelType::kDmLl, ModelType::kAm,
                      ModelType::kAdm}) {
    DynamicsTrainOptions o = small_options(5);
    o.ensemble = 3;
    const DynamicsModel m = DynamicsModel::train(t, train, o);
    omp_set_num_threads(1);
    const MatrixXf p1 = m.predict(test.states, test.actions), q1 = m.predict_member(2, test.states, test.actions);
    for (int threads : {2, 3}) {
      omp_set_num_threads(threads);
      EXPECT_EQ(m.predict(test.states, test.actions), p1) << to_string(t) << ", " << threads << " threads";
      EXPECT_EQ(m.predict_member(2, test.states, test.actions), q1) << to_string(t) << ", " << threads << " threads";
    }
    // Called from inside a parallel region (the benchmark runner's jobs): serial, same bits.
    std::vector<MatrixXf> inner(2);
#pragma omp parallel for num_threads(2)
    for (int k = 0; k < 2; ++k) inner[static_cast<size_t>(k)] = m.predict(test.states, test.actions);
    EXPECT_EQ(inner[0], p1) << to_string(t);
    EXPECT_EQ(inner[1], p1) << to_string(t);
    const MatrixXf sn = m.state_normalizer().normalize(test.states), an = m.action_normalizer().normalize(test.actions);
    expect_same_as_unchunked(p1, naive_predict(m, test.states, test.actions), to_string(t));
    expect_same_as_unchunked(q1, m.state_normalizer().denormalize(naive_member(m, m.member(2), sn, an)), to_string(t));
  }
  omp_set_num_threads(saved);
}

TEST(DynamicsModel, EnsembleMembersTrainOnBootstrapResamplesOfEachBatch) {
  // Member 0 of an ensemble has the initialisation and the batch sequence of a single model; only
  // the per-batch bootstrap resample (§7.4) of its batches differs.
  const Transitions train = linear_system(400, 12), test = linear_system(50, 13);
  for (ModelType t : {ModelType::kNmMse, ModelType::kDmLl}) {
    DynamicsTrainOptions o = small_options(0);
    auto member0 = [&](int ensemble, int steps) {
      o.ensemble = ensemble;
      o.steps = steps;
      return DynamicsModel::train(t, train, o);
    };
    EXPECT_EQ(member0(1, 0).member(0).a.params(), member0(2, 0).member(0).a.params()) << to_string(t);
    const DynamicsModel single = member0(1, 20), ens = member0(2, 20);
    const nn::Normalizer& norm = single.state_normalizer();
    const MatrixXf diff = norm.normalize(single.predict_member(0, test.states, test.actions)) -
                          norm.normalize(ens.predict_member(0, test.states, test.actions));
    // Measured: 8e-3 (DM-LL) and 4e-2 (NM-MSE) with the with-replacement resample, 0 without it and
    // 2e-7 (rounding) if each member only reordered the shared batch (plain shuffling).
    EXPECT_GT(diff.cwiseAbs().maxCoeff(), 1e-4f) << to_string(t);
  }
}

TEST(DynamicsModel, SaveLoadReproducesPredictions) {
  const Transitions train = linear_system(300, 8), test = linear_system(15, 9);
  const auto dir = test::temp_dir("mb_model");
  for (ModelType t : {ModelType::kNmLl, ModelType::kAm, ModelType::kAdm}) {
    DynamicsTrainOptions o = small_options(20);
    o.ensemble = 2;
    const DynamicsModel m = DynamicsModel::train(t, train, o);
    const auto file = dir / (to_string(t) + ".bin");
    m.save(file);
    const DynamicsModel r = DynamicsModel::load(file);
    EXPECT_EQ(r.type(), t);
    EXPECT_EQ(r.ensemble_size(), 2);
    EXPECT_EQ(r.predict(test.states, test.actions), m.predict(test.states, test.actions)) << to_string(t);
  }
  nn::ModelBundle other;
  other.kind = "mlp";
  nn::save_bundle(dir / "other.bin", other);
  EXPECT_THROW_MSG(DynamicsModel::load(dir / "other.bin"), IoError, "[f1ope.ope.E107] model file");
  EXPECT_THROW_MSG(DynamicsModel::load(dir / "absent.bin"), IoError, "[f1ope.nn.E051]");
}

// A cluster trains each ensemble member as a task of its own (train_members) and joins them: the
// joined file must be byte-identical to the ensemble trained in one piece, for every model kind.
TEST(DynamicsModel, MembersTrainedApartJoinBitIdenticalToTheEnsemble) {
  const Transitions train = linear_system(300, 21);
  const auto dir = test::temp_dir("mb_members");
  for (ModelType t : {ModelType::kNmMse, ModelType::kDmLl, ModelType::kAdm}) {
    DynamicsTrainOptions o = small_options(15);
    o.ensemble = 3;
    const DynamicsModel whole = DynamicsModel::train(t, train, o);
    std::vector<DynamicsModel> parts;
    for (int m = 2; m >= 0; --m) parts.insert(parts.begin(), DynamicsModel::train_members(t, train, o, m, 1));
    const DynamicsModel joined = DynamicsModel::join(parts);
    ASSERT_EQ(joined.ensemble_size(), 3);
    whole.save(dir / "whole.bin");
    joined.save(dir / "joined.bin");
    EXPECT_EQ(read_file(dir / "whole.bin"), read_file(dir / "joined.bin")) << to_string(t);
    // A member trained alone is that member of the ensemble, not a non-bootstrapped single model.
    EXPECT_EQ(parts[1].member(0).a.params(), whole.member(1).a.params());
    o.ensemble = 1;
    EXPECT_NE(DynamicsModel::train(t, train, o).member(0).a.params(), whole.member(0).a.params());
  }
  DynamicsTrainOptions o = small_options(2);
  o.ensemble = 2;
  EXPECT_THROW_MSG(DynamicsModel::train_members(ModelType::kAm, train, o, 1, 2), ConfigError, "[f1ope.ope.E1700]");
  EXPECT_THROW_MSG(DynamicsModel::join({}), ConfigError, "[f1ope.ope.E1701]");
  const DynamicsModel a = DynamicsModel::train_members(ModelType::kAm, train, o, 0, 1);
  const DynamicsModel b = DynamicsModel::train_members(ModelType::kNmMse, train, o, 1, 1);
  EXPECT_THROW_MSG(DynamicsModel::join({a, b}), ConfigError, "[f1ope.ope.E1701]");
}

TEST(DynamicsModel, Errors) {
  EXPECT_EQ(parse_model_type("adm"), ModelType::kAdm);
  EXPECT_THROW_MSG(parse_model_type("dm"), ConfigError, "[f1ope.ope.E101] model type 'dm' is unknown");
  Transitions t = linear_system(10, 1);
  DynamicsTrainOptions o = small_options(1);
  o.ensemble = 0;
  EXPECT_THROW_MSG(DynamicsModel::train(ModelType::kAm, t, o), ConfigError,
                   "[f1ope.ope.E103] Invalid configuration. DynamicsTrainOptions::ensemble = 0");
  o = small_options(1);
  o.adam.lr = -1;
  EXPECT_THROW_MSG(DynamicsModel::train(ModelType::kAm, t, o), ConfigError, "DynamicsTrainOptions::adam");
  o = small_options(1);
  Transitions bad = t;
  bad.actions.resize(3, 10);
  EXPECT_THROW_MSG(DynamicsModel::train(ModelType::kAm, bad, o), ShapeError, "[f1ope.ope.E102] Transitions: states 7x10, actions 3x10");
  bad = t;
  bad.states(4, 3) = NAN;
  EXPECT_THROW_MSG(DynamicsModel::train(ModelType::kAm, bad, o), ConfigError, "[f1ope.ope.E105]");
  const DynamicsModel m = DynamicsModel::train(ModelType::kNmMse, t, o);
  EXPECT_THROW_MSG(m.predict(MatrixXf(6, 2), MatrixXf(2, 2)), ShapeError, "[f1ope.ope.E104]");
  EXPECT_THROW_MSG(m.predict_member(1, t.states, t.actions), ShapeError, "[f1ope.ope.E106]");
}

TEST(DynamicsModelBadInput, ModelFileWithDtNotPositiveOrTooLargeAnEnsembleIsRefused) {
  const Transitions train = linear_system(100, 8);
  const auto dir = test::temp_dir("mb_model_dt");
  const DynamicsModel m = DynamicsModel::train(ModelType::kDmMse, train, small_options(2));
  const auto file = dir / "m.bin";
  m.save(file);
  for (const char* dt : {"0", "-0.05", "nan", "inf"}) {
    nn::ModelBundle b = nn::load_bundle(file);
    b.set_attribute("dt", dt);
    nn::save_bundle(dir / "bad.bin", b);
    SCOPED_TRACE(dt);
    EXPECT_THROW_MSG(DynamicsModel::load(dir / "bad.bin"), IoError, "[f1ope.ope.E1423] model file");
  }
  DynamicsTrainOptions o = small_options(1);
  o.ensemble = 1000000;  // `--ensemble 1000000` used to allocate and train for hours
  std::string err;
  EXPECT_FALSE(o.validate(&err));
  EXPECT_NE(err.find("1 <= ensemble <= 64"), std::string::npos) << err;
  o = small_options(1);
  o.hidden = {1 << 20};
  EXPECT_FALSE(o.validate(&err));
  EXPECT_NE(err.find("every size in [1, 8192]"), std::string::npos) << err;
  o = small_options(1);
  o.dt = 0.0f;
  EXPECT_FALSE(o.validate(&err));
}

}  // namespace
}  // namespace f1ope::ope::mb
