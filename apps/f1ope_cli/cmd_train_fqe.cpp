// `f1ope_cli train-fqe`: trains one FQE-L2 / FQE-DD model for a target agent and reward on a
// training dataset (§4.2, THESIS_CODE_NOTES §8) with the Q-network input --features
// (ope::fqe::FeatureSet; stored in the model file). Next actions come from the stochastic target
// agent at the logged next state with lidar ray-cast from the map (--map, else the dataset's) at
// that pose; checkpoints go to <out>.ckpt every --checkpoint-every steps and an interrupted run
// resumes from it. A checkpoint of another target agent or map (the sampler id), or beyond
// --steps, is refused (ope.E115).
#include <cstdio>
#include <memory>
#include <string>

#include "cli_common.hpp"
#include "command_registry.hpp"
#include "f1ope/agents/agent_spec.hpp"
#include "f1ope/agents/stochastic_agent.hpp"
#include "f1ope/core/atomic_file.hpp"
#include "f1ope/core/progress.hpp"
#include "f1ope/data/dataset.hpp"
#include "f1ope/data/dataset_map.hpp"
#include "f1ope/data/hdf5_io.hpp"
#include "f1ope/map/lidar.hpp"
#include "f1ope/map/track_map.hpp"
#include "f1ope/ope/fqe/f1tenth.hpp"
#include "f1ope/ope/fqe/fqe.hpp"

namespace f1ope::cli {
namespace {

struct TrainFqeArgs {
  std::string variant = "dd", features = "table-4.2", target, reward, data, map, out;
  std::uint64_t seed = 1;
  double gamma = data::kDefaultGamma;
  long long steps = 200000;
  long long checkpoint_every = 10000;
  int threads = 0;
  bool quiet = false;
};

void run_train_fqe(const TrainFqeArgs& a) {
  ope::fqe::FqeOptions opt;
  opt.variant = ope::fqe::parse_variant(a.variant);
  opt.num_steps = a.steps;
  opt.gamma = a.gamma;
  opt.checkpoint_every = a.checkpoint_every;
  opt.num_threads = a.threads;
  std::string err;
  if (!opt.validate(&err)) F1OPE_THROW(ConfigError, "cli.E450", "train-fqe: ", err);
  const data::Reward reward = data::parse_reward(a.reward);
  const ope::fqe::FeatureSet set = ope::fqe::parse_feature_set(a.features);
  const data::Dataset ds = data::read_dataset(a.data);
  // --map, else the dataset's map; its content hash must be the one the dataset recorded.
  const std::shared_ptr<const map::TrackMap> tm = data::load_dataset_map(ds.meta, a.map, "train-fqe");
  const agents::AgentSpec spec = agents::resolve_agent_spec(a.target);
  const auto agent =
      agents::make_agent(spec, [&](const std::string& n) -> const map::Raceline& { return tm->raceline(n); });
  const map::Lidar lidar(map::LidarConfig{}, tm->grid, tm->dist);
  // The checkpoint is tied to the next-action sampler: target agent, map and features (FqeOptions::sampler_id).
  opt.sampler_id = ope::fqe::f1tenth_sampler_id(agent->name(), map::track_map_hash(*tm), set);
  const ope::fqe::F1tenthFeatures features = ope::fqe::fit_f1tenth_features(ds, set);
  const ope::fqe::TransitionSet tr = ope::fqe::make_transitions(ds, reward, features);
  const ope::fqe::ActionSampler sampler =
      ope::fqe::make_agent_sampler(*agent, ope::fqe::next_observations(ds), features, &lidar);  // §8: ray cast at s'
  const std::string ckpt = a.out + ".ckpt";
  std::printf("train-fqe: %s, features %s, target %s, reward %s, gamma %g, seed %llu, %lld steps, %lld transitions, "
              "map %s\n",
              ope::fqe::to_string(opt.variant).c_str(), ope::fqe::to_string(set).c_str(), agent->name().c_str(),
              data::reward_name(reward), opt.gamma,
              static_cast<unsigned long long>(a.seed), a.steps, static_cast<long long>(tr.size()),
              tm->yaml.string().c_str());
  std::fflush(stdout);
  ProgressBar bar("train-fqe", a.steps, a.quiet);
  long long shown = -1;
  char buf[64];
  const ope::fqe::FqeModel model = ope::fqe::train_fqe(tr, sampler, opt, a.seed, ckpt, [&](long long step, double loss) {
    if (shown < 0) bar.start_at(shown = step - 1);  // steps restored from the checkpoint: not in the ETA rate
    std::snprintf(buf, sizeof buf, "loss %.4g", loss);
    bar.tick(step - shown, buf);
    shown = step;
  });
  bar.finish();
  // The file records what the model is for (target, reward, gamma, variant); estimate checks them.
  ope::fqe::save_f1tenth_fqe(a.out, model, {agent->name(), reward, opt.gamma, opt.variant}, features,
                             {{"seed", std::to_string(a.seed)},
                              {"steps", std::to_string(a.steps)},
                              {"data", std::filesystem::path(a.data).filename().string()},
                              {"map", portable_path(tm->yaml).string()}});
  std::printf("wrote:   %s (checkpoint %s)\n", a.out.c_str(), ckpt.c_str());
}

}  // namespace
}  // namespace f1ope::cli

F1OPE_REGISTER_COMMANDS(45, [](CLI::App& root) {
  auto args = std::make_shared<f1ope::cli::TrainFqeArgs>();
  CLI::App* c = root.add_subcommand("train-fqe", "Train an FQE-L2 / FQE-DD Q model for a target agent (§4.2)");
  c->add_option("--variant", args->variant, "l2 | dd")->default_val("dd");
  c->add_option("--features", args->features,
                "Q-network input: table-4.2 (Table 4.2 state + t/250, normalised absolute action) | thesis-code "
                "(10-dim state, raw delta action)")
      ->default_val("table-4.2");
  c->add_option("--target", args->target, "target agent (thesis name string or YAML spec)")->required();
  c->add_option("--reward", args->reward, "progress | checkpoint | lifetime | min_action")->required();
  c->add_option("--seed", args->seed, "training seed")->default_val(1);
  c->add_option("--gamma", args->gamma, "discount of the Bellman targets (stored in the model file)")
      ->capture_default_str();
  c->add_option("--steps", args->steps, "gradient steps")->default_val(200000);
  c->add_option("--checkpoint-every", args->checkpoint_every, "checkpoint period in steps (0 = only at the end)")
      ->default_val(10000);
  c->add_option("--threads", args->threads, "OpenMP threads (0 = default; results do not depend on it)")
      ->default_val(0);
  c->add_option("--data", args->data, "training dataset (HDF5)")->required();
  c->add_option("--map", args->map, "map YAML (lidar ray casting, racelines; default: the dataset's map)");
  c->add_option("--out", args->out, "output model file; <out>.ckpt holds the checkpoint")->required();
  c->add_flag("--quiet", args->quiet, "no progress bar");
  c->callback([args] { f1ope::cli::run_train_fqe(*args); });
});
