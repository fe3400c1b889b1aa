#include "f1ope/data/protocol.hpp"

#include <gtest/gtest.h>

#include <cctype>
#include <map>
#include <nlohmann/json.hpp>
#include <set>

#include "f1ope/core/error.hpp"
#include "support/test_util.hpp"

using namespace f1ope;
using data::AgentRole;

TEST(Protocol, Table34Counts) {
  const data::CollectionPlan plan = data::make_collection_plan();
  ASSERT_EQ(plan.train.agents.size(), 40u);
  ASSERT_EQ(plan.eval.agents.size(), 15u);
  int ftg = 0, pp = 0, n20 = 0;
  for (const auto& a : plan.train.agents) {
    (agents::parse_agent_name(a.name).family == agents::AgentFamily::kFollowTheGap ? ftg : pp) += 1;
    EXPECT_TRUE(a.trajectories == 10 || a.trajectories == 20) << a.name;
    n20 += a.trajectories == 20;
    EXPECT_EQ(a.role, AgentRole::kTrain);
  }
  EXPECT_EQ(ftg, 8);
  EXPECT_EQ(pp, 32);
  EXPECT_EQ(n20, 8);
  EXPECT_EQ(plan.train.episodes.size(), 480u);  // 32 x 10 + 8 x 20
  EXPECT_EQ(plan.eval.episodes.size(), 750u);   // 15 x 50
  int eval_ftg = 0;
  for (const auto& a : plan.eval.agents) {
    eval_ftg += agents::parse_agent_name(a.name).family == agents::AgentFamily::kFollowTheGap;
    EXPECT_EQ(a.trajectories, 50);
    EXPECT_EQ(a.role, AgentRole::kEval);
  }
  EXPECT_EQ(eval_ftg, 4);
  // The evaluation agents are exactly the thesis's 15, in order.
  for (size_t i = 0; i < 15; ++i) EXPECT_EQ(plan.eval.agents[i].name, agents::thesis_eval_agent_names()[i]);
}

TEST(Protocol, SameNumberPerStartPoint) {
  const data::CollectionPlan plan = data::make_collection_plan();
  for (const data::SplitPlan* split : {&plan.train, &plan.eval}) {
    std::map<std::pair<int, int>, int> count;  // (agent, start) -> episodes
    for (const auto& e : split->episodes) {
      ASSERT_GE(e.start_index, 0);
      ASSERT_LT(e.start_index, 10);
      count[{e.agent, e.start_index}] += 1;
    }
    for (size_t a = 0; a < split->agents.size(); ++a)
      for (int s = 0; s < 10; ++s)
        EXPECT_EQ(count[std::make_pair(static_cast<int>(a), s)], split->agents[a].trajectories / 10) << a << " " << s;
  }
}

TEST(Protocol, DeterministicUniqueSeedsAndNames) {
  data::ProtocolOptions o;
  o.seed = 42;
  const auto a = data::make_collection_plan(o), b = data::make_collection_plan(o);
  ASSERT_EQ(a.train.episodes.size(), b.train.episodes.size());
  for (size_t i = 0; i < a.train.agents.size(); ++i) EXPECT_EQ(a.train.agents[i].name, b.train.agents[i].name);
  std::set<std::uint64_t> seeds;
  for (size_t i = 0; i < a.train.episodes.size(); ++i) {
    EXPECT_EQ(a.train.episodes[i].seed, b.train.episodes[i].seed);
    seeds.insert(a.train.episodes[i].seed);
  }
  for (const auto& e : a.eval.episodes) seeds.insert(e.seed);
  EXPECT_EQ(seeds.size(), a.train.episodes.size() + a.eval.episodes.size());
  std::set<std::string> names;
  for (const auto& ag : a.eval.agents) names.insert(ag.name);
  for (const auto& ag : a.train.agents) EXPECT_TRUE(names.insert(ag.name).second) << "duplicate " << ag.name;
  // Another seed gives other training agents.
  o.seed = 43;
  const auto c = data::make_collection_plan(o);
  int differ = 0;
  for (size_t i = 0; i < a.train.agents.size(); ++i) differ += a.train.agents[i].name != c.train.agents[i].name;
  EXPECT_GT(differ, 30);
}

