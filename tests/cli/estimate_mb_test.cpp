// End-to-end tests of `f1ope_cli estimate --method mb|simulation` (cmd_estimate_mb.cpp): a tiny
// dataset built by `dataset build --scale 0.02` in the sim world on the lab circuit, a 30-step
// ADM model from `train-dynamics`, then estimates of every eval agent. Expected values: the
// library called directly with the documented seed rule (derive_seed(seed, agent index, 0)), the
// closed-form bound of the discounted lifetime return, and the eval file's trajectory counts.
#include <gtest/gtest.h>

#include <cstdlib>

#include <algorithm>
#include <cmath>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include "f1ope/agents/agent_spec.hpp"
#include "f1ope/agents/stochastic_agent.hpp"
#include "f1ope/core/atomic_file.hpp"
#include "f1ope/core/rng.hpp"
#include "f1ope/data/dataset.hpp"
#include "f1ope/data/hdf5_io.hpp"
#include "f1ope/eval/metrics.hpp"
#include "f1ope/map/track_map.hpp"
#include "f1ope/ope/mb/dynamics_model.hpp"
#include "f1ope/ope/mb/rollout.hpp"
#include "support/test_util.hpp"

namespace {

using namespace f1ope;
namespace fs = std::filesystem;

struct Fixture {
  fs::path dir, map_yaml, model;
  bool ok = false;
  std::string error;
};

/// Dataset + model, built once for all tests of this file.
const Fixture& fixture() {
  static const Fixture f = [] {
    Fixture x;
    x.dir = test::temp_dir("cli_estimate_mb");
    x.map_yaml = test::source_path("maps/lab_circuit/lab_circuit.yaml");
    const fs::path world = test::source_path("worlds/sim.yaml");
    auto r = test::run_cli("dataset build --quiet --world " + world.string() + " --map " + x.map_yaml.string() +
                           " --seed 5 --scale 0.02 --out " + (x.dir / "ds").string());
    if (r.exit_code != 0) {
      x.error = "dataset build: " + r.err;
      return x;
    }
    x.model = x.dir / "adm.bin";
    r = test::run_cli("train-dynamics --model adm --data " + (x.dir / "ds" / "train.h5").string() + " --out " +
                      x.model.string() + " --steps 30 --batch 64 --hidden 32,32 --seed 1 --quiet");
    if (r.exit_code != 0) {
      x.error = "train-dynamics: " + r.err;
      return x;
    }
    x.ok = true;
    return x;
  }();
  return f;
}

std::string base(const std::string& method) {
  const Fixture& f = fixture();
  return "estimate --method " + method + " --data " + (f.dir / "ds" / "train.h5").string() + " --eval " +
         (f.dir / "ds" / "eval.h5").string() + " --all-eval --reward lifetime --map " + f.map_yaml.string();
}

// Largest discounted lifetime return: r_t = 1 for t < T <= 249 -> sum_{t=0}^{248} gamma^t.
double lifetime_bound(double gamma) {
  double s = 0.0;
  for (int t = 0; t < 249; ++t) s += std::pow(gamma, t);
  return s;
}

void expect_all_eval_finite(const eval::EstimatesFile& f, const data::Dataset& eval) {
  const auto names = eval.agent_names(data::AgentRole::kEval);
  ASSERT_EQ(f.agents.size(), names.size());
  const double bound = lifetime_bound(0.99);
  for (std::size_t k = 0; k < names.size(); ++k) {
    const auto& e = f.agents[k];
    EXPECT_EQ(e.agent, names[k]);
    EXPECT_TRUE(std::isfinite(e.mean)) << e.agent;
    EXPECT_GE(e.mean, 0.0) << e.agent;
    EXPECT_LE(e.mean, bound + 1e-9) << e.agent;
    EXPECT_TRUE(std::isfinite(e.std)) << e.agent;
    EXPECT_EQ(e.n_starts, static_cast<int>(eval.agent_trajectories(e.agent).size())) << e.agent;
    EXPECT_EQ(e.status, "ok");
  }
}

}  // namespace

