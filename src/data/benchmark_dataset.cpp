#include "f1ope/data/benchmark_dataset.hpp"

#include <chrono>
#include <cstdio>
#include <memory>
#include <sstream>
#include <vector>

#include "f1ope/core/atomic_file.hpp"
#include "f1ope/core/data_dir.hpp"
#include "f1ope/core/progress.hpp"
#include "f1ope/core/version.hpp"
#include "f1ope/data/collection.hpp"
#include "f1ope/data/dataset.hpp"
#include "f1ope/data/ground_truth.hpp"
#include "f1ope/data/hdf5_io.hpp"
#include "f1ope/data/protocol.hpp"
#include "f1ope/data/rewards.hpp"
#include "f1ope/map/track_map.hpp"
#include "f1ope/sim/world_config.hpp"

namespace f1ope::data {

namespace {

Dataset make_split(const SplitPlan& split, std::vector<EpisodeLog> logs, const map::Track& track, DatasetMetadata meta) {
  std::vector<AgentRecord> records;
  for (const auto& pa : split.agents) records.push_back(agent_record(pa.name, split.role));
  Dataset ds = Dataset::from_episodes(logs, std::move(records), std::move(meta));
  compute_dataset_rewards(ds, track);
  return ds;
}

std::string fixed2(double v) {
  char b[64];
  std::snprintf(b, sizeof b, "%.2f", v);
  return b;
}

}  // namespace

GroundTruth policy_ground_truth(const PolicyGroundTruthOptions& o, Dataset* episodes_out) {
  if (o.episodes < 1 || o.targets.empty())
    F1OPE_THROW(ConfigError, "data.E1763", "policy ground truth: need episodes >= 1 (got ", o.episodes,
                ") and at least one target");
  const sim::WorldConfig cfg = sim::load_world_config(o.world);
  const auto tm = std::make_shared<const map::TrackMap>(map::load_track_map(o.map));
  const agents::RacelineResolver resolver = [tm](const std::string& name) -> const map::Raceline& {
    return tm->raceline(name);
  };
  std::vector<AgentRecord> records;
  std::vector<std::unique_ptr<agents::StochasticAgent>> owned;
  std::vector<EpisodeJob> jobs;
  std::vector<std::string> names;
  const CollectionOptions copt;
  for (std::size_t k = 0; k < o.targets.size(); ++k) {
    records.push_back(agent_record(o.targets[k], AgentRole::kEval));
    owned.push_back(agents::make_policy(records.back().name, resolver));
    for (const EpisodeRequest& r : round_robin_requests(o.episodes, derive_seed(o.seed, k), copt.num_start_points)) {
      jobs.push_back({owned.back().get(), r.start, r.seed});
      names.push_back(records.back().name);
    }
  }
  std::vector<EpisodeLog> logs = run_episode_jobs(cfg, tm, jobs, copt, o.threads);
  for (std::size_t i = 0; i < logs.size(); ++i) logs[i].agent_name = names[i];
  DatasetMetadata meta;
  meta.world_yaml = read_file(resolve_data_path(o.world));
  meta.map_path = o.map;
  meta.map_hash = map::track_map_hash(*tm);
  meta.seed = o.seed;
  meta.split = "eval";
  meta.f1ope_version = version();
  Dataset ds = Dataset::from_episodes(logs, std::move(records), std::move(meta));
  compute_dataset_rewards(ds, tm->track);
  GroundTruthOptions gopt;
  gopt.gamma = o.gamma;
  GroundTruth gt = compute_ground_truth(ds, gopt);
  if (episodes_out) *episodes_out = std::move(ds);
  return gt;
}

BenchmarkDatasetSummary build_benchmark_dataset(const BenchmarkDatasetOptions& a) {
  const auto t0 = std::chrono::steady_clock::now();
  const sim::WorldConfig cfg = sim::load_world_config(a.world);
  const auto tm = std::make_shared<const map::TrackMap>(map::load_track_map(a.map));
  ProtocolOptions po;
  po.seed = a.seed;
  po.scale = a.scale;
  po.eval_agents = a.eval_agents;
  const CollectionPlan plan = make_collection_plan(po);
  DatasetMetadata meta;
  meta.world_yaml = read_file(resolve_data_path(a.world));
  meta.map_path = a.map;
  meta.map_hash = map::track_map_hash(*tm);
  meta.seed = a.seed;
  meta.f1ope_version = version();
  {
    std::ostringstream cb;  // no threads / out: the files must not depend on them
    cb << "f1ope_cli dataset build --world " << a.world << " --map " << a.map << " --seed " << a.seed << " --scale "
       << a.scale;
    meta.created_by = cb.str();
  }
  std::ostringstream text;
  text << "dataset build: seed " << a.seed << ", scale " << a.scale << ", " << plan.train.agents.size()
       << " training agents (" << plan.train.episodes.size() << " trajectories), " << plan.eval.agents.size()
       << " evaluation agents (" << plan.eval.episodes.size() << " trajectories)\n";

  // Every episode of both splits in one parallel loop (an episode depends only on world, track,
  // agent, start and seed: bit-identical for any thread count).
  const agents::RacelineResolver resolver = [tm](const std::string& name) -> const map::Raceline& {
    return tm->raceline(name);
  };
  std::vector<std::unique_ptr<agents::StochasticAgent>> owned;
  std::vector<EpisodeJob> jobs;
  std::vector<const std::string*> names;
  for (const SplitPlan* split : {&plan.train, &plan.eval}) {
    const std::size_t first = owned.size();
    for (const auto& pa : split->agents) owned.push_back(agents::make_policy(pa.name, resolver));
    for (const auto& e : split->episodes) {
      jobs.push_back({owned[first + static_cast<std::size_t>(e.agent)].get(), e.start_index, e.seed});
      names.push_back(&split->agents[static_cast<std::size_t>(e.agent)].name);
    }
  }
  ProgressBar bar("collecting", static_cast<long long>(jobs.size()), a.quiet);
  std::vector<EpisodeLog> logs = run_episode_jobs(cfg, tm, jobs, CollectionOptions{}, a.threads, [&] { bar.tick(1); });
  bar.finish();
  for (std::size_t i = 0; i < logs.size(); ++i) logs[i].agent_name = *names[i];  // the plan's name string

  DatasetMetadata mt = meta, me = meta;
  mt.split = "train";
  me.split = "eval";
  const auto split_at = logs.begin() + static_cast<std::ptrdiff_t>(plan.train.episodes.size());
  Dataset train = make_split(plan.train, std::vector<EpisodeLog>(logs.begin(), split_at), tm->track, mt);
  Dataset eval = make_split(plan.eval, std::vector<EpisodeLog>(split_at, logs.end()), tm->track, me);
  logs.clear();
  const auto t1 = std::chrono::steady_clock::now();
  const std::string comp = composition_table_json(train.composition(), eval.composition());
  train.meta.composition_json = comp;
  eval.meta.composition_json = comp;
  write_dataset(a.out / "train.h5", train);
  write_dataset(a.out / "eval.h5", eval);
  write_file_atomically(a.out / "composition.json", comp);
  write_ground_truth(a.out / "ground_truth.json", compute_ground_truth(eval));
  const auto t2 = std::chrono::steady_clock::now();

  BenchmarkDatasetSummary s;
  s.recorded_steps = train.num_rows() + eval.num_rows();
  s.collection_seconds = std::chrono::duration<double>(t1 - t0).count();
  s.writing_seconds = std::chrono::duration<double>(t2 - t1).count();
  text << "\n" << composition_table_text(train.composition(), eval.composition()) << "\n";
  text << "wrote " << (a.out / "train.h5").string() << ", " << (a.out / "eval.h5").string() << ", "
       << (a.out / "composition.json").string() << ", " << (a.out / "ground_truth.json").string() << "\n"
       << "time: collection " << fixed2(s.collection_seconds) << " s (" << s.recorded_steps << " recorded steps), writing "
       << fixed2(s.writing_seconds) << " s\n";
  s.text = text.str();
  return s;
}

}  // namespace f1ope::data
