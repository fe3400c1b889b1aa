// Helpers shared by the f1ope_cli subcommand files.
#pragma once

#include <CLI/CLI.hpp>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <string>
#include <vector>

#include "f1ope/core/error.hpp"
#include "f1ope/core/frames.hpp"

namespace f1ope::cli {

/// The `map` subcommand group: returns the existing one or creates it. Used by every file that
/// adds `map <sub>` commands (cmd_map.cpp, cmd_map_scan.cpp), so registration order does not
/// matter. (CLI11 2.1 has no get_subcommand_no_throw; get_subcommand(name) throws.)
inline CLI::App* map_group(CLI::App& root) {
  auto found = root.get_subcommands([](CLI::App* a) { return a->get_name() == "map"; });
  if (!found.empty()) return found.front();
  CLI::App* g = root.add_subcommand("map", "Maps, tracks, racelines and lidar scans");
  g->require_subcommand(1);
  return g;
}

/// Parses a comma-separated list of doubles ("1.5,-2,0.3"); `what` names the flag in errors.
/// Throws ConfigError cli.E001 on an empty item, a non-number or a wrong count (expected > 0),
/// cli.E1412 on NaN or an infinity.
inline std::vector<double> parse_doubles(const std::string& text, const std::string& what,
                                         int expected = 0) {
  std::vector<double> v;
  std::size_t start = 0;
  while (true) {
    const std::size_t end = text.find(',', start);
    const std::string item = text.substr(start, end == std::string::npos ? std::string::npos : end - start);
    const char* b = item.c_str();
    char* e = nullptr;
    errno = 0;
    const double d = std::strtod(b, &e);
    while (e && (*e == ' ' || *e == '\t')) ++e;
    if (item.empty() || e == b || *e != '\0' || errno == ERANGE)
      F1OPE_THROW(ConfigError, "cli.E001", what, ": '", text, "' is not a comma-separated list of numbers");
    if (!std::isfinite(d))
      F1OPE_THROW(ConfigError, "cli.E1412", what, ": '", item, "' in '", text, "' is not a finite number");
    v.push_back(d);
    if (end == std::string::npos) break;
    start = end + 1;
  }
  if (expected > 0 && static_cast<int>(v.size()) != expected)
    F1OPE_THROW(ConfigError, "cli.E001", what, ": expected ", expected, " comma-separated numbers, got ",
                v.size(), " in '", text, "'");
  return v;
}

/// Parses "x,y,theta" (metres, metres, radians) into a Pose2.
inline Pose2 parse_pose(const std::string& text, const std::string& what = "--pose") {
  const auto v = parse_doubles(text, what, 3);
  return Pose2{v[0], v[1], v[2]};
}

}  // namespace f1ope::cli
