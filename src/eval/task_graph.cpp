#include "f1ope/eval/task_graph.hpp"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <iomanip>
#include <map>
#include <queue>
#include <set>
#include <sstream>

#include "f1ope/core/error.hpp"
#include "f1ope/eval/methods.hpp"
#include "f1ope/eval/registry.hpp"

namespace f1ope::eval {

std::string task_kind_name(TaskKind k) {
  switch (k) {
    case TaskKind::kDataset: return "dataset";
    case TaskKind::kMbTrain: return "mb-train";
    case TaskKind::kMbJoin: return "mb-join";
    case TaskKind::kFqeTrain: return "fqe-train";
    case TaskKind::kEstimate: return "estimate";
    case TaskKind::kReport: return "report";
  }
  return "?";
}

const std::vector<TaskKind>& task_stages() {
  static const std::vector<TaskKind> s = {TaskKind::kDataset,  TaskKind::kMbTrain,  TaskKind::kMbJoin,
                                          TaskKind::kFqeTrain, TaskKind::kEstimate, TaskKind::kReport};
  return s;
}

namespace {

// Cost model (docs/cluster.md "Cost model"). Measured per-step costs of one core at the paper's
// widths (4 x 256) and batch 256; smaller networks scale by their multiply-adds plus a fixed
// per-step part (kWidthFloor, the batch gathering and Adam bookkeeping that do not shrink).
constexpr double kWidthFloor = 30000.0;
constexpr double kTaskStartup = 0.6;      // process start, dataset load and hash per task
constexpr double kDatasetCost = 60.0;     // dataset build at scale 1 (Table 3.4 grid)
constexpr double kJoinCost = 1.0;
constexpr double kReportCost = 5.0;
constexpr double kFqeSamplePerTransition = 3.3e-6;  // next-action sampling per transition and epoch
constexpr double kTwoCoreTrainingFrom = 60.0;  // shorter trainings always run on one core

double width_work(const std::vector<int>& h) {
  double w = 0.0;
  for (std::size_t i = 0; i + 1 < h.size(); ++i) w += static_cast<double>(h[i]) * h[i + 1];
  if (!h.empty()) w += 24.0 * h.front() + 16.0 * h.back();
  return w + kWidthFloor;
}

const std::vector<int>& paper_widths() {
  static const std::vector<int> w = {256, 256, 256, 256};
  return w;
}

std::string sanitize(std::string s) {
  for (char& c : s)
    if (c == ':' || c == ' ') c = '/';
  return s;
}

std::string fmt_hours(double s) {
  std::ostringstream os;
  os << std::fixed << std::setprecision(s >= 36000 ? 1 : 2) << s / 3600.0 << " h";
  return os.str();
}

}  // namespace

double mb_step_cost(const std::string& kind, const std::vector<int>& hidden, int batch) {
  static const std::map<std::string, double> ref = {{"nm-mse", 3.0e-3}, {"nm-ll", 2.6e-3}, {"dm-mse", 7.5e-3},
                                                    {"dm-ll", 6.3e-3},  {"am", 28e-3},     {"adm", 57e-3}};
  const auto it = ref.find(kind);
  const double base = it == ref.end() ? 57e-3 : it->second;
  return base * width_work(hidden) / width_work(paper_widths()) * static_cast<double>(batch) / 256.0;
}

double fqe_step_cost(const std::string& variant, const std::vector<int>& hidden, int batch) {
  const double sample = kFqeSamplePerTransition * 256.0;
  const double net = (variant == "l2" ? 4.6e-3 : 5.2e-3) - sample;
  return net * width_work(hidden) / width_work(paper_widths()) * static_cast<double>(batch) / 256.0 +
         kFqeSamplePerTransition * batch;
}

double job_cost_per_target(const Job& job, const BenchmarkConfig& cfg) {
  const double boot = static_cast<double>(cfg.bootstrap) / 200.0;
  switch (family_of(job.method)) {
    case Family::kSimulation: return 0.02;  // the rollouts are shared (shared_cost_per_target)
    case Family::kModelBased: return 0.02;
    case Family::kFqe: return 1.0;
    case Family::kIs: return 0.1 + 1.9 * boot;
    case Family::kDr: return 0.3 + 2.0 * boot;
    case Family::kOther: break;
  }
  return 1.0;
}

double shared_cost_per_target(const Job& job) {
  switch (family_of(job.method)) {
    case Family::kSimulation: return 1.2;  // 50 world rollouts, all four rewards
    case Family::kModelBased: return 0.66; // model rollouts, all four rewards
    case Family::kIs: return 0.3;          // target log-probs and start groups
    case Family::kDr: return 1.5;          // Q(s,a), V(s'), V(s0) of the FQE-DD model
    case Family::kFqe:
    case Family::kOther: break;
  }
  return 0.0;
}

double cpu_speedup(int cpus) { return cpus >= 2 ? 1.5 * (cpus / 2.0) : 1.0; }

double task_wall(const Task& t) { return t.cost / cpu_speedup(t.cpus); }

namespace {

struct Builder {
  const BenchmarkConfig& cfg;
  const TaskGraphOptions& opt;
  TaskGraph g;
  std::map<std::string, std::size_t> index;  // task id -> index
  std::vector<std::string> data_files;

