// f1ope._core.ope: the importance-sampling family of §2.4.3 / §4.3 on plain arrays, start groups
// (§4.3.6) and the agent-level average with bootstrap CIs, exactly the library functions the CLI
// calls (ope/is/estimators.hpp, ope/is/evaluation.hpp, ope/start_groups.hpp).
#include <nanobind/stl/optional.h>
#include <nanobind/stl/string.h>
#include <nanobind/stl/vector.h>

#include <chrono>
#include <optional>
#include <string>
#include <vector>

#include "common.hpp"
#include "f1ope/ope/is/estimators.hpp"
#include "f1ope/ope/is/evaluation.hpp"
#include "f1ope/ope/start_groups.hpp"
#include "f1ope/ope/trajectory_batch.hpp"

namespace f1ope::python {
namespace {

namespace is = ope::is;

/// T(i) of an n x H alive mask: alive(i, t) marks the valid steps t <= T(i) of row i, a
/// non-empty prefix of the row (Eq. 4.14's "not yet terminated").
Eigen::VectorXi termination_from_alive(const Array2<bool>& alive) {
  const std::size_t n = alive.shape(0), h = alive.shape(1);
  Eigen::VectorXi T(static_cast<Eigen::Index>(n));
  const auto av = alive.view();
  for (std::size_t i = 0; i < n; ++i) {
    std::size_t len = 0;
    while (len < h && av(i, len)) ++len;
    for (std::size_t t = len; t < h; ++t)
      if (av(i, t))
        F1OPE_THROW(ConfigError, "python.E1102", "alive[", i, "]: step ", t, " is alive after the dead step ", len,
                    " (alive must be true for t <= T and false after)");
    if (len == 0)
      F1OPE_THROW(ConfigError, "python.E1103", "alive[", i, "]: no alive step (every trajectory has >= 1 step)");
    T(static_cast<Eigen::Index>(i)) = static_cast<int>(len - 1);
  }
  return T;
}

void check_same_shape(const char* what, std::size_t rows, std::size_t cols, const Array2<bool>& alive) {
  if (alive.shape(0) != rows || alive.shape(1) != cols)
    F1OPE_THROW(ShapeError, "python.E1101", what, " ", rows, "x", cols, ", alive ", alive.shape(0), "x", alive.shape(1),
                ": the arrays must have the same shape (trajectories x steps)");
}

/// The TrajectoryBatch of n x H arrays (conventions of ope/trajectory_batch.hpp).
ope::TrajectoryBatch batch_from_arrays(const Array2<double>& log_ratios, const Array2<bool>& alive,
                                       const Array2<double>* rewards, double gamma) {
  check_same_shape("log_ratios", log_ratios.shape(0), log_ratios.shape(1), alive);
  if (rewards) check_same_shape("rewards", rewards->shape(0), rewards->shape(1), alive);
  ope::TrajectoryBatch b;
  b.log_ratio = to_eigen<Eigen::MatrixXd>(log_ratios);
  b.rewards = rewards ? to_eigen<Eigen::MatrixXd>(*rewards) : Eigen::MatrixXd::Zero(b.log_ratio.rows(), b.log_ratio.cols());
  b.termination_index = termination_from_alive(alive);
  b.gamma = gamma;
  return b;
}

nb::dict result_dict(const is::EstimateResult& r) {
  nb::dict d;
  d["value"] = r.value;
  d["status"] = is::to_string(r.status);
  d["log_abs_value"] = r.log_abs_value;
  d["ess"] = r.ess;
  d["n"] = static_cast<long long>(r.n);
  d["degenerate_steps"] = r.degenerate_steps;
  return d;
}

std::vector<ope::RowSet> to_groups(const std::vector<std::vector<long long>>& groups, std::size_t n) {
  std::vector<ope::RowSet> out;
  out.reserve(groups.size());
  for (std::size_t g = 0; g < groups.size(); ++g) {
    ope::RowSet rows;
    rows.reserve(groups[g].size());
    for (long long r : groups[g]) {
      if (r < 0 || static_cast<std::size_t>(r) >= n)
        F1OPE_THROW(ConfigError, "python.E1104", "groups[", g, "]: row ", r, " outside [0, ", n, ")");
      rows.push_back(static_cast<Eigen::Index>(r));
    }
    if (rows.empty()) F1OPE_THROW(ConfigError, "python.E1104", "groups[", g, "]: empty start group");
    out.push_back(std::move(rows));
  }
  return out;
}

nb::dict is_estimate(const std::string& method, const Array2<double>& log_ratios, const Array2<bool>& alive,
                     const Array2<double>& rewards, double gamma, const std::string& variant, int t_start,
                     const std::optional<std::vector<std::vector<long long>>>& groups, int bootstrap,
                     std::uint64_t seed, double level) {
  const is::Method m = is::parse_method(method);
  is::Options opt;
  opt.variant = is::parse_variant(variant);
  opt.mean_t_start = t_start;
  const ope::TrajectoryBatch batch = batch_from_arrays(log_ratios, alive, &rewards, gamma);
  if (!groups) {
    if (bootstrap > 0)
      F1OPE_THROW(ConfigError, "python.E1105", "bootstrap=", bootstrap,
                  " needs groups= (the CI resamples trajectories within start groups, §4.3.6)");
    is::EstimateResult r;
    const auto t0 = std::chrono::steady_clock::now();
    {
      nb::gil_scoped_release unlocked;
      r = is::estimate(m, batch, opt);
    }
    nb::dict d = result_dict(r);
    d["compute_seconds"] = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    return d;
  }
  const std::vector<ope::RowSet> rows = to_groups(*groups, static_cast<std::size_t>(batch.size()));
  std::optional<ope::BootstrapOptions> boot;
  if (bootstrap > 0) boot = ope::BootstrapOptions{bootstrap, seed, level};
  is::AgentEstimate a;
  const auto t0 = std::chrono::steady_clock::now();
  {
    nb::gil_scoped_release unlocked;
    a = is::estimate_agent(m, batch, rows, opt, boot);
  }
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  nb::dict d;
  d["compute_seconds"] = seconds;  // the library call alone (bench/python_overhead.py)
  d["value"] = a.value;
  d["status"] = is::to_string(a.status);
  d["n_starts"] = a.n_starts;
  d["n_excluded"] = a.n_excluded;
  nb::list per_start;
  for (const auto& r : a.per_start) per_start.append(result_dict(r));
  d["per_start"] = per_start;
  if (a.bootstrap) {
    d["ci_low"] = a.bootstrap->ci_low;
    d["ci_high"] = a.bootstrap->ci_high;
    d["std"] = a.bootstrap->std;
    d["n_failed"] = a.bootstrap->n_failed;
    d["samples"] = to_numpy(Eigen::VectorXd(a.bootstrap->samples));
  }
  return d;
}

}  // namespace

void bind_ope(nb::module_& m) {
  std::vector<std::string> names;
  for (is::Method x : is::all_methods()) names.push_back(is::to_string(x));
  m.attr("IS_METHODS") = names;
  m.def("is_estimate", &is_estimate, nb::arg("method"), nb::arg("log_ratios"), nb::arg("alive"), nb::arg("rewards"),
        nb::arg("gamma"), nb::arg("variant"), nb::arg("t_start"), nb::arg("groups").none(), nb::arg("bootstrap"),
        nb::arg("seed"), nb::arg("level"),
        "One IS estimate (ope/is/estimators.hpp) of an n x H batch; with groups, the §4.3.6 mean over "
        "start groups (and a bootstrap CI when bootstrap > 0).");
  m.def(
      "cumulative_log_ratio",
      [](const Array2<double>& log_ratios, const Array2<bool>& alive) {
        return to_numpy(is::cumulative_log_ratio(batch_from_arrays(log_ratios, alive, nullptr, 0.99)));
      },
      nb::arg("log_ratios"), nb::arg("alive"),
      "Cumulative log-ratios c(i,t) (n x H) with the constant extension after T (Fig. 4.1).");
  m.def(
      "step_diagnostics",
      [](const Array2<double>& log_ratios, const Array2<bool>& alive, const std::string& variant) {
        const is::StepDiagnostics d =
            is::step_diagnostics(batch_from_arrays(log_ratios, alive, nullptr, 0.99), is::parse_variant(variant));
        nb::dict out;
        out["n_alive"] = to_numpy(Eigen::VectorXi(d.n_alive));
        out["ess_alive"] = to_numpy(Eigen::VectorXd(d.ess_alive));
        out["ess_constant"] = to_numpy(Eigen::VectorXd(d.ess_constant));
        out["alive_mass"] = to_numpy(Eigen::VectorXd(d.alive_mass));
        out["hazard"] = to_numpy(Eigen::VectorXd(d.hazard));
        out["survival"] = to_numpy(Eigen::VectorXd(d.survival));
        return out;
      },
      nb::arg("log_ratios"), nb::arg("alive"), nb::arg("variant"),
      "Per-step diagnostics t = 0..max T: n_alive, ESS, alive mass, hazard h_t and survival S_t (Eq. 4.16).");
  m.def(
      "start_groups",
      [](const Array2<double>& train_starts, const Array2<double>& eval_starts, double radius, int min_size,
         const std::string& fallback) {
        ope::StartGroupOptions o;
        o.radius = radius;
        o.min_size = min_size;
        if (fallback == "error")
          o.fallback = ope::GroupFallback::kError;
        else if (fallback == "nearest")
          o.fallback = ope::GroupFallback::kNearest;
        else
          F1OPE_THROW(ConfigError, "python.E1106", "fallback '", fallback, "': must be error|nearest");
        const Eigen::MatrixXd tr = to_eigen<Eigen::MatrixXd>(train_starts);
        const Eigen::MatrixXd ev = to_eigen<Eigen::MatrixXd>(eval_starts);
        std::vector<ope::RowSet> groups;
        {
          nb::gil_scoped_release unlocked;
          groups = ope::group_by_start(tr, ev, o);
        }
        nb::list out;
        for (auto& g : groups) {
          Eigen::Matrix<long long, Eigen::Dynamic, 1> v(static_cast<Eigen::Index>(g.size()));
          for (std::size_t k = 0; k < g.size(); ++k) v(static_cast<Eigen::Index>(k)) = static_cast<long long>(g[k]);
          out.append(to_numpy(std::move(v)));
        }
        return out;
      },
      nb::arg("train_starts"), nb::arg("eval_starts"), nb::arg("radius"), nb::arg("min_size"), nb::arg("fallback"),
      "Training-trajectory rows starting within `radius` of each evaluation start (§4.3.6).");
}

}  // namespace f1ope::python
