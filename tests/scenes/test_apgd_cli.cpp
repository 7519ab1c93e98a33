// solver.method = "apgd" and `talus solve --method apgd` end to end: a short run of the small
// column with APGD, the input errors (criterion, NLGS-only settings, several ranks) and the
// solve of the saved column problem with its trace.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <string>

#include "shell.hpp"

namespace fs = std::filesystem;
using talus_test::shell;

namespace {

const std::string kTalus = TALUS_BINARY;
const std::string kScene = TALUS_SOURCE_DIR "/tests/data/problem_column.toml";
const std::string kApgd = " --set 'solver.method=\"apgd\"' --set 'solver.criterion=\"residual\"'";

}  // namespace

TEST(ApgdCli, ShortRunWithApgdConvergesEveryStep) {
  const fs::path d = talus_test::scratch("apgd", "run");
  const auto r = shell(kTalus + " run " + kScene + " -o " + d.string() + kApgd +
                       " --set solver.steps=300 --set solver.max_sweeps=100000");
  ASSERT_EQ(r.status, 0) << r.output;
  EXPECT_NE(r.output.find("done: 300 steps"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find(" 0 non-converged"), std::string::npos) << r.output;
  EXPECT_EQ(r.output.find("APGD did not converge"), std::string::npos) << r.output;
}

TEST(ApgdCli, InputErrorsNameTheKey) {
  const fs::path d = talus_test::scratch("apgd", "errors");
  // Another criterion than the residual.
  auto r =
      shell(kTalus + " run " + kScene + " -o " + d.string() + " --set 'solver.method=\"apgd\"'");
  EXPECT_EQ(r.status, 2) << r.output;
  EXPECT_NE(r.output.find("solver.criterion"), std::string::npos) << r.output;
  // An NLGS sweep setting.
  r = shell(kTalus + " run " + kScene + " -o " + d.string() + kApgd +
            " --set 'solver.order=\"shuffled\"'");
  EXPECT_EQ(r.status, 2) << r.output;
  EXPECT_NE(r.output.find("solver.order"), std::string::npos) << r.output;
  // An unknown method lists the known ones.
  r = shell(kTalus + " run " + kScene + " -o " + d.string() + " --set 'solver.method=\"cg\"'");
  EXPECT_EQ(r.status, 2) << r.output;
  EXPECT_NE(r.output.find("\"nlgs\", \"apgd\""), std::string::npos) << r.output;
  // Several ranks: refused before anything is written.
  r = shell(talus_test::kMpi + "-n 2 --bind-to none " + kTalus + " run " + kScene + " -o " +
            (d / "mpi").string() + kApgd);
  EXPECT_EQ(r.status, 2) << r.output;
  EXPECT_NE(r.output.find("solver.method = \"apgd\" runs on one rank only"), std::string::npos)
      << r.output;
  EXPECT_FALSE(fs::exists(d / "mpi" / "column.h5"));
}

TEST(ApgdCli, SolveTracesTheSavedColumn) {
  const fs::path d = talus_test::scratch("apgd", "solve");
  const std::string problem = TALUS_SOURCE_DIR "/tests/data/column.problem1500.h5";
  const fs::path trace = d / "apgd.csv";
  auto r = shell(kTalus + " solve " + problem + " --method apgd --tolerance 1e-9 --trace " +
                 trace.string());
  ASSERT_EQ(r.status, 0) << r.output;
  EXPECT_NE(r.output.find("solve: converged"), std::string::npos) << r.output;
  std::ifstream f(trace);
  std::string header, line, last;
  std::getline(f, header);
  EXPECT_EQ(header.rfind("problem,method,ranks,iteration", 0), 0u) << header;
  while (std::getline(f, line))
    if (!line.empty()) last = line;
  EXPECT_NE(last.find(",apgd,1,"), std::string::npos) << last;
  r = shell(talus_test::kMpi + "-n 2 --bind-to none " + kTalus + " solve " + problem +
            " --method apgd");
  EXPECT_EQ(r.status, 2) << r.output;
  EXPECT_NE(r.output.find("--method apgd runs on one rank only"), std::string::npos) << r.output;
}
