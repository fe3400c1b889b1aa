// Checks every f1ope_cli command gets without a line of its own (installed by main() over the
// whole command tree, so a new command is covered as soon as it registers):
//  - strict numbers: integer options accept only decimal digits with an optional sign, never
//    wrap around (`--seed -1` and `--seed 18446744073709551616` are errors, not 2^64 - 1) and
//    lie in the documented range of their flag (number_limits(): `--episodes 0`, negative `--jobs`
//    or `--car-instance` are errors); floating-point options must be finite;
//  - the output path guard (f1ope::check_outputs): before the command's callback runs, every
//    output flag (output_flags()) is checked against every other path given on the command line
//    (an output equal to an input, a directory, FIFO, device or socket is refused), so nothing is
//    created or computed for a command that would fail on its outputs.
// Errors: a number is a command-line usage error (cli.E1612, exit 2, naming the flag), an output
// an IoError io.E14xx (exit 3). Flags whose range the library checks with its own id (--ensemble,
// --beams, --start) are only checked for strict, finite numbers here; the method settings
// (--gamma, --bootstrap, --steps, ..., --set KEY=VALUE) are text that the registry parses and
// range-checks (eval.E111, eval.E1504).
#pragma once

#include <CLI/CLI.hpp>
#include <cerrno>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <limits>
#include <sstream>
#include <string>
#include <vector>

#include "f1ope/core/atomic_file.hpp"

