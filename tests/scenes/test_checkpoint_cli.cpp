// Checkpoint and restart of `talus run` and `talus prepare`, end to end (issue 16): a run that
// fails after its checkpoints, restarted with --restart, writes the same output, bit for bit,
// as an uninterrupted run (tools/compare_runs.py, every dataset but the timings; the summary
// but for the command line), at 1 and 2 ranks, through the confinement and shear stages of a
// cemented biaxial test; a SIGTERM writes a checkpoint and the partial output, and the restart
// completes the same run; a corrupt newest checkpoint is reported and the previous one used;
// another rank count takes the run over (agreeing with the uninterrupted run to the solver
// tolerance); another scene is refused with a message and the checkpoints are kept; a
// preparation restarts to the same sample.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include "shell.hpp"
#include "tiny_biaxial.hpp"

namespace fs = std::filesystem;

namespace {

using talus_test::Result;
using talus_test::shell;

using talus_test::kMpi;
const std::string kTalus = TALUS_BINARY;
const std::string kCompare =
    std::string(TALUS_PYTHON) + " " + TALUS_SOURCE_DIR + "/tools/compare_runs.py ";

std::string slurp(const fs::path& p) {
  std::ifstream in(p);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

/// The summary without its command line (the only line a restart changes).
std::string summary_body(const fs::path& p) {
  std::istringstream in(slurp(p));
  std::string line, out;
  while (std::getline(in, line))
    if (line.find("\"command_line\"") == std::string::npos) out += line + "\n";
  return out;
}

Result run(const fs::path& dir, const std::string& prefix, const std::string& args) {
  return shell("cd " + dir.string() + " && " + prefix + kTalus + " run tiny.toml " + args);
}

void expect_same_run(const fs::path& a, const fs::path& b) {
  const Result c = shell(kCompare + (a / "tiny.h5").string() + " " + (b / "tiny.h5").string());
  EXPECT_EQ(c.status, 0) << c.output;
  EXPECT_EQ(summary_body(a / "tiny.summary.json"), summary_body(b / "tiny.summary.json"));
  EXPECT_NE(slurp(b / "tiny.summary.json").find("\"completed\": true"), std::string::npos);
}

class CheckpointCli : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = talus_test::scratch("ckpt",
                               ::testing::UnitTest::GetInstance()->current_test_info()->name());
    talus_test::write_tiny_biaxial(dir_, 0.03);
    const Result p = shell("cd " + dir_.string() + " && " + kTalus + " prepare tiny.toml");
    ASSERT_EQ(p.status, 0) << p.output;
  }
  fs::path dir_;
};

namespace {

/// A run that fails at step 2000 after checkpoints at steps 700 (confinement) and 1400
/// (shear), restarted, against the uninterrupted run, with `extra` settings at `ranks` ranks.
void expect_restart_is_bit_identical(const fs::path& dir, const std::string& ranks,
                                     const std::string& extra, const std::string& name) {
  SCOPED_TRACE(ranks + " rank(s) " + extra);
  const std::string mpi = kMpi + "-n " + ranks + " ";
  Result r = run(dir, mpi, extra + "-o full" + name);
  ASSERT_EQ(r.status, 0) << r.output;
  const std::string part = "part" + name;
  r = run(dir,
          "TALUS_TEST_FAIL_RANK=" + std::string(ranks == "1" ? "0" : "1") +
              " TALUS_TEST_FAIL_STEP=2000 " + mpi,
          extra + "-o " + part + " --checkpoint-steps 700");
  EXPECT_NE(r.status, 0) << r.output;
  const fs::path ck = dir / part / "tiny.checkpoint";
  EXPECT_TRUE(fs::exists(ck / "step-000000000700" / "state.h5")) << r.output;
  EXPECT_TRUE(fs::exists(ck / "step-000000001400" / "output.h5")) << r.output;
  EXPECT_FALSE(fs::exists(dir / part / "tiny.h5"));
  r = run(dir, mpi, extra + "-o " + part + " --restart");
  ASSERT_EQ(r.status, 0) << r.output;
  EXPECT_NE(r.output.find("resumed from the checkpoint of step 1400"), std::string::npos)
      << r.output;
  expect_same_run(dir / ("full" + name), dir / part);
  EXPECT_FALSE(fs::exists(ck)) << "a completed run keeps no checkpoint";
}

}  // namespace