TEST(CliEstimateMb, ModelBasedEstimatesEveryEvalAgentDeterministically) {
  const Fixture& f = fixture();
  ASSERT_TRUE(f.ok) << f.error;
  const data::Dataset eval = data::read_dataset(f.dir / "ds" / "eval.h5");
  const fs::path a = f.dir / "mb_a.json", b = f.dir / "mb_b.json", c = f.dir / "mb_c.json";
  auto r = test::run_cli(base("mb") + " --model " + f.model.string() + " --seed 3 --out " + a.string());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const eval::EstimatesFile fa = eval::read_estimates(a);
  EXPECT_EQ(fa.method, "mb");
  expect_all_eval_finite(fa, eval);

  // Same seed, one OpenMP thread -> byte-identical file; another seed -> some value changes.
  setenv("OMP_NUM_THREADS", "1", 1);  // the child runs single-threaded
  r = test::run_cli(base("mb") + " --model " + f.model.string() + " --seed 3 --out " + b.string());
  unsetenv("OMP_NUM_THREADS");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(read_file(a), read_file(b));
  r = test::run_cli(base("mb") + " --model " + f.model.string() + " --seed 4 --out " + c.string());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const eval::EstimatesFile fc = eval::read_estimates(c);
  ASSERT_EQ(fc.agents.size(), fa.agents.size());
  bool differs = false;
  for (std::size_t k = 0; k < fa.agents.size(); ++k) differs |= fa.agents[k].mean != fc.agents[k].mean;
  EXPECT_TRUE(differs);

  // One selected target gives the same value as in --all-eval (seed from its agent index), and
  // equals the library's estimate with that seed. The form: no --data (mb reads only --eval).
  const std::string name = fa.agents.back().agent;
  const fs::path one = f.dir / "mb_one.json";
  r = test::run_cli("estimate --method mb --eval " +
                    (f.dir / "ds" / "eval.h5").string() + " --target " + name + " --reward lifetime --map " +
                    f.map_yaml.string() + " --model " + f.model.string() + " --seed 3 --out " + one.string());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const eval::EstimatesFile f1 = eval::read_estimates(one);
  ASSERT_EQ(f1.agents.size(), 1u);
  EXPECT_EQ(f1.agents[0].mean, fa.agents.back().mean);

  const auto track = std::make_shared<const map::TrackMap>(map::load_track_map(f.map_yaml));
  const auto agent = agents::make_agent(agents::resolve_agent_spec(name),
                                        [&](const std::string& n) -> const map::Raceline& { return track->raceline(n); });
  const ope::mb::DynamicsModel model = ope::mb::DynamicsModel::load(f.model);
  ope::mb::RolloutOptions opt;
  opt.seed = derive_seed(3, static_cast<std::uint64_t>(eval.agent_index(name)), 0);
  const auto est = ope::mb::estimate_model_based(model, *agent, eval, *track, opt);
  EXPECT_DOUBLE_EQ(f1.agents[0].mean, est.result.mean(data::Reward::kLifetime));
  EXPECT_DOUBLE_EQ(f1.agents[0].std, est.result.stddev(data::Reward::kLifetime));
}

TEST(CliEstimateMb, SimulationBaselineGivesFiniteValuesAndBootstrapCi) {
  const Fixture& f = fixture();
  ASSERT_TRUE(f.ok) << f.error;
  const data::Dataset eval = data::read_dataset(f.dir / "ds" / "eval.h5");
  const fs::path a = f.dir / "sim_a.json", b = f.dir / "sim_b.json";
  auto r = test::run_cli(base("simulation") + " --seed 2 --bootstrap 40 --out " + a.string());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const eval::EstimatesFile fa = eval::read_estimates(a);
  EXPECT_EQ(fa.method, "simulation");
  expect_all_eval_finite(fa, eval);
  for (const auto& e : fa.agents) {
    ASSERT_TRUE(e.ci_low && e.ci_high) << e.agent;
    EXPECT_LE(*e.ci_low, *e.ci_high);
    // A resampled mean lies within [min, max] of the rollout returns; with one start it is it.
    if (e.n_starts == 1) {
      EXPECT_EQ(*e.ci_low, e.mean);
      EXPECT_EQ(*e.ci_high, e.mean);
      EXPECT_EQ(e.std, 0.0);
    }
  }
  // worlds/sim.yaml holds the built-in defaults: same numbers with it as the simulator's world.
  r = test::run_cli(base("simulation") + " --seed 2 --bootstrap 40 --set sim_world=" +
                    test::source_path("worlds/sim.yaml").string() + " --out " + b.string());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(read_file(a), read_file(b));
}

