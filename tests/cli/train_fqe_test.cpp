// f1ope_cli train-fqe (checkpoint / resume) and estimate --method fqe | dr-* on a tiny dataset
// built with `dataset build --scale 0.02` on the repository's lab_circuit map.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <fstream>
#include <iterator>
#include <nlohmann/json.hpp>
#include <string>

#include "f1ope/data/dataset.hpp"
#include "f1ope/data/hdf5_io.hpp"
#include "f1ope/eval/metrics.hpp"
#include "f1ope/ope/fqe/f1tenth.hpp"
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

TEST(CliTrainFqe, RefusesACheckpointOfAnotherTargetOrBeyondTheSteps) {
  F1OPE_FIXTURE(f);
  const std::string ckpt = f.model.string() + ".ckpt";  // 40 steps for targets[0]
  const fs::path other = f.dir / "other_target.model";
  fs::copy_file(ckpt, other.string() + ".ckpt", fs::copy_options::overwrite_existing);
  auto r = test::run_cli(train_args(f, f.targets[1], 40, other));
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.err.find("[f1ope.ope.E115] " + other.string() + ".ckpt: checkpoint sampler 'target=" + f.targets[0] +
                       ";map="),
            std::string::npos)
      << r.err;
  EXPECT_NE(r.err.find("differs from this run's 'target=" + f.targets[1] + ";map="), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(other));
  const fs::path shorter = f.dir / "shorter.model";
  fs::copy_file(ckpt, shorter.string() + ".ckpt", fs::copy_options::overwrite_existing);
  r = test::run_cli(train_args(f, f.targets[0], 5, shorter));
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.err.find(shorter.string() + ".ckpt: checkpoint step 40 is beyond this run's num_steps = 5"),
            std::string::npos)
      << r.err;
  EXPECT_FALSE(fs::exists(shorter));
  EXPECT_EQ(read_file(shorter.string() + ".ckpt"), read_file(ckpt));
}

TEST(CliTrainFqe, MapDefaultsToTheDatasetsMap) {
  F1OPE_FIXTURE(f);
  const fs::path out = f.dir / "nomap.model";
  std::string args = train_args(f, f.targets[0], 40, out);
  args.replace(args.find(" --map "), 7 + f.map.string().size(), "");
  ASSERT_EQ(args.find("--map"), std::string::npos);
  const auto r = test::run_cli(args);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(read_file(out), read_file(f.model));  // the dataset names the fixture's map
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
  // Each mismatch names the model file and the field (ope::fqe::check_f1tenth_fqe_matches).
  const std::string file_field = "model " + f.model.string() + ": field '";
  auto r = test::run_cli(estimate_args(f, "fqe", f.targets[1], o));  // model trained for targets[0]
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.err.find("ope.E123"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find(file_field + "target' = '" + f.targets[0] + "'"), std::string::npos) << r.err;
  r = test::run_cli(estimate_args(f, "dr-wis", f.targets[1], o));
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.err.find(file_field + "target'"), std::string::npos) << r.err;
  std::string args = estimate_args(f, "fqe", f.targets[0], o);
  args.replace(args.find("--reward progress"), 17, "--reward lifetime");
  r = test::run_cli(args);
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.err.find(file_field + "reward' = 'progress' differs from the requested reward 'lifetime'"),
            std::string::npos)
      << r.err;
  for (const std::string method : {"fqe", "dr-tpdwis"}) {
    r = test::run_cli(estimate_args(f, method, f.targets[0], o) + " --gamma 0.95");  // trained with 0.99
    EXPECT_NE(r.exit_code, 0);
    EXPECT_NE(r.err.find(file_field + "gamma' = 0.98999999999999999 differs from the requested gamma = 0.94999999999999996"),
              std::string::npos)
        << r.err;
  }
  // The generic `fqe` needs a model file; `dr-*` without one trains its FQE-DD model in-process.
  r = test::run_cli("estimate --method fqe --eval " + f.eval.string() + " --target '" + f.targets[0] +
                    "' --reward progress");
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.err.find("eval.E1505"), std::string::npos) << r.err;
  r = test::run_cli(estimate_args(f, "fqe", f.targets[0], o) + " --set dr_n_next_actions=3");
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.err.find("cli.E1513"), std::string::npos) << r.err;
  r = test::run_cli(estimate_args(f, "fqe", f.targets[0], o) + " --set fqe_n_actions=0");
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.err.find("eval.E1504"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(o));
}

