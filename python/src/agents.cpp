// f1ope._core.agents: the stochastic agents of §3.2 (agents/stochastic_agent.hpp) on batches of
// observations. An observation batch is a dataset (its own storage, no copy) or a dict of arrays
// with the Table 3.1 keys (scans, x, y, theta, vx, vy, omega, prev_steer, prev_speed, timestep);
// an agent reads only the keys of its family (FTG: scans, prev_*; Pure Pursuit: x, y, theta, prev_*).
#include <nanobind/stl/optional.h>
#include <nanobind/stl/string.h>
#include <nanobind/stl/vector.h>

#include <memory>
#include <optional>
#include <string>

#include "common.hpp"
#include "f1ope/agents/agent_spec.hpp"
#include "f1ope/agents/policy_family.hpp"
#include "f1ope/core/error.hpp"
#include "f1ope/agents/delta_action.hpp"
#include "f1ope/agents/stochastic_agent.hpp"
#include "f1ope/core/rng.hpp"
#include "f1ope/map/track_map.hpp"
#include "python_types.hpp"

namespace f1ope::python {
namespace {

using agents::StochasticAgent;

struct AgentHandle {
  std::shared_ptr<const map::TrackMap> map;  // owns the raceline a Pure Pursuit agent follows
  std::shared_ptr<const StochasticAgent> agent;
};

template <typename Vector>
void read_column(const nb::dict& d, const char* key, Vector* out) {
  if (!d.contains(key)) return;  // the agent's check_observation names a missing field it needs
  nb::object a = nb::module_::import_("numpy").attr("ascontiguousarray")(
      d[key], nb::module_::import_("numpy").attr(std::is_same_v<typename Vector::Scalar, int> ? "int32" : "float64"));
  const auto arr = nb::cast<Array1<typename Vector::Scalar>>(a);
  *out = to_eigen<Vector>(arr);
}

/// A copy of the observation batch of a dict of arrays.
sim::ObservationBatch observations_from_dict(const nb::dict& d) {
  sim::ObservationBatch o;
  if (d.contains("scans")) {
    nb::object a = nb::module_::import_("numpy").attr("ascontiguousarray")(
        d["scans"], nb::module_::import_("numpy").attr("float32"));
    const auto arr = nb::cast<Array2<float>>(a);
    if (arr.shape(1) != static_cast<std::size_t>(sim::kNumRays))
      F1OPE_THROW(ShapeError, "python.E1109", "obs['scans']: expected N x ", sim::kNumRays, ", got ", arr.shape(0),
                  "x", arr.shape(1));
    o.scans = to_eigen<sim::ScansXf>(arr);
  }
  read_column(d, "x", &o.x);
  read_column(d, "y", &o.y);
  read_column(d, "theta", &o.theta);
  read_column(d, "vx", &o.vx);
  read_column(d, "vy", &o.vy);
  read_column(d, "omega", &o.omega);
  read_column(d, "prev_steer", &o.prev_steer);
  read_column(d, "prev_speed", &o.prev_speed);
  read_column(d, "timestep", &o.timestep);
  return o;
}

/// The observations of `obs` (a dataset handle: no copy unless prev_action replaces a column),
/// with prev_steer / prev_speed taken from prev_action (N x 2 [steer, speed]) when given.
struct Observations {
  sim::ObservationBatch owned;
  const sim::ObservationBatch* batch = nullptr;
};
Observations resolve(const nb::object& obs, const std::optional<Array2<double>>& prev_action) {
  Observations r;
  if (nb::isinstance<DatasetHandle>(obs)) {
    const DatasetHandle& h = nb::cast<const DatasetHandle&>(obs);
    if (!prev_action) {
      r.batch = &h.ds->obs;
      return r;
    }
    r.owned = h.ds->obs;
  } else if (nb::isinstance<nb::dict>(obs)) {
    r.owned = observations_from_dict(nb::borrow<nb::dict>(obs));
  } else {
    F1OPE_THROW(ConfigError, "python.E1110", "obs: expected a Dataset or a dict of observation arrays");
  }
  if (prev_action) {
    if (prev_action->shape(1) != 2)
      F1OPE_THROW(ShapeError, "python.E1109", "prev_action: expected N x 2 [steer, speed], got ",
                  prev_action->shape(0), "x", prev_action->shape(1));
    const Eigen::MatrixXd p = to_eigen<Eigen::MatrixXd>(*prev_action);
    r.owned.prev_steer = p.col(0);
    r.owned.prev_speed = p.col(1);
  }
  r.batch = &r.owned;
  return r;
}

sim::ActionsX actions_from(const Array2<double>& a, const char* what) {
  if (a.shape(1) != 2)
    F1OPE_THROW(ShapeError, "python.E1109", what, ": expected N x 2 [d_steer, d_speed], got ", a.shape(0), "x",
                a.shape(1));
  return to_eigen<sim::ActionsX>(a);
}

// The agents-table parameters of a policy (agents::policy_record, the one spec -> parameters
// conversion) as a Python dict.
nb::object spec_dict(const std::string& policy_name) {
  return nb::module_::import_("json").attr("loads")(agents::policy_record(policy_name).parameters_json);
}

}  // namespace

void bind_agents(nb::module_& m) {
  nb::class_<Rng>(m, "Rng", "Deterministic xoshiro256++ generator of the library (core/rng.hpp)")
      .def(nb::init<std::uint64_t>(), nb::arg("seed") = 0)
      .def_prop_ro("seed", &Rng::seed)
      .def("uniform", [](Rng& r) { return r.uniform(); }, "Uniform in [0, 1)")
      .def("normal", [](Rng& r) { return r.normal(); }, "Standard normal");
  m.def(
      "derive_seed", [](std::uint64_t base, std::uint64_t index) { return derive_seed(base, index); },
      nb::arg("base"), nb::arg("index"), "Child seed of stream `index` (how the library seeds parallel work)");
  m.def(
      "absolute_command",
      [](const Array2<double>& prev, const Array2<double>& delta) {
        const sim::ActionsX p = actions_from(prev, "prev_action"), d = actions_from(delta, "delta");
        if (p.rows() != d.rows())
          F1OPE_THROW(ShapeError, "python.E1109", "absolute_command: prev_action has ", p.rows(), " rows, delta ",
                      d.rows());
        sim::ActionsX out(p.rows(), 2);
        for (Eigen::Index i = 0; i < p.rows(); ++i) {
          const agents::AbsoluteCommand c = agents::absolute_command(p(i, 0), p(i, 1), d(i, 0), d(i, 1));
          out(i, 0) = c.steer;
          out(i, 1) = c.speed;
        }
        return to_numpy(std::move(out));
      },
      nb::arg("prev_action"), nb::arg("delta"),
      "The absolute command (N x 2) a delta action produces (§4.1.3): steer = prev + delta, speed clipped");
  m.def("thesis_eval_agent_names", &agents::thesis_eval_agent_names, "The 15 evaluation agents of the thesis");
  m.def("canonical_name", [](const std::string& s) { return agents::canonical_policy_name(s); },
        nb::arg("name_or_yaml"), "Canonical thesis-style name of an agent name string or YAML spec file");

  nb::class_<AgentHandle>(m, "Agent", "A stochastic FTG / Pure Pursuit agent (§3.2) with exact log-densities")
      .def(
          "__init__",
          [](AgentHandle* self, const std::string& spec, const std::optional<MapHandle>& track) {
            std::shared_ptr<const map::TrackMap> tm = track ? track->map : nullptr;
            agents::RacelineResolver resolver;
            if (tm) resolver = [tm](const std::string& name) -> const map::Raceline& { return tm->raceline(name); };
            new (self) AgentHandle{tm, std::shared_ptr<const StochasticAgent>(agents::make_policy(spec, resolver))};
          },
          nb::arg("spec"), nb::arg("map").none() = nb::none(),
          "From a thesis agent name string or a YAML spec file; Pure Pursuit agents need the map of their raceline "
          "(a ConfigError without it).")
      .def_prop_ro("name", [](const AgentHandle& h) { return h.agent->name(); })
      .def_prop_ro("spec", [](const AgentHandle& h) { return spec_dict(h.agent->name()); })
      .def(
          "log_prob",
          [](const AgentHandle& h, const nb::object& obs, const std::optional<Array2<double>>& prev_action,
             const Array2<double>& action) {
            const Observations o = resolve(obs, prev_action);
            const sim::ActionsX a = actions_from(action, "action");
            agents::LogProbsX lp;
            {
              nb::gil_scoped_release unlocked;
              h.agent->log_prob(*o.batch, a, &lp);
            }
            return to_numpy(std::move(lp));
          },
          nb::arg("obs"), nb::arg("prev_action").none(), nb::arg("action"),
          "Per-dim log densities (N x 2 [steer, speed]) of delta actions: -inf outside the feasible interval, 0 "
          "for a point-mass dim")
      .def(
          "mean",
          [](const AgentHandle& h, const nb::object& obs, const std::optional<Array2<double>>& prev_action) {
            const Observations o = resolve(obs, prev_action);
            sim::ActionsX mu;
            {
              nb::gil_scoped_release unlocked;
              h.agent->mean_action(*o.batch, &mu);
            }
            return to_numpy(std::move(mu));
          },
          nb::arg("obs"), nb::arg("prev_action").none() = nb::none(),
          "Mode of the policy: delta actions mu (N x 2)")
      .def(
          "targets",
          [](const AgentHandle& h, const nb::object& obs, const std::optional<Array2<double>>& prev_action) {
            const Observations o = resolve(obs, prev_action);
            const auto* tn = dynamic_cast<const agents::TruncatedNormalDeltaAgent*>(h.agent.get());
            if (!tn)
              F1OPE_THROW(ConfigError, "agents.E1751", "Agent.targets: policy '", h.agent->name(),
                          "' has no deterministic target controller (only FTG / Pure Pursuit style agents do)");
            sim::ActionsX g;
            {
              nb::gil_scoped_release unlocked;
              tn->targets(*o.batch, &g);
            }
            return to_numpy(std::move(g));
          },
          nb::arg("obs"), nb::arg("prev_action").none() = nb::none(),
          "Deterministic absolute targets of the controller (N x 2 [steer rad, speed m/s])")
      .def(
          "sample",
          [](const AgentHandle& h, const nb::object& obs, Rng& rng, const std::optional<Array2<double>>& prev_action) {
            const Observations o = resolve(obs, prev_action);
            sim::ActionsX delta;
            agents::LogProbsX lp;
            {
              nb::gil_scoped_release unlocked;
              h.agent->sample(*o.batch, rng, &delta, &lp);
            }
            return nb::make_tuple(to_numpy(std::move(delta)), to_numpy(std::move(lp)));
          },
          nb::arg("obs"), nb::arg("rng"), nb::arg("prev_action").none() = nb::none(),
          "Draws delta actions (N x 2) and their per-dim log-probs; rng is consumed row by row");
}

}  // namespace f1ope::python
