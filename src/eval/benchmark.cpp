#include "../core/yaml_checks.hpp"
#include "f1ope/eval/benchmark.hpp"

#include <omp.h>
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <atomic>
#include <deque>
#include <exception>
#include <iomanip>
#include <limits>
#include <memory>
#include <mutex>
#include <optional>
#include <sstream>
#include <thread>
#include <type_traits>

#include "f1ope/core/data_dir.hpp"
#include "f1ope/agents/agent_spec.hpp"
#include "f1ope/agents/policy_family.hpp"
#include "f1ope/agents/stochastic_agent.hpp"
#include "f1ope/core/error.hpp"
#include "f1ope/core/progress.hpp"
#include "f1ope/core/version.hpp"
#include "f1ope/data/dataset_map.hpp"
#include "f1ope/data/dataset_set.hpp"
#include "f1ope/data/ground_truth.hpp"
#include "f1ope/data/hdf5_io.hpp"
#include "f1ope/eval/method_names.hpp"
#include "f1ope/eval/registry.hpp"
#include "f1ope/eval/methods.hpp"
#include "f1ope/map/track_map.hpp"
#include "f1ope/ope/is/estimators.hpp"
#include "f1ope/ope/is/evaluation.hpp"
#include "f1ope/ope/start_groups.hpp"
#include "f1ope/ope/trajectory_batch.hpp"
#include "methods_internal.hpp"

