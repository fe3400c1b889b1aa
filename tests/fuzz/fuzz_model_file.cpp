// Model and checkpoint files: decode_bundle (sizes before allocation, finite weights), then what
// the loaders do with a bundle: normalisers, networks (a forward pass), Adam state restore.
#include "f1ope/nn/adam.hpp"
#include "f1ope/nn/serialize.hpp"
#include "fuzz_util.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace f1ope;
  const std::string bytes(reinterpret_cast<const char*>(data), size);
  fuzz::expect_only_f1ope_errors([&] {
    const nn::ModelBundle b = nn::decode_bundle(bytes, "fuzz.bin");
    for (const auto& [name, net] : b.nets) {
      if (net.num_params() > 1000000) continue;  // keep execs fast; decode already bounded it
      const nn::MatrixXf x = nn::MatrixXf::Ones(net.input_dim(), 2);
      nn::MlpWorkspace ws;
      (void)nn::forward(net, x, ws);
      if (b.has_attribute("adam.t")) {  // an FQE checkpoint: restore the optimiser state
        nn::AdamState st(net);
        st.restore(b.vector("adam.m"), b.vector("adam.v"), 0);
      }
    }
    for (const auto& [name, v] : b.vectors)
      if (name.size() > 5 && name.compare(name.size() - 5, 5, ".mean") == 0)
        (void)b.normalizer(name.substr(0, name.size() - 5));
    (void)nn::encode_bundle(b);  // round trip of what was accepted
  });
  return 0;
}
