// `f1ope_cli benchmark --executor slurm` on a real Slurm (the one-node cluster of .ci/slurm_up.sh;
// docs/cluster.md): a small grid through sbatch job arrays gives a results.csv byte-identical to
// the local executor's; a task sent SIGTERM in the middle of an FQE training (scancel
// --signal=TERM) checkpoints, is requeued and resumes with identical results; a failed task shows
// in --status with its log. Skips with a message where no Slurm answers (sinfo fails).
#include <gtest/gtest.h>

#include <chrono>
#include <regex>
#include <string>
#include <thread>

#include "f1ope/core/atomic_file.hpp"
#include "f1ope/eval/slurm.hpp"
#include "support/test_util.hpp"

namespace {

using namespace f1ope;
namespace fs = std::filesystem;

bool slurm_available(std::string* why) {
  const eval::CommandResult r = eval::run_command("sinfo -h -o '%T'");
  if (r.status == 0 && r.out.find("idle") != std::string::npos) return true;
  *why = "no idle Slurm node (start one with .ci/slurm_up.sh; sinfo: " + r.out + ")";
  return false;
}

#define REQUIRE_SLURM()                          \
  do {                                           \
    std::string why;                             \
    if (!slurm_available(&why)) GTEST_SKIP() << why; \
  } while (0)

std::string base_args() {
  return " --profile " + test::source_path("profiles/quick.yaml").string() + " --quiet --set world=" +
         test::source_path("worlds/real.yaml").string() +
         " --set map=" + test::source_path("maps/lab_circuit/lab_circuit.yaml").string() +
         " --set dataset_scale=0.02 --set dataset_seed=3 --set group_fallback=nearest --set rewards=progress,lifetime" +
         " --set params.mb_steps=20 --set params.mb_hidden=16,16 --set params.mb_batch=64" +
         " --set params.rollout_horizon=40 --set params.fqe_hidden=16,16 --set params.fqe_batch=64" +
         " --set params.fqe_n_actions=2 --set params.dr_n_next_actions=2 --set params.dr_n_initial_actions=2";
}

std::string job_files(const fs::path& out) {
  std::map<std::string, std::string> m;
  for (const auto& e : fs::directory_iterator(out / "jobs")) m[e.path().filename().string()] = read_file(e.path());
  std::string s;
  for (const auto& [k, v] : m) s += k + "\n" + v;
  return s;
}

}  // namespace

// The whole graph (dataset, a single model, an ensemble's members and join, FQE trainings, the
// estimate groups, the report) through job arrays: the same bytes as the local executor.
TEST(CliBenchmarkSlurm, ResultsByteIdenticalToLocalAndResubmissionIsIdempotent) {
  REQUIRE_SLURM();
  const fs::path root = test::temp_dir("cli_slurm_grid");
  const std::string args = base_args() + " --set methods=wis,nm-mse,dm-ll5,fqe-dd,dr-wis --set params.fqe_steps=40";
  auto r = test::run_cli("benchmark" + args + " --out " + (root / "local").string() + " --jobs 2");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  r = test::run_cli("benchmark" + args + " --out " + (root / "slurm").string() + " --executor slurm --wait");
  ASSERT_EQ(r.exit_code, 0) << r.out << r.err;
  EXPECT_NE(r.out.find("status: complete"), std::string::npos) << r.out;
  for (const char* stage : {"dataset", "mb-train", "mb-join", "fqe-train", "estimate", "report"})
    EXPECT_NE(r.out.find("slurm: " + std::string(stage)), std::string::npos) << stage << "\n" << r.out;
  ASSERT_TRUE(fs::exists(root / "slurm" / "results.csv")) << r.out;
  EXPECT_EQ(read_file(root / "slurm" / "results.csv"), read_file(root / "local" / "results.csv"));
  EXPECT_EQ(job_files(root / "slurm"), job_files(root / "local"));
  // Submitting again finds every output: nothing is submitted.
  r = test::run_cli("benchmark" + args + " --out " + (root / "slurm").string() + " --executor slurm");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("submitted 0 tasks in 0 arrays"), std::string::npos) << r.out;
  r = test::run_cli("benchmark" + args + " --out " + (root / "slurm").string() + " --status");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("status: complete"), std::string::npos) << r.out;
}

