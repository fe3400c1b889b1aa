// Agent spec YAML and thesis agent name strings (parse_agent_spec_yaml, parse_agent_name).
#include "f1ope/agents/agent_spec.hpp"
#include "fuzz_util.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace f1ope;
  const std::string text(reinterpret_cast<const char*>(data), size);
  fuzz::expect_only_f1ope_errors([&] {
    const agents::AgentSpec s = agents::parse_agent_spec_yaml(text, "fuzz.yaml");
    (void)agents::agent_name(s);
  });
  fuzz::expect_only_f1ope_errors([&] { (void)agents::parse_agent_name(text); });
  return 0;
}
