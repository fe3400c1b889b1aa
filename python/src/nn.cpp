// f1ope._core.nn: model files (nn/serialize.hpp) with their weights as numpy arrays, and the
// dynamics models of §4.1 (ope/mb/dynamics_model.hpp): train with a progress callback, save/load
// in the library's format, predict. Training releases the GIL; the callback re-acquires it.
#include <nanobind/stl/function.h>
#include <nanobind/stl/optional.h>
#include <nanobind/stl/string.h>
#include <nanobind/stl/vector.h>

#include <exception>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "common.hpp"
#include "f1ope/nn/mlp.hpp"
#include "f1ope/nn/serialize.hpp"
#include "f1ope/ope/mb/dynamics_model.hpp"
#include "f1ope/ope/mb/transitions.hpp"
#include "python_types.hpp"

namespace f1ope::python {
namespace {

using ope::mb::DynamicsModel;

/// Weights of one MLP: "<prefix>layer<l>.weight" (out x in) and ".bias" (out), float32 copies.
void add_mlp(nb::dict& out, const std::string& prefix, const nn::Mlp& net) {
  for (int l = 0; l < net.num_layers(); ++l) {
    out[(prefix + "layer" + std::to_string(l) + ".weight").c_str()] = to_numpy(nn::MatrixXf(net.weight(l)));
    out[(prefix + "layer" + std::to_string(l) + ".bias").c_str()] = to_numpy(nn::VectorXf(net.bias(l)));
  }
}

nb::dict bundle_arrays(const nn::ModelBundle& b) {
  nb::dict out;
  for (const auto& [name, v] : b.vectors) out[name.c_str()] = to_numpy(nn::VectorXf(v));
  for (const auto& [name, net] : b.nets) add_mlp(out, name + ".", net);
  return out;
}

nb::dict bundle_attributes(const nn::ModelBundle& b) {
  nb::dict d;
  for (const auto& [k, v] : b.attributes) d[k.c_str()] = v;
  return d;
}

nb::dict bundle_nets(const nn::ModelBundle& b) {
  nb::dict d;
  for (const auto& [name, net] : b.nets) {
    nb::dict n;
    n["input"] = net.input_dim();
    n["hidden"] = net.shape().hidden;
    n["output"] = net.output_dim();
    d[name.c_str()] = n;
  }
  return d;
}

/// A Python progress callback called from the training loop (GIL released around the loop). A
/// Python exception in it (e.g. KeyboardInterrupt) stops the training and is re-raised.
template <typename Step>
struct Progress {
  std::optional<nb::callable> fn;
  std::exception_ptr error;
  std::function<void(Step, double)> callback() {
    if (!fn) return {};
    return [this](Step step, double loss) {
      nb::gil_scoped_acquire locked;
      try {
        (*fn)(static_cast<long long>(step) + 1, loss);
      } catch (nb::python_error&) {
        error = std::current_exception();
        throw;
      }
    };
  }
};

struct DynamicsHandle {
  std::shared_ptr<const DynamicsModel> model;
};

}  // namespace

std::shared_ptr<const ope::mb::DynamicsModel> dynamics_model_of(const nb::handle& h) {
  return nb::cast<const DynamicsHandle&>(h).model;
}

void bind_nn(nb::module_& m) {
  nb::class_<nn::ModelBundle>(m, "ModelFile", "Any f1ope model file (dynamics, FQE, MLP): attributes, vectors, nets")
      .def_static(
          "load",
          [](const std::string& path) {
            nb::gil_scoped_release unlocked;
            return nn::load_bundle(path);
          },
          nb::arg("path"), "Reads a model file (IoError naming the file when it is missing, foreign or corrupt)")
      .def(
          "save",
          [](const nn::ModelBundle& b, const std::string& path) {
            nb::gil_scoped_release unlocked;
            nn::save_bundle(path, b);
          },
          nb::arg("path"), "Writes the file atomically in the library's format (byte-identical round trip)")
      .def_ro("kind", &nn::ModelBundle::kind)
      .def_prop_ro("attributes", &bundle_attributes)
      .def_prop_ro("nets", &bundle_nets, "Shape of each network: input, hidden widths, output")
      .def("arrays", &bundle_arrays,
           "Every vector and network weight as float32 numpy arrays: '<vector>' and "
           "'<net>.layer<l>.weight' (out x in) / '.bias' (out), the torch.nn.Linear layout");

  nb::class_<DynamicsHandle>(m, "DynamicsModel", "A trained NM/DM/AM/ADM dynamics model or ensemble (§4.1)")
      .def_static(
          "load",
          [](const std::string& path) {
            nb::gil_scoped_release unlocked;
            return DynamicsHandle{std::make_shared<const DynamicsModel>(DynamicsModel::load(path))};
          },
          nb::arg("path"))
      .def(
          "save",
          [](const DynamicsHandle& h, const std::string& path) {
            nb::gil_scoped_release unlocked;
            h.model->save(path);
          },
          nb::arg("path"), "Writes the model file of `f1ope_cli train-dynamics` (atomically)")
      .def_prop_ro("type", [](const DynamicsHandle& h) { return ope::mb::to_string(h.model->type()); })
      .def_prop_ro("ensemble_size", [](const DynamicsHandle& h) { return h.model->ensemble_size(); })
      .def(
          "predict",
          [](const DynamicsHandle& h, const Array2<float>& states, const Array2<float>& actions) {
            if (states.shape(1) != 7 || actions.shape(1) != 2 || states.shape(0) != actions.shape(0))
              F1OPE_THROW(ShapeError, "python.E1113", "predict: states ", states.shape(0), "x", states.shape(1),
                          ", actions ", actions.shape(0), "x", actions.shape(1), ": expected N x 7 and N x 2");
            const nn::MatrixXf s = to_eigen<nn::MatrixXf>(states).transpose();
            const nn::MatrixXf a = to_eigen<nn::MatrixXf>(actions).transpose();
            nn::MatrixXf next;
            {
              nb::gil_scoped_release unlocked;
              next = h.model->predict(s, a);
            }
            return to_numpy(nn::MatrixXf(next.transpose()));
          },
          nb::arg("states"), nb::arg("actions"),
          "Next states (N x 7 [x, y, steer, v, yaw, yaw rate, slip]) for states (N x 7) and absolute actions "
          "(N x 2): the ensemble mean of the clamped member predictions")
      .def(
          "arrays",
          [](const DynamicsHandle& h) {
            nb::dict out;
            const DynamicsModel& d = *h.model;
            out["state_norm.mean"] = to_numpy(nn::VectorXf(d.state_normalizer().mean));
            out["state_norm.std"] = to_numpy(nn::VectorXf(d.state_normalizer().std));
            out["action_norm.mean"] = to_numpy(nn::VectorXf(d.action_normalizer().mean));
            out["action_norm.std"] = to_numpy(nn::VectorXf(d.action_normalizer().std));
            for (int k = 0; k < d.ensemble_size(); ++k) {
              const std::string p = "member" + std::to_string(k) + ".";
              add_mlp(out, p + "a.", d.member(k).a);
              if (d.member(k).b.num_layers() > 0 && d.member(k).b.num_params() > 0) add_mlp(out, p + "b.", d.member(k).b);
            }
            return out;
          },
          "Normalisers and every member's network weights as float32 arrays ('member<k>.a.layer<l>.weight', ...)");

  m.def(
      "train_dynamics",
      [](const std::string& type, const DatasetHandle& data, int ensemble, int steps, int batch, double lr,
         double weight_decay, const std::vector<int>& hidden, std::uint64_t seed, int threads,
         std::optional<nb::callable> progress) {
        ope::mb::DynamicsTrainOptions opt;
        opt.steps = steps;
        opt.batch_size = batch;
        opt.ensemble = ensemble;
        opt.seed = seed;
        opt.adam.lr = lr;
        opt.adam.weight_decay = weight_decay;
        opt.threads = threads;
        opt.hidden = hidden;
        std::string err;
        if (!opt.validate(&err)) F1OPE_THROW(ConfigError, "python.E1114", "train_dynamics: ", err);
        const ope::mb::ModelType t = ope::mb::parse_model_type(type);
        Progress<int> p{progress, nullptr};
        opt.on_step = p.callback();
        std::shared_ptr<const DynamicsModel> model;
        try {
          nb::gil_scoped_release unlocked;
          const ope::mb::Transitions tr = ope::mb::transitions_from_dataset(*data.ds);
          model = std::make_shared<const DynamicsModel>(DynamicsModel::train(t, tr, opt));
        } catch (nb::python_error&) {
          if (p.error) std::rethrow_exception(p.error);
          throw;
        }
        return DynamicsHandle{model};
      },
      nb::arg("type"), nb::arg("data"), nb::arg("ensemble"), nb::arg("steps"), nb::arg("batch"), nb::arg("lr"),
      nb::arg("weight_decay"), nb::arg("hidden"), nb::arg("seed"), nb::arg("threads"),
      nb::arg("progress").none(),
      "Trains a Table 4.1 dynamics model on the dataset's transitions, exactly as `f1ope_cli train-dynamics`");
}

}  // namespace f1ope::python