TEST(CliTrainFqe, ModelFileRecordsGammaAndTrainFqeTakesIt) {
  F1OPE_FIXTURE(f);
  const auto file = ope::fqe::load_f1tenth_fqe(f.model);
  EXPECT_EQ(file.info.target, f.targets[0]);
  EXPECT_EQ(file.info.reward, data::Reward::kProgress);
  EXPECT_EQ(file.info.gamma, 0.99);
  EXPECT_EQ(file.info.variant, ope::fqe::Variant::kDistributional);
  const fs::path g = f.dir / "gamma95.model", o = f.dir / "gamma95.json";
  auto r = test::run_cli(train_args(f, f.targets[0], 5, g) + " --gamma 0.95");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(ope::fqe::load_f1tenth_fqe(g).info.gamma, 0.95);
  std::string args = estimate_args(f, "fqe", f.targets[0], o) + " --gamma 0.95";
  args.replace(args.find(f.model.string()), f.model.string().size(), g.string());
  r = test::run_cli(args);
  EXPECT_EQ(r.exit_code, 0) << r.err;
  // A model file of the older train-fqe (no format / gamma fields) gives a version error.
  const fs::path old = f.dir / "old.model";
  file.model.save(old, {{"target", f.targets[0]}, {"reward", "progress"}}, {{"state", file.features.state}});
  args = estimate_args(f, "fqe", f.targets[0], o);
  args.replace(args.find(f.model.string()), f.model.string().size(), old.string());
  r = test::run_cli(args);
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.err.find("ope.E122"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("older train-fqe"), std::string::npos) << r.err;
}

TEST(CliTrainFqe, FeatureSetIsRecordedAndEstimateUsesIt) {
  F1OPE_FIXTURE(f);
  const auto file = ope::fqe::load_f1tenth_fqe(f.model);
  EXPECT_EQ(file.features.set, ope::fqe::FeatureSet::kTable42);  // the default
  EXPECT_EQ(file.model.state_dim(), 8);
  EXPECT_EQ(file.features.action.dim(), 2);
  const fs::path code = f.dir / "code.model", o = f.dir / "code.json";
  auto r = test::run_cli(train_args(f, f.targets[0], 5, code) + " --features thesis-code");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto c = ope::fqe::load_f1tenth_fqe(code);
  EXPECT_EQ(c.features.set, ope::fqe::FeatureSet::kThesisCode);
  EXPECT_EQ(c.model.state_dim(), 10);
  for (const std::string method : {"fqe", "dr-tpdwis"}) {
    std::string args = estimate_args(f, method, f.targets[0], o);
    args.replace(args.find(f.model.string()), f.model.string().size(), code.string());
    r = test::run_cli(args);
    ASSERT_EQ(r.exit_code, 0) << method << ": " << r.err;
    EXPECT_TRUE(std::isfinite(estimate_mean(o, f.targets[0]))) << method;
  }
  // Its checkpoint does not resume a table-4.2 run (the sampler id names the feature set).
  r = test::run_cli(train_args(f, f.targets[0], 5, code));
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.err.find(";features=thesis-code' differs from this run's"), std::string::npos) << r.err;
  r = test::run_cli(train_args(f, f.targets[0], 5, f.dir / "bad_features.model") + " --features raw");
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.err.find("[f1ope.eval.E1504] setting 'params.fqe_features': 'raw'"), std::string::npos) << r.err;
}

eval::AgentEstimateEntry read_entry(const fs::path& json, const std::string& target) {
  for (const auto& e : eval::read_estimates(json).agents)
    if (e.agent == target) return e;
  ADD_FAILURE() << target << " not in " << json;
  return {};
}