TEST(CliEstimateMb, NoStartGroupsNeededAndBootstrapMatchesANaiveLoop) {
  const Fixture& f = fixture();
  ASSERT_TRUE(f.ok) << f.error;
  const data::Dataset eval = data::read_dataset(f.dir / "ds" / "eval.h5");
  // Fewer than 1000 training trajectories start within 1 mm of an eval start, no fallback: the
  // IS start grouping fails (ope.E020), model-based and simulation estimates do not need it.
  const std::string no_groups = " --radius 0.001 --min-group 1000 --group-fallback error";
  auto r = test::run_cli(base("tpdwis") + no_groups);
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.err.find("ope.E020"), std::string::npos) << r.err;
  for (const std::string method : {"mb", "simulation"}) {
    const std::string model = method == "mb" ? " --model " + f.model.string() : "";
    const fs::path a = f.dir / (method + "_nogroups.json"), b = f.dir / (method + "_groups.json");
    r = test::run_cli(base(method) + model + no_groups + " --seed 3 --out " + a.string());
    ASSERT_EQ(r.exit_code, 0) << method << ": " << r.err;
    r = test::run_cli(base(method) + model + " --seed 3 --out " + b.string());
    ASSERT_EQ(r.exit_code, 0) << method << ": " << r.err;
    EXPECT_EQ(read_file(a), read_file(b)) << method;
    expect_all_eval_finite(eval::read_estimates(a), eval);
  }
  // Bootstrap of the mean over rollouts: resample b draws n rollouts with replacement from
  // Rng(derive_seed(derive_seed(derive_seed(seed, j, 1), b), 0)), percentile CI (type 7).
  const std::string name = eval.agent_names(data::AgentRole::kEval).front();
  const int j = eval.agent_index(name);
  const fs::path one = f.dir / "mb_boot.json";
  r = test::run_cli("estimate --method mb --data " + (f.dir / "ds" / "train.h5").string() + " --eval " +
                    (f.dir / "ds" / "eval.h5").string() + " --target " + name + " --reward lifetime --map " +
                    f.map_yaml.string() + " --model " + f.model.string() + " --seed 3 --bootstrap 30 --level 0.8" +
                    no_groups + " --out " + one.string());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const eval::EstimatesFile fb = eval::read_estimates(one);
  ASSERT_EQ(fb.agents.size(), 1u);
  const auto track = std::make_shared<const map::TrackMap>(map::load_track_map(f.map_yaml));
  const auto agent = agents::make_agent(agents::resolve_agent_spec(name),
                                        [&](const std::string& n) -> const map::Raceline& { return track->raceline(n); });
  ope::mb::RolloutOptions opt;
  opt.seed = derive_seed(3, static_cast<std::uint64_t>(j), 0);
  const auto est =
      ope::mb::estimate_model_based(ope::mb::DynamicsModel::load(f.model), *agent, eval, *track, opt);
  Eigen::Index col = -1;
  for (std::size_t c = 0; c < data::kAllRewards.size(); ++c)
    if (data::kAllRewards[c] == data::Reward::kLifetime) col = static_cast<Eigen::Index>(c);
  const Eigen::VectorXd g = est.result.returns.col(col);
  std::vector<double> means;
  for (std::uint64_t b = 0; b < 30; ++b) {
    Rng rng(derive_seed(derive_seed(derive_seed(3, static_cast<std::uint64_t>(j), 1), b), 0));
    double s = 0.0;
    for (Eigen::Index i = 0; i < g.size(); ++i) s += g(static_cast<Eigen::Index>(rng.uniform_index(g.size())));
    means.push_back(s / static_cast<double>(g.size()));
  }
  std::sort(means.begin(), means.end());
  const auto pct = [&](double q) {
    const double h = q * 29.0;
    const std::size_t lo = static_cast<std::size_t>(h), hi = std::min<std::size_t>(lo + 1, 29);
    return means[lo] + (h - static_cast<double>(lo)) * (means[hi] - means[lo]);
  };
  ASSERT_TRUE(fb.agents[0].ci_low && fb.agents[0].ci_high);
  EXPECT_NEAR(*fb.agents[0].ci_low, pct(0.1), 1e-9);
  EXPECT_NEAR(*fb.agents[0].ci_high, pct(0.9), 1e-9);
  EXPECT_DOUBLE_EQ(fb.agents[0].std, est.result.stddev(data::Reward::kLifetime));  // std over rollouts
}

TEST(CliEstimateMb, BadInput) {
  const Fixture& f = fixture();
  ASSERT_TRUE(f.ok) << f.error;
  const fs::path missing = f.dir / "no_such_model.bin";
  auto r = test::run_cli(base("mb") + " --model " + missing.string());
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.err.find(missing.string()), std::string::npos) << r.err;
  // Not a model file.
  r = test::run_cli(base("mb") + " --model " + (f.dir / "ds" / "eval.h5").string());
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.err.find("eval.h5"), std::string::npos) << r.err;
  r = test::run_cli(base("mb"));
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("eval.E1505"), std::string::npos) << r.err;
  r = test::run_cli(base("mb") + " --model " + f.model.string() + " --set rollout_horizons=5");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("did you mean 'rollout_horizon'"), std::string::npos) << r.err;
  r = test::run_cli(base("mb") + " --model " + f.model.string() + " --set rollout_horizon=abc");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("eval.E1504"), std::string::npos) << r.err;
  r = test::run_cli(base("mb") + " --model " + f.model.string() + " --set rollout_horizon=0");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("eval.E1504"), std::string::npos) << r.err;
  // A model of another kind than the method's.
  r = test::run_cli(base("adm5") + " --model " + f.model.string());
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("eval.E1508"), std::string::npos) << r.err;
  const fs::path bad_world = f.dir / "no_world.yaml";
  r = test::run_cli(base("simulation") + " --set sim_world=" + bad_world.string());
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.err.find(bad_world.string()), std::string::npos) << r.err;
}

