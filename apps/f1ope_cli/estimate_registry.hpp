// Method registry of `f1ope_cli estimate`. Each estimator family registers named methods (the
// --method value) with a function computing one target agent's estimate from an EstimateContext:
//   F1OPE_REGISTER_ESTIMATE_METHOD("fqe-dd", [](f1ope::cli::EstimateContext& ctx) { ...; return out; });
// in its own apps/f1ope_cli/cmd_estimate_<family>.cpp (static registration; the registry is a
// function-local static, so the order of static initialisation does not matter). The IS family
// is registered in cmd_estimate.cpp. Method-specific settings come through the generic
// `--param key=value` option (EstimateArgs::params), so new methods need no new CLI flags.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <functional>
#include <map>
#include <set>
#include <string>
#include <utility>
#include <vector>

#include "f1ope/agents/stochastic_agent.hpp"
#include "f1ope/data/dataset.hpp"
#include "f1ope/eval/metrics.hpp"
#include "f1ope/ope/start_groups.hpp"

namespace f1ope::cli {

/// Parsed `estimate` flags.
struct EstimateArgs {
  std::string method, data, eval, reward, variant = "equations", logprob_clip, out, diagnostics, dump_weights, map;
  std::string world;  ///< --world YAML: world of the simulation baseline (empty: built-in sim world)
  std::string model;  ///< --model FILE (model-based / FQE / DR methods)
  std::vector<std::string> targets;
  bool all_eval = false;
  double gamma = data::kDefaultGamma;
  int bootstrap = 0;
  std::uint64_t seed = 0;
  double level = 0.95;
  double radius = 1.0;
  int min_group = 5;
  std::string group_fallback = "error";
  int t_start = 15;
  std::map<std::string, std::string> params;  ///< --param key=value (method-specific settings)
};

/// Everything a method needs for one target agent.
struct EstimateContext {
  const EstimateArgs& args;
  const data::Dataset& train;
  const data::Dataset& eval;
  std::string target;
  const agents::StochasticAgent& agent;
  data::Reward reward;
  std::vector<ope::RowSet> groups;  ///< per eval start of the target: training trajectory numbers (§4.3.6)
  Eigen::MatrixXd eval_starts;      ///< per eval start: (x, y) [m]
  Eigen::MatrixXd target_log_prob;  ///< N_train x 2 per-dim log pi_target(a_t | s_t) on the training rows
};

/// One agent's result.
struct AgentOutput {
  eval::AgentEstimateEntry entry;  ///< goes to --out
  std::string diagnostics_csv;     ///< rows for --diagnostics (may be empty)
  std::string weights_csv;         ///< rows for --dump-weights (may be empty)
};

using EstimateMethodFn = std::function<AgentOutput(EstimateContext&)>;

inline std::map<std::string, EstimateMethodFn>& estimate_method_registry() {
  static std::map<std::string, EstimateMethodFn> registry;
  return registry;
}

struct EstimateMethodRegistrar {
  EstimateMethodRegistrar(const std::string& name, EstimateMethodFn fn) {
    estimate_method_registry()[name] = std::move(fn);
  }
};

/// Methods that use neither the start groups nor the target log-probs on the training data
/// (EstimateContext::groups / target_log_prob; e.g. mb, simulation, fqe). `estimate` skips
/// building them for these methods and does not need --data for them (ctx.train is empty), so a failing start grouping (cli.E508) or NaN training
/// log-probs (cli.E509) cannot block them; both fields are empty in their context.
inline std::set<std::string>& estimate_methods_without_is_inputs() {
  static std::set<std::string> names;
  return names;
}

struct EstimateMethodWithoutIsInputs {
  explicit EstimateMethodWithoutIsInputs(const std::string& name) { estimate_methods_without_is_inputs().insert(name); }
};

}  // namespace f1ope::cli

#define F1OPE_ESTIMATE_CONCAT2(a, b) a##b
#define F1OPE_ESTIMATE_CONCAT(a, b) F1OPE_ESTIMATE_CONCAT2(a, b)
/// Registers an `estimate --method NAME` implementation.
#define F1OPE_REGISTER_ESTIMATE_METHOD(name, fn)                                                            \
  static ::f1ope::cli::EstimateMethodRegistrar F1OPE_ESTIMATE_CONCAT(f1ope_estimate_method_, __LINE__)(name, \
                                                                                                      fn)
/// Marks a registered method as not using the IS inputs (see estimate_methods_without_is_inputs).
#define F1OPE_ESTIMATE_METHOD_WITHOUT_IS_INPUTS(name)                                            \
  static ::f1ope::cli::EstimateMethodWithoutIsInputs F1OPE_ESTIMATE_CONCAT(f1ope_estimate_no_is_, \
                                                                           __LINE__)(name)
