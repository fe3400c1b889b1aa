#include "f1ope/eval/task_runner.hpp"

#include <omp.h>

#include <atomic>
#include <condition_variable>
#include <exception>
#include <iostream>
#include <mutex>
#include <set>
#include <thread>

#include "f1ope/core/error.hpp"
#include "f1ope/core/progress.hpp"
#include "f1ope/core/stop_request.hpp"
#include "f1ope/eval/methods.hpp"
#include "f1ope/eval/registry.hpp"
#include "methods_internal.hpp"

namespace f1ope::eval {

namespace fs = std::filesystem;

namespace {

bool output_exists(const fs::path& out, const std::string& rel) {
  if (rel.find("KEY") != std::string::npos) return false;  // placeholder: the data are not there yet
  std::error_code ec;
  if (rel.rfind("jobs/", 0) == 0 && rel.size() > 10) {
    const std::string key = fs::path(rel).stem().string();
    return JobCache(out).has(key);  // a complete, readable result
  }
  return fs::is_regular_file(out / rel, ec);
}

// "models/x.member3.bin" -> "models/x.bin".
std::string joined_file(const std::string& member_file) {
  const auto p = member_file.rfind(".member");
  return p == std::string::npos ? member_file : member_file.substr(0, p) + ".bin";
}

}  // namespace

bool task_done(const Task& t, const fs::path& out) {
  for (const auto& o : t.outputs) {
    if (output_exists(out, o)) continue;
    if (t.kind == TaskKind::kMbTrain && t.member >= 0 && output_exists(out, joined_file(o))) continue;
    return false;
  }
  return true;
}

std::vector<char> needed_tasks(const TaskGraph& g, const fs::path& out) {
  const std::size_t n = g.tasks.size();
  std::vector<char> need(n, 0), done(n, 0);
  for (std::size_t i = 0; i < n; ++i) done[i] = task_done(g.tasks[i], out);
  bool any = false;
  for (std::size_t k = n; k-- > 0;) {
    const Task& t = g.tasks[k];
    if (t.kind == TaskKind::kReport) continue;
    if (t.kind == TaskKind::kEstimate && !done[k]) need[k] = 1;
    if (need[k]) {
      any = true;
      for (std::size_t d : t.deps)
        if (!done[d]) need[d] = 1;
    }
  }
  for (std::size_t i = 0; i < n; ++i)
    if (g.tasks[i].kind == TaskKind::kDataset && !done[i]) need[i] = 1;
  for (std::size_t i = 0; i < n; ++i)
    if (g.tasks[i].kind == TaskKind::kReport && (any || !done[i])) need[i] = 1;
  return need;
}

TaskRunStats run_task(const TaskGraph& g, std::size_t i, TaskContext& ctx) {
  const Task& t = g.tasks.at(i);
  TaskRunStats st;
  const BenchmarkConfig& cfg = *ctx.cfg;
  auto need_inputs = [&]() -> BenchmarkInputs& {
    if (!ctx.inputs) F1OPE_THROW(ConfigError, "eval.E1712", "task ", t.id, ": the benchmark inputs are not loaded");
    return *ctx.inputs;
  };
  switch (t.kind) {
    case TaskKind::kDataset:
      if (!task_done(t, ctx.out) && ctx.build_dataset) ctx.build_dataset();
      return st;
    case TaskKind::kReport:
      if (ctx.write_report) ctx.write_report();
      return st;
    case TaskKind::kMbTrain: {
      BenchmarkInputs& in = need_inputs();
      if (task_done(t, ctx.out)) return st;
      if (t.member < 0) {
        (void)dynamics_model_artifact(in, cfg, t.method, t.seed);  // trains and saves (or loads)
        return st;
      }
      const ope::mb::DynamicsModel m = train_dynamics_member(in, cfg, t.method, t.seed, t.member);
      detail::store_of(in).count("trained:mb-member");
      if (!ctx.out.empty()) m.save(ctx.out / t.outputs.front());
      return st;
    }
    case TaskKind::kMbJoin: {
      BenchmarkInputs& in = need_inputs();
      if (task_done(t, ctx.out)) return st;
      std::vector<ope::mb::DynamicsModel> parts;
      for (const auto& f : t.inputs)
        if (f.find(".member") != std::string::npos) parts.push_back(ope::mb::DynamicsModel::load(ctx.out / f));
      put_dynamics_model(in, cfg, t.method, t.seed, ope::mb::DynamicsModel::join(parts));
      detail::store_of(in).count("joined:mb");
      std::error_code ec;
      for (const auto& f : t.inputs)
        if (f.find(".member") != std::string::npos) fs::remove(ctx.out / f, ec);
      return st;
    }
    case TaskKind::kFqeTrain: {
      BenchmarkInputs& in = need_inputs();
      if (task_done(t, ctx.out)) return st;
      const fs::path ckpt = ctx.out / (t.outputs.front() + ".ckpt");
      std::error_code ec;
      if (fs::is_regular_file(ckpt, ec))
        std::cerr << "benchmark: task " << t.id << ": resuming from checkpoint " << ckpt.string() << "\n";
      (void)fqe_model_artifact(in, cfg, ope::fqe::parse_variant(t.variant), t.reward, t.target, t.seed);
      return st;
    }
    case TaskKind::kEstimate: {
      BenchmarkInputs& in = need_inputs();
      for (std::size_t k : t.jobs) {
        const Job& job = g.jobs[k];
        const std::string key = job_key(job, cfg, in.data_hash);
        if (ctx.cache->has(key)) {
          ++st.jobs_cached;
          continue;
        }
        ctx.cache->store(key, run_method(in, cfg, job));
        ++st.jobs_executed;
      }
      return st;
    }
  }
  return st;
}

TaskRunStats run_task_graph(const TaskGraph& g, const std::vector<char>& needed,
                            const std::function<TaskRunStats(std::size_t)>& run, int n_threads, bool progress) {
  check_worker_count(n_threads);
  const std::size_t n = g.tasks.size();
  if (needed.size() != n)
    F1OPE_THROW(ShapeError, "eval.E1713", "run_task_graph: ", n, " tasks but ", needed.size(), " needed flags");
  const std::vector<double> bl = bottom_levels(g);
  std::vector<int> missing(n, 0);
  std::vector<std::vector<std::size_t>> users(n);
  std::vector<double> costs;
  std::vector<std::size_t> bar_index(n, 0);
  for (std::size_t i = 0; i < n; ++i) {
    if (!needed[i]) continue;
    for (std::size_t d : g.tasks[i].deps)
      if (needed[d]) {
        ++missing[i];
        users[d].push_back(i);
      }
    bar_index[i] = costs.size();
    costs.push_back(std::max(1e-3, g.tasks[i].cost));
  }
  auto cmp = [&](std::size_t a, std::size_t b) { return bl[a] != bl[b] ? bl[a] > bl[b] : a < b; };
  std::set<std::size_t, decltype(cmp)> ready(cmp);
  std::size_t todo = 0;
  for (std::size_t i = 0; i < n; ++i)
    if (needed[i]) {
      ++todo;
      if (missing[i] == 0) ready.insert(i);
    }
  ProgressBar bar("benchmark", costs.empty() ? std::vector<double>{1.0} : costs, !progress);
  std::mutex mu;
  std::condition_variable cv;
  std::size_t finished = 0;
  bool failed = false, stopping = false;
  std::exception_ptr first_error;
  TaskRunStats total;
  const int workers = std::max(1, std::min<int>(n_threads, static_cast<int>(todo)));
  auto worker = [&] {
    if (workers > 1) omp_set_num_threads(1);  // per-thread ICV: model code runs single-threaded per task
    for (;;) {
      std::size_t i = 0;
      {
        std::unique_lock<std::mutex> lock(mu);
        cv.wait(lock, [&] { return failed || stopping || finished == todo || !ready.empty(); });
        if (!failed && stop_requested()) stopping = true;  // SIGTERM: no new task
        if (failed || stopping || ready.empty()) {
          cv.notify_all();
          return;
        }
        i = *ready.begin();
        ready.erase(ready.begin());
      }
      try {
        const TaskRunStats s = run(i);
        bar.job_done(bar_index[i], g.tasks[i].id);
        std::lock_guard<std::mutex> lock(mu);
        total.jobs_executed += s.jobs_executed;
        total.jobs_cached += s.jobs_cached;
        ++finished;
        for (std::size_t u : users[i])
          if (--missing[u] == 0) ready.insert(u);
      } catch (...) {
        std::lock_guard<std::mutex> lock(mu);
        if (!first_error) first_error = std::current_exception();
        failed = true;
      }
      cv.notify_all();
    }
  };
  if (workers == 1) {
    worker();
  } else {
    std::vector<std::thread> pool;
    for (int k = 0; k < workers; ++k) pool.emplace_back(worker);
    for (auto& th : pool) th.join();
  }
  bar.finish();
  if (first_error) std::rethrow_exception(first_error);
  if (finished < todo && stop_requested())
    F1OPE_THROW(Interrupted, "eval.E1714", "benchmark stopped on request after ", finished, " of ", todo, " tasks");
  return total;
}

}  // namespace f1ope::eval
