#include <algorithm>
#include <cmath>
#include <iomanip>
#include <sstream>

#include "f1ope/agents/agent_spec.hpp"
#include "f1ope/core/error.hpp"
#include "f1ope/data/dataset_map.hpp"
#include "methods_internal.hpp"

namespace f1ope::eval::detail {

void validate_params(const BenchmarkConfig& cfg) {
  static const std::vector<std::string> known = {
      "mb_steps",   "mb_batch",          "mb_lr",          "mb_weight_decay",     "mb_hidden",
      "mb_seeds",   "rollout_horizon",   "rollout_batch",  "rollout_world",       "sim_world",
      "fqe_steps",  "fqe_batch",         "fqe_lr",         "fqe_weight_decay",    "fqe_hidden",
      "fqe_tau",    "fqe_n_actions",     "fqe_seeds",      "fqe_checkpoint_every", "fqe_features", "dr_n_next_actions",
      "dr_n_initial_actions", "dr_mask_next_value", "is_seeds"};
  for (const auto& [k, v] : cfg.params) {
    const bool prefixed = k.rfind("mb_", 0) == 0 || k.rfind("rollout_", 0) == 0 || k.rfind("sim_", 0) == 0 ||
                          k.rfind("fqe_", 0) == 0 || k.rfind("dr_", 0) == 0 || k.rfind("is_", 0) == 0;
    if (prefixed && std::find(known.begin(), known.end(), k) == known.end()) {
      std::string names;
      for (const auto& n : known) names += (names.empty() ? "" : ", ") + n;
      F1OPE_THROW(ConfigError, "eval.E130", "benchmark config 'params.", k, "': unknown setting (valid: ", names, ")");
    }
  }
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

std::shared_ptr<const sim::WorldConfig> world_artifact(const BenchmarkInputs& in, const std::string& path) {
  return store_of(in).get<sim::WorldConfig>("world:" + path, [&] {
    return std::make_shared<const sim::WorldConfig>(path.empty() ? sim::WorldConfig{} : sim::load_world_config(path));
  });
}

map::LidarConfig cast_lidar_config(const BenchmarkInputs& in, const BenchmarkConfig& cfg) {
  if (!cfg.world.empty()) return world_artifact(in, cfg.world)->lidar;
  return data::dataset_world(in.eval.meta, "").lidar;
}

std::shared_ptr<const map::TrackMap> benchmark_track(const BenchmarkInputs& in) {
  const std::string path = data::dataset_map_path(in.eval.meta, in.map_path, "benchmark");
  return store_of(in).get<map::TrackMap>("track:" + path,
                                         [&] { return data::load_dataset_map(in.eval.meta, path, "benchmark"); });
}

std::unique_ptr<agents::StochasticAgent> make_target_agent(const std::string& name,
                                                           const std::shared_ptr<const map::TrackMap>& track) {
  return agents::make_agent(agents::resolve_agent_spec(name),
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
