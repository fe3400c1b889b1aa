// fuzz_seed_writer DIR: writes the binary seed inputs of the fuzz harnesses (called by
// tests/scripts/make_fuzz_corpus.sh): DIR/model_file/{mlp,checkpoint}.bin,
// DIR/job_cache/entry.json, DIR/dataset_h5/train.h5.
#include <cstdio>
#include <filesystem>

#include "data/synthetic_dataset.hpp"
#include "f1ope/core/atomic_file.hpp"
#include "f1ope/data/hdf5_io.hpp"
#include "f1ope/eval/job_cache.hpp"
#include "f1ope/nn/serialize.hpp"

int main(int argc, char** argv) {
  using namespace f1ope;
  namespace fs = std::filesystem;
  if (argc != 2) {
    std::fprintf(stderr, "usage: fuzz_seed_writer DIR\n");
    return 2;
  }
  const fs::path dir = argv[1];
  nn::Mlp net(nn::MlpShape{4, {8}, 2});
  for (Eigen::Index i = 0; i < net.num_params(); ++i) net.mutable_params()(i) = 0.01f * static_cast<float>(i % 17);
  nn::save_mlp(dir / "model_file" / "mlp.bin", net, nn::Normalizer::identity(4), nn::Normalizer::identity(2));
  nn::ModelBundle ck;
  ck.kind = "fqe-checkpoint";
  ck.set_attribute("format", "2");
  ck.set_attribute("step", "10");
  ck.set_attribute("adam.t", "10");
  ck.set_vector("adam.m", nn::VectorXf::Constant(net.num_params(), 0.001f));
  ck.set_vector("adam.v", nn::VectorXf::Constant(net.num_params(), 0.0001f));
  ck.add_net("q", net);
  ck.add_net("q_target", net);
  nn::save_bundle(dir / "model_file" / "checkpoint.bin", ck);

  eval::EstimatesFile f;
  f.method = "tpdwis";
  f.variant = "equations";
  f.reward = "progress";
  f.bootstrap_resamples = 10;
  f.bootstrap_seed = 1;
  f.bootstrap_level = 0.95;
  for (const char* name : {"ftg_1.0", "pp_0.4_0.3"}) {
    eval::AgentEstimateEntry a;
    a.agent = name;
    a.mean = 12.5;
    a.std = 0.25;
    a.ci_low = 12.0;
    a.ci_high = 13.0;
    a.n_starts = 50;
    f.agents.push_back(a);
  }
  write_file_atomically(dir / "job_cache" / "entry.json", eval::encode_job_entry("0123456789abcdef", f));
  fs::create_directories(dir / "dataset_h5");
  data::write_dataset(dir / "dataset_h5" / "train.h5", test::small_dataset());
  std::printf("wrote seeds under %s\n", dir.c_str());
  return 0;
}
