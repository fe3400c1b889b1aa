// Tests of the §3.3 collection protocol. Mechanics on an in-memory ring track; the sim-vs-real
// behaviour on the lab map (Infsaal3, ../shared) with figures printed for the README.
#include "f1ope/data/collection.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <vector>

#include "f1ope/agents/agent_spec.hpp"
#include "f1ope/core/error.hpp"
#include "f1ope/core/math.hpp"
#include "f1ope/map/distance_field.hpp"
#include "f1ope/map/track_map.hpp"
#include "f1ope/sim/termination.hpp"
#include "support/ring_track.hpp"
#include "support/test_util.hpp"

namespace f1ope::data {
namespace {

using test::ring::kCx;
using test::ring::kCy;
using test::ring::kR;
using test::ring::kRin;
using test::ring::kRout;
using test::ring::ring_track;

sim::WorldConfig world_cfg(const char* name) {
  sim::WorldConfig c = sim::load_world_config(test::source_path(std::string("worlds/") + name + ".yaml"));
  return c;
}

std::unique_ptr<agents::StochasticAgent> make(const std::string& name, const map::TrackMap& tm) {
  return agents::make_agent(agents::parse_agent_name(name),
                            [&](const std::string& n) -> const map::Raceline& { return tm.raceline(n); });
}

const char* kPpRing = "pure_pursuit2_0.6_1.0_centerline_0.3_0.5";
const char* kFtg = "StochasticContinousFTGAgent_0.5_2_0.7_0.03_0.1_5.0_0.3_0.5";

TEST(Collection, ProtocolLogsConsistentRows) {
  auto tm = ring_track();
  auto w = sim::make_world(world_cfg("sim"), tm);
  auto agent = make(kPpRing, *tm);
  const EpisodeLog log = run_episode(*w, *agent, 3, 77);
  ASSERT_EQ(log.length(), 250);  // a moderate PP laps the ring without terminating
  EXPECT_EQ(log.end, EpisodeEnd::kTruncated);
  EXPECT_EQ(log.start_index, 3);
  EXPECT_EQ(log.agent_name, agent->name());
  // Start: the agent is engaged ~0.5 m (1 s at 0.5 m/s) after start point 3.
  const Pose2 sp = tm->track.start_points(10)[3];
  const double s0 = tm->track.project(log.true_pose(0, 0), log.true_pose(0, 1)).s_m;
  double ds = s0 - tm->track.project(sp.x, sp.y).s_m;
  if (ds < -0.5 * tm->track.length()) ds += tm->track.length();
  EXPECT_GT(ds, 0.3);
  EXPECT_LT(ds, 0.8);
  EXPECT_DOUBLE_EQ(log.obs.prev_steer[0], 0.0);
  EXPECT_DOUBLE_EQ(log.obs.prev_speed[0], 0.5);
  for (Eigen::Index t = 0; t < log.length(); ++t) {
    EXPECT_EQ(log.obs.timestep[t], t);
    EXPECT_DOUBLE_EQ(log.abs_actions(t, 0), log.obs.prev_steer[t] + log.delta_actions(t, 0));
    if (t > 0) {
      EXPECT_DOUBLE_EQ(log.obs.prev_steer[t], log.abs_actions(t - 1, 0));
      EXPECT_DOUBLE_EQ(log.obs.prev_speed[t], log.abs_actions(t - 1, 1));
      EXPECT_NEAR(log.t_state[t] - log.t_state[t - 1], 0.05, 1e-9);  // sim: exact state each tick
    }
    EXPECT_EQ(log.t_action[t], log.t_state[t]);  // sim: no latency
  }
  // The final observation (after the last action, Minari's last observation): the state one
  // tick after the last row, timestep T, previous action = the last command.
  const Eigen::Index T = log.length();
  ASSERT_EQ(log.final_obs.size(), 1);
  EXPECT_EQ(log.final_obs.timestep[0], T);
  EXPECT_EQ(log.final_obs.prev_steer[0], log.abs_actions(T - 1, 0));
  EXPECT_EQ(log.final_obs.prev_speed[0], log.abs_actions(T - 1, 1));
  const double moved = std::hypot(log.final_obs.x[0] - log.obs.x[T - 1], log.final_obs.y[0] - log.obs.y[T - 1]);
  EXPECT_NEAR(moved, 0.05 * log.obs.vx[T - 1], 0.05) << "one 20 Hz tick of driving";
  // Logged log-probs are the agent's exact density of the logged deltas (independent call).
  agents::LogProbsX lp;
  agent->log_prob(log.obs, log.delta_actions, &lp);
  for (Eigen::Index t = 0; t < log.length(); ++t) {
    EXPECT_DOUBLE_EQ(lp(t, 0), log.log_prob(t, 0));
    EXPECT_DOUBLE_EQ(lp(t, 1), log.log_prob(t, 1));
  }
}

TEST(Collection, DeterministicAndThreadCountIndependent) {
  auto tm = ring_track();
  auto agent = make(kFtg, *tm);
  std::vector<EpisodeRequest> req;
  for (int i = 0; i < 6; ++i) req.push_back({i % 10, derive_seed(123, static_cast<std::uint64_t>(i))});
  CollectionOptions opt;
  opt.max_steps = 60;
  for (const char* wname : {"sim", "real"}) {
    const auto a = run_episodes(world_cfg(wname), tm, *agent, req, opt, 1);
    const auto b = run_episodes(world_cfg(wname), tm, *agent, req, opt, 3);
    ASSERT_EQ(a.size(), b.size());
    for (size_t i = 0; i < a.size(); ++i) {
      ASSERT_EQ(a[i].length(), b[i].length()) << wname << " " << i;
      EXPECT_TRUE(a[i].obs.scans == b[i].obs.scans) << wname << " " << i;
      EXPECT_TRUE(a[i].obs.x == b[i].obs.x);
      EXPECT_TRUE(a[i].delta_actions == b[i].delta_actions);
      EXPECT_TRUE(a[i].log_prob == b[i].log_prob);
      EXPECT_TRUE(a[i].t_action == b[i].t_action);
      EXPECT_TRUE(a[i].true_pose == b[i].true_pose);
      EXPECT_TRUE(a[i].final_obs.scans == b[i].final_obs.scans);
      EXPECT_TRUE(a[i].final_obs.x == b[i].final_obs.x);
    }
  }
}

TEST(Collection, ConeTerminationEndsAtFirstViolatingRow) {
  // A Pure Pursuit at 5 m/s on the 2.1 m ring in the real world with poor grip slides out.
  auto tm = ring_track();
  sim::WorldConfig cfg = world_cfg("real");
  cfg.tyre.mu_scale = 0.4;
  auto w = sim::make_world(cfg, tm);
  auto agent = make("pure_pursuit2_1.0_0.5_raceline1_0.3_0.5", *tm);
  int ended = 0;
  for (int e = 0; e < 5; ++e) {
    const EpisodeLog log = run_episode(*w, *agent, e, derive_seed(9, static_cast<std::uint64_t>(e)));
    if (log.end != EpisodeEnd::kConeSafety) continue;
    ++ended;
    const Eigen::Index T = log.length();
    EXPECT_TRUE(sim::cone_terminated(log.obs.scans.row(T - 1).data()));
    for (Eigen::Index t = 0; t + 1 < T; ++t) EXPECT_FALSE(sim::cone_terminated(log.obs.scans.row(t).data())) << t;
    // The stop command was never executed: the final observation is the state at the same tick.
    ASSERT_EQ(log.final_obs.size(), 1);
    EXPECT_EQ(log.final_obs.x[0], log.obs.x[T - 1]);
    EXPECT_EQ(log.final_obs.timestep[0], T);
    EXPECT_EQ(log.final_obs.prev_speed[0], log.abs_actions(T - 1, 1));
  }
  EXPECT_GT(ended, 0);
}

TEST(Collection, BadStartIndex) {
  auto tm = ring_track();
  auto w = sim::make_world(world_cfg("sim"), tm);
  auto agent = make(kFtg, *tm);
  EXPECT_THROW_MSG(run_episode(*w, *agent, 10, 1), ConfigError, "[f1ope.data.E601] start index 10 out of range [0, 9]");
  CollectionOptions o;
  o.hold_steps = -1;
  EXPECT_THROW_MSG(run_episode(*w, *agent, 0, 1, o), ConfigError, "CollectionOptions::hold_steps = -1: must be >= 0");
}

TEST(Collection, EpisodeStatsByHand) {
  EpisodeLog log;
  log.obs.resize(4);
  log.abs_actions.resize(4, 2);
  log.abs_actions << 0.1, 1.0, -0.1, 2.0, 0.0, 3.0, 0.2, 2.0;  // signs + - 0 + : 2 changes
  log.true_pose.resize(4, 3);
  // Points at radius 2.1 + offsets 0.1, -0.1, 0.1, -0.1 (outside = right of a clockwise line).
  for (int t = 0; t < 4; ++t) {
    const double a = -0.1 * t, r = kR + (t % 2 ? -0.1 : 0.1);
    log.true_pose.row(t) << kCx + r * std::cos(a), kCy + r * std::sin(a), 0.0;
  }
  log.obs.x = log.true_pose.col(0);  // perfect localisation
  log.obs.y = log.true_pose.col(1);
  const EpisodeStats s = episode_stats(log, ring_track()->track, 0.05);
  EXPECT_DOUBLE_EQ(s.pose_error_rms_m, 0.0);
  EXPECT_EQ(s.pose_error_steps_over, 0);
  EXPECT_DOUBLE_EQ(s.duration_s, 0.2);
  EXPECT_DOUBLE_EQ(s.steer_sign_changes_per_s, 2 / 0.2);
  // 0.1 -> -0.1 (down 0.2: direction set, no reversal yet) -> 0.0 (up 0.1: reversal 1) -> 0.2
  // (continues up): one reversal with a 0.05 gap and with a 0.15 gap (-0.1 -> 0.2); none with
  // a 0.25 gap (the first 0.2 drop does not set a direction, the rise to 0.2 only does).
  EXPECT_DOUBLE_EQ(s.steer_reversals_per_s, 1 / 0.2);
  EXPECT_DOUBLE_EQ(episode_stats(log, ring_track()->track, 0.05, 0.15).steer_reversals_per_s, 1 / 0.2);
  EXPECT_DOUBLE_EQ(episode_stats(log, ring_track()->track, 0.05, 0.25).steer_reversals_per_s, 0.0);
  EXPECT_NEAR(s.lateral_error_rms_m, 0.1, 2e-3);  // polygon chord error of the 200-gon ~1e-3
  EXPECT_DOUBLE_EQ(s.mean_speed, 2.0);
  // steer changes -0.2, +0.1, +0.2 per 0.05 s: rates -4, 2, 4 rad/s -> RMS sqrt(36 / 3).
  EXPECT_NEAR(s.steer_rate_rms, std::sqrt(12.0), 1e-12);
  EXPECT_NEAR(s.progress_m, 0.3 * kR, 0.02);
}

TEST(Collection, PoseErrorAndSummaryByHand) {
  // Log a: 4 steps along y = kCy at x = kCx + 0, 1, 2, 3 (true); observed x off by 0, 0.1, 0.4, 0.
  EpisodeLog a;
  a.obs.resize(4);
  a.abs_actions = sim::ActionsX::Constant(4, 2, 1.0);
  a.true_pose.resize(4, 3);
  const double dx[4] = {0.0, 0.1, 0.4, 0.0};
  for (int t = 0; t < 4; ++t) {
    a.true_pose.row(t) << kCx + t, kCy, 0.0;
    a.obs.x[t] = kCx + t + dx[t];
    a.obs.y[t] = kCy;
  }
  const EpisodeStats sa = episode_stats(a, ring_track()->track, 0.05);
  EXPECT_NEAR(sa.pose_error_rms_m, std::sqrt((0.01 + 0.16) / 4), 1e-12);
  EXPECT_NEAR(sa.pose_error_max_m, 0.4, 1e-12);
  EXPECT_EQ(sa.pose_error_steps_over, 1);
  EXPECT_NEAR(sa.mean_true_speed, 3.0 / (3 * 0.05), 1e-9);
  // Log b: 2 steps, both 0.5 m off in y, ended by a collision.
  EpisodeLog b;
  b.obs.resize(2);
  b.abs_actions = sim::ActionsX::Constant(2, 2, 2.0);
  b.true_pose.resize(2, 3);
  for (int t = 0; t < 2; ++t) {
    b.true_pose.row(t) << kCx, kCy + t, 0.0;
    b.obs.x[t] = kCx;
    b.obs.y[t] = kCy + t + 0.5;
  }
  b.end = EpisodeEnd::kCollision;
  const RolloutSummary s = summarize_episodes({a, b}, ring_track()->track, 0.05);
  EXPECT_EQ(s.episodes, 2);
  EXPECT_EQ(s.terminated, 1);
  EXPECT_EQ(s.collision, 1);
  EXPECT_EQ(s.cone, 0);
  EXPECT_DOUBLE_EQ(s.mean_length, 3.0);
  EXPECT_DOUBLE_EQ(s.mean_speed, 1.5);  // (1 + 2) / 2 episodes
  EXPECT_NEAR(s.pose_error_rms_m, std::sqrt((0.01 + 0.16 + 0.25 + 0.25) / 6), 1e-12);  // pooled over 6 steps
  EXPECT_NEAR(s.pose_error_frac_over, 3.0 / 6.0, 1e-12);
  EXPECT_NEAR(s.pose_error_max_m, 0.5, 1e-12);
  // Requests: start i % 10, one derived seed per episode.
  const auto r = round_robin_requests(12, 9);
  ASSERT_EQ(r.size(), 12u);
  EXPECT_EQ(r[11].start, 1);
  EXPECT_EQ(r[11].seed, derive_seed(9, 11));
}

// ---- lab map: the sim-to-real gap (figures for the README) -----------------------------------

struct Summary {
  int episodes = 0, terminated = 0;
  double sign_changes = 0, reversals = 0, rate_rms = 0, lat_rms = 0, speed = 0, progress = 0;
};

Summary summarize(const std::vector<EpisodeLog>& logs, const map::Track& ref) {
  Summary s;
  for (const auto& l : logs) {
    const EpisodeStats st = episode_stats(l, ref, 0.05, 0.15);
    ++s.episodes;
    s.terminated += l.terminal() ? 1 : 0;
    s.sign_changes += st.steer_sign_changes_per_s;
    s.reversals += st.steer_reversals_per_s;
    s.rate_rms += st.steer_rate_rms;
    s.lat_rms += st.lateral_error_rms_m;
    s.speed += st.mean_speed;
    s.progress += st.progress_m;
  }
  s.sign_changes /= s.episodes;
  s.reversals /= s.episodes;
  s.rate_rms /= s.episodes;
  s.lat_rms /= s.episodes;
  s.speed /= s.episodes;
  s.progress /= s.episodes;
  return s;
}

void print(const char* what, const char* world, const Summary& s) {
  std::printf("[figures] %-48s %-4s episodes %d terminated %d  sign-changes/s %.2f  reversals/s %.2f  "
              "steer-rate-RMS %.2f rad/s  lat-RMS %.3f m  speed %.2f m/s  progress %.1f m\n",
              what, world, s.episodes, s.terminated, s.sign_changes, s.reversals, s.rate_rms, s.lat_rms, s.speed,
              s.progress);
}

std::vector<EpisodeRequest> requests(int n, std::uint64_t seed) {
  std::vector<EpisodeRequest> r;
  for (int i = 0; i < n; ++i) r.push_back({i % 10, derive_seed(seed, static_cast<std::uint64_t>(i))});
  return r;
}

class LabMap : public ::testing::Test {
 protected:
  static std::shared_ptr<const map::TrackMap> load() {
    const auto p = test::shared_path("maps/Infsaal3/Infsaal3_map.yaml");
    if (p.empty()) return nullptr;
    static auto tm = std::make_shared<const map::TrackMap>(map::load_track_map(p));
    return tm;
  }
  static map::Track track_of(const map::Raceline& r) { return map::Track::from_points(r.x, r.y); }
};

TEST_F(LabMap, ModeratePurePursuitLapsInSimWithoutTerminating) {
  auto tm = load();
  if (!tm) GTEST_SKIP() << "../shared/maps/Infsaal3 is absent";
  const char* name = "pure_pursuit2_0.6_1.0_centerline_0.3_0.5";
  auto agent = make(name, *tm);
  const Summary s = summarize(run_episodes(world_cfg("sim"), tm, *agent, requests(20, 5)), tm->track);
  print(name, "sim", s);
  EXPECT_EQ(s.terminated, 0);
  EXPECT_GT(s.progress, tm->track.length());  // more than a lap in 12.5 s
  // On the emulated car the tight corners of this lab map ask more lateral acceleration
  // (1.9 m/s on ~1 m radii: ~3.5 m/s^2) than the front axle gives since the issue-20
  // calibration (front mu 0.26), so this moderate agent understeers out of some of them
  // (14 of 20 terminated, docs/worlds.md; it was at most 10 with the grippier front). It still
  // makes progress in every episode and never terminates in sim.
  const Summary r = summarize(run_episodes(world_cfg("real"), tm, *agent, requests(20, 5)), tm->track);
  print(name, "real", r);
  EXPECT_GT(r.terminated, s.terminated);
  EXPECT_GT(r.progress, 0.3 * s.progress);
}

TEST_F(LabMap, ModerateFtgMostlyLapsInSim) {
  auto tm = load();
  if (!tm) GTEST_SKIP() << "../shared/maps/Infsaal3 is absent";
  const char* name = "StochasticContinousFTGAgent_0.8_4_0.4_0.03_0.1_5.0_0.3_0.5";
  auto agent = make(name, *tm);
  const Summary s = summarize(run_episodes(world_cfg("sim"), tm, *agent, requests(20, 5)), tm->track);
  print(name, "sim", s);
  EXPECT_LE(s.terminated, 6);  // known: the Eq. 3.5 cone is tight on this lab map (see report)
}

TEST_F(LabMap, ShortLookaheadPurePursuitDeviatesAndTerminatesMoreInReal) {
  auto tm = load();
  if (!tm) GTEST_SKIP() << "../shared/maps/Infsaal3 is absent";
  const char* name = "pure_pursuit2_0.6_0.5_centerline_0.3_0.5";
  auto agent = make(name, *tm);
  const map::Track ref = track_of(tm->raceline("centerline"));
  const Summary s = summarize(run_episodes(world_cfg("sim"), tm, *agent, requests(20, 6)), ref);
  const Summary r = summarize(run_episodes(world_cfg("real"), tm, *agent, requests(20, 6)), ref);
  print(name, "sim", s);
  print(name, "real", r);
  // The real car leaves the line far more and terminates more often. Since issue 20 (the
  // understeering front damps the yaw response) this 0.5 m lookahead swings less often than on
  // the earlier emulated car (sign changes 0.9x of sim since the calibration, were > 1.4x before
  // issue 20), but harder (steering-rate RMS) and wider (lateral error 7x; 11 of 20 terminated);
  // the thesis's group (< 0.5 m) is asserted on the bundled track. (Sign changes and reversals
  // printed, not asserted.)
  EXPECT_GT(r.rate_rms, 1.1 * s.rate_rms);
  EXPECT_GT(r.lat_rms, 2.0 * s.lat_rms);
  EXPECT_GT(r.terminated, s.terminated);
}

TEST_F(LabMap, VeryFastFtgBehavesDifferentlyInReal) {
  auto tm = load();
  if (!tm) GTEST_SKIP() << "../shared/maps/Infsaal3 is absent";
  const char* name = "StochasticContinousFTGAgent_0.4_0_0.8_0.03_0.1_5.0_0.3_0.5";
  auto agent = make(name, *tm);
  const Summary s = summarize(run_episodes(world_cfg("sim"), tm, *agent, requests(20, 7)), tm->track);
  const Summary r = summarize(run_episodes(world_cfg("real"), tm, *agent, requests(20, 7)), tm->track);
  print(name, "sim", s);
  print(name, "real", r);
  const bool differs = r.terminated != s.terminated || std::abs(r.progress - s.progress) > 0.15 * s.progress ||
                       std::abs(r.lat_rms - s.lat_rms) > 0.2 * s.lat_rms;
  EXPECT_TRUE(differs);
}

// ---- bundled track maps/lab_circuit: laps in sim, the sim-to-real gap ---------------------------

const std::shared_ptr<const map::TrackMap>& bundled() {
  static const auto tm =
      std::make_shared<const map::TrackMap>(map::load_track_map(test::source_path("maps/lab_circuit/lab_circuit.yaml")));
  return tm;
}

void print(const char* what, const char* world, const RolloutSummary& s) {
  std::printf("[figures] lab_circuit %-44s %-4s episodes %d terminated %d  length %.1f  sign-changes/s %.2f  "
              "steer-rate-RMS %.2f rad/s  lat-RMS %.3f m  speed %.2f m/s  progress %.1f m  pose-RMS %.3f m\n",
              what, world, s.episodes, s.terminated, s.mean_length, s.steer_sign_changes_per_s, s.steer_rate_rms,
              s.lateral_error_rms_m, s.mean_true_speed, s.progress_m, s.pose_error_rms_m);
}

// The same agent, episodes and seeds in `sim` and `real`, summarised against `ref` and printed.
struct SimReal {
  RolloutSummary sim, real;
};
SimReal sim_and_real(const char* name, int episodes, std::uint64_t seed, const map::Track& ref) {
  const auto& tm = bundled();
  auto agent = make(name, *tm);
  const auto req = round_robin_requests(episodes, seed);
  SimReal out{summarize_episodes(run_episodes(world_cfg("sim"), tm, *agent, req), ref),
              summarize_episodes(run_episodes(world_cfg("real"), tm, *agent, req), ref)};
  print(name, "sim", out.sim);
  print(name, "real", out.real);
  return out;
}

TEST(BundledTrack, ModerateAgentsLapInSimWithoutTerminating) {
  // docs/worlds.md: 20 episodes each terminate 0 times; a few here keep the test short.
  const auto& tm = bundled();
  for (const char* name : {"pure_pursuit2_0.7_0.9_raceline8_0.3_0.5", "StochasticContinousFTGAgent_0.7_5_0.4_0.03_0.1_5.0_0.3_0.5",
                           "StochasticContinousFTGAgent_1.0_1_0.2_0.03_0.1_5.0_0.3_0.5"}) {
    auto agent = make(name, *tm);
    const RolloutSummary s =
        summarize_episodes(run_episodes(world_cfg("sim"), tm, *agent, round_robin_requests(5, 5)), tm->track);
    print(name, "sim", s);
    EXPECT_EQ(s.terminated, 0) << name;
    EXPECT_GT(s.progress_m, tm->track.length()) << name;  // a lap or more in 12.5 s
  }
}

TEST(BundledTrack, HalfMetreLookaheadPurePursuitOscillatesMoreInReal) {
  const auto& tm = bundled();
  const char* name = "pure_pursuit2_0.5_0.5_raceline3_0.3_0.5";
  auto agent = make(name, *tm);
  const map::Raceline& line = tm->raceline("raceline3");
  const map::Track ref = map::Track::from_points(line.x, line.y);
  const auto req = round_robin_requests(20, 6);
  const RolloutSummary s = summarize_episodes(run_episodes(world_cfg("sim"), tm, *agent, req), ref);
  const RolloutSummary r = summarize_episodes(run_episodes(world_cfg("real"), tm, *agent, req), ref);
  print(name, "sim", s);
  print(name, "real", r);
  // With the understeering front (issue 20: softer front cornering stiffness, lower front grip)
  // the 0.5 m lookahead swings less often than on the earlier emulated car (sign changes about
  // equal, were 1.5x): the steering-rate RMS, the lateral error and the crashes still grow.
  EXPECT_GT(r.steer_rate_rms, 1.1 * s.steer_rate_rms);
  EXPECT_GT(r.lateral_error_rms_m, 1.5 * s.lateral_error_rms_m);
  EXPECT_GT(r.terminated, s.terminated);
}

// Thesis §5.2.1, Fig. 5.5/5.6, issue: the two mechanisms behind the Simulation baseline's poor
// ranking, on small episode counts. Fast FTG cuts the first corner at speed and hits the inside
// in sim; the real car's front axle saturates first (understeer), it drifts to the outside of
// the curve, where the Eq. 3.6 speed rule slows it, and it survives far longer.
TEST(BundledTrack, FastFtgSurvivesLongerInReal) {
  // An evaluation agent of the thesis's fast-FTG group.
  const auto [s, r] = sim_and_real("StochasticContinousFTGAgent_0.5_2_0.7_0.03_0.1_5.0_0.3_0.5", 6, 11, bundled()->track);
  EXPECT_EQ(s.terminated, 6);  // every sim episode ends at the first corner
  EXPECT_LT(s.mean_length, 60.0);
  EXPECT_LE(r.terminated, 3);
  EXPECT_GT(r.mean_length, 3.0 * s.mean_length);
  EXPECT_GT(r.progress_m, 5.0 * s.progress_m);
}

// Short-lookahead PP (0.3 m): clean in sim, oscillating and crashing on the real car (latency,
// lags, dead band), so Simulation overestimates it.
TEST(BundledTrack, ShortLookaheadPurePursuitCrashesMoreInReal) {
  // An evaluation agent of the thesis's short-lookahead PP group.
  const auto [s, r] = sim_and_real("pure_pursuit2_0.4_0.3_raceline4_0.3_0.5", 10, 1, bundled()->track);
  EXPECT_EQ(s.terminated, 0);
  EXPECT_GE(r.terminated, 5);  // 8 of 10 measured; 35 of 50 in the seed-0 dataset
  EXPECT_LT(r.mean_length, 0.7 * s.mean_length);
}

TEST(BundledTrack, VeryFastFtgBehavesDifferentlyInReal) {
  const auto [s, r] = sim_and_real("StochasticContinousFTGAgent_0.4_0_0.8_0.03_0.1_5.0_0.3_0.5", 20, 7, bundled()->track);
  // Latency and actuator lags: the real car reacts later (longer episodes, more steering effort).
  EXPECT_GT(r.mean_length, 1.1 * s.mean_length);
  EXPECT_GT(r.steer_rate_rms, 1.2 * s.steer_rate_rms);
}

}  // namespace
}  // namespace f1ope::data
