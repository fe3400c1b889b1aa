// f1ope._core: the extension module of the Python package. One submodule per library module
// (map, sim, agents, data, nn, ope, eval), bound in python/src/<module>.cpp; the public Python
// API (python/f1ope/*.py) is a thin layer over these.
#include <nanobind/nanobind.h>
#include <nanobind/stl/string.h>

#include <string>

#include "common.hpp"
#include "f1ope/core/version.hpp"

#ifdef _OPENMP
#include <omp.h>
#endif

NB_MODULE(_core, m) {
  namespace nb = nanobind;
  using namespace f1ope::python;
  m.doc() = "f1ope C++ library bindings (use the f1ope package, not this module)";
  m.def("version", [] { return std::string(f1ope::version()); }, "Library version, e.g. '0.1.0'.");
  m.def(
      "set_num_threads",
      [](int n) {
#ifdef _OPENMP
        if (n > 0) omp_set_num_threads(n);
#endif
      },
      nb::arg("n"), "OpenMP threads of the library's parallel loops (like OMP_NUM_THREADS / the CLI's --jobs).");
  m.def(
      "get_num_threads",
      [] {
#ifdef _OPENMP
        return omp_get_max_threads();
#else
        return 1;
#endif
      },
      "OpenMP threads the library's parallel loops use.");
  bind_errors(m);
  nb::module_ map = m.def_submodule("map", "Maps, tracks, lidar");
  bind_map(map);
  nb::module_ sim = m.def_submodule("sim", "Worlds and vehicles");
  bind_sim(sim);
  nb::module_ agents = m.def_submodule("agents", "Stochastic FTG / Pure Pursuit agents");
  bind_agents(agents);
  nb::module_ data = m.def_submodule("data", "Datasets");
  bind_data(data);
  nb::module_ nn = m.def_submodule("nn", "Dynamics models, FQE models, training");
  bind_nn(nn);
  nb::module_ ope = m.def_submodule("ope", "Importance sampling and start groups");
  bind_ope(ope);
  nb::module_ eval = m.def_submodule("eval", "Metrics, methods, benchmark");
  bind_eval(eval);
}
