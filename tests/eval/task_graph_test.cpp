// Unit tests of the benchmark task graph (eval/task_graph.hpp): the tasks and dependencies the
// grid gives (ensemble members and their join, one FQE training per target, estimate groups), the
// critical path and the list-scheduling simulation on small hand-computed graphs.
#include "f1ope/eval/task_graph.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <map>
#include <nlohmann/json.hpp>

#include "f1ope/core/error.hpp"
#include "support/test_util.hpp"

namespace {

using namespace f1ope;
using namespace f1ope::eval;

Task task(const std::string& id, double cost, std::vector<std::size_t> deps, int cpus = 1) {
  Task t;
  t.id = id;
  t.cost = cost;
  t.deps = std::move(deps);
  t.cpus = cpus;
  return t;
}

std::size_t find(const TaskGraph& g, const std::string& id) {
  for (std::size_t i = 0; i < g.tasks.size(); ++i)
    if (g.tasks[i].id == id) return i;
  ADD_FAILURE() << "no task " << id;
  return 0;
}

std::vector<std::string> dep_ids(const TaskGraph& g, const std::string& id) {
  std::vector<std::string> v;
  for (std::size_t d : g.tasks[find(g, id)].deps) v.push_back(g.tasks[d].id);
  std::sort(v.begin(), v.end());
  return v;
}

BenchmarkConfig small_config() {
  BenchmarkConfig c;
  c.methods = {"nm-mse", "adm5", "fqe-dd", "dr-wis", "fqe-l2", "wis", "tpdwis", "simulation"};
  c.rewards = {"progress", "lifetime"};
  c.seeds = {0};
  c.params["mb_steps"] = "1000";
  c.params["mb_hidden"] = "128,128";
  c.params["fqe_steps"] = "2000";
  c.params["fqe_hidden"] = "64,64";
  return c;
}

}  // namespace

// Diamond A -> {B, C} -> D: the critical path is A, C, D (4 + 3 + 1); one core runs everything
// one after the other (10), two cores run B and C side by side (4 + 3 + 1 = 8).
TEST(TaskGraph, CriticalPathAndListSchedulingOnADiamond) {
  TaskGraph g;
  g.tasks = {task("A", 4, {}), task("B", 2, {0}), task("C", 3, {0}), task("D", 1, {1, 2})};
  const auto path = critical_path(g);
  ASSERT_EQ(path, (std::vector<std::size_t>{0, 2, 3}));
  EXPECT_DOUBLE_EQ(path_wall(g, path), 8.0);
  EXPECT_DOUBLE_EQ(simulate_wall(g, 1, 1), 10.0);
  EXPECT_DOUBLE_EQ(simulate_wall(g, 1, 2), 8.0);
  EXPECT_DOUBLE_EQ(simulate_wall(g, 4, 1), 8.0);  // more machines cannot beat the critical path
  const auto bl = bottom_levels(g);
  EXPECT_EQ(bl, (std::vector<double>{8, 3, 4, 1}));
  EXPECT_THROW_MSG(simulate_wall(g, 0, 2), ConfigError, "[f1ope.eval.E1711]");
}

// The list scheduler starts the task with the longest remaining path first: X (5) alone, Y (1)
// before Z (5). On 2 cores: X and Y at 0, Z at 1 -> 6. On 1 core: Y first (bottom level 6), then
// X and Z tie at 5 and go in graph order: 1 + 5 + 5 = 11. A 2-core task (cost 3, wall 3 / 1.5 = 2)
// takes a whole 2-core machine: with it the 2-core single machine needs 2 more.
TEST(TaskGraph, ListSchedulerPrioritisesLongestRemainingPath) {
  TaskGraph g;
  g.tasks = {task("X", 5, {}), task("Y", 1, {}), task("Z", 5, {1})};
  EXPECT_DOUBLE_EQ(simulate_wall(g, 1, 2), 6.0);
  EXPECT_DOUBLE_EQ(simulate_wall(g, 1, 1), 11.0);
  EXPECT_DOUBLE_EQ(simulate_wall(g, 2, 1), 6.0);
  g.tasks.push_back(task("W", 3, {}, 2));
  EXPECT_DOUBLE_EQ(task_wall(g.tasks[3]), 2.0);
  // W (bottom level 2) waits behind Y (6) and X, Z (5): X and Y at 0, Z at 1 (with X), W at 6.
  EXPECT_DOUBLE_EQ(simulate_wall(g, 1, 2), 8.0);
  // Two machines: X, Y on one, W on the other at 0; Z at 1 -> 6.
  EXPECT_DOUBLE_EQ(simulate_wall(g, 2, 2), 6.0);
}