TEST(Protocol, TrainingAgentsSpreadOverTheTables) {
  for (std::uint64_t seed : {0ULL, 1ULL, 7ULL}) {
    const auto specs = data::sample_training_agents(seed, 8, 32);
    double min_k = 1e9, max_k = 0, min_la = 1e9, max_la = 0, min_v = 1e9, max_v = 0;
    int short_la = 0, fast_ftg = 0;
    std::set<std::string> lines;
    for (const auto& s : specs) {
      if (s.family == agents::AgentFamily::kFollowTheGap) {
        EXPECT_GE(s.ftg.gap_blocker, 0);
        EXPECT_LE(s.ftg.gap_blocker, 10);
        EXPECT_GE(s.ftg.horizon_m, 2.0);
        EXPECT_LE(s.ftg.horizon_m, 8.0);
        min_k = std::min(min_k, s.ftg.speed_coefficient_m);
        max_k = std::max(max_k, s.ftg.speed_coefficient_m);
        fast_ftg += s.ftg.speed_coefficient_m < 6.0;
      } else {
        min_la = std::min(min_la, s.pp.lookahead_m);
        max_la = std::max(max_la, s.pp.lookahead_m);
        min_v = std::min(min_v, s.pp.speed_scale);
        max_v = std::max(max_v, s.pp.speed_scale);
        short_la += s.pp.lookahead_m < 0.5;
        lines.insert(s.pp.raceline);
      }
    }
    // Latin hypercube: one sample per stratum, so the extremes are within one stratum of the ends.
    EXPECT_LT(min_k, 4.0 + 8.0 / 8 + 0.05);
    EXPECT_GT(max_k, 12.0 - 8.0 / 8 - 0.05);
    EXPECT_LT(min_la, 0.3 + 1.1 / 32 + 0.03);
    EXPECT_GT(max_la, 1.4 - 1.1 / 32 - 0.03);
    EXPECT_LT(min_v, 0.3 + 0.7 / 32 + 0.01);
    EXPECT_GT(max_v, 1.0 - 0.7 / 32 - 0.01);
    // (0.5 - 0.3) / 1.1 of 32 strata = 5.8: at least 5 short-lookahead PP; 2 of 8 FTG strata below 6 m.
    EXPECT_GE(short_la, 5) << seed;
    EXPECT_GE(fast_ftg, 2) << seed;
    EXPECT_EQ(lines.size(), 9u);
  }
}

TEST(Protocol, ScaleShrinksCounts) {
  data::ProtocolOptions o;
  o.scale = 0.02;
  const auto plan = data::make_collection_plan(o);
  EXPECT_EQ(plan.train.episodes.size(), 40u);  // max(1, round(10 * 0.02)) = 1 (also for 20)
  EXPECT_EQ(plan.eval.episodes.size(), 15u);   // round(50 * 0.02) = 1
  o.scale = 0.2;
  const auto p2 = data::make_collection_plan(o);
  EXPECT_EQ(p2.train.episodes.size(), 32u * 2 + 8u * 4);
  EXPECT_EQ(p2.eval.episodes.size(), 150u);
  o.scale = 0.0;
  EXPECT_THROW_MSG(data::make_collection_plan(o), ConfigError, "ProtocolOptions::scale = 0");
}

TEST(Protocol, AgentRecordAndCompositionTable) {
  const auto plan = data::make_collection_plan();
  const data::AgentRecord r = data::agent_record(plan.eval.agents[0].name, AgentRole::kEval);
  EXPECT_EQ(r.name, "pure_pursuit2_0.6_1.0_raceline2_0.3_0.5");
  EXPECT_EQ(r.family, "PP");
  const auto j = nlohmann::json::parse(r.parameters_json);
  EXPECT_EQ(j["raceline"], "raceline2");
  EXPECT_DOUBLE_EQ(j["lookahead_m"].get<double>(), 1.0);
  const data::AgentRecord f = data::agent_record(plan.eval.agents[9].name, AgentRole::kEval);
  EXPECT_EQ(f.family, "FTG");
  EXPECT_DOUBLE_EQ(nlohmann::json::parse(f.parameters_json)["speed_coefficient_m"].get<double>(), 5.0);

  data::Composition tr{40, 8, 32, 480, 285, 79395}, ev{15, 4, 11, 825, 417, 148529};
  const auto tj = nlohmann::json::parse(data::composition_table_json(tr, ev));
  EXPECT_EQ(tj["total"]["agents"], 55);
  EXPECT_EQ(tj["total"]["transitions"], 227924);  // Table 3.4
  EXPECT_EQ(tj["total"]["terminations"], 702);
  const std::string text = data::composition_table_text(tr, ev);
  EXPECT_NE(text.find("Nr. Trajectories"), std::string::npos);
  EXPECT_NE(text.find("1305"), std::string::npos);
}

TEST(Protocol, AgentNamesHaveNoFloatArtefacts) {
  // Grid values are the doubles nearest to their decimals: every numeric field of every name has
  // at most two decimals (the grids are 0.1, 0.05 and 0.01), and the name parses back to the spec.
  for (const std::uint64_t seed : {0ULL, 1ULL, 7ULL}) {
    for (const agents::AgentSpec& spec : data::sample_training_agents(seed, 8, 32)) {
      std::size_t pos = 0;
      const std::string n = agents::agent_name(spec);
      while ((pos = n.find('.', pos)) != std::string::npos) {
        std::size_t end = pos + 1;
        while (end < n.size() && std::isdigit(static_cast<unsigned char>(n[end]))) ++end;
        EXPECT_LE(end - pos - 1, 2u) << n;
        pos = end;
      }
      const agents::AgentSpec back = agents::parse_agent_name(n);
      EXPECT_EQ(agents::agent_name(back), n);
      if (spec.family == agents::AgentFamily::kPurePursuit) {
        EXPECT_EQ(back.pp.speed_scale, spec.pp.speed_scale) << n;
        EXPECT_EQ(back.pp.lookahead_m, spec.pp.lookahead_m) << n;
      } else {
        EXPECT_EQ(back.ftg.speed_coefficient_m, spec.ftg.speed_coefficient_m) << n;
      }
    }
  }
}
