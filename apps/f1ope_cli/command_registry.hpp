// Subcommand registry of f1ope_cli. Each apps/f1ope_cli/cmd_<group>.cpp registers its
// subcommands with a static F1OPE_REGISTER_COMMANDS(order, fn) where fn(CLI::App& root) adds
// subcommands via root.add_subcommand(...)->callback(...). Callbacks throw f1ope::Error on bad
// input; main() prints the message to stderr and exits non-zero.
#pragma once

#include <CLI/CLI.hpp>
#include <functional>
#include <utility>
#include <vector>

namespace f1ope::cli {

using CommandSetup = std::function<void(CLI::App&)>;

inline std::vector<std::pair<int, CommandSetup>>& command_registry() {
  static std::vector<std::pair<int, CommandSetup>> registry;
  return registry;
}

struct CommandRegistrar {
  CommandRegistrar(int order, CommandSetup setup) { command_registry().emplace_back(order, std::move(setup)); }
};

}  // namespace f1ope::cli

#define F1OPE_CLI_CONCAT2(a, b) a##b
#define F1OPE_CLI_CONCAT(a, b) F1OPE_CLI_CONCAT2(a, b)
/// Registers fn (void(CLI::App&)) at a position in --help (lower first).
#define F1OPE_REGISTER_COMMANDS(order, fn) \
  static ::f1ope::cli::CommandRegistrar F1OPE_CLI_CONCAT(f1ope_cli_registrar_, __LINE__)(order, fn)
