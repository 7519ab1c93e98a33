// Output paths longer than Open MPI's fixed buffers: Linux allows 4096 characters, and a run
// into a folder whose absolute path has more than 300 completes at 1 and 2 ranks with its
// files in place (Open MPI 4.1's `lockedfile` shared-file-pointer component aborted
// MPI_File_open from about 245: src/parallel/environment.cpp excludes it).
#include <gtest/gtest.h>

#include <filesystem>
#include <string>

#include "shell.hpp"

namespace fs = std::filesystem;

namespace {

using talus_test::Result;
using talus_test::shell;

const std::string kSmall = std::string(TALUS_SOURCE_DIR) + "/input/small.toml";

/// A folder (not created) below the test's scratch folder whose absolute path is longer than
/// 300 characters, in parts of at most 120 (a name may not exceed 255).
fs::path long_folder(const std::string& name) {
  fs::path d = talus_test::scratch("longpath", name);
  d /= std::string(120, 'a');
  d /= std::string(120, 'b');
  d /= std::string(80, 'c');
  return d;
}

Result run_into(const fs::path& out, int ranks, const std::string& env = "") {
  return shell(env + talus_test::kMpi + "-n " + std::to_string(ranks) + " " + TALUS_BINARY +
               " run " + kSmall + " -o " + out.string() +
               " --set solver.steps=5 --set output.frame_every=5");
}

}  // namespace

TEST(LongPathCli, RunIntoAPathOfMoreThan300CharactersAtOneAndTwoRanks) {
  for (int ranks : {1, 2}) {
    const fs::path out = long_folder("ranks" + std::to_string(ranks)) / "out";
    ASSERT_GT(fs::absolute(out).string().size(), 300u);
    const Result r = run_into(out, ranks);
    ASSERT_EQ(r.status, 0) << ranks << " ranks, " << out.string().size() << " characters:\n"
                           << r.output;
    for (const char* file : {"small.h5", "small.xdmf"}) {
      EXPECT_TRUE(fs::is_regular_file(out / file)) << ranks << " ranks: no " << file;
      EXPECT_GT(fs::file_size(out / file), 0u) << ranks << " ranks: " << file;
    }
    EXPECT_FALSE(fs::exists(out / "small.h5.tmp")) << ranks << " ranks";
    const Result check = shell(std::string(TALUS_PYTHON) + " " + TALUS_SOURCE_DIR +
                               "/tools/check_output.py " + (out / "small.h5").string());
    EXPECT_EQ(check.status, 0) << ranks << " ranks:\n" << check.output;
  }
}

TEST(LongPathCli, AUsersOwnSharedFilePointerChoiceIsKept) {
  // talus excludes `lockedfile` only when the user has not chosen: asked for explicitly, it is
  // used, and this Open MPI's component then fails on the long path (where it does not, there
  // is nothing to show).
  const fs::path out = long_folder("user") / "out";
  const Result r = run_into(out, 1, "OMPI_MCA_sharedfp=lockedfile ");
  if (r.status == 0) GTEST_SKIP() << "this Open MPI's lockedfile component takes long paths";
  EXPECT_NE(r.status, 0);
  // The default (no choice) into the same folder works.
  const Result ok = run_into(out, 1);
  EXPECT_EQ(ok.status, 0) << ok.output;
}
