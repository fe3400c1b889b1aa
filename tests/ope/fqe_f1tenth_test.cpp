// F1TENTH adapter: state features (§2.1), normaliser (§2.3), next states and masks (§2.4, §8),
// target-agent sampler determinism, model files that record target / reward / gamma / variant.
#include "f1ope/ope/fqe/f1tenth.hpp"

#include <gtest/gtest.h>

#include <cmath>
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

TEST(FqeF1tenth, RawFeaturesFollowTheDocumentedOrder) {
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
  const MatrixXf f = raw_state_features(o);
  ASSERT_EQ(f.rows(), 10);
  const float expect[10] = {1.5f, -2.0f, 0.5f, std::sqrt(3.0f) / 2.0f, 0.3f, 2.5f, 0.1f, -0.2f, 1.75f, 0.5f};
  for (int d = 0; d < 10; ++d) EXPECT_NEAR(f(d, 0), expect[d], 1e-6f) << d;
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
  EXPECT_THROW_MSG(fit_state_normalizer(MatrixXf::Zero(9, 3)), f1ope::ShapeError, "[f1ope.ope.E120]");
  EXPECT_THROW_MSG(fit_state_normalizer(MatrixXf::Zero(10, 1)), f1ope::ShapeError, "N >= 2");
}

TEST(FqeF1tenth, TransitionsSelfLoopAndMaskEveryTrajectoryEnd) {
  const f1ope::data::Dataset ds = f1ope::test::small_dataset();
  const MatrixXf raw = raw_state_features(ds.obs);
  const f1ope::nn::Normalizer norm = fit_state_normalizer(raw);
  const TransitionSet t = make_transitions(ds, f1ope::data::Reward::kProgress, norm);
  ASSERT_EQ(t.size(), ds.num_rows());
  t.validate();
  for (const auto& tr : ds.trajectories)
    for (Eigen::Index r = tr.start; r < tr.end_row(); ++r) {
      const bool last = r + 1 == tr.end_row();
      EXPECT_EQ(t.mask(r), last ? 0.0f : 1.0f) << r;
      const Eigen::Index s = last ? r : r + 1;
      EXPECT_TRUE(t.next_states.col(r) == t.states.col(s)) << r;
      EXPECT_NEAR(t.states(0, r), (raw(0, r) - norm.mean(0)) / norm.std(0), 1e-5f);
      EXPECT_FLOAT_EQ(t.actions(0, r), static_cast<float>(ds.actions(r, 0)));
      EXPECT_FLOAT_EQ(t.actions(1, r), static_cast<float>(ds.actions(r, 1)));
      EXPECT_FLOAT_EQ(t.rewards(r), static_cast<float>(ds.rewards.progress(r)));
    }
  EXPECT_THROW_MSG(make_transitions(ds, f1ope::data::Reward::kProgress, f1ope::nn::Normalizer::identity(9)),
                   f1ope::ShapeError, "[f1ope.ope.E120]");
}

TEST(FqeF1tenth, AgentSamplerIsDeterministicPerItem) {
  const f1ope::data::Dataset ds = f1ope::test::small_dataset();
  const auto agent = f1ope::agents::make_agent(
      f1ope::agents::parse_agent_name("StochasticContinousFTGAgent_0.5_2_0.7_0.03_0.1_5.0_0.3_0.5"));
  const ActionSampler s = make_agent_sampler(*agent, ds.obs);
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
  make_agent_sampler(*agent, head)(11, h);
  EXPECT_TRUE(h == a.leftCols(3));
  MatrixXf wrong(2, 2);
  EXPECT_THROW_MSG(s(1, wrong), f1ope::ShapeError, "[f1ope.ope.E120]");
}

// The sampler draws from the distribution computed once at construction: the same actions as
// agent.sample at the (ray-cast) observations with Rng(derive_seed(seed, i)) per item, for FTG
// (scans from the lidar) and Pure Pursuit; it keeps no reference to the agent.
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
    const ActionSampler s = make_agent_sampler(*agent, obs, pp ? nullptr : &lidar);
    agent.reset();  // the sampler does not need the agent any more
    MatrixXf got(2, n);
    s(23, got);
    EXPECT_TRUE(got == want) << "pp " << pp;
    EXPECT_TRUE(got.allFinite());
    s(24, got);
    EXPECT_FALSE(got == want);
  }
}

// --- model files (train-fqe output) ---------------------------------------------------------

