// World YAML reader (parse_world_config, with its limits and finiteness checks).
#include "f1ope/sim/world_config.hpp"
#include "fuzz_util.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace f1ope;
  const std::string text(reinterpret_cast<const char*>(data), size);
  fuzz::expect_only_f1ope_errors([&] {
    const sim::WorldConfig c = sim::parse_world_config(text, "fuzz.yaml");
    (void)sim::make_car_instance(c);
  });
  return 0;
}
