// Agent specs: thesis name strings (all 15 evaluation agents round-trip), YAML files, errors.
#include "f1ope/agents/agent_spec.hpp"

#include <gtest/gtest.h>

#include <fstream>

#include "f1ope/core/error.hpp"
#include "support/test_util.hpp"

namespace {

using f1ope::ConfigError;
using f1ope::agents::AgentFamily;
using f1ope::agents::AgentSpec;
using f1ope::agents::agent_name;
using f1ope::agents::parse_agent_name;
using f1ope::agents::parse_agent_spec_yaml;
using f1ope::agents::family_from_text;
using f1ope::agents::family_name;

TEST(AgentSpec, ParsesFtgNameWithNormalisedUnits) {
  const AgentSpec s = parse_agent_name("StochasticContinousFTGAgent_0.5_2_0.7_0.03_0.1_5.0_0.3_0.5");
  EXPECT_EQ(s.family, AgentFamily::kFollowTheGap);
  EXPECT_EQ(s.ftg.speed_coefficient_m, 5.0);  // 0.5 normalised = 5 m
  EXPECT_EQ(s.ftg.gap_blocker, 2);
  EXPECT_EQ(s.ftg.horizon_m, 7.0);            // 0.7 normalised = 7 m
  EXPECT_EQ(s.ftg.horizon_m / 10.0, 0.7);     // and back to the same double the thesis code used
  EXPECT_EQ(s.noise.sigma_steer, 0.03);
  EXPECT_EQ(s.noise.sigma_speed, 0.1);
  EXPECT_EQ(s.limits.v_max, 5.0);
  EXPECT_EQ(s.limits.max_delta, 0.3);
  EXPECT_EQ(s.limits.v_min, 0.5);
  const AgentSpec s2 = parse_agent_name("StochasticContinousFTGAgent_1.0_1_0.2_0.03_0.1_5.0_0.3_0.5");
  EXPECT_EQ(s2.ftg.speed_coefficient_m, 10.0);
  EXPECT_EQ(s2.ftg.horizon_m, 2.0);
  EXPECT_EQ(s2.ftg.gap_blocker, 1);
}

TEST(AgentSpec, ParsesPurePursuitName) {
  const AgentSpec s = parse_agent_name("pure_pursuit2_0.6_1.0_raceline2_0.3_0.5");
  EXPECT_EQ(s.family, AgentFamily::kPurePursuit);
  EXPECT_EQ(s.pp.speed_scale, 0.6);
  EXPECT_EQ(s.pp.lookahead_m, 1.0);
  EXPECT_EQ(s.pp.raceline, "raceline2");
  EXPECT_EQ(s.limits.max_delta, 0.3);
  EXPECT_EQ(s.limits.v_min, 0.5);
  EXPECT_EQ(s.limits.v_max, 5.0);     // not in the name: default
  EXPECT_EQ(s.noise.sigma_steer, 0.03);  // not in the name: thesis_code_differences.md, Decisions defaults
  EXPECT_EQ(s.noise.sigma_speed, 0.1);
  EXPECT_EQ(parse_agent_name("pure_pursuit2_0.65_1.2_centerline_0.3_0.5").pp.raceline, "centerline");
}

TEST(AgentSpec, AllFifteenEvalAgentsRoundTrip) {
  const auto& names = f1ope::agents::thesis_eval_agent_names();
  ASSERT_EQ(names.size(), 15u);
  int ftg = 0, pp = 0;
  for (const auto& n : names) {
    const AgentSpec s = parse_agent_name(n);
    EXPECT_EQ(agent_name(s), n);
    (s.family == AgentFamily::kFollowTheGap ? ftg : pp)++;
  }
  EXPECT_EQ(ftg, 4);  // Table 3.4: 11 PP + 4 FTG
  EXPECT_EQ(pp, 11);
  // Two short-lookahead agents (L = 0.3 m) are accepted.
  EXPECT_EQ(parse_agent_name("pure_pursuit2_0.4_0.3_raceline4_0.3_0.5").pp.lookahead_m, 0.3);
}

TEST(AgentSpec, NameOfSpecsBuiltInCode) {
  AgentSpec s;
  s.family = AgentFamily::kFollowTheGap;
  s.ftg.speed_coefficient_m = 8.0;
  s.ftg.gap_blocker = 3;
  s.ftg.horizon_m = 5.5;
  EXPECT_EQ(agent_name(s), "StochasticContinousFTGAgent_0.8_3_0.55_0.03_0.1_5.0_0.3_0.5");
  EXPECT_EQ(parse_agent_name(agent_name(s)).ftg.horizon_m, 5.5);
  AgentSpec p;
  p.family = AgentFamily::kPurePursuit;
  p.pp.speed_scale = 0.73;
  p.pp.lookahead_m = 0.95;
  p.pp.raceline = "raceline4";
  EXPECT_EQ(agent_name(p), "pure_pursuit2_0.73_0.95_raceline4_0.3_0.5");
  // Non-default sigma or v_max cannot be said in the thesis form: f1ope's suffix carries them.
  p.noise.sigma_steer = 0.05;
  EXPECT_EQ(agent_name(p), "pure_pursuit2_0.73_0.95_raceline4_0.3_0.5_std_0.05_0.1_5.0");
  const AgentSpec back = parse_agent_name(agent_name(p));
  EXPECT_EQ(back.noise.sigma_steer, 0.05);
  EXPECT_EQ(back.pp.raceline, "raceline4");
  EXPECT_EQ(back.pp.lookahead_m, 0.95);
}

TEST(AgentSpec, NameErrors) {
  EXPECT_THROW_MSG(parse_agent_name("RandomAgent_0.5"), ConfigError, "[f1ope.agents.E001] agent name 'RandomAgent_0.5'");
  EXPECT_THROW_MSG(parse_agent_name("StochasticContinousFTGAgent_0.5_2_0.7"), ConfigError,
                   "[f1ope.agents.E002]");
  EXPECT_THROW_MSG(parse_agent_name("StochasticContinousFTGAgent_0.5_x_0.7_0.03_0.1_5.0_0.3_0.5"), ConfigError,
                   "[f1ope.agents.E003] agent name 'StochasticContinousFTGAgent_0.5_x_0.7_0.03_0.1_5.0_0.3_0.5': field gap_blocker");
  EXPECT_THROW_MSG(parse_agent_name("pure_pursuit2_fast_1.0_raceline2_0.3_0.5"), ConfigError,
                   "field speed_multiplier = 'fast' is not a number");
  EXPECT_THROW_MSG(parse_agent_name("pure_pursuit2_0.6_1.0"), ConfigError, "[f1ope.agents.E002]");
  // Out of range: horizon 0.9 (9 m), lookahead 2.0 m, raceline9.
  EXPECT_THROW_MSG(parse_agent_name("StochasticContinousFTGAgent_0.5_2_0.9_0.03_0.1_5.0_0.3_0.5"), ConfigError,
                   "[f1ope.agents.E020] agent name 'StochasticContinousFTGAgent_0.5_2_0.9_0.03_0.1_5.0_0.3_0.5': horizon_m = 9.0 out of range [2.0, 8.0]");
  EXPECT_THROW_MSG(parse_agent_name("pure_pursuit2_0.6_2.0_raceline2_0.3_0.5"), ConfigError,
                   "lookahead_m = 2.0 out of range [0.3, 1.4]");
  EXPECT_THROW_MSG(parse_agent_name("pure_pursuit2_0.6_1.0_raceline9_0.3_0.5"), ConfigError,
                   "[f1ope.agents.E021]");
  // Range checks can be switched off (e.g. for legacy training agents).
  EXPECT_EQ(parse_agent_name("pure_pursuit2_0.6_2.0_raceline2_0.3_0.5", false).pp.lookahead_m, 2.0);
}

TEST(AgentSpec, FormatsNumbersLikePython) {
  using f1ope::agents::format_number;
  EXPECT_EQ(format_number(5.0), "5.0");
  EXPECT_EQ(format_number(0.5), "0.5");
  EXPECT_EQ(format_number(0.03), "0.03");
  EXPECT_EQ(format_number(0.1 + 0.2), "0.30000000000000004");
  EXPECT_EQ(format_number(12.0), "12.0");
  EXPECT_EQ(format_number(0.44), "0.44");
  EXPECT_EQ(format_number(10.0), "10.0");
  EXPECT_EQ(format_number(100000.0), "100000.0");
  EXPECT_EQ(format_number(0.0), "0.0");
  EXPECT_EQ(format_number(-7.0), "-7.0");
  EXPECT_EQ(format_number(0.0001), "0.0001");
  EXPECT_EQ(format_number(1.5e-5), "1.5e-05");
}

TEST(AgentSpec, LoadsTheExampleYamlFiles) {
  const AgentSpec ftg = f1ope::agents::load_agent_spec(f1ope::test::source_path("agents/ftg_fast.yaml"));
  EXPECT_EQ(agent_name(ftg), "StochasticContinousFTGAgent_0.5_2_0.7_0.03_0.1_5.0_0.3_0.5");
  const AgentSpec slow = f1ope::agents::load_agent_spec(f1ope::test::source_path("agents/ftg_slow.yaml"));
  EXPECT_EQ(agent_name(slow), "StochasticContinousFTGAgent_1.0_1_0.2_0.03_0.1_5.0_0.3_0.5");
  const AgentSpec pp = f1ope::agents::load_agent_spec(f1ope::test::source_path("agents/pp_raceline2.yaml"));
  EXPECT_EQ(agent_name(pp), "pure_pursuit2_0.6_1.0_raceline2_0.3_0.5");
  EXPECT_EQ(agent_name(f1ope::agents::load_agent_spec(f1ope::test::source_path("agents/pp_short_lookahead.yaml"))),
            "pure_pursuit2_0.4_0.3_raceline4_0.3_0.5");
  EXPECT_EQ(agent_name(f1ope::agents::load_agent_spec(f1ope::test::source_path("agents/pp_centerline.yaml"))),
            "pure_pursuit2_0.65_1.2_centerline_0.3_0.5");
  // resolve_agent_spec takes either.
  EXPECT_EQ(agent_name(f1ope::agents::resolve_agent_spec(f1ope::test::source_path("agents/ftg_fast.yaml").string())),
            agent_name(ftg));
  EXPECT_EQ(agent_name(f1ope::agents::resolve_agent_spec("pure_pursuit2_0.6_1.0_raceline2_0.3_0.5")), agent_name(pp));
}

TEST(AgentSpec, YamlSigmaAndLimits) {
  const AgentSpec s = parse_agent_spec_yaml(
      "family: pure_pursuit\nparameters: {raceline: raceline8, speed_scale: 0.7, lookahead_m: 0.9}\n"
      "sigma: {steer_rad: 0.05, speed_mps: 0.2}\nlimits: {v_max_mps: 4.0}\n",
      "agent.yaml");
  EXPECT_EQ(s.noise.sigma_steer, 0.05);
  EXPECT_EQ(s.noise.sigma_speed, 0.2);
  EXPECT_EQ(s.limits.v_max, 4.0);
  EXPECT_EQ(s.limits.v_min, 0.5);
  EXPECT_EQ(s.limits.max_delta, 0.3);
}

TEST(AgentSpec, YamlErrors) {
  const std::string pp = "family: pure_pursuit\nparameters: {raceline: raceline2, speed_scale: 0.6, lookahead_m: ";
  EXPECT_THROW_MSG(parse_agent_spec_yaml(pp + "2.0}\n", "agent.yaml"), ConfigError,
                   "[f1ope.agents.E020] agent.yaml: lookahead_m = 2.0 out of range [0.3, 1.4]");
  EXPECT_THROW_MSG(parse_agent_spec_yaml("family: mpc\nparameters: {}\n", "agent.yaml"), ConfigError,
                   "[f1ope.agents.E012] agent.yaml: unknown family 'mpc'");
  EXPECT_THROW_MSG(parse_agent_spec_yaml("parameters: {}\n", "agent.yaml"), ConfigError,
                   "[f1ope.agents.E013] agent.yaml: missing key 'family'");
  EXPECT_THROW_MSG(parse_agent_spec_yaml("family: ftg\nparameters: {gap_blocker: 2, horizon_m: 5.0}\n", "agent.yaml"),
                   ConfigError, "[f1ope.agents.E013] agent.yaml: missing key 'parameters.speed_coefficient_m'");
  EXPECT_THROW_MSG(parse_agent_spec_yaml("family: ftg\n", "agent.yaml"), ConfigError,
                   "[f1ope.agents.E013] agent.yaml: missing key 'parameters'");
  EXPECT_THROW_MSG(parse_agent_spec_yaml("family: ftg\nparameters: {gap_blocker: 2.5, horizon_m: 5, speed_coefficient_m: 5}\n",
                                         "agent.yaml"),
                   ConfigError, "[f1ope.agents.E014] agent.yaml: gap_blocker must be an integer");
  EXPECT_THROW_MSG(parse_agent_spec_yaml("family: ftg\nparameters: {gap_blocker: 2, horizon_m: far, speed_coefficient_m: 5}\n",
                                         "agent.yaml"),
                   ConfigError, "[f1ope.agents.E014] agent.yaml: horizon_m must be a number");
  EXPECT_THROW_MSG(parse_agent_spec_yaml("family: ftg\nparameters: {gap_blocker: 2, horizon_m: 5, speed_coefficent_m: 5}\n",
                                         "agent.yaml"),
                   ConfigError, "[f1ope.agents.E015] agent.yaml: unknown key 'parameters.speed_coefficent_m'");
  EXPECT_THROW_MSG(parse_agent_spec_yaml("family: ftg\nparameters: {gap_blocker: 11, horizon_m: 5, speed_coefficient_m: 5}\n",
                                         "agent.yaml"),
                   ConfigError, "[f1ope.agents.E020] agent.yaml: gap_blocker = 11 out of range [0, 10]");
  EXPECT_THROW_MSG(parse_agent_spec_yaml("family: ftg\nparameters: {gap_blocker: 1, horizon_m: 5, speed_coefficient_m: 0.5}\n",
                                         "agent.yaml"),
                   ConfigError, "agent.yaml: speed_coefficient_m = 0.5 out of range [4.0, 12.0]");
  EXPECT_THROW_MSG(parse_agent_spec_yaml(pp + "1.0}\nsigma: {steer_rad: 0}\n", "agent.yaml"), ConfigError,
                   "[f1ope.agents.E020] agent.yaml: sigma.steer_rad = 0.0 must be a finite value > 0");
  EXPECT_THROW_MSG(parse_agent_spec_yaml("family: pure_pursuit\nparameters: {raceline: raceline0, speed_scale: 0.6, lookahead_m: 1}\n",
                                         "agent.yaml"),
                   ConfigError, "[f1ope.agents.E021] agent.yaml: raceline = 'raceline0'");
  EXPECT_THROW_MSG(parse_agent_spec_yaml("family: [ftg\n", "agent.yaml"), ConfigError, "[f1ope.agents.E011] agent.yaml");
  EXPECT_THROW_MSG(parse_agent_spec_yaml("- ftg\n", "agent.yaml"), ConfigError, "[f1ope.agents.E011] agent.yaml: top level");
  EXPECT_THROW_MSG(parse_agent_spec_yaml(pp + "1.0}\ncolour: red\n", "agent.yaml"), ConfigError,
                   "[f1ope.agents.E015] agent.yaml: unknown key 'colour'");
}

TEST(AgentSpec, MissingFileIsAnIoError) {
  const auto dir = f1ope::test::temp_dir("agents_spec");
  EXPECT_THROW_MSG(f1ope::agents::load_agent_spec(dir / "nope.yaml"), f1ope::IoError, "[f1ope.agents.E010]");
  // An invalid file on disk names its path.
  const auto bad = dir / "agent.yaml";
  std::ofstream(bad) << "family: ftg\nparameters: {gap_blocker: 2, horizon_m: 9.5, speed_coefficient_m: 5}\n";
  EXPECT_THROW_MSG(f1ope::agents::load_agent_spec(bad), ConfigError, "agent.yaml: horizon_m = 9.5 out of range [2.0, 8.0]");
}

TEST(AgentSpecBadInput, DuplicateYamlKeysAreErrors) {
  EXPECT_THROW_MSG(parse_agent_spec_yaml("family: ftg\nfamily: pure_pursuit\nparameters: {}\n", "agent.yaml"),
                   ConfigError, "[f1ope.agents.E1441] agent.yaml: duplicate key 'family' (line 2)");
  EXPECT_THROW_MSG(parse_agent_spec_yaml("family: ftg\nparameters: {gap_blocker: 2, gap_blocker: 3, horizon_m: 5, "
                                         "speed_coefficient_m: 5}\n",
                                         "agent.yaml"),
                   ConfigError, "duplicate key 'parameters.gap_blocker'");
}

TEST(AgentSpecBadInput, ComplexKeyIsAnUnknownKeyNotABareYamlException) {
  // Found by fuzz_agent_yaml: a mapping used as a key (`? {...}: v`) made as<std::string>() throw
  // yaml-cpp's "bad conversion" past the id-carrying errors.
  EXPECT_THROW_MSG(parse_agent_spec_yaml("? {a: 1}\n: line\nfamily: FTG\n", "agent.yaml"), ConfigError,
                   "[f1ope.agents.E015] agent.yaml: unknown key '<complex key>'");
}

}  // namespace

