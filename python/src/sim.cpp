// f1ope._core.sim: the `sim` and `real` worlds (sim/world.hpp) over a batch of independent cars,
// and the Eq. 3.5 safety cone. Each car is one library World; step() advances every car one
// 20 Hz agent period (OpenMP over cars: each car's noise streams come from its own seed, so the
// result never depends on the thread count).
#include <nanobind/stl/optional.h>
#include <nanobind/stl/string.h>
#include <nanobind/stl/vector.h>

#include <memory>
#include <string>
#include <vector>

#include "common.hpp"
#include "f1ope/core/frames.hpp"
#include "f1ope/sim/observation.hpp"
#include "f1ope/sim/termination.hpp"
#include "f1ope/sim/world.hpp"
#include "f1ope/sim/world_config.hpp"
#include "python_types.hpp"

namespace f1ope::python {
namespace {

struct WorldBatch {
  WorldBatch() = default;
  WorldBatch(const WorldBatch&) = delete;  // owns its worlds
  WorldBatch& operator=(const WorldBatch&) = delete;
  sim::WorldConfig config;
  std::shared_ptr<const map::TrackMap> map;
  std::vector<std::unique_ptr<sim::World>> cars;
  sim::ObservationBatch last;  // observation of every car after the last reset/step
};

nb::dict obs_dict(const sim::ObservationBatch& o) {
  nb::dict d;
  d["scans"] = to_numpy(sim::ScansXf(o.scans));
  d["x"] = to_numpy(Eigen::VectorXd(o.x));
  d["y"] = to_numpy(Eigen::VectorXd(o.y));
  d["theta"] = to_numpy(Eigen::VectorXd(o.theta));
  d["vx"] = to_numpy(Eigen::VectorXd(o.vx));
  d["vy"] = to_numpy(Eigen::VectorXd(o.vy));
  d["omega"] = to_numpy(Eigen::VectorXd(o.omega));
  d["prev_steer"] = to_numpy(Eigen::VectorXd(o.prev_steer));
  d["prev_speed"] = to_numpy(Eigen::VectorXd(o.prev_speed));
  d["timestep"] = to_numpy(Eigen::VectorXi(o.timestep));
  return d;
}

void observe_all(WorldBatch& w) {
  const Eigen::Index n = static_cast<Eigen::Index>(w.cars.size());
  w.last.resize(n);
#pragma omp parallel for schedule(static)
  for (Eigen::Index i = 0; i < n; ++i) w.cars[static_cast<std::size_t>(i)]->observe(w.last, i);
}

}  // namespace

void bind_sim(nb::module_& m) {
  m.def(
      "cone_terminated",
      [](const Array2<float>& scans) {
        if (scans.shape(1) != static_cast<std::size_t>(sim::kNumRays))
          F1OPE_THROW(ShapeError, "python.E1115", "scans: expected N x 54, got ", scans.shape(0), "x", scans.shape(1));
        const sim::ScansXf s = to_eigen<sim::ScansXf>(scans);
        Eigen::Matrix<bool, Eigen::Dynamic, 1> out = sim::cone_terminated(s).matrix();
        return to_numpy(std::move(out));
      },
      nb::arg("scans"), "Eq. 3.5 safety cone on N normalised 54-ray scans (default cone) -> N flags");

  nb::class_<WorldBatch>(m, "World", "A batch of cars in one world (`sim` or `real`) on one map")
      .def(
          "__init__",
          [](WorldBatch* self, const std::string& yaml, const MapHandle& track, int n_cars) {
            if (n_cars < 1) F1OPE_THROW(ConfigError, "python.E1111", "World: n_cars = ", n_cars, ": must be >= 1");
            new (self) WorldBatch();
            self->config = sim::load_world_config(yaml);
            self->map = track.map;
            for (int i = 0; i < n_cars; ++i) self->cars.push_back(sim::make_world(self->config, track.map));
          },
          nb::arg("yaml"), nb::arg("map"), nb::arg("n_cars") = 1,
          "World YAML (worlds/sim.yaml, worlds/real.yaml) on a map, with n_cars independent cars")
      .def_prop_ro("n_cars", [](const WorldBatch& w) { return w.cars.size(); })
      .def_prop_ro("max_steps", [](const WorldBatch& w) { return w.config.max_steps; })
      .def_prop_ro("type", [](const WorldBatch& w) { return w.config.type == sim::WorldType::kSim ? "sim" : "real"; })
      .def(
          "reset",
          [](WorldBatch& w, const Array2<double>& poses, const Array1<double>& v0, const Array1<std::uint64_t>& seeds) {
            const std::size_t n = w.cars.size();
            if (poses.shape(0) != n || poses.shape(1) != 3 || v0.shape(0) != n || seeds.shape(0) != n)
              F1OPE_THROW(ShapeError, "python.E1112", "World.reset: poses ", poses.shape(0), "x", poses.shape(1),
                          ", v0 ", v0.shape(0), ", seeds ", seeds.shape(0), ": expected ", n, "x3, ", n, ", ", n);
            const PosesX p = to_eigen<PosesX>(poses);
            const Eigen::VectorXd v = to_eigen<Eigen::VectorXd>(v0);
            const auto s = seeds.view();
            std::vector<std::uint64_t> sd(n);
            for (std::size_t i = 0; i < n; ++i) sd[i] = s(i);
            {
              nb::gil_scoped_release unlocked;
#pragma omp parallel for schedule(static)
              for (long long i = 0; i < static_cast<long long>(n); ++i)
                w.cars[static_cast<std::size_t>(i)]->reset(Pose2{p(i, 0), p(i, 1), p(i, 2)}, v(i),
                                                           sd[static_cast<std::size_t>(i)]);
              observe_all(w);
            }
            return obs_dict(w.last);
          },
          nb::arg("poses"), nb::arg("v0"), nb::arg("seeds"),
          "Places car i at poses[i] (x, y, theta) with speed v0[i], clock 0, noise streams from seeds[i]; returns "
          "the first observations (Table 3.1 dict)")
      .def(
          "step",
          [](WorldBatch& w, const Array2<double>& targets) {
            const std::size_t n = w.cars.size();
            if (targets.shape(0) != n || targets.shape(1) != 2)
              F1OPE_THROW(ShapeError, "python.E1112", "World.step: targets ", targets.shape(0), "x", targets.shape(1),
                          ": expected ", n, "x2 absolute [steer rad, speed m/s]");
            const Eigen::MatrixXd t = to_eigen<Eigen::MatrixXd>(targets);
            Eigen::Matrix<bool, Eigen::Dynamic, 1> collision(static_cast<Eigen::Index>(n));
            Eigen::VectorXd t_emit(static_cast<Eigen::Index>(n)), t_end(static_cast<Eigen::Index>(n));
            PosesX true_pose(static_cast<Eigen::Index>(n), 3);
            {
              nb::gil_scoped_release unlocked;
#pragma omp parallel for schedule(static)
              for (long long i = 0; i < static_cast<long long>(n); ++i) {
                sim::World& car = *w.cars[static_cast<std::size_t>(i)];
                const sim::StepOutcome o = car.step(t(i, 0), t(i, 1));
                collision(i) = o.collision;
                t_emit(i) = o.t_emit;
                t_end(i) = o.t_end;
                const sim::StState& x = car.true_state();
                true_pose.row(i) << x(0), x(1), x(4);
              }
              observe_all(w);
            }
            nb::dict info;
            info["collision"] = to_numpy(std::move(collision));
            info["t_emit"] = to_numpy(std::move(t_emit));
            info["t_end"] = to_numpy(std::move(t_end));
            info["true_pose"] = to_numpy(std::move(true_pose));
            info["cone_terminated"] = to_numpy(Eigen::Matrix<bool, Eigen::Dynamic, 1>(sim::cone_terminated(w.last.scans).matrix()));
            return nb::make_tuple(obs_dict(w.last), info);
          },
          nb::arg("targets"),
          "Submits absolute targets (n_cars x 2) and advances every car one agent period; returns (observations, "
          "info) with collision, emission/end times, true poses and the Eq. 3.5 cone flags of the new scans");
}

}  // namespace f1ope::python