// SIGTERM (scancel --signal=TERM) in the middle of an FQE training: the task saves a checkpoint and
// exits 75, the batch script requeues the element, the rerun resumes from the checkpoint, and the
// model and the job results are byte-identical to an uninterrupted local run. A second submission
// while the task runs submits nothing for it (it is in a live element).
TEST(CliBenchmarkSlurm, SigtermMidFqeTrainingRequeuesAndResumesIdentically) {
  REQUIRE_SLURM();
  const fs::path root = test::temp_dir("cli_slurm_term");
  std::string args = base_args() + " --set methods=fqe-dd --set rewards=progress --set split_targets=true" +
                     " --set params.fqe_steps=6000 --set params.fqe_hidden=64,64 --set params.fqe_checkpoint_every=300";
  auto r = test::run_cli("benchmark" + args + " --out " + (root / "local").string() + " --list-jobs");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const std::string first_job = r.out.substr(0, r.out.find('\n'));
  args += " --only '" + first_job + "*'";
  r = test::run_cli("benchmark" + args + " --out " + (root / "local").string() + " --jobs 1");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const fs::path out = root / "slurm";
  // The dataset first (so the only task of the FQE stage is the one we interrupt).
  fs::create_directories(out);
  fs::copy(root / "local" / "data", out / "data", fs::copy_options::recursive);
  r = test::run_cli("benchmark" + args + " --out " + out.string() + " --executor slurm");
  ASSERT_EQ(r.exit_code, 0) << r.out << r.err;
  const std::smatch m = [&] {
    std::smatch x;
    std::regex_search(r.out, x, std::regex("fqe-train +job ([0-9]+)"));
    return x;
  }();
  ASSERT_EQ(m.size(), 2u) << r.out;
  const std::string job = m[1];
  // Wait for a checkpoint of the running training, then send SIGTERM to the job's steps.
  bool ckpt = false;
  for (int i = 0; i < 600 && !ckpt; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
    for (const auto& e : fs::directory_iterator(out / "models"))
      if (e.path().extension() == ".ckpt") ckpt = true;
  }
  ASSERT_TRUE(ckpt) << "no checkpoint appeared";
  auto again = test::run_cli("benchmark" + args + " --out " + out.string() + " --executor slurm");
  ASSERT_EQ(again.exit_code, 0) << again.err;
  // The training (and its dependants) are in live elements: nothing is submitted again.
  EXPECT_NE(again.out.find("submitted 0 tasks in 0 arrays"), std::string::npos) << again.out;
  const eval::CommandResult c = eval::run_command("scancel --signal=TERM " + job);
  ASSERT_EQ(c.status, 0) << c.out;
  // --status until complete (or 5 minutes).
  std::string status;
  for (int i = 0; i < 300; ++i) {
    std::this_thread::sleep_for(std::chrono::seconds(1));
    status = test::run_cli("benchmark" + args + " --out " + out.string() + " --status").out;
    if (status.find("status: complete") != std::string::npos || status.find("nothing queued") != std::string::npos) break;
  }
  ASSERT_NE(status.find("status: complete"), std::string::npos) << status;
  std::string logs;
  for (const auto& e : fs::directory_iterator(out / "slurm" / "logs"))
    if (e.path().filename().string().find("fqe-train") != std::string::npos) logs += read_file(e.path());
  EXPECT_NE(logs.find("requeueing " + job + "_0"), std::string::npos) << logs;
  EXPECT_NE(logs.find("[f1ope.ope.E1702] FQE training stopped on request at step"), std::string::npos) << logs;
  EXPECT_NE(logs.find("resuming from checkpoint"), std::string::npos) << logs;
  EXPECT_EQ(job_files(out), job_files(root / "local"));
  // The model files are the same models (same names = same keys); their bytes differ only by the
  // training-data path they record (the two runs read data/ of different output folders).
  for (const auto& e : fs::directory_iterator(root / "local" / "models"))
    if (e.path().extension() == ".bin") EXPECT_TRUE(fs::exists(out / "models" / e.path().filename())) << e.path();
}

// A task that fails (an unknown target agent) stops its dependants; --status names it with its
// log, and the log holds the error.
TEST(CliBenchmarkSlurm, FailedTaskShowsInStatusWithItsLog) {
  REQUIRE_SLURM();
  const fs::path root = test::temp_dir("cli_slurm_fail");
  const std::string args = base_args() + " --set methods=wis --set target=no_such_agent --out " + (root / "s").string();
  auto r = test::run_cli("benchmark" + args + " --executor slurm --wait");
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.err.find("[f1ope.cli.E1724]"), std::string::npos) << r.err;
  r = test::run_cli("benchmark" + args + " --status");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("failed: estimate/is/no_such_agent"), std::string::npos) << r.out;
  const auto at = r.out.find("  log: ");
  ASSERT_NE(at, std::string::npos) << r.out;
  const std::string log = r.out.substr(at + 7, r.out.find('\n', at) - at - 7);
  ASSERT_TRUE(fs::is_regular_file(log)) << log;
  EXPECT_NE(read_file(log).find("[f1ope.eval.E121]"), std::string::npos) << read_file(log);
  EXPECT_NE(r.out.find("[f1ope.eval.E121]"), std::string::npos) << r.out;
}
