#include "f1ope/data/protocol.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>

#include "f1ope/core/error.hpp"
#include "f1ope/core/rng.hpp"

namespace f1ope::data {

bool ProtocolOptions::validate(std::string* error) const {
  std::ostringstream os;
  auto bad = [&](const char* field, double v, const char* c) {
    os << "ProtocolOptions::" << field << " = " << v << ": " << c;
    if (error) *error = os.str();
    return false;
  };
  if (!(scale > 0.0 && scale <= 10.0)) return bad("scale", scale, "must be in (0, 10]");
  if (num_start_points < 1 || num_start_points > 100) return bad("num_start_points", num_start_points, "must be in 1..100");
  if (num_train_ftg < 0) return bad("num_train_ftg", num_train_ftg, "must be >= 0");
  if (num_train_pp < 0) return bad("num_train_pp", num_train_pp, "must be >= 0");
  if (train_trajectories < 1) return bad("train_trajectories", train_trajectories, "must be >= 1");
  if (train_trajectories_long < train_trajectories)
    return bad("train_trajectories_long", train_trajectories_long, "must be >= train_trajectories");
  if (eval_trajectories < 1) return bad("eval_trajectories", eval_trajectories, "must be >= 1");
  return true;
}

namespace {

/// A random permutation of 0..n-1 (Fisher-Yates).
std::vector<int> permutation(Rng& rng, int n) {
  std::vector<int> p(static_cast<size_t>(n));
  for (int i = 0; i < n; ++i) p[static_cast<size_t>(i)] = i;
  for (int i = n - 1; i > 0; --i)
    std::swap(p[static_cast<size_t>(i)], p[rng.uniform_index(static_cast<std::uint64_t>(i) + 1)]);
  return p;
}

/// Latin-hypercube column: value of sample i in [lo, hi], one per stratum, snapped to `grid`.
std::vector<double> lhs_column(Rng& rng, int n, double lo, double hi, double grid) {
  const std::vector<int> perm = permutation(rng, n);
  std::vector<double> out(static_cast<size_t>(n));
  for (int i = 0; i < n; ++i) {
    const double u = (perm[static_cast<size_t>(i)] + rng.uniform()) / n;
    const double v = std::round((lo + u * (hi - lo)) / grid) * grid;
    out[static_cast<size_t>(i)] = std::clamp(v, lo, hi);
  }
  return out;
}

int scaled(int count, double scale) { return std::max(1, static_cast<int>(std::lround(count * scale))); }

void plan_episodes(SplitPlan& split, std::uint64_t seed, int num_starts) {
  const std::uint64_t role_key = split.role == AgentRole::kEval ? 2 : 1;
  for (size_t a = 0; a < split.agents.size(); ++a) {
    const int n = split.agents[a].trajectories;
    for (int k = 0; k < n; ++k) {
      PlannedEpisode e;
      e.agent = static_cast<int>(a);
      e.start_index = k % num_starts;  // round-robin: equal counts per start point
      e.repeat = k / num_starts;
      e.seed = derive_seed(seed, role_key, split.episodes.size());
      split.episodes.push_back(e);
    }
  }
}

}  // namespace

std::vector<agents::AgentSpec> sample_training_agents(std::uint64_t seed, int n_ftg, int n_pp,
                                                      const std::vector<std::string>& exclude) {
  std::set<std::string> used(exclude.begin(), exclude.end());
  std::vector<agents::AgentSpec> out;
  Rng rng(derive_seed(seed, 1000));
  // Re-draws a whole Latin hypercube on a (rare) name collision; the attempt count bounds it.
  for (int attempt = 0; attempt < 100; ++attempt) {
    out.clear();
    std::set<std::string> names = used;
    bool ok = true;
    if (n_ftg > 0) {
      const auto gap = lhs_column(rng, n_ftg, 0.0, 10.0, 1.0);
      const auto horizon = lhs_column(rng, n_ftg, 2.0, 8.0, 0.1);
      const auto k = lhs_column(rng, n_ftg, 4.0, 12.0, 0.1);  // small k = very fast (Eq. 3.6)
      for (int i = 0; i < n_ftg && ok; ++i) {
        agents::AgentSpec s;
        s.family = agents::AgentFamily::kFollowTheGap;
        s.ftg.gap_blocker = static_cast<int>(gap[static_cast<size_t>(i)]);
        s.ftg.horizon_m = horizon[static_cast<size_t>(i)];
        s.ftg.speed_coefficient_m = k[static_cast<size_t>(i)];
        ok = names.insert(agents::agent_name(s)).second;
        out.push_back(s);
      }
    }
    if (n_pp > 0 && ok) {
      static const char* kRacelines[] = {"raceline1", "raceline2", "raceline3", "raceline4", "raceline5",
                                         "raceline6", "raceline7", "raceline8", "centerline"};
      const auto speed = lhs_column(rng, n_pp, 0.3, 1.0, 0.01);
      const auto look = lhs_column(rng, n_pp, 0.3, 1.4, 0.05);  // < 0.5 m: the oscillating group
      const std::vector<int> line = permutation(rng, n_pp);
      for (int i = 0; i < n_pp && ok; ++i) {
        agents::AgentSpec s;
        s.family = agents::AgentFamily::kPurePursuit;
        s.pp.speed_scale = speed[static_cast<size_t>(i)];
        s.pp.lookahead_m = look[static_cast<size_t>(i)];
        s.pp.raceline = kRacelines[line[static_cast<size_t>(i)] % 9];
        ok = names.insert(agents::agent_name(s)).second;
        out.push_back(s);
      }
    }
    if (ok) {
      for (const auto& s : out) agents::validate_agent_spec(s, "sampled training agent " + agents::agent_name(s));
      return out;
    }
  }
  F1OPE_THROW(ConfigError, "data.E502", "could not sample ", n_ftg, " FTG and ", n_pp,
              " PP training agents with unique names");
}

AgentRecord agent_record(const agents::AgentSpec& spec, AgentRole role) {
  return agent_record(agents::agent_name(spec), role);
}

AgentRecord agent_record(const std::string& policy_name, AgentRole role) {
  AgentRecord r;
  r.name = agents::canonical_policy_name(policy_name);
  r.role = role;
  const agents::PolicyRecord pr = agents::policy_record(r.name);
  r.family = pr.label;
  r.parameters_json = pr.parameters_json;
  return r;
}

CollectionPlan make_collection_plan(const ProtocolOptions& options) {
  std::string err;
  if (!options.validate(&err)) F1OPE_THROW(ConfigError, "data.E501", "invalid protocol options: ", err);
  CollectionPlan plan;
  plan.options = options;
  plan.eval.role = AgentRole::kEval;
  plan.train.role = AgentRole::kTrain;
  const std::vector<std::string>& eval_names =
      options.eval_agents.empty() ? agents::thesis_eval_agent_names() : options.eval_agents;
  for (const std::string& name : eval_names) {
    PlannedAgent a;
    a.name = agents::canonical_policy_name(name);  // any registered family, name or YAML spec
    a.role = AgentRole::kEval;
    a.trajectories = scaled(options.eval_trajectories, options.scale);
    plan.eval.agents.push_back(std::move(a));
  }
  std::vector<std::string> exclude;
  for (const auto& a : plan.eval.agents) exclude.push_back(a.name);
  const auto specs = sample_training_agents(options.seed, options.num_train_ftg, options.num_train_pp, exclude);
  // Every fifth agent (in a seeded order) drives the long count: 8 of 40 -> 480 trajectories.
  Rng rng(derive_seed(options.seed, 1001));
  const std::vector<int> order = permutation(rng, static_cast<int>(specs.size()));
  for (size_t i = 0; i < specs.size(); ++i) {
    PlannedAgent a;
    a.name = agents::agent_name(specs[i]);
    a.role = AgentRole::kTrain;
    const bool is_long = order[i] % 5 == 0;
    a.trajectories = scaled(is_long ? options.train_trajectories_long : options.train_trajectories, options.scale);
    plan.train.agents.push_back(std::move(a));
  }
  plan_episodes(plan.train, options.seed, options.num_start_points);
  plan_episodes(plan.eval, options.seed, options.num_start_points);
  return plan;
}

namespace {
nlohmann::ordered_json comp_json(const Composition& c) {
  nlohmann::ordered_json j;
  j["agents"] = c.agents;
  j["ftg"] = c.ftg;
  j["pp"] = c.pp;
  j["trajectories"] = c.trajectories;
  j["terminations"] = c.terminations;
  j["transitions"] = c.transitions;
  return j;
}
Composition add(const Composition& a, const Composition& b) {
  Composition c;
  c.agents = a.agents + b.agents;
  c.ftg = a.ftg + b.ftg;
  c.pp = a.pp + b.pp;
  c.trajectories = a.trajectories + b.trajectories;
  c.terminations = a.terminations + b.terminations;
  c.transitions = a.transitions + b.transitions;
  return c;
}
}  // namespace

std::string composition_table_json(const Composition& train, const Composition& eval) {
  nlohmann::ordered_json j;
  j["train"] = comp_json(train);
  j["eval"] = comp_json(eval);
  j["total"] = comp_json(add(train, eval));
  return j.dump(2) + "\n";
}

std::string composition_table_text(const Composition& train, const Composition& eval) {
  const Composition tot = add(train, eval);
  std::ostringstream os;
  char line[160];
  std::snprintf(line, sizeof line, "%-18s %12s %12s %12s\n", "", "Training", "Evaluation", "Total");
  os << line;
  auto row = [&](const char* name, long long a, long long b, long long c) {
    std::snprintf(line, sizeof line, "%-18s %12lld %12lld %12lld\n", name, a, b, c);
    os << line;
  };
  row("Nr. Agents", train.agents, eval.agents, tot.agents);
  row("FTG", train.ftg, eval.ftg, tot.ftg);
  row("PP", train.pp, eval.pp, tot.pp);
  row("Nr. Trajectories", train.trajectories, eval.trajectories, tot.trajectories);
  row("Nr. Terminations", train.terminations, eval.terminations, tot.terminations);
  row("Nr. Transitions", train.transitions, eval.transitions, tot.transitions);
  return os.str();
}

}  // namespace f1ope::data
