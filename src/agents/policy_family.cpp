#include "f1ope/agents/policy_family.hpp"

#include <yaml-cpp/yaml.h>

#include <mutex>
#include <optional>
#include <nlohmann/json.hpp>

#include "f1ope/agents/agent_spec.hpp"
#include "f1ope/agents/mlp_policy.hpp"
#include "f1ope/core/atomic_file.hpp"
#include "f1ope/core/data_dir.hpp"
#include "f1ope/core/error.hpp"

namespace f1ope::agents {

namespace {

// The family that claims a name string, or null.
std::optional<PolicyFamily> claiming_family(const std::string& name);

// A YAML spec path: ends with .yaml/.yml and is not a name some family claims (an MLP policy's
// name "mlp:<spec path>" ends with .yaml too).
bool is_yaml_path(const std::string& s) {
  const std::string ext = std::filesystem::path(s).extension().string();
  return (ext == ".yaml" || ext == ".yml") && !claiming_family(s);
}

// Table 3.2/3.3 parameters of a built-in spec, the dataset's agents-table JSON.
std::string builtin_parameters_json(const std::string& name) {
  const AgentSpec spec = parse_agent_name(name);
  nlohmann::ordered_json j;
  if (spec.family == AgentFamily::kFollowTheGap) {
    j["family"] = "ftg";
    j["gap_blocker"] = spec.ftg.gap_blocker;
    j["horizon_m"] = spec.ftg.horizon_m;
    j["speed_coefficient_m"] = spec.ftg.speed_coefficient_m;
  } else {
    j["family"] = "pure_pursuit";
    j["raceline"] = spec.pp.raceline;
    j["speed_scale"] = spec.pp.speed_scale;
    j["lookahead_m"] = spec.pp.lookahead_m;
    j["wheelbase_m"] = spec.pp.wheelbase_m;
  }
  j["sigma_steer_rad"] = spec.noise.sigma_steer;
  j["sigma_speed_mps"] = spec.noise.sigma_speed;
  j["max_delta"] = spec.limits.max_delta;
  j["v_min_mps"] = spec.limits.v_min;
  j["v_max_mps"] = spec.limits.v_max;
  j["max_steer_rad"] = spec.limits.max_steer;
  return j.dump();
}

PolicyFamily builtin_family(AgentFamily f) {
  PolicyFamily fam;
  const bool ftg = f == AgentFamily::kFollowTheGap;
  fam.id = family_name(f);
  fam.label = ftg ? "FTG" : "PP";
  const std::string prefix = ftg ? "StochasticContinousFTGAgent_" : "pure_pursuit2_";
  fam.docs = ftg ? "Follow-the-Gap (thesis §3.2.1, Table 3.2) on the 54 rays, truncated-normal delta actions. Name "
                   "StochasticContinousFTGAgent_{k/10}_{gap_blocker}_{horizon/10}_{sigma_steer}_{sigma_speed}_{v_max}_"
                   "{max_delta}_{v_min}; YAML parameters gap_blocker (0..10), horizon_m (2..8), "
                   "speed_coefficient_m (4..12)."
                 : "Pure Pursuit (thesis §3.2.2, Table 3.3) on a raceline of the track, truncated-normal delta "
                   "actions. Name pure_pursuit2_{speed_scale}_{lookahead_m}_{raceline}_{max_delta}_{v_min}[_std_"
                   "{sigma_steer}_{sigma_speed}_{v_max}]; YAML parameters raceline (raceline1..8 | centerline), "
                   "speed_scale (0.3..1.0), lookahead_m (0.3..1.4).";
  fam.claims_name = [prefix](const std::string& name) { return name.rfind(prefix, 0) == 0; };
  // A valid thesis name is its own canonical spelling (agent_name(parse_agent_name(n)) may differ
  // from n in the last digit: "0.66" parses to k = 6.6 m, and 6.6 / 10 prints as 0.6599999999999999).
  fam.canonical_name = [](const std::string& name) {
    parse_agent_name(name);  // validates (agents.E001-E021)
    return name;
  };
  fam.read_yaml = [](const std::string& text, const std::filesystem::path& file) {
    return agent_name(parse_agent_spec_yaml(text, file.string()));
  };
  fam.make = [](const std::string& name, const PolicyContext& ctx) -> std::unique_ptr<StochasticAgent> {
    return make_agent(parse_agent_name(name), ctx.racelines);
  };
  fam.parameters_json = builtin_parameters_json;
  return fam;
}

struct Registry {
  std::mutex mutex;
  std::vector<PolicyFamily> families{builtin_family(AgentFamily::kFollowTheGap),
                                     builtin_family(AgentFamily::kPurePursuit), mlp_policy_family()};
};

Registry& registry() {
  static Registry r;
  return r;
}

std::optional<PolicyFamily> claiming_family(const std::string& name) {
  Registry& r = registry();
  std::lock_guard<std::mutex> lock(r.mutex);
  for (const auto& f : r.families)
    if (f.claims_name(name)) return f;
  return std::nullopt;
}

std::string family_ids(const std::vector<PolicyFamily>& fams) {
  std::string s;
  for (const auto& f : fams) s += (s.empty() ? "" : ", ") + f.id;
  return s;
}

// The YAML `family:` of a spec file (text already read).
std::string yaml_family(const std::string& text, const std::string& source) {
  YAML::Node root;
  try {
    root = YAML::Load(text);
  } catch (const YAML::Exception& e) {
    F1OPE_THROW(ConfigError, "agents.E1754", source, ": invalid YAML: ", e.what());
  }
  if (!root.IsMap()) F1OPE_THROW(ConfigError, "agents.E1754", source, ": top level must be a mapping");
  const YAML::Node f = root["family"];
  if (!f.IsDefined() || f.IsNull()) F1OPE_THROW(ConfigError, "agents.E1754", source, ": missing key 'family'");
  if (!f.IsScalar()) F1OPE_THROW(ConfigError, "agents.E1754", source, ": family must be a string");
  return f.Scalar();
}

std::string read_spec_file(const std::filesystem::path& file, std::filesystem::path* resolved) {
  try {
    *resolved = resolve_data_path(file);  // relative: the working directory, then the data dirs
    return read_file(*resolved);
  } catch (const IoError& e) {
    F1OPE_THROW(IoError, "agents.E1753", file.string(), ": cannot read agent spec (", e.what(), ")");
  }
}

}  // namespace

void register_policy_family(PolicyFamily family) {
  if (family.id.empty() || family.label.empty() || !family.claims_name || !family.canonical_name ||
      !family.read_yaml || !family.make)
    F1OPE_THROW(ConfigError, "agents.E1750", "register_policy_family '", family.id,
                "': id, label, claims_name, canonical_name, read_yaml and make are required");
  Registry& r = registry();
  std::lock_guard<std::mutex> lock(r.mutex);
  for (const auto& f : r.families)
    if (f.id == family.id)
      F1OPE_THROW(ConfigError, "agents.E1750", "register_policy_family: family '", family.id, "' is already registered");
  r.families.push_back(std::move(family));
}

std::vector<PolicyFamily> policy_families() {
  Registry& r = registry();
  std::lock_guard<std::mutex> lock(r.mutex);
  return r.families;
}

PolicyFamily policy_family(const std::string& id) {
  const auto fams = policy_families();
  for (const auto& f : fams)
    if (f.id == id) return f;
  F1OPE_THROW(ConfigError, "agents.E1755", "unknown policy family '", id, "' (registered: ", family_ids(fams), ")");
}

PolicyFamily policy_family_of(const std::string& name_or_path) {
  if (is_yaml_path(name_or_path)) {
    std::filesystem::path resolved;
    const std::string text = read_spec_file(name_or_path, &resolved);
    return policy_family(yaml_family(text, name_or_path));
  }
  const auto fams = policy_families();
  for (const auto& f : fams)
    if (f.claims_name(name_or_path)) return f;
  parse_agent_name(name_or_path);  // claimed by no family: the thesis-name parser's agents.E001
  F1OPE_THROW(ConfigError, "agents.E1752", "agent name '", name_or_path, "': no registered policy family claims it (",
              family_ids(fams), ")");
}

std::string canonical_policy_name(const std::string& name_or_path) {
  if (is_yaml_path(name_or_path)) {
    std::filesystem::path resolved;
    const std::string text = read_spec_file(name_or_path, &resolved);
    const PolicyFamily fam = policy_family(yaml_family(text, name_or_path));
    return fam.read_yaml(text, resolved);
  }
  return policy_family_of(name_or_path).canonical_name(name_or_path);
}

std::unique_ptr<StochasticAgent> make_policy(const std::string& name_or_path, const PolicyContext& ctx) {
  const std::string name = canonical_policy_name(name_or_path);
  return policy_family_of(name).make(name, ctx);
}

std::unique_ptr<StochasticAgent> make_policy(const std::string& name_or_path, const RacelineResolver& racelines) {
  return make_policy(name_or_path, PolicyContext{racelines});
}

PolicyRecord policy_record(const std::string& canonical_name) {
  const PolicyFamily fam = policy_family_of(canonical_name);
  PolicyRecord r;
  r.label = fam.label;
  if (fam.parameters_json) {
    r.parameters_json = fam.parameters_json(canonical_name);
  } else {
    nlohmann::ordered_json j;
    j["family"] = fam.id;
    j["name"] = canonical_name;
    r.parameters_json = j.dump();
  }
  return r;
}

std::string policy_families_markdown() {
  std::string s = "| family | label | description |\n|---|---|---|\n";
  for (const auto& f : policy_families()) s += "| `" + f.id + "` | " + f.label + " | " + f.docs + " |\n";
  return s;
}

}  // namespace f1ope::agents
