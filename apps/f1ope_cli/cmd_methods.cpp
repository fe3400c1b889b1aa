// `f1ope_cli methods [--json | --markdown]`: the method registry (eval/registry.hpp) as a table:
// every method with its family, what it needs, and every setting it reads with type, default,
// range and doc. docs/methods.md is the --markdown output (a test checks it).
#include <iomanip>
#include <iostream>
#include <memory>

#include "command_registry.hpp"
#include "f1ope/eval/registry.hpp"

namespace {

using namespace f1ope;

void print_methods(bool json, bool markdown) {
  if (json) {
    std::cout << eval::methods_json();
    return;
  }
  if (markdown) {
    std::cout << eval::methods_markdown();
    return;
  }
  for (const eval::MethodInfo* m : eval::registered_methods()) {
    std::cout << std::left << std::setw(12) << m->name << " " << std::setw(12) << m->display << " " << std::setw(12)
              << eval::family_name(m->family) << " " << m->doc << "\n";
    for (const auto& s : m->settings)
      std::cout << "    " << std::setw(28) << s.full_key() << " " << std::setw(8) << eval::setting_type_name(s.type)
                << " " << std::setw(18) << (s.default_value.empty() ? "\"\"" : s.default_value) << " " << s.doc << "\n";
  }
}

F1OPE_REGISTER_COMMANDS(48, [](CLI::App& root) {
  auto json = std::make_shared<bool>(false);
  auto markdown = std::make_shared<bool>(false);
  auto* c = root.add_subcommand("methods", "List every registered OPE method with its family, settings and defaults");
  c->add_flag("--json", *json, "machine-readable (schema f1ope.methods.v1)");
  c->add_flag("--markdown", *markdown, "the Markdown table of docs/methods.md");
  c->callback([json, markdown] { print_methods(*json, *markdown); });
});

}  // namespace