TEST(TaskGraph, GridTasksDependenciesAndGroups) {
  const BenchmarkConfig cfg = small_config();
  const std::vector<Job> jobs = make_grid(cfg);
  TaskGraphOptions opt;
  opt.dataset = true;
  opt.targets = {"agent_a", "agent_b"};
  const TaskGraph g = make_task_graph(cfg, jobs, opt);
  std::map<std::string, int> per_stage;
  for (const Task& t : g.tasks) ++per_stage[task_kind_name(t.kind)];
  EXPECT_EQ(per_stage["dataset"], 1);
  EXPECT_EQ(per_stage["mb-train"], 1 + 5);  // nm-mse whole, adm5 as 5 members
  EXPECT_EQ(per_stage["mb-join"], 1);
  EXPECT_EQ(per_stage["fqe-train"], 2 * 2 * 2);  // {l2, dd} x 2 rewards x 2 targets
  // Estimate groups: nm-mse, adm5, simulation, IS (wis + tpdwis), fqe-dd + dr-wis per reward,
  // fqe-l2 per reward.
  EXPECT_EQ(per_stage["estimate"], 3 + 1 + 2 + 2);
  EXPECT_EQ(per_stage["report"], 1);
  // Topological order, dataset first.
  for (std::size_t i = 0; i < g.tasks.size(); ++i)
    for (std::size_t d : g.tasks[i].deps) EXPECT_LT(d, i) << g.tasks[i].id;
  EXPECT_EQ(g.tasks.front().id, "dataset");
  EXPECT_EQ(dep_ids(g, "mb-join/adm5/seed0"),
            (std::vector<std::string>{"mb-train/adm5/seed0/member0", "mb-train/adm5/seed0/member1",
                                      "mb-train/adm5/seed0/member2", "mb-train/adm5/seed0/member3",
                                      "mb-train/adm5/seed0/member4"}));
  EXPECT_EQ(dep_ids(g, "mb-train/adm5/seed0/member3"), (std::vector<std::string>{"dataset"}));
  EXPECT_EQ(dep_ids(g, "estimate/mb/adm5/all/seed0"), (std::vector<std::string>{"mb-join/adm5/seed0"}));
  EXPECT_EQ(dep_ids(g, "estimate/fqe-dd+dr/progress/all/seed0"),
            (std::vector<std::string>{"fqe-train/dd/progress/agent_a/seed0",
                                      "fqe-train/dd/progress/agent_b/seed0"}));
  EXPECT_EQ(dep_ids(g, "estimate/is/all"), (std::vector<std::string>{"dataset"}));
  const Task& is = g.tasks[find(g, "estimate/is/all")];
  EXPECT_EQ(is.jobs.size(), 4u);  // 2 methods x 2 rewards share the target's log-probs
  EXPECT_EQ(g.tasks[find(g, "estimate/fqe-dd+dr/lifetime/all/seed0")].jobs.size(), 2u);
  EXPECT_EQ(dep_ids(g, "report").size(), static_cast<std::size_t>(per_stage["estimate"]));
  std::size_t jobs_in_tasks = 0;
  for (const Task& t : g.tasks) jobs_in_tasks += t.jobs.size();
  EXPECT_EQ(jobs_in_tasks, jobs.size());

  // Costs: a member is a fifth of the ensemble; training tasks cost steps x step cost.
  const Task& member = g.tasks[find(g, "mb-train/adm5/seed0/member0")];
  EXPECT_NEAR(member.cost, 1000 * mb_step_cost("adm", {128, 128}, 256) + 0.6, 1e-9);
  const Task& fqe = g.tasks[find(g, "fqe-train/dd/lifetime/agent_b/seed0")];
  EXPECT_NEAR(fqe.cost, 2000 * fqe_step_cost("dd", {64, 64}, 256) + 0.6, 1e-9);
  // At the paper's widths the step costs are the measured ones.
  EXPECT_NEAR(mb_step_cost("adm", {256, 256, 256, 256}, 256), 57e-3, 1e-12);
  EXPECT_NEAR(fqe_step_cost("dd", {256, 256, 256, 256}, 256), 5.2e-3, 1e-12);

  // The critical path runs dataset -> the longest training -> its estimate group -> report.
  const auto path = critical_path(g);
  ASSERT_GE(path.size(), 3u);
  EXPECT_EQ(g.tasks[path.front()].id, "dataset");
  EXPECT_EQ(g.tasks[path.back()].id, "report");
  double longest = 0.0;
  for (const Task& t : g.tasks)
    if (t.kind == TaskKind::kMbTrain || t.kind == TaskKind::kFqeTrain) longest = std::max(longest, task_wall(t));
  EXPECT_DOUBLE_EQ(task_wall(g.tasks[path[1]]), longest);
  EXPECT_LE(simulate_wall(g, 64, 2), simulate_wall(g, 8, 2));
  EXPECT_GE(simulate_wall(g, 512, 2), path_wall(g, path) - 1e-9);

  const auto j = nlohmann::json::parse(plan_json(g, cfg));
  EXPECT_EQ(j["schema"], "f1ope.plan.v1");
  EXPECT_EQ(j["tasks"].size(), g.tasks.size());
  EXPECT_EQ(j["tasks"][find(g, "mb-join/adm5/seed0")]["deps"].size(), 5u);
  EXPECT_NEAR(j["summary"]["critical_path_wall_s"].get<double>(), path_wall(g, path), 1e-9);
  EXPECT_NE(plan_summary(g).find("critical path"), std::string::npos);
}

TEST(TaskGraph, TargetAllWithoutTargetNamesIsAnError) {
  BenchmarkConfig cfg = small_config();
  cfg.methods = {"fqe-dd"};
  EXPECT_THROW_MSG(make_task_graph(cfg, make_grid(cfg), TaskGraphOptions{}), ConfigError, "[f1ope.eval.E1710]");
  cfg.model = "given.bin";  // a model file: nothing to train, no names needed
  const TaskGraph g = make_task_graph(cfg, make_grid(cfg), TaskGraphOptions{});
  for (const Task& t : g.tasks) EXPECT_NE(t.kind, TaskKind::kFqeTrain);
}
