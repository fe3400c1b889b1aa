// Errors at the library's edges (files, configs, shapes). Every message carries a stable id,
// "[f1ope.<module>.E<nnn>] <what> <file/field>: <problem>", so users and tests can match it.
// Algorithmic outcomes (a crash in a rollout, a degenerate weight set) are returned as data,
// never thrown; hot loops use F1OPE_ASSERT only.
#pragma once

#include <cassert>
#include <sstream>
#include <stdexcept>
#include <string>

namespace f1ope {

/// Base of every exception f1ope throws.
class Error : public std::runtime_error {
 public:
  explicit Error(const std::string& msg) : std::runtime_error(msg) {}
};
/// A file is missing, unreadable, corrupt or of a foreign format.
class IoError : public Error {
 public:
  using Error::Error;
};
/// A configuration value (YAML key, CLI flag, parameter) is missing or invalid.
class ConfigError : public Error {
 public:
  using Error::Error;
};
/// An array argument of a public batch API has the wrong shape.
class ShapeError : public Error {
 public:
  using Error::Error;
};
/// An algorithm cannot produce a result (e.g. no behaviour trajectories near a start).
class EstimationError : public Error {
 public:
  using Error::Error;
};

namespace detail {
template <typename... Args>
std::string concat(const Args&... args) {
  std::ostringstream os;
  (os << ... << args);
  return os.str();
}
}  // namespace detail

/// Builds "[f1ope.<id>] <message parts...>".
template <typename... Args>
std::string error_message(const char* id, const Args&... args) {
  return detail::concat("[f1ope.", id, "] ", args...);
}

}  // namespace f1ope

/// Throws ErrorType with a formatted message: F1OPE_THROW(IoError, "map.E101", "cannot open ", path).
#define F1OPE_THROW(ErrorType, id, ...) throw ::f1ope::ErrorType(::f1ope::error_message(id, __VA_ARGS__))

/// Checks a public-API argument shape; prints expected vs got.
#define F1OPE_CHECK_SIZE(what, got, expected)                                                  \
  do {                                                                                        \
    if (static_cast<long long>(got) != static_cast<long long>(expected))                      \
      F1OPE_THROW(ShapeError, "shape.E001", what, ": expected ", (expected), ", got ", (got)); \
  } while (0)

/// Inner-loop invariant, compiled out in release builds.
#define F1OPE_ASSERT(cond) assert(cond)
