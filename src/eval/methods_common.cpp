#include <algorithm>
#include <cmath>
#include <iomanip>
#include <sstream>

#include "f1ope/agents/agent_spec.hpp"
#include "f1ope/agents/policy_family.hpp"
#include "f1ope/core/error.hpp"
#include "f1ope/data/dataset_map.hpp"
#include "methods_internal.hpp"

namespace f1ope::eval::detail {

SettingSpec param_spec(std::string key, SettingType type, std::string default_value, double min, double max,
                       std::string doc) {
  SettingSpec s;
  s.key = std::move(key);
  s.type = type;
  s.default_value = std::move(default_value);
  s.min = min;
  s.max = max;
  s.doc = std::move(doc);
  return s;
}

SettingSpec seeds_spec(const std::string& key) {
  SettingSpec s = param_spec(key, SettingType::kIntList, "", 0, 1.8446744073709552e19,
                             "seeds of this family's jobs, replacing `seeds` (\"\" = `seeds`)");
  s.in_cache_key = false;
  return s;
}

std::vector<SettingSpec> settings_of(const std::vector<std::string>& keys, std::vector<SettingSpec> more) {
  std::vector<SettingSpec> out;
  for (const auto& k : keys) out.push_back(common_setting(k));
  for (auto& s : more) out.push_back(std::move(s));
  return out;
}

std::optional<ope::LogProbClip> parse_logprob_clip(const std::string& text) {
  if (text.empty()) return std::nullopt;
  const auto comma = text.find(',');
  double v[2] = {0, 0};
  bool ok = comma != std::string::npos && text.find(',', comma + 1) == std::string::npos;
  const std::string parts[2] = {ok ? text.substr(0, comma) : "", ok ? text.substr(comma + 1) : ""};
  for (int i = 0; ok && i < 2; ++i) {
    std::size_t used = 0;
    try {
      v[i] = std::stod(parts[i], &used);
    } catch (const std::exception&) {
      used = 0;
    }
    ok = used != 0 && used == parts[i].size() && std::isfinite(v[i]);
  }
  if (!ok || !(v[0] < v[1]))
    F1OPE_THROW(ConfigError, "eval.E1506", "setting 'logprob_clip': '", text,
                "' must be 'lo,hi' with finite lo < hi (e.g. -7,2)");
  return ope::LogProbClip{v[0], v[1]};
}

Eigen::VectorXi trajectory_lengths(const data::Dataset& train) {
  const Eigen::Index n = train.num_trajectories();
  Eigen::VectorXi lengths(n);
  Eigen::Index row = 0;
  for (Eigen::Index i = 0; i < n; ++i) {
    const auto& info = train.trajectories[static_cast<std::size_t>(i)];
    if (info.start != row)
      F1OPE_THROW(ConfigError, "eval.E1507", "training data: trajectory ", i, " starts at row ", info.start,
                  ", expected ", row, " (rows must be stored trajectory after trajectory)");
    lengths(i) = static_cast<int>(info.length);
    row += info.length;
  }
  return lengths;
}

ArtifactStore& store_of(const BenchmarkInputs& in) {
  static ArtifactStore memory_only;
  if (in.artifacts) return *in.artifacts;
  // The process-wide store is keyed by the data hashes: inputs without them would collide.
  if (in.train_hash.empty() || in.data_hash.empty())
    F1OPE_THROW(ConfigError, "eval.E135", "benchmark inputs without data hashes (build them with load_inputs) "
                                         "need their own artifact store (BenchmarkInputs::artifacts)");
  return memory_only;
}

std::vector<std::string> job_targets(const BenchmarkInputs& in, const Job& job) {
  if (job.target == "all") {
    std::vector<std::string> t = in.eval.agent_names(data::AgentRole::kEval);
    if (t.empty()) F1OPE_THROW(ConfigError, "eval.E120", in.eval_path.string(), " has no agent with role 'eval'");
    return t;
  }
  if (in.eval.agent_index(job.target) < 0)
    F1OPE_THROW(ConfigError, "eval.E121", "target '", job.target, "': not an agent of ", in.eval_path.string());
  return {job.target};
}

std::shared_ptr<const map::TrackMap> benchmark_track(const BenchmarkInputs& in) {
  const std::string path = data::dataset_map_path(in.eval.meta, in.map_path, "benchmark");
  return store_of(in).get<map::TrackMap>("track:" + path,
                                         [&] { return data::load_dataset_map(in.eval.meta, path, "benchmark"); });
}

std::unique_ptr<agents::StochasticAgent> make_target_agent(const std::string& name,
                                                           const std::shared_ptr<const map::TrackMap>& track) {
  return agents::make_policy(name,
                             [&](const std::string& rl) -> const map::Raceline& { return track->raceline(rl); });
}

namespace {
const std::string* find_param(const BenchmarkConfig& cfg, const std::string& key) {
  const auto it = cfg.params.find(key);
  return it == cfg.params.end() ? nullptr : &it->second;
}
[[noreturn]] void bad(const std::string& key, const std::string& v, const char* what) {
  F1OPE_THROW(ConfigError, "eval.E131", "benchmark config 'params.", key, "': '", v, "' ", what);
}
}  // namespace

long long param_int(const BenchmarkConfig& cfg, const std::string& key, long long def, long long min_value) {
  const std::string* v = find_param(cfg, key);
  if (!v) return def;
  std::size_t used = 0;
  long long x = 0;
  try {
    x = std::stoll(*v, &used);
  } catch (const std::exception&) {
    used = 0;
  }
  if (used == 0 || used != v->size()) bad(key, *v, "is not an integer");
  if (x < min_value) bad(key, *v, ("must be >= " + std::to_string(min_value)).c_str());
  return x;
}

double param_double(const BenchmarkConfig& cfg, const std::string& key, double def) {
  const std::string* v = find_param(cfg, key);
  if (!v) return def;
  std::size_t used = 0;
  double x = 0;
  try {
    x = std::stod(*v, &used);
  } catch (const std::exception&) {
    used = 0;
  }
  if (used == 0 || used != v->size() || !std::isfinite(x) || x < 0) bad(key, *v, "is not a finite number >= 0");
  return x;
}

std::string param_string(const BenchmarkConfig& cfg, const std::string& key, const std::string& def) {
  const std::string* v = find_param(cfg, key);
  return v ? *v : def;
}

std::vector<int> param_widths(const BenchmarkConfig& cfg, const std::string& key, const std::vector<int>& def) {
  const std::string* v = find_param(cfg, key);
  if (!v) return def;
  std::vector<int> out;
  std::istringstream is(*v);
  std::string item;
  while (std::getline(is, item, ',')) {
    std::size_t used = 0;
    int w = 0;
    try {
      w = std::stoi(item, &used);
    } catch (const std::exception&) {
      used = 0;
    }
    if (used == 0 || used != item.size() || w < 1) bad(key, *v, "must list positive integer widths (e.g. 256,256)");
    out.push_back(w);
  }
  if (out.empty()) bad(key, *v, "must list positive integer widths (e.g. 256,256)");
  return out;
}

bool param_bool(const BenchmarkConfig& cfg, const std::string& key, bool def) {
  const std::string* v = find_param(cfg, key);
  if (!v) return def;
  if (*v != "true" && *v != "false") bad(key, *v, "must be true|false");
  return *v == "true";
}

std::string fmt17(double v) {
  std::ostringstream os;
  os << std::setprecision(17) << v;
  return os.str();
}

std::string join_ints(const std::vector<int>& v) {
  std::string s;
  for (int x : v) s += (s.empty() ? "" : ",") + std::to_string(x);
  return s;
}

}  // namespace f1ope::eval::detail
