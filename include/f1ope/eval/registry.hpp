// The method registry (issue 14): every OPE method of the library registers once, with its name,
// display name, family, the settings it reads (declared with type, default, range and a one-line
// doc, as OMPL's declared parameters), what it needs, and its run function. Every front end
// (`f1ope_cli estimate | benchmark | train-* | methods`, the Python package) is a view over it.
//
// Settings have one spelling everywhere: the key of a profile YAML (`gamma`, `params.fqe_steps`),
// of `benchmark --set KEY=VALUE` and of `estimate --set KEY=VALUE` (method settings: the part after
// `params.`; `estimate --set params.fqe_steps=...` is accepted too). An unknown key is an error
// naming the nearest valid key (edit distance).
//
// Defaults come from the library's option structs (ope::mb::DynamicsTrainOptions,
// ope::fqe::FqeOptions, ope::mb::RolloutOptions, ope::dr::DrOptions, ...): the registry prints
// them, it does not repeat them.
//
// Adding a method: one file src/eval/methods_<name>.cpp that calls register_method() from a
// registration function listed in builtin_registrations() (registry.cpp), or — outside the
// library (a test, an application) — a static F1OPE_REGISTER_METHOD(info) in any linked file.
#pragma once

#include <functional>
#include <limits>
#include <string>
#include <vector>

#include "f1ope/eval/benchmark.hpp"
#include "f1ope/eval/method_names.hpp"

namespace f1ope::eval {

/// Value type of a declared setting.
enum class SettingType { kInt, kDouble, kBool, kString, kIntList, kChoice };
/// "int", "double", "bool", "string", "int-list", "choice".
std::string setting_type_name(SettingType t);

/// One declared setting.
struct SettingSpec {
  std::string key;             ///< "gamma" (top level) or "fqe_steps" (a params.* key, see `param`)
  SettingType type = SettingType::kDouble;
  std::string default_value;   ///< text form of the option struct's default ("" = none / unset)
  double min = -std::numeric_limits<double>::infinity();  ///< numbers and list items: allowed range
  double max = std::numeric_limits<double>::infinity();
  std::vector<std::string> choices;  ///< kChoice: the allowed values
  std::string doc;                   ///< one line
  bool param = true;                 ///< true: params.<key>; false: a top-level key of BenchmarkConfig
  bool in_cache_key = true;          ///< false: runtime only (checkpoint period) or a grid list (seeds)
  /// "params.fqe_steps" / "gamma": the key as a profile YAML and `benchmark --set` spell it.
  std::string full_key() const { return param ? "params." + key : key; }
};

/// What a method needs to run.
struct MethodNeeds {
  bool training_data = false;   ///< reads train.h5 (IS, DR, trained models)
  bool start_groups = false;    ///< target log-probs + start groups on the training data (§4.3.6)
  bool eval_starts = true;      ///< the recorded start states of the target's eval trajectories
  std::string artifact;         ///< "" | "dynamics-model" | "fqe-model": trained (or loaded with `model`)
  bool artifact_file_required = false;  ///< the artifact comes only from a file (`model` = FILE)
};

/// One registered method.
struct MethodInfo {
  std::string name;                  ///< canonical name ("tpdwis", "fqe-dd", "adm5")
  std::string display;               ///< thesis display name ("TPDWIS", "FQE-DD", "ADM(5)")
  std::vector<std::string> aliases;  ///< further accepted spellings (the display name is always one)
  Family family = Family::kOther;
  int order = 1000;                  ///< position inside the family in reports (thesis order)
  std::string doc;                   ///< one line
  std::vector<SettingSpec> settings; ///< every setting the run function reads
  std::string seeds_setting;         ///< params list replacing `seeds` for this method ("" = `seeds`)
  MethodNeeds needs;
  MethodFn run;
};

/// Registers (or replaces) a method. Throws ConfigError (eval.E1501) on an empty name, a family
/// kOther, no run function, or a name / alias that another method already uses.
void register_method(MethodInfo info);
/// The method named `name_or_alias` (canonical name, display name or alias; case-insensitive), or
/// nullptr.
const MethodInfo* lookup_method(const std::string& name_or_alias);
/// As lookup_method; ConfigError (eval.E1502) naming the nearest registered name otherwise.
const MethodInfo& find_method(const std::string& name_or_alias);
/// Every registered method in report order (family, then order, then name).
std::vector<const MethodInfo*> registered_methods();

/// The top-level settings of BenchmarkConfig that methods read (gamma, variant, radius, ...),
/// declared once; methods list the ones they read in MethodInfo::settings.
const std::vector<SettingSpec>& common_settings();
/// The common setting `key` (a copy, for a method's settings list); ConfigError if unknown.
SettingSpec common_setting(const std::string& key);

/// Checks every params.* key of the config against the settings the registered methods declare
/// (unknown: ConfigError eval.E1503 naming the nearest valid key) and every value against its
/// declaration (type, range, choices: ConfigError eval.E1504 naming the key).
void validate_settings(const BenchmarkConfig& cfg);
/// `--set KEY=VALUE` of a front end (`estimate`, `train-*`, the Python package): a top-level key
/// or `params.KEY` as apply_override takes it, a bare params key gets its prefix. ConfigError
/// (eval.E1500) on a malformed pair, (eval.E1503) on an unknown key naming the nearest valid one.
void apply_setting(BenchmarkConfig& cfg, const std::string& key_value);
/// Every settings key (common keys and params keys without the prefix), sorted: the candidates of
/// a "did you mean" for a key written without the `params.` prefix (`estimate --set`).
std::vector<std::string> known_setting_keys();
/// True if `key` is a params key some registered method reads.
bool is_param_key(const std::string& key);
/// Text value of a setting for a method: the config's value, else the declared default.
std::string setting_value(const BenchmarkConfig& cfg, const SettingSpec& spec);

/// The candidate closest to `word` by edit distance (Levenshtein; ties: first), "" if none.
std::string nearest_name(const std::string& word, const std::vector<std::string>& candidates);
/// " (did you mean 'X'?)" for the nearest candidate, "" when there is none.
std::string did_you_mean(const std::string& word, const std::vector<std::string>& candidates);

/// The method table as JSON (schema f1ope.methods.v1: name, display, aliases, family, doc, needs,
/// settings with key, type, default, min, max, choices, doc).
std::string methods_json();
/// The method table as Markdown (docs/methods.md is checked against it).
std::string methods_markdown();

struct MethodRegistrar {
  explicit MethodRegistrar(MethodInfo info) { register_method(std::move(info)); }
};

}  // namespace f1ope::eval

#define F1OPE_METHOD_CONCAT2(a, b) a##b
#define F1OPE_METHOD_CONCAT(a, b) F1OPE_METHOD_CONCAT2(a, b)
/// Registers a MethodInfo at static initialisation (code outside the library: tests, apps).
#define F1OPE_REGISTER_METHOD(info) \
  static ::f1ope::eval::MethodRegistrar F1OPE_METHOD_CONCAT(f1ope_method_registrar_, __LINE__)(info)
