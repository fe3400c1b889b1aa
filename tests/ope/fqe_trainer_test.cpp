// FQE-L2 / FQE-DD on a small episodic chain MDP with a known Q (value iteration as the naive
// second method), terminal masking, determinism, checkpoint resume, model files, errors.
#include "f1ope/ope/fqe/fqe.hpp"

#include <gtest/gtest.h>

#include <array>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <stdexcept>
#include <string>

#include "f1ope/core/error.hpp"
#include "f1ope/core/rng.hpp"
#include "f1ope/nn/serialize.hpp"
#include "support/chain_mdp.hpp"
#include "support/test_util.hpp"

namespace {

using namespace f1ope::ope::fqe;
using Eigen::MatrixXf;
using Eigen::VectorXf;

// Chain: states 0..3 (+ absorbing terminal 4), features one-hot(5); action a in {0, 1}, feature a.
// a = 1 advances with reward 1 (reaching 4 terminates), a = 0 stays with reward 0.25 (s + 1).
// Target policy pi(1 | s) = 0.3 + 0.1 s. gamma = 0.8.
using f1ope::test::chain::kGamma;
using f1ope::test::chain::kStates;
using f1ope::test::chain::p_target;
using f1ope::test::chain::reward;
using f1ope::test::chain::TrueQ;
using f1ope::test::chain::value_iteration;

std::string file_bytes(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

int decode_state(const MatrixXf& feats, Eigen::Index i) {
  Eigen::Index s;
  feats.col(i).maxCoeff(&s);
  return static_cast<int>(s);
}

TransitionSet make_chain_data(int n, std::uint64_t seed) {
  TransitionSet d;
  d.states = MatrixXf::Zero(kStates + 1, n);
  d.next_states = MatrixXf::Zero(kStates + 1, n);
  d.actions.resize(1, n);
  d.rewards.resize(n);
  d.mask.resize(n);
  f1ope::Rng rng(seed);
  for (int i = 0; i < n; ++i) {
    const int s = static_cast<int>(rng.uniform_index(kStates));
    const int a = static_cast<int>(rng.uniform_index(2));  // uniform behaviour
    const int s2 = a == 1 ? s + 1 : s;
    d.states(s, i) = 1.0f;
    d.next_states(s2, i) = 1.0f;
    d.actions(0, i) = static_cast<float>(a);
    d.rewards(i) = static_cast<float>(reward(s, a));
    d.mask(i) = s2 == kStates ? 0.0f : 1.0f;
  }
  return d;
}

// a ~ pi(. | s) for every column of `states`, item i from Rng(derive_seed(seed, i)).
ActionSampler policy_sampler(const MatrixXf& states) {
  return [&states](std::uint64_t seed, Eigen::Ref<MatrixXf> out) {
    for (Eigen::Index i = 0; i < states.cols(); ++i) {
      f1ope::Rng rng(f1ope::derive_seed(seed, static_cast<std::uint64_t>(i)));
      const int s = decode_state(states, i);
      out(0, i) = s < kStates && rng.uniform() < p_target(s) ? 1.0f : 0.0f;
    }
  };
}

FqeOptions small_options(Variant v) {
  FqeOptions o;
  o.variant = v;
  o.hidden = {64, 64};
  o.gamma = kGamma;
  o.lr = 1e-3;
  o.weight_decay = 0.0;
  o.batch_size = 128;
  o.num_steps = 4000;
  o.tau = 0.02;
  o.value_scale = 5.0f;  // 1 / (1 - gamma)
  o.support = Support{0.0f, 5.0f, 51};
  o.chunk_cols = 64;
  o.checkpoint_every = 0;
  o.num_threads = 1;  // tiny nets: thread sync costs more than it saves on a loaded machine
  return o;
}

void expect_converges(Variant v) {
  const TransitionSet data = make_chain_data(2048, 7);
  const TrueQ truth = value_iteration();
  const FqeModel model = train_fqe(data, policy_sampler(data.next_states), small_options(v), 1);
  MatrixXf s = MatrixXf::Zero(kStates + 1, 2 * kStates), a(1, 2 * kStates);
  for (int st = 0; st < kStates; ++st)
    for (int ac = 0; ac < 2; ++ac) {
      s(st, 2 * st + ac) = 1.0f;
      a(0, 2 * st + ac) = static_cast<float>(ac);
    }
  const VectorXf q = model.q_values(s, a);
  for (int st = 0; st < kStates; ++st)
    for (int ac = 0; ac < 2; ++ac)
      EXPECT_NEAR(q(2 * st + ac), truth.q[st][ac], 0.1) << to_string(v) << " Q(" << st << ", " << ac << ")";
  // Eq. 2.6 at s0 = 0 (8 identical starts, 20 actions each) against V(0).
  MatrixXf s0 = MatrixXf::Zero(kStates + 1, 8);
  s0.row(0).setOnes();
  const FqeEstimate est = estimate_fqe(model, s0, policy_sampler(s0), 20, 5);
  EXPECT_NEAR(est.value, truth.v[0], 0.1) << to_string(v);
  ASSERT_EQ(est.per_draw.size(), 20);
  ASSERT_EQ(est.per_start.size(), 8);
  EXPECT_NEAR(est.per_start.mean(), est.value, 1e-9);
}

TEST(FqeTrainer, L2ConvergesToTheTrueQ) { expect_converges(Variant::kL2); }
TEST(FqeTrainer, DistributionalConvergesToTheTrueQ) { expect_converges(Variant::kDistributional); }

TEST(FqeTrainer, TerminalTransitionsBootstrapNothing) {
  // Every transition terminal, next states far outside the data (garbage Q there): Q -> r.
  for (Variant v : {Variant::kL2, Variant::kDistributional}) {
    TransitionSet d = make_chain_data(1024, 3);
    d.mask.setZero();
    d.next_states.setConstant(40.0f);
    FqeOptions o = small_options(v);
    o.num_steps = 2500;
    const FqeModel m = train_fqe(d, [](std::uint64_t, Eigen::Ref<MatrixXf> out) { out.setConstant(30.0f); }, o, 2);
    MatrixXf s = MatrixXf::Zero(kStates + 1, 2), a(1, 2);
    s(2, 0) = s(2, 1) = 1.0f;
    a << 0.0f, 1.0f;
    const VectorXf q = m.q_values(s, a);
    EXPECT_NEAR(q(0), reward(2, 0), 0.06) << to_string(v);
    EXPECT_NEAR(q(1), reward(2, 1), 0.06) << to_string(v);
  }
  // The target rule itself: disc = 0 -> y = clamp(r) whatever the target network says.
  MatrixXf y(1, 3), out(1, 3);
  out << 1e6f, -1e6f, 0.3f;
  Support s{0.0f, 5.0f, 51};
  l2_targets(out, (VectorXf(3) << 1.5f, 2.0f, 7.0f).finished(), VectorXf::Zero(3), 5.0f, s, y);
  EXPECT_FLOAT_EQ(y(0, 0), 1.5f);
  EXPECT_FLOAT_EQ(y(0, 1), 2.0f);
  EXPECT_FLOAT_EQ(y(0, 2), 5.0f);  // clamped to v_max
  l2_targets(out, VectorXf::Constant(3, 0.5f), VectorXf::Constant(3, 0.8f), 5.0f, s, y);
  EXPECT_FLOAT_EQ(y(0, 2), 0.5f + 0.8f * 1.5f);
}

TEST(FqeTrainer, ResultsDoNotDependOnTheThreadCount) {
  const TransitionSet data = make_chain_data(1000, 4);
  for (Variant v : {Variant::kL2, Variant::kDistributional}) {
    FqeOptions o = small_options(v);
    o.num_steps = 120;
    o.num_threads = 1;
    FqeTrainer a(data, policy_sampler(data.next_states), o, 9);
    a.train(o.num_steps);
    o.num_threads = 2;
    FqeTrainer b(data, policy_sampler(data.next_states), o, 9);
    b.train(o.num_steps);
    EXPECT_TRUE(a.network().params() == b.network().params()) << to_string(v);
    EXPECT_TRUE(a.target_network().params() == b.target_network().params()) << to_string(v);
    FqeTrainer c(data, policy_sampler(data.next_states), o, 10);  // another seed differs
    c.train(o.num_steps);
    EXPECT_FALSE(a.network().params() == c.network().params()) << to_string(v);
  }
}

TEST(FqeOptions, DefaultsAreThePaperSettings) {
  // §4.2 / thesis_code_differences.md §8 (issue #7): AdamW lr 1e-4, wd 1e-5, batch 256, 4 x 256, Polyak
  // tau 0.005 after every step, 200 000 steps, FQE-L2 scale 100, C51 101 atoms on [0, 100].
  const FqeOptions o;
  EXPECT_EQ(o.lr, 1e-4);
  EXPECT_EQ(o.weight_decay, 1e-5);
  EXPECT_EQ(o.batch_size, 256);
  EXPECT_EQ(o.hidden, std::vector<int>({256, 256, 256, 256}));
  EXPECT_EQ(o.tau, 0.005);
  EXPECT_EQ(o.num_steps, 200000);
  EXPECT_EQ(o.gamma, 0.99);
  EXPECT_EQ(o.value_scale, 100.0f);
  EXPECT_EQ(o.support.v_min, 0.0f);
  EXPECT_EQ(o.support.v_max, 100.0f);
  EXPECT_EQ(o.support.num_atoms, 101);
  EXPECT_EQ(o.variant, Variant::kDistributional);
}

TEST(FqeTrainer, ValueIsReadFromTheTargetNetwork) {
  const TransitionSet data = make_chain_data(512, 11);
  const int ds = static_cast<int>(data.state_dim()), da = static_cast<int>(data.action_dim());
  for (Variant v : {Variant::kL2, Variant::kDistributional}) {
    FqeOptions o = small_options(v);
    o.num_steps = 60;
    FqeTrainer tr(data, policy_sampler(data.next_states), o, 3);
    tr.train(o.num_steps);
    const VectorXf q = tr.model().q_values(data.states, data.actions);
    const FqeModel target(v, tr.target_network(), ds, da, o.value_scale, o.support);
    const FqeModel online(v, tr.network(), ds, da, o.value_scale, o.support);
    EXPECT_TRUE(q == target.q_values(data.states, data.actions)) << to_string(v);
    EXPECT_FALSE(q == online.q_values(data.states, data.actions)) << to_string(v);

    // tau = 0: the target network never moves, so the model's values stay those of the start
    // while the online network trains.
    o.tau = 0.0;
    FqeTrainer frozen(data, policy_sampler(data.next_states), o, 3);
    const VectorXf before = frozen.model().q_values(data.states, data.actions);
    const Eigen::VectorXf online0 = frozen.network().params();
    frozen.train(o.num_steps);
    EXPECT_TRUE(frozen.model().q_values(data.states, data.actions) == before) << to_string(v);
    EXPECT_FALSE(frozen.network().params() == online0) << to_string(v);
  }
}

TEST(FqeTrainer, InterruptedTrainingResumesBitExactly) {
  const TransitionSet data = make_chain_data(1000, 5);  // 8 steps per epoch: checkpoints mid-epoch
  const auto dir = f1ope::test::temp_dir("fqe_resume");
  for (Variant v : {Variant::kL2, Variant::kDistributional}) {
    FqeOptions o = small_options(v);
    o.num_steps = 500;
    o.checkpoint_every = 100;
    const auto full = dir / ("full_" + to_string(v) + ".ckpt");
    const auto cut = dir / ("cut_" + to_string(v) + ".ckpt");
    const FqeModel ref = train_fqe(data, policy_sampler(data.next_states), o, 21, full);
    // Interrupt at step 350: the last checkpoint holds step 300.
    EXPECT_THROW(train_fqe(data, policy_sampler(data.next_states), o, 21, cut,
                           [](long long step, double) {
                             if (step == 350) throw std::runtime_error("interrupted");
                           }),
                 std::runtime_error);
    {
      FqeTrainer probe(data, policy_sampler(data.next_states), o, 21);
      probe.load_checkpoint(cut);
      EXPECT_EQ(probe.step(), 300);
    }
    const FqeModel resumed = train_fqe(data, policy_sampler(data.next_states), o, 21, cut);
    EXPECT_TRUE(ref.network().params() == resumed.network().params()) << to_string(v);
    FqeTrainer fa(data, policy_sampler(data.next_states), o, 21), fb(data, policy_sampler(data.next_states), o, 21);
    fa.load_checkpoint(full);
    fb.load_checkpoint(cut);
    EXPECT_EQ(fa.step(), 500);
    EXPECT_EQ(fb.step(), 500);
    EXPECT_TRUE(fa.network().params() == fb.network().params());
    EXPECT_TRUE(fa.optimizer_state().m() == fb.optimizer_state().m());
    EXPECT_TRUE(fa.optimizer_state().v() == fb.optimizer_state().v());
    EXPECT_EQ(fa.optimizer_state().step_count(), 500);
    // A checkpoint of another run is refused.
    FqeTrainer other_seed(data, policy_sampler(data.next_states), o, 22);
    EXPECT_THROW_MSG(other_seed.load_checkpoint(full), f1ope::ConfigError, "[f1ope.ope.E115]");
    FqeOptions o2 = o;
    o2.lr = 2e-3;
    FqeTrainer other_lr(data, policy_sampler(data.next_states), o2, 21);
    EXPECT_THROW_MSG(other_lr.load_checkpoint(full), f1ope::ConfigError, "options");
    TransitionSet data2 = data;
    data2.rewards(0) += 1.0f;
    FqeTrainer other_data(data2, policy_sampler(data2.next_states), o, 21);
    EXPECT_THROW_MSG(other_data.load_checkpoint(full), f1ope::ConfigError, "data.fingerprint");
  }
}

TEST(FqeTrainer, CheckpointOfAnotherSamplerOrBeyondTheStepsIsRefused) {
  const TransitionSet data = make_chain_data(600, 8);
  const auto dir = f1ope::test::temp_dir("fqe_ckpt_identity");
  FqeOptions o = small_options(Variant::kL2);
  o.num_steps = 30;
  o.checkpoint_every = 10;
  o.sampler_id = "target=A;map=m1";
  const auto ckpt = dir / "a.ckpt";
  const FqeModel ref = train_fqe(data, policy_sampler(data.next_states), o, 4, ckpt);
  const std::string bytes = file_bytes(ckpt);
  // Same data, seed and options, another next-action sampler: neither resumed nor overwritten.
  FqeOptions b = o;
  b.sampler_id = "target=B;map=m1";
  EXPECT_THROW_MSG(train_fqe(data, policy_sampler(data.next_states), b, 4, ckpt), f1ope::ConfigError,
                   "[f1ope.ope.E115] " + ckpt.string() +
                       ": checkpoint sampler 'target=A;map=m1' differs from this run's 'target=B;map=m1'");
  b.sampler_id = "target=A;map=m2";
  EXPECT_THROW_MSG(FqeTrainer(data, policy_sampler(data.next_states), b, 4).load_checkpoint(ckpt), f1ope::ConfigError,
                   "checkpoint sampler 'target=A;map=m1' differs");
  // A checkpoint at step 30 for a 20-step run: refused, not truncated.
  FqeOptions shorter = o;
  shorter.num_steps = 20;
  EXPECT_THROW_MSG(train_fqe(data, policy_sampler(data.next_states), shorter, 4, ckpt), f1ope::ConfigError,
                   ckpt.string() + ": checkpoint step 30 is beyond this run's num_steps = 20");
  EXPECT_EQ(file_bytes(ckpt), bytes);
  // The matching run resumes at its end and returns the same model.
  const FqeModel again = train_fqe(data, policy_sampler(data.next_states), o, 4, ckpt);
  EXPECT_TRUE(again.network().params() == ref.network().params());
}

TEST(FqeTrainerBadInput, GarbageOrInvalidCheckpointIsDiscardedWithAWarning) {
  const TransitionSet data = make_chain_data(600, 8);
  const auto dir = f1ope::test::temp_dir("fqe_ckpt_garbage");
  FqeOptions o = small_options(Variant::kL2);
  o.num_steps = 30;
  o.checkpoint_every = 10;
  const FqeModel ref = train_fqe(data, policy_sampler(data.next_states), o, 4);
  const auto ckpt = dir / "g.ckpt";
  {
    std::ofstream(ckpt) << "not a checkpoint at all";
    testing::internal::CaptureStderr();
    const FqeModel m = train_fqe(data, policy_sampler(data.next_states), o, 4, ckpt);  // used to abort the run
    const std::string warn = testing::internal::GetCapturedStderr();
    EXPECT_NE(warn.find("warning: ignoring checkpoint " + ckpt.string() + " and training from step 0"),
              std::string::npos) << warn;
    EXPECT_TRUE(m.network().params() == ref.network().params());  // trained from scratch, same result
  }
  // A checkpoint with a negative Adam second moment (a valid file otherwise) is refused too.
  f1ope::nn::ModelBundle b = f1ope::nn::load_bundle(ckpt);
  for (auto& [name, v] : b.vectors)
    if (name == "adam.v") v(0) = -1.0f;
  f1ope::nn::save_bundle(ckpt, b);
  EXPECT_THROW_MSG(FqeTrainer(data, policy_sampler(data.next_states), o, 4).load_checkpoint(ckpt), f1ope::IoError,
                   "[f1ope.ope.E119] " + ckpt.string() + ": [f1ope.nn.E1420] AdamState::restore: second moments");
  testing::internal::CaptureStderr();
  const FqeModel m2 = train_fqe(data, policy_sampler(data.next_states), o, 4, ckpt);
  (void)testing::internal::GetCapturedStderr();
  EXPECT_TRUE(m2.network().params() == ref.network().params());
}

TEST(FqeModel, SaveLoadRoundTrip) {
  const TransitionSet data = make_chain_data(512, 6);
  FqeOptions o = small_options(Variant::kDistributional);
  o.num_steps = 50;
  const FqeModel m = train_fqe(data, policy_sampler(data.next_states), o, 3);
  const auto path = f1ope::test::temp_dir("fqe_model") / "fqe.bin";
  m.save(path, {{"target", "chain"}});
  f1ope::nn::ModelBundle bundle;
  const FqeModel l = FqeModel::load(path, &bundle);
  EXPECT_EQ(bundle.kind, "fqe-dd");
  EXPECT_EQ(bundle.attribute("target"), "chain");
  EXPECT_EQ(l.variant(), Variant::kDistributional);
  EXPECT_EQ(l.support().num_atoms, 51);
  EXPECT_TRUE(l.q_values(data.states, data.actions) == m.q_values(data.states, data.actions));
  f1ope::nn::ModelBundle foreign;
  foreign.kind = "mlp";
  const auto fpath = path.parent_path() / "foreign.bin";
  f1ope::nn::save_bundle(fpath, foreign);
  EXPECT_THROW_MSG(FqeModel::load(fpath), f1ope::IoError, "is not an FQE model");
}

TEST(FqeErrors, BadInputsAreRejectedWithIds) {
  const TransitionSet good = make_chain_data(64, 1);
  const auto sampler = policy_sampler(good.next_states);
  const FqeOptions o = small_options(Variant::kL2);
  {
    TransitionSet d = good;
    d.actions.resize(1, 63);
    EXPECT_THROW_MSG(FqeTrainer(d, sampler, o, 0), f1ope::ShapeError, "[f1ope.ope.E111]");
  }
  {
    TransitionSet d = good;
    d.rewards(5) = std::numeric_limits<float>::quiet_NaN();
    EXPECT_THROW_MSG(FqeTrainer(d, sampler, o, 0), f1ope::ConfigError, "rewards(5)");
  }
  {
    TransitionSet d = good;
    d.mask(2) = 1.5f;
    EXPECT_THROW_MSG(FqeTrainer(d, sampler, o, 0), f1ope::ConfigError, "mask(2) = 1.5");
  }
  {
    TransitionSet d;
    EXPECT_THROW_MSG(FqeTrainer(d, sampler, o, 0), f1ope::ShapeError, "no transitions");
  }
  {
    FqeOptions b = o;
    b.batch_size = 0;
    EXPECT_THROW_MSG(FqeTrainer(good, sampler, b, 0), f1ope::ConfigError, "FqeOptions::batch_size = 0");
    b = o;
    b.gamma = 1.5;
    EXPECT_THROW_MSG(FqeTrainer(good, sampler, b, 0), f1ope::ConfigError, "FqeOptions::gamma");
    b = o;
    b.tau = -0.1;
    EXPECT_THROW_MSG(FqeTrainer(good, sampler, b, 0), f1ope::ConfigError, "[f1ope.ope.E114]");
  }
  EXPECT_THROW_MSG(FqeTrainer(good, ActionSampler{}, o, 0), f1ope::ConfigError, "no next-action sampler");
  {
    FqeTrainer t(good, [](std::uint64_t, Eigen::Ref<MatrixXf>) {}, o, 0);  // leaves NaNs
    EXPECT_THROW_MSG(t.train_step(), f1ope::EstimationError, "[f1ope.ope.E118]");
  }
  EXPECT_THROW_MSG(parse_variant("c51"), f1ope::ConfigError, "[f1ope.ope.E110]");
  EXPECT_EQ(parse_variant("dd"), Variant::kDistributional);
  FqeTrainer t(good, sampler, o, 0);
  const FqeModel m = t.model();
  EXPECT_THROW_MSG(estimate_fqe(m, good.states, sampler, 0), f1ope::ConfigError, "n_actions = 0");
  EXPECT_THROW_MSG(estimate_fqe(m, MatrixXf::Zero(3, 4), sampler, 1), f1ope::ShapeError, "[f1ope.ope.E113]");
  EXPECT_THROW_MSG(m.q_values(good.states, MatrixXf::Zero(2, 64)), f1ope::ShapeError, "[f1ope.ope.E113]");
  EXPECT_THROW_MSG(FqeTrainer(good, sampler, o, 0).load_checkpoint("/nonexistent/fqe.ckpt"), f1ope::IoError, "");
}

}  // namespace
