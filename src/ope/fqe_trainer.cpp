#include <omp.h>

#include <algorithm>
#include <cmath>
#include <iomanip>
#include <iostream>
#include <limits>
#include <sstream>
#include <utility>

#include "f1ope/core/error.hpp"
#include "f1ope/core/stop_request.hpp"
#include "f1ope/core/rng.hpp"
#include "f1ope/nn/denormals.hpp"
#include "f1ope/nn/loss.hpp"
#include "f1ope/ope/fqe/fqe.hpp"

namespace f1ope::ope::fqe {

namespace {

constexpr Eigen::Index kPredictChunk = 512;
constexpr const char* kCheckpointFormat = "2";  // 2: records the sampler id

std::string fmt_double(double v) {
  std::ostringstream os;
  os << std::setprecision(17) << v;
  return os.str();
}
std::string fmt_float(float v) {
  std::ostringstream os;
  os << std::setprecision(9) << v;
  return os.str();
}

// Canonical description of everything in FqeOptions that changes the numbers of a step.
std::string options_signature(const FqeOptions& o) {
  std::ostringstream os;
  os << "variant=" << to_string(o.variant) << ";hidden=";
  for (std::size_t i = 0; i < o.hidden.size(); ++i) os << (i ? "," : "") << o.hidden[i];
  os << ";gamma=" << fmt_double(o.gamma) << ";lr=" << fmt_double(o.lr) << ";wd=" << fmt_double(o.weight_decay)
     << ";batch=" << o.batch_size << ";tau=" << fmt_double(o.tau) << ";scale=" << fmt_float(o.value_scale)
     << ";support=" << fmt_float(o.support.v_min) << ":" << fmt_float(o.support.v_max) << ":"
     << o.support.num_atoms << ";chunk=" << o.chunk_cols << ";init=" << static_cast<int>(o.init);
  return os.str();
}

nn::MlpShape q_shape(const FqeOptions& o, int state_dim, int action_dim) {
  nn::MlpShape s;
  s.input = state_dim + action_dim;
  s.hidden = o.hidden;
  s.output = o.variant == Variant::kL2 ? 1 : o.support.num_atoms;
  return s;
}

int num_threads_of(int requested) { return requested > 0 ? requested : omp_get_max_threads(); }

long long parse_ll(const std::string& s, const std::string& what, const std::string& file) {
  try {
    std::size_t pos = 0;
    const long long v = std::stoll(s, &pos);
    if (pos == s.size()) return v;
  } catch (const std::exception&) {
  }
  F1OPE_THROW(IoError, "ope.E119", file, ": attribute ", what, " = '", s, "' is not an integer");
}

float parse_f(const std::string& s, const std::string& what, const std::string& file) {
  try {
    std::size_t pos = 0;
    const float v = std::stof(s, &pos);
    if (pos == s.size() && std::isfinite(v)) return v;
  } catch (const std::exception&) {
  }
  F1OPE_THROW(IoError, "ope.E119", file, ": attribute ", what, " = '", s, "' is not a number");
}

}  // namespace

std::string to_string(Variant v) { return v == Variant::kL2 ? "l2" : "dd"; }

Variant parse_variant(const std::string& name) {
  if (name == "l2") return Variant::kL2;
  if (name == "dd") return Variant::kDistributional;
  F1OPE_THROW(ConfigError, "ope.E110", "FQE variant '", name, "': expected one of l2, dd");
}

bool FqeOptions::validate(std::string* error) const {
  std::ostringstream os;
  auto fail = [&](const char* field, const auto& value, const char* constraint) {
    os << "Invalid configuration. FqeOptions::" << field << " = " << value << ". Violated constraint: " << constraint;
    if (error) *error = os.str();
    return false;
  };
  if (hidden.empty()) return fail("hidden", "[]", "at least one hidden layer");
  if (hidden.size() > 16) return fail("hidden", hidden.size(), "at most 16 hidden layers");
  for (int h : hidden)
    if (h < 1 || h > 8192) return fail("hidden", h, "every width in [1, 8192]");
  if (!(gamma > 0.0 && gamma <= 1.0)) return fail("gamma", gamma, "in (0, 1]");
  if (!(lr > 0.0) || !std::isfinite(lr)) return fail("lr", lr, "> 0");
  if (!(weight_decay >= 0.0) || !std::isfinite(weight_decay)) return fail("weight_decay", weight_decay, ">= 0");
  if (batch_size < 1) return fail("batch_size", batch_size, ">= 1");
  if (num_steps < 0) return fail("num_steps", num_steps, ">= 0");
  if (!(tau >= 0.0 && tau <= 1.0)) return fail("tau", tau, "in [0, 1]");
  if (!(value_scale > 0.0f) || !std::isfinite(value_scale)) return fail("value_scale", value_scale, "> 0");
  std::string serr;
  if (!support.validate(&serr)) return fail("support", serr, "valid support");
  if (checkpoint_every < 0) return fail("checkpoint_every", checkpoint_every, ">= 0");
  if (num_threads < 0) return fail("num_threads", num_threads, ">= 0");
  if (chunk_cols < 1) return fail("chunk_cols", chunk_cols, ">= 1");
  return true;
}

void TransitionSet::validate(const std::string& what) const {
  const Eigen::Index n = rewards.size();
  if (n == 0) F1OPE_THROW(ShapeError, "ope.E111", what, ": no transitions");
  if (states.cols() != n || actions.cols() != n || mask.size() != n || next_states.cols() != n ||
      next_states.rows() != states.rows())
    F1OPE_THROW(ShapeError, "ope.E111", what, ": states ", states.rows(), "x", states.cols(), ", actions ",
                actions.rows(), "x", actions.cols(), ", rewards ", n, ", mask ", mask.size(), ", next_states ",
                next_states.rows(), "x", next_states.cols(), ": expected Ds x N, Da x N, N, N, Ds x N");
  if (states.rows() + actions.rows() == 0) F1OPE_THROW(ShapeError, "ope.E111", what, ": no features");
  if (!states.allFinite()) F1OPE_THROW(ConfigError, "ope.E112", what, ".states: non-finite value");
  if (!actions.allFinite()) F1OPE_THROW(ConfigError, "ope.E112", what, ".actions: non-finite value");
  if (!next_states.allFinite()) F1OPE_THROW(ConfigError, "ope.E112", what, ".next_states: non-finite value");
  for (Eigen::Index i = 0; i < n; ++i) {
    if (!std::isfinite(rewards(i)))
      F1OPE_THROW(ConfigError, "ope.E112", what, ".rewards(", i, ") = ", rewards(i), ": not finite");
    if (!(mask(i) >= 0.0f && mask(i) <= 1.0f))
      F1OPE_THROW(ConfigError, "ope.E112", what, ".mask(", i, ") = ", mask(i), ": must be in [0, 1]");
  }
}

std::uint32_t TransitionSet::fingerprint() const {
  std::string bytes;
  auto add = [&](const float* p, Eigen::Index n) {
    bytes.append(reinterpret_cast<const char*>(p), static_cast<std::size_t>(n) * sizeof(float));
  };
  add(states.data(), states.size());
  add(actions.data(), actions.size());
  add(rewards.data(), rewards.size());
  add(mask.data(), mask.size());
  add(next_states.data(), next_states.size());
  const Eigen::Index dims[3] = {states.rows(), actions.rows(), rewards.size()};
  bytes.append(reinterpret_cast<const char*>(dims), sizeof(dims));
  return nn::crc32(bytes.data(), bytes.size());
}

// --- FqeModel ---

FqeModel::FqeModel(Variant variant, nn::Mlp net, int state_dim, int action_dim, float value_scale, Support support)
    : variant_(variant),
      net_(std::move(net)),
      state_dim_(state_dim),
      action_dim_(action_dim),
      value_scale_(value_scale),
      support_(support) {
  const int want_out = variant_ == Variant::kL2 ? 1 : support_.num_atoms;
  if (net_.input_dim() != state_dim + action_dim || net_.output_dim() != want_out)
    F1OPE_THROW(ShapeError, "ope.E113", "FqeModel: network ", net_.shape().to_string(), " does not fit state_dim ",
                state_dim, " + action_dim ", action_dim, " -> ", want_out, " outputs (", to_string(variant_), ")");
}

void FqeModel::q_values(const Eigen::Ref<const MatrixXf>& states, const Eigen::Ref<const MatrixXf>& actions,
                        Eigen::Ref<VectorXf> out) const {
  const Eigen::Index m = states.cols();
  if (states.rows() != state_dim_ || actions.rows() != action_dim_ || actions.cols() != m || out.size() != m)
    F1OPE_THROW(ShapeError, "ope.E113", "FqeModel::q_values: states ", states.rows(), "x", m, ", actions ",
                actions.rows(), "x", actions.cols(), ", out ", out.size(), "; model expects ", state_dim_, " x M, ",
                action_dim_, " x M, M");
  const nn::ChunkPlan plan{m, kPredictChunk};
  const int nc = plan.num_chunks();
  const VectorXf z = support_.atoms();
  Eigen::setNbThreads(1);
#pragma omp parallel
  {
    nn::ScopedFlushDenormals ftz;
    nn::MlpWorkspace ws;
    MatrixXf x, p;
#pragma omp for schedule(static)
    for (int c = 0; c < nc; ++c) {
      const Eigen::Index b = plan.begin(c), len = plan.size(c);
      x.resize(state_dim_ + action_dim_, len);
      x.topRows(state_dim_) = states.middleCols(b, len);
      x.bottomRows(action_dim_) = actions.middleCols(b, len);
      const MatrixXf& o = nn::forward(net_, x, ws);
      if (variant_ == Variant::kL2) {
        // Readout: clamp(100 net, v_min, v_max) (thesis_code_differences.md §8).
        out.segment(b, len) = (value_scale_ * o.row(0).transpose().array())
                                  .max(support_.v_min)
                                  .min(support_.v_max)
                                  .matrix();
      } else {
        p.resize(o.rows(), o.cols());
        softmax_columns(o, p);
        out.segment(b, len) = p.transpose() * z;  // Eq. 4.6: E[Z] = sum_j p_j z_j
      }
    }
  }
}

VectorXf FqeModel::q_values(const Eigen::Ref<const MatrixXf>& states, const Eigen::Ref<const MatrixXf>& actions) const {
  VectorXf out(states.cols());
  q_values(states, actions, out);
  return out;
}

void FqeModel::save(const std::filesystem::path& path,
                    const std::vector<std::pair<std::string, std::string>>& attributes,
                    const std::vector<std::pair<std::string, nn::Normalizer>>& normalizers) const {
  nn::ModelBundle b;
  b.kind = "fqe-" + to_string(variant_);
  for (const auto& [k, v] : attributes) b.set_attribute(k, v);
  b.set_attribute("fqe.variant", to_string(variant_));
  b.set_attribute("fqe.state_dim", std::to_string(state_dim_));
  b.set_attribute("fqe.action_dim", std::to_string(action_dim_));
  b.set_attribute("fqe.value_scale", fmt_float(value_scale_));
  b.set_attribute("fqe.v_min", fmt_float(support_.v_min));
  b.set_attribute("fqe.v_max", fmt_float(support_.v_max));
  b.set_attribute("fqe.num_atoms", std::to_string(support_.num_atoms));
  for (const auto& [name, n] : normalizers) b.set_normalizer(name, n);
  b.add_net("q", net_);
  nn::save_bundle(path, b);
}

FqeModel FqeModel::load(const std::filesystem::path& path, nn::ModelBundle* bundle) {
  nn::ModelBundle b = nn::load_bundle(path);
  const std::string src = path.string();
  if (b.kind != "fqe-l2" && b.kind != "fqe-dd")
    F1OPE_THROW(IoError, "ope.E119", src, ": model kind '", b.kind, "' is not an FQE model (fqe-l2 | fqe-dd)");
  Variant v;
  try {
    v = parse_variant(b.attribute("fqe.variant", src));
  } catch (const ConfigError& e) {
    F1OPE_THROW(IoError, "ope.E119", src, ": ", e.what());
  }
  Support s;
  s.v_min = parse_f(b.attribute("fqe.v_min", src), "fqe.v_min", src);
  s.v_max = parse_f(b.attribute("fqe.v_max", src), "fqe.v_max", src);
  s.num_atoms = static_cast<int>(parse_ll(b.attribute("fqe.num_atoms", src), "fqe.num_atoms", src));
  std::string err;
  if (!s.validate(&err)) F1OPE_THROW(IoError, "ope.E119", src, ": ", err);
  const int ds = static_cast<int>(parse_ll(b.attribute("fqe.state_dim", src), "fqe.state_dim", src));
  const int da = static_cast<int>(parse_ll(b.attribute("fqe.action_dim", src), "fqe.action_dim", src));
  const float scale = parse_f(b.attribute("fqe.value_scale", src), "fqe.value_scale", src);
  if (!(scale > 0.0f)) F1OPE_THROW(IoError, "ope.E119", src, ": fqe.value_scale ", scale, " must be > 0");
  const nn::Mlp& net = b.net("q", src);
  FqeModel m;
  try {
    m = FqeModel(v, net, ds, da, scale, s);
  } catch (const ShapeError& e) {
    F1OPE_THROW(IoError, "ope.E119", src, ": ", e.what());
  }
  if (bundle) *bundle = std::move(b);
  return m;
}

void l2_targets(const Eigen::Ref<const MatrixXf>& target_out, const Eigen::Ref<const VectorXf>& rewards,
                const Eigen::Ref<const VectorXf>& discount, float value_scale, const Support& support,
                Eigen::Ref<MatrixXf> y) {
  const Eigen::Index n = target_out.cols();
  if (target_out.rows() != 1 || rewards.size() != n || discount.size() != n || y.rows() != 1 || y.cols() != n)
    F1OPE_THROW(ShapeError, "ope.E113", "l2_targets: target_out ", target_out.rows(), "x", n, ", rewards ",
                rewards.size(), ", discount ", discount.size(), ", y ", y.rows(), "x", y.cols());
  // Eq. 4.5 target: y = clamp(r + gamma m Q'(s', a'), v_min, v_max), Q' = scale * net'.
  for (Eigen::Index c = 0; c < n; ++c)
    y(0, c) = std::clamp(rewards(c) + discount(c) * (value_scale * target_out(0, c)), support.v_min, support.v_max);
}

// --- FqeTrainer ---

FqeTrainer::FqeTrainer(const TransitionSet& data, ActionSampler next_action_sampler, FqeOptions options,
                       std::uint64_t seed)
    : data_(data), sampler_(std::move(next_action_sampler)), opt_(std::move(options)), seed_(seed) {
  std::string err;
  if (!opt_.validate(&err)) F1OPE_THROW(ConfigError, "ope.E114", err);
  if (!sampler_) F1OPE_THROW(ConfigError, "ope.E114", "FqeTrainer: no next-action sampler given");
  data_.validate("FqeTrainer data");
  net_ = nn::Mlp(q_shape(opt_, data_.state_dim(), data_.action_dim()), derive_seed(seed_, 0), opt_.init);
  target_ = net_;  // tau = 1 copy at init (§8)
  nn::AdamOptions ao;
  ao.lr = opt_.lr;
  ao.weight_decay = opt_.weight_decay;
  ao.decoupled_weight_decay = true;  // AdamW (thesis_code_differences.md §8)
  adam_ = nn::Adam(ao);
  adam_state_ = nn::AdamState(net_);
  dp_.chunk_cols = opt_.chunk_cols;
}

long long FqeTrainer::steps_per_epoch() const {
  const long long n = data_.size(), b = opt_.batch_size;
  return (n + b - 1) / b;
}

void FqeTrainer::begin_epoch(long long epoch) {
  const Eigen::Index n = data_.size();
  perm_.resize(static_cast<std::size_t>(n));
  for (Eigen::Index i = 0; i < n; ++i) perm_[static_cast<std::size_t>(i)] = i;
  Rng rng(derive_seed(seed_, 1, static_cast<std::uint64_t>(epoch)));
  for (Eigen::Index i = n - 1; i > 0; --i)  // Fisher-Yates
    std::swap(perm_[static_cast<std::size_t>(i)],
              perm_[static_cast<std::size_t>(rng.uniform_index(static_cast<std::uint64_t>(i + 1)))]);
  next_actions_.resize(data_.action_dim(), n);
  next_actions_.setConstant(std::numeric_limits<float>::quiet_NaN());
  sampler_(derive_seed(seed_, 2, static_cast<std::uint64_t>(epoch)), next_actions_);
  if (!next_actions_.allFinite())
    F1OPE_THROW(EstimationError, "ope.E118", "FqeTrainer: the next-action sampler left non-finite actions (epoch ",
                epoch, ")");
  epoch_ = epoch;
}

double FqeTrainer::train_step() {
  const long long spe = steps_per_epoch();
  const long long epoch = step_ / spe;
  if (epoch != epoch_) begin_epoch(epoch);
  const Eigen::Index n = data_.size();
  const Eigen::Index b0 = static_cast<Eigen::Index>(step_ % spe) * opt_.batch_size;
  const Eigen::Index nb = std::min<Eigen::Index>(opt_.batch_size, n - b0);
  const int ds = data_.state_dim(), da = data_.action_dim();
  x_.resize(ds + da, nb);
  xn_.resize(ds + da, nb);
  r_.resize(nb);
  disc_.resize(nb);
  const float gamma = static_cast<float>(opt_.gamma);
  for (Eigen::Index k = 0; k < nb; ++k) {
    const Eigen::Index i = perm_[static_cast<std::size_t>(b0 + k)];
    x_.col(k).head(ds) = data_.states.col(i);
    x_.col(k).tail(da) = data_.actions.col(i);
    xn_.col(k).head(ds) = data_.next_states.col(i);
    xn_.col(k).tail(da) = next_actions_.col(i);
    r_(k) = data_.rewards(i);
    disc_(k) = gamma * data_.mask(i);  // (1 - d) gamma: terminal transitions bootstrap nothing
  }
  const bool l2 = opt_.variant == Variant::kL2;
  const int out_dim = net_.output_dim();
  y_.resize(out_dim, nb);
  // Q_theta'(s', a') for the whole batch first (nn::predict_parallel, feature-parallel like the
  // step), then one fused parallel step (nn::train_step_parallel): per chunk, the Bellman targets
  // from those values and the loss of the online network; then AdamW and the Polyak update
  // theta' <- tau theta + (1 - tau) theta' range by range.
  const Eigen::Index cc = opt_.chunk_cols;
  const nn::ChunkPlan plan{nb, cc};
  const auto nc = static_cast<std::size_t>(plan.num_chunks());
  target_probs_.resize(nc);
  const int nt = num_threads_of(opt_.num_threads);
  target_q_.resize(out_dim, nb);
  target_dp_.chunk_cols = cc;
  nn::predict_parallel(target_, xn_, target_q_, target_dp_, nt);
  auto bellman_targets = [&](Eigen::Index cb, Eigen::Index len) {
    const auto c = static_cast<std::size_t>(cb / cc);
    const auto o = target_q_.middleCols(cb, len);
    if (l2) {
      l2_targets(o, r_.segment(cb, len), disc_.segment(cb, len), opt_.value_scale, opt_.support,
                 y_.middleCols(cb, len));
    } else {
      MatrixXf& probs = target_probs_[c];
      probs.resize(o.rows(), o.cols());
      softmax_columns(o, probs);  // Eq. 4.6 under theta'
      c51_project(probs, r_.segment(cb, len), disc_.segment(cb, len), opt_.support, y_.middleCols(cb, len));
    }
  };
  const nn::PolyakTarget polyak{&target_, static_cast<float>(opt_.tau)};
  double loss;
  if (l2) {
    const float scale = opt_.value_scale;
    loss = nn::train_step_parallel(
        net_, x_,
        [&](const MatrixXf& out, Eigen::Index cb, Eigen::Index, MatrixXf& d_out) {
          bellman_targets(cb, out.cols());
          // Eq. 4.5: sum_n (y_n - scale net_n)^2, d/dnet = 2 scale (scale net - y).
          const auto diff = (scale * out.array() - y_.middleCols(cb, out.cols()).array()).eval();
          d_out = (2.0f * scale * diff).matrix();
          return diff.cast<double>().square().sum();
        },
        dp_, adam_, adam_state_, nt, polyak);
  } else {
    loss = nn::train_step_parallel(
        net_, x_,
        [&](const MatrixXf& out, Eigen::Index cb, Eigen::Index total, MatrixXf& d_out) {
          bellman_targets(cb, out.cols());
          // Eq. 4.8: cross-entropy to the projected target, mean over the batch (§8).
          return nn::cross_entropy_loss(out, y_.middleCols(cb, out.cols()), d_out, total);
        },
        dp_, adam_, adam_state_, nt, polyak);
  }
  ++step_;
  return loss;
}

double FqeTrainer::train(long long n, const std::function<void(long long, double)>& on_step) {
  const long long end = std::min(step_ + std::max(0LL, n), opt_.num_steps);
  double sum = 0.0;
  long long count = 0;
  while (step_ < end) {
    const double l = train_step();
    sum += l;
    ++count;
    if (on_step) on_step(step_, l);
  }
  return count ? sum / static_cast<double>(count) : 0.0;
}

FqeModel FqeTrainer::model() const {
  return FqeModel(opt_.variant, target_, data_.state_dim(), data_.action_dim(), opt_.value_scale, opt_.support);
}

void FqeTrainer::save_checkpoint(const std::filesystem::path& path) const {
  nn::ModelBundle b;
  b.kind = "fqe-checkpoint";
  b.set_attribute("format", kCheckpointFormat);
  b.set_attribute("options", options_signature(opt_));
  b.set_attribute("seed", std::to_string(seed_));
  b.set_attribute("sampler", opt_.sampler_id);
  b.set_attribute("step", std::to_string(step_));
  b.set_attribute("data.size", std::to_string(data_.size()));
  b.set_attribute("data.fingerprint", std::to_string(data_.fingerprint()));
  b.set_attribute("adam.t", std::to_string(adam_state_.step_count()));
  b.set_vector("adam.m", adam_state_.m());
  b.set_vector("adam.v", adam_state_.v());
  b.add_net("q", net_);
  b.add_net("q_target", target_);
  nn::save_bundle(path, b);
}

void FqeTrainer::load_checkpoint(const std::filesystem::path& path) {
  const nn::ModelBundle b = nn::load_bundle(path);
  const std::string src = path.string();
  if (b.kind != "fqe-checkpoint")
    F1OPE_THROW(IoError, "ope.E119", src, ": kind '", b.kind, "' is not an FQE checkpoint");
  if (b.attribute("format", src) != kCheckpointFormat)
    F1OPE_THROW(IoError, "ope.E119", src, ": checkpoint format ", b.attribute("format", src), ", expected ",
                kCheckpointFormat, " (format 1 did not record the sampler id): delete it to train from step 0");
  auto mismatch = [&](const char* what, const std::string& got, const std::string& want) {
    F1OPE_THROW(ConfigError, "ope.E115", src, ": checkpoint ", what, " '", got, "' differs from this run's '", want,
                "'");
  };
  if (b.attribute("options", src) != options_signature(opt_))
    mismatch("options", b.attribute("options", src), options_signature(opt_));
  if (b.attribute("seed", src) != std::to_string(seed_)) mismatch("seed", b.attribute("seed", src), std::to_string(seed_));
  if (b.attribute("sampler", src) != opt_.sampler_id) mismatch("sampler", b.attribute("sampler", src), opt_.sampler_id);
  if (b.attribute("data.size", src) != std::to_string(data_.size()))
    mismatch("data.size", b.attribute("data.size", src), std::to_string(data_.size()));
  if (b.attribute("data.fingerprint", src) != std::to_string(data_.fingerprint()))
    mismatch("data.fingerprint", b.attribute("data.fingerprint", src), std::to_string(data_.fingerprint()));
  const nn::MlpShape shape = net_.shape();
  const nn::Mlp& q = b.net("q", src, &shape);
  const nn::Mlp& qt = b.net("q_target", src, &shape);
  const long long step = parse_ll(b.attribute("step", src), "step", src);
  const long long t = parse_ll(b.attribute("adam.t", src), "adam.t", src);
  if (step < 0) F1OPE_THROW(IoError, "ope.E119", src, ": negative step ", step);
  if (step > opt_.num_steps)
    F1OPE_THROW(ConfigError, "ope.E115", src, ": checkpoint step ", step, " is beyond this run's num_steps = ",
                opt_.num_steps, "; ask for at least ", step, " steps or delete the checkpoint");
  nn::AdamState st(q);
  try {
    st.restore(b.vector("adam.m", src), b.vector("adam.v", src), t);
  } catch (const Error& e) {  // wrong sizes, non-finite or negative second moments (nn.E1420)
    F1OPE_THROW(IoError, "ope.E119", src, ": ", e.what());
  }
  net_ = q;
  target_ = qt;
  adam_state_ = std::move(st);
  step_ = step;
  epoch_ = -1;  // the epoch's permutation and next actions are recomputed from (seed, epoch)
}

FqeModel train_fqe(const TransitionSet& data, const ActionSampler& next_action_sampler, const FqeOptions& options,
                   std::uint64_t seed, const std::filesystem::path& checkpoint,
                   const std::function<void(long long, double)>& on_step) {
  FqeTrainer tr(data, next_action_sampler, options, seed);
  const bool ckpt = !checkpoint.empty();
  if (ckpt && std::filesystem::exists(checkpoint)) {
    // A checkpoint is a cache of this run: one that is unreadable, corrupt or holds invalid
    // optimiser state (IoError) is discarded with a warning and training starts from step 0.
    // One of another run (ConfigError ope.E115: other options, seed, data) stays an error.
    try {
      tr.load_checkpoint(checkpoint);
    } catch (const IoError& e) {
      std::cerr << "f1ope: warning: ignoring checkpoint " << checkpoint.string() << " and training from step 0: "
                << e.what() << "\n";  // load_checkpoint changes nothing before all checks passed
    }
  }
  const long long k = options.checkpoint_every;
  // Pieces of at most kStopPoll steps: a stop request (SIGTERM of a pre-empted cluster job) is seen
  // within one piece; the trainer's state is per step, so the pieces never change the result.
  constexpr long long kStopPoll = 50;
  while (tr.step() < options.num_steps) {
    const long long remain = options.num_steps - tr.step();
    const long long n = k > 0 ? std::min(k - tr.step() % k, remain) : remain;
    const long long end = tr.step() + n;
    while (tr.step() < end) {
      tr.train(std::min(kStopPoll, end - tr.step()), on_step);
      if (stop_requested() && tr.step() < options.num_steps) {
        if (!ckpt) F1OPE_THROW(Interrupted, "ope.E1702", "FQE training stopped on request at step ", tr.step(),
                               " (no checkpoint file: the rerun starts over)");
        tr.save_checkpoint(checkpoint);
        F1OPE_THROW(Interrupted, "ope.E1702", "FQE training stopped on request at step ", tr.step(), " of ",
                    options.num_steps, "; checkpoint ", checkpoint.string(), " (the rerun resumes from it)");
      }
    }
    if (ckpt && (k > 0 || tr.step() == options.num_steps)) tr.save_checkpoint(checkpoint);
  }
  return tr.model();
}

FqeEstimate estimate_fqe(const FqeModel& model, const Eigen::Ref<const MatrixXf>& initial_states,
                         const ActionSampler& initial_sampler, int n_actions, std::uint64_t seed) {
  const Eigen::Index m = initial_states.cols();
  if (n_actions < 1) F1OPE_THROW(ConfigError, "ope.E116", "estimate_fqe: n_actions = ", n_actions, ": must be >= 1");
  if (m == 0) F1OPE_THROW(ConfigError, "ope.E116", "estimate_fqe: no initial states");
  if (!initial_sampler) F1OPE_THROW(ConfigError, "ope.E116", "estimate_fqe: no action sampler");
  if (initial_states.rows() != model.state_dim())
    F1OPE_THROW(ShapeError, "ope.E113", "estimate_fqe: initial_states has ", initial_states.rows(),
                " rows, model expects ", model.state_dim());
  FqeEstimate est;
  est.per_start = Eigen::VectorXd::Zero(m);
  est.per_draw.resize(n_actions);
  MatrixXf a(model.action_dim(), m);
  VectorXf q(m);
  for (int k = 0; k < n_actions; ++k) {
    a.setConstant(std::numeric_limits<float>::quiet_NaN());
    initial_sampler(derive_seed(seed, static_cast<std::uint64_t>(k)), a);
    if (!a.allFinite())
      F1OPE_THROW(EstimationError, "ope.E118", "estimate_fqe: the action sampler left non-finite actions (draw ", k,
                  ")");
    model.q_values(initial_states, a, q);
    const Eigen::VectorXd qd = q.cast<double>();
    est.per_start += qd;
    est.per_draw(k) = qd.mean();
  }
  est.per_start /= static_cast<double>(n_actions);
  est.value = est.per_draw.mean();  // Eq. 2.6
  return est;
}

}  // namespace f1ope::ope::fqe
