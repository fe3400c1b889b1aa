// Internal glue of the benchmark's model methods (methods_mb.cpp, methods_fqe.cpp,
// methods_common.cpp): registration into the library registry and shared helpers.
#pragma once

#include <map>
#include <memory>
#include <string>
#include <vector>

#include "f1ope/agents/stochastic_agent.hpp"
#include "f1ope/eval/benchmark.hpp"
#include "f1ope/map/track_map.hpp"

namespace f1ope::eval::detail {

void register_mb_methods(std::map<std::string, MethodFn>& fns);
void register_fqe_methods(std::map<std::string, MethodFn>& fns);

/// Throws ConfigError (eval.E130) on a params.* key with a method-family prefix that no method
/// knows (typos must not silently fall back to defaults).
void validate_params(const BenchmarkConfig& cfg);

/// in.artifacts, else a process-wide memory-only store.
ArtifactStore& store_of(const BenchmarkInputs& in);
/// Target names of a job (ConfigError eval.E120 without eval agents, eval.E121 for an unknown target).
std::vector<std::string> job_targets(const BenchmarkInputs& in, const Job& job);
/// The map of the rollouts / ray casts (in.map_path, else the eval file's), loaded once per path.
std::shared_ptr<const map::TrackMap> benchmark_track(const BenchmarkInputs& in);
/// A target agent; Pure Pursuit racelines from `track`.
std::unique_ptr<agents::StochasticAgent> make_target_agent(const std::string& name,
                                                           const std::shared_ptr<const map::TrackMap>& track);

/// params.<key> parsed (default when absent); ConfigError (eval.E131) naming the key otherwise.
long long param_int(const BenchmarkConfig& cfg, const std::string& key, long long def, long long min_value);
double param_double(const BenchmarkConfig& cfg, const std::string& key, double def);
std::string param_string(const BenchmarkConfig& cfg, const std::string& key, const std::string& def);
std::vector<int> param_widths(const BenchmarkConfig& cfg, const std::string& key, const std::vector<int>& def);
bool param_bool(const BenchmarkConfig& cfg, const std::string& key, bool def);

std::string fmt17(double v);
std::string join_ints(const std::vector<int>& v);

}  // namespace f1ope::eval::detail
