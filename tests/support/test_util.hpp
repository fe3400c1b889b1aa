// Shared test helpers: data paths, the lab map in ../shared, whole-message exception checks,
// and running f1ope_cli.
#pragma once

#include <gtest/gtest.h>

#include <filesystem>
#include <string>

namespace f1ope::test {

/// Path under tests/data/.
std::filesystem::path test_data_path(const std::string& rel);
/// Path under the repository root.
std::filesystem::path source_path(const std::string& rel);
/// Path under ../shared (env F1OPE_SHARED_DIR overrides); empty if it does not exist.
std::filesystem::path shared_path(const std::string& rel);
/// A fresh empty temporary directory (removed by the OS / test harness, not by us).
std::filesystem::path temp_dir(const std::string& tag);

struct CliResult {
  int exit_code = 0;
  std::string out;  ///< stdout
  std::string err;  ///< stderr
};
/// Runs f1ope_cli with the given argument string (shell-quoted by the caller).
CliResult run_cli(const std::string& args);

}  // namespace f1ope::test

/// Skips the test with a message when the lab map in ../shared is absent; sets `var` to its path.
#define F1OPE_REQUIRE_SHARED(var, rel)                                                   \
  const std::filesystem::path var = ::f1ope::test::shared_path(rel);                     \
  if (var.empty()) {                                                                     \
    GTEST_SKIP() << "../shared/" << rel << " is absent: skipping (lab data)";            \
  }                                                                                      \
  static_assert(true, "")

/// Expects `stmt` to throw ExType whose what() contains `substr`.
#define EXPECT_THROW_MSG(stmt, ExType, substr)                                              \
  do {                                                                                      \
    try {                                                                                   \
      stmt;                                                                                 \
      ADD_FAILURE() << "expected " #ExType " containing \"" << (substr) << "\", none thrown"; \
    } catch (const ExType& e__) {                                                           \
      EXPECT_NE(std::string(e__.what()).find(substr), std::string::npos)                    \
          << "message: " << e__.what() << "\nexpected to contain: " << (substr);           \
    }                                                                                       \
  } while (0)