  std::size_t add(Task t) {
    const auto it = index.find(t.id);
    if (it != index.end()) return it->second;
    if (opt.dataset && t.kind != TaskKind::kDataset) t.deps.insert(t.deps.begin(), 0);
    if (t.kind != TaskKind::kDataset)
      t.inputs.insert(t.inputs.begin(), data_files.begin(), data_files.end());
    index.emplace(t.id, g.tasks.size());
    g.tasks.push_back(std::move(t));
    return g.tasks.size() - 1;
  }

  std::string mb_file(const std::string& method, std::uint64_t seed) const {
    if (opt.inputs) return "models/" + dynamics_model_file(*opt.inputs, cfg, method, seed);
    return "models/mb-" + method + "-seed" + std::to_string(seed) + "-KEY.bin";
  }
  std::string fqe_file(const std::string& variant, const std::string& reward, const std::string& target,
                       std::uint64_t seed) const {
    if (opt.inputs)
      return "models/" + fqe_model_file(*opt.inputs, cfg, ope::fqe::parse_variant(variant), reward, target, seed);
    return "models/fqe-" + variant + "-" + reward + "-seed" + std::to_string(seed) + "-KEY(" + target + ").bin";
  }

  // The training task(s) of an MB model: the whole model, or E members and their join.
  std::size_t mb_model(const std::string& method, std::uint64_t seed) {
    ope::mb::ModelType type{};
    int ens = 1;
    (void)mb_method_kind(method, &type, &ens);
    const MbSettings s = mb_settings(cfg);
    const double train = static_cast<double>(s.steps) * mb_step_cost(ope::mb::to_string(type), s.hidden, s.batch);
    const std::string base = "mb-train/" + method + "/seed" + std::to_string(seed);
    const std::string file = mb_file(method, seed);
    auto training = [&](int member) {
      Task t;
      t.kind = TaskKind::kMbTrain;
      t.family = "Model-based";
      t.method = method;
      t.seed = seed;
      t.member = member;
      t.ensemble = ens;
      t.id = member < 0 ? base : base + "/member" + std::to_string(member);
      t.outputs = {member < 0 ? file : member_file(file, member)};
      t.cost = train + kTaskStartup;
      t.cpus = t.cost > kTwoCoreTrainingFrom ? opt.training_cpus : 1;
      t.mem_mb = 600;
      return t;
    };
    if (ens == 1) return add(training(-1));
    Task join;
    join.kind = TaskKind::kMbJoin;
    join.family = "Model-based";
    join.method = method;
    join.seed = seed;
    join.ensemble = ens;
    join.id = "mb-join/" + method + "/seed" + std::to_string(seed);
    join.outputs = {file};
    join.cost = kJoinCost + kTaskStartup;
    join.mem_mb = 600;
    if (index.count(join.id)) return index.at(join.id);
    for (int m = 0; m < ens; ++m) {
      join.deps.push_back(add(training(m)));
      join.inputs.push_back(member_file(file, m));
    }
    return add(join);
  }

