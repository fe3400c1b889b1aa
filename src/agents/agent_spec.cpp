#include "../core/yaml_checks.hpp"
#include "f1ope/agents/agent_spec.hpp"

#include <yaml-cpp/yaml.h>

#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <set>

#include "f1ope/core/data_dir.hpp"
#include "f1ope/core/atomic_file.hpp"
#include "f1ope/core/error.hpp"

namespace f1ope::agents {

namespace {

constexpr const char* kFtgPrefix = "StochasticContinousFTGAgent_";
constexpr const char* kPpPrefix = "pure_pursuit2_";

std::vector<std::string> split(const std::string& s, char sep) {
  std::vector<std::string> out;
  size_t start = 0;
  while (true) {
    const size_t pos = s.find(sep, start);
    out.push_back(s.substr(start, pos == std::string::npos ? std::string::npos : pos - start));
    if (pos == std::string::npos) break;
    start = pos + 1;
  }
  return out;
}

bool parse_double_strict(const std::string& s, double* out) {
  if (s.empty() || std::isspace(static_cast<unsigned char>(s[0]))) return false;
  errno = 0;
  char* end = nullptr;
  const double v = std::strtod(s.c_str(), &end);
  if (end != s.c_str() + s.size() || errno == ERANGE || !std::isfinite(v)) return false;
  *out = v;
  return true;
}

bool is_plain_decimal(const std::string& s) {
  bool digits = false, dot = false;
  for (char c : s) {
    if (c >= '0' && c <= '9') digits = true;
    else if (c == '.' && !dot) dot = true;
    else return false;
  }
  return digits;
}

// Value of the decimal string times 10, shifting the decimal point textually so that "0.7"
// becomes exactly 7.0 (then 7.0 / 10 is again the double nearest 0.7).
bool parse_times_ten(const std::string& s, double* out) {
  double v;
  if (!parse_double_strict(s, &v)) return false;
  if (!is_plain_decimal(s)) {
    *out = v * 10.0;
    return true;
  }
  std::string t = s;
  const size_t dot = t.find('.');
  if (dot == std::string::npos) {
    t += "0";
  } else {
    t.erase(dot, 1);
    if (dot + 1 < t.size()) t.insert(dot + 1, ".");
    else if (dot + 1 > t.size()) t += "0";
  }
  return parse_double_strict(t, out);
}

// v / 10 as text without float artefacts, the inverse of parse_times_ten: the shortest digits of v
// with the decimal point moved one place left (11.8 -> "1.18", 7.0 -> "0.7"), so that parsing the
// text back gives exactly v (11.8 / 10 in doubles would print "1.1800000000000002").
std::string format_tenth(double v) {
  const std::string s = format_number(v);
  const size_t dot = s.find('.');
  if (dot == std::string::npos || s.find_first_not_of("-0123456789.") != std::string::npos)
    return format_number(v / 10.0);  // exponent notation, nan, inf: divide
  const bool negative = s[0] == '-';
  std::string digits = s.substr(negative ? 1 : 0);
  const size_t d = digits.find('.');
  digits.erase(d, 1);
  std::string t = d == 1 ? "0." + digits : digits.substr(0, d - 1) + "." + digits.substr(d - 1);
  while (t.size() > t.find('.') + 2 && t.back() == '0') t.pop_back();  // keep one decimal: "0.7", "12.0"
  return negative ? "-" + t : t;
}

double name_number(const std::string& name, const std::string& field, const std::string& token) {
  double v;
  if (!parse_double_strict(token, &v))
    F1OPE_THROW(ConfigError, "agents.E003", "agent name '", name, "': field ", field, " = '", token, "' is not a number");
  return v;
}

double name_number_times_ten(const std::string& name, const std::string& field, const std::string& token) {
  double v;
  if (!parse_times_ten(token, &v))
    F1OPE_THROW(ConfigError, "agents.E003", "agent name '", name, "': field ", field, " = '", token, "' is not a number");
  return v;
}

int name_integer(const std::string& name, const std::string& field, const std::string& token) {
  bool ok = !token.empty();
  for (char c : token) ok = ok && c >= '0' && c <= '9';
  if (!ok || token.size() > 6)
    F1OPE_THROW(ConfigError, "agents.E003", "agent name '", name, "': field ", field, " = '", token,
                "' is not a non-negative integer");
  return std::atoi(token.c_str());
}

void check_range(const std::string& source, const std::string& key, double v, double lo, double hi) {
  constexpr double kTol = 1e-9;
  if (!(v >= lo - kTol && v <= hi + kTol))
    F1OPE_THROW(ConfigError, "agents.E020", source, ": ", key, " = ", format_number(v), " out of range [",
                format_number(lo), ", ", format_number(hi), "]");
}

void check_range_int(const std::string& source, const std::string& key, int v, int lo, int hi) {
  if (v < lo || v > hi)
    F1OPE_THROW(ConfigError, "agents.E020", source, ": ", key, " = ", v, " out of range [", lo, ", ", hi, "]");
}

void check_positive(const std::string& source, const std::string& key, double v) {
  if (!(v > 0.0) || !std::isfinite(v))
    F1OPE_THROW(ConfigError, "agents.E020", source, ": ", key, " = ", format_number(v), " must be a finite value > 0");
}

bool valid_raceline_name(const std::string& r) {
  if (r == "centerline") return true;
  return r.size() == 9 && r.rfind("raceline", 0) == 0 && r[8] >= '1' && r[8] <= '8';
}

// --- YAML helpers ---------------------------------------------------------------------------

void check_keys(const YAML::Node& node, const std::string& source, const std::string& where,
                const std::set<std::string>& allowed) {
  for (const auto& kv : node) {
    const std::string key = ::f1ope::detail::yaml_key_text(kv.first);
    if (!allowed.count(key)) {
      std::string list;
      for (const auto& a : allowed) list += (list.empty() ? "" : ", ") + a;
      F1OPE_THROW(ConfigError, "agents.E015", source, ": unknown key '", where, key, "' (allowed: ", list, ")");
    }
  }
}

YAML::Node require(const YAML::Node& node, const std::string& source, const std::string& where, const std::string& key) {
  const YAML::Node v = node[key];
  if (!v.IsDefined() || v.IsNull())
    F1OPE_THROW(ConfigError, "agents.E013", source, ": missing key '", where, key, "'");
  return v;
}

double as_double(const YAML::Node& v, const std::string& source, const std::string& key) {
  double d;
  if (!v.IsScalar() || !parse_double_strict(v.Scalar(), &d))
    F1OPE_THROW(ConfigError, "agents.E014", source, ": ", key, " must be a number");
  return d;
}

int as_int(const YAML::Node& v, const std::string& source, const std::string& key) {
  double d;
  if (!v.IsScalar() || !parse_double_strict(v.Scalar(), &d) || d != std::floor(d) || std::fabs(d) > 1e6)
    F1OPE_THROW(ConfigError, "agents.E014", source, ": ", key, " must be an integer");
  return static_cast<int>(d);
}

std::string as_string(const YAML::Node& v, const std::string& source, const std::string& key) {
  if (!v.IsScalar()) F1OPE_THROW(ConfigError, "agents.E014", source, ": ", key, " must be a string");
  return v.Scalar();
}

YAML::Node require_map(const YAML::Node& node, const std::string& source, const std::string& key) {
  const YAML::Node v = require(node, source, "", key);
  if (!v.IsMap()) F1OPE_THROW(ConfigError, "agents.E014", source, ": ", key, " must be a mapping");
  return v;
}

}  // namespace

const char* family_name(AgentFamily f) { return f == AgentFamily::kFollowTheGap ? "FTG" : "PP"; }

std::optional<AgentFamily> family_from_text(const std::string& text) {
  std::string u;
  for (const char c : text) u += static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
  if (u == "FTG") return AgentFamily::kFollowTheGap;
  if (u == "PP" || u == "PURE_PURSUIT") return AgentFamily::kPurePursuit;
  return std::nullopt;
}

void validate_agent_spec(const AgentSpec& spec, const std::string& source) {
  if (spec.family == AgentFamily::kFollowTheGap) {
    check_range_int(source, "gap_blocker", spec.ftg.gap_blocker, 0, 10);
    check_range(source, "horizon_m", spec.ftg.horizon_m, 2.0, 8.0);
    check_range(source, "speed_coefficient_m", spec.ftg.speed_coefficient_m, 4.0, 12.0);
  } else {
    if (!valid_raceline_name(spec.pp.raceline))
      F1OPE_THROW(ConfigError, "agents.E021", source, ": raceline = '", spec.pp.raceline,
                  "' is not one of raceline1..raceline8, centerline");
    check_range(source, "speed_scale", spec.pp.speed_scale, 0.3, 1.0);
    check_range(source, "lookahead_m", spec.pp.lookahead_m, 0.3, 1.4);
  }
  check_positive(source, "sigma.steer_rad", spec.noise.sigma_steer);
  check_positive(source, "sigma.speed_mps", spec.noise.sigma_speed);
  check_positive(source, "limits.max_delta", spec.limits.max_delta);
  check_positive(source, "limits.v_max_mps", spec.limits.v_max);
  check_range(source, "limits.v_min_mps", spec.limits.v_min, 0.0, spec.limits.v_max);
}

AgentSpec parse_agent_name(const std::string& name, bool check_ranges) {
  AgentSpec spec;
  if (name.rfind(kFtgPrefix, 0) == 0) {
    const auto t = split(name.substr(std::char_traits<char>::length(kFtgPrefix)), '_');
    if (t.size() != 8)
      F1OPE_THROW(ConfigError, "agents.E002", "agent name '", name, "': expected 8 fields after '", kFtgPrefix,
                  "' (k_norm, gap_blocker, horizon_norm, std_steer, std_vel, max_speed, max_delta, min_speed), got ",
                  t.size());
    spec.family = AgentFamily::kFollowTheGap;
    spec.ftg.speed_coefficient_m = name_number_times_ten(name, "speed_multiplier (k/10)", t[0]);
    spec.ftg.gap_blocker = name_integer(name, "gap_blocker", t[1]);
    spec.ftg.horizon_m = name_number_times_ten(name, "horizon (h/10)", t[2]);
    spec.noise.sigma_steer = name_number(name, "std_steer", t[3]);
    spec.noise.sigma_speed = name_number(name, "std_vel", t[4]);
    spec.limits.v_max = name_number(name, "max_speed", t[5]);
    spec.limits.max_delta = name_number(name, "max_delta", t[6]);
    spec.limits.v_min = name_number(name, "min_speed", t[7]);
  } else if (name.rfind(kPpPrefix, 0) == 0) {
    auto t = split(name.substr(std::char_traits<char>::length(kPpPrefix)), '_');
    spec.family = AgentFamily::kPurePursuit;
    if (t.size() >= 9 && t[t.size() - 4] == "std") {  // f1ope extension suffix
      spec.noise.sigma_steer = name_number(name, "std_steer", t[t.size() - 3]);
      spec.noise.sigma_speed = name_number(name, "std_vel", t[t.size() - 2]);
      spec.limits.v_max = name_number(name, "max_speed", t[t.size() - 1]);
      t.resize(t.size() - 4);
    }
    if (t.size() < 5)
      F1OPE_THROW(ConfigError, "agents.E002", "agent name '", name, "': expected fields after '", kPpPrefix,
                  "' speed_multiplier_lookahead_raceline_maxdelta_minspeed, got ", t.size());
    spec.pp.speed_scale = name_number(name, "speed_multiplier", t[0]);
    spec.pp.lookahead_m = name_number(name, "lookahead_distance", t[1]);
    std::string raceline = t[2];
    for (size_t i = 3; i + 2 < t.size(); ++i) raceline += "_" + t[i];
    spec.pp.raceline = raceline;
    spec.limits.max_delta = name_number(name, "max_delta", t[t.size() - 2]);
    spec.limits.v_min = name_number(name, "min_speed", t[t.size() - 1]);
  } else {
    F1OPE_THROW(ConfigError, "agents.E001", "agent name '", name, "': unknown agent family (expected a name starting with '",
                kFtgPrefix, "' or '", kPpPrefix, "', or a .yaml spec file)");
  }
  if (check_ranges) validate_agent_spec(spec, "agent name '" + name + "'");
  return spec;
}

std::string agent_name(const AgentSpec& s) {
  const DeltaLimits def_limits;
  const ActionNoise def_noise;
  if (s.family == AgentFamily::kFollowTheGap) {
    return std::string(kFtgPrefix) + format_tenth(s.ftg.speed_coefficient_m) + "_" +
           std::to_string(s.ftg.gap_blocker) + "_" + format_tenth(s.ftg.horizon_m) + "_" +
           format_number(s.noise.sigma_steer) + "_" + format_number(s.noise.sigma_speed) + "_" +
           format_number(s.limits.v_max) + "_" + format_number(s.limits.max_delta) + "_" + format_number(s.limits.v_min);
  }
  std::string n = std::string(kPpPrefix) + format_number(s.pp.speed_scale) + "_" + format_number(s.pp.lookahead_m) + "_" +
                  s.pp.raceline + "_" + format_number(s.limits.max_delta) + "_" + format_number(s.limits.v_min);
  if (s.noise.sigma_steer != def_noise.sigma_steer || s.noise.sigma_speed != def_noise.sigma_speed ||
      s.limits.v_max != def_limits.v_max)
    n += "_std_" + format_number(s.noise.sigma_steer) + "_" + format_number(s.noise.sigma_speed) + "_" +
         format_number(s.limits.v_max);
  return n;
}

AgentSpec parse_agent_spec_yaml(const std::string& text, const std::string& source) {
  YAML::Node root;
  try {
    root = YAML::Load(text);
  } catch (const YAML::Exception& e) {
    F1OPE_THROW(ConfigError, "agents.E011", source, ": invalid YAML: ", e.what());
  }
  if (!root.IsMap()) F1OPE_THROW(ConfigError, "agents.E011", source, ": top level must be a mapping");
  ::f1ope::detail::check_unique_keys(root, source, "agents.E1441");
  check_keys(root, source, "", {"family", "parameters", "sigma", "limits", "description"});
  AgentSpec spec;
  const std::string family = as_string(require(root, source, "", "family"), source, "family");
  const YAML::Node params = require_map(root, source, "parameters");
  const std::optional<AgentFamily> fam = family_from_text(family);
  if (fam == AgentFamily::kFollowTheGap) {
    spec.family = AgentFamily::kFollowTheGap;
    check_keys(params, source, "parameters.", {"gap_blocker", "horizon_m", "speed_coefficient_m"});
    spec.ftg.gap_blocker = as_int(require(params, source, "parameters.", "gap_blocker"), source, "gap_blocker");
    spec.ftg.horizon_m = as_double(require(params, source, "parameters.", "horizon_m"), source, "horizon_m");
    spec.ftg.speed_coefficient_m =
        as_double(require(params, source, "parameters.", "speed_coefficient_m"), source, "speed_coefficient_m");
  } else if (fam == AgentFamily::kPurePursuit) {
    spec.family = AgentFamily::kPurePursuit;
    check_keys(params, source, "parameters.", {"raceline", "speed_scale", "lookahead_m"});
    spec.pp.raceline = as_string(require(params, source, "parameters.", "raceline"), source, "raceline");
    spec.pp.speed_scale = as_double(require(params, source, "parameters.", "speed_scale"), source, "speed_scale");
    spec.pp.lookahead_m = as_double(require(params, source, "parameters.", "lookahead_m"), source, "lookahead_m");
  } else {
    F1OPE_THROW(ConfigError, "agents.E012", source, ": unknown family '", family, "' (expected FTG or PP)");
  }
  if (const YAML::Node sigma = root["sigma"]; sigma.IsDefined() && !sigma.IsNull()) {
    if (!sigma.IsMap()) F1OPE_THROW(ConfigError, "agents.E014", source, ": sigma must be a mapping");
    check_keys(sigma, source, "sigma.", {"steer_rad", "speed_mps"});
    if (sigma["steer_rad"]) spec.noise.sigma_steer = as_double(sigma["steer_rad"], source, "sigma.steer_rad");
    if (sigma["speed_mps"]) spec.noise.sigma_speed = as_double(sigma["speed_mps"], source, "sigma.speed_mps");
  }
  if (const YAML::Node lim = root["limits"]; lim.IsDefined() && !lim.IsNull()) {
    if (!lim.IsMap()) F1OPE_THROW(ConfigError, "agents.E014", source, ": limits must be a mapping");
    check_keys(lim, source, "limits.", {"max_delta", "v_min_mps", "v_max_mps"});
    if (lim["max_delta"]) spec.limits.max_delta = as_double(lim["max_delta"], source, "limits.max_delta");
    if (lim["v_min_mps"]) spec.limits.v_min = as_double(lim["v_min_mps"], source, "limits.v_min_mps");
    if (lim["v_max_mps"]) spec.limits.v_max = as_double(lim["v_max_mps"], source, "limits.v_max_mps");
  }
  validate_agent_spec(spec, source);
  return spec;
}

AgentSpec load_agent_spec(const std::filesystem::path& yaml) {
  std::string text;
  try {
    text = read_file(resolve_data_path(yaml));  // relative: the working directory, then the data dirs
  } catch (const IoError& e) {
    F1OPE_THROW(IoError, "agents.E010", yaml.string(), ": cannot read agent spec (", e.what(), ")");
  }
  return parse_agent_spec_yaml(text, yaml.string());
}

AgentSpec resolve_agent_spec(const std::string& name_or_path) {
  const std::filesystem::path p(name_or_path);
  const std::string ext = p.extension().string();
  if (ext == ".yaml" || ext == ".yml") return load_agent_spec(p);
  return parse_agent_name(name_or_path);
}

const std::vector<std::string>& thesis_eval_agent_names() {
  static const std::vector<std::string> names = {
      "pure_pursuit2_0.6_1.0_raceline2_0.3_0.5",
      "pure_pursuit2_0.7_0.9_raceline8_0.3_0.5",
      "pure_pursuit2_0.8_0.95_raceline3_0.3_0.5",
      "pure_pursuit2_0.44_0.85_raceline1_0.3_0.5",
      "pure_pursuit2_0.52_0.9_raceline4_0.3_0.5",
      "pure_pursuit2_0.65_1.2_centerline_0.3_0.5",
      "pure_pursuit2_0.68_1.1_raceline8_0.3_0.5",
      "pure_pursuit2_0.73_0.95_centerline_0.3_0.5",
      "pure_pursuit2_0.73_0.95_raceline4_0.3_0.5",
      "StochasticContinousFTGAgent_0.5_2_0.7_0.03_0.1_5.0_0.3_0.5",
      "StochasticContinousFTGAgent_0.6_2_0.8_0.03_0.1_5.0_0.3_0.5",
      "StochasticContinousFTGAgent_0.8_2_0.7_0.03_0.1_5.0_0.3_0.5",
      "StochasticContinousFTGAgent_1.0_1_0.2_0.03_0.1_5.0_0.3_0.5",
      "pure_pursuit2_0.4_0.3_raceline4_0.3_0.5",
      "pure_pursuit2_0.44_0.3_raceline1_0.3_0.5",
  };
  return names;
}

}  // namespace f1ope::agents