TEST(CliEstimateMb, RolloutModelWritesPredictedVsRecordedPaths) {
  const Fixture& f = fixture();
  ASSERT_TRUE(f.ok) << f.error;
  const data::Dataset eval = data::read_dataset(f.dir / "ds" / "eval.h5");
  const std::string name = eval.agent_names(data::AgentRole::kEval).front();
  const std::string base = "rollout --model " + f.model.string() + " --eval " + (f.dir / "ds" / "eval.h5").string() +
                           " --map " + f.map_yaml.string() + " --agent " + name + " --seed 7";
  const fs::path csv = f.dir / "paths.csv", csv2 = f.dir / "paths2.csv", png = f.dir / "paths.png";
  auto r = test::run_cli(base + " --out " + csv.string() + " --png " + png.string());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_TRUE(fs::exists(png));
  EXPECT_GT(fs::file_size(png), 1000u);
  EXPECT_NE(r.out.find("position error"), std::string::npos) << r.out;
  r = test::run_cli(base + " --out " + csv2.string());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(read_file(csv), read_file(csv2));  // deterministic for a fixed seed

  // The recorded columns are the eval trajectory; t = 0 of the prediction is the recorded start.
  const std::vector<Eigen::Index> traj = eval.agent_trajectories(name);
  std::istringstream in(read_file(csv));
  std::string line;
  std::getline(in, line);
  EXPECT_EQ(line, "start,trajectory,t,pred_x,pred_y,rec_x,rec_y");
  std::size_t rows = 0, recorded = 0;
  while (std::getline(in, line)) {
    std::vector<std::string> c;
    std::stringstream ls(line);
    std::string cell;
    while (std::getline(ls, cell, ',')) c.push_back(cell);
    while (c.size() < 7) c.emplace_back();
    ++rows;
    const auto s = static_cast<std::size_t>(std::stoi(c[0]));
    ASSERT_LT(s, traj.size());
    EXPECT_EQ(std::stol(c[1]), traj[s]);
    const Eigen::Index t = std::stol(c[2]);
    const auto& info = eval.trajectories[static_cast<std::size_t>(traj[s])];
    if (t < info.length) {
      ++recorded;
      EXPECT_NEAR(std::stod(c[5]), eval.obs.x(info.start + t), 1e-6);
      EXPECT_NEAR(std::stod(c[6]), eval.obs.y(info.start + t), 1e-6);
    } else {
      EXPECT_TRUE(c[5].empty());
    }
    if (t == 0) {
      EXPECT_NEAR(std::stod(c[3]), eval.obs.x(info.start), 1e-4);  // float state
      EXPECT_NEAR(std::stod(c[4]), eval.obs.y(info.start), 1e-4);
    }
  }
  std::size_t total_recorded = 0;
  for (Eigen::Index i : traj) total_recorded += static_cast<std::size_t>(eval.trajectories[static_cast<std::size_t>(i)].length);
  EXPECT_EQ(recorded, total_recorded);
  EXPECT_GE(rows, total_recorded);

  r = test::run_cli("rollout --model " + f.model.string() + " --agent " + name);
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("cli.E211"), std::string::npos) << r.err;
  r = test::run_cli(base + " --start 3");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("cli.E210"), std::string::npos) << r.err;

  // --world: the rollouts use its lidar and Eq. 3.5 cone. sim.yaml holds the defaults (same
  // paths); a 1.5 m threshold ends every rollout no later and changes the file.
  const fs::path csv_sim = f.dir / "paths_sim.csv", csv_wide = f.dir / "paths_wide.csv";
  const fs::path sim_yaml = test::source_path("worlds/sim.yaml"), wide_yaml = f.dir / "wide_cone.yaml";
  r = test::run_cli(base + " --world " + sim_yaml.string() + " --out " + csv_sim.string());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(read_file(csv_sim), read_file(csv));
  std::string yaml = read_file(sim_yaml);
  const std::size_t at = yaml.find("threshold_m: 0.3");
  ASSERT_NE(at, std::string::npos);
  yaml.replace(at, 16, "threshold_m: 1.5");
  write_file_atomically(wide_yaml, yaml);
  r = test::run_cli(base + " --world " + wide_yaml.string() + " --out " + csv_wide.string());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const std::string wide = read_file(csv_wide);
  EXPECT_NE(wide, read_file(csv));
  EXPECT_LE(std::count(wide.begin(), wide.end(), '\n'), static_cast<std::ptrdiff_t>(rows + 1));
  r = test::run_cli("rollout --agent " + name + " --map " + f.map_yaml.string());
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("cli.E202"), std::string::npos) << r.err;
}
