// The talus executable under mpiexec: a fixed rank count gives identical output files, and
// a failure on one rank ends every rank with a non-zero status, without a hang and without
// leaving a partial file.
#include <gtest/gtest.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>

#include "shell.hpp"

namespace fs = std::filesystem;

namespace {

using talus_test::Result;
using talus_test::shell;

const std::string kMpi =
    "OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 "
    "OMPI_MCA_rmaps_base_oversubscribe=1 timeout 240 mpiexec ";

fs::path scratch(const std::string& name) {
  return talus_test::scratch("pcli", name);
}

const std::string kSmall = std::string(TALUS_SOURCE_DIR) + "/input/small.toml";

}  // namespace

TEST(ParallelCli, TwoRunsAtTwoRanksWriteIdenticalFiles) {
  const fs::path dir = scratch("repro");
  for (const char* out : {"a", "b"}) {
    const Result r =
        shell(kMpi + "-n 2 " + TALUS_BINARY + " run " + kSmall + " -o " + (dir / out).string() +
              " --set solver.steps=300 --set output.frame_every=50");
    ASSERT_EQ(r.status, 0) << r.output;
  }
  const Result cmp =
      shell(std::string(TALUS_PYTHON) + " " + TALUS_SOURCE_DIR + "/tools/compare_runs.py " +
            (dir / "a" / "small.h5").string() + " " + (dir / "b" / "small.h5").string());
  EXPECT_EQ(cmp.status, 0) << cmp.output;
}

TEST(ParallelCli, OneTwoAndFourRanksWriteTheSameFile) {
  // Over a short run the trajectories stay within the solver tolerance of each other (they
  // drift apart later, as any two runs that differ by round-off do); particles, observables
  // and contacts (in global key order) then agree dataset by dataset.
  const fs::path dir = scratch("ranks");
  for (const char* n : {"1", "2", "4"}) {
    const Result r = shell(kMpi + "-n " + n + " " + TALUS_BINARY + " run " + kSmall + " -o " +
                           (dir / n).string() +
                           " --set solver.steps=40 --set solver.tolerance=1e-9"
                           " --set 'solver.criterion=\"residual\"' --set output.frame_every=20");
    ASSERT_EQ(r.status, 0) << r.output;
  }
  for (const char* n : {"2", "4"}) {
    const Result cmp = shell(std::string(TALUS_PYTHON) + " " + TALUS_SOURCE_DIR +
                             "/tools/compare_runs.py " + (dir / "1" / "small.h5").string() + " " +
                             (dir / n / "small.h5").string() + " --rtol 1e-6 --atol 1e-9");
    EXPECT_EQ(cmp.status, 0) << n << " ranks:\n" << cmp.output;
  }
}

TEST(ParallelCli, FailureOnOneRankEndsTheJob) {
  const fs::path dir = scratch("fail");
  const Result r = shell("TALUS_TEST_FAIL_RANK=1 TALUS_TEST_FAIL_STEP=20 " + kMpi + "-n 2 " +
                         TALUS_BINARY + " run " + kSmall + " -o " + (dir / "out").string());
  EXPECT_NE(r.status, 0) << r.output;
  EXPECT_NE(r.status, 124) << "the job hung until the timeout\n" << r.output;
  EXPECT_NE(r.output.find("injected failure on rank 1"), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(dir / "out" / "small.h5"));
  EXPECT_FALSE(fs::exists(dir / "out" / "small.h5.tmp"));
}