namespace f1ope::eval {

AgentEstimateEntry to_estimate_entry(const std::string& agent, const ope::is::AgentEstimate& a) {
  AgentEstimateEntry e;
  e.agent = agent;
  e.mean = a.value;
  e.n_starts = a.n_starts;
  e.n_excluded = a.n_excluded;
  e.status = ope::is::to_string(a.status);
  if (a.status == ope::is::Status::kOverflow) {
    e.mean = std::numeric_limits<double>::infinity();
    double best = -std::numeric_limits<double>::infinity();
    for (const auto& r : a.per_start) best = std::max(best, r.log_abs_value);
    e.log_abs_value = best;
  }
  if (a.bootstrap) {
    e.std = a.bootstrap->std;
    e.ci_low = a.bootstrap->ci_low;
    e.ci_high = a.bootstrap->ci_high;
  }
  return e;
}


namespace fs = std::filesystem;

namespace {

std::string fmt17(double v) {
  std::ostringstream os;
  os << std::setprecision(17) << v;
  return os.str();
}

std::vector<std::string> split_list(const std::string& s) {
  std::vector<std::string> out;
  std::string item;
  std::istringstream is(s);
  while (std::getline(is, item, ',')) {
    const auto b = item.find_first_not_of(" \t");
    const auto e = item.find_last_not_of(" \t");
    if (b != std::string::npos) out.push_back(item.substr(b, e - b + 1));
  }
  return out;
}

template <class T>
T parse_scalar(const std::string& key, const std::string& v) {
  std::istringstream is(v);
  T out{};
  is >> out;
  // An unsigned value never wraps around: ">>" reads "-1" as 2^64 - 1.
  if (std::is_unsigned_v<T> && (v.empty() || v.find('-') != std::string::npos))
    F1OPE_THROW(ConfigError, "eval.E111", "benchmark config '", key, "': '", v, "' is not a non-negative integer");
  if (is.fail() || !is.eof())
    F1OPE_THROW(ConfigError, "eval.E111", "benchmark config '", key, "': '", v, "' is not a valid value");
  return out;
}

const std::vector<std::string>& config_keys() {
  static const std::vector<std::string> k = {
      "profile",   "methods",      "rewards", "seeds", "target", "gamma",        "variant",       "radius",
      "min_group", "group_fallback", "t_start", "bootstrap", "level", "logprob_clip", "model",  "world",
      "worlds",    "map",       "dataset_seed", "dataset_scale", "split_targets", "slurm_partition",
      "slurm_account", "slurm_qos", "slurm_flags"};
  return k;
}

std::string join(const std::vector<std::string>& v) {
  std::string s;
  for (const auto& x : v) s += (s.empty() ? "" : ", ") + x;
  return s;
}

// Sets one key from its text value (lists comma-separated).
void set_key(BenchmarkConfig& c, const std::string& key, const std::string& v) {
  if (key == "profile") {
    c.profile = v;
  } else if (key == "methods") {
    c.methods = split_list(v);
  } else if (key == "rewards") {
    c.rewards = split_list(v);
  } else if (key == "seeds") {
    c.seeds.clear();
    for (const auto& s : split_list(v)) c.seeds.push_back(parse_scalar<std::uint64_t>("seeds", s));
  } else if (key == "target") {
    if (v.empty()) F1OPE_THROW(ConfigError, "eval.E111", "benchmark config 'target': empty");
    c.target = v;
  } else if (key == "gamma") {
    c.gamma = parse_scalar<double>(key, v);
    if (!(c.gamma > 0.0 && c.gamma <= 1.0))
      F1OPE_THROW(ConfigError, "eval.E111", "benchmark config 'gamma': ", v, " must be in (0, 1]");
  } else if (key == "variant") {
    (void)ope::is::parse_variant(v);
    c.variant = v;
  } else if (key == "radius") {
    c.radius = parse_scalar<double>(key, v);
    if (!(c.radius > 0.0)) F1OPE_THROW(ConfigError, "eval.E111", "benchmark config 'radius': ", v, " must be > 0");
  } else if (key == "min_group") {
    c.min_group = parse_scalar<int>(key, v);
    if (c.min_group < 1) F1OPE_THROW(ConfigError, "eval.E111", "benchmark config 'min_group': ", v, " must be >= 1");
  } else if (key == "group_fallback") {
    if (v != "error" && v != "nearest")
      F1OPE_THROW(ConfigError, "eval.E111", "benchmark config 'group_fallback': '", v, "' must be error|nearest");
    c.group_fallback = v;
  } else if (key == "t_start") {
    c.t_start = parse_scalar<int>(key, v);
    if (c.t_start < 0) F1OPE_THROW(ConfigError, "eval.E111", "benchmark config 't_start': ", v, " must be >= 0");
  } else if (key == "bootstrap") {
    c.bootstrap = parse_scalar<int>(key, v);
    if (c.bootstrap < 0 || c.bootstrap > kMaxBootstrap)
      F1OPE_THROW(ConfigError, "eval.E111", "benchmark config 'bootstrap': ", v, " must be in [0, ", kMaxBootstrap, "]");
  } else if (key == "level") {
    c.level = parse_scalar<double>(key, v);
    if (!(c.level > 0.0 && c.level < 1.0))
      F1OPE_THROW(ConfigError, "eval.E111", "benchmark config 'level': ", v, " must be in (0, 1)");
  } else if (key == "logprob_clip") {
    (void)detail::parse_logprob_clip(v);
    c.logprob_clip = v;
  } else if (key == "model") {
    c.model = v;
  } else if (key == "world") {
    c.world = v;
  } else if (key == "worlds") {
    c.worlds = split_list(v);
  } else if (key == "map") {
    c.map = v;
  } else if (key == "dataset_seed") {
    c.dataset_seed = parse_scalar<std::uint64_t>(key, v);
  } else if (key == "dataset_scale") {
    c.dataset_scale = parse_scalar<double>(key, v);
    if (!(c.dataset_scale > 0.0))
      F1OPE_THROW(ConfigError, "eval.E111", "benchmark config 'dataset_scale': ", v, " must be > 0");
  } else if (key == "split_targets") {
    if (v != "true" && v != "false")
      F1OPE_THROW(ConfigError, "eval.E111", "benchmark config 'split_targets': '", v, "' must be true|false");
    c.split_targets = v == "true";
  } else if (key == "slurm_partition") {
    c.slurm_partition = v;
  } else if (key == "slurm_account") {
    c.slurm_account = v;
  } else if (key == "slurm_qos") {
    c.slurm_qos = v;
  } else if (key == "slurm_flags") {
    c.slurm_flags = split_list(v);
  } else if (key.rfind("params.", 0) == 0 && key.size() > 7) {
    c.params[key.substr(7)] = v;
  } else {
    F1OPE_THROW(ConfigError, "eval.E111", "benchmark config: unknown key '", key, "'",
                did_you_mean(key, config_keys()), " (valid: ", join(config_keys()), ", params.<key>)");
  }
}

std::string yaml_text(const YAML::Node& n, const std::string& key) {
  if (n.IsScalar()) return n.as<std::string>();
  if (n.IsSequence()) {
    std::string s;
    for (const auto& e : n) {
      if (!e.IsScalar()) F1OPE_THROW(ConfigError, "eval.E111", "benchmark config '", key, "': list of scalars expected");
      s += (s.empty() ? "" : ",") + e.as<std::string>();
    }
    return s;
  }
  F1OPE_THROW(ConfigError, "eval.E111", "benchmark config '", key, "': scalar or list expected");
}

Eigen::MatrixXd trajectory_starts(const data::Dataset& ds, const std::vector<Eigen::Index>& traj) {
  Eigen::MatrixXd s(static_cast<Eigen::Index>(traj.size()), 2);
  for (std::size_t k = 0; k < traj.size(); ++k) {
    const Eigen::Index r = ds.trajectories[static_cast<std::size_t>(traj[k])].start;
    s(static_cast<Eigen::Index>(k), 0) = ds.obs.x(r);
    s(static_cast<Eigen::Index>(k), 1) = ds.obs.y(r);
  }
  return s;
}

}  // namespace

std::vector<TargetInputs> prepare_targets(const BenchmarkInputs& in, const BenchmarkConfig& cfg, const Job& job) {
  const std::vector<std::string> targets = detail::job_targets(in, job);
  ope::StartGroupOptions gopt;
  gopt.radius = cfg.radius;
  gopt.min_size = cfg.min_group;
  gopt.fallback = cfg.group_fallback == "nearest" ? ope::GroupFallback::kNearest : ope::GroupFallback::kError;
  std::vector<Eigen::Index> all_train(static_cast<std::size_t>(in.train.num_trajectories()));
  for (std::size_t i = 0; i < all_train.size(); ++i) all_train[i] = static_cast<Eigen::Index>(i);
  const Eigen::MatrixXd train_starts = trajectory_starts(in.train, all_train);

  std::shared_ptr<const map::TrackMap> track;  // loaded on the first Pure Pursuit target
  const agents::RacelineResolver resolver = [&](const std::string& name) -> const map::Raceline& {
    if (!track) {
      track = in.artifacts ? detail::benchmark_track(in)  // loaded once per process
                           : data::load_dataset_map(in.eval.meta, in.map_path, "benchmark (Pure Pursuit target)");
    }
    return track->raceline(name);
  };
  std::vector<TargetInputs> out;
  for (const std::string& name : targets) {
    TargetInputs t;
    t.name = name;
    const std::vector<Eigen::Index> eval_traj = in.eval.agent_trajectories(name);
    if (eval_traj.empty())
      F1OPE_THROW(EstimationError, "eval.E123", "target '", name, "': no evaluation trajectories in ",
                  in.eval_path.string());
    t.agent = agents::make_policy(name, resolver);
    t.eval_starts = trajectory_starts(in.eval, eval_traj);
    struct Derived {
      std::vector<ope::RowSet> groups;
      Eigen::MatrixXd log_prob;
    };
    const auto compute = [&] {
      auto d = std::make_shared<Derived>();
      d->groups = ope::group_by_start(train_starts, t.eval_starts, gopt);
      agents::LogProbsX lp;
      t.agent->log_prob(in.train.obs, in.train.actions, &lp);
      d->log_prob = lp;
      if (d->log_prob.hasNaN())
        F1OPE_THROW(EstimationError, "eval.E124", "target '", name, "': NaN target log-prob on ",
                    in.train_path.string());
      return std::shared_ptr<const Derived>(d);
    };
    // Shared by every method, reward and seed of the target when the inputs carry a store.
    const std::shared_ptr<const Derived> d =
        in.artifacts ? in.artifacts->get<Derived>("target-inputs:" + in.data_hash + ":" + name + ":" + fmt17(cfg.radius) +
                                                      ":" + std::to_string(cfg.min_group) + ":" + cfg.group_fallback,
                                                  compute)
                     : compute();
    t.groups = d->groups;
    t.target_log_prob = d->log_prob;
    out.push_back(std::move(t));
  }
  for (auto& t : out) t.keep_alive = track;  // set after the loop: the map loads lazily
  return out;
}

BenchmarkConfig load_profile(const fs::path& path) {
  YAML::Node root;
  try {
    root = YAML::LoadFile(resolve_data_path(path).string());  // relative: cwd, then the data dirs
  } catch (const std::exception& e) {
    F1OPE_THROW(IoError, "eval.E110", "cannot load profile ", path.string(), ": ", e.what());
  }
  if (!root.IsMap()) F1OPE_THROW(IoError, "eval.E110", "profile ", path.string(), ": top level must be a mapping");
  ::f1ope::detail::check_unique_keys(root, "profile " + path.string(), "eval.E1443");
  BenchmarkConfig c;
  c.profile = path.stem().string();
  for (const auto& kv : root) {
    const std::string key = ::f1ope::detail::yaml_key_text(kv.first);
    if (key == "params") {
      if (!kv.second.IsMap())
        F1OPE_THROW(ConfigError, "eval.E111", "profile ", path.string(), " 'params': mapping expected");
      for (const auto& p : kv.second) c.params[::f1ope::detail::yaml_key_text(p.first)] = yaml_text(p.second, "params");
      continue;
    }
    try {
      set_key(c, key, yaml_text(kv.second, key));
    } catch (const ConfigError& e) {
      F1OPE_THROW(ConfigError, "eval.E111", "profile ", path.string(), ": ", e.what());
    }
  }
  return c;
}

void apply_override(BenchmarkConfig& cfg, const std::string& kv) {
  const auto eq = kv.find('=');
  if (eq == std::string::npos || eq == 0)
    F1OPE_THROW(ConfigError, "eval.E112", "--set '", kv, "': expected key=value");
  set_key(cfg, kv.substr(0, eq), kv.substr(eq + 1));
}

std::string method_family(const std::string& m) {
  const MethodInfo* info = lookup_method(m);
  return info ? family_name(info->family) : std::string();
}

std::vector<std::uint64_t> method_seeds(const BenchmarkConfig& c, const std::string& method) {
  const MethodInfo* info = lookup_method(method);
  if (info == nullptr || info->seeds_setting.empty()) return c.seeds;
  const std::string& key = info->seeds_setting;
  const auto it = c.params.find(key);
  if (it == c.params.end()) return c.seeds;
  std::vector<std::uint64_t> out;
  for (const auto& s : split_list(it->second)) out.push_back(parse_scalar<std::uint64_t>("params." + key, s));
  if (out.empty()) F1OPE_THROW(ConfigError, "eval.E111", "benchmark config 'params.", key, "': empty list");
  return out;
}

std::string method_config_text(const BenchmarkConfig& c, const std::string& method) {
  const MethodInfo& info = find_method(method);
  std::vector<std::pair<std::string, std::string>> kv;
  for (const SettingSpec& s : info.settings)
    if (s.in_cache_key) kv.emplace_back(s.full_key(), setting_value(c, s));
  std::sort(kv.begin(), kv.end());
  std::ostringstream os;
  os << "method=" << info.name;
  for (const auto& [k, v] : kv) os << ";" << k << "=" << v;
  return os.str();
}

std::string Job::id() const { return method + "/" + reward + "/" + target + "/seed" + std::to_string(seed); }

std::vector<Job> make_grid(const BenchmarkConfig& cfg, const std::vector<std::string>& target_names) {
  if (cfg.methods.empty()) F1OPE_THROW(ConfigError, "eval.E113", "benchmark: 'methods' is empty");
  if (cfg.rewards.empty()) F1OPE_THROW(ConfigError, "eval.E113", "benchmark: 'rewards' is empty");
  if (cfg.seeds.empty()) F1OPE_THROW(ConfigError, "eval.E113", "benchmark: 'seeds' is empty");
  validate_settings(cfg);
  std::vector<std::string> methods;
  for (const auto& m : cfg.methods) methods.push_back(find_method(m).name);
  for (const auto& r : cfg.rewards) {
    try {
      (void)data::parse_reward(r);
    } catch (const ConfigError& e) {
      F1OPE_THROW(ConfigError, "eval.E113", "benchmark 'rewards': ", e.what());
    }
  }
  std::vector<std::string> targets = {cfg.target};
  if (cfg.split_targets && cfg.target == "all") {
    if (target_names.empty())
      F1OPE_THROW(ConfigError, "eval.E113", "benchmark: split_targets needs the evaluation agents' names");
    targets = target_names;
  }
  std::vector<Job> jobs;
  for (const auto& m : methods) {
    const std::vector<std::uint64_t> seeds = method_seeds(cfg, m);
    for (const auto& r : cfg.rewards)
      for (const auto& t : targets)
        for (const auto s : seeds) jobs.push_back(Job{m, r, t, s});
  }
  return jobs;
}

bool glob_match(const std::string& p, const std::string& t) {
  // Iterative wildcard matching with backtracking to the last '*'.
  std::size_t i = 0, j = 0, star = std::string::npos, mark = 0;
  while (j < t.size()) {
    if (i < p.size() && (p[i] == '?' || p[i] == t[j])) {
      ++i;
      ++j;
    } else if (i < p.size() && p[i] == '*') {
      star = i++;
      mark = j;
    } else if (star != std::string::npos) {
      i = star + 1;
      j = ++mark;
    } else {
      return false;
    }
  }
  while (i < p.size() && p[i] == '*') ++i;
  return i == p.size();
}

std::vector<Job> filter_jobs(const std::vector<Job>& jobs, const std::string& pattern) {
  const bool wild = pattern.find_first_of("*?") != std::string::npos;
  std::vector<Job> out;
  for (const auto& j : jobs) {
    const std::string id = j.id();
    if (wild ? glob_match(pattern, id) : id.find(pattern) != std::string::npos) out.push_back(j);
  }
  return out;
}

BenchmarkInputs load_inputs(const fs::path& dir, const std::string& map_path) {
  BenchmarkInputs in;
  in.train_path = dir / "train.h5";
  in.eval_path = dir / "eval.h5";
  in.ground_truth_path = dir / "ground_truth.json";
  for (const auto& p : {in.train_path, in.eval_path, in.ground_truth_path})
    if (!fs::is_regular_file(p))
      F1OPE_THROW(IoError, "eval.E115", "benchmark data dir ", dir.string(), ": missing ", p.filename().string(),
                  " (needs train.h5, eval.h5, ground_truth.json)");
  in.train = data::read_dataset(in.train_path);
  in.eval = data::read_dataset(in.eval_path);
  // One collection: same build (collection id) and map for train, eval and the ground truth.
  data::check_same_collection({{in.train_path.string(), &in.train.meta}, {in.eval_path.string(), &in.eval.meta}});
  data::check_ground_truth_collection(data::read_ground_truth(in.ground_truth_path), in.ground_truth_path.string(),
                                      in.eval.meta, in.eval_path.string());
  in.map_path = map_path;
  in.train_hash = hash_file_content(in.train_path);
  in.data_hash = cache_key({in.train_hash, hash_file_content(in.eval_path),
                            hash_file_content(in.ground_truth_path), map_path});
  return in;
}

BenchmarkInputs load_dataset_inputs(const fs::path& train_path, const fs::path& eval_path, const std::string& map_path) {
  BenchmarkInputs in;
  in.train_path = train_path;
  in.eval_path = eval_path;
  if (!train_path.empty()) {
    in.train = data::read_dataset(train_path);
    in.train_hash = hash_file_content(train_path);
  } else {
    in.train_hash = "no-training-data";
  }
  if (!eval_path.empty()) {
    in.eval = data::read_dataset(eval_path);
  } else {
    in.eval.meta = in.train.meta;  // training only (`train-*`): the map comes from the training file
  }
  in.map_path = map_path;
  in.data_hash = cache_key({in.train_hash, eval_path.empty() ? "no-eval-data" : hash_file_content(eval_path), map_path});
  return in;
}

std::string job_key(const Job& job, const BenchmarkConfig& cfg, const std::string& data_hash) {
  return cache_key({"f1ope.benchmark.job.v1", code_identity_of(family_of(job.method)), data_hash, method_config_text(cfg, job.method), job.reward,
                    job.target, std::to_string(job.seed)});
}

std::vector<std::string> benchmark_methods() {
  std::vector<std::string> out;
  for (const MethodInfo* m : registered_methods()) out.push_back(m->name);
  return out;
}

EstimatesFile run_method(const BenchmarkInputs& in, const BenchmarkConfig& cfg, const Job& job) {
  validate_settings(cfg);
  const MethodInfo& info = find_method(job.method);
  if (info.needs.training_data && in.train.num_trajectories() == 0)
    F1OPE_THROW(ConfigError, "eval.E1505", "method '", info.name,
                "' needs the training dataset (train.h5; `estimate --data FILE`)");
  if (info.needs.artifact_file_required && cfg.model.empty())
    F1OPE_THROW(ConfigError, "eval.E1505", "method '", info.name, "' needs a trained ", info.needs.artifact,
                " file (setting `model`; `estimate --model FILE`)");
  Job j = job;
  j.method = info.name;
  return info.run(in, cfg, j);
}

double estimate_job_cost(const Job& job, const BenchmarkConfig& cfg) {
  auto param = [&](const char* key, double def) {
    const auto it = cfg.params.find(key);
    if (it == cfg.params.end()) return def;
    char* end = nullptr;
    const double v = std::strtod(it->second.c_str(), &end);
    return end != it->second.c_str() && std::isfinite(v) && v > 0.0 ? v : def;
  };
  // Seconds per job of one core at the quick profile's settings (measured, see docs/benchmark.md).
  switch (family_of(job.method)) {
    case Family::kSimulation: return 6.0;
    case Family::kModelBased: {
      const bool ensemble = !job.method.empty() && job.method.back() == '5';
      return 5.0 * param("mb_steps", 1000.0) / 1000.0 * (ensemble ? 5.0 : 1.0);
    }
    case Family::kFqe: return 50.0 * param("fqe_steps", 2000.0) / 2000.0;
    case Family::kDr: return 4.0 * param("fqe_steps", 2000.0) / 2000.0;
    case Family::kIs: return 0.4;
    case Family::kOther: break;
  }
  return 1.0;
}

void check_worker_count(int n_threads) {
  if (n_threads < 1) F1OPE_THROW(ConfigError, "eval.E117", "--jobs ", n_threads, ": must be >= 1");
}

RunStats run_jobs(const std::vector<Job>& jobs, const std::vector<std::string>& keys, const JobCache& cache,
                  const std::function<EstimatesFile(const Job&)>& run, int n_threads, bool progress,
                  const std::vector<double>& job_costs) {
  if (keys.size() != jobs.size())
    F1OPE_THROW(ShapeError, "eval.E116", "run_jobs: ", jobs.size(), " jobs but ", keys.size(), " keys");
  if (!job_costs.empty() && job_costs.size() != jobs.size())
    F1OPE_THROW(ShapeError, "eval.E116", "run_jobs: ", jobs.size(), " jobs but ", job_costs.size(), " job costs");
  check_worker_count(n_threads);
  RunStats st;
  st.total = static_cast<int>(jobs.size());
  std::vector<std::size_t> todo;
  for (std::size_t i = 0; i < jobs.size(); ++i) {
    if (cache.has(keys[i]))
      ++st.cached;
    else
      todo.push_back(i);
  }
  std::vector<double> todo_costs(todo.size(), 1.0);
  std::vector<std::size_t> bar_index(jobs.size(), 0);  // job -> its entry in todo_costs
  for (std::size_t k = 0; k < todo.size(); ++k) {
    if (!job_costs.empty()) todo_costs[k] = job_costs[todo[k]];
    bar_index[todo[k]] = k;
  }
  ProgressBar bar("benchmark", todo_costs, !progress);
  // Queue of fresh jobs, then of jobs deferred because a shared artifact was busy (these wait).
  std::deque<std::size_t> fresh(todo.begin(), todo.end()), deferred;
  std::mutex q_mu;
  std::atomic<bool> failed{false};
  std::atomic<int> executed{0};
  std::exception_ptr first_error;
  std::mutex err_mu;
  const int n = std::max(1, std::min<int>(n_threads, static_cast<int>(todo.size())));
  auto worker = [&] {
    if (n > 1) omp_set_num_threads(1);  // per-thread ICV: model code runs single-threaded per job
    while (!failed.load()) {
      std::size_t i = 0;
      bool retry = false;
      {
        std::lock_guard<std::mutex> lock(q_mu);
        if (!fresh.empty()) {
          i = fresh.front();
          fresh.pop_front();
        } else if (!deferred.empty()) {
          i = deferred.front();
          deferred.pop_front();
          retry = true;
        } else {
          return;
        }
      }
      const bool prev = defer_busy_artifacts(n > 1 && !retry);
      try {
        const EstimatesFile r = run(jobs[i]);
        defer_busy_artifacts(prev);
        cache.store(keys[i], r);
        ++executed;
        bar.job_done(bar_index[i], jobs[i].id());
      } catch (const ArtifactBusy&) {
        defer_busy_artifacts(prev);
        std::lock_guard<std::mutex> lock(q_mu);
        deferred.push_back(i);
      } catch (...) {
        defer_busy_artifacts(prev);
        std::lock_guard<std::mutex> lock(err_mu);
        if (!first_error) first_error = std::current_exception();
        failed = true;
      }
    }
  };
  if (n == 1) {
    worker();
  } else {
    std::vector<std::thread> pool;
    for (int t = 0; t < n; ++t) pool.emplace_back(worker);
    for (auto& th : pool) th.join();
  }
  bar.finish();
  st.executed = executed.load();
  if (first_error) std::rethrow_exception(first_error);
  return st;
}

std::vector<CellResult> aggregate(const std::vector<Job>& jobs, const std::vector<EstimatesFile>& results,
                                  const fs::path& ground_truth) {
  if (jobs.size() != results.size())
    F1OPE_THROW(ShapeError, "eval.E114", "aggregate: ", jobs.size(), " jobs but ", results.size(), " results");
  // (method, reward) in grid order -> seed (in grid order) -> merged estimates.
  std::vector<CellResult> cells;
  std::map<std::pair<std::string, std::string>, std::size_t> cell_of;
  for (std::size_t i = 0; i < jobs.size(); ++i) {
    const Job& j = jobs[i];
    const auto key = std::make_pair(j.method, j.reward);
    auto it = cell_of.find(key);
    if (it == cell_of.end()) {
      it = cell_of.emplace(key, cells.size()).first;
      CellResult c;
      c.method = j.method;
      c.reward = j.reward;
      cells.push_back(std::move(c));
    }
    CellResult& c = cells[it->second];
    const auto sit = std::find(c.seeds.begin(), c.seeds.end(), j.seed);
    if (sit == c.seeds.end()) {
      c.seeds.push_back(j.seed);
      c.estimates.push_back(results[i]);
    } else {  // another target of the same seed: merge its agents
      auto& dst = c.estimates[static_cast<std::size_t>(sit - c.seeds.begin())].agents;
      dst.insert(dst.end(), results[i].agents.begin(), results[i].agents.end());
    }
  }
  std::map<std::string, GroundTruthColumn> gt;  // pair_with_ground_truth checks its gamma
  for (CellResult& c : cells) {
    auto git = gt.find(c.reward);
    if (git == gt.end()) git = gt.emplace(c.reward, read_ground_truth(ground_truth, c.reward)).first;
    std::vector<Metrics> ok;
    for (std::size_t s = 0; s < c.seeds.size(); ++s) {
      try {
        const Paired p = pair_with_ground_truth(git->second, c.estimates[s]);
        if (p.agents.size() < 2)
          F1OPE_THROW(EstimationError, "eval.E118", "only ", p.agents.size(),
                      " agent(s) with both ground truth and estimate; need >= 2");
        c.runs.emplace_back(compute_metrics(p.truth, p.estimate));
        c.errors.emplace_back();
        ok.push_back(*c.runs.back());
      } catch (const EstimationError& e) {
        c.runs.emplace_back(std::nullopt);
        c.errors.emplace_back(e.what());
      }
    }
    if (!ok.empty()) c.summary = summarize(ok);
  }
  return cells;
}

}  // namespace f1ope::eval
