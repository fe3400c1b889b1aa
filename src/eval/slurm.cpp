#include "f1ope/eval/slurm.hpp"

#include <sys/wait.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iomanip>
#include <set>
#include <sstream>

#include "f1ope/core/atomic_file.hpp"
#include "f1ope/core/error.hpp"
#include "f1ope/eval/task_runner.hpp"

namespace f1ope::eval {

namespace fs = std::filesystem;

CommandResult run_command(const std::string& command) {
  CommandResult r;
  FILE* p = popen((command + " 2>&1").c_str(), "r");
  if (!p) return r;
  char buf[4096];
  std::size_t n = 0;
  while ((n = fread(buf, 1, sizeof buf, p)) > 0) r.out.append(buf, n);
  const int st = pclose(p);
  r.status = WIFEXITED(st) ? WEXITSTATUS(st) : -1;
  return r;
}

std::string shell_quote(const std::string& s) {
  std::string q = "'";
  for (char c : s) q += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return q + "'";
}

bool slurm_queue(std::map<std::string, QueueEntry>* queue) {
  std::map<std::string, QueueEntry>& q = *queue;
  q.clear();
  const CommandResult r = run_command("squeue -h -r -o '%i|%T|%r'");
  if (r.status != 0) return false;
  std::istringstream is(r.out);
  std::string line;
  while (std::getline(is, line)) {
    const auto a = line.find('|');
    const auto b = a == std::string::npos ? a : line.find('|', a + 1);
    if (b == std::string::npos) continue;
    q[line.substr(0, a)] = QueueEntry{line.substr(a + 1, b - a - 1), line.substr(b + 1)};
  }
  return true;
}

namespace {

std::string file_name_of(const std::string& task) {
  std::string s = task;
  for (char& c : s)
    if (c == '/') c = '~';
  return s;
}

std::vector<std::string> split(const std::string& s, char sep) {
  std::vector<std::string> out;
  std::string item;
  std::istringstream is(s);
  while (std::getline(is, item, sep))
    if (!item.empty()) out.push_back(item);
  return out;
}

// One submitted array element.
struct Submitted {
  std::string job, index, log;
  std::vector<std::string> tasks;
  std::string element() const { return job + "_" + index; }
};

fs::path submissions_file(const fs::path& out) { return out / "slurm" / "submissions.tsv"; }

std::vector<Submitted> read_submissions(const fs::path& out) {
  std::vector<Submitted> v;
  std::ifstream f(submissions_file(out));
  std::string line;
  while (std::getline(f, line)) {
    const auto parts = split(line, '\t');
    if (parts.size() < 4) continue;
    v.push_back(Submitted{parts[0], parts[1], parts[3], split(parts[2], ',')});
  }
  return v;
}

bool is_running(const std::string& state) {
  return state == "RUNNING" || state == "COMPLETING" || state == "CONFIGURING" || state == "STAGE_OUT";
}

// Latest submitted element of each task.
std::map<std::string, const Submitted*> latest_element(const std::vector<Submitted>& subs) {
  std::map<std::string, const Submitted*> m;
  for (const auto& s : subs)
    for (const auto& t : s.tasks) m[t] = &s;
  return m;
}

std::string minutes_text(double seconds) { return std::to_string(static_cast<long long>(std::ceil(seconds / 60.0))); }

int next_submission_number(const fs::path& dir) {
  int n = 0;
  std::error_code ec;
  if (fs::is_directory(dir, ec))
    for (const auto& e : fs::directory_iterator(dir, ec))
      if (e.path().extension() == ".sbatch") {
        try {
          n = std::max(n, std::stoi(e.path().filename().string()));
        } catch (const std::exception&) {
        }
      }
  return n + 1;
}

}  // namespace

SlurmSubmitResult submit_slurm(const TaskGraph& g, const fs::path& out, const SlurmOptions& o) {
  SlurmSubmitResult res;
  const fs::path dir = out / "slurm";
  fs::create_directories(dir / "logs");
  const std::vector<char> needed = needed_tasks(g, out);
  std::map<std::string, QueueEntry> queue;
  if (!slurm_queue(&queue))
    F1OPE_THROW(IoError, "eval.E1715", "squeue does not answer: is Slurm running here? (", run_command("squeue").out, ")");
  const std::vector<Submitted> subs = read_submissions(out);
  const auto latest = latest_element(subs);
  // Where each task's output will come from: a live element of an earlier submission, or an
  // array of this one (job ids, for the dependencies).
  std::map<std::size_t, std::string> producer;
  std::map<std::string, std::size_t> index_of;
  for (std::size_t i = 0; i < g.tasks.size(); ++i) index_of[g.tasks[i].id] = i;
  std::vector<char> submit(g.tasks.size(), 0);
  for (std::size_t i = 0; i < g.tasks.size(); ++i) {
    if (!needed[i]) {
      ++res.done;
      continue;
    }
    const auto it = latest.find(g.tasks[i].id);
    if (it != latest.end() && queue.count(it->second->element())) {
      producer[i] = it->second->job;
      ++res.live;
      continue;
    }
    submit[i] = 1;
  }
  const int n = next_submission_number(dir);
  std::string records;
  for (TaskKind stage : task_stages()) {
    // Resource / dependency classes of this stage's tasks.
    std::map<std::pair<std::pair<int, double>, std::set<std::string>>, std::vector<std::size_t>> classes;
    for (std::size_t i = 0; i < g.tasks.size(); ++i) {
      if (!submit[i] || g.tasks[i].kind != stage) continue;
      std::set<std::string> deps;
      for (std::size_t d : g.tasks[i].deps)
        if (producer.count(d)) deps.insert(producer.at(d));
      classes[{{g.tasks[i].cpus, g.tasks[i].mem_mb}, deps}].push_back(i);
    }
    int k = 0;
    for (const auto& [cls, tasks] : classes) {
      // Pack the tasks into elements of at least chunk_s (and at most max_array elements).
      double total = 0.0;
      for (std::size_t i : tasks) total += task_wall(g.tasks[i]);
      const double chunk = std::max(o.chunk_s, total / std::max(1, o.max_array));
      std::vector<std::vector<std::size_t>> elements;
      double acc = chunk;
      for (std::size_t i : tasks) {
        if (acc >= chunk) {
          elements.emplace_back();
          acc = 0.0;
        }
        elements.back().push_back(i);
        acc += task_wall(g.tasks[i]);
      }
      double longest = 0.0;
      std::ostringstream lines;
      for (const auto& e : elements) {
        double w = 0.0;
        for (std::size_t j = 0; j < e.size(); ++j) {
          lines << (j ? "," : "") << g.tasks[e[j]].id;
          w += task_wall(g.tasks[e[j]]);
        }
        lines << "\n";
        longest = std::max(longest, w);
      }
      const std::string base = std::to_string(n) + "-" + task_kind_name(stage) + "-" + std::to_string(k++);
      const fs::path tasks_file = dir / (base + ".tasks");
      const fs::path script = dir / (base + ".sbatch");
      const std::string log_pattern = (dir / "logs" / (base + "-%A_%a.log")).string();
      const std::string log_env = (dir / "logs" / (base + "-")).string();
      write_file_atomically(tasks_file, lines.str());
      const int cpus = cls.first.first;
      std::ostringstream sh;
      sh << "#!/bin/bash\n"
         << "#SBATCH --job-name=f1ope-" << task_kind_name(stage) << "\n"
         << "#SBATCH --array=0-" << elements.size() - 1 << "\n"
         << "#SBATCH --ntasks=1\n"
         << "#SBATCH --cpus-per-task=" << cpus << "\n"
         << "#SBATCH --mem=" << static_cast<long long>(std::ceil(cls.first.second)) << "M\n"
         << "#SBATCH --time=" << minutes_text(o.time_margin * longest + 300.0) << "\n"
         << "#SBATCH --requeue\n"
         << "#SBATCH --kill-on-invalid-dep=yes\n"
         << "#SBATCH --signal=TERM@" << o.signal_s << "\n"
         << "#SBATCH --open-mode=append\n"
         << "#SBATCH --output=" << log_pattern << "\n";
      if (!o.partition.empty()) sh << "#SBATCH --partition=" << o.partition << "\n";
      if (!o.account.empty()) sh << "#SBATCH --account=" << o.account << "\n";
      if (!o.qos.empty()) sh << "#SBATCH --qos=" << o.qos << "\n";
      for (const auto& x : o.extra) sh << "#SBATCH " << x << "\n";
      sh << "# f1ope benchmark, stage " << task_kind_name(stage) << ": " << tasks.size() << " tasks in "
         << elements.size() << " elements (" << tasks_file.filename().string() << ", one line per element)\n";
      for (const auto& s : o.setup) sh << s << "\n";
      sh << "export OMP_NUM_THREADS=" << cpus << "\n"
         << "export F1OPE_TASK_LOG=" << shell_quote(log_env) << "\"${SLURM_ARRAY_JOB_ID}_${SLURM_ARRAY_TASK_ID}.log\"\n"
         << "srun --ntasks=1 --cpus-per-task=" << cpus << " " << shell_quote(o.cli) << " benchmark";
      for (const auto& a : o.args) sh << " " << shell_quote(a);
      sh << " --run-tasks " << shell_quote(tasks_file.string()) << " --task-index \"$SLURM_ARRAY_TASK_ID\"\n"
         << "rc=$?\n"
         << "if [ \"$rc\" -eq 75 ]; then\n"
         << "  echo \"f1ope: stopped after a checkpoint; requeueing ${SLURM_ARRAY_JOB_ID}_${SLURM_ARRAY_TASK_ID}\"\n"
         << "  scontrol requeue \"${SLURM_ARRAY_JOB_ID}_${SLURM_ARRAY_TASK_ID}\"\n"
         << "fi\n"
         << "exit $rc\n";
      write_file_atomically(script, sh.str());
      std::string dep;
      for (const auto& d : cls.second) dep += ":" + d;
      const std::string cmd =
          "sbatch --parsable" + (dep.empty() ? std::string() : " --dependency=afterok" + dep) + " " + shell_quote(script.string());
      const CommandResult r = run_command(cmd);
      std::string job = r.out.substr(0, r.out.find_first_of(";\n"));
      if (r.status != 0 || job.empty() || job.find_first_not_of("0123456789") != std::string::npos)
        F1OPE_THROW(IoError, "eval.E1715", "sbatch failed for ", script.string(), " (exit ", r.status, "): ", r.out);
      for (std::size_t e = 0; e < elements.size(); ++e) {
        std::string ids;
        for (std::size_t i : elements[e]) {
          ids += (ids.empty() ? "" : ",") + g.tasks[i].id;
          producer[i] = job;
        }
        records += job + "\t" + std::to_string(e) + "\t" + ids + "\t" + log_env + job + "_" + std::to_string(e) + ".log\n";
      }
      res.job_ids.push_back(job);
      ++res.arrays;
      res.elements += static_cast<int>(elements.size());
      res.tasks += static_cast<int>(tasks.size());
      std::ostringstream line;
      line << "slurm: " << std::left << std::setw(10) << task_kind_name(stage) << std::right << " job " << job << ": "
           << tasks.size() << " tasks in " << elements.size() << " elements, " << cpus << " CPU(s), "
           << static_cast<long long>(cls.first.second) << " MB, time " << minutes_text(o.time_margin * longest + 300.0)
           << " min" << (dep.empty() ? std::string() : ", afterok" + dep) << "\n";
      res.text += line.str();
      // Record as we go: a later sbatch failure leaves the earlier arrays known to --status.
      std::string all;
      std::error_code ec;
      if (fs::is_regular_file(submissions_file(out), ec)) all = read_file(submissions_file(out));
      write_file_atomically(submissions_file(out), all + records);
      records.clear();
    }
  }
  return res;
}

SlurmStatus slurm_status(const TaskGraph& g, const fs::path& out) {
  SlurmStatus st;
  std::map<std::string, QueueEntry> queue;
  const bool queue_ok = slurm_queue(&queue);
  st.active = !queue_ok && fs::is_regular_file(submissions_file(out));  // unknown: assume still running
  const std::vector<Submitted> subs = read_submissions(out);
  const auto latest = latest_element(subs);
  std::map<TaskKind, StageStatus> per;
  bool all_done = true;
  int blocked = 0;
  // A task waiting on a failed (or blocked) task is blocked: it counts as pending, but nothing in
  // the queue will run it (Slurm drops it: --kill-on-invalid-dep).
  std::vector<char> bad(g.tasks.size(), 0);
  for (std::size_t i = 0; i < g.tasks.size(); ++i) {
    const Task& t = g.tasks[i];
    StageStatus& s = per[t.kind];
    s.stage = task_kind_name(t.kind);
    if (task_done(t, out)) {
      ++s.done;
      continue;
    }
    all_done = false;
    bool waits_on_failure = false;
    for (std::size_t d : t.deps) waits_on_failure = waits_on_failure || bad[d];
    const auto it = latest.find(t.id);
    const auto q = it == latest.end() ? queue.end() : queue.find(it->second->element());
    if (q != queue.end()) {
      if (is_running(q->second.state)) {
        ++s.running;
        st.active = true;
      } else {
        ++s.pending;
        if (q->second.reason.find("DependencyNeverSatisfied") != std::string::npos || waits_on_failure) {
          bad[i] = 1;
          ++blocked;
        } else {
          st.active = true;
        }
      }
      continue;
    }
    const fs::path marker = out / "slurm" / "failed" / file_name_of(t.id);
    std::error_code ec;
    bad[i] = 1;
    if (waits_on_failure && !fs::is_regular_file(marker, ec)) {
      ++s.pending;
      ++blocked;
      continue;
    }
    if (fs::is_regular_file(marker, ec)) {
      ++s.failed;
      const std::string text = read_file(marker);
      const auto nl = text.find('\n');
      const std::string first = text.substr(0, nl);
      st.failed.push_back(FailedTask{t.id, first.rfind("log: ", 0) == 0 ? first.substr(5) : first,
                                     nl == std::string::npos ? "" : text.substr(nl + 1)});
    } else if (it != latest.end()) {
      ++s.failed;  // submitted, gone from the queue, no output: killed (time limit, node failure)
      st.failed.push_back(FailedTask{t.id, it->second->log, "no result and no longer in the queue (see the log)"});
    } else {
      bad[i] = 0;
      ++s.unsubmitted;
    }
  }
  st.complete = all_done;
  std::ostringstream os;
  os << std::left << std::setw(11) << "stage" << std::right << std::setw(7) << "done" << std::setw(9) << "running"
     << std::setw(9) << "pending" << std::setw(8) << "failed" << std::setw(13) << "unsubmitted" << "\n";
  for (TaskKind k : task_stages()) {
    const auto it = per.find(k);
    if (it == per.end()) continue;
    const StageStatus& s = it->second;
    st.stages.push_back(s);
    os << std::left << std::setw(11) << s.stage << std::right << std::setw(7) << s.done << std::setw(9) << s.running
       << std::setw(9) << s.pending << std::setw(8) << s.failed << std::setw(13) << s.unsubmitted << "\n";
  }
  for (const auto& f : st.failed) {
    std::string err = f.error;
    while (!err.empty() && err.back() == '\n') err.pop_back();
    os << "failed: " << f.id << "\n  log: " << f.log << "\n  " << err << "\n";
  }
  if (!queue_ok) os << "queue: squeue did not answer (running/pending unknown; shown as failed/unsubmitted)\n";
  if (blocked > 0) os << "blocked: " << blocked << " pending task(s) wait on failed tasks (resubmit after fixing them)\n";
  os << (st.complete ? "status: complete\n" : st.active ? "status: in progress\n" : "status: incomplete (nothing queued)\n");
  st.text = os.str();
  return st;
}

std::vector<std::string> read_task_line(const fs::path& file, int index) {
  std::ifstream f(file);
  if (!f) F1OPE_THROW(IoError, "eval.E1716", "cannot read the task list ", file.string());
  std::string line;
  for (int i = 0; std::getline(f, line); ++i)
    if (i == index) return split(line, ',');
  F1OPE_THROW(IoError, "eval.E1716", "task list ", file.string(), " has no line ", index);
}

void mark_task_failed(const fs::path& out, const std::string& task, const std::string& error, const std::string& log) {
  write_file_atomically(out / "slurm" / "failed" / file_name_of(task), "log: " + log + "\n" + error + "\n");
}

void clear_task_failed(const fs::path& out, const std::string& task) {
  std::error_code ec;
  fs::remove(out / "slurm" / "failed" / file_name_of(task), ec);
}

}  // namespace f1ope::eval
