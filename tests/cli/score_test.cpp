// `f1ope_cli score` against hand-computed SRC / Regret@1 / MAE.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>

#include "support/test_util.hpp"

namespace {

namespace fs = std::filesystem;

void write(const fs::path& p, const std::string& s) {
  std::ofstream o(p);
  o << s;
}

struct Files {
  fs::path dir, gt, e1, e2, thesis;
  Files() {
    dir = f1ope::test::temp_dir("score_cli");
    gt = dir / "gt.json";
    e1 = dir / "e1.json";
    e2 = dir / "e2.json";
    thesis = dir / "thesis.json";
    write(gt, R"({"progress": {"a": {"mean": 1, "std": 0, "n": 5}, "b": {"mean": 5, "std": 0, "n": 5},
                  "c": {"mean": 3, "std": 0, "n": 5}},
                  "lifetime": {"a": {"mean": 10, "std": 0, "n": 5}, "b": {"mean": 20, "std": 0, "n": 5}}})");
    write(e1, R"({"format": "f1ope.estimates.v1", "method": "tpdwis", "reward": "progress",
                  "agents": {"a": {"mean": 2}, "b": {"mean": 1}, "c": {"mean": 9}, "extra": {"mean": 100}}})");
    write(e2, R"({"format": "f1ope.estimates.v1", "method": "tpdwis", "reward": "progress",
                  "agents": {"c": {"mean": 3}, "b": {"mean": 5}, "a": {"mean": 1}}})");
    write(thesis, R"({"a": {"mean": 12, "std": 0}, "b": {"mean": 11, "std": 0}})");
  }
};

nlohmann::json read_json(const fs::path& p) {
  std::ifstream in(p);
  return nlohmann::json::parse(in);
}

TEST(CliScore, SingleFileHandComputed) {
  Files f;
  const fs::path out = f.dir / "m.json";
  const auto r = f1ope::test::run_cli("score --estimates " + f.e1.string() + " --ground-truth " + f.gt.string() +
                                      " --out " + out.string());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  // Ranks GT (1, 3, 2), estimates (2, 1, 3): d = (-1, 2, -1) -> 1 - 6*6/24 = -0.5.
  // argmax estimate = c (9): regret = 5 - 3 = 2. MAE = (1 + 4 + 6) / 3. "extra" has no GT: ignored.
  EXPECT_NE(r.out.find("SRC  -0.5 +- 0"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("R@1  2 +- 0"), std::string::npos) << r.out;
  const auto j = read_json(out);
  EXPECT_NEAR(j["spearman"]["mean"].get<double>(), -0.5, 1e-15);
  EXPECT_NEAR(j["regret_at_1"]["mean"].get<double>(), 2.0, 1e-15);
  EXPECT_NEAR(j["mae"]["mean"].get<double>(), 11.0 / 3.0, 1e-15);
}

TEST(CliScore, SeedsGiveMeanAndPopulationStd) {
  Files f;
  const fs::path out = f.dir / "m2.json";
  const auto r = f1ope::test::run_cli("score --estimates " + f.e1.string() + " " + f.e2.string() + " --ground-truth " +
                                      f.gt.string() + " --out " + out.string());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  // Run 2 is perfect: SRC 1, R@1 0, MAE 0. Means/stds (ddof 0) over {-0.5, 1}, {2, 0}, {11/3, 0}.
  const auto j = read_json(out);
  EXPECT_NEAR(j["spearman"]["mean"].get<double>(), 0.25, 1e-15);
  EXPECT_NEAR(j["spearman"]["std"].get<double>(), 0.75, 1e-15);
  EXPECT_NEAR(j["regret_at_1"]["mean"].get<double>(), 1.0, 1e-15);
  EXPECT_NEAR(j["regret_at_1"]["std"].get<double>(), 1.0, 1e-15);
  EXPECT_NEAR(j["mae"]["std"].get<double>(), 11.0 / 6.0, 1e-15);
  EXPECT_EQ(j["n_runs"], 2);
}

TEST(CliScore, ThesisFormatNeedsReward) {
  Files f;
  auto r = f1ope::test::run_cli("score --estimates " + f.thesis.string() + " --ground-truth " + f.gt.string());
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("[f1ope.cli.E601]"), std::string::npos) << r.err;
  r = f1ope::test::run_cli("score --estimates " + f.thesis.string() + " --ground-truth " + f.gt.string() +
                           " --reward lifetime");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  // GT (10, 20) vs estimates (12, 11): SRC -1, R@1 = 20 - 10, MAE = (2 + 9) / 2.
  EXPECT_NE(r.out.find("SRC  -1 +- 0"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("R@1  10 +- 0"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("MAE  5.5 +- 0"), std::string::npos) << r.out;
}

TEST(CliScore, ErrorsAreReported) {
  Files f;
  auto r = f1ope::test::run_cli("score --estimates " + f.e1.string() + " --ground-truth " + f.gt.string() +
                                " --reward lifetime");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("[f1ope.cli.E602]"), std::string::npos) << r.err;
  write(f.dir / "one.json", R"({"agents": {"a": {"mean": 1}}, "reward": "progress"})");
  r = f1ope::test::run_cli("score --estimates " + (f.dir / "one.json").string() + " --ground-truth " + f.gt.string());
  EXPECT_EQ(r.exit_code, 4);
  EXPECT_NE(r.err.find("[f1ope.cli.E603] score: only 1 agent(s)"), std::string::npos) << r.err;
  write(f.dir / "bad.json", "[1, 2");
  r = f1ope::test::run_cli("score --estimates " + (f.dir / "bad.json").string() + " --ground-truth " + f.gt.string());
  EXPECT_EQ(r.exit_code, 3);
  EXPECT_NE(r.err.find("[f1ope.eval.E010]"), std::string::npos) << r.err;
  r = f1ope::test::run_cli("score --estimates " + f.e1.string() + " --ground-truth " + f.gt.string() +
                           " --reward checkpoint");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("[f1ope.cli.E602]"), std::string::npos) << r.err;
}

TEST(CliScoreBadInput, GammaOfTheGroundTruthIsChecked) {
  Files f;
  write(f.dir / "gt99.json", R"({"gamma": 0.99, "progress": {"a": {"mean": 1, "std": 0, "n": 5},
                                  "b": {"mean": 5, "std": 0, "n": 5}}})");
  write(f.dir / "e05.json", R"({"format": "f1ope.estimates.v1", "method": "tpdwis", "reward": "progress",
                                "gamma": 0.5, "agents": {"a": {"mean": 2}, "b": {"mean": 1}}})");
  auto r = f1ope::test::run_cli("score --estimates " + (f.dir / "e05.json").string() + " --ground-truth " +
                                (f.dir / "gt99.json").string());
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("[f1ope.data.E1704] scoring tpdwis: the estimates use gamma = 0.5"), std::string::npos) << r.err;
  // Same gamma: scored.
  write(f.dir / "e99.json", R"({"format": "f1ope.estimates.v1", "method": "tpdwis", "reward": "progress",
                                "gamma": 0.99, "agents": {"a": {"mean": 2}, "b": {"mean": 1}}})");
  r = f1ope::test::run_cli("score --estimates " + (f.dir / "e99.json").string() + " --ground-truth " +
                           (f.dir / "gt99.json").string());
  EXPECT_EQ(r.exit_code, 0) << r.err;
}

}  // namespace
