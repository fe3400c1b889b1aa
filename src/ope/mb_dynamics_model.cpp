#include "f1ope/ope/mb/dynamics_model.hpp"

#include <omp.h>

#include <algorithm>
#include <cmath>
#include <numeric>
#include <sstream>

#include "f1ope/core/error.hpp"
#include "f1ope/core/rng.hpp"
#include "f1ope/nn/denormals.hpp"
#include "f1ope/nn/loss.hpp"
#include "f1ope/nn/parallel.hpp"
#include "f1ope/ope/mb/delta_head.hpp"

namespace f1ope::ope::mb {

using Eigen::Index;
using Eigen::MatrixXf;
using Eigen::VectorXf;
using nn::Mlp;
using nn::MlpShape;

namespace {

constexpr int kArInput = 3 * kStateDim + kActionDim;  // [s, s', one-hot, a] = 23
constexpr Index kChunkCols = 128;
constexpr Index kPredictCols = 32;  // columns per predict work item; independent of the thread count
constexpr const char* kKind = "mb-dynamics";

bool is_ll(ModelType t) { return t != ModelType::kNmMse && t != ModelType::kDmMse; }
bool is_delta(ModelType t) {
  return t == ModelType::kDmMse || t == ModelType::kDmLl || t == ModelType::kAdm;
}
bool is_autoregressive(ModelType t) { return t == ModelType::kAm || t == ModelType::kAdm; }

/// ADM predicts sin and cos jointly at pass 2 and skips pass 3 (§4.1.5).
std::vector<int> passes(ModelType t) {
  if (t == ModelType::kAdm) return {0, 1, 2, 4, 5, 6};
  return {0, 1, 2, 3, 4, 5, 6};
}

/// Normaliser of §2.3: mean / unbiased std floored at 1e-8; sin, cos rows keep mean 0, std 1.
nn::Normalizer fit_normalizer(const MatrixXf& X, bool cyclic_rows) {
  const Eigen::MatrixXd Xd = X.cast<double>();
  const Eigen::VectorXd mean = Xd.rowwise().mean();
  const double denom = std::max<double>(1.0, static_cast<double>(X.cols() - 1));
  const Eigen::VectorXd var = (Xd.colwise() - mean).array().square().rowwise().sum() / denom;
  nn::Normalizer n{mean.cast<float>(), var.array().sqrt().max(1e-8).cast<float>()};
  if (cyclic_rows) {
    n.mean(kSin) = n.mean(kCos) = 0.0f;
    n.std(kSin) = n.std(kCos) = 1.0f;
  }
  return n;
}

/// [s; a] (Naive Model) into x; for the Delta Model (`delta`) s~ with x, y, sin, cos zeroed
/// (Eq. 4.4 s~; thesis_code_differences.md §7.3).
void fill_state_action_input(const Eigen::Ref<const MatrixXf>& s, const Eigen::Ref<const MatrixXf>& a, bool delta,
                             MatrixXf& x) {
  x.resize(kStateDim + kActionDim, s.cols());
  x.topRows(kStateDim) = s;
  if (delta) x.topRows(4).setZero();
  x.bottomRows(kActionDim) = a;
}

/// Per-chunk scratch of the two-network (A, B) delta models' loss.
struct DeltaChunk {
  MatrixXf d_mean, d_logvar;
  DeltaHead head;
};

/// One training step of a delta model: A and B read the same inputs X and meet in the delta head
/// (Eq. 4.4: dx = A s + B a); the loss of every chunk and both Adam updates run in one fused step
/// (nn::train_step_parallel_pair, bit-identical for any thread count).
double delta_train_step(Mlp& net_a, Mlp& net_b, const MatrixXf& X, const MatrixXf& S, const MatrixXf& Act,
                        const MatrixXf& Y, const MatrixXf& mask, bool ll, float dt, Index batch_total,
                        std::vector<DeltaChunk>& chunks, nn::DataParallelWorkspace& dp_a,
                        nn::DataParallelWorkspace& dp_b, const nn::Adam& adam, nn::AdamState& state_a,
                        nn::AdamState& state_b, int threads) {
  chunks.resize(static_cast<size_t>(nn::ChunkPlan{X.cols(), kChunkCols}.num_chunks()));
  dp_a.chunk_cols = dp_b.chunk_cols = kChunkCols;
  auto loss_fn = [&](const MatrixXf& oa, const MatrixXf& ob, Index c0, Index, MatrixXf& dA, MatrixXf& dB) {
    DeltaChunk& ch = chunks[static_cast<size_t>(c0 / kChunkCols)];
    const Index cn = oa.cols();
    ch.head.h = ll ? 2 : 1;
    ch.head.dt = dt;
    const auto s = S.middleCols(c0, cn);
    const auto a = Act.middleCols(c0, cn);
    ch.head.forward(oa, ob, s, a);
    if (ll) {
      // Eq. 4.3 on the dims in `mask` (all for DM-LL; the pass's dims for ADM, Alg. 4.2).
      ch.d_mean.resize(kStateDim, cn);
      ch.d_logvar.resize(kStateDim, cn);
      const double loss =
          nn::masked_gaussian_nll_loss(ch.head.mean, ch.head.dx.bottomRows(kStateDim), Y.middleCols(c0, cn),
                                       mask.middleCols(c0, cn), ch.d_mean, ch.d_logvar, batch_total);
      ch.head.backward(ch.d_mean, &ch.d_logvar, s, a, dA, dB);
      return loss;
    }
    // MSE, mean over batch and the 7 dims (Eq. 4.1; torch MSELoss).
    ch.d_mean.resize(kStateDim, cn);
    const double loss = nn::mse_loss(ch.head.mean, Y.middleCols(c0, cn), ch.d_mean, batch_total);
    ch.head.backward(ch.d_mean, nullptr, s, a, dA, dB);
    return loss;
  };
  return nn::train_step_parallel_pair(net_a, net_b, X, loss_fn, dp_a, dp_b, adam, state_a, state_b, threads);
}

MatrixXf gather(const MatrixXf& M, const std::vector<Index>& idx) {
  MatrixXf out(M.rows(), static_cast<Index>(idx.size()));
  for (size_t k = 0; k < idx.size(); ++k) out.col(static_cast<Index>(k)) = M.col(idx[k]);
  return out;
}

void clamp_rows(MatrixXf& m, const VectorXf& lo, const VectorXf& hi) {
  m = m.cwiseMax(lo.replicate(1, m.cols())).cwiseMin(hi.replicate(1, m.cols()));
}

}  // namespace

std::string to_string(ModelType t) {
  switch (t) {
    case ModelType::kNmMse: return "nm-mse";
    case ModelType::kNmLl: return "nm-ll";
    case ModelType::kDmMse: return "dm-mse";
    case ModelType::kDmLl: return "dm-ll";
    case ModelType::kAm: return "am";
    case ModelType::kAdm: return "adm";
  }
  return "?";
}

ModelType parse_model_type(const std::string& name) {
  for (ModelType t : {ModelType::kNmMse, ModelType::kNmLl, ModelType::kDmMse, ModelType::kDmLl, ModelType::kAm,
                      ModelType::kAdm})
    if (to_string(t) == name) return t;
  F1OPE_THROW(ConfigError, "ope.E101", "model type '", name, "' is unknown; expected nm-mse, nm-ll, dm-mse, dm-ll, am or adm");
}

bool DynamicsTrainOptions::validate(std::string* error) const {
  auto fail = [&](const std::string& msg) {
    if (error) *error = "Invalid configuration. DynamicsTrainOptions::" + msg;
    return false;
  };
  if (steps < 0) return fail("steps = " + std::to_string(steps) + ". Violated constraint: steps >= 0");
  if (batch_size < 1) return fail("batch_size = " + std::to_string(batch_size) + ". Violated constraint: batch_size >= 1");
  if (ensemble < 1 || ensemble > kMaxEnsemble)
    return fail("ensemble = " + std::to_string(ensemble) + ". Violated constraint: 1 <= ensemble <= " +
                std::to_string(kMaxEnsemble));
  if (static_cast<int>(hidden.size()) > kMaxHiddenLayers)
    return fail("hidden has " + std::to_string(hidden.size()) + " layers. Violated constraint: at most " +
                std::to_string(kMaxHiddenLayers));
  for (int h : hidden)
    if (h < 1 || h > kMaxHiddenWidth)
      return fail("hidden contains " + std::to_string(h) + ". Violated constraint: every size in [1, " +
                  std::to_string(kMaxHiddenWidth) + "]");
  if (!(dt > 0.0f && std::isfinite(dt))) return fail("dt = " + std::to_string(dt) + ". Violated constraint: finite dt > 0");
  if (!(xy_clamp_margin >= 0.0f)) return fail("xy_clamp_margin. Violated constraint: >= 0");
  std::string adam_err;
  if (!adam.validate(&adam_err)) return fail("adam: " + adam_err);
  return true;
}

namespace {
/// autoregressive_input() into x (resized; no allocation when the size is unchanged).
void fill_autoregressive_input(const Eigen::Ref<const MatrixXf>& s, const Eigen::Ref<const MatrixXf>& s_next,
                               const Eigen::Ref<const MatrixXf>& a, int dim, bool delta, MatrixXf& x) {
  x.setZero(kArInput, s.cols());
  x.topRows(kStateDim) = s;
  if (delta) x.topRows(4).setZero();  // ADM: the A/B inputs drop the current x, y, sin, cos
  // Alg. 4.2 line 5: s' with elements from `dim` onwards set to 0.
  if (dim > 0) x.middleRows(kStateDim, dim) = s_next.topRows(dim);
  x.row(2 * kStateDim + dim).setOnes();
  if (delta && dim == kSin) x.row(2 * kStateDim + kCos).setOnes();  // sin and cos jointly
  x.bottomRows(kActionDim) = a;
}
}  // namespace

MatrixXf DynamicsModel::autoregressive_input(const Eigen::Ref<const MatrixXf>& s, const Eigen::Ref<const MatrixXf>& s_next,
                                             const Eigen::Ref<const MatrixXf>& a, int dim, bool delta) {
  MatrixXf x;
  fill_autoregressive_input(s, s_next, a, dim, delta, x);
  return x;
}

namespace {
/// Training inputs of AM/ADM for a batch of n normalised transitions (Alg. 4.2): the batch once
/// per pass, pass p in columns [p n, (p + 1) n), its input built from the TRUE next states.
struct AutoregressiveBatch {
  MatrixXf x;             ///< 23 x passes*n
  MatrixXf mask;          ///< 7 x passes*n: 1 on the dims the pass predicts (its loss rows)
  std::vector<int> dims;  ///< dimension predicted by each pass
};

AutoregressiveBatch autoregressive_batch(ModelType type, const MatrixXf& s, const MatrixXf& s_next, const MatrixXf& a) {
  const bool delta = type == ModelType::kAdm;
  const Index n = s.cols();
  AutoregressiveBatch b;
  b.dims = passes(type);
  const Index np = static_cast<Index>(b.dims.size());
  b.x.resize(kArInput, np * n);
  b.mask.setZero(kStateDim, np * n);
  for (Index p = 0; p < np; ++p) {
    const int i = b.dims[static_cast<size_t>(p)];
    b.x.middleCols(p * n, n) = DynamicsModel::autoregressive_input(s, s_next, a, i, delta);
    b.mask.block(i, p * n, 1, n).setOnes();
    if (delta && i == kSin) b.mask.block(kCos, p * n, 1, n).setOnes();  // sin and cos jointly
  }
  return b;
}
}  // namespace

DynamicsModel DynamicsModel::train(ModelType type, const Transitions& d, const DynamicsTrainOptions& o) {
  return train_members(type, d, o, 0, o.ensemble);
}

DynamicsModel DynamicsModel::join(const std::vector<DynamicsModel>& parts) {
  if (parts.empty()) F1OPE_THROW(ConfigError, "ope.E1701", "DynamicsModel::join: no parts");
  DynamicsModel out = parts.front();
  for (std::size_t i = 1; i < parts.size(); ++i) {
    const DynamicsModel& p = parts[i];
    const auto eq = [](const Eigen::VectorXf& a, const Eigen::VectorXf& b) { return a.size() == b.size() && a == b; };
    const bool same = p.type_ == out.type_ && p.dt_ == out.dt_ && eq(p.clamp_lo_, out.clamp_lo_) &&
                      eq(p.clamp_hi_, out.clamp_hi_) && eq(p.state_norm_.mean, out.state_norm_.mean) &&
                      eq(p.state_norm_.std, out.state_norm_.std) && eq(p.action_norm_.mean, out.action_norm_.mean) &&
                      eq(p.action_norm_.std, out.action_norm_.std);
    if (!same)
      F1OPE_THROW(ConfigError, "ope.E1701", "DynamicsModel::join: part ", i,
                  " is not of the same training (kind, dt, normalisers or clamps differ)");
    out.members_.insert(out.members_.end(), p.members_.begin(), p.members_.end());
  }
  return out;
}

DynamicsModel DynamicsModel::train_members(ModelType type, const Transitions& d, const DynamicsTrainOptions& o,
                                           int first, int count) {
  std::string err;
  if (!o.validate(&err)) F1OPE_THROW(ConfigError, "ope.E103", err);
  const Index N = d.states.cols();
  if (d.states.rows() != kStateDim || d.next_states.rows() != kStateDim || d.actions.rows() != kActionDim ||
      d.next_states.cols() != N || d.actions.cols() != N)
    F1OPE_THROW(ShapeError, "ope.E102", "Transitions: states ", d.states.rows(), "x", N, ", actions ", d.actions.rows(),
                "x", d.actions.cols(), ", next_states ", d.next_states.rows(), "x", d.next_states.cols(),
                "; expected 7xN, 2xN, 7xN");
  if (N < 2) F1OPE_THROW(ConfigError, "ope.E103", "Transitions: need at least 2 transitions, got ", N);
  if (!d.states.allFinite() || !d.actions.allFinite() || !d.next_states.allFinite())
    F1OPE_THROW(ConfigError, "ope.E105", "Transitions: contain NaN or infinite values");

  DynamicsModel model;
  model.type_ = type;
  model.dt_ = o.dt;
  model.state_norm_ = fit_normalizer(d.states, true);
  model.action_norm_ = fit_normalizer(d.actions, false);
  const MatrixXf S = model.state_norm_.normalize(d.states);
  const MatrixXf Sn = model.state_norm_.normalize(d.next_states);
  const MatrixXf A = model.action_norm_.normalize(d.actions);
  // Output clamp: range of the normalised training states, x and y widened (§7.2).
  model.clamp_lo_ = S.rowwise().minCoeff().cwiseMin(Sn.rowwise().minCoeff());
  model.clamp_hi_ = S.rowwise().maxCoeff().cwiseMax(Sn.rowwise().maxCoeff());
  for (int r : {kX, kY}) {
    model.clamp_lo_(r) -= o.xy_clamp_margin;
    model.clamp_hi_(r) += o.xy_clamp_margin;
  }

  const bool ll = is_ll(type), delta = is_delta(type), ar = is_autoregressive(type);
  const int h = ll ? 2 : 1;
  const int in_dim = ar ? kArInput : kStateDim + kActionDim;
  if (first < 0 || count < 1 || first + count > o.ensemble)
    F1OPE_THROW(ConfigError, "ope.E1700", "DynamicsModel::train_members: members [", first, ", ", first + count,
                ") outside the ensemble of ", o.ensemble);
  const int members = count;        // trained here: ensemble members first .. first + count - 1
  const bool bootstrap = o.ensemble > 1;  // §7.4: every member of an ensemble trains on resamples
  model.members_.resize(static_cast<size_t>(members));
  for (int k = 0; k < members; ++k) {
    const int m = first + k;
    Member& mem = model.members_[static_cast<size_t>(k)];
    if (delta) {
      mem.a = Mlp(MlpShape{in_dim, o.hidden, h * kStateDim * kStateDim}, derive_seed(o.seed, 2000 + m, 0), o.init);
      mem.b = Mlp(MlpShape{in_dim, o.hidden, h * kStateDim * kActionDim}, derive_seed(o.seed, 2000 + m, 1), o.init);
    } else {
      const int out = type == ModelType::kAm ? 2 : h * kStateDim;
      mem.a = Mlp(MlpShape{in_dim, o.hidden, out}, derive_seed(o.seed, 2000 + m, 0), o.init);
    }
  }

  const nn::Adam adam(o.adam);
  std::vector<nn::AdamState> state_a, state_b;
  for (const Member& mem : model.members_) {
    state_a.emplace_back(mem.a);
    if (delta) state_b.emplace_back(mem.b);
  }
  // Batches from a reshuffled pass over all transitions (DataLoader with shuffle); members draw
  // bootstrap resamples of each batch from their own streams (§7.4).
  Rng data_rng(derive_seed(o.seed, 0));
  std::vector<Rng> boot_rng;
  for (int k = 0; k < members; ++k) boot_rng.emplace_back(derive_seed(o.seed, 1000 + first + k));
  std::vector<Index> perm(static_cast<size_t>(N));
  std::iota(perm.begin(), perm.end(), Index{0});
  size_t cursor = perm.size();
  const Index bs = std::min<Index>(o.batch_size, N);
  std::vector<Index> batch(static_cast<size_t>(bs)), idx(static_cast<size_t>(bs));
  nn::DataParallelWorkspace dp;
  dp.chunk_cols = kChunkCols;
  nn::DataParallelWorkspace dp_b;
  std::vector<DeltaChunk> chunks;
  const Index np = static_cast<Index>(passes(type).size());

  for (int step = 0; step < o.steps; ++step) {
    for (Index k = 0; k < bs; ++k) {
      if (cursor == perm.size()) {
        for (size_t i = perm.size() - 1; i > 0; --i) std::swap(perm[i], perm[data_rng.uniform_index(i + 1)]);
        cursor = 0;
      }
      batch[static_cast<size_t>(k)] = perm[cursor++];
    }
    double loss_sum = 0.0;
    for (int m = 0; m < members; ++m) {
      Member& mem = model.members_[static_cast<size_t>(m)];
      if (bootstrap)
        for (Index k = 0; k < bs; ++k) idx[static_cast<size_t>(k)] = batch[boot_rng[static_cast<size_t>(m)].uniform_index(bs)];
      else
        idx = batch;
      const MatrixXf s = gather(S, idx), a = gather(A, idx), y = gather(Sn, idx);
      double loss = 0.0;
      if (!ar && !delta) {
        MatrixXf x;
        fill_state_action_input(s, a, false, x);
        loss = nn::train_step_parallel(
            mem.a, x,
            [&](const MatrixXf& out, Index c0, Index n, MatrixXf& dout) {
              if (ll) return nn::gaussian_nll_loss(out, y.middleCols(c0, out.cols()), dout, n);
              return nn::mse_loss(out, y.middleCols(c0, out.cols()), dout, n);
            },
            dp, adam, state_a[static_cast<size_t>(m)], o.threads);
      } else if (type == ModelType::kAm) {
        // Alg. 4.2: all 7 passes stacked along the batch; loss = sum over dims of the batch-mean NLL.
        const AutoregressiveBatch ab = autoregressive_batch(type, s, y, a);
        MatrixXf yt(1, np * bs);
        for (Index p = 0; p < np; ++p) yt.middleCols(p * bs, bs) = y.row(ab.dims[static_cast<size_t>(p)]);
        loss = nn::train_step_parallel(
            mem.a, ab.x,
            [&](const MatrixXf& out, Index c0, Index, MatrixXf& dout) {
              return nn::gaussian_nll_loss(out, yt.middleCols(c0, out.cols()), dout, bs);
            },
            dp, adam, state_a[static_cast<size_t>(m)], o.threads);
      } else {
        MatrixXf x, srep, arep, yrep, mask;
        if (type == ModelType::kAdm) {
          AutoregressiveBatch ab = autoregressive_batch(type, s, y, a);
          x = std::move(ab.x);
          mask = std::move(ab.mask);
          srep = s.replicate(1, np);
          arep = a.replicate(1, np);
          yrep = y.replicate(1, np);
        } else {
          fill_state_action_input(s, a, true, x);
          srep = s;
          arep = a;
          yrep = y;
          mask = MatrixXf::Ones(kStateDim, bs);
        }
        loss = delta_train_step(mem.a, mem.b, x, srep, arep, yrep, mask, ll, o.dt, bs, chunks,
                                dp, dp_b, adam, state_a[static_cast<size_t>(m)], state_b[static_cast<size_t>(m)],
                                o.threads);
      }
      loss_sum += loss;
    }
    if (o.on_step) o.on_step(step, loss_sum / members);
  }
  return model;
}

/// Per-thread scratch of predict(): inputs, network caches and delta head of one column chunk.
struct DynamicsModel::PredictWorkspace {
  nn::MlpWorkspace wa, wb;
  DeltaHead head;
  MatrixXf x;    ///< network input
  MatrixXf out;  ///< the chunk's clamped normalised prediction, 7 x w
};

void DynamicsModel::predict_chunk(const Member& mem, const Eigen::Ref<const MatrixXf>& s,
                                  const Eigen::Ref<const MatrixXf>& a, PredictWorkspace& ws) const {
  MatrixXf& out = ws.out;
  const bool delta = is_delta(type_);
  ws.head.h = is_ll(type_) ? 2 : 1;
  ws.head.dt = dt_;
  if (!is_autoregressive(type_)) {
    fill_state_action_input(s, a, delta, ws.x);
    const MatrixXf& oa = nn::forward(mem.a, ws.x, ws.wa);
    if (delta) {
      ws.head.forward(oa, nn::forward(mem.b, ws.x, ws.wb), s, a);  // Eq. 4.4
      out = ws.head.mean;
    } else {
      out = oa.topRows(kStateDim);
    }
  } else {
    // Alg. 4.1: fill s' one dimension at a time, each conditioned on the dims already predicted
    // (ADM: sin and cos jointly, §4.1.5).
    out.setZero(kStateDim, s.cols());
    for (int i : passes(type_)) {
      fill_autoregressive_input(s, out, a, i, delta, ws.x);
      const MatrixXf& oa = nn::forward(mem.a, ws.x, ws.wa);
      if (!delta) {
        out.row(i) = oa.row(0).cwiseMax(clamp_lo_(i)).cwiseMin(clamp_hi_(i));
        continue;
      }
      ws.head.forward(oa, nn::forward(mem.b, ws.x, ws.wb), s, a);
      const int last = i == kSin ? int{kCos} : i;
      for (int r = i; r <= last; ++r) out.row(r) = ws.head.mean.row(r).cwiseMax(clamp_lo_(r)).cwiseMin(clamp_hi_(r));
    }
  }
  clamp_rows(out, clamp_lo_, clamp_hi_);
}

std::vector<MatrixXf> DynamicsModel::predict_normalized(int m0, int m1, const MatrixXf& s, const MatrixXf& a) const {
  // Work items (member, chunk of kPredictCols columns): a fixed width, so the result does not depend
  // on the thread count; with the project's GEMM kernels (nn/detail/gemm.hpp: one k-ordered FMA
  // chain per element) it equals the unchunked result bit for bit. Nothing inside throws (network
  // shapes are checked on train/load).
  const nn::ChunkPlan plan{s.cols(), kPredictCols};
  const int nc = plan.num_chunks(), items = (m1 - m0) * nc;
  std::vector<MatrixXf> out(static_cast<size_t>(m1 - m0), MatrixXf(kStateDim, s.cols()));
#pragma omp parallel if (items > 1 && !omp_in_parallel())
  {
    nn::ScopedFlushDenormals ftz;  // per thread
    PredictWorkspace ws;
#pragma omp for schedule(dynamic)
    for (int it = 0; it < items; ++it) {
      const int m = it / nc, c = it % nc;
      const Index c0 = plan.begin(c), w = plan.size(c);
      predict_chunk(members_[static_cast<size_t>(m0 + m)], s.middleCols(c0, w), a.middleCols(c0, w), ws);
      out[static_cast<size_t>(m)].middleCols(c0, w) = ws.out;
    }
  }
  return out;
}

namespace {
void check_predict_args(const Eigen::Ref<const MatrixXf>& s, const Eigen::Ref<const MatrixXf>& a) {
  if (s.rows() != kStateDim || a.rows() != kActionDim || a.cols() != s.cols())
    F1OPE_THROW(ShapeError, "ope.E104", "DynamicsModel::predict: states ", s.rows(), "x", s.cols(), ", actions ",
                a.rows(), "x", a.cols(), "; expected 7xn and 2xn");
}
}  // namespace

MatrixXf DynamicsModel::predict_member(int member, const Eigen::Ref<const MatrixXf>& states,
                                       const Eigen::Ref<const MatrixXf>& actions) const {
  check_predict_args(states, actions);
  if (member < 0 || member >= ensemble_size())
    F1OPE_THROW(ShapeError, "ope.E106", "DynamicsModel::predict_member: member ", member, " of ", ensemble_size());
  nn::ScopedFlushDenormals ftz;
  const MatrixXf s = state_norm_.normalize(states), a = action_norm_.normalize(actions);
  return state_norm_.denormalize(predict_normalized(member, member + 1, s, a)[0]);
}

MatrixXf DynamicsModel::predict(const Eigen::Ref<const MatrixXf>& states, const Eigen::Ref<const MatrixXf>& actions) const {
  check_predict_args(states, actions);
  nn::ScopedFlushDenormals ftz;
  const MatrixXf s = state_norm_.normalize(states), a = action_norm_.normalize(actions);
  MatrixXf sum = MatrixXf::Zero(kStateDim, states.cols());
  for (const MatrixXf& p : predict_normalized(0, ensemble_size(), s, a)) sum += p;  // fixed member order
  return state_norm_.denormalize(sum / static_cast<float>(members_.size()));
}

void DynamicsModel::save(const std::filesystem::path& path) const {
  nn::ModelBundle b;
  b.kind = kKind;
  b.set_attribute("model", to_string(type_));
  b.set_attribute("ensemble", std::to_string(members_.size()));
  std::ostringstream dt;
  dt.precision(9);
  dt << dt_;
  b.set_attribute("dt", dt.str());
  b.set_normalizer("state", state_norm_);
  b.set_normalizer("action", action_norm_);
  b.set_vector("clamp.lo", clamp_lo_);
  b.set_vector("clamp.hi", clamp_hi_);
  for (size_t m = 0; m < members_.size(); ++m) {
    b.add_net("m" + std::to_string(m) + ".a", members_[m].a);
    if (is_delta(type_)) b.add_net("m" + std::to_string(m) + ".b", members_[m].b);
  }
  nn::save_bundle(path, b);
}

DynamicsModel DynamicsModel::load(const std::filesystem::path& path) {
  const nn::ModelBundle b = nn::load_bundle(path);
  const std::string src = path.string();
  if (b.kind != kKind)
    F1OPE_THROW(IoError, "ope.E107", "model file ", src, ": holds a '", b.kind, "' model, expected '", kKind, "'");
  DynamicsModel m;
  try {
    m.type_ = parse_model_type(b.attribute("model", src));
  } catch (const ConfigError&) {
    F1OPE_THROW(IoError, "ope.E108", "model file ", src, ": unknown model type '", b.attribute("model", src), "'");
  }
  int members = 0;
  try {
    members = std::stoi(b.attribute("ensemble", src));
    m.dt_ = std::stof(b.attribute("dt", src));
  } catch (const std::logic_error&) {
    F1OPE_THROW(IoError, "ope.E108", "model file ", src, ": attributes 'ensemble'/'dt' are not numbers");
  }
  if (members < 1 || members > kMaxEnsemble)
    F1OPE_THROW(IoError, "ope.E108", "model file ", src, ": ensemble size ", members, " is outside [1, ", kMaxEnsemble,
                "]");
  if (!(std::isfinite(m.dt_) && m.dt_ > 0.0f && m.dt_ <= 10.0f))
    F1OPE_THROW(IoError, "ope.E1423", "model file ", src, ": dt ", m.dt_, " [s] must be in (0, 10]");
  m.state_norm_ = b.normalizer("state", src);
  m.action_norm_ = b.normalizer("action", src);
  m.clamp_lo_ = b.vector("clamp.lo", src);
  m.clamp_hi_ = b.vector("clamp.hi", src);
  if (m.state_norm_.dim() != kStateDim || m.action_norm_.dim() != kActionDim || m.clamp_lo_.size() != kStateDim ||
      m.clamp_hi_.size() != kStateDim)
    F1OPE_THROW(IoError, "ope.E108", "model file ", src, ": normaliser/clamp dimensions are not 7/2/7/7");
  const bool ll = is_ll(m.type_), delta = is_delta(m.type_), ar = is_autoregressive(m.type_);
  const int h = ll ? 2 : 1;
  const int in_dim = ar ? kArInput : kStateDim + kActionDim;
  for (int k = 0; k < members; ++k) {
    Member mem;
    const Mlp& na = b.net("m" + std::to_string(k) + ".a", src);
    const int out_a = delta ? h * kStateDim * kStateDim : (m.type_ == ModelType::kAm ? 2 : h * kStateDim);
    MlpShape want_a{in_dim, na.shape().hidden, out_a};
    mem.a = b.net("m" + std::to_string(k) + ".a", src, &want_a);
    if (delta) {
      MlpShape want_b{in_dim, na.shape().hidden, h * kStateDim * kActionDim};
      mem.b = b.net("m" + std::to_string(k) + ".b", src, &want_b);
    }
    m.members_.push_back(std::move(mem));
  }
  return m;
}

}  // namespace f1ope::ope::mb
