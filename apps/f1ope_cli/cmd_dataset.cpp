// `f1ope_cli dataset build | info | export | render`: collect the benchmark dataset (§3.3/§3.4),
// inspect it (Table 3.4 composition, per-agent returns), flatten it to CSV and draw it (Fig. 3.8).
#include <yaml-cpp/yaml.h>

#include <omp.h>

#include <chrono>
#include <exception>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <memory>
#include <sstream>

#include "command_registry.hpp"
#include "f1ope/agents/stochastic_agent.hpp"
#include "f1ope/core/data_dir.hpp"
#include "f1ope/core/atomic_file.hpp"
#include "f1ope/core/error.hpp"
#include "f1ope/core/progress.hpp"
#include "f1ope/core/version.hpp"
#include "f1ope/data/benchmark_dataset.hpp"
#include "f1ope/data/dataset.hpp"
#include "f1ope/data/ground_truth.hpp"
#include "f1ope/data/dataset_set.hpp"
#include "f1ope/data/hdf5_io.hpp"
#include "f1ope/data/protocol.hpp"
#include "f1ope/data/render.hpp"
#include "f1ope/data/rewards.hpp"
#include "f1ope/map/render.hpp"
#include "f1ope/map/track_map.hpp"
#include "f1ope/sim/world.hpp"
#include "f1ope/sim/world_config.hpp"

namespace fs = std::filesystem;
using namespace f1ope;

