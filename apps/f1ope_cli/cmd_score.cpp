// `f1ope_cli score`: SRC, Regret@1 and MAE (§5.1) of one or more estimate files (one per seed)
// against the ground truth; mean +- population std over the files.
#include <iomanip>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "command_registry.hpp"
#include "f1ope/core/atomic_file.hpp"
#include "f1ope/core/error.hpp"
#include "f1ope/eval/metrics.hpp"

namespace {

using namespace f1ope;

struct ScoreArgs {
  std::vector<std::string> estimates;
  std::string ground_truth, reward, out;
};

void run_score(const ScoreArgs& a) {
  std::vector<eval::Metrics> runs;
  std::string reward = a.reward;
  std::ostringstream per_run;
  for (const std::string& path : a.estimates) {
    const eval::EstimatesFile est = eval::read_estimates(path);
    std::string r = reward.empty() ? est.reward : reward;
    if (r.empty())
      F1OPE_THROW(ConfigError, "cli.E601", "score: ", path, " does not name its reward; pass --reward");
    if (!reward.empty() && !est.reward.empty() && est.reward != reward)
      F1OPE_THROW(ConfigError, "cli.E602", "score: ", path, " holds estimates for reward '", est.reward,
                  "' but --reward is '", reward, "'");
    if (reward.empty()) reward = r;  // all files must then agree
    const auto gt = eval::read_ground_truth(a.ground_truth, r);
    const eval::Paired p = eval::pair_with_ground_truth(gt, est);
    if (p.agents.size() < 2)
      F1OPE_THROW(EstimationError, "cli.E603", "score: only ", p.agents.size(), " agent(s) of ", a.ground_truth,
                  " (reward ", r, ") have estimates in ", path, "; need at least 2");
    if (!p.missing.empty()) {
      std::cerr << "score: warning: " << p.missing.size() << " ground-truth agent(s) missing from " << path << ":";
      for (const auto& m : p.missing) std::cerr << " " << m;
      std::cerr << "\n";
    }
    const eval::Metrics m = eval::compute_metrics(p.truth, p.estimate);
    runs.push_back(m);
    per_run << "  " << path << ": SRC " << (m.spearman ? std::to_string(*m.spearman) : std::string("undefined"))
            << ", R@1 " << m.regret_at_1 << ", MAE " << m.mae << " (" << m.n_agents << " agents)\n";
  }
  const eval::MetricsSummary s = eval::summarize(runs);
  std::cout << "score: reward " << reward << ", " << runs.size() << " estimate file(s)\n";
  if (runs.size() > 1) std::cout << per_run.str();
  std::cout << std::setprecision(6);
  auto line = [](const char* name, const eval::MeanStd& v) {
    std::cout << std::left << std::setw(5) << name;
    if (v.n == 0)
      std::cout << "undefined\n";
    else
      std::cout << v.mean << " +- " << v.std << "\n";
  };
  line("SRC", s.spearman);
  line("R@1", s.regret_at_1);
  line("MAE", s.mae);
  if (!a.out.empty()) {
    nlohmann::ordered_json j;
    j["reward"] = reward;
    j["n_runs"] = runs.size();
    auto put = [&](const char* k, const eval::MeanStd& v) {
      j[k] = {{"mean", v.n ? nlohmann::ordered_json(v.mean) : nlohmann::ordered_json(nullptr)},
              {"std", v.std},
              {"n", v.n}};
    };
    put("spearman", s.spearman);
    put("regret_at_1", s.regret_at_1);
    put("mae", s.mae);
    write_file_atomically(a.out, j.dump(2) + "\n");
  }
}

F1OPE_REGISTER_COMMANDS(60, [](CLI::App& root) {
  auto args = std::make_shared<ScoreArgs>();
  auto* c = root.add_subcommand("score", "Score OPE estimates against the ground truth: SRC, Regret@1, MAE (§5.1)");
  c->add_option("--estimates", args->estimates, "estimate JSON file(s) from `estimate` (several = seeds)")
      ->required()
      ->expected(1, -1)
      ->check(CLI::ExistingFile);
  c->add_option("--ground-truth", args->ground_truth, "ground-truth JSON {reward: {agent: {mean, std, n}}}")
      ->required()
      ->check(CLI::ExistingFile);
  c->add_option("--reward", args->reward, "reward to score (default: the one named in the estimate file)");
  c->add_option("--out", args->out, "also write the metrics as JSON");
  c->callback([args] { run_score(*args); });
});

}  // namespace
