// Internal (not installed): strict YAML loading shared by the map, world, agent and profile
// readers. yaml-cpp keeps every entry of a mapping but node[key] returns the first one, so a
// repeated key would silently lose a value; load_yaml_strict() walks the whole document and
// refuses it. Header-only so that only the modules linking yaml-cpp include it.
#pragma once

#include <yaml-cpp/yaml.h>

#include <cmath>
#include <set>
#include <string>

#include "f1ope/core/error.hpp"

namespace f1ope::detail {

/// The text of a mapping key: its scalar, or "<complex key>" for a key that is itself a mapping or
/// a sequence (`? {a: 1}: v`), which `as<std::string>()` would reject with a bare yaml-cpp exception.
inline std::string yaml_key_text(const YAML::Node& key) { return key.IsScalar() ? key.Scalar() : "<complex key>"; }

/// Throws ConfigError `id` "<source>: duplicate key '<path>' (line N)" for a repeated key in any
/// mapping of `node` (recursively).
inline void check_unique_keys(const YAML::Node& node, const std::string& source, const char* id,
                              const std::string& path = "") {
  if (node.IsMap()) {
    std::set<std::string> seen;
    for (const auto& kv : node) {
      const std::string k = yaml_key_text(kv.first);
      const std::string p = path.empty() ? k : path + "." + k;
      if (!seen.insert(k).second)
        F1OPE_THROW(ConfigError, id, source, ": duplicate key '", p, "' (line ", kv.first.Mark().line + 1,
                    "); each key may appear once");
      check_unique_keys(kv.second, source, id, p);
    }
  } else if (node.IsSequence()) {
    std::size_t i = 0;
    for (const auto& item : node) check_unique_keys(item, source, id, path + "[" + std::to_string(i++) + "]");
  }
}

/// YAML::Load with syntax errors translated (ConfigError `id`, naming the source and the line)
/// and duplicate keys refused (check_unique_keys).
inline YAML::Node load_yaml_strict(const std::string& text, const std::string& source, const char* id) {
  YAML::Node root;
  try {
    root = YAML::Load(text);
  } catch (const YAML::Exception& e) {
    F1OPE_THROW(ConfigError, id, source, ": YAML syntax error: ", e.what());
  }
  check_unique_keys(root, source, id);
  return root;
}

}  // namespace f1ope::detail
