// Settings flags shared by the registry's front ends (`estimate`, `train-dynamics`, `train-fqe`):
// the common settings of the method registry as flags (generated from eval::common_settings():
// --gamma, --variant, --radius, --min-group, ...), `--set KEY=VALUE` for any setting with the keys
// of a profile (`fqe_steps` or `params.fqe_steps`; top-level keys as they are), and `--profile`
// to start from a benchmark profile's settings. Order: profile, flags, --set.
#pragma once

#include <CLI/CLI.hpp>
#include <filesystem>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "f1ope/core/data_dir.hpp"
#include "f1ope/core/error.hpp"
#include "f1ope/eval/benchmark.hpp"
#include "f1ope/eval/registry.hpp"

namespace f1ope::cli {

/// A profile name resolves to profiles/<name>.yaml under the working directory, then under the
/// data directories (f1ope::data_dirs(): $F1OPE_DATA_DIR, <bin>/../share/f1ope, the build tree); a
/// path is taken as is. ConfigError cli.E701 otherwise.
inline std::filesystem::path resolve_profile(const std::string& name) {
  namespace fs = std::filesystem;
  if (fs::is_regular_file(name)) return name;
  const fs::path p = resolve_data_path(fs::path("profiles") / (name + ".yaml"));
  if (fs::is_regular_file(p)) return p;
  F1OPE_THROW(ConfigError, "cli.E701", "--profile '", name, "': neither a file nor profiles/", name,
              ".yaml under the working directory or a data directory (F1OPE_DATA_DIR, <bin>/../share/f1ope)");
}

struct SettingFlags {
  std::string profile;
  std::vector<std::string> sets;
  std::shared_ptr<std::map<std::string, std::string>> flags = std::make_shared<std::map<std::string, std::string>>();

  /// Adds --profile, the common-setting flags (when `common`) and --set.
  void add_to(CLI::App* c, bool common) {
    c->add_option("--profile", profile, "start from the settings of a benchmark profile (name or YAML path)");
    if (common)
      for (const auto& s : eval::common_settings()) {
        std::string flag = "--" + s.key;
        for (char& ch : flag)
          if (ch == '_') ch = '-';
        auto f = flags;
        const std::string key = s.key;
        c->add_option_function<std::string>(
            flag, [f, key](const std::string& v) { (*f)[key] = v; },
            s.doc + " (default " + (s.default_value.empty() ? "\"\"" : s.default_value) + ")");
      }
    c->add_option("--set", sets,
                  "setting KEY=VALUE (repeatable; the keys of a profile, e.g. fqe_steps=2000; `f1ope_cli methods`)");
  }

  /// Profile, then the flags given, then --set.
  void apply(eval::BenchmarkConfig& cfg) const {
    if (!profile.empty()) cfg = eval::load_profile(resolve_profile(profile));
    for (const auto& [k, v] : *flags) eval::apply_override(cfg, k + "=" + v);
    for (const auto& kv : sets) eval::apply_setting(cfg, kv);
  }
};

}  // namespace f1ope::cli
