// `f1ope_cli train-dynamics --method adm5 | --model nm-mse|nm-ll|dm-mse|dm-ll|am|adm [--ensemble N]
//  --data train.h5 --out model.bin [--profile P] [--set mb_steps=...] [--seed S]`: trains a
// dynamics model of Table 4.1 (thesis §4.1) with the library service eval::train_dynamics_model
// that the benchmark's model-based methods use for their artifacts, so the same settings give the
// same model (defaults: ope::mb::DynamicsTrainOptions, the paper's §4.1.2; `f1ope_cli methods`).
// Saved atomically (DynamicsModel::save).
#include <omp.h>

#include <cstdio>
#include <iostream>
#include <memory>
#include <string>

#include "command_registry.hpp"
#include "f1ope/core/error.hpp"
#include "f1ope/core/progress.hpp"
#include "f1ope/eval/methods.hpp"
#include "f1ope/eval/registry.hpp"
#include "f1ope/ope/mb/dynamics_model.hpp"
#include "settings_options.hpp"

using namespace f1ope;

namespace {
struct TrainDynamicsArgs {
  std::string method, model, data, out;
  int ensemble = 1, threads = 0;
  std::uint64_t seed = 0;
  bool quiet = false;
  cli::SettingFlags settings;
};

void run_train_dynamics(const TrainDynamicsArgs& a) {
  ope::mb::ModelType type{};
  int ensemble = a.ensemble;
  if (!a.method.empty()) {
    const std::string name = eval::find_method(a.method).name;
    if (!eval::mb_method_kind(name, &type, &ensemble))
      F1OPE_THROW(ConfigError, "cli.E1512", "train-dynamics --method ", a.method, ": not a trained model-based method");
  } else if (!a.model.empty()) {
    type = ope::mb::parse_model_type(a.model);
  } else {
    F1OPE_THROW(ConfigError, "cli.E1512", "train-dynamics: pass --method NAME (e.g. adm5) or --model KIND");
  }
  eval::BenchmarkConfig cfg;
  a.settings.apply(cfg);
  eval::validate_settings(cfg);
  (void)eval::dynamics_train_options(cfg, type, ensemble, a.seed);  // sizes checked before the data is read
  if (a.threads > 0) omp_set_num_threads(a.threads);  // never changes the result
  eval::BenchmarkInputs in = eval::load_dataset_inputs(a.data, {}, {});
  in.artifacts = std::make_shared<eval::ArtifactStore>();
  const eval::MbSettings s = eval::mb_settings(cfg);
  std::cout << "train-dynamics: " << ope::mb::to_string(type) << " x" << ensemble << ", " << s.steps
            << " steps, batch " << s.batch << ", on " << in.train.num_rows() - in.train.num_trajectories()
            << " transitions of " << in.train.num_trajectories() << " trajectories (" << a.data << ")\n";
  ProgressBar bar("train " + ope::mb::to_string(type), s.steps, a.quiet);
  double last_loss = 0.0;
  const ope::mb::DynamicsModel model =
      eval::train_dynamics_model(in, cfg, type, ensemble, a.seed, [&](int, double loss) {
        last_loss = loss;
        char buf[64];
        std::snprintf(buf, sizeof buf, "loss %.5g", loss);
        bar.tick(1, buf);
      });
  bar.finish();
  model.save(a.out);
  std::printf("final loss %.6g\nwrote %s (%s, %d member%s)\n", last_loss, a.out.c_str(),
              ope::mb::to_string(type).c_str(), model.ensemble_size(), model.ensemble_size() == 1 ? "" : "s");
}
}  // namespace

F1OPE_REGISTER_COMMANDS(40, [](CLI::App& root) {
  auto* c = root.add_subcommand("train-dynamics", "Train a dynamics model (NM/DM/AM/ADM, ensembles) for model-based OPE (§4.1)");
  auto a = std::make_shared<TrainDynamicsArgs>();
  c->add_option("--method", a->method, "registered model-based method (nm-mse ... adm5; sets kind and ensemble)");
  c->add_option("--model", a->model, "nm-mse | nm-ll | dm-mse | dm-ll | am | adm (Table 4.1), with --ensemble");
  c->add_option("--data", a->data, "training dataset (train.h5)")->required();
  c->add_option("--out", a->out, "model file to write (atomically)")->required();
  c->add_option("--ensemble", a->ensemble, "ensemble members with --model (bootstrap resamples when > 1)")
      ->capture_default_str();
  c->add_option("--seed", a->seed, "seed of all randomness (the benchmark's job seed)")->capture_default_str();
  c->add_option("--threads", a->threads, "OpenMP threads (0 = default; never changes the result)")
      ->capture_default_str();
  c->add_flag("--quiet", a->quiet, "no progress bar");
  a->settings.add_to(c, /*common=*/false);
  auto flags = a->settings.flags;
  const auto shortcut = [&](const char* flag, const char* key, const char* doc) {
    c->add_option_function<std::string>(flag, [flags, key](const std::string& v) { (*flags)[key] = v; }, doc);
  };
  shortcut("--steps", "params.mb_steps", "gradient steps (= --set mb_steps=...)");
  shortcut("--batch", "params.mb_batch", "transitions per step (= --set mb_batch=...)");
  shortcut("--lr", "params.mb_lr", "Adam learning rate (= --set mb_lr=...)");
  shortcut("--weight-decay", "params.mb_weight_decay", "Adam L2 weight decay (= --set mb_weight_decay=...)");
  shortcut("--hidden", "params.mb_hidden", "hidden layer widths, comma-separated (= --set mb_hidden=...)");
  c->callback([a] { run_train_dynamics(*a); });
});
