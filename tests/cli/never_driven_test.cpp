// A policy that was never driven (issue 19): `estimate --target SPEC --starts behaviour|track`
// takes its start states from the behaviour data (no eval runs of it exist), and `ground-truth
// --target SPEC --episodes N --world W` drives it in the world by the collection protocol, so
// the estimate can be checked against the truth. Dataset: `dataset build --scale 0.1` in the
// sim world on the lab circuit; the target is an FTG variant absent from it.
#include <gtest/gtest.h>

#include <cmath>
#include <nlohmann/json.hpp>
#include <set>
#include <string>

#include "f1ope/core/atomic_file.hpp"
#include "f1ope/data/dataset.hpp"
#include "f1ope/data/hdf5_io.hpp"
#include "support/test_util.hpp"

namespace {

using namespace f1ope;
namespace fs = std::filesystem;

const std::string kVariant = "StochasticContinousFTGAgent_0.55_3_0.65_0.03_0.1_5.0_0.3_0.5";

struct Fixture {
  fs::path dir, map_yaml, world;
  bool ok = false;
  std::string error;
};

const Fixture& fixture() {
  static const Fixture f = [] {
    Fixture x;
    x.dir = test::temp_dir("cli_never_driven");
    x.map_yaml = test::source_path("maps/lab_circuit/lab_circuit.yaml");
    x.world = test::source_path("worlds/sim.yaml");
    const auto r = test::run_cli("dataset build --quiet --world " + x.world.string() + " --map " + x.map_yaml.string() +
                                 " --seed 3 --scale 0.1 --out " + (x.dir / "ds").string());
    x.ok = r.exit_code == 0;
    x.error = r.err;
    return x;
  }();
  return f;
}

nlohmann::json read_json(const fs::path& p) { return nlohmann::json::parse(read_file(p)); }

}  // namespace

TEST(NeverDriven, AdmEstimateFromBehaviourStartsAgainstItsGroundTruth) {
  const Fixture& f = fixture();
  ASSERT_TRUE(f.ok) << f.error;
  const data::Dataset train = data::read_dataset(f.dir / "ds" / "train.h5");
  const data::Dataset eval = data::read_dataset(f.dir / "ds" / "eval.h5");
  ASSERT_LT(train.agent_index(kVariant), 0);
  ASSERT_LT(eval.agent_index(kVariant), 0);

  const fs::path est = f.dir / "adm5.json";
  auto r = test::run_cli("estimate --method adm5 --data " + (f.dir / "ds" / "train.h5").string() + " --target " + kVariant +
                         " --starts behaviour --reward progress --bootstrap 200 --seed 1 --set mb_steps=100 --set "
                         "mb_hidden=32,32 --out " + est.string());
  ASSERT_EQ(r.exit_code, 0) << r.err << r.out;
  EXPECT_NE(r.out.find("start set behaviour (" + std::to_string(train.num_trajectories()) + " starts)"), std::string::npos)
      << r.out;
  const auto e = read_json(est);
  EXPECT_EQ(e["start_set"], "behaviour");
  const auto& a = e["agents"][kVariant];
  EXPECT_EQ(a["n_starts"].get<long long>(), train.num_trajectories());
  const double mean = a["mean"].get<double>(), lo = a["ci_low"].get<double>(), hi = a["ci_high"].get<double>();
  EXPECT_LE(lo, mean);
  EXPECT_GE(hi, mean);

  const fs::path gt_path = f.dir / "gt.json";
  r = test::run_cli("ground-truth --target " + kVariant + " --episodes 20 --world " + f.world.string() + " --map " +
                    f.map_yaml.string() + " --seed 4 --out " + gt_path.string());
  ASSERT_EQ(r.exit_code, 0) << r.err << r.out;
  const auto gt = read_json(gt_path);
  const double truth = gt["progress"][kVariant]["mean"].get<double>();
  EXPECT_EQ(gt["progress"][kVariant]["n"].get<long long>(), 20);
  EXPECT_TRUE(std::isfinite(truth));
  // The figures (docs/policies.md): a tiny dataset and a 100-step model, so no coverage claim.
  std::printf("never-driven FTG variant, progress: ADM(5) %.3f [%.3f, %.3f], ground truth %.3f (20 episodes)\n", mean, lo,
              hi, truth);
  RecordProperty("adm5_mean", std::to_string(mean));
  RecordProperty("ground_truth", std::to_string(truth));
}

TEST(NeverDriven, TrackStartsAndIsMethodFromBehaviourStarts) {
  const Fixture& f = fixture();
  ASSERT_TRUE(f.ok) << f.error;
  const fs::path est = f.dir / "wis_track.json";
  auto r = test::run_cli("estimate --method wis --data " + (f.dir / "ds" / "train.h5").string() + " --target " + kVariant +
                         " --starts track --reward progress --set group_fallback=nearest --out " + est.string());
  ASSERT_EQ(r.exit_code, 0) << r.err << r.out;
  const auto e = read_json(est);
  EXPECT_EQ(e["start_set"], "track");
  // One per start point the behaviour data began a trajectory at (at scale 0.1 most training
  // agents drive one trajectory, from start point 0).
  const data::Dataset train = data::read_dataset(f.dir / "ds" / "train.h5");
  std::set<int> points;
  for (const auto& t : train.trajectories) points.insert(t.start_index);
  ASSERT_GE(points.size(), 2u);
  EXPECT_EQ(e["agents"][kVariant]["n_starts"].get<std::size_t>(), points.size());
  EXPECT_TRUE(e["agents"][kVariant]["mean"].is_number());
}

TEST(NeverDriven, BadStartArgumentsAreErrors) {
  const Fixture& f = fixture();
  ASSERT_TRUE(f.ok) << f.error;
  const std::string train = (f.dir / "ds" / "train.h5").string();
  auto r = test::run_cli("estimate --method wis --data " + train + " --all-eval --starts behaviour --reward progress");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("[f1ope.cli.E1770]"), std::string::npos) << r.err;
  r = test::run_cli("estimate --method wis --data " + train + " --target " + kVariant + " --starts nowhere --reward progress");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("[f1ope.data.E1760]"), std::string::npos) << r.err;
  r = test::run_cli("ground-truth --target " + kVariant + " --out " + (f.dir / "x.json").string());
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("[f1ope.cli.E1771]"), std::string::npos) << r.err;
}
