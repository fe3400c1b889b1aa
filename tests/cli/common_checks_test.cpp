// Checks every f1ope_cli command gets from main() (apps/f1ope_cli/cli_checks.hpp): strict numbers
// and the output path guard; and the typed last-line handlers (no "internal error" for bad input).
#include <gtest/gtest.h>
#include <sys/stat.h>

#include <fstream>

#include "data/synthetic_dataset.hpp"
#include "f1ope/core/atomic_file.hpp"
#include "f1ope/core/hash.hpp"
#include "f1ope/data/hdf5_io.hpp"
#include "support/test_util.hpp"

namespace {

namespace fs = std::filesystem;
using f1ope::test::run_cli;

const std::string kMap = "--map " + f1ope::test::source_path("maps/lab_circuit/lab_circuit.yaml").string();

void expect_refused(const std::string& args, const std::string& needle) {
  const auto r = run_cli(args);
  EXPECT_TRUE(r.exit_code == 2 || r.exit_code == 3) << r.exit_code << ": " << args << "\n" << r.out;
  EXPECT_NE(r.err.find(needle), std::string::npos) << args << "\nstderr: " << r.err;
  EXPECT_EQ(r.err.find("internal error"), std::string::npos) << r.err;
}

TEST(CliChecksBadInput, IntegersNeverWrapAround) {
  const std::string scan = "map scan " + kMap + " --pose 1,1,0 --summary";
  expect_refused(scan + " --seed -1", "[f1ope.cli.E1612] usage: --seed: '-1' must not be negative");
  expect_refused(scan + " --seed 18446744073709551616", "--seed: '18446744073709551616' is out of range");
  expect_refused(scan + " --seed 12abc", "--seed: '12abc' is not a decimal integer");
  expect_refused(scan + " --seed 0x10", "is not a decimal integer");
  const auto ok = run_cli(scan + " --seed 18446744073709551615");
  EXPECT_EQ(ok.exit_code, 0) << ok.err;
  expect_refused(scan + " --beams 100000000", "num_beams = 100000000 must be in [1, 10000]");
}

TEST(CliChecksBadInput, CountsMustBeInTheirRange) {
  const std::string roll = "rollout --world worlds/sim.yaml " + kMap + " --agent ftg_1.0_2.0 --summary";
  expect_refused(roll + " --episodes 0", "--episodes: 0 must be in [1, 1000000]");
  expect_refused(roll + " --episodes -1", "--episodes: -1 must be in [1, 1000000]");
  expect_refused(roll + " --jobs -1", "--jobs: -1 must be in [0, 1024]");
  expect_refused(roll + " --car-instance -1", "--car-instance: -1 must be in [0, 1000000]");
  // The method settings are checked by the registry before any data is read (worlds/sim.yaml is
  // no dataset: reaching the data would fail with another message).
  const std::string est = "estimate --method wis --reward progress --data worlds/sim.yaml --eval worlds/sim.yaml --target a";
  expect_refused(est + " --bootstrap -1", "[f1ope.eval.E111] benchmark config 'bootstrap': -1 must be in [0, 100000]");
  expect_refused(est + " --bootstrap 100001", "'bootstrap': 100001 must be in [0, 100000]");
  expect_refused("benchmark --profile quick --list-jobs --set seeds=-1",
                 "[f1ope.eval.E111] benchmark config 'seeds': '-1' is not a non-negative integer");
  expect_refused("train-dynamics --model adm --data worlds/sim.yaml --out m.bin --ensemble 1000000",
                 "[f1ope.eval.E133] benchmark adm: Invalid configuration. DynamicsTrainOptions::ensemble = 1000000. "
                 "Violated constraint: 1 <= ensemble <= 64");
  expect_refused("map generate --out m.yaml --width 1e6", "--width: 1e6 must be in [0.1, 500]");
}

TEST(CliChecksBadInput, NonFiniteNumbersAreRefused) {
  expect_refused("map scan " + kMap + " --pose nan,0,0", "[f1ope.cli.E1412] --pose: 'nan'");
  expect_refused("map scan " + kMap + " --pose 1,1,0 --max-range inf", "--max-range: 'inf' must be a finite number");
  const std::string est = "estimate --method wis --reward progress --data worlds/sim.yaml --eval worlds/sim.yaml --target a";
  expect_refused(est + " --gamma nan", "[f1ope.eval.E111] benchmark config 'gamma': 'nan' is not a valid value");
  expect_refused(est + " --gamma 1e999", "'gamma': '1e999' is not a valid value");
  expect_refused(est + " --gamma inf", "'gamma': 'inf' is not a valid value");
  expect_refused("train-dynamics --model adm --data worlds/sim.yaml --out m.bin --set mb_lr=nan",
                 "[f1ope.eval.E1504] setting 'params.mb_lr': 'nan' is not a finite number");
}

TEST(CliChecksBadInput, NothingIsCreatedBeforeTheArgumentsAreValid) {
  const fs::path out = f1ope::test::temp_dir("cli_jobs0") / "bench";
  expect_refused("benchmark --profile quick --jobs 0 --out " + out.string(), "--jobs: 0 must be in [1, 1024]");
  EXPECT_FALSE(fs::exists(out));
}

TEST(CliChecksBadInput, ThirdPartyExceptionsEndWithAnIdNotInternalError) {
  const fs::path dir = f1ope::test::temp_dir("cli_thirdparty");
  std::ofstream(dir / "p.yaml") << "[a, b]: 1\n";  // a sequence as a key: a yaml-cpp bad conversion
  const auto r = run_cli("benchmark --profile " + (dir / "p.yaml").string() + " --out " + (dir / "o").string());
  EXPECT_EQ(r.exit_code, 2) << r.err;
  EXPECT_NE(r.err.find("[f1ope."), std::string::npos) << r.err;
  EXPECT_EQ(r.err.find("internal error"), std::string::npos) << r.err;
  // A directory given as a model path.
  expect_refused("rollout --model " + dir.string() + " --eval " + dir.string() +
                     " --agent pure_pursuit2_0.4_0.3_raceline4_0.3_0.5",
                 "[f1ope.nn.E051] model file");
}

class CliOutputGuardBadInput : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = f1ope::test::temp_dir("cli_guard");
    h5_ = dir_ / "eval.h5";
    f1ope::data::write_dataset(h5_, f1ope::test::small_dataset());
    hash_ = f1ope::hash_file_content(h5_);
  }
  void expect_input_intact() const { EXPECT_EQ(f1ope::hash_file_content(h5_), hash_); }
  fs::path dir_, h5_;
  std::string hash_;
};

