// `f1ope_cli policies`: the policy-family registry (agents/policy_family.hpp) as a Markdown table:
// every family with its dataset label and its docs (name format, YAML keys, parameter ranges).
#include <iostream>

#include "command_registry.hpp"
#include "f1ope/agents/policy_family.hpp"

namespace {

F1OPE_REGISTER_COMMANDS(49, [](CLI::App& root) {
  auto* c = root.add_subcommand("policies", "List every registered policy family (name format, YAML spec keys)");
  c->callback([] { std::cout << f1ope::agents::policy_families_markdown(); });
});

}  // namespace
