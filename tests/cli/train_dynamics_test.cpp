// f1ope_cli train-dynamics: trains, saves a loadable model deterministically, rejects bad input.
#include <gtest/gtest.h>

#include "data/synthetic_dataset.hpp"
#include "f1ope/core/atomic_file.hpp"
#include "f1ope/data/hdf5_io.hpp"
#include "f1ope/ope/mb/dynamics_model.hpp"
#include "f1ope/ope/mb/transitions.hpp"
#include "support/test_util.hpp"

using namespace f1ope;
namespace fs = std::filesystem;

namespace {
fs::path train_file() {
  static const fs::path p = [] {
    const fs::path dir = test::temp_dir("cli_train_dynamics");
    Rng rng(3);
    std::vector<data::EpisodeLog> eps;
    for (int i = 0; i < 4; ++i)
      eps.push_back(test::random_episode(rng, 20 + i, "pure_pursuit2_0.6_1.0_raceline2_0.3_0.5",
                                         data::EpisodeEnd::kTruncated, i));
    const data::Dataset ds = data::Dataset::from_episodes(eps, test::small_agents());
    data::write_dataset(dir / "train.h5", ds);
    return dir / "train.h5";
  }();
  return p;
}
// Common flags; `seed` and `hidden` are separate so a test can vary them (CLI11 rejects repeats).
std::string base(const fs::path& out, const std::string& model = "dm-ll", const std::string& seed = "9",
                 const std::string& hidden = "16,16") {
  return "train-dynamics --model " + model + " --data " + train_file().string() + " --out " + out.string() +
         " --steps 15 --batch 16 --hidden " + hidden + " --seed " + seed + " --quiet";
}
}  // namespace

TEST(CliTrainDynamics, TrainsAndSavesALoadableModelDeterministically) {
  const fs::path dir = test::temp_dir("cli_train_dynamics_out");
  const auto r = test::run_cli(base(dir / "a.bin") + " --ensemble 2");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  // 4 trajectories of 20..23 rows -> 86 - 4 = 82 transitions.
  EXPECT_NE(r.out.find("on 82 transitions of 4 trajectories"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("final loss"), std::string::npos) << r.out;
  const ope::mb::DynamicsModel m = ope::mb::DynamicsModel::load(dir / "a.bin");
  EXPECT_EQ(m.type(), ope::mb::ModelType::kDmLl);
  EXPECT_EQ(m.ensemble_size(), 2);
  // Same seed, other thread count -> byte-identical file; another seed -> a different model.
  ASSERT_EQ(test::run_cli(base(dir / "b.bin") + " --ensemble 2 --threads 1").exit_code, 0);
  EXPECT_EQ(read_file(dir / "a.bin"), read_file(dir / "b.bin"));
  ASSERT_EQ(test::run_cli(base(dir / "c.bin", "dm-ll", "10") + " --ensemble 2").exit_code, 0);
  EXPECT_NE(read_file(dir / "a.bin"), read_file(dir / "c.bin"));
  // The progress bar shows the loss.
  const auto v = test::run_cli("train-dynamics --model nm-mse --data " + train_file().string() + " --out " +
                               (dir / "d.bin").string() + " --steps 5 --batch 8 --hidden 8");
  ASSERT_EQ(v.exit_code, 0) << v.err;
  EXPECT_NE(v.err.find("loss "), std::string::npos) << v.err;
}

TEST(CliTrainDynamics, BadInput) {
  const fs::path dir = test::temp_dir("cli_train_dynamics_bad");
  auto r = test::run_cli(base(dir / "x.bin", "gp"));
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("ope.E101"), std::string::npos) << r.err;
  r = test::run_cli(base(dir / "x.bin") + " --ensemble 0");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("DynamicsTrainOptions::ensemble"), std::string::npos) << r.err;
  r = test::run_cli(base(dir / "x.bin", "dm-ll", "9", "16,abc"));
  EXPECT_EQ(r.exit_code, 2);
  r = test::run_cli(base(dir / "x.bin", "dm-ll", "9", "16,0"));
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("[f1ope.eval.E1504] setting 'params.mb_hidden'"), std::string::npos) << r.err;
  // --method takes a registered model-based name (kind and ensemble); a misspelt one names the nearest.
  r = test::run_cli("train-dynamics --method adm55 --data " + train_file().string() + " --out " +
                    (dir / "x.bin").string());
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("did you mean 'adm5'"), std::string::npos) << r.err;
  r = test::run_cli("train-dynamics --model am --data " + (dir / "missing.h5").string() + " --out " +
                    (dir / "x.bin").string());
  EXPECT_EQ(r.exit_code, 3);
  EXPECT_FALSE(fs::exists(dir / "x.bin"));
}