FqeModel tiny_f1tenth_model(Variant v) {
  f1ope::nn::Mlp net(f1ope::nn::MlpShape{12, {4}, v == Variant::kL2 ? 1 : 11}, 3);
  return FqeModel(v, net, kF1tenthStateDim, 2, 100.0f, Support{0.0f, 100.0f, 11});
}

f1ope::nn::Normalizer tiny_norm() {
  f1ope::nn::Normalizer n;
  n.mean = Eigen::VectorXf::LinSpaced(10, 0.0f, 0.9f);
  n.std = Eigen::VectorXf::Constant(10, 2.0f);
  return n;
}

TEST(FqeF1tenthModelFile, RoundTripsTheTrainingInfo) {
  const auto dir = f1ope::test::temp_dir("fqe_f1tenth_file");
  const FqeModel m = tiny_f1tenth_model(Variant::kL2);
  const F1tenthFqeInfo info{"FTG gap 1.5", f1ope::data::Reward::kLifetime, 0.95, Variant::kL2};
  save_f1tenth_fqe(dir / "m.bin", m, info, tiny_norm(), {{"seed", "4"}});
  const F1tenthFqeFile f = load_f1tenth_fqe(dir / "m.bin");
  EXPECT_EQ(f.info.target, "FTG gap 1.5");
  EXPECT_EQ(f.info.reward, f1ope::data::Reward::kLifetime);
  EXPECT_EQ(f.info.gamma, 0.95);  // %.17g round-trips exactly
  EXPECT_EQ(f.info.variant, Variant::kL2);
  EXPECT_EQ(f.bundle.attribute("seed"), "4");
  EXPECT_EQ(f.bundle.attribute("format"), "f1ope.fqe-f1tenth.v2");
  EXPECT_EQ(f.norm.mean, tiny_norm().mean);
  const MatrixXf s = MatrixXf::Random(10, 3), a = MatrixXf::Random(2, 3);
  EXPECT_EQ(f.model.q_values(s, a), m.q_values(s, a));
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
  const f1ope::nn::Normalizer norm = tiny_norm();
  // The pre-v2 train-fqe layout: target and reward attributes, no format / gamma / variant.
  m.save(dir / "old.bin", {{"target", "FTG gap 1.5"}, {"reward", "progress"}}, &norm);
  EXPECT_THROW_MSG(load_f1tenth_fqe(dir / "old.bin"), f1ope::IoError, "old.bin: no field 'format'");
  EXPECT_THROW_MSG(load_f1tenth_fqe(dir / "old.bin"), f1ope::IoError, "retrain it with `f1ope_cli train-fqe`");
  m.save(dir / "nogamma.bin", {{"format", "f1ope.fqe-f1tenth.v2"}, {"target", "a"}, {"reward", "progress"},
                               {"variant", "dd"}}, &norm);
  EXPECT_THROW_MSG(load_f1tenth_fqe(dir / "nogamma.bin"), f1ope::IoError, "field 'gamma' missing");
  m.save(dir / "badgamma.bin", {{"format", "f1ope.fqe-f1tenth.v2"}, {"target", "a"}, {"reward", "progress"},
                                {"variant", "dd"}, {"gamma", "0.99x"}}, &norm);
  EXPECT_THROW_MSG(load_f1tenth_fqe(dir / "badgamma.bin"), f1ope::IoError, "field 'gamma' = '0.99x'");
  m.save(dir / "variant.bin", {{"format", "f1ope.fqe-f1tenth.v2"}, {"target", "a"}, {"reward", "progress"},
                               {"variant", "l2"}, {"gamma", "0.99"}}, &norm);
  EXPECT_THROW_MSG(load_f1tenth_fqe(dir / "variant.bin"), f1ope::IoError, "field 'variant' = l2 but the network is dd");
  m.save(dir / "v3.bin", {{"format", "f1ope.fqe-f1tenth.v3"}}, &norm);
  EXPECT_THROW_MSG(load_f1tenth_fqe(dir / "v3.bin"), f1ope::IoError, "field 'format' = 'f1ope.fqe-f1tenth.v3'");
  // Saving checks the info against the model.
  EXPECT_THROW_MSG(save_f1tenth_fqe(dir / "x.bin", m, {"a", f1ope::data::Reward::kProgress, 0.99, Variant::kL2}, norm),
                   f1ope::ConfigError, "[f1ope.ope.E122]");
  EXPECT_THROW_MSG(save_f1tenth_fqe(dir / "x.bin", m,
                                    {"a", f1ope::data::Reward::kProgress, 0.99, Variant::kDistributional}, norm,
                                    {{"gamma", "0.5"}}),
                   f1ope::ConfigError, "'gamma' is reserved");
}

}  // namespace
