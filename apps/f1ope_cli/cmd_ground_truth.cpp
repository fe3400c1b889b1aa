// `f1ope_cli ground-truth --data eval.h5 --out gt.json [--gamma 0.99]`: per evaluation agent and
// reward, mean and population std of the discounted return (thesis §5.1).
#include <cstdio>
#include <iostream>
#include <memory>

#include "command_registry.hpp"
#include "f1ope/data/ground_truth.hpp"
#include "f1ope/data/hdf5_io.hpp"

using namespace f1ope;

F1OPE_REGISTER_COMMANDS(35, [](CLI::App& root) {
  auto* c = root.add_subcommand("ground-truth",
                                "Ground truth per evaluation agent and reward: mean/std of the discounted return (§5.1)");
  auto data_path = std::make_shared<std::string>();
  auto out = std::make_shared<std::string>();
  auto opt = std::make_shared<data::GroundTruthOptions>();
  c->add_option("--data", *data_path, "evaluation dataset (eval.h5)")->required();
  c->add_option("--out", *out, "output JSON {reward: {agent: {mean, std, n}}}")->required();
  c->add_option("--gamma", opt->gamma, "discount")->capture_default_str();
  c->add_option("--min-trajectories", opt->min_trajectories, "skip agents with fewer trajectories")
      ->capture_default_str();
  c->add_flag("--all-agents", opt->all_agents, "also report training agents");
  c->callback([=] {
    const data::Dataset ds = data::read_dataset(*data_path);
    const data::GroundTruth gt = data::compute_ground_truth(ds, *opt);
    data::write_ground_truth(*out, gt);
    for (const auto& [reward, agents] : gt) {
      std::cout << reward << ":\n";
      for (const auto& [agent, s] : agents) {
        char line[256];
        std::snprintf(line, sizeof line, "  %-60s %10.3f +- %8.3f  (n = %lld)\n", agent.c_str(), s.mean, s.std, s.n);
        std::cout << line;
      }
    }
    std::cout << "wrote " << *out << " (gamma = " << opt->gamma << ")\n";
  });
});
