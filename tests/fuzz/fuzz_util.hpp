// Shared by the libFuzzer harnesses (tests/fuzz/README.md): a per-process scratch directory and
// the rule every harness enforces: bad input may only end in an f1ope::Error (an error with an
// id); any other exception, a crash, a leak or undefined behaviour is a finding.
#pragma once

#include <unistd.h>

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>

#include "f1ope/core/error.hpp"

namespace f1ope::fuzz {

inline const std::filesystem::path& scratch_dir() {
  static const std::filesystem::path d = [] {
    const char* tmp = std::getenv("TMPDIR");
    std::filesystem::path p = std::filesystem::path(tmp ? tmp : "/tmp") / ("f1ope_fuzz_" + std::to_string(::getpid()));
    std::filesystem::create_directories(p);
    return p;
  }();
  return d;
}

inline std::filesystem::path write_scratch(const std::string& name, const std::string& bytes) {
  const std::filesystem::path p = scratch_dir() / name;
  std::ofstream(p, std::ios::binary | std::ios::trunc).write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  return p;
}

/// Runs `f`; f1ope errors are the expected outcome of bad input; anything else aborts (a finding).
template <typename F>
void expect_only_f1ope_errors(F&& f) {
  try {
    f();
  } catch (const f1ope::Error&) {
  } catch (const std::exception& e) {
    std::fprintf(stderr, "non-f1ope exception escaped: %s\n", e.what());
    std::abort();
  }
}

/// Splits the input at the first `sep` bytes: {before, after} (after empty if absent).
inline std::pair<std::string, std::string> split_at(const std::string& s, char sep) {
  const std::size_t k = s.find(sep);
  if (k == std::string::npos) return {s, {}};
  return {s.substr(0, k), s.substr(k + 1)};
}

}  // namespace f1ope::fuzz