  std::size_t fqe_model(const std::string& variant, const std::string& reward, const std::string& target,
                        std::uint64_t seed) {
    const FqeSettings s = fqe_settings(cfg);
    Task t;
    t.kind = TaskKind::kFqeTrain;
    t.family = "FQE";
    t.variant = variant;
    t.reward = reward;
    t.target = target;
    t.seed = seed;
    t.id = "fqe-train/" + variant + "/" + reward + "/" + target + "/seed" + std::to_string(seed);
    t.outputs = {fqe_file(variant, reward, target, seed)};
    t.cost = static_cast<double>(s.steps) * fqe_step_cost(variant, s.hidden, s.batch) + kTaskStartup;
    t.cpus = t.cost > kTwoCoreTrainingFrom ? opt.training_cpus : 1;
    t.mem_mb = 600;
    return add(std::move(t));
  }

  std::vector<std::string> targets_of(const Job& j) const {
    if (j.target != "all") return {j.target};
    if (opt.targets.empty())
      F1OPE_THROW(ConfigError, "eval.E1710", "task graph: job ", j.id(),
                  " trains one FQE model per evaluation agent, but the agents' names are not known");
    return opt.targets;
  }

  static std::string member_file(const std::string& file, int m) {
    return file.substr(0, file.size() - 4) + ".member" + std::to_string(m) + ".bin";
  }

  // Jobs that share in-memory values run in one estimate task (file comment of task_graph.hpp).
  std::string group_of(const Job& j, const MethodInfo& info) const {
    const std::string ts = j.target + ":seed" + std::to_string(j.seed);
    if (!cfg.model.empty() || info.needs.artifact_file_required) return "file:" + j.method + ":" + ts;
    switch (info.family) {
      case Family::kSimulation: return "simulation:" + ts;
      case Family::kModelBased: return "mb:" + j.method + ":" + ts;
      case Family::kFqe:
      case Family::kDr:
        return (j.method == "fqe-l2" ? "fqe-l2:" : "fqe-dd+dr:") + j.reward + ":" + ts;
      case Family::kIs: return "is:" + j.target;
      case Family::kOther: break;
    }
    return "other:" + j.method + ":" + ts;
  }

