// Internal glue of the registered methods (methods_is.cpp, methods_mb.cpp, methods_fqe.cpp,
// methods_common.cpp): their registration into the method registry (registry.hpp) and shared
// helpers.
#pragma once

#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "f1ope/agents/stochastic_agent.hpp"
#include "f1ope/eval/benchmark.hpp"
#include "f1ope/eval/registry.hpp"
#include "f1ope/map/track_map.hpp"
#include "f1ope/ope/trajectory_batch.hpp"

namespace f1ope::eval::detail {

/// The built-in methods of each file, in thesis order (called once by the registry).
void add_is_methods(std::vector<MethodInfo>& out);
void add_mb_methods(std::vector<MethodInfo>& out);
void add_fqe_methods(std::vector<MethodInfo>& out);

/// A params.* setting declaration (SettingSpec with param = true).
SettingSpec param_spec(std::string key, SettingType type, std::string default_value, double min, double max,
                       std::string doc);
/// A seeds list params.<key> (int list, not in the cache key: each job's seed is).
SettingSpec seeds_spec(const std::string& key);
/// The common settings `keys` (registry common_settings()) followed by `more`.
std::vector<SettingSpec> settings_of(const std::vector<std::string>& keys, std::vector<SettingSpec> more = {});

/// "lo,hi" -> the clip; "" -> none. ConfigError (eval.E1506) on another text.
std::optional<ope::LogProbClip> parse_logprob_clip(const std::string& text);
/// Lengths of the training trajectories (stored one after another: ConfigError eval.E1507 otherwise).
Eigen::VectorXi trajectory_lengths(const data::Dataset& train);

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