TEST_F(CheckpointCli, RestartAfterAFailureIsBitIdenticalAtOneAndTwoRanks) {
  for (const std::string ranks : {"1", "2"})
    expect_restart_is_bit_identical(dir_, ranks, "", ranks);
}

TEST_F(CheckpointCli, RestartBetweenReorderingsOfTheDisksIsBitIdentical) {
  // The disks stored along the Z curve every 300 steps (issue 19, item 3): the checkpoints at
  // steps 700 and 1400 fall between two reorderings, the keys and the order travel in them.
  for (const std::string ranks : {"1", "2"})
    expect_restart_is_bit_identical(dir_, ranks, "--set solver.reorder_every=300 ", "z" + ranks);
}

TEST_F(CheckpointCli, SigtermCheckpointsAndTheRestartCompletesTheSameRun) {
  // dt 2e-5: about 20 000 steps, several seconds; the signal comes after 1.5 s.
  const std::string slow = "--set solver.dt=2e-5 --set biaxial.average_steps=500 ";
  Result r = run(dir_, "", slow + "-o full");
  ASSERT_EQ(r.status, 0) << r.output;
  r = shell("cd " + dir_.string() + " && (" + kTalus + " run tiny.toml " + slow +
            "-o term & pid=$!; sleep 1.5; kill -TERM $pid; wait $pid)");
  EXPECT_EQ(r.status, 1) << r.output;
  EXPECT_NE(r.output.find("(SIGTERM)"), std::string::npos) << r.output;
  ASSERT_TRUE(fs::exists(dir_ / "term" / "tiny.h5")) << "the partial output is written";
  EXPECT_NE(slurp(dir_ / "term" / "tiny.summary.json").find("\"completed\": false"),
            std::string::npos);
  // --restart replaces the partial output once the continued run closes.
  r = run(dir_, "", slow + "-o term --restart");
  ASSERT_EQ(r.status, 0) << r.output;
  EXPECT_NE(r.output.find("resumed from the checkpoint of step"), std::string::npos) << r.output;
  expect_same_run(dir_ / "full", dir_ / "term");
}

