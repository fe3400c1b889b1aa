// Agent specifications: what defines one stochastic agent of the benchmark (thesis §3.2,
// Tables 3.2/3.3), loadable from the thesis's agent name strings and from YAML files.
//
// Name strings (thesis_code_differences.md §1.3/§1.4; numbers formatted like Python's repr):
//   StochasticContinousFTGAgent_{k/10}_{gap_blocker}_{horizon/10}_{sigma_steer}_{sigma_speed}_{v_max}_{max_delta}_{v_min}
//   pure_pursuit2_{speed_scale}_{lookahead_m}_{raceline}_{max_delta}_{v_min}
// FTG names carry k and the horizon divided by the 10 m lidar range (thesis_code_differences.md): "0.7" is a
// 7 m horizon. Pure Pursuit names carry no sigma and no v_max (both default: 0.03 rad, 0.1 m/s,
// 5 m/s); a spec with other values gets the f1ope extension suffix "_std_{s_steer}_{s_speed}_{v_max}".
//
// YAML (units in the key names; `sigma` and `limits` optional, unknown keys are errors):
//   family: ftg                      # ftg | pure_pursuit
//   parameters:
//     gap_blocker: 2                 # ftg: rays, integer 0..10
//     horizon_m: 7.0                 # ftg: [m] 2..8
//     speed_coefficient_m: 5.0       # ftg: [m] 4..12
//     # pure_pursuit: raceline: raceline2 (raceline1..8 | centerline), speed_scale: 0.6 (0.3..1.0),
//     #               lookahead_m: 1.0 ([m] 0.3..1.4; Table 3.3 says 0.5, the eval set uses 0.3)
//   sigma: {steer_rad: 0.03, speed_mps: 0.1}
//   limits: {max_delta: 0.3, v_min_mps: 0.5, v_max_mps: 5.0}
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "f1ope/agents/delta_action.hpp"
#include "f1ope/agents/follow_the_gap.hpp"
#include "f1ope/agents/pure_pursuit.hpp"

namespace f1ope::agents {

enum class AgentFamily { kFollowTheGap, kPurePursuit };

/// "ftg" or "pure_pursuit".
const char* family_name(AgentFamily f);

/// Standard deviations of the truncated-normal noise on the delta actions (thesis_code_differences.md §1.2).
struct ActionNoise {
  double sigma_steer = 0.03;  ///< [rad]
  double sigma_speed = 0.1;   ///< [m/s]
};

struct AgentSpec {
  AgentFamily family = AgentFamily::kFollowTheGap;
  FtgParams ftg;               ///< used when family == kFollowTheGap
  PurePursuitParams pp;        ///< used when family == kPurePursuit
  DeltaLimits limits;
  ActionNoise noise;
};

/// Parses a thesis agent name string. Throws ConfigError (agents.E001 unknown prefix, E002 wrong
/// field count, E003 field not a number, E020/E021 out of range if check_ranges).
AgentSpec parse_agent_name(const std::string& name, bool check_ranges = true);
/// Canonical thesis-style name of a spec (parse_agent_name(agent_name(s)) reproduces s).
std::string agent_name(const AgentSpec& spec);

/// Loads a YAML spec file. IoError agents.E010 if unreadable; ConfigError E011 (YAML syntax),
/// E012 (unknown family), E013 (missing key), E014 (wrong type), E015 (unknown key),
/// E020/E021 (out of range), all naming the file and the key.
AgentSpec load_agent_spec(const std::filesystem::path& yaml);
/// Same from YAML text; `source` names it in messages.
AgentSpec parse_agent_spec_yaml(const std::string& text, const std::string& source);
/// A YAML file path (ends with .yaml/.yml) or a thesis name string.
AgentSpec resolve_agent_spec(const std::string& name_or_path);

/// Range checks of Tables 3.2/3.3 and sanity of limits/noise; throws ConfigError
/// "[f1ope.agents.E020] <source>: <key> = <value> out of range [lo, hi]" (E021 for racelines).
void validate_agent_spec(const AgentSpec& spec, const std::string& source);

/// The 15 evaluation agents of the thesis (thesis_code_differences.md §5.3), in its order.
const std::vector<std::string>& thesis_eval_agent_names();

/// Python-repr-like formatting of a double (shortest round-trip digits, "5.0" not "5").
std::string format_number(double v);

}  // namespace f1ope::agents
