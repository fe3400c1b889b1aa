// `f1ope_cli train-dynamics --model nm-mse|nm-ll|dm-mse|dm-ll|am|adm --ensemble 5 --data train.h5
//  --out adm5.bin [--steps N --seed S --batch 256 --lr 1e-3 --weight-decay 1e-4 --hidden 256,256,256,256
//  --threads T --quiet]`: trains a dynamics model of Table 4.1 (thesis §4.1; paper defaults: 10 000
// Adam steps, lr 1e-3, weight decay 1e-4, batch 256, 4 x 256) on the transitions of a training
// dataset (ope/mb/transitions.hpp) and saves it atomically (DynamicsModel::save).
#include <cmath>
#include <cstdio>
#include <iostream>
#include <memory>
#include <string>

#include "cli_common.hpp"
#include "command_registry.hpp"
#include "f1ope/core/error.hpp"
#include "f1ope/core/progress.hpp"
#include "f1ope/data/hdf5_io.hpp"
#include "f1ope/ope/mb/dynamics_model.hpp"
#include "f1ope/ope/mb/transitions.hpp"

using namespace f1ope;

namespace {
struct TrainDynamicsArgs {
  std::string model, data, out, hidden = "256,256,256,256";
  int ensemble = 1, steps = 10000, batch = 256, threads = 0;
  std::uint64_t seed = 0;
  double lr = 1e-3, weight_decay = 1e-4;
  bool quiet = false;
};
}  // namespace

F1OPE_REGISTER_COMMANDS(40, [](CLI::App& root) {
  auto* c = root.add_subcommand("train-dynamics", "Train a dynamics model (NM/DM/AM/ADM, ensembles) for model-based OPE (§4.1)");
  auto a = std::make_shared<TrainDynamicsArgs>();
  c->add_option("--model", a->model, "nm-mse | nm-ll | dm-mse | dm-ll | am | adm (Table 4.1)")->required();
  c->add_option("--data", a->data, "training dataset (train.h5)")->required();
  c->add_option("--out", a->out, "model file to write (atomically)")->required();
  c->add_option("--ensemble", a->ensemble, "ensemble members (bootstrap resamples when > 1)")->capture_default_str();
  c->add_option("--steps", a->steps, "gradient steps")->capture_default_str();
  c->add_option("--seed", a->seed, "seed of all randomness")->capture_default_str();
  c->add_option("--batch", a->batch, "transitions per step")->capture_default_str();
  c->add_option("--lr", a->lr, "Adam learning rate")->capture_default_str();
  c->add_option("--weight-decay", a->weight_decay, "Adam L2 weight decay")->capture_default_str();
  c->add_option("--hidden", a->hidden, "hidden layer widths, comma-separated")->capture_default_str();
  c->add_option("--threads", a->threads, "OpenMP threads (0 = default; never changes the result)")
      ->capture_default_str();
  c->add_flag("--quiet", a->quiet, "no progress bar");
  c->callback([a] {
    const ope::mb::ModelType type = ope::mb::parse_model_type(a->model);
    ope::mb::DynamicsTrainOptions opt;
    opt.steps = a->steps;
    opt.batch_size = a->batch;
    opt.ensemble = a->ensemble;
    opt.seed = a->seed;
    opt.adam.lr = a->lr;
    opt.adam.weight_decay = a->weight_decay;
    opt.threads = a->threads;
    opt.hidden.clear();
    for (double w : cli::parse_doubles(a->hidden, "--hidden")) {
      if (!(w >= 1 && w == std::floor(w) && w <= 1e6))
        F1OPE_THROW(ConfigError, "cli.E401", "--hidden: '", a->hidden, "' must list positive integer widths");
      opt.hidden.push_back(static_cast<int>(w));
    }
    std::string err;
    if (!opt.validate(&err)) F1OPE_THROW(ConfigError, "cli.E402", "train-dynamics: ", err);
    const data::Dataset ds = data::read_dataset(a->data);
    const ope::mb::Transitions tr = ope::mb::transitions_from_dataset(ds);
    std::cout << "train-dynamics: " << ope::mb::to_string(type) << " x" << a->ensemble << " on " << tr.states.cols()
              << " transitions of " << ds.num_trajectories() << " trajectories (" << a->data << ")\n";
    auto bar = std::make_shared<ProgressBar>("train " + ope::mb::to_string(type), opt.steps, a->quiet);
    double last_loss = 0.0;
    opt.on_step = [&](int, double loss) {
      last_loss = loss;
      char buf[64];
      std::snprintf(buf, sizeof buf, "loss %.5g", loss);
      bar->tick(1, buf);
    };
    const ope::mb::DynamicsModel model = ope::mb::DynamicsModel::train(type, tr, opt);
    bar->finish();
    model.save(a->out);
    std::printf("final loss %.6g\nwrote %s (%s, %d member%s)\n", last_loss, a->out.c_str(),
                ope::mb::to_string(type).c_str(), model.ensemble_size(), model.ensemble_size() == 1 ? "" : "s");
  });
});
