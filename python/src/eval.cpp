// f1ope._core.eval: the §5.1 metrics (eval/metrics.hpp) on plain arrays.
#include <nanobind/stl/optional.h>
#include <nanobind/stl/string.h>
#include <nanobind/stl/vector.h>

#include <optional>
#include <string>

#include "common.hpp"
#include "f1ope/eval/metrics.hpp"

namespace f1ope::python {

void bind_eval(nb::module_& m) {
  m.def(
      "spearman",
      [](const Array1<double>& truth, const Array1<double>& estimate) {
        return eval::spearman(to_eigen<Eigen::VectorXd>(truth), to_eigen<Eigen::VectorXd>(estimate));
      },
      nb::arg("truth"), nb::arg("estimate"),
      "Spearman rank correlation (average ranks for ties, as scipy); None when undefined (constant input).");
  m.def(
      "regret_at_1",
      [](const Array1<double>& truth, const Array1<double>& estimate) {
        return eval::regret_at_1(to_eigen<Eigen::VectorXd>(truth), to_eigen<Eigen::VectorXd>(estimate));
      },
      nb::arg("truth"), nb::arg("estimate"), "Regret@1 (Eq. 5.3-5.4), absolute, in return units.");
  m.def(
      "mae",
      [](const Array1<double>& truth, const Array1<double>& estimate) {
        return eval::mean_absolute_error(to_eigen<Eigen::VectorXd>(truth), to_eigen<Eigen::VectorXd>(estimate));
      },
      nb::arg("truth"), nb::arg("estimate"), "Mean absolute error (Eq. 5.5).");
}

}  // namespace f1ope::python
