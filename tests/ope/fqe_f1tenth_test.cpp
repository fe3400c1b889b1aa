// F1TENTH adapter: state features (§2.1), normaliser (§2.3), next states and masks (§2.4, §8),
// target-agent sampler determinism, model files that record target / reward / gamma / variant.
#include "f1ope/ope/fqe/f1tenth.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <string>
#include <vector>

#include "data/synthetic_dataset.hpp"
#include "f1ope/agents/agent_spec.hpp"
#include "f1ope/core/error.hpp"
#include "f1ope/core/frames.hpp"
#include "f1ope/core/math.hpp"
#include "f1ope/core/rng.hpp"
#include "f1ope/map/lidar.hpp"
#include "support/ring_track.hpp"
#include "support/test_util.hpp"

namespace {

using namespace f1ope::ope::fqe;
using Eigen::MatrixXf;

f1ope::sim::ObservationBatch one_observation() {
  f1ope::sim::ObservationBatch o;
  o.resize(1);
  o.x(0) = 1.5;
  o.y(0) = -2.0;
  o.theta(0) = 3.14159265358979323846 / 6.0;
  o.omega(0) = 0.3;
  o.vx(0) = 2.5;
  o.vy(0) = 0.1;
  o.prev_steer(0) = -0.2;
  o.prev_speed(0) = 1.75;
  o.timestep(0) = 125;
  return o;
}

TEST(FqeF1tenth, RawFeaturesFollowTheDocumentedOrder) {
  const f1ope::sim::ObservationBatch o = one_observation();
  const float s3 = std::sqrt(3.0f) / 2.0f;
  const MatrixXf code = raw_state_features(o, FeatureSet::kThesisCode);  // §2.1 key order
  ASSERT_EQ(code.rows(), 10);
  const float want_code[10] = {1.5f, -2.0f, 0.5f, s3, 0.3f, 2.5f, 0.1f, -0.2f, 1.75f, 0.5f};
  for (int d = 0; d < 10; ++d) EXPECT_NEAR(code(d, 0), want_code[d], 1e-6f) << d;
  const MatrixXf table = raw_state_features(o, FeatureSet::kTable42);  // Table 4.2 + t / 250
  ASSERT_EQ(table.rows(), 8);
  const float want_table[8] = {1.5f, -2.0f, 0.5f, s3, 2.5f, 0.1f, 0.3f, 0.5f};
  for (int d = 0; d < 8; ++d) EXPECT_NEAR(table(d, 0), want_table[d], 1e-6f) << d;
  EXPECT_EQ(state_dim(FeatureSet::kTable42), 8);
  EXPECT_EQ(state_dim(FeatureSet::kThesisCode), 10);
  EXPECT_EQ(parse_feature_set("table-4.2"), FeatureSet::kTable42);
  EXPECT_EQ(to_string(FeatureSet::kThesisCode), "thesis-code");
  EXPECT_THROW_MSG(parse_feature_set("table42"), f1ope::ConfigError, "[f1ope.ope.E124] FQE feature set 'table42'");
}

TEST(FqeF1tenth, NormaliserUsesTheUnbiasedStdAndLeavesSinCos) {
  MatrixXf raw = MatrixXf::Zero(10, 3);
  raw.row(0) << 1.0f, 2.0f, 6.0f;  // mean 3, unbiased var (4 + 1 + 9) / 2 = 7
  raw.row(2) << 0.5f, 0.7f, 0.9f;  // sin: mean 0, std 1 regardless
  raw.row(9) << 0.2f, 0.2f, 0.2f;  // constant: std floored at 1e-8
  const f1ope::nn::Normalizer n = fit_state_normalizer(raw);
  EXPECT_NEAR(n.mean(0), 3.0f, 1e-6f);
  EXPECT_NEAR(n.std(0), std::sqrt(7.0f), 1e-6f);
  EXPECT_EQ(n.mean(2), 0.0f);
  EXPECT_EQ(n.std(2), 1.0f);
  EXPECT_EQ(n.std(3), 1.0f);
  EXPECT_NEAR(n.std(9), 1e-8f, 1e-12f);
  EXPECT_EQ(fit_state_normalizer(raw.topRows(8)).std(3), 1.0f);  // the table-4.2 state
  EXPECT_THROW_MSG(fit_state_normalizer(MatrixXf::Zero(9, 3)), f1ope::ShapeError, "[f1ope.ope.E120]");
  EXPECT_THROW_MSG(fit_state_normalizer(MatrixXf::Zero(10, 1)), f1ope::ShapeError, "N >= 2");
}

// One trajectory of two rows with hand-picked values (row 1's previous command = row 0's
// absolute command, as the car logs it; row 1's speed delta overshoots the 7 m/s clip).
f1ope::data::Dataset two_row_dataset() {
  f1ope::Rng rng(3);
  std::vector<f1ope::data::EpisodeLog> eps = {f1ope::test::random_episode(
      rng, 2, "StochasticContinousFTGAgent_0.5_2_0.7_0.03_0.1_5.0_0.3_0.5", f1ope::data::EpisodeEnd::kTruncated, 0)};
  f1ope::data::Dataset ds = f1ope::data::Dataset::from_episodes(eps, f1ope::test::small_agents());
  const double pi = 3.14159265358979323846;
  const double x[2] = {1, 3}, y[2] = {2, 6}, th[2] = {pi / 6, pi / 2}, vx[2] = {2, 4}, vy[2] = {0.1, -0.1},
               om[2] = {0.3, -0.5}, ps[2] = {0.1, 0.15}, pv[2] = {1.0, 1.2}, ds_[2] = {0.05, -0.1}, dv[2] = {0.2, 6.0};
  for (int r = 0; r < 2; ++r) {
    ds.obs.x(r) = x[r];
    ds.obs.y(r) = y[r];
    ds.obs.theta(r) = th[r];
    ds.obs.vx(r) = vx[r];
    ds.obs.vy(r) = vy[r];
    ds.obs.omega(r) = om[r];
    ds.obs.prev_steer(r) = ps[r];
    ds.obs.prev_speed(r) = pv[r];
    ds.obs.timestep(r) = r;
    ds.actions(r, 0) = ds_[r];
    ds.actions(r, 1) = dv[r];
  }
  // The commands the car was sent: prev + delta, speed clipped to [0.5, 7] (row 1: 7.2 -> 7).
  ds.actions_absolute << 0.15, 1.2, 0.05, 7.0;
  return ds;
}

TEST(FqeF1tenth, TwoRowDatasetGivesTheHandComputedFeatures) {
  const f1ope::data::Dataset ds = two_row_dataset();
  const float h = 1.0f / std::sqrt(2.0f);  // two rows a < b normalise to -h, +h (unbiased std |a - b| / sqrt 2)
  const float s3 = std::sqrt(3.0f) / 2.0f;
  // table-4.2: [x, y, sin, cos, vx, vy, omega, t/250], sin / cos as they are.
  const F1tenthFeatures t = fit_f1tenth_features(ds, FeatureSet::kTable42);
  const TransitionSet tt = make_transitions(ds, f1ope::data::Reward::kProgress, t);
  const float want_s0[8] = {-h, -h, 0.5f, s3, -h, h, h, -h}, want_s1[8] = {h, h, 1.0f, 0.0f, h, -h, -h, h};
  ASSERT_EQ(tt.states.rows(), 8);
  for (int d = 0; d < 8; ++d) {
    EXPECT_NEAR(tt.states(d, 0), want_s0[d], 1e-5f) << d;
    EXPECT_NEAR(tt.states(d, 1), want_s1[d], 1e-5f) << d;
  }
  // Absolute actions prev + delta: (0.15, 1.2) and (0.05, clip(7.2) = 7.0); mean (0.1, 4.1), std
  // (0.1 / sqrt 2, 5.8 / sqrt 2).
  EXPECT_NEAR(t.action.mean(0), 0.1f, 1e-6f);
  EXPECT_NEAR(t.action.mean(1), 4.1f, 1e-6f);
  EXPECT_NEAR(t.action.std(0), 0.1f * h, 1e-6f);
  EXPECT_NEAR(t.action.std(1), 5.8f * h, 1e-5f);
  EXPECT_NEAR(tt.actions(0, 0), h, 1e-5f);
  EXPECT_NEAR(tt.actions(1, 0), -h, 1e-5f);
  EXPECT_NEAR(tt.actions(0, 1), -h, 1e-5f);
  EXPECT_NEAR(tt.actions(1, 1), h, 1e-5f);
  EXPECT_TRUE(tt.next_states.col(0) == tt.states.col(1));
  EXPECT_TRUE(tt.next_states.col(1) == tt.states.col(1));  // self-loop on the last row
  // thesis-code: [x, y, sin, cos, omega, vx, vy, prev_steer, prev_speed, t/250], raw deltas.
  const F1tenthFeatures c = fit_f1tenth_features(ds, FeatureSet::kThesisCode);
  EXPECT_EQ(c.action.dim(), 0);
  const TransitionSet tc = make_transitions(ds, f1ope::data::Reward::kProgress, c);
  const float want_c0[10] = {-h, -h, 0.5f, s3, h, -h, h, -h, -h, -h};
  ASSERT_EQ(tc.states.rows(), 10);
  for (int d = 0; d < 10; ++d) {
    EXPECT_NEAR(tc.states(d, 0), want_c0[d], 1e-5f) << d;
    if (d != 2 && d != 3) {
      EXPECT_NEAR(tc.states(d, 1), -want_c0[d], 1e-5f) << d;
    }
  }
  EXPECT_FLOAT_EQ(tc.actions(0, 0), 0.05f);
  EXPECT_FLOAT_EQ(tc.actions(1, 0), 0.2f);
  EXPECT_FLOAT_EQ(tc.actions(0, 1), -0.1f);
  EXPECT_FLOAT_EQ(tc.actions(1, 1), 6.0f);
}

TEST(FqeF1tenth, TransitionsSelfLoopAndMaskEveryTrajectoryEnd) {
  const f1ope::data::Dataset ds = f1ope::test::small_dataset();
  for (const FeatureSet set : {FeatureSet::kTable42, FeatureSet::kThesisCode}) {
    const MatrixXf raw = raw_state_features(ds.obs, set);
    const F1tenthFeatures f = fit_f1tenth_features(ds, set);
    const TransitionSet t = make_transitions(ds, f1ope::data::Reward::kProgress, f);
    ASSERT_EQ(t.size(), ds.num_rows());
    t.validate();
    for (const auto& tr : ds.trajectories)
      for (Eigen::Index r = tr.start; r < tr.end_row(); ++r) {
        const bool last = r + 1 == tr.end_row();
        EXPECT_EQ(t.mask(r), last ? 0.0f : 1.0f) << r;
        const Eigen::Index s = last ? r : r + 1;
        EXPECT_TRUE(t.next_states.col(r) == t.states.col(s)) << r;
        EXPECT_NEAR(t.states(0, r), (raw(0, r) - f.state.mean(0)) / f.state.std(0), 1e-5f);
        EXPECT_FLOAT_EQ(t.rewards(r), static_cast<float>(ds.rewards.progress(r)));
        const double steer = ds.obs.prev_steer(r) + ds.actions(r, 0);
        const double speed = std::min(std::max(ds.obs.prev_speed(r) + ds.actions(r, 1), 0.5), 7.0);
        const float want0 = set == FeatureSet::kTable42
                                ? (static_cast<float>(steer) - f.action.mean(0)) / f.action.std(0)
                                : static_cast<float>(ds.actions(r, 0));
        const float want1 = set == FeatureSet::kTable42
                                ? (static_cast<float>(speed) - f.action.mean(1)) / f.action.std(1)
                                : static_cast<float>(ds.actions(r, 1));
        EXPECT_NEAR(t.actions(0, r), want0, 1e-5f) << r;
        EXPECT_NEAR(t.actions(1, r), want1, 1e-5f) << r;
      }
    F1tenthFeatures bad = f;
    bad.state = f1ope::nn::Normalizer::identity(9);
    EXPECT_THROW_MSG(make_transitions(ds, f1ope::data::Reward::kProgress, bad), f1ope::ShapeError, "[f1ope.ope.E120]");
  }
}

// Features without statistics (identity normalisers): the sampler's actions are the raw ones.
F1tenthFeatures identity_features(FeatureSet set) {
  F1tenthFeatures f;
  f.set = set;
  f.state = f1ope::nn::Normalizer::identity(state_dim(set));
  if (set == FeatureSet::kTable42) f.action = f1ope::nn::Normalizer::identity(2);
  return f;
}

TEST(FqeF1tenth, AgentSamplerIsDeterministicPerItem) {
  const f1ope::data::Dataset ds = f1ope::test::small_dataset();
  const auto agent = f1ope::agents::make_agent(
      f1ope::agents::parse_agent_name("StochasticContinousFTGAgent_0.5_2_0.7_0.03_0.1_5.0_0.3_0.5"));
  const ActionSampler s = make_agent_sampler(*agent, ds.obs, identity_features(FeatureSet::kThesisCode));
  const Eigen::Index n = ds.num_rows();
  MatrixXf a(2, n), b(2, n), c(2, n);
  s(11, a);
  s(11, b);
  s(12, c);
  EXPECT_TRUE(a == b);
  EXPECT_FALSE(a == c);
  EXPECT_TRUE(a.allFinite());
  // Item i depends only on its own stream: a sampler over the first rows reproduces them.
  f1ope::sim::ObservationBatch head;
  head.resize(3);
  for (Eigen::Index i = 0; i < 3; ++i) {
    head.scans.row(i) = ds.obs.scans.row(i);
    head.x(i) = ds.obs.x(i);
    head.y(i) = ds.obs.y(i);
    head.theta(i) = ds.obs.theta(i);
    head.vx(i) = ds.obs.vx(i);
    head.vy(i) = ds.obs.vy(i);
    head.omega(i) = ds.obs.omega(i);
    head.prev_steer(i) = ds.obs.prev_steer(i);
    head.prev_speed(i) = ds.obs.prev_speed(i);
    head.timestep(i) = ds.obs.timestep(i);
  }
  MatrixXf h(2, 3);
  make_agent_sampler(*agent, head, identity_features(FeatureSet::kThesisCode))(11, h);
  EXPECT_TRUE(h == a.leftCols(3));
  MatrixXf wrong(2, 2);
  EXPECT_THROW_MSG(s(1, wrong), f1ope::ShapeError, "[f1ope.ope.E120]");
}

// The sampler draws from the distribution computed once at construction: the same deltas as
// agent.sample at the (ray-cast) observations with Rng(derive_seed(seed, i)) per item, for FTG
// (scans from the lidar) and Pure Pursuit, returned as raw deltas (thesis-code) or as the
// normalised absolute command prev + delta, speed clipped to [0.5, 7] (table-4.2); it keeps no
// reference to the agent.
TEST(FqeF1tenth, AgentSamplerEqualsSamplingTheAgentDirectly) {
  namespace ring = f1ope::test::ring;
  const auto tm = ring::ring_track();
  const f1ope::map::Lidar lidar(f1ope::map::LidarConfig{}, tm->grid, tm->dist);
  const Eigen::Index n = 300;
  f1ope::Rng rng(4);
  f1ope::sim::ObservationBatch obs;
  obs.resize(n);
  obs.scans.setConstant(0.5f);  // replaced by the ray cast in the FTG case
  for (Eigen::Index i = 0; i < n; ++i) {
    const double a = rng.uniform(0.0, 2.0 * M_PI), r = rng.uniform(1.8, 2.4);
    obs.x(i) = ring::kCx + r * std::cos(a);
    obs.y(i) = ring::kCy + r * std::sin(a);
    obs.theta(i) = f1ope::wrap_to_2pi(a - M_PI / 2 + 0.2 * rng.normal());
    obs.prev_steer(i) = rng.uniform(-0.4, 0.4);
    obs.prev_speed(i) = i % 17 == 0 ? 0.1 : rng.uniform(0.5, 4.0);  // some point-mass speed dims
    obs.timestep(i) = static_cast<double>(i % 250);
  }
  F1tenthFeatures table = identity_features(FeatureSet::kTable42);
  table.action.mean << 0.05f, 2.0f;
  table.action.std << 0.2f, 1.5f;
  for (const bool pp : {false, true}) {
    auto agent = pp ? f1ope::agents::make_agent(
                          f1ope::agents::parse_agent_name("pure_pursuit2_0.6_1.0_raceline2_0.3_0.5"),
                          [&](const std::string&) -> const f1ope::map::Raceline& { return tm->racelines[0]; })
                    : f1ope::agents::make_agent(f1ope::agents::parse_agent_name(
                          "StochasticContinousFTGAgent_0.5_2_0.7_0.03_0.1_5.0_0.3_0.5"));
    f1ope::sim::ObservationBatch cast = obs;
    if (!pp) {
      f1ope::PosesX poses(n, 3);
      for (Eigen::Index i = 0; i < n; ++i) poses.row(i) << obs.x(i), obs.y(i), obs.theta(i);
      f1ope::RangesXf rays(n, f1ope::sim::kNumRays);
      f1ope::map::cast_preprocessed(lidar, poses, rays);
      cast.scans = rays;
      EXPECT_GT((cast.scans.array() != 0.5f).count(), n);  // the cast did change the scans
    }
    std::vector<f1ope::Rng> rngs;
    for (Eigen::Index i = 0; i < n; ++i) rngs.emplace_back(f1ope::derive_seed(23, static_cast<std::uint64_t>(i)));
    f1ope::sim::ActionsX delta;
    agent->sample(cast, rngs.data(), &delta, nullptr);
    const MatrixXf want = delta.transpose().cast<float>();
    const ActionSampler s = make_agent_sampler(*agent, obs, identity_features(FeatureSet::kThesisCode),
                                               pp ? nullptr : &lidar);
    const ActionSampler sa = make_agent_sampler(*agent, obs, table, pp ? nullptr : &lidar);
    agent.reset();  // the samplers do not need the agent any more
    MatrixXf got(2, n), abs(2, n);
    s(23, got);
    EXPECT_TRUE(got == want) << "pp " << pp;
    EXPECT_TRUE(got.allFinite());
    sa(23, abs);
    int clipped = 0;
    for (Eigen::Index i = 0; i < n; ++i) {
      const double steer = obs.prev_steer(i) + delta(i, 0), speed = obs.prev_speed(i) + delta(i, 1);
      const double speed_cmd = speed < 0.5 ? 0.5 : speed > 7.0 ? 7.0 : speed;
      clipped += speed_cmd != speed;
      EXPECT_NEAR(abs(0, i), (steer - 0.05) / 0.2, 1e-5) << i;
      EXPECT_NEAR(abs(1, i), (speed_cmd - 2.0) / 1.5, 1e-5) << i;
    }
    EXPECT_GT(clipped, 0);  // prev 0.1 + delta < 0.5: the wrapper's clip
    s(24, got);
    EXPECT_FALSE(got == want);
  }
}

// --- model files (train-fqe output) ---------------------------------------------------------

FqeModel tiny_f1tenth_model(Variant v, FeatureSet set = FeatureSet::kTable42) {
  const int ds = state_dim(set);
  f1ope::nn::Mlp net(f1ope::nn::MlpShape{ds + 2, {4}, v == Variant::kL2 ? 1 : 11}, 3);
  return FqeModel(v, net, ds, 2, 100.0f, Support{0.0f, 100.0f, 11});
}

F1tenthFeatures tiny_features(FeatureSet set = FeatureSet::kTable42) {
  F1tenthFeatures f;
  f.set = set;
  const int ds = state_dim(set);
  f.state.mean = Eigen::VectorXf::LinSpaced(ds, 0.0f, 0.9f);
  f.state.std = Eigen::VectorXf::Constant(ds, 2.0f);
  if (set == FeatureSet::kTable42) {
    f.action.mean = (Eigen::VectorXf(2) << 0.01f, 2.5f).finished();
    f.action.std = (Eigen::VectorXf(2) << 0.1f, 1.25f).finished();
  }
  return f;
}

TEST(FqeF1tenthModelFile, RoundTripsTheTrainingInfoAndFeatures) {
  const auto dir = f1ope::test::temp_dir("fqe_f1tenth_file");
  const FqeModel m = tiny_f1tenth_model(Variant::kL2);
  const F1tenthFqeInfo info{"FTG gap 1.5", f1ope::data::Reward::kLifetime, 0.95, Variant::kL2};
  save_f1tenth_fqe(dir / "m.bin", m, info, tiny_features(), {{"seed", "4"}});
  const F1tenthFqeFile f = load_f1tenth_fqe(dir / "m.bin");
  EXPECT_EQ(f.info.target, "FTG gap 1.5");
  EXPECT_EQ(f.info.reward, f1ope::data::Reward::kLifetime);
  EXPECT_EQ(f.info.gamma, 0.95);  // %.17g round-trips exactly
  EXPECT_EQ(f.info.variant, Variant::kL2);
  EXPECT_EQ(f.bundle.attribute("seed"), "4");
  EXPECT_EQ(f.bundle.attribute("format"), "f1ope.fqe-f1tenth.v3");
  EXPECT_EQ(f.bundle.attribute("features"), "table-4.2");
  EXPECT_EQ(f.features.set, FeatureSet::kTable42);
  EXPECT_EQ(f.features.state.mean, tiny_features().state.mean);
  EXPECT_EQ(f.features.action.mean, tiny_features().action.mean);
  EXPECT_EQ(f.features.action.std, tiny_features().action.std);
  const MatrixXf s = MatrixXf::Random(8, 3), a = MatrixXf::Random(2, 3);
  EXPECT_EQ(f.model.q_values(s, a), m.q_values(s, a));
  // thesis-code: 10-dim state, no action normaliser.
  save_f1tenth_fqe(dir / "c.bin", tiny_f1tenth_model(Variant::kL2, FeatureSet::kThesisCode), info,
                   tiny_features(FeatureSet::kThesisCode));
  const F1tenthFqeFile c = load_f1tenth_fqe(dir / "c.bin");
  EXPECT_EQ(c.features.set, FeatureSet::kThesisCode);
  EXPECT_EQ(c.features.state.dim(), 10);
  EXPECT_EQ(c.features.action.dim(), 0);
  // The stored info matches the same request, and names the field of each mismatch.
  check_f1tenth_fqe_matches(f.info, "m.bin", "FTG gap 1.5", f1ope::data::Reward::kLifetime, 0.95);
  EXPECT_THROW_MSG(check_f1tenth_fqe_matches(f.info, "m.bin", "PP x", f1ope::data::Reward::kLifetime, 0.95),
                   f1ope::ConfigError, "[f1ope.ope.E123] m.bin: field 'target' = 'FTG gap 1.5' differs");
  EXPECT_THROW_MSG(check_f1tenth_fqe_matches(f.info, "m.bin", "FTG gap 1.5", f1ope::data::Reward::kProgress, 0.95),
                   f1ope::ConfigError, "m.bin: field 'reward' = 'lifetime' differs from the requested reward 'progress'");
  EXPECT_THROW_MSG(check_f1tenth_fqe_matches(f.info, "m.bin", "FTG gap 1.5", f1ope::data::Reward::kLifetime, 0.99),
                   f1ope::ConfigError, "m.bin: field 'gamma' = 0.94999999999999996 differs from the requested gamma");
}

TEST(FqeF1tenthModelFile, OldOrInconsistentFilesGiveAVersionError) {
  const auto dir = f1ope::test::temp_dir("fqe_f1tenth_old");
  const FqeModel m = tiny_f1tenth_model(Variant::kDistributional);
  const F1tenthFeatures feat = tiny_features();
  const f1ope::nn::Normalizer& norm = feat.state;
  using Attrs = std::vector<std::pair<std::string, std::string>>;
  const Attrs v3 = {{"format", "f1ope.fqe-f1tenth.v3"}, {"target", "a"}, {"reward", "progress"},
                    {"variant", "dd"}, {"gamma", "0.99"}};
  auto with = [&](Attrs a, const std::string& k, const std::string& v) {
    for (auto& kv : a)
      if (kv.first == k) kv.second = v;
    if (std::none_of(a.begin(), a.end(), [&](const auto& kv) { return kv.first == k; })) a.emplace_back(k, v);
    return a;
  };
  // The pre-v2 train-fqe layout: target and reward attributes, no format / gamma / variant.
  m.save(dir / "old.bin", {{"target", "FTG gap 1.5"}, {"reward", "progress"}}, {{"state", norm}});
  EXPECT_THROW_MSG(load_f1tenth_fqe(dir / "old.bin"), f1ope::IoError, "old.bin: no field 'format'");
  EXPECT_THROW_MSG(load_f1tenth_fqe(dir / "old.bin"), f1ope::IoError, "retrain it with `f1ope_cli train-fqe`");
  // v2 (no feature set, 10-dim state and raw deltas): a version error, retrain.
  m.save(dir / "v2.bin", with(v3, "format", "f1ope.fqe-f1tenth.v2"), {{"state", norm}});
  EXPECT_THROW_MSG(load_f1tenth_fqe(dir / "v2.bin"), f1ope::IoError,
                   "field 'format' = 'f1ope.fqe-f1tenth.v2', expected 'f1ope.fqe-f1tenth.v3'; retrain it");
  m.save(dir / "nogamma.bin", Attrs{v3[0], v3[1], v3[2], v3[3], {"features", "table-4.2"}},
         {{"state", norm}, {"action", feat.action}});
  EXPECT_THROW_MSG(load_f1tenth_fqe(dir / "nogamma.bin"), f1ope::IoError, "field 'gamma' missing");
  m.save(dir / "badgamma.bin", with(with(v3, "gamma", "0.99x"), "features", "table-4.2"), {{"state", norm}});
  EXPECT_THROW_MSG(load_f1tenth_fqe(dir / "badgamma.bin"), f1ope::IoError, "field 'gamma' = '0.99x'");
  m.save(dir / "variant.bin", with(with(v3, "variant", "l2"), "features", "table-4.2"), {{"state", norm}});
  EXPECT_THROW_MSG(load_f1tenth_fqe(dir / "variant.bin"), f1ope::IoError, "field 'variant' = l2 but the network is dd");
  m.save(dir / "nofeat.bin", v3, {{"state", norm}, {"action", feat.action}});
  EXPECT_THROW_MSG(load_f1tenth_fqe(dir / "nofeat.bin"), f1ope::IoError, "field 'features' missing");
  m.save(dir / "badfeat.bin", with(v3, "features", "raw"), {{"state", norm}, {"action", feat.action}});
  EXPECT_THROW_MSG(load_f1tenth_fqe(dir / "badfeat.bin"), f1ope::IoError, "field 'features': [f1ope.ope.E124]");
  // An 8-dim network labelled thesis-code, or a table-4.2 file without the action normaliser.
  m.save(dir / "mismatch.bin", with(v3, "features", "thesis-code"), {{"state", norm}});
  EXPECT_THROW_MSG(load_f1tenth_fqe(dir / "mismatch.bin"), f1ope::IoError, "expected 10/2 (F1TENTH FQE model, features thesis-code)");
  m.save(dir / "noaction.bin", with(v3, "features", "table-4.2"), {{"state", norm}});
  EXPECT_THROW_MSG(load_f1tenth_fqe(dir / "noaction.bin"), f1ope::IoError, "vector 'action.mean' is missing");
  // Saving checks the info and the features against the model.
  EXPECT_THROW_MSG(save_f1tenth_fqe(dir / "x.bin", m, {"a", f1ope::data::Reward::kProgress, 0.99, Variant::kL2}, feat),
                   f1ope::ConfigError, "[f1ope.ope.E1611]");
  const F1tenthFqeInfo dd{"a", f1ope::data::Reward::kProgress, 0.99, Variant::kDistributional};
  EXPECT_THROW_MSG(save_f1tenth_fqe(dir / "x.bin", m, dd, feat, {{"gamma", "0.5"}}), f1ope::ConfigError,
                   "'gamma' is reserved");
  EXPECT_THROW_MSG(save_f1tenth_fqe(dir / "x.bin", m, dd, feat, {{"features", "x"}}), f1ope::ConfigError,
                   "'features' is reserved");
  EXPECT_THROW_MSG(save_f1tenth_fqe(dir / "x.bin", m, dd, tiny_features(FeatureSet::kThesisCode)), f1ope::ConfigError,
                   "do not fit the feature set thesis-code (10/2)");
  F1tenthFeatures no_action = feat;
  no_action.action = f1ope::nn::Normalizer();
  EXPECT_THROW_MSG(save_f1tenth_fqe(dir / "x.bin", m, dd, no_action), f1ope::ConfigError, "0-dim action normaliser");
  EXPECT_FALSE(std::filesystem::exists(dir / "x.bin"));
}

}  // namespace
