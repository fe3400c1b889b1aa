// Tests of the model-based rollouts (rollout.hpp) and the Simulation baseline
// (simulation_baseline.hpp) on an in-memory box map: free interior 0.5 < x < 5.0, 0.5 < y < 4.5
// (0.05 m cells), with hand-made "models" whose trajectories are known in closed form.
#include "f1ope/ope/mb/rollout.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <memory>

#include "f1ope/agents/agent_spec.hpp"
#include "f1ope/core/error.hpp"
#include "f1ope/core/math.hpp"
#include "f1ope/map/distance_field.hpp"
#include "f1ope/ope/mb/simulation_baseline.hpp"
#include "support/test_util.hpp"

namespace f1ope::ope::mb {
namespace {

constexpr double kWallX = 5.0;  // east wall (inner face)
constexpr double kLaneY = 2.5;  // the car drives east along y = 2.5

std::shared_ptr<const map::TrackMap> box_track() {
  static std::shared_ptr<const map::TrackMap> tm = [] {
    auto grid = std::make_shared<map::OccupancyGrid>();
    grid->geometry.width = 110;
    grid->geometry.height = 100;
    grid->geometry.resolution = 0.05;
    grid->cells.resize(110 * 100);
    for (int r = 0; r < 100; ++r)
      for (int c = 0; c < 110; ++c) {
        double x, y;
        grid->geometry.cell_to_world(c, r, &x, &y);
        const bool free = x > 0.5 && x < kWallX && y > 0.5 && y < 4.5;
        grid->cells[static_cast<size_t>(grid->geometry.index(c, r))] =
            free ? map::Occupancy::kFree : map::Occupancy::kOccupied;
      }
    auto t = std::make_shared<map::TrackMap>();
    t->dist = std::make_shared<map::DistanceField>(map::compute_distance_field(*grid));
    t->grid = grid;
    // Closed rectangular centerline (0.6, 2.5) -> (4.9, 2.5) -> (4.9, 4.25) -> (0.6, 4.25),
    // perimeter 12.1 m, sampled every 0.05 m.
    std::vector<double> xs, ys;
    auto edge = [&](double x0, double y0, double x1, double y1) {
      const int n = static_cast<int>(std::lround(std::hypot(x1 - x0, y1 - y0) / 0.05));
      for (int i = 0; i < n; ++i) {
        xs.push_back(x0 + (x1 - x0) * i / n);
        ys.push_back(y0 + (y1 - y0) * i / n);
      }
    };
    edge(0.6, 2.5, 4.9, 2.5);
    edge(4.9, 2.5, 4.9, 4.25);
    edge(4.9, 4.25, 0.6, 4.25);
    edge(0.6, 4.25, 0.6, 2.5);
    t->track = map::Track::from_points(Eigen::Map<Eigen::VectorXd>(xs.data(), static_cast<Eigen::Index>(xs.size())),
                                       Eigen::Map<Eigen::VectorXd>(ys.data(), static_cast<Eigen::Index>(ys.size())));
    return std::shared_ptr<const map::TrackMap>(t);
  }();
  return tm;
}

std::unique_ptr<agents::StochasticAgent> ftg_agent() {
  return agents::make_agent(agents::parse_agent_name("StochasticContinousFTGAgent_0.5_2_0.7_0.03_0.1_5.0_0.3_0.5"));
}

// A state heading east (theta = 0) at (x, y) with speed vx.
Eigen::VectorXf east_state(float x, float y, float vx) {
  Eigen::VectorXf s(7);
  s << x, y, 0.0f, 1.0f, vx, 0.0f, 0.0f;
  return s;
}

RolloutStarts starts_of(const std::vector<Eigen::VectorXf>& states) {
  RolloutStarts st;
  const Eigen::Index n = static_cast<Eigen::Index>(states.size());
  st.states.resize(7, n);
  st.prev_actions.resize(2, n);
  for (Eigen::Index i = 0; i < n; ++i) {
    st.states.col(i) = states[static_cast<size_t>(i)];
    st.prev_actions.col(i) << 0.0, 0.5;
    st.source.push_back(-1);
  }
  return st;
}

// "Model": constant velocity in x, everything else unchanged, ignores the action (exact in float
// for the chosen values up to rounding of x + 0.05 * vx).
Eigen::MatrixXf straight(const Eigen::MatrixXf& s, const Eigen::MatrixXf&) {
  Eigen::MatrixXf n = s;
  n.row(kX) += 0.05f * s.row(kVx);
  return n;
}

double geometric(double gamma, int n) {  // sum_{t<n} gamma^t, naively
  double s = 0, g = 1;
  for (int t = 0; t < n; ++t, g *= gamma) s += g;
  return s;
}

TEST(MbRollout, TerminatesExactlyWhenCastRaysSatisfyEq35) {
  // x_t = 1.05 + 0.1 t; distance to the wall ahead D_t = 3.95 - 0.1 t. For a wall
  // perpendicular to the heading, cos(theta_i) d_i = D_t for every cone ray hitting it (the side
  // walls give cos(50 deg) * 2 / sin(50 deg) = 1.68 m), so Eq. 3.5 first holds at D < 0.3:
  // t = 37 (D = 0.25; D_36 = 0.35).
  const auto track = box_track();
  const auto agent = ftg_agent();
  RolloutOptions opt;
  opt.seed = 7;
  opt.reward.projection_spacing_m = 0.0;  // project on the exact rectangle
  const RolloutResult r =
      rollout_model(straight, *agent, *track, starts_of({east_state(1.05f, 2.5f, 2.0f)}), opt);
  ASSERT_EQ(r.paths.size(), 1u);
  const RolloutPath& p = r.paths[0];
  EXPECT_TRUE(p.terminated);
  EXPECT_EQ(p.termination, 37);
  EXPECT_EQ(p.length(), 38);
  for (Eigen::Index t = 0; t < p.length(); ++t) {
    EXPECT_NEAR(p.states(kX, t), 1.05 + 0.1 * t, 1e-4) << t;
    // The straight-ahead ray (k = 27, 0 deg) sees the wall at D_t (normalised by 10 m).
    EXPECT_NEAR(p.scans(t, 27), (kWallX - (1.05 + 0.1 * t)) / 10.0, 0.006) << t;
    EXPECT_EQ(sim::cone_terminated(p.scans.row(t).data(), opt.cone), t == 37) << t;
  }
  // Rewards, ground-truth convention (r_t = 0 for t >= T): lifetime = sum_{t<37} 0.99^t;
  // progress: 0.1 m per step on a 12.1 m lap, C_p = 100.
  EXPECT_NEAR(r.returns(0, static_cast<int>(data::Reward::kLifetime)), geometric(0.99, 37), 1e-9);
  EXPECT_NEAR(r.returns(0, static_cast<int>(data::Reward::kProgress)), geometric(0.99, 37) * 100.0 * 0.1 / 12.1,
              1e-4);
  EXPECT_EQ(p.rewards.lifetime[37], 0.0);
  // min action (Eq. 3.4) on the recorded steering commands.
  double ma = 0, g = 1;
  for (int t = 0; t < 37; ++t, g *= 0.99) ma += g * (1.0 - std::pow(std::abs(p.actions(t, 0)) / 0.4189, 2));
  EXPECT_NEAR(r.returns(0, static_cast<int>(data::Reward::kMinAction)), ma, 1e-9);
  EXPECT_DOUBLE_EQ(r.mean(data::Reward::kLifetime), geometric(0.99, 37));
  EXPECT_DOUBLE_EQ(r.stddev(data::Reward::kLifetime), 0.0);
}

TEST(MbRollout, AbsoluteActionsArePreviousPlusDeltaAndFeedTheModel) {
  const auto track = box_track();
  const auto agent = ftg_agent();
  std::vector<Eigen::MatrixXf> seen_actions, seen_states;
  const StepFunction spy = [&](const Eigen::MatrixXf& s, const Eigen::MatrixXf& a) {
    seen_states.push_back(s);
    seen_actions.push_back(a);
    return s;  // standing still in the middle of the box: never terminates
  };
  RolloutOptions opt;
  opt.horizon = 20;
  RolloutStarts st = starts_of({east_state(2.0f, 2.5f, 1.0f), east_state(2.0f, 3.0f, 1.0f)});
  st.prev_actions.col(1) << 0.1, 2.0;
  const RolloutResult r = rollout_model(spy, *agent, *track, st, opt);
  // One model call per step on all live rollouts; none at the last (truncation) step.
  ASSERT_EQ(seen_actions.size(), 19u);
  for (const auto& a : seen_actions) EXPECT_EQ(a.cols(), 2);
  for (int i = 0; i < 2; ++i) {
    const RolloutPath& p = r.paths[static_cast<size_t>(i)];
    EXPECT_FALSE(p.terminated);
    EXPECT_EQ(p.termination, 19);
    double ps = st.prev_actions(0, i), pv = st.prev_actions(1, i);
    for (int t = 0; t < 20; ++t) {
      EXPECT_DOUBLE_EQ(p.actions(t, 0), ps + p.deltas(t, 0));
      EXPECT_DOUBLE_EQ(p.actions(t, 1), std::clamp(pv + p.deltas(t, 1), 0.5, 7.0));
      ps = p.actions(t, 0);
      pv = p.actions(t, 1);
      if (t < 19) {
        EXPECT_EQ(seen_actions[static_cast<size_t>(t)](0, i), static_cast<float>(p.actions(t, 0)));
        EXPECT_EQ(seen_actions[static_cast<size_t>(t)](1, i), static_cast<float>(p.actions(t, 1)));
      }
    }
    // Truncated: every step but the last one pays the lifetime reward.
    EXPECT_NEAR(r.returns(i, static_cast<int>(data::Reward::kLifetime)), geometric(0.99, 19), 1e-12);
  }
  // The two rollouts use different streams.
  EXPECT_NE(r.paths[0].deltas(0, 0), r.paths[1].deltas(0, 0));
}

TEST(MbRollout, PerStartStreamsIndependentOfBatching) {
  const auto track = box_track();
  const auto agent = ftg_agent();
  std::vector<Eigen::VectorXf> s;
  for (int i = 0; i < 5; ++i) s.push_back(east_state(1.0f + 0.3f * static_cast<float>(i), 1.5f + 0.4f * static_cast<float>(i), 1.0f + 0.5f * static_cast<float>(i)));
  RolloutOptions a, b;
  a.horizon = b.horizon = 60;
  a.seed = b.seed = 3;
  b.batch_size = 2;
  const RolloutResult ra = rollout_model(straight, *agent, *track, starts_of(s), a);
  const RolloutResult rb = rollout_model(straight, *agent, *track, starts_of(s), b);
  for (size_t i = 0; i < s.size(); ++i) {
    EXPECT_EQ(ra.paths[i].termination, rb.paths[i].termination);
    EXPECT_TRUE(ra.paths[i].deltas == rb.paths[i].deltas) << i;
    EXPECT_TRUE(ra.paths[i].states == rb.paths[i].states) << i;
  }
  EXPECT_TRUE(ra.returns == rb.returns);
}

// A tiny trained model (nm-mse, 2 members) on the constant-velocity system.
const DynamicsModel& tiny_model() {
  static const DynamicsModel m = [] {
    Rng rng(11);
    const int n = 512;
    Transitions tr;
    tr.states.resize(7, n);
    tr.actions.resize(2, n);
    for (int i = 0; i < n; ++i) {
      const double th = rng.uniform(-0.3, 0.3);
      tr.states.col(i) << static_cast<float>(rng.uniform(1, 4.5)), static_cast<float>(rng.uniform(1, 4)),
          static_cast<float>(std::sin(th)), static_cast<float>(std::cos(th)), static_cast<float>(rng.uniform(0.5, 3)),
          0.0f, 0.0f;
      tr.actions.col(i) << static_cast<float>(rng.uniform(-0.4, 0.4)), static_cast<float>(rng.uniform(0.5, 3));
    }
    tr.next_states = straight(tr.states, tr.actions);
    DynamicsTrainOptions o;
    o.steps = 40;
    o.batch_size = 64;
    o.ensemble = 2;
    o.hidden = {32, 32};
    o.seed = 5;
    return DynamicsModel::train(ModelType::kNmMse, tr, o);
  }();
  return m;
}

void expect_identical(const RolloutResult& a, const RolloutResult& b) {
  ASSERT_EQ(a.paths.size(), b.paths.size());
  for (size_t i = 0; i < a.paths.size(); ++i) {
    EXPECT_EQ(a.paths[i].termination, b.paths[i].termination) << i;
    EXPECT_TRUE(a.paths[i].states == b.paths[i].states) << i;
    EXPECT_TRUE(a.paths[i].actions == b.paths[i].actions) << i;
    EXPECT_TRUE(a.paths[i].scans == b.paths[i].scans) << i;
  }
  EXPECT_TRUE(a.returns == b.returns);
}

RolloutStarts model_starts() {
  std::vector<Eigen::VectorXf> s;
  for (int i = 0; i < 6; ++i) s.push_back(east_state(1.2f + 0.2f * static_cast<float>(i), 1.5f + 0.3f * static_cast<float>(i), 1.5f));
  return starts_of(s);
}

TEST(MbRollout, SavedModelReloadsToIdenticalRollouts) {
  const auto track = box_track();
  const auto agent = ftg_agent();
  const auto dir = test::temp_dir("mb_rollout");
  tiny_model().save(dir / "m.bin");
  const DynamicsModel loaded = DynamicsModel::load(dir / "m.bin");
  RolloutOptions opt;
  opt.horizon = 40;
  const RolloutResult a = rollout_model(model_step(tiny_model()), *agent, *track, model_starts(), opt);
  const RolloutResult b = rollout_model(model_step(loaded), *agent, *track, model_starts(), opt);
  expect_identical(a, b);
  // The model actually moves the car.
  EXPECT_GT((a.paths[0].states.col(a.paths[0].length() - 1) - a.paths[0].states.col(0)).norm(), 0.1f);
}

TEST(MbRollout, BitIdenticalForAnyThreadCount) {
  const auto track = box_track();
  const auto agent = ftg_agent();
  RolloutOptions o1, o2;
  o1.horizon = o2.horizon = 40;
  o1.threads = 1;
  // 40 starts x 2 members: several (member, 32-column chunk) items of the parallel predict per step.
  std::vector<Eigen::VectorXf> s;
  for (int i = 0; i < 40; ++i)
    s.push_back(east_state(1.0f + 0.1f * static_cast<float>(i % 10), 1.2f + 0.7f * static_cast<float>(i / 10), 1.5f));
  const RolloutResult r1 = rollout_model(model_step(tiny_model()), *agent, *track, starts_of(s), o1);
  for (int threads : {2, 3}) {
    o2.threads = threads;
    expect_identical(r1, rollout_model(model_step(tiny_model()), *agent, *track, starts_of(s), o2));
  }
  o2.seed = 1;  // and the seed matters
  const RolloutResult c = rollout_model(model_step(tiny_model()), *agent, *track, model_starts(), o2);
  const RolloutResult d = rollout_model(model_step(tiny_model()), *agent, *track, model_starts(), o1);
  EXPECT_FALSE(c.paths[0].deltas == d.paths[0].deltas);
}

TEST(MbRollout, Errors) {
  const auto track = box_track();
  const auto agent = ftg_agent();
  const RolloutStarts st = starts_of({east_state(2.0f, 2.5f, 1.0f)});
  RolloutOptions bad;
  bad.horizon = 0;
  try {
    rollout_model(straight, *agent, *track, st, bad);
    FAIL();
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("ope.E133"), std::string::npos);
    EXPECT_NE(std::string(e.what()).find("horizon"), std::string::npos);
  }
  RolloutStarts wrong = st;
  wrong.prev_actions.resize(2, 2);
  EXPECT_THROW(rollout_model(straight, *agent, *track, wrong, {}), ShapeError);
  const StepFunction shape = [](const Eigen::MatrixXf& s, const Eigen::MatrixXf&) {
    return Eigen::MatrixXf(s.topRows(6));
  };
  EXPECT_THROW(rollout_model(shape, *agent, *track, st, {}), ShapeError);
  const StepFunction nan = [](const Eigen::MatrixXf& s, const Eigen::MatrixXf&) {
    return Eigen::MatrixXf(s.array() * std::numeric_limits<float>::quiet_NaN());
  };
  try {
    rollout_model(nan, *agent, *track, st, {});
    FAIL();
  } catch (const EstimationError& e) {
    EXPECT_NE(std::string(e.what()).find("ope.E135"), std::string::npos);
  }
  map::TrackMap no_grid;
  EXPECT_THROW(rollout_model(straight, *agent, no_grid, st, {}), ConfigError);
}

TEST(MbSimulation, WorldRolloutsFollowTheTerminationAndRewardConventions) {
  // Start 0 faces the east wall at D = 5.0 - 4.78 = 0.22 m < 0.3 m: Eq. 3.5 holds on the first
  // observation (the gym scan noise, std 1 cm, cannot lift it above 0.3), so T = 0 and every
  // return is 0. Start 1 has room: FTG drives in the box; whichever way it ends, the cone must
  // hold at T only (or never, if truncated at 249 / ended by a collision), and the lifetime return
  // is sum_{t<T} 0.99^t.
  const auto track = box_track();
  const auto agent = ftg_agent();
  sim::WorldConfig cfg;
  RolloutOptions opt;
  opt.seed = 4;
  const RolloutStarts st = starts_of({east_state(4.78f, 2.5f, 1.0f), east_state(1.05f, 2.0f, 1.0f)});
  const RolloutResult r = rollout_simulation(cfg, track, *agent, st, opt);
  ASSERT_EQ(r.paths.size(), 2u);
  EXPECT_TRUE(r.paths[0].terminated);
  EXPECT_EQ(r.paths[0].termination, 0);
  for (int c = 0; c < 4; ++c) EXPECT_EQ(r.returns(0, c), 0.0);
  const RolloutPath& p = r.paths[1];
  EXPECT_NEAR(p.states(kX, 0), 1.05, 1e-5);
  EXPECT_NEAR(p.states(kY, 0), 2.0, 1e-5);
  EXPECT_NEAR(p.states(kVx, 0), 1.0, 1e-5);
  EXPECT_GT(p.length(), 20);
  for (Eigen::Index t = 0; t + 1 < p.length(); ++t) EXPECT_FALSE(sim::cone_terminated(p.scans.row(t).data(), opt.cone));
  if (!p.terminated) {
    EXPECT_EQ(p.termination, 249);
  }
  EXPECT_NEAR(r.returns(1, static_cast<int>(data::Reward::kLifetime)),
              geometric(0.99, static_cast<int>(p.termination)), 1e-9);
  RolloutOptions o1 = opt, o2 = opt;
  o1.threads = 1;
  o2.threads = 2;
  expect_identical(rollout_simulation(cfg, track, *agent, st, o1), rollout_simulation(cfg, track, *agent, st, o2));
}

}  // namespace
}  // namespace f1ope::ope::mb
