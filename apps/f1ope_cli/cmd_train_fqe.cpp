// `f1ope_cli train-fqe`: trains one FQE-L2 / FQE-DD model for a target agent and reward (§4.2), a
// view over the library service eval::train_fqe_model that the benchmark's FQE / DR methods use
// for their artifacts: the same settings (`--profile`, `--set fqe_steps=...`, the shortcuts
// below; `f1ope_cli methods` lists them) give the same file, byte for byte. Next actions come from
// the stochastic target agent at the logged next state with lidar ray-cast from the map (--map,
// else the dataset's) at that pose; checkpoints go to <out>.ckpt every fqe_checkpoint_every steps
// and an interrupted run resumes from it. A checkpoint of another target agent or map (the sampler
// id), or beyond the steps, is refused (ope.E115).
#include <omp.h>

#include <cstdio>
#include <memory>
#include <string>

#include "command_registry.hpp"
#include "f1ope/core/progress.hpp"
#include "f1ope/data/dataset.hpp"
#include "f1ope/eval/methods.hpp"
#include "f1ope/eval/registry.hpp"
#include "f1ope/ope/fqe/fqe.hpp"
#include "settings_options.hpp"

namespace f1ope::cli {
namespace {

struct TrainFqeArgs {
  std::string method, variant, target, reward, data, map, out;
  std::uint64_t seed = 1;
  int threads = 0;
  bool quiet = false;
  SettingFlags settings;
};

void run_train_fqe(const TrainFqeArgs& a) {
  ope::fqe::Variant variant = ope::fqe::Variant::kDistributional;
  if (!a.method.empty()) {
    const eval::MethodInfo& m = eval::find_method(a.method);
    if (m.family != eval::Family::kFqe || m.name == "fqe")
      F1OPE_THROW(ConfigError, "cli.E1511", "train-fqe --method ", a.method, ": not fqe-l2 or fqe-dd");
    variant = ope::fqe::parse_variant(m.name.substr(4));
  } else if (!a.variant.empty()) {
    variant = ope::fqe::parse_variant(a.variant);
  }
  eval::BenchmarkConfig cfg;
  a.settings.apply(cfg);
  eval::validate_settings(cfg);
  const data::Reward reward = data::parse_reward(a.reward);
  if (a.threads > 0) omp_set_num_threads(a.threads);  // never changes the result
  eval::BenchmarkInputs in = eval::load_dataset_inputs(a.data, {}, a.map);
  in.artifacts = std::make_shared<eval::ArtifactStore>();
  const eval::FqeSettings s = eval::fqe_settings(cfg);
  std::string hidden;
  for (int w : s.hidden) hidden += (hidden.empty() ? "" : "x") + std::to_string(w);
  std::printf("train-fqe: %s, features %s, target %s, reward %s, gamma %g, seed %llu, %lld steps, hidden %s, "
              "batch %d, lr %g\n",
              ope::fqe::to_string(variant).c_str(), ope::fqe::to_string(s.features).c_str(), a.target.c_str(),
              data::reward_name(reward), cfg.gamma, static_cast<unsigned long long>(a.seed), s.steps, hidden.c_str(),
              s.batch, s.lr);
  std::fflush(stdout);
  ProgressBar bar("train-fqe", s.steps, a.quiet);
  long long shown = -1;
  char buf[64];
  eval::train_fqe_model(in, cfg, variant, data::reward_name(reward), a.target, a.seed, a.out,
                        [&](long long step, double loss) {
                          if (shown < 0) bar.start_at(shown = step - 1);  // restored steps: not in the ETA rate
                          std::snprintf(buf, sizeof buf, "loss %.4g", loss);
                          bar.tick(step - shown, buf);
                          shown = step;
                        },
                        /*keep_checkpoint=*/true);
  bar.finish();
  std::printf("wrote:   %s (checkpoint %s.ckpt)\n", a.out.c_str(), a.out.c_str());
}

}  // namespace
}  // namespace f1ope::cli

F1OPE_REGISTER_COMMANDS(45, [](CLI::App& root) {
  auto args = std::make_shared<f1ope::cli::TrainFqeArgs>();
  CLI::App* c = root.add_subcommand("train-fqe", "Train an FQE-L2 / FQE-DD Q model for a target agent (§4.2)");
  c->add_option("--method", args->method, "fqe-dd | fqe-l2 (registry name; default fqe-dd)");
  c->add_option("--variant", args->variant, "l2 | dd (same as --method fqe-l2 | fqe-dd)");
  c->add_option("--target", args->target, "target agent (thesis name string or YAML spec)")->required();
  c->add_option("--reward", args->reward, "progress | checkpoint | lifetime | min_action")->required();
  c->add_option("--seed", args->seed, "training seed (the benchmark's job seed)")->default_val(1);
  c->add_option("--threads", args->threads, "OpenMP threads (0 = default; results do not depend on it)")
      ->default_val(0);
  c->add_option("--data", args->data, "training dataset (HDF5)")->required();
  c->add_option("--map", args->map, "map YAML (lidar ray casting, racelines; default: the dataset's map)");
  c->add_option("--out", args->out, "output model file; <out>.ckpt holds the checkpoint")->required();
  c->add_flag("--quiet", args->quiet, "no progress bar");
  args->settings.add_to(c, /*common=*/false);
  auto flags = args->settings.flags;
  const auto shortcut = [&](const char* flag, const char* key, const char* doc) {
    c->add_option_function<std::string>(flag, [flags, key](const std::string& v) { (*flags)[key] = v; }, doc);
  };
  shortcut("--gamma", "gamma", "discount of the Bellman targets (= --set gamma=...)");
  shortcut("--steps", "params.fqe_steps", "gradient steps (= --set fqe_steps=...)");
  shortcut("--features", "params.fqe_features", "Q-network input table-4.2 | thesis-code (= --set fqe_features=...)");
  shortcut("--checkpoint-every", "params.fqe_checkpoint_every", "checkpoint period (= --set fqe_checkpoint_every=...)");
  shortcut("--hidden", "params.fqe_hidden", "hidden widths, e.g. 64,64 (= --set fqe_hidden=...)");
  shortcut("--lr", "params.fqe_lr", "AdamW learning rate (= --set fqe_lr=...)");
  shortcut("--batch", "params.fqe_batch", "transitions per step (= --set fqe_batch=...)");
  shortcut("--tau", "params.fqe_tau", "Polyak rate (= --set fqe_tau=...)");
  c->callback([args] { f1ope::cli::run_train_fqe(*args); });
});
