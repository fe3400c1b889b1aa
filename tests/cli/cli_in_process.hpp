// Runs f1ope_cli's subcommands in this process, as main() does (for tests that register a
// method or a policy family the executable does not know; such tests link f1ope_cli_commands,
// see tests/CMakeLists.txt).
#pragma once

#include <gtest/gtest.h>

#include <algorithm>
#include <string>
#include <vector>

#include "command_registry.hpp"
#include "f1ope/core/error.hpp"

namespace f1ope::test {

struct CliRun {
  int code = 0;
  std::string out, err;
};

inline CliRun run_cli_in_process(const std::vector<std::string>& args) {
  CLI::App app{"f1ope_cli"};
  app.require_subcommand(1);
  auto reg = cli::command_registry();
  std::stable_sort(reg.begin(), reg.end(), [](const auto& a, const auto& b) { return a.first < b.first; });
  for (auto& [order, setup] : reg) setup(app);
  std::vector<std::string> all = {"f1ope_cli"};
  all.insert(all.end(), args.begin(), args.end());
  std::vector<char*> argv;
  for (auto& a : all) argv.push_back(a.data());
  CliRun r;
  testing::internal::CaptureStdout();
  try {
    app.parse(static_cast<int>(argv.size()), argv.data());
  } catch (const CLI::ParseError& e) {
    r.code = e.get_exit_code() == 0 ? 0 : 1;
    r.err = e.what();
  } catch (const Error& e) {
    r.code = 2;
    r.err = e.what();
  }
  r.out = testing::internal::GetCapturedStdout();
  return r;
}

}  // namespace f1ope::test