TEST(AgentSpec, OneTextFormPerFamily) {
  EXPECT_STREQ(family_name(AgentFamily::kFollowTheGap), "FTG");
  EXPECT_STREQ(family_name(AgentFamily::kPurePursuit), "PP");
  for (const AgentFamily f : {AgentFamily::kFollowTheGap, AgentFamily::kPurePursuit})
    EXPECT_EQ(family_from_text(family_name(f)), f);
  // Older agent YAML files and datasets spell them ftg / pure_pursuit / pp: still read.
  EXPECT_EQ(family_from_text("ftg"), AgentFamily::kFollowTheGap);
  EXPECT_EQ(family_from_text("pure_pursuit"), AgentFamily::kPurePursuit);
  EXPECT_EQ(family_from_text("pp"), AgentFamily::kPurePursuit);
  EXPECT_EQ(family_from_text("mpc"), std::nullopt);
  const std::string params = "parameters: {raceline: raceline2, speed_scale: 0.6, lookahead_m: 1.0}\n";
  EXPECT_EQ(parse_agent_spec_yaml("family: PP\n" + params, "a.yaml").family, AgentFamily::kPurePursuit);
  EXPECT_EQ(parse_agent_spec_yaml("family: pure_pursuit\n" + params, "a.yaml").family, AgentFamily::kPurePursuit);
}
