#include "f1ope/eval/registry.hpp"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <deque>
#include <iomanip>
#include <memory>
#include <mutex>
#include <set>
#include <sstream>

#include "f1ope/core/error.hpp"
#include "methods_internal.hpp"

namespace f1ope::eval {

namespace {

std::string lower(std::string s) {
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

struct Registry {
  std::mutex mu;
  std::deque<std::unique_ptr<MethodInfo>> methods;  // stable addresses: a replaced method keeps its slot
};

void check_info(const MethodInfo& m) {
  if (m.name.empty()) F1OPE_THROW(ConfigError, "eval.E1501", "register_method: empty method name");
  if (m.family == Family::kOther)
    F1OPE_THROW(ConfigError, "eval.E1501", "register_method '", m.name, "': a family is required");
  if (!m.run) F1OPE_THROW(ConfigError, "eval.E1501", "register_method '", m.name, "': no run function");
}

std::vector<std::string> spellings(const MethodInfo& m) {
  std::vector<std::string> s = {lower(m.name)};
  if (!m.display.empty()) s.push_back(lower(m.display));
  for (const auto& a : m.aliases) s.push_back(lower(a));
  return s;
}

void add_locked(Registry& r, MethodInfo info) {
  check_info(info);
  if (info.display.empty()) info.display = info.name;
  const std::vector<std::string> mine = spellings(info);
  MethodInfo* same = nullptr;
  for (auto& m : r.methods) {
    if (m->name == info.name) {
      same = m.get();
      continue;
    }
    for (const auto& s : spellings(*m))
      if (std::find(mine.begin(), mine.end(), s) != mine.end())
        F1OPE_THROW(ConfigError, "eval.E1501", "register_method '", info.name, "': the name '", s,
                    "' is already used by method '", m->name, "'");
  }
  if (same)
    *same = std::move(info);
  else
    r.methods.push_back(std::make_unique<MethodInfo>(std::move(info)));
}

Registry& registry() {
  static Registry* r = [] {
    auto* reg = new Registry;
    std::vector<MethodInfo> builtin;
    detail::add_is_methods(builtin);   // methods_is.cpp
    detail::add_mb_methods(builtin);   // methods_mb.cpp
    detail::add_fqe_methods(builtin);  // methods_fqe.cpp
    for (auto& m : builtin) add_locked(*reg, std::move(m));
    return reg;
  }();
  return *r;
}

// Shortest text that reads back as the same double (defaults print as 0.99, not 0.98999999999999999).
std::string fmt17(double v) {
  for (int p = 1; p <= 17; ++p) {
    std::ostringstream os;
    os << std::setprecision(p) << v;
    if (std::stod(os.str()) == v) return os.str();
  }
  return detail::fmt17(v);
}

SettingSpec spec(std::string key, SettingType t, std::string def, double lo, double hi, std::string doc) {
  SettingSpec s;
  s.key = std::move(key);
  s.type = t;
  s.default_value = std::move(def);
  s.min = lo;
  s.max = hi;
  s.doc = std::move(doc);
  s.param = false;
  return s;
}

constexpr double kInf = std::numeric_limits<double>::infinity();

}  // namespace

std::string setting_type_name(SettingType t) {
  switch (t) {
    case SettingType::kInt: return "int";
    case SettingType::kDouble: return "double";
    case SettingType::kBool: return "bool";
    case SettingType::kString: return "string";
    case SettingType::kIntList: return "int-list";
    case SettingType::kChoice: return "choice";
  }
  return "?";
}

void register_method(MethodInfo info) {
  Registry& r = registry();
  std::lock_guard<std::mutex> lock(r.mu);
  add_locked(r, std::move(info));
}

const MethodInfo* lookup_method(const std::string& name) {
  Registry& r = registry();
  std::lock_guard<std::mutex> lock(r.mu);
  const std::string key = lower(name);
  for (const auto& m : r.methods)
    if (m->name == name) return m.get();
  for (const auto& m : r.methods)
    for (const auto& s : spellings(*m))
      if (s == key) return m.get();
  return nullptr;
}

const MethodInfo& find_method(const std::string& name) {
  if (const MethodInfo* m = lookup_method(name)) return *m;
  std::vector<std::string> names;
  for (const MethodInfo* m : registered_methods()) names.push_back(m->name);
  std::string list;
  for (const auto& n : names) list += (list.empty() ? "" : "|") + n;
  F1OPE_THROW(ConfigError, "eval.E1502", "method '", name, "' is not registered", did_you_mean(name, names),
              " (valid: ", list, "; `f1ope_cli methods` lists them)");
}

std::vector<const MethodInfo*> registered_methods() {
  Registry& r = registry();
  std::lock_guard<std::mutex> lock(r.mu);
  std::vector<const MethodInfo*> out;
  for (const auto& m : r.methods) out.push_back(m.get());
  std::stable_sort(out.begin(), out.end(), [](const MethodInfo* a, const MethodInfo* b) {
    if (a->family != b->family) return a->family < b->family;
    if (a->order != b->order) return a->order < b->order;
    return a->name < b->name;
  });
  return out;
}

const std::vector<SettingSpec>& common_settings() {
  static const std::vector<SettingSpec> s = [] {
    const BenchmarkConfig d;
    std::vector<SettingSpec> v;
    v.push_back(spec("gamma", SettingType::kDouble, fmt17(d.gamma), 0.0, 1.0, "discount of the returns (0, 1]"));
    auto variant = spec("variant", SettingType::kChoice, d.variant, -kInf, kInf,
                        "IS variant: equations (the thesis text) | thesis-code (its code: TPDWIS survival, PHWIS)");
    variant.choices = {"equations", "thesis-code"};
    v.push_back(variant);
    v.push_back(spec("radius", SettingType::kDouble, fmt17(d.radius), 0.0, kInf,
                     "r_start [m]: training trajectories starting this close to an eval start form its group (§4.3.6)"));
    v.push_back(spec("min_group", SettingType::kInt, std::to_string(d.min_group), 1, kInf,
                     "minimum trajectories per start group"));
    auto fb = spec("group_fallback", SettingType::kChoice, d.group_fallback, -kInf, kInf,
                   "a smaller group: error | nearest (the min_group nearest starts)");
    fb.choices = {"error", "nearest"};
    v.push_back(fb);
    v.push_back(spec("t_start", SettingType::kInt, std::to_string(d.t_start), 0, kInf,
                     "PDWIS (Mean): first step of the mean (§4.3.4)"));
    v.push_back(spec("bootstrap", SettingType::kInt, std::to_string(d.bootstrap), 0, kInf,
                     "bootstrap resamples of the percentile CI (0 = none; seeded by the job seed)"));
    v.push_back(spec("level", SettingType::kDouble, fmt17(d.level), 0.0, 1.0, "CI level of the bootstrap"));
    v.push_back(spec("logprob_clip", SettingType::kString, d.logprob_clip, -kInf, kInf,
                     "per-dim log-prob clip 'lo,hi' before summing (\"\" = none; the thesis code: -7,2)"));
    v.push_back(spec("world", SettingType::kString, d.world, -kInf, kInf,
                     "world YAML of the collection: lidar beams and Eq. 3.5 cone of the model rollouts"));
    v.push_back(spec("model", SettingType::kString, d.model, -kInf, kInf,
                     "trained model file to use instead of training one (\"\" = train it)"));
    return v;
  }();
  return s;
}

SettingSpec common_setting(const std::string& key) {
  for (const auto& s : common_settings())
    if (s.key == key) return s;
  F1OPE_THROW(ConfigError, "eval.E1501", "common_setting: '", key, "' is not a common setting");
}

std::string setting_value(const BenchmarkConfig& c, const SettingSpec& s) {
  if (s.param) {
    const auto it = c.params.find(s.key);
    return it == c.params.end() ? s.default_value : it->second;
  }
  if (s.key == "gamma") return fmt17(c.gamma);
  if (s.key == "variant") return c.variant;
  if (s.key == "radius") return fmt17(c.radius);
  if (s.key == "min_group") return std::to_string(c.min_group);
  if (s.key == "group_fallback") return c.group_fallback;
  if (s.key == "t_start") return std::to_string(c.t_start);
  if (s.key == "bootstrap") return std::to_string(c.bootstrap);
  if (s.key == "level") return fmt17(c.level);
  if (s.key == "logprob_clip") return c.logprob_clip;
  if (s.key == "world") return c.world;
  if (s.key == "model") return c.model;
  return s.default_value;
}

namespace {

[[noreturn]] void bad_value(const SettingSpec& s, const std::string& v, const std::string& what) {
  F1OPE_THROW(ConfigError, "eval.E1504", "setting '", s.full_key(), "': '", v, "' ", what, " (", s.doc, ")");
}

bool parse_number(const std::string& v, bool integer, double* out) {
  std::size_t used = 0;
  try {
    if (integer) {
      *out = static_cast<double>(std::stoll(v, &used));
    } else {
      *out = std::stod(v, &used);
    }
  } catch (const std::exception&) {
    return false;
  }
  return used != 0 && used == v.size() && std::isfinite(*out);
}

std::string range_text(const SettingSpec& s) {
  std::ostringstream os;
  os << "in [" << (std::isfinite(s.min) ? fmt17(s.min) : "-inf") << ", "
     << (std::isfinite(s.max) ? fmt17(s.max) : "inf") << "]";
  return os.str();
}

void check_value(const SettingSpec& s, const std::string& v) {
  switch (s.type) {
    case SettingType::kInt:
    case SettingType::kDouble: {
      double x = 0;
      if (!parse_number(v, s.type == SettingType::kInt, &x))
        bad_value(s, v, s.type == SettingType::kInt ? "is not an integer" : "is not a finite number");
      if (x < s.min || x > s.max) bad_value(s, v, "must be " + range_text(s));
      break;
    }
    case SettingType::kBool:
      if (v != "true" && v != "false") bad_value(s, v, "must be true|false");
      break;
    case SettingType::kIntList: {
      std::istringstream is(v);
      std::string item;
      int n = 0;
      while (std::getline(is, item, ',')) {
        const auto b = item.find_first_not_of(" \t"), e = item.find_last_not_of(" \t");
        item = b == std::string::npos ? "" : item.substr(b, e - b + 1);
        double x = 0;
        if (!parse_number(item, true, &x) || x < s.min || x > s.max)
          bad_value(s, v, "must be a comma-separated list of integers " + range_text(s));
        ++n;
      }
      if (n == 0) bad_value(s, v, "must not be empty");
      break;
    }
    case SettingType::kChoice:
      if (std::find(s.choices.begin(), s.choices.end(), v) == s.choices.end()) {
        std::string list;
        for (const auto& c : s.choices) list += (list.empty() ? "" : "|") + c;
        bad_value(s, v, "must be " + list + did_you_mean(v, s.choices));
      }
      break;
    case SettingType::kString:
      break;
  }
}

}  // namespace

void validate_settings(const BenchmarkConfig& cfg) {
  std::map<std::string, const SettingSpec*> known;
  const auto methods = registered_methods();
  for (const MethodInfo* m : methods)
    for (const auto& s : m->settings)
      if (s.param) known.emplace(s.key, &s);
  for (const auto& [k, v] : cfg.params) {
    const auto it = known.find(k);
    if (it == known.end()) {
      std::vector<std::string> names;
      for (const auto& [n, s] : known) names.push_back(n);
      F1OPE_THROW(ConfigError, "eval.E1503", "setting 'params.", k, "': no registered method reads it",
                  did_you_mean(k, names), " (`f1ope_cli methods` lists every setting)");
    }
    check_value(*it->second, v);
  }
}

void apply_setting(BenchmarkConfig& cfg, const std::string& kv) {
  const auto eq = kv.find('=');
  if (eq == std::string::npos || eq == 0) F1OPE_THROW(ConfigError, "eval.E1500", "--set '", kv, "': expected key=value");
  const std::string key = kv.substr(0, eq);
  bool common = false;
  for (const auto& s : common_settings()) common = common || s.key == key;
  if (common || key.rfind("params.", 0) == 0) {
    apply_override(cfg, kv);
  } else if (is_param_key(key)) {
    apply_override(cfg, "params." + kv);
  } else {
    F1OPE_THROW(ConfigError, "eval.E1503", "--set '", key, "': not a setting of any registered method",
                did_you_mean(key, known_setting_keys()), " (`f1ope_cli methods` lists every setting)");
  }
}

std::vector<std::string> known_setting_keys() {
  std::set<std::string> keys;
  for (const auto& s : common_settings()) keys.insert(s.key);
  for (const MethodInfo* m : registered_methods())
    for (const auto& s : m->settings) keys.insert(s.key);
  return {keys.begin(), keys.end()};
}

bool is_param_key(const std::string& key) {
  for (const MethodInfo* m : registered_methods())
    for (const auto& s : m->settings)
      if (s.param && s.key == key) return true;
  return false;
}

std::string nearest_name(const std::string& word, const std::vector<std::string>& candidates) {
  const std::string w = lower(word);
  std::string best;
  std::size_t best_d = std::string::npos;
  for (const auto& c : candidates) {
    const std::string t = lower(c);
    std::vector<std::size_t> row(t.size() + 1);
    for (std::size_t j = 0; j <= t.size(); ++j) row[j] = j;
    for (std::size_t i = 1; i <= w.size(); ++i) {
      std::size_t diag = row[0];
      row[0] = i;
      for (std::size_t j = 1; j <= t.size(); ++j) {
        const std::size_t up = row[j];
        row[j] = std::min({row[j] + 1, row[j - 1] + 1, diag + (w[i - 1] == t[j - 1] ? 0u : 1u)});
        diag = up;
      }
    }
    if (row[t.size()] < best_d) {
      best_d = row[t.size()];
      best = c;
    }
  }
  return best;
}

std::string did_you_mean(const std::string& word, const std::vector<std::string>& candidates) {
  const std::string n = nearest_name(word, candidates);
  return n.empty() ? std::string() : " (did you mean '" + n + "'?)";
}

namespace {

nlohmann::json needs_json(const MethodNeeds& n) {
  return {{"training_data", n.training_data},
          {"start_groups", n.start_groups},
          {"eval_starts", n.eval_starts},
          {"artifact", n.artifact},
          {"artifact_file_required", n.artifact_file_required}};
}

std::string needs_text(const MethodNeeds& n) {
  std::string s;
  auto add = [&](const std::string& x) { s += (s.empty() ? "" : ", ") + x; };
  if (n.training_data) add("training data");
  if (n.start_groups) add("start groups");
  if (n.eval_starts) add("eval starts");
  if (!n.artifact.empty()) add(n.artifact + (n.artifact_file_required ? " file" : ""));
  return s;
}

std::string cell(std::string s) {
  std::string out;
  for (char c : s) out += c == '|' ? std::string("\\|") : std::string(1, c);
  return out;
}

std::string range_cell(const SettingSpec& s) {
  if (s.type == SettingType::kChoice) {
    std::string list;
    for (const auto& c : s.choices) list += (list.empty() ? "" : " \\| ") + c;
    return list;
  }
  if (s.type == SettingType::kString || s.type == SettingType::kBool) return "";
  return range_text(s);
}

}  // namespace

std::string methods_json() {
  nlohmann::json arr = nlohmann::json::array();
  for (const MethodInfo* m : registered_methods()) {
    nlohmann::json settings = nlohmann::json::array();
    for (const auto& s : m->settings) {
      nlohmann::json j = {{"key", s.full_key()},   {"type", setting_type_name(s.type)}, {"default", s.default_value},
                          {"doc", s.doc},          {"in_cache_key", s.in_cache_key}};
      if (std::isfinite(s.min)) j["min"] = s.min;
      if (std::isfinite(s.max)) j["max"] = s.max;
      if (!s.choices.empty()) j["choices"] = s.choices;
      settings.push_back(j);
    }
    arr.push_back({{"name", m->name},
                   {"display", m->display},
                   {"aliases", m->aliases},
                   {"family", family_name(m->family)},
                   {"doc", m->doc},
                   {"seeds_setting", m->seeds_setting.empty() ? "seeds" : "params." + m->seeds_setting},
                   {"needs", needs_json(m->needs)},
                   {"settings", settings}});
  }
  return nlohmann::json{{"schema", "f1ope.methods.v1"}, {"methods", arr}}.dump(2) + "\n";
}

std::string methods_markdown() {
  std::ostringstream os;
  const auto methods = registered_methods();
  os << "| Method | Display name | Family | Needs | Seeds | Description |\n|---|---|---|---|---|---|\n";
  for (const MethodInfo* m : methods)
    os << "| `" << m->name << "` | " << m->display << " | " << family_name(m->family) << " | " << needs_text(m->needs)
       << " | `" << (m->seeds_setting.empty() ? "seeds" : "params." + m->seeds_setting) << "` | " << cell(m->doc) << " |\n";
  // Settings: one row per key, with the methods that read it.
  std::vector<std::string> order;
  std::map<std::string, std::pair<const SettingSpec*, std::vector<std::string>>> by_key;
  for (const MethodInfo* m : methods)
    for (const auto& s : m->settings) {
      auto it = by_key.find(s.full_key());
      if (it == by_key.end()) {
        order.push_back(s.full_key());
        it = by_key.emplace(s.full_key(), std::make_pair(&s, std::vector<std::string>{})).first;
      }
      it->second.second.push_back(m->name);
    }
  std::stable_sort(order.begin(), order.end(), [](const std::string& a, const std::string& b) {
    return (a.rfind("params.", 0) == 0) < (b.rfind("params.", 0) == 0);
  });
  os << "\n| Setting | Type | Default | Range | Read by | Description |\n|---|---|---|---|---|---|\n";
  for (const auto& k : order) {
    const auto& [s, users] = by_key.at(k);
    std::string who;
    if (users.size() == methods.size()) {
      who = "every method";
    } else {
      for (const auto& u : users) who += (who.empty() ? "" : ", ") + u;
    }
    os << "| `" << k << "` | " << setting_type_name(s->type) << " | `" << s->default_value << "` | " << range_cell(*s)
       << " | " << who << " | " << cell(s->doc) << (s->in_cache_key ? "" : " (not in the cache key)") << " |\n";
  }
  return os.str();
}

}  // namespace f1ope::eval