namespace {

std::string fmt(double v, int prec = 2) {
  char b[64];
  std::snprintf(b, sizeof b, "%.*f", prec, v);
  return b;
}

/// Prints the Table 3.4 composition of one or more files (one column each, plus total).
void print_composition(const std::vector<std::string>& labels, const std::vector<data::Composition>& comps,
                       std::ostream& os) {
  data::Composition tot;
  for (const auto& c : comps) {
    tot.agents += c.agents;
    tot.ftg += c.ftg;
    tot.pp += c.pp;
    tot.trajectories += c.trajectories;
    tot.terminations += c.terminations;
    tot.transitions += c.transitions;
  }
  char line[256];
  std::string head = "                  ";
  for (const auto& l : labels) {
    std::snprintf(line, sizeof line, " %14s", l.c_str());
    head += line;
  }
  if (comps.size() > 1) head += "          Total";
  os << head << "\n";
  auto row = [&](const char* name, auto get) {
    std::snprintf(line, sizeof line, "%-18s", name);
    std::string s = line;
    for (const auto& c : comps) {
      std::snprintf(line, sizeof line, " %14lld", static_cast<long long>(get(c)));
      s += line;
    }
    if (comps.size() > 1) {
      std::snprintf(line, sizeof line, " %14lld", static_cast<long long>(get(tot)));
      s += line;
    }
    os << s << "\n";
  };
  row("Nr. Agents", [](const data::Composition& c) { return c.agents; });
  row("FTG", [](const data::Composition& c) { return c.ftg; });
  row("PP", [](const data::Composition& c) { return c.pp; });
  row("Nr. Trajectories", [](const data::Composition& c) { return c.trajectories; });
  row("Nr. Terminations", [](const data::Composition& c) { return c.terminations; });
  row("Nr. Transitions", [](const data::Composition& c) { return c.transitions; });
}

/// Per-agent statistics: trajectories, terminations, mean length, mean +- std of each return.
void print_agents(const data::Dataset& ds, double gamma, std::ostream& os) {
  data::GroundTruthOptions o;
  o.gamma = gamma;
  o.all_agents = true;
  const data::GroundTruth gt = data::compute_ground_truth(ds, o);
  char line[512];
  std::snprintf(line, sizeof line, "%-60s %-5s %-3s %5s %5s %12s %6s %16s %16s %16s %16s\n", "agent", "role", "fam",
                "traj", "term", "cone/col/int", "len", "progress", "checkpoint", "lifetime", "min_action");
  os << line;
  for (size_t a = 0; a < ds.agents.size(); ++a) {
    const auto& ag = ds.agents[a];
    long long n = 0, term = 0, rows = 0, by_end[4] = {0, 0, 0, 0};
    for (const auto& t : ds.trajectories)
      if (t.agent_id == static_cast<int>(a)) {
        ++n;
        term += t.terminal;
        rows += t.length;
        by_end[static_cast<int>(t.end) & 3] += 1;
      }
    if (n == 0) continue;
    std::string cols;
    for (data::Reward r : data::kAllRewards) {
      const auto& s = gt.at(data::reward_name(r)).at(ag.name);
      std::snprintf(line, sizeof line, " %16s", (fmt(s.mean) + " +- " + fmt(s.std)).c_str());
      cols += line;
    }
    const std::string ends =
        std::to_string(by_end[1]) + "/" + std::to_string(by_end[2]) + "/" + std::to_string(by_end[3]);
    std::snprintf(line, sizeof line, "%-60s %-5s %-3s %5lld %5lld %12s %6.1f", ag.name.c_str(), data::role_name(ag.role),
                  ag.family.c_str(), n, term, ends.c_str(), static_cast<double>(rows) / static_cast<double>(n));
    os << line << cols << "\n";
  }
  os << "(returns: mean +- population std of sum_t gamma^t r_t, gamma = " << gamma << ")\n";
}

void info(const std::vector<std::string>& files, double gamma, bool agents_table) {
  std::vector<data::Dataset> sets;
  std::vector<std::string> labels;
  std::vector<data::Composition> comps;
  for (const auto& f : files) {
    sets.push_back(data::read_dataset(f));
    const auto& m = sets.back().meta;
    labels.push_back(m.split.empty() ? fs::path(f).stem().string() : m.split);
    comps.push_back(sets.back().composition());
    std::cout << "file:          " << f << "\n"
              << "split:         " << m.split << "\n"
              << "schema:        " << m.schema_version << ", written by f1ope " << m.f1ope_version << "\n"
              << "created by:    " << m.created_by << "\n"
              << "seed:          " << m.seed << "\n"
              << "map:           " << m.map_path << " (hash " << m.map_hash << ")\n"
              << "world:         " << std::count(m.world_yaml.begin(), m.world_yaml.end(), '\n') << " lines of YAML\n"
              << "collection:    " << (m.collection_id.empty() ? std::string("(not recorded)") : m.collection_id) << "\n"
              << "extras:        " << (sets.back().has_final_observations() ? "final observations" : "no final observations")
              << (sets.back().has_log_probs ? "" : ", no behaviour log-probs")
              << (sets.back().latency.size() ? ", latency" : "")
              << (sets.back().message_drops.empty() ? "" : ", message drops") << "\n\n";
  }
  // Files shown together should be one collection (same build and map): say so when not.
  std::vector<data::SetMember> members;
  for (size_t i = 0; i < sets.size(); ++i) members.push_back({files[i], &sets[i].meta});
  try {
    data::check_same_collection(members);
  } catch (const ConfigError& e) {
    std::cerr << "warning: " << e.what() << "\n";
  }
  print_composition(labels, comps, std::cout);
  if (agents_table)
    for (size_t i = 0; i < sets.size(); ++i) {
      std::cout << "\n" << files[i] << ":\n";
      print_agents(sets[i], gamma, std::cout);
    }
}

void export_csv(const std::string& file, const std::string& out) {
  const data::Dataset ds = data::read_dataset(file);
  write_atomically(out, [&](const fs::path& tmp) {
    std::ofstream os(tmp, std::ios::binary | std::ios::trunc);
    if (!os) F1OPE_THROW(IoError, "data.E510", "cannot open ", tmp, " for writing");
    os << "trajectory_id,agent,agent_id,role,start_index,timestep,poses_x,poses_y,theta,theta_sin,theta_cos,"
          "linear_vels_x,linear_vels_y,ang_vels_z,previous_action_steer,previous_action_speed,action_steer,"
          "action_speed,action_absolute_steer,action_absolute_speed,log_prob_steer,log_prob_speed,terminal,timeout,"
          "reward_progress,reward_checkpoint,reward_lifetime,reward_min_action,timestamp_state,timestamp_action,"
          "true_x,true_y,true_theta";
    for (int k = 0; k < sim::kNumRays; ++k) os << ",lidar_" << k;
    os << "\n";
    char b[64];
    auto num = [&](double v) {
      std::snprintf(b, sizeof b, ",%.17g", v);  // round-trip precision
      os << b;
    };
    for (Eigen::Index r = 0; r < ds.num_rows(); ++r) {
      const auto& ag = ds.agents[static_cast<size_t>(ds.agent_id(r))];
      os << ds.trajectory_id(r) << ',' << ag.name << ',' << ds.agent_id(r) << ',' << data::role_name(ag.role) << ','
         << ds.start_index(r) << ',' << ds.obs.timestep(r);
      num(ds.obs.x(r));
      num(ds.obs.y(r));
      num(ds.obs.theta(r));
      num(std::sin(ds.obs.theta(r)));
      num(std::cos(ds.obs.theta(r)));
      num(ds.obs.vx(r));
      num(ds.obs.vy(r));
      num(ds.obs.omega(r));
      num(ds.obs.prev_steer(r));
      num(ds.obs.prev_speed(r));
      num(ds.actions(r, 0));
      num(ds.actions(r, 1));
      num(ds.actions_absolute(r, 0));
      num(ds.actions_absolute(r, 1));
      num(ds.log_probs(r, 0));
      num(ds.log_probs(r, 1));
      os << ',' << int(ds.terminals(r)) << ',' << int(ds.timeouts(r));
      for (data::Reward rw : data::kAllRewards) num(ds.rewards[rw](r));
      num(ds.t_state(r));
      num(ds.t_action(r));
      num(ds.true_pose(r, 0));
      num(ds.true_pose(r, 1));
      num(ds.true_pose(r, 2));
      for (int k = 0; k < sim::kNumRays; ++k) {
        std::snprintf(b, sizeof b, ",%.9g", static_cast<double>(ds.obs.scans(r, k)));
        os << b;
      }
      os << '\n';
    }
    os.flush();
    if (!os) F1OPE_THROW(IoError, "data.E511", "write to ", tmp, " failed");
  });
  std::cout << "wrote " << out << ": " << ds.num_rows() << " rows\n";
}

/// Fig. 3.8: every trajectory of the files on the map (drawing in data/render.hpp).
void render(const std::vector<std::string>& files, const std::string& map_yaml, const std::string& out, int scale,
            const std::string& only_agent, bool true_pose) {
  const map::TrackMap tm = map::load_track_map(map_yaml);
  std::vector<data::Dataset> sets;
  for (const auto& f : files) sets.push_back(data::read_dataset(f));
  std::vector<const data::Dataset*> ptrs;
  for (const auto& d : sets) ptrs.push_back(&d);
  data::TrajectoryRenderOptions opt;
  opt.scale = scale;
  opt.only_agent = only_agent;
  opt.true_pose = true_pose;
  const data::TrajectoryRender r = data::render_trajectories_png(out, ptrs, tm, opt);
  std::cout << "wrote " << out << ": " << r.trajectories << " trajectories, " << r.terminations << " terminations\n";
}

struct BuildArgs {
  std::string world, map, out = "data";
  std::uint64_t seed = 0;
  int jobs = 0;
  double scale = 1.0;
  std::vector<std::string> eval_agents;
  bool quiet = false;
};

/// The library's collection service (data/benchmark_dataset.hpp), also used by `benchmark`.
void build(const BuildArgs& a) {
  data::BenchmarkDatasetOptions o;
  o.world = a.world;
  o.map = a.map;
  o.out = a.out;
  o.seed = a.seed;
  o.scale = a.scale;
  o.eval_agents = a.eval_agents;
  o.threads = a.jobs;
  o.quiet = a.quiet;
  std::cout << data::build_benchmark_dataset(o).text;
}

}  // namespace