TEST_F(CliOutputGuardBadInput, OutputEqualToAnInputIsRefused) {
  expect_refused("dataset export " + h5_.string() + " --csv " + h5_.string(), "[f1ope.io.E1402] --csv");
  expect_refused("ground-truth --data " + h5_.string() + " --out " + h5_.string(), "same file as the input");
  fs::create_symlink(h5_, dir_ / "alias.h5");
  expect_refused("dataset export " + h5_.string() + " --csv " + (dir_ / "alias.h5").string(), "io.E1402");
  expect_input_intact();
  // score --out equal to one of its estimate files.
  const fs::path est = dir_ / "est.json", gt = dir_ / "gt.json";
  std::ofstream(est) << R"({"format": "f1ope.estimates.v1", "reward": "progress", "agents": {"a": {"mean": 1}}})";
  std::ofstream(gt) << R"({"progress": {"a": {"mean": 1, "std": 0, "n": 1}}})";
  expect_refused("score --estimates " + est.string() + " --ground-truth " + gt.string() + " --out " + est.string(),
                 "io.E1402");
}

TEST_F(CliOutputGuardBadInput, SymlinkedOutputWritesThroughAndFifoIsRefused) {
  fs::create_directories(dir_ / "real");
  fs::create_symlink(dir_ / "real" / "gt.json", dir_ / "gt_link.json");
  const auto r = run_cli("ground-truth --data " + h5_.string() + " --all-agents --out " + (dir_ / "gt_link.json").string());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_TRUE(fs::is_symlink(dir_ / "gt_link.json"));
  EXPECT_TRUE(fs::is_regular_file(dir_ / "real" / "gt.json"));
  ASSERT_EQ(::mkfifo((dir_ / "fifo").c_str(), 0600), 0);
  expect_refused("dataset export " + h5_.string() + " --csv " + (dir_ / "fifo").string(), "[f1ope.io.E1401] --csv");
  EXPECT_TRUE(fs::is_fifo(dir_ / "fifo"));
  expect_refused("dataset export " + h5_.string() + " --csv " + (h5_ / "x.csv").string(), "[f1ope.io.E1403]");
  expect_input_intact();
}

}  // namespace