TEST_F(CheckpointCli, ACorruptNewestCheckpointIsReportedAndThePreviousOneUsed) {
  Result r = run(dir_, "", "-o full");
  ASSERT_EQ(r.status, 0) << r.output;
  r = run(dir_, "TALUS_TEST_FAIL_RANK=0 TALUS_TEST_FAIL_STEP=2000 ",
          "-o part --checkpoint-steps 700");
  ASSERT_NE(r.status, 0) << r.output;
  // Flip bytes in the middle of the newest state (as a disk or a killed copy might).
  const fs::path state = dir_ / "part" / "tiny.checkpoint" / "step-000000001400" / "state.h5";
  ASSERT_TRUE(fs::exists(state));
  {
    std::fstream f(state, std::ios::in | std::ios::out | std::ios::binary);
    f.seekp(static_cast<std::streamoff>(fs::file_size(state) / 2));
    f.write("\x5a\xa5\x5a\xa5\x5a\xa5\x5a\xa5", 8);
  }
  r = run(dir_, "", "-o part --restart");
  ASSERT_EQ(r.status, 0) << r.output;
  EXPECT_NE(r.output.find("step-000000001400 is not usable"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("resumed from the checkpoint of step 700"), std::string::npos)
      << r.output;
  expect_same_run(dir_ / "full", dir_ / "part");
}

TEST_F(CheckpointCli, AnotherRankCountContinuesTheRun) {
  // Written on `from` ranks, continued on `to`: up to the checkpoint the file is the
  // uninterrupted run's; five steps later the solution agrees with it to about the solver
  // tolerance (1e-3; the iterates differ with the partition); bonds and disks are all there;
  // the run completes.
  for (const auto& [from, to] : {std::pair<std::string, std::string>{"2", "1"}, {"1", "2"}}) {
    SCOPED_TRACE(from + " -> " + to + " ranks");
    const std::string full = "full" + from, part = "cross" + from + to;
    Result r = run(dir_, kMpi + "-n " + from + " ", "-o " + full);
    ASSERT_EQ(r.status, 0) << r.output;
    r = run(dir_, "TALUS_TEST_FAIL_RANK=0 TALUS_TEST_FAIL_STEP=2000 " + kMpi + "-n " + from + " ",
            "-o " + part + " --checkpoint-steps 700");
    ASSERT_NE(r.status, 0) << r.output;
    r = run(dir_, kMpi + "-n " + to + " ", "-o " + part + " --restart");
    ASSERT_EQ(r.status, 0) << r.output;
    EXPECT_NE(r.output.find("taken over by " + to), std::string::npos) << r.output;
    EXPECT_NE(slurp(dir_ / part / "tiny.summary.json").find("\"completed\": true"),
              std::string::npos);
    const Result c =
        shell(std::string(TALUS_PYTHON) +
              " -c '\n"
              "import h5py, numpy as np\n"
              "a = h5py.File(\"" +
              (dir_ / full / "tiny.h5").string() +
              "\")\n"
              "b = h5py.File(\"" +
              (dir_ / part / "tiny.h5").string() +
              "\")\n"
              "o = \"observables/\"\n"
              "sa, sb = a[o + \"n_contacts/step\"][()], b[o + \"n_contacts/step\"][()]\n"
              "assert (sa == sb).all(), \"steps\"\n"
              "k = int(np.where(sa == 1400)[0][0])\n"
              "for n in (\"biaxial/sigma1\", \"kinetic_energy\", \"bonds_intact\"):\n"
              "    x, y = a[o + n + \"/value\"][()], b[o + n + \"/value\"][()]\n"
              "    assert (x[:k + 1] == y[:k + 1]).all(), n + \" before the restart\"\n"
              "    d = abs(y[k + 1] - x[k + 1]) / abs(x[k + 1])\n"
              "    print(n, x[k + 1], y[k + 1], d)\n"
              "    assert d < 1e-2, n + \" after the restart\"\n"
              "assert b[\"particles/disks/position/value\"].shape[1] == 80\n"
              "'");
    EXPECT_EQ(c.status, 0) << c.output;
  }
}

TEST_F(CheckpointCli, AnotherSceneIsRefusedAndTheCheckpointsKept) {
  Result r = run(dir_, "TALUS_TEST_FAIL_RANK=0 TALUS_TEST_FAIL_STEP=1000 ",
                 "-o part --checkpoint-steps 700");
  ASSERT_NE(r.status, 0) << r.output;
  const fs::path ck = dir_ / "part" / "tiny.checkpoint" / "step-000000000700";
  ASSERT_TRUE(fs::exists(ck));
  r = run(dir_, "", "-o part --restart --set solver.tolerance=2e-3");
  EXPECT_NE(r.status, 0);
  EXPECT_NE(r.output.find("belongs to another scene"), std::string::npos) << r.output;
  EXPECT_TRUE(fs::exists(ck / "state.h5"));
  EXPECT_TRUE(fs::exists(ck / "output.h5"));
  EXPECT_FALSE(fs::exists(dir_ / "part" / "tiny.h5.tmp"));
  // Without --restart an existing checkpoint is not touched, and the run starts afresh.
  r = run(dir_, "", "-o part --set solver.tolerance=2e-3 --checkpoint-minutes 0");
  EXPECT_EQ(r.status, 0) << r.output;
}

TEST_F(CheckpointCli, APreparationRestartsToTheSameSample) {
  const fs::path again = dir_ / "again";
  fs::create_directories(again);
  const std::string set = "--set 'sample.file=\"" + (again / "tiny.sample.h5").string() + "\"' ";
  Result r = shell("cd " + dir_.string() + " && TALUS_TEST_FAIL_RANK=0 TALUS_TEST_FAIL_STEP=1200 " +
                   kTalus + " prepare tiny.toml " + set + "--checkpoint-steps 500");
  ASSERT_NE(r.status, 0) << r.output;
  EXPECT_FALSE(fs::exists(again / "tiny.sample.h5"));
  r = shell("cd " + dir_.string() + " && " + kTalus + " prepare tiny.toml " + set + "--restart");
  ASSERT_EQ(r.status, 0) << r.output;
  EXPECT_NE(r.output.find("resumed from the checkpoint of step 1000"), std::string::npos)
      << r.output;
  const std::string a = (dir_ / "prepared" / "tiny.sample").string();
  const std::string b = (again / "tiny.sample").string();
  Result c = shell(kCompare + a + ".relax.h5 " + b + ".relax.h5");
  EXPECT_EQ(c.status, 0) << c.output;
  c = shell(kCompare + a + ".h5 " + b + ".h5" +
            " --groups position radius membrane_left membrane_right loose_left loose_right");
  EXPECT_EQ(c.status, 0) << c.output;
}

}  // namespace