namespace f1ope::cli {

/// Inclusive range of an integer flag; `command` empty = every command with that flag.
struct NumberLimit {
  const char* command;
  const char* flag;
  long double lo, hi;
};

/// Documented limits of the numeric flags (docs/reliability.md, "Input limits"). The first entry whose
/// command matches (or is empty) applies.
inline const std::vector<NumberLimit>& number_limits() {
  static const std::vector<NumberLimit> k = {
      {"benchmark", "--jobs", 1, 1024},
      {"", "--jobs", 0, 1024},
      {"", "--threads", 0, 1024},
      {"", "--episodes", 1, 1000000},
      {"", "--car-instance", 0, 1000000},
      {"", "--start-points", 0, 1000},
      {"", "--min-trajectories", 0, 1000000},
      {"", "--width", 0.1L, 500},
      {"", "--height", 0.1L, 500},
      {"", "--resolution", 0.005L, 1},
      {"", "--max-range", 0.01L, 1000},
      {"", "--noise-std", 0, 10},
  };
  return k;
}

/// Flags that name outputs. An output whose description starts with "output directory" is a
/// folder of outputs (benchmark, dataset build), every other one a file.
inline const std::vector<std::string>& output_flags() {
  static const std::vector<std::string> k = {"--out", "--csv", "--png", "--render", "--diagnostics",
                                             "--dump-weights", "--plan"};
  return k;
}

namespace detail {

inline std::string command_path(const CLI::App* app) {
  std::string p;
  for (const CLI::App* a = app; a && a->get_parent(); a = a->get_parent())
    p = a->get_name() + (p.empty() ? "" : " " + p);
  return p;
}

inline const NumberLimit* limit_for(const std::string& command, const std::string& flag) {
  for (const NumberLimit& l : number_limits())
    if (flag == l.flag && (l.command[0] == '\0' || command == l.command)) return &l;
  return nullptr;
}

inline std::string range_text(const NumberLimit* l, long double lo, long double hi) {
  auto fmt = [](long double v) {
    if (v == std::floor(v) && std::fabs(v) < 1e18L) return std::to_string(static_cast<long long>(v));
    if (v == static_cast<long double>(UINT64_MAX)) return std::to_string(UINT64_MAX);
    std::ostringstream os;
    os << static_cast<double>(v);
    return os.str();
  };
  (void)l;
  return "in [" + fmt(lo) + ", " + fmt(hi) + "]";
}

/// Strict decimal integer in [lo, hi]; rewrites "+0010" as "10" (CLI11 would read "010" as octal).
inline CLI::Validator strict_integer(bool is_unsigned, const NumberLimit* l) {
  return CLI::Validator(
      [=](std::string& s) -> std::string {
        std::size_t i = 0;
        bool neg = false;
        if (i < s.size() && (s[i] == '+' || s[i] == '-')) neg = s[i++] == '-';
        if (i == s.size() || s.find_first_not_of("0123456789", i) != std::string::npos)
          return "'" + s + "' is not a decimal integer";
        std::string digits = s.substr(i);
        digits.erase(0, std::min(digits.find_first_not_of('0'), digits.size() - 1));
        const long double lo = l ? l->lo : (is_unsigned ? 0.0L : static_cast<long double>(INT64_MIN));
        const long double hi = l ? l->hi : (is_unsigned ? static_cast<long double>(UINT64_MAX)
                                                        : static_cast<long double>(INT64_MAX));
        if (neg && digits != "0" && is_unsigned) return "'" + s + "' must not be negative";
        errno = 0;
        const unsigned long long mag = std::strtoull(digits.c_str(), nullptr, 10);
        if (errno == ERANGE) return "'" + s + "' is out of range (must be " + range_text(l, lo, hi) + ")";
        const long double v = neg ? -static_cast<long double>(mag) : static_cast<long double>(mag);
        if (v < lo || v > hi) return s + " must be " + range_text(l, lo, hi);
        s = (neg && digits != "0" ? "-" : "") + digits;
        return {};
      },
      "", "strict-integer");
}

/// Finite floating-point value, in the flag's range when it has one.
inline CLI::Validator finite_number(const NumberLimit* l) {
  return CLI::Validator(
      [=](std::string& s) -> std::string {
        const char* b = s.c_str();
        char* e = nullptr;
        errno = 0;
        const double v = std::strtod(b, &e);
        if (e == b || *e != '\0') return "'" + s + "' is not a number";
        if (!std::isfinite(v) || errno == ERANGE) return "'" + s + "' must be a finite number";
        if (l && (v < l->lo || v > l->hi)) return s + " must be " + range_text(l, l->lo, l->hi);
        return {};
      },
      "", "finite-number");
}

inline std::vector<std::string> option_values(const CLI::Option* o) {
  if (o->count() > 0) return o->results();
  const std::string d = o->get_default_str();
  return d.empty() ? std::vector<std::string>{} : std::vector<std::string>{d};
}

inline bool is_output_flag(const CLI::Option* o) {
  for (const std::string& f : output_flags())
    if (o->check_lname(f.substr(2))) return true;
  return false;
}

/// The guard: outputs of this command vs every other path-like value on its command line.
inline void guard_outputs(const CLI::App* app) {
  std::vector<f1ope::OutputPath> outs;
  std::vector<std::filesystem::path> ins;
  for (const CLI::Option* o : app->get_options()) {
    if (o->get_type_size() == 0) continue;  // flags
    if (is_output_flag(o)) {
      const bool dir = o->get_description().rfind("output directory", 0) == 0;
      for (const std::string& v : option_values(o))
        outs.push_back({v, dir ? f1ope::OutputPath::Kind::kDirectory : f1ope::OutputPath::Kind::kFile,
                        o->get_name()});
    } else {
      for (const std::string& v : option_values(o)) ins.emplace_back(v);
    }
  }
  f1ope::check_outputs(outs, ins);
}

}  // namespace detail

/// Installs the number checks and the output guard on every command under `root` (see top).
inline void install_common_checks(CLI::App& root) {
  for (CLI::App* sub : root.get_subcommands([](CLI::App*) { return true; })) {
    const std::string cmd = detail::command_path(sub);
    for (CLI::Option* o : sub->get_options()) {
      if (o->get_type_size() == 0) continue;
      const std::string type = o->get_type_name();
      const std::string flag = o->get_name();
      const NumberLimit* l = detail::limit_for(cmd, flag);
      if (type == "INT" || type == "UINT")
        o->transform(detail::strict_integer(type == "UINT", l));
      else if (type == "FLOAT")
        o->check(detail::finite_number(l));
    }
    if (sub->get_subcommands([](CLI::App*) { return true; }).empty())
      sub->parse_complete_callback([sub] { detail::guard_outputs(sub); });
    install_common_checks(*sub);
  }
}

}  // namespace f1ope::cli
