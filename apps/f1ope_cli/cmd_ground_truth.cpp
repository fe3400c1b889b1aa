// `f1ope_cli ground-truth --data eval.h5 --out gt.json [--gamma 0.99]`: per evaluation agent and
// reward, mean and population std of the discounted return (thesis §5.1).
// `f1ope_cli ground-truth --target SPEC --episodes N --world W --map M --out gt.json`: the same for
// policies that are not in a dataset (any registered family, name or YAML spec), measured by
// driving N episodes each in world W by the dataset's collection protocol (issue 19), so an
// estimate of a never-driven policy (`estimate --starts behaviour`) can be checked.
#include <cstdio>
#include <iostream>
#include <memory>

#include "command_registry.hpp"
#include "f1ope/core/error.hpp"
#include "f1ope/data/benchmark_dataset.hpp"
#include "f1ope/data/ground_truth.hpp"
#include "f1ope/data/hdf5_io.hpp"

using namespace f1ope;

F1OPE_REGISTER_COMMANDS(35, [](CLI::App& root) {
  auto* c = root.add_subcommand("ground-truth",
                                "Ground truth per evaluation agent and reward: mean/std of the discounted return (§5.1)");
  auto data_path = std::make_shared<std::string>();
  auto out = std::make_shared<std::string>();
  auto opt = std::make_shared<data::GroundTruthOptions>();
  auto pol = std::make_shared<data::PolicyGroundTruthOptions>();
  c->add_option("--data", *data_path, "evaluation dataset (eval.h5); or --target with --world and --map");
  c->add_option("--target", pol->targets, "policy name or YAML spec to drive (repeatable; instead of --data)");
  c->add_option("--episodes", pol->episodes, "--target: episodes per policy (start point i % 10)")->capture_default_str();
  c->add_option("--world", pol->world, "--target: world YAML, e.g. worlds/real.yaml");
  c->add_option("--map", pol->map, "--target: map YAML, e.g. maps/lab_circuit/lab_circuit.yaml");
  c->add_option("--seed", pol->seed, "--target: base seed of the episodes")->capture_default_str();
  c->add_option("--jobs", pol->threads, "--target: OpenMP threads (0 = default); never changes the output")
      ->capture_default_str();
  c->add_option("--out", *out, "output JSON {reward: {agent: {mean, std, n}}}")->required();
  c->add_option("--gamma", opt->gamma, "discount")->capture_default_str();
  c->add_option("--min-trajectories", opt->min_trajectories, "skip agents with fewer trajectories")
      ->capture_default_str();
  c->add_flag("--all-agents", opt->all_agents, "also report training agents");
  c->callback([=] {
    data::GroundTruth gt;
    if (pol->targets.empty() == data_path->empty())
      F1OPE_THROW(ConfigError, "cli.E1771", "ground-truth: pass either --data eval.h5 or --target SPEC (with --world, --map)");
    if (!pol->targets.empty()) {
      if (pol->world.empty() || pol->map.empty())
        F1OPE_THROW(ConfigError, "cli.E1771", "ground-truth --target: needs --world and --map");
      pol->gamma = opt->gamma;
      gt = data::policy_ground_truth(*pol);
      std::cout << "ground truth of " << pol->targets.size() << " polic" << (pol->targets.size() == 1 ? "y" : "ies")
                << ", " << pol->episodes << " episodes each in " << pol->world << "\n";
    } else {
      const data::Dataset ds = data::read_dataset(*data_path);
      gt = data::compute_ground_truth(ds, *opt);
    }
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