F1OPE_REGISTER_COMMANDS(30, [](CLI::App& root) {
  CLI::App* g = root.add_subcommand("dataset", "Build, inspect, export and draw the OPE dataset (HDF5)");
  g->require_subcommand(1);
  {
    auto* c = g->add_subcommand("build", "Collect the train/eval datasets of §3.4 (Table 3.4)");
    auto args = std::make_shared<BuildArgs>();
    c->add_option("--world", args->world, "world YAML, e.g. worlds/real.yaml")->required();
    c->add_option("--map", args->map, "map YAML, e.g. maps/lab_circuit/lab_circuit.yaml")->required();
    c->add_option("--out", args->out, "output directory (train.h5, eval.h5, composition.json, ground_truth.json)")
        ->capture_default_str();
    c->add_option("--seed", args->seed, "base seed (agent parameters and every episode)")->capture_default_str();
    c->add_option("--jobs", args->jobs, "OpenMP threads (0 = default); never changes the output")
        ->capture_default_str()
        ->check(CLI::Range(0, 1024));
    c->add_option("--scale", args->scale, "multiply the trajectories per agent (e.g. 0.02 for a tiny test set)")
        ->capture_default_str();
    c->add_option("--eval-agents", args->eval_agents,
                  "evaluation agents: policy names or YAML spec files of any registered family (default: the "
                  "thesis's 15)");
    c->add_flag("--quiet", args->quiet, "no progress bar");
    c->callback([args] { build(*args); });
  }
  {
    auto* c = g->add_subcommand("info", "Composition (Table 3.4) and per-agent return/termination statistics");
    auto files = std::make_shared<std::vector<std::string>>();
    auto gamma = std::make_shared<double>(data::kDefaultGamma);
    auto no_agents = std::make_shared<bool>(false);
    c->add_option("files", *files, "dataset files (train.h5 eval.h5 ...)")->required();
    c->add_option("--gamma", *gamma, "discount of the returns")->capture_default_str();
    c->add_flag("--no-agents", *no_agents, "only the composition table");
    c->callback([=] { info(*files, *gamma, !*no_agents); });
  }
  {
    auto* c = g->add_subcommand("export", "Flat CSV: one row per transition, every field");
    auto file = std::make_shared<std::string>();
    auto out = std::make_shared<std::string>();
    c->add_option("file", *file, "dataset file")->required();
    c->add_option("--csv", *out, "output CSV")->required();
    c->callback([=] { export_csv(*file, *out); });
  }
  {
    auto* c = g->add_subcommand("render", "Draw all trajectories on the map, terminations marked (Fig. 3.8)");
    auto files = std::make_shared<std::vector<std::string>>();
    auto map_yaml = std::make_shared<std::string>();
    auto out = std::make_shared<std::string>();
    auto agent = std::make_shared<std::string>();
    auto scale = std::make_shared<int>(4);
    auto true_pose = std::make_shared<bool>(false);
    c->add_option("files", *files, "dataset files")->required();
    c->add_option("--map", *map_yaml, "map YAML")->required();
    c->add_option("--out", *out, "output PNG")->required();
    c->add_option("--agent", *agent, "draw only this agent");
    c->add_option("--scale", *scale, "output pixels per map cell")->capture_default_str()->check(CLI::Range(1, 64));
    c->add_flag("--true-pose", *true_pose, "draw the ground-truth poses instead of the observed (estimated) ones");
    c->callback([=] { render(*files, *map_yaml, *out, *scale, *agent, *true_pose); });
  }
});
