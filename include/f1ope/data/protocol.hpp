// The collection protocol of the benchmark dataset (thesis §3.3/§3.4, Table 3.4), independent of
// the simulation: which agents, how many trajectories from which start point, and the seed of
// every episode. `f1ope_cli dataset build` runs this plan through the collection code.
//
// Training set: 40 agents (8 FTG, 32 PP) whose parameters are spread over the ranges of Tables
// 3.2/3.3 by Latin-hypercube sampling from the seed (so slow/safe and fast/crash-prone agents,
// PP with lookahead < 0.5 m and very fast FTG with a small speed coefficient all occur), each
// with 10 or 20 trajectories (8 agents get 20: 480 trajectories, as in Table 3.4). Evaluation
// set: the 15 agents of thesis_code_differences.md §5.3 with 50 trajectories each. Every agent drives the
// same number of trajectories from each start point (round-robin over the start points).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "f1ope/agents/agent_spec.hpp"
#include "f1ope/agents/policy_family.hpp"
#include "f1ope/data/dataset.hpp"

namespace f1ope::data {

struct ProtocolOptions {
  std::uint64_t seed = 0;         ///< base seed: agent parameters and every episode's stream
  double scale = 1.0;             ///< multiplies the trajectories per agent (>= 1 each); (0, 10]
  int num_start_points = 10;      ///< start points along the centerline (§3.3)
  int num_train_ftg = 8;          ///< Table 3.4
  int num_train_pp = 32;          ///< Table 3.4
  int train_trajectories = 10;    ///< per training agent (before scale) ...
  int train_trajectories_long = 20;  ///< ... or this many for every fifth agent (chosen from the seed)
  int eval_trajectories = 50;     ///< per evaluation agent (before scale)
  /// Evaluation agents: policy names or YAML spec files of any registered family
  /// (agents/policy_family.hpp); empty = the 15 of the thesis.
  std::vector<std::string> eval_agents;

  /// Range checks; on failure writes "ProtocolOptions::<field> = <v>: <constraint>".
  [[nodiscard]] bool validate(std::string* error) const;
};

/// An agent of the plan.
struct PlannedAgent {
  std::string name;          ///< canonical policy name (agents::canonical_policy_name; make_policy builds it)
  AgentRole role = AgentRole::kTrain;
  int trajectories = 0;      ///< how many episodes it drives
};

/// One episode of the plan.
struct PlannedEpisode {
  int agent = 0;             ///< index into the split's agent list
  int start_index = 0;       ///< start point 0..num_start_points-1
  int repeat = 0;            ///< k-th episode of this agent from this start point
  std::uint64_t seed = 0;    ///< seed of the episode's Rng (derive_seed)
};

/// One split (train or eval) of the plan.
struct SplitPlan {
  AgentRole role = AgentRole::kTrain;
  std::vector<PlannedAgent> agents;
  std::vector<PlannedEpisode> episodes;  ///< agent-major, then repeat, then start point
};

struct CollectionPlan {
  SplitPlan train, eval;
  ProtocolOptions options;
};

/// The full plan. Deterministic in options (same options -> same plan). Training agents never
/// coincide with an evaluation agent. ConfigError (data.E501) for invalid options.
CollectionPlan make_collection_plan(const ProtocolOptions& options = {});

/// n_ftg FTG and n_pp PP specs spread over Tables 3.2/3.3 by Latin-hypercube sampling from seed:
/// FTG gap_blocker 0..10, horizon 2..8 m, k 4..12 m (0.1 m grid); PP speed scale 0.3..1.0 (0.01
/// grid), lookahead 0.3..1.4 m (0.05 grid; the eval set's 0.3 m is below Table 3.3's 0.5 m),
/// raceline cycling through raceline1..8 and centerline. Names are unique and avoid `exclude`.
std::vector<agents::AgentSpec> sample_training_agents(std::uint64_t seed, int n_ftg, int n_pp,
                                                      const std::vector<std::string>& exclude = {});

/// Agents-table row of a policy (name or YAML spec of any registered family): its family's
/// label ("FTG", "PP", ...) and parameters JSON text (agents::policy_record).
AgentRecord agent_record(const std::string& policy_name, AgentRole role);
/// Same for a built-in spec.
AgentRecord agent_record(const agents::AgentSpec& spec, AgentRole role);

/// JSON text of the Table 3.4 composition of both splits:
/// {"train": {...}, "eval": {...}, "total": {...}} (see composition_json).
std::string composition_table_json(const Composition& train, const Composition& eval);
/// Table 3.4 as aligned text (rows: agents, FTG, PP, trajectories, terminations, transitions).
std::string composition_table_text(const Composition& train, const Composition& eval);

}  // namespace f1ope::data
