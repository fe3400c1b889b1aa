// f1ope_cli: off-policy evaluation of F1TENTH driving policies. Thin layer over the library.
#include <yaml-cpp/exceptions.h>

#include <algorithm>
#include <filesystem>
#include <iostream>
#include <new>
#include <nlohmann/json.hpp>

#include "cli_checks.hpp"
#include "command_registry.hpp"
#include "f1ope/core/error.hpp"
#include "f1ope/core/stop_request.hpp"
#include "f1ope/core/version.hpp"

namespace {

int fail(int code, const std::string& msg) {
  std::cerr << "f1ope_cli: error: " << msg << "\n";
  return code;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"f1ope_cli " + std::string(f1ope::version()) +
               " - off-policy evaluation benchmark for F1TENTH racing policies"};
  app.set_version_flag("--version", std::string(f1ope::version()));
  app.require_subcommand(1);
  auto& reg = f1ope::cli::command_registry();
  std::stable_sort(reg.begin(), reg.end(), [](const auto& a, const auto& b) { return a.first < b.first; });
  for (auto& [order, setup] : reg) setup(app);
  f1ope::cli::install_common_checks(app);
  // The library translates third-party exceptions into f1ope errors naming the file and field;
  // the typed handlers below are the last line, so that no bad input ends as "internal error".
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    // --help / --version: CLI11 prints them and reports success. Any other parse error is a usage
    // error: exit code 2 like every configuration error (CLI11's own codes 101-127 stay inside).
    if (e.get_exit_code() == static_cast<int>(CLI::ExitCodes::Success)) return app.exit(e);
    std::cerr << "f1ope_cli: error: " << f1ope::error_message("cli.E1612", "usage: ", e.what())
              << "\nRun with --help for more information.\n";
    return 2;
  } catch (const f1ope::Interrupted& e) {
    // Stopped on request after a checkpoint (SIGTERM of a pre-empted cluster job): rerun to resume.
    std::cerr << "f1ope_cli: interrupted: " << e.what() << "\n";
    return 75;
  } catch (const f1ope::ConfigError& e) {
    return fail(2, e.what());
  } catch (const f1ope::IoError& e) {
    return fail(3, e.what());
  } catch (const f1ope::Error& e) {
    return fail(4, e.what());
  } catch (const std::filesystem::filesystem_error& e) {
    return fail(3, f1ope::error_message("cli.E1408", "file system: ", e.what()));
  } catch (const YAML::Exception& e) {
    return fail(2, f1ope::error_message("cli.E1409", "YAML input: ", e.what()));
  } catch (const nlohmann::json::exception& e) {
    return fail(3, f1ope::error_message("cli.E1410", "JSON input: ", e.what()));
  } catch (const std::bad_alloc&) {
    return fail(3, f1ope::error_message("cli.E1411", "out of memory: an input asks for more memory than this "
                                                      "machine has (check the sizes in the input files and flags)"));
  } catch (const std::exception& e) {
    std::cerr << "f1ope_cli: internal error: " << e.what() << "\n";
    return 5;
  }
  return 0;
}