TEST(CliTrainFqe, BootstrapCisForFqeAndDrAreSeededAndThreadIndependent) {
  F1OPE_FIXTURE(f);
  const std::string& target = f.targets[0];
  for (const std::string method : {"fqe", "dr-tpdwis"}) {
    const fs::path plain = f.dir / (method + "_plain.json"), a = f.dir / (method + "_b1.json"),
                   b = f.dir / (method + "_b2.json"), c = f.dir / (method + "_b3.json");
    auto r = test::run_cli(estimate_args(f, method, target, plain));
    ASSERT_EQ(r.exit_code, 0) << r.err;
    setenv("OMP_NUM_THREADS", "1", 1);
    r = test::run_cli(estimate_args(f, method, target, a) + " --bootstrap 40");
    unsetenv("OMP_NUM_THREADS");
    ASSERT_EQ(r.exit_code, 0) << method << ": " << r.err;
    if (method != "fqe") {
      setenv("OMP_NUM_THREADS", "2", 1);
      const auto r2 = test::run_cli(estimate_args(f, method, target, b) + " --bootstrap 40");
      unsetenv("OMP_NUM_THREADS");
      ASSERT_EQ(r2.exit_code, 0) << method << ": " << r2.err;
      EXPECT_EQ(read_file(a), read_file(b)) << method;  // bit-identical for 1 and 2 threads
    }
    const auto e0 = read_entry(plain, target), e = read_entry(a, target);
    EXPECT_EQ(e.mean, e0.mean) << method;  // the bootstrap does not change the estimate
    ASSERT_TRUE(e.ci_low && e.ci_high) << method;
    EXPECT_FALSE(e0.ci_low.has_value());
    EXPECT_LE(*e.ci_low, *e.ci_high);
    EXPECT_LT(*e.ci_low, e.mean + 1e-9) << method;
    EXPECT_GT(*e.ci_high, e.mean - 1e-9) << method;
    if (method == "fqe") {
      // The tiny dataset has one evaluation start per agent: every resample of the starts is it
      // (the resampling itself is checked against a naive loop in tests/ope/fqe_bootstrap_test).
      ASSERT_EQ(e.n_starts, 1);
      EXPECT_EQ(*e.ci_low, e.mean);
      EXPECT_EQ(*e.ci_high, e.mean);
      EXPECT_EQ(e.std, 0.0);
      continue;
    }
    EXPECT_GT(e.std, 0.0) << method;  // resampled training trajectories of the start group
    // Another --seed gives other resamples (and other sampled actions, so another mean).
    std::string args = estimate_args(f, method, target, c) + " --bootstrap 40";
    args.replace(args.find("--seed 7"), 8, "--seed 8");
    r = test::run_cli(args);
    ASSERT_EQ(r.exit_code, 0) << r.err;
    EXPECT_NE(*read_entry(c, target).ci_high, *e.ci_high) << method;
  }
}

TEST(CliTrainFqe, FqeDoesNotNeedStartGroups) {
  F1OPE_FIXTURE(f);
  // Fewer than 1000 training trajectories start within 1 mm of an eval start and there is no
  // fallback: the start grouping of IS fails (ope.E020).
  const auto no_groups = [&](const std::string& method, const fs::path& out) {
    std::string args = estimate_args(f, method, f.targets[0], out);
    args.replace(args.find("--group-fallback nearest"), 24, "--group-fallback error --radius 0.001 --min-group 1000");
    return args;
  };
  const fs::path o = f.dir / "nogroups.json", ref = f.dir / "withgroups.json";
  auto r = test::run_cli(no_groups("tpdwis", o));
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.err.find("ope.E020"), std::string::npos) << r.err;
  r = test::run_cli(no_groups("dr-tpdwis", o));  // DR uses the groups
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.err.find("ope.E020"), std::string::npos) << r.err;
  r = test::run_cli(no_groups("fqe", o));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  r = test::run_cli(estimate_args(f, "fqe", f.targets[0], ref));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(estimate_mean(o, f.targets[0]), estimate_mean(ref, f.targets[0]));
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
