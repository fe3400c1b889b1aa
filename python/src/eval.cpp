// f1ope._core.eval: the §5.1 metrics (eval/metrics.hpp) on plain arrays, and every benchmark
// method by name through the library's method dispatch (eval::run_method, eval/benchmark.hpp): the
// function `f1ope_cli benchmark` runs for each job, so a Python estimate equals the benchmark's.
#include <nanobind/stl/optional.h>
#include <nanobind/stl/string.h>
#include <nanobind/stl/vector.h>

#include <optional>
#include <string>

#include "common.hpp"
#include "f1ope/core/hash.hpp"
#include "f1ope/data/hdf5_io.hpp"
#include "f1ope/eval/artifacts.hpp"
#include "f1ope/eval/benchmark.hpp"
#include "f1ope/eval/job_cache.hpp"
#include "f1ope/eval/metrics.hpp"

namespace f1ope::python {
namespace {

nb::dict entry_dict(const eval::AgentEstimateEntry& e) {
  nb::dict d;
  d["mean"] = e.mean;
  d["std"] = e.std;
  d["ci_low"] = e.ci_low ? nb::cast(*e.ci_low) : nb::none();
  d["ci_high"] = e.ci_high ? nb::cast(*e.ci_high) : nb::none();
  d["n_starts"] = e.n_starts;
  d["n_excluded"] = e.n_excluded;
  d["status"] = e.status;
  if (e.log_abs_value) d["log_abs_value"] = *e.log_abs_value;
  return d;
}

/// The job inputs of two dataset files, hashed as eval::load_inputs hashes a data directory (no
/// ground truth: estimates only).
eval::BenchmarkInputs dataset_inputs(const std::string& train, const std::string& eval_path, const std::string& map,
                                     const std::string& models) {
  eval::BenchmarkInputs in;
  in.train_path = train;
  in.eval_path = eval_path;
  in.train = data::read_dataset(train);
  in.eval = data::read_dataset(eval_path);
  in.map_path = map;
  in.train_hash = hash_file_content(in.train_path);
  in.data_hash = eval::cache_key({in.train_hash, hash_file_content(in.eval_path), "", map});
  in.artifacts = std::make_shared<eval::ArtifactStore>(models);
  return in;
}

/// One benchmark job per target agent (eval::run_method), settings as `benchmark --set` pairs.
nb::dict estimate(const std::string& method, const std::string& train, const std::string& eval_path,
                  const std::vector<std::string>& targets, const std::string& reward,
                  const std::vector<std::string>& overrides, std::uint64_t seed, const std::string& map,
                  const std::string& models) {
  eval::BenchmarkConfig cfg;
  for (const std::string& kv : overrides) eval::apply_override(cfg, kv);
  const std::string reward_name = data::reward_name(data::parse_reward(reward));
  std::vector<eval::AgentEstimateEntry> entries;
  {
    nb::gil_scoped_release unlocked;
    const eval::BenchmarkInputs in = dataset_inputs(train, eval_path, map, models);
    // No targets: one job over every evaluation agent, as the benchmark's target "all".
    const std::vector<std::string> names = targets.empty() ? std::vector<std::string>{"all"} : targets;
    for (const std::string& name : names) {
      const eval::EstimatesFile one = eval::run_method(in, cfg, eval::Job{method, reward_name, name, seed});
      entries.insert(entries.end(), one.agents.begin(), one.agents.end());
    }
  }
  nb::dict out;
  for (const auto& e : entries) out[e.agent.c_str()] = entry_dict(e);
  return out;
}

}  // namespace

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
  m.def("estimate", &estimate, nb::arg("method"), nb::arg("train"), nb::arg("eval"), nb::arg("targets"),
        nb::arg("reward"), nb::arg("overrides"), nb::arg("seed"), nb::arg("map"), nb::arg("models"),
        "Estimates of target agents by a benchmark method (eval::run_method), one job per target");
  m.def(
      "methods",
      [] {
        nb::list out;
        for (const std::string& name : eval::benchmark_methods()) {
          nb::dict d;
          d["name"] = name;
          d["family"] = eval::method_family(name);
          out.append(d);
        }
        return out;
      },
      "Every method the benchmark dispatches, with its thesis family (§5.3)");
}

}  // namespace f1ope::python
