// f1ope_cli train-fqe (checkpoint / resume) and estimate --method fqe | dr-* on a tiny dataset
// built with `dataset build --scale 0.02` on the repository's lab_circuit map.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <iterator>
#include <nlohmann/json.hpp>
#include <string>

#include "f1ope/data/dataset.hpp"
#include "f1ope/data/hdf5_io.hpp"
#include "support/test_util.hpp"

using namespace f1ope;
namespace fs = std::filesystem;

namespace {

std::string read_file(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

struct Fixture {
  bool ok = false;
  std::string why;
  fs::path dir, map, train, eval, model;  // model: 40-step FQE-DD, progress reward, target = targets[0]
  std::vector<std::string> targets;       // eval agents
};

std::string train_args(const Fixture& f, const std::string& target, long long steps, const fs::path& out) {
  return "train-fqe --quiet --variant dd --reward progress --seed 3 --steps " + std::to_string(steps) +
         " --checkpoint-every 20 --target '" + target + "' --data " + f.train.string() + " --map " + f.map.string() +
         " --out " + out.string();
}

const Fixture& fixture() {
  static const Fixture f = [] {
    Fixture x;
    x.map = test::source_path("maps/lab_circuit/lab_circuit.yaml");
    const fs::path world = test::source_path("worlds/real.yaml");
    if (!fs::exists(x.map) || !fs::exists(world)) {
      x.why = "maps/lab_circuit or worlds/real.yaml absent";
      return x;
    }
    x.dir = test::temp_dir("cli_train_fqe");
    const auto r = test::run_cli("dataset build --quiet --world " + world.string() + " --map " + x.map.string() +
                                 " --seed 5 --scale 0.02 --out " + (x.dir / "ds").string());
    if (r.exit_code != 0) {
      x.why = "dataset build failed: " + r.err;
      return x;
    }
    x.train = x.dir / "ds" / "train.h5";
    x.eval = x.dir / "ds" / "eval.h5";
    x.targets = data::read_dataset(x.eval).agent_names(data::AgentRole::kEval);
    if (x.targets.size() < 2) {
      x.why = "fewer than 2 eval agents";
      return x;
    }
    x.model = x.dir / "full.model";
    const auto t = test::run_cli(train_args(x, x.targets[0], 40, x.model));
    if (t.exit_code != 0) {
      x.why = "train-fqe failed: " + t.err;
      return x;
    }
    x.ok = true;
    return x;
  }();
  return f;
}

#define F1OPE_FIXTURE(f)                          \
  const Fixture& f = fixture();                   \
  if (!f.ok) {                                    \
    if (f.why.find("absent") != std::string::npos) \
      GTEST_SKIP() << f.why;                      \
    FAIL() << f.why;                              \
  }                                               \
  static_assert(true, "")

std::string estimate_args(const Fixture& f, const std::string& method, const std::string& target,
                          const fs::path& out) {
  return "estimate --method " + method + " --model " + f.model.string() + " --data " + f.train.string() +
         " --eval " + f.eval.string() + " --map " + f.map.string() + " --target '" + target +
         "' --reward progress --group-fallback nearest --seed 7 --out " + out.string();
}

double estimate_mean(const fs::path& json, const std::string& target) {
  std::ifstream in(json);
  const auto j = nlohmann::json::parse(in);
  const auto& m = j.at("agents").at(target).at("mean");
  return m.is_number() ? m.get<double>() : std::nan("");
}

}  // namespace

TEST(CliTrainFqe, WritesModelAndCheckpoint) {
  F1OPE_FIXTURE(f);
  EXPECT_TRUE(fs::exists(f.model));
  EXPECT_TRUE(fs::exists(fs::path(f.model.string() + ".ckpt")));
  EXPECT_GT(fs::file_size(f.model), 1000u);
}

TEST(CliTrainFqe, ResumeAfterTwentyStepsEqualsFortyStepRunByteForByte) {
  F1OPE_FIXTURE(f);
  const fs::path out = f.dir / "resumed.model";
  auto r = test::run_cli(train_args(f, f.targets[0], 20, out));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const std::string after20 = read_file(out);
  r = test::run_cli(train_args(f, f.targets[0], 40, out));  // resumes from resumed.model.ckpt at step 20
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const std::string after40 = read_file(out);
  EXPECT_NE(after20, after40);  // 20 more steps changed the model
  EXPECT_EQ(after40, read_file(f.model));
  EXPECT_EQ(read_file(out.string() + ".ckpt"), read_file(f.model.string() + ".ckpt"));
}

TEST(CliTrainFqe, EstimateFqeAndDrGiveFiniteValues) {
  F1OPE_FIXTURE(f);
  const std::string& target = f.targets[0];
  const fs::path o1 = f.dir / "fqe.json", o2 = f.dir / "dr.json", o3 = f.dir / "fqe2.json";
  auto r = test::run_cli(estimate_args(f, "fqe", target, o1));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const double v_fqe = estimate_mean(o1, target);
  EXPECT_TRUE(std::isfinite(v_fqe)) << r.out;
  r = test::run_cli(estimate_args(f, "dr-tpdwis", target, o2));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_TRUE(std::isfinite(estimate_mean(o2, target))) << r.out;
  // Same seed -> same value; the C51 support bounds every Q (and so the FQE estimate).
  r = test::run_cli(estimate_args(f, "fqe", target, o3));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(read_file(o1), read_file(o3));
}

TEST(CliTrainFqe, EstimateRejectsMismatchedOrMissingModel) {
  F1OPE_FIXTURE(f);
  const fs::path o = f.dir / "never.json";
  auto r = test::run_cli(estimate_args(f, "fqe", f.targets[1], o));  // model trained for targets[0]
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.err.find("cli.E541"), std::string::npos) << r.err;
  r = test::run_cli(estimate_args(f, "dr-wis", f.targets[1], o));
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.err.find("cli.E541"), std::string::npos) << r.err;
  std::string args = estimate_args(f, "fqe", f.targets[0], o);
  args.replace(args.find("--reward progress"), 17, "--reward lifetime");
  r = test::run_cli(args);
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.err.find("cli.E542"), std::string::npos) << r.err;
  r = test::run_cli("estimate --method dr-tpdwis --data " + f.train.string() + " --eval " + f.eval.string() +
                    " --target '" + f.targets[0] + "' --reward progress --group-fallback nearest");
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.err.find("cli.E540"), std::string::npos) << r.err;
  r = test::run_cli(estimate_args(f, "fqe", f.targets[0], o) + " --param n_next_actions=3");
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.err.find("cli.E545"), std::string::npos) << r.err;
  r = test::run_cli(estimate_args(f, "fqe", f.targets[0], o) + " --param n_actions=0");
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.err.find("cli.E546"), std::string::npos) << r.err;
  r = test::run_cli(estimate_args(f, "dr-is", f.targets[0], o) + " --bootstrap 10");
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.err.find("cli.E547"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(o));
}

TEST(CliTrainFqe, BadVariantFails) {
  F1OPE_FIXTURE(f);
  std::string args = train_args(f, f.targets[0], 20, f.dir / "bad.model");
  args.replace(args.find("--variant dd"), 12, "--variant c51");
  const auto r = test::run_cli(args);
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.err.find("ope.E110"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(f.dir / "bad.model"));
}