  std::vector<std::size_t> models_of(const Job& j, const MethodInfo& info) {
    if (!cfg.model.empty() || info.needs.artifact_file_required) return {};
    if (info.needs.artifact == "dynamics-model") return {mb_model(j.method, j.seed)};
    if (info.needs.artifact == "fqe-model") {
      const std::string variant = j.method == "fqe-l2" ? "l2" : "dd";
      std::vector<std::size_t> out;
      for (const auto& t : targets_of(j)) out.push_back(fqe_model(variant, j.reward, t, j.seed));
      return out;
    }
    return {};
  }
};

}  // namespace

TaskGraph make_task_graph(const BenchmarkConfig& cfg, const std::vector<Job>& jobs, const TaskGraphOptions& opt) {
  Builder b{cfg, opt, {}, {}, {}};
  b.g.jobs = jobs;
  const std::string d = opt.data_dir.empty() ? std::string("data") : opt.data_dir;
  const std::vector<std::string> data_files = {d + "/train.h5", d + "/eval.h5", d + "/ground_truth.json"};
  if (opt.dataset) {
    Task t;
    t.kind = TaskKind::kDataset;
    t.family = "Dataset";
    t.id = "dataset";
    t.outputs = data_files;
    t.cost = kDatasetCost * cfg.dataset_scale;
    t.mem_mb = 1500;
    b.add(std::move(t));
  }
  b.data_files = data_files;
  // Estimate groups in grid order; training tasks are added on first use (before their users).
  std::map<std::string, std::size_t> group_task;
  std::set<std::string> charged;
  const std::size_t n_targets_all = std::max<std::size_t>(1, opt.targets.size());
  for (std::size_t i = 0; i < jobs.size(); ++i) {
    const Job& j = jobs[i];
    const MethodInfo& info = find_method(j.method);
    const std::vector<std::size_t> models = b.models_of(j, info);
    const std::string group = b.group_of(j, info);
    auto it = group_task.find(group);
    if (it == group_task.end()) {
      Task t;
      t.kind = TaskKind::kEstimate;
      t.family = family_name(info.family);
      t.id = "estimate/" + sanitize(group);
      t.cost = kTaskStartup;
      t.mem_mb = 800;
      const std::size_t idx = b.add(std::move(t));
      it = group_task.emplace(group, idx).first;
    }
    Task& t = b.g.tasks[it->second];
    t.jobs.push_back(i);
    t.outputs.push_back(opt.inputs ? "jobs/" + job_key(j, cfg, opt.inputs->data_hash) + ".json"
                                   : "jobs/KEY(" + j.id() + ").json");
    // Values shared inside the group are paid once per group and family.
    double per_target = job_cost_per_target(j, cfg);
    if (charged.insert(group + "|" + family_name(info.family)).second) per_target += shared_cost_per_target(j);
    t.cost += j.target == "all" ? per_target * static_cast<double>(n_targets_all) : per_target;
    for (std::size_t m : models) {
      // A group's training tasks were added before the group when its first job needed them;
      // later jobs' models may be added after it: the group then moves behind them (below).
      if (std::find(t.deps.begin(), t.deps.end(), m) == t.deps.end()) t.deps.push_back(m);
      for (const auto& o : b.g.tasks[m].outputs)
        if (std::find(t.inputs.begin(), t.inputs.end(), o) == t.inputs.end()) t.inputs.push_back(o);
    }
  }
  if (opt.report) {
    Task report;
    report.kind = TaskKind::kReport;
    report.family = "Report";
    report.id = "report";
    report.outputs = {"results.json", "results.csv", "report.md"};
    report.cost = kReportCost + kTaskStartup;
    report.mem_mb = 800;
    for (const auto& [g, idx] : group_task) report.deps.push_back(idx);
    std::sort(report.deps.begin(), report.deps.end());
    b.add(std::move(report));
  }

  // Topological order by stage (dataset, trainings, joins, FQE, estimates, report), stable inside
  // a stage; deps renumbered.
  TaskGraph& g = b.g;
  std::vector<std::size_t> order(g.tasks.size());
  for (std::size_t i = 0; i < order.size(); ++i) order[i] = i;
  std::stable_sort(order.begin(), order.end(), [&](std::size_t x, std::size_t y) {
    return static_cast<int>(g.tasks[x].kind) < static_cast<int>(g.tasks[y].kind);
  });
  std::vector<std::size_t> new_index(order.size());
  for (std::size_t k = 0; k < order.size(); ++k) new_index[order[k]] = k;
  std::vector<Task> sorted;
  sorted.reserve(order.size());
  for (std::size_t k : order) {
    Task t = std::move(g.tasks[k]);
    for (auto& dep : t.deps) dep = new_index[dep];
    std::sort(t.deps.begin(), t.deps.end());
    t.deps.erase(std::unique(t.deps.begin(), t.deps.end()), t.deps.end());
    // The dataset only as a direct dependency of tasks without another one (the rest reach it).
    if (opt.dataset && t.deps.size() > 1 && t.deps.front() == 0) t.deps.erase(t.deps.begin());
    sorted.push_back(std::move(t));
  }
  g.tasks = std::move(sorted);
  return g;
}

std::vector<double> bottom_levels(const TaskGraph& g) {
  const std::size_t n = g.tasks.size();
  std::vector<std::vector<std::size_t>> users(n);
  for (std::size_t i = 0; i < n; ++i)
    for (std::size_t d : g.tasks[i].deps) users[d].push_back(i);
  std::vector<double> bl(n, 0.0);
  for (std::size_t k = n; k-- > 0;) {
    double best = 0.0;
    for (std::size_t u : users[k]) best = std::max(best, bl[u]);
    bl[k] = task_wall(g.tasks[k]) + best;
  }
  return bl;
}

std::vector<std::size_t> critical_path(const TaskGraph& g) {
  const std::size_t n = g.tasks.size();
  if (n == 0) return {};
  std::vector<double> finish(n, 0.0);
  std::vector<std::ptrdiff_t> pred(n, -1);
  for (std::size_t i = 0; i < n; ++i) {
    double start = 0.0;
    for (std::size_t d : g.tasks[i].deps)
      if (pred[i] < 0 || finish[d] > start) {
        start = finish[d];
        pred[i] = static_cast<std::ptrdiff_t>(d);
      }
    finish[i] = start + task_wall(g.tasks[i]);
  }
  std::size_t end = static_cast<std::size_t>(std::max_element(finish.begin(), finish.end()) - finish.begin());
  std::vector<std::size_t> path;
  for (std::ptrdiff_t k = static_cast<std::ptrdiff_t>(end); k >= 0; k = pred[static_cast<std::size_t>(k)])
    path.push_back(static_cast<std::size_t>(k));
  std::reverse(path.begin(), path.end());
  return path;
}

double path_wall(const TaskGraph& g, const std::vector<std::size_t>& path) {
  double s = 0.0;
  for (std::size_t i : path) s += task_wall(g.tasks[i]);
  return s;
}

double simulate_wall(const TaskGraph& g, int workers, int cores) {
  if (workers < 1 || cores < 1)
    F1OPE_THROW(ConfigError, "eval.E1711", "simulate_wall: ", workers, " workers of ", cores,
                " cores; both must be >= 1");
  const std::size_t n = g.tasks.size();
  const std::vector<double> bl = bottom_levels(g);
  std::vector<int> missing(n, 0);
  std::vector<std::vector<std::size_t>> users(n);
  for (std::size_t i = 0; i < n; ++i) {
    missing[i] = static_cast<int>(g.tasks[i].deps.size());
    for (std::size_t d : g.tasks[i].deps) users[d].push_back(i);
  }
  // Ready tasks: highest bottom level first, then graph order.
  auto cmp = [&](std::size_t a, std::size_t b) { return bl[a] != bl[b] ? bl[a] > bl[b] : a < b; };
  std::set<std::size_t, decltype(cmp)> ready(cmp);
  for (std::size_t i = 0; i < n; ++i)
    if (missing[i] == 0) ready.insert(i);
  std::vector<int> free_cores(static_cast<std::size_t>(workers), cores);
  using Event = std::pair<double, std::size_t>;  // finish time, task
  std::priority_queue<Event, std::vector<Event>, std::greater<>> running;
  std::vector<std::size_t> worker_of(n, 0);
  double now = 0.0;
  std::size_t done = 0;
  while (done < n) {
    for (auto it = ready.begin(); it != ready.end();) {
      const std::size_t t = *it;
      const int need = std::min(g.tasks[t].cpus, cores);
      std::size_t w = 0;
      while (w < free_cores.size() && free_cores[w] < need) ++w;
      if (w == free_cores.size()) {
        ++it;
        continue;
      }
      free_cores[w] -= need;
      worker_of[t] = w;
      running.emplace(now + task_wall(g.tasks[t]), t);
      it = ready.erase(it);
    }
    if (running.empty()) break;  // nothing can run: cannot happen for a DAG
    const auto [time, t] = running.top();
    running.pop();
    now = time;
    free_cores[worker_of[t]] += std::min(g.tasks[t].cpus, cores);
    ++done;
    for (std::size_t u : users[t])
      if (--missing[u] == 0) ready.insert(u);
  }
  return now;
}

namespace {

std::map<std::string, double> cpu_seconds_per_family(const TaskGraph& g) {
  std::map<std::string, double> out;
  for (const Task& t : g.tasks) out[t.family] += t.cost;
  return out;
}

}  // namespace

std::string plan_summary(const TaskGraph& g) {
  std::ostringstream os;
  std::map<std::string, int> per_stage;
  for (const Task& t : g.tasks) ++per_stage[task_kind_name(t.kind)];
  os << "plan: " << g.tasks.size() << " tasks for " << g.jobs.size() << " jobs (";
  bool first = true;
  for (TaskKind k : task_stages()) {
    const auto it = per_stage.find(task_kind_name(k));
    if (it == per_stage.end()) continue;
    os << (first ? "" : ", ") << it->second << " " << it->first;
    first = false;
  }
  os << ")\n";
  double total = 0.0;
  os << "CPU-hours per family (cost model, one core):\n";
  for (const auto& [f, s] : cpu_seconds_per_family(g)) {
    os << "  " << std::left << std::setw(12) << f << std::right << " " << fmt_hours(s) << "\n";
    total += s;
  }
  os << "  " << std::left << std::setw(12) << "total" << std::right << " " << fmt_hours(total) << "\n";
  const auto path = critical_path(g);
  double longest = 0.0;
  std::string longest_id;
  for (const Task& t : g.tasks)
    if (t.kind != TaskKind::kDataset && t.kind != TaskKind::kReport && task_wall(t) > longest) {
      longest = task_wall(t);
      longest_id = t.id;
    }
  os << "critical path: " << std::fixed << std::setprecision(0) << path_wall(g, path) << " s wall (" << path.size()
     << " tasks):";
  for (std::size_t i : path) os << " " << g.tasks[i].id << " (" << task_wall(g.tasks[i]) << " s)";
  os << "\nlongest single task: " << longest_id << " " << longest << " s wall\n";
  os << "predicted wall time (list scheduling on 2-core workers):";
  for (int w : {1, 8, 64, 512}) os << "  " << w << ": " << fmt_hours(simulate_wall(g, w, 2));
  os << "\n";
  return os.str();
}

std::string plan_json(const TaskGraph& g, const BenchmarkConfig& cfg) {
  nlohmann::ordered_json j;
  j["schema"] = "f1ope.plan.v1";
  j["profile"] = cfg.profile;
  j["jobs"] = g.jobs.size();
  nlohmann::ordered_json summary;
  nlohmann::ordered_json fam;
  double total = 0.0;
  for (const auto& [f, s] : cpu_seconds_per_family(g)) {
    fam[f] = s / 3600.0;
    total += s;
  }
  summary["cpu_hours_per_family"] = fam;
  summary["cpu_hours"] = total / 3600.0;
  const auto path = critical_path(g);
  nlohmann::ordered_json p = nlohmann::ordered_json::array();
  for (std::size_t i : path) p.push_back(g.tasks[i].id);
  summary["critical_path"] = p;
  summary["critical_path_wall_s"] = path_wall(g, path);
  nlohmann::ordered_json walls;
  for (int w : {1, 8, 64, 512}) walls[std::to_string(w)] = simulate_wall(g, w, 2);
  summary["predicted_wall_s_on_2core_workers"] = walls;
  j["summary"] = summary;
  nlohmann::ordered_json tasks = nlohmann::ordered_json::array();
  for (const Task& t : g.tasks) {
    nlohmann::ordered_json x;
    x["id"] = t.id;
    x["stage"] = task_kind_name(t.kind);
    x["family"] = t.family;
    nlohmann::ordered_json deps = nlohmann::ordered_json::array();
    for (std::size_t d : t.deps) deps.push_back(g.tasks[d].id);
    x["deps"] = deps;
    x["inputs"] = t.inputs;
    x["outputs"] = t.outputs;
    nlohmann::ordered_json jobs = nlohmann::ordered_json::array();
    for (std::size_t k : t.jobs) jobs.push_back(g.jobs[k].id());
    x["jobs"] = jobs;
    x["cost_s"] = t.cost;
    x["cpus"] = t.cpus;
    x["mem_mb"] = t.mem_mb;
    tasks.push_back(x);
  }
  j["tasks"] = tasks;
  return j.dump(1) + "\n";
}

}  // namespace f1ope::eval
