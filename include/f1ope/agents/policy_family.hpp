// The policy-family registry (issue 19): a policy family registers once — its name-string
// parser, its YAML spec reader, its factory and its docs — and every part of the library that
// takes a policy by name (collection, ground truth, IS, MB rollouts, FQE, DR, the benchmark, the
// CLI and the Python package) builds it through make_policy(). Follow-the-Gap and Pure Pursuit
// (thesis §3.2) are the two built-in registrations.
//
// A policy is identified by its canonical name string: what a dataset records for its
// trajectories and what make_policy() rebuilds it from. A YAML spec file names its family in
// the key `family:`; the family's reader turns the file into the canonical name.
//
// Adding a family: register_policy_family() before the first use, or — outside the library (a
// test, an application) — a static F1OPE_REGISTER_POLICY_FAMILY(family) in any linked file.
#pragma once

#include <filesystem>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "f1ope/agents/stochastic_agent.hpp"

namespace f1ope::agents {

/// What a factory may need from its surroundings (Pure Pursuit: the racelines of the track).
struct PolicyContext {
  RacelineResolver racelines;  ///< may be empty (families that need it throw agents.E030)
};

struct PolicyFamily {
  std::string id;       ///< YAML `family:` value, e.g. "ftg"
  std::string label;    ///< dataset agents-table family column, e.g. "FTG"
  std::string docs;     ///< one paragraph: name format, YAML keys, parameter ranges
  /// Name-string parser, part 1: true if `name` belongs to this family (e.g. by its prefix).
  std::function<bool(const std::string& name)> claims_name;
  /// Name-string parser, part 2: validates a claimed name and returns its canonical spelling
  /// (ConfigError naming the field on a bad name).
  std::function<std::string(const std::string& name)> canonical_name;
  /// YAML spec reader: the file's text (already known to have `family: <id>`), its path (for
  /// messages and for files it refers to) -> the canonical name.
  std::function<std::string(const std::string& yaml_text, const std::filesystem::path& file)> read_yaml;
  /// Factory from a canonical name.
  std::function<std::unique_ptr<StochasticAgent>(const std::string& name, const PolicyContext& ctx)> make;
  /// Parameters of a policy as JSON object text (the dataset's agents table); empty function:
  /// {"family": id, "name": name}.
  std::function<std::string(const std::string& name)> parameters_json;
};

/// Registers a family. ConfigError agents.E1750 if its id, label or a function is empty, or the
/// id is already registered.
void register_policy_family(PolicyFamily family);
/// Every registered family (built-ins first, then in registration order).
std::vector<PolicyFamily> policy_families();
/// The family whose id is `id`; ConfigError agents.E1755 (listing the ids) if none.
PolicyFamily policy_family(const std::string& id);
/// The family of a policy name or YAML spec path; ConfigError agents.E001 if no family claims
/// the name.
PolicyFamily policy_family_of(const std::string& name_or_path);

/// Canonical name of a policy given by name string or YAML spec file (.yaml/.yml, resolved like
/// every data path: the working directory, then the data directories). IoError agents.E1753 if
/// the file is unreadable, ConfigError agents.E1754 (YAML syntax / no string `family`), E1755
/// (unknown family), E001 (no family claims a name); the family's own checks otherwise.
std::string canonical_policy_name(const std::string& name_or_path);
/// Builds the policy of a name string or YAML spec file through its family's factory.
std::unique_ptr<StochasticAgent> make_policy(const std::string& name_or_path, const PolicyContext& ctx = {});
/// Same with a raceline resolver as the context.
std::unique_ptr<StochasticAgent> make_policy(const std::string& name_or_path, const RacelineResolver& racelines);
/// The agents-table record of a policy: {label, parameters JSON text}.
struct PolicyRecord {
  std::string label, parameters_json;
};
PolicyRecord policy_record(const std::string& canonical_name);
/// Markdown table of the registered families (id, label, docs).
std::string policy_families_markdown();

struct PolicyFamilyRegistrar {
  explicit PolicyFamilyRegistrar(PolicyFamily family) { register_policy_family(std::move(family)); }
};

}  // namespace f1ope::agents

#define F1OPE_POLICY_CONCAT2(a, b) a##b
#define F1OPE_POLICY_CONCAT(a, b) F1OPE_POLICY_CONCAT2(a, b)
/// Registers a PolicyFamily at static initialisation (code outside the library: tests, apps).
#define F1OPE_REGISTER_POLICY_FAMILY(family) \
  static ::f1ope::agents::PolicyFamilyRegistrar F1OPE_POLICY_CONCAT(f1ope_policy_registrar_, __LINE__)(family)
