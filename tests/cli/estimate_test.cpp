// End-to-end tests of `f1ope_cli estimate` on small synthetic datasets written to HDF5: two FTG
// behaviour agents whose actions are sampled from their own stochastic policies, and an FTG target
// agent in the evaluation file. Expected values are computed here by a naive direct formula
// (plain exp of summed log-prob differences, start groups by brute-force distance checks).
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "data/synthetic_dataset.hpp"
#include "f1ope/agents/agent_spec.hpp"
#include "f1ope/agents/stochastic_agent.hpp"
#include "f1ope/data/dataset.hpp"
#include "f1ope/data/hdf5_io.hpp"
#include "support/test_util.hpp"

namespace {

using namespace f1ope;
namespace fs = std::filesystem;

const std::string kBehaviourA = "StochasticContinousFTGAgent_0.5_2_0.7_0.03_0.1_5.0_0.3_0.5";
const std::string kBehaviourB = "StochasticContinousFTGAgent_0.8_4_0.4_0.03_0.1_5.0_0.3_0.5";
const std::string kTarget = "StochasticContinousFTGAgent_0.6_2_0.6_0.03_0.1_5.0_0.3_0.5";

/// Episode of `len` steps by `agent_name` starting at (x0, y0); actions and behaviour log-probs
/// sampled from the agent itself.
data::EpisodeLog episode(Rng& rng, const std::string& agent_name, int len, double x0, double y0, bool crash) {
  data::EpisodeLog ep = test::random_episode(rng, len, agent_name,
                                             crash ? data::EpisodeEnd::kCollision : data::EpisodeEnd::kTruncated, 0);
  ep.obs.x(0) = x0;
  ep.obs.y(0) = y0;
  const auto agent = agents::make_agent(agents::resolve_agent_spec(agent_name));
  agents::LogProbsX lp;
  agent->sample(ep.obs, rng, &ep.delta_actions, &lp);
  ep.log_prob = lp;
  return ep;
}

struct Fixture {
  fs::path dir, train, eval;
  data::Dataset train_ds;
  std::vector<Eigen::Vector2d> eval_starts;
};

const Fixture& fixture() {
  static const Fixture f = [] {
    Fixture x;
    x.dir = test::temp_dir("estimate_cli");
    x.train = x.dir / "train.h5";
    x.eval = x.dir / "eval.h5";
    Rng rng(123);
    std::vector<data::EpisodeLog> eps;
    // Two start areas: near (0, 0) and near (10, 0); 6 + 6 trajectories each, lengths 3..9.
    for (int k = 0; k < 24; ++k) {
      const bool far = k >= 12;
      const std::string& who = (k % 2 == 0) ? kBehaviourA : kBehaviourB;
      eps.push_back(episode(rng, who, 3 + k % 7, (far ? 10.0 : 0.0) + rng.uniform(-0.4, 0.4), rng.uniform(-0.4, 0.4),
                            k % 3 == 0));
    }
    std::vector<data::AgentRecord> agents = {{kBehaviourA, "FTG", "{}", data::AgentRole::kTrain},
                                             {kBehaviourB, "FTG", "{}", data::AgentRole::kTrain}};
    data::DatasetMetadata meta;
    meta.split = "train";
    x.train_ds = data::Dataset::from_episodes(eps, agents, meta);
    for (Eigen::Index i = 0; i < x.train_ds.num_rows(); ++i) x.train_ds.rewards.progress(i) = rng.uniform(0.0, 2.0);
    data::write_dataset(x.train, x.train_ds);
    // Evaluation: the target with 3 trajectories, two near (0, 0), one near (10, 0).
    std::vector<data::EpisodeLog> ev;
    const double sx[3] = {0.1, -0.2, 10.2}, sy[3] = {0.0, 0.3, -0.1};
    for (int k = 0; k < 3; ++k) {
      ev.push_back(episode(rng, kTarget, 5, sx[k], sy[k], false));
      x.eval_starts.emplace_back(sx[k], sy[k]);
    }
    meta.split = "eval";
    data::Dataset eval_ds =
        data::Dataset::from_episodes(ev, {{kTarget, "FTG", "{}", data::AgentRole::kEval}}, meta);
    data::write_dataset(x.eval, eval_ds);
    return x;
  }();
  return f;
}

/// Naive WIS / IS per eval start, averaged (§4.3.6).
double naive_estimate(const Fixture& f, bool weighted, double gamma, double radius = 1.0) {
  const auto target = agents::make_agent(agents::resolve_agent_spec(kTarget));
  const data::Dataset& d = f.train_ds;
  double total = 0;
  for (const auto& e : f.eval_starts) {
    double num = 0, den = 0;
    int n = 0;
    for (Eigen::Index i = 0; i < d.num_trajectories(); ++i) {
      const auto& tr = d.trajectories[static_cast<std::size_t>(i)];
      const double dx = d.obs.x(tr.start) - e.x(), dy = d.obs.y(tr.start) - e.y();
      if (std::sqrt(dx * dx + dy * dy) >= radius) continue;
      const sim::ObservationBatch obs = d.trajectory(i).observations();
      agents::LogProbsX lp;
      target->log_prob(obs, d.actions.middleRows(tr.start, tr.length), &lp);
      double log_w = 0, ret = 0;
      for (Eigen::Index t = 0; t < tr.length; ++t) {
        log_w += lp(t, 0) + lp(t, 1) - d.log_probs(tr.start + t, 0) - d.log_probs(tr.start + t, 1);
        ret += std::pow(gamma, static_cast<double>(t)) * d.rewards.progress(tr.start + t);
      }
      num += std::exp(log_w) * ret;
      den += std::exp(log_w);
      ++n;
    }
    total += weighted ? num / den : num / n;
  }
  return total / f.eval_starts.size();
}

nlohmann::json read_json(const fs::path& p) {
  std::ifstream in(p);
  return nlohmann::json::parse(in);
}

std::string base_args(const Fixture& f) {
  return "estimate --data " + f.train.string() + " --eval " + f.eval.string() + " --reward progress";
}

TEST(CliEstimate, WisAndIsMatchNaiveComputation) {
  const Fixture& f = fixture();
  for (const char* m : {"wis", "is"}) {
    const fs::path out = f.dir / (std::string(m) + ".json");
    const auto r = test::run_cli(base_args(f) + " --method " + m + " --target " + kTarget + " --gamma 0.9 --out " +
                                 out.string());
    ASSERT_EQ(r.exit_code, 0) << r.err;
    const auto j = read_json(out);
    EXPECT_EQ(j["method"], m);
    EXPECT_EQ(j["reward"], "progress");
    const auto& a = j["agents"][kTarget];
    EXPECT_EQ(a["n_starts"], 3);
    EXPECT_EQ(a["status"], "ok");
    const double want = naive_estimate(f, std::string(m) == "wis", 0.9);
    EXPECT_NEAR(a["mean"].get<double>(), want, 1e-9 * std::max(1.0, std::abs(want))) << m;
  }
}

TEST(CliEstimate, AllMethodsRunWithBootstrapDiagnosticsAndWeights) {
  const Fixture& f = fixture();
  for (const char* m : {"is", "pdis", "wis", "phwis", "hphwis", "pdwis-c", "pdwis-mean", "pdwis-zero", "tpdwis"}) {
    const fs::path out = f.dir / (std::string("b_") + m + ".json");
    const fs::path diag = f.dir / (std::string("d_") + m + ".csv");
    const fs::path w = f.dir / (std::string("w_") + m + ".csv");
    const auto r = test::run_cli(base_args(f) + " --method " + m + " --all-eval --bootstrap 50 --seed 3 --out " +
                                 out.string() + " --diagnostics " + diag.string() + " --dump-weights " + w.string());
    ASSERT_EQ(r.exit_code, 0) << m << ": " << r.err;
    const auto a = read_json(out)["agents"][kTarget];
    ASSERT_TRUE(a["mean"].is_number()) << m;
    EXPECT_LE(a["ci_low"].get<double>(), a["ci_high"].get<double>()) << m;
    EXPECT_GE(a["std"].get<double>(), 0.0);
    // Diagnostics: header + one row per (eval start, step <= max T of its group).
    std::ifstream dd(diag);
    std::string line;
    std::getline(dd, line);
    EXPECT_EQ(line, "agent,start,group_size,t,n_alive,ess_alive,ess_constant,alive_mass,hazard,survival");
    int rows = 0;
    while (std::getline(dd, line)) ++rows;
    EXPECT_GE(rows, 3 * 3);  // every group holds a length >= 3 trajectory
    // Weights: one row per training trajectory.
    std::ifstream ww(w);
    std::getline(ww, line);
    EXPECT_EQ(line.rfind("agent,trajectory,behaviour_agent,termination_index,c0,c1", 0), 0u);
    rows = 0;
    while (std::getline(ww, line)) ++rows;
    EXPECT_EQ(rows, 24);
  }
  // Same seed -> identical file; the bootstrap is deterministic.
  const fs::path o1 = f.dir / "s1.json", o2 = f.dir / "s2.json";
  ASSERT_EQ(test::run_cli(base_args(f) + " --method tpdwis --all-eval --bootstrap 40 --seed 9 --out " + o1.string()).exit_code, 0);
  ASSERT_EQ(test::run_cli(base_args(f) + " --method tpdwis --all-eval --bootstrap 40 --seed 9 --out " + o2.string()).exit_code, 0);
  EXPECT_EQ(read_json(o1), read_json(o2));
}

TEST(CliEstimate, DumpWeightsHoldsCumulativeLogRatios) {
  const Fixture& f = fixture();
  const fs::path w = f.dir / "weights.csv";
  ASSERT_EQ(test::run_cli(base_args(f) + " --method wis --target " + kTarget + " --dump-weights " + w.string()).exit_code,
            0);
  std::ifstream in(w);
  std::string line;
  std::getline(in, line);
  std::getline(in, line);  // trajectory 0
  std::stringstream ss(line);
  std::string cell;
  std::vector<std::string> cells;
  while (std::getline(ss, cell, ',')) cells.push_back(cell);
  const auto& tr = f.train_ds.trajectories[0];
  ASSERT_GE(cells.size(), 4u + static_cast<std::size_t>(tr.length));
  EXPECT_EQ(cells[2], kBehaviourA);
  EXPECT_EQ(std::stoi(cells[3]), tr.length - 1);
  const auto target = agents::make_agent(agents::resolve_agent_spec(kTarget));
  agents::LogProbsX lp;
  target->log_prob(f.train_ds.trajectory(0).observations(), f.train_ds.actions.middleRows(tr.start, tr.length), &lp);
  double c = 0;
  for (Eigen::Index t = 0; t < tr.length; ++t) {
    c += lp(t, 0) + lp(t, 1) - f.train_ds.log_probs(t, 0) - f.train_ds.log_probs(t, 1);
    EXPECT_NEAR(std::stod(cells[4 + static_cast<std::size_t>(t)]), c, 1e-9);
  }
}

TEST(CliEstimate, CsvOutputAndLogProbClip) {
  const Fixture& f = fixture();
  const fs::path out = f.dir / "est.csv";
  const auto r = test::run_cli(base_args(f) + " --method tpdwis --target " + kTarget +
                               " --logprob-clip=-7,2 --variant thesis-code --out " + out.string());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  std::ifstream in(out);
  std::string line;
  std::getline(in, line);
  EXPECT_EQ(line, "agent,mean,std,ci_low,ci_high,n_starts,n_excluded,status");
  std::getline(in, line);
  EXPECT_EQ(line.rfind(kTarget + ",", 0), 0u);
}

TEST(CliEstimate, BadInputsFailWithIds) {
  const Fixture& f = fixture();
  auto r = test::run_cli(base_args(f) + " --method tpdwiss --all-eval");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("[f1ope.eval.E1502] method 'tpdwiss' is not registered (did you mean 'tpdwis'?)"),
            std::string::npos)
      << r.err;
  r = test::run_cli(base_args(f) + " --method wis");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("[f1ope.cli.E502]"), std::string::npos) << r.err;
  r = test::run_cli(base_args(f) + " --method wis --target nobody");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("[f1ope.cli.E506] --target 'nobody'"), std::string::npos) << r.err;
  r = test::run_cli(base_args(f) + " --method wis --all-eval --radius 0.01");
  EXPECT_EQ(r.exit_code, 4);
  EXPECT_NE(r.err.find("[f1ope.ope.E020] evaluation start 0"), std::string::npos) << r.err;
  r = test::run_cli(base_args(f) + " --method wis --all-eval --radius 0.01 --group-fallback nearest");
  EXPECT_EQ(r.exit_code, 0) << r.err;
  r = test::run_cli(base_args(f) + " --method wis --all-eval --variant code");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("[f1ope.ope.E011]"), std::string::npos) << r.err;
  r = test::run_cli(base_args(f) + " --method wis --all-eval --logprob-clip 2");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("[f1ope.eval.E1506] setting 'logprob_clip'"), std::string::npos) << r.err;
  r = test::run_cli(base_args(f) + " --method wis --all-eval --set novalue");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("[f1ope.eval.E1500] --set 'novalue'"), std::string::npos) << r.err;
  r = test::run_cli(base_args(f) + " --method wis --all-eval --set fqe_stpes=3");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("did you mean 'fqe_steps'"), std::string::npos) << r.err;
  r = test::run_cli("estimate --data " + f.train.string() + " --eval " + f.eval.string() +
                    " --reward speed --method wis --all-eval");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("[f1ope.data.E401]"), std::string::npos) << r.err;
  // IS methods need the training dataset (start groups, target log-probs).
  r = test::run_cli("estimate --eval " + f.eval.string() + " --reward progress --method tpdwis --all-eval");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("[f1ope.cli.E511] --method tpdwis needs --data"), std::string::npos) << r.err;
}

TEST(CliEstimateBadInput, MixedTrainEvalSetIsRefused) {
  // An interrupted rebuild: a train.h5 of another collection (seed 1) beside this eval.h5.
  const Fixture& f = fixture();
  data::Dataset other = f.train_ds;
  other.meta.seed = 1;
  other.meta.collection_id.clear();  // write_dataset derives it from the metadata
  const fs::path train1 = f.dir / "train_seed1.h5";
  data::write_dataset(train1, other);
  const auto r = test::run_cli("estimate --data " + train1.string() + " --eval " + f.eval.string() +
                               " --reward progress --method tpdwis --all-eval --out " + (f.dir / "mixed.json").string());
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("[f1ope.data.E1702]"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("collection ids differ"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(f.dir / "mixed.json"));
}

}  // namespace
