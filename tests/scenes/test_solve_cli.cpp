// Saved contact problems end to end: `talus run --save-problem` on a small frictional column,
// then `talus solve` with the serial NLGS, the parallel DDM-NLGS (2 and 4 ranks) and the
// PETSc/Tao solver, against each other; and the errors users get for bad input.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include "shell.hpp"
#include "talus/core/build_info.hpp"
#include "talus/problem/problem_file.hpp"

namespace fs = std::filesystem;
using talus_test::shell;

namespace {

const std::string kTalus = TALUS_BINARY;
const std::string kEnv =
    "OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 "
    "OMPI_MCA_rmaps_base_oversubscribe=1 ";

std::string mpi(int n) {
  std::ostringstream os;
  os << kEnv << "mpiexec -n " << n << " --bind-to none " << kTalus;
  return os.str();
}

/// The last row of a trace CSV, by column name.
std::map<std::string, std::string> last_row(const fs::path& csv) {
  std::ifstream f(csv);
  std::string header, line, last;
  std::getline(f, header);
  while (std::getline(f, line))
    if (!line.empty()) last = line;
  std::map<std::string, std::string> out;
  std::stringstream h(header), v(last);
  std::string key, val;
  while (std::getline(h, key, ',') && std::getline(v, val, ',')) out[key] = val;
  return out;
}

double num(const std::map<std::string, std::string>& row, const std::string& key) {
  const auto it = row.find(key);
  return it == row.end() ? std::nan("") : std::stod(it->second);
}

/// The trace without its time column (for bit-reproducibility checks).
std::string without_seconds(const fs::path& csv) {
  std::ifstream f(csv);
  std::string line, out;
  while (std::getline(f, line)) {
    std::stringstream s(line);
    std::string cell;
    int col = 0;
    while (std::getline(s, cell, ',')) {
      if (col++ != 5) out += cell + ",";
    }
    out += "\n";
  }
  return out;
}

class SolveCli : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new fs::path(talus_test::scratch("solve", "shared"));
    const auto r = shell(kTalus + " run " TALUS_SOURCE_DIR "/tests/data/problem_column.toml -o " +
                         dir_->string() + " --save-problem 1500 -q");
    ASSERT_EQ(r.status, 0) << r.output;
    run_problem_ = new std::string((*dir_ / "column.problem1500.h5").string());
    // The solver tests use a fixed copy of that step's problem (tests/data/
    // column.problem1500.h5, written by this run at commit c5828ac), not this run's: a change
    // of round-off changes the trajectory, and some steps' problems are much harder than
    // others (the one of this run since the reciprocals of 2026-12-16 stalls near 2e-8).
    problem_ = new std::string(TALUS_SOURCE_DIR "/tests/data/column.problem1500.h5");
    // References: the frictional problem by NLGS from a cold start, the frictionless one too.
    const auto a = shell(kTalus + " solve " + *problem_ + " --start cold --save-solution " +
                         (*dir_ / "ref.h5").string());
    ASSERT_EQ(a.status, 0) << a.output;
    ASSERT_NE(a.output.find("converged after"), std::string::npos) << a.output;
    const auto b = shell(kTalus + " solve " + *problem_ + " --start cold --frictionless " +
                         "--save-solution " + (*dir_ / "fref.h5").string());
    ASSERT_EQ(b.status, 0) << b.output;
  }
  static void TearDownTestSuite() {
    delete dir_;
    delete problem_;
    delete run_problem_;
  }
  static fs::path* dir_;
  static std::string* problem_;
  static std::string* run_problem_;
};
fs::path* SolveCli::dir_ = nullptr;
std::string* SolveCli::problem_ = nullptr;
std::string* SolveCli::run_problem_ = nullptr;

TEST_F(SolveCli, SavedProblemIsTheRunsStep) {
  ASSERT_TRUE(fs::exists(*run_problem_));
  // Re-solving from the saved warm start: the run's own solve stopped at the thesis
  // criterion (sum_n 1e-4), so the warm start is close to, but not at, a solution.
  const fs::path t = *dir_ / "warm.csv";
  const auto r = shell(kTalus + " solve " + *run_problem_ + " --trace " + t.string() +
                       " --max-iterations 1 --overwrite");
  ASSERT_EQ(r.status, 0) << r.output;
  const auto row = last_row(t);
  EXPECT_LT(num(row, "residual"), 0.1);
  EXPECT_GT(num(row, "residual"), 1e-10);
}

TEST_F(SolveCli, SerialOrdersConvergeToTheTolerance) {
  for (const std::string method : {"nlgs", "shuffled", "relaxed"}) {
    const fs::path t = *dir_ / (method + ".csv");
    const auto r = shell(kTalus + " solve " + *problem_ + " --start cold --method " + method +
                         " --tolerance 1e-9 --reference " + (*dir_ / "ref.h5").string() +
                         " --trace " + t.string() + " --overwrite");
    ASSERT_EQ(r.status, 0) << method << ": " << r.output;
    EXPECT_NE(r.output.find("converged after"), std::string::npos) << r.output;
    const auto row = last_row(t);
    EXPECT_LT(num(row, "residual"), 1e-9) << method;
    // Friction makes the solution non-unique: different orders reach different solutions,
    // close to the reference but not at it.
    EXPECT_LT(num(row, "velocity_error"), 0.05) << method;
  }
}

TEST_F(SolveCli, DdmAndTaoAgreeWithNlgsOnTheFrictionlessProblem) {
  // Without friction the velocities are unique: every solver must find the same ones.
  const std::string ref = (*dir_ / "fref.h5").string();
  struct Case {
    std::string launcher, method, name;
  };
  const std::vector<Case> cases = {
      {kTalus, "nlgs", "serial"}, {mpi(2), "nlgs", "ddm2"}, {mpi(4), "nlgs", "ddm4"},
      {kTalus, "tao", "tao1"},    {mpi(2), "tao", "tao2"},
  };
  for (const Case& c : cases) {
    if (c.method == "tao" && !talus::have_petsc()) continue;
    const fs::path t = *dir_ / ("fl_" + c.name + ".csv");
    const auto r = shell(c.launcher + " solve " + *problem_ + " --start cold --frictionless " +
                         "--method " + c.method + " --tolerance 1e-11 --reference " + ref +
                         " --trace " + t.string() + " --overwrite");
    ASSERT_EQ(r.status, 0) << c.name << ": " << r.output;
    const auto row = last_row(t);
    EXPECT_LT(num(row, "residual"), 1e-10) << c.name;
    EXPECT_LT(num(row, "velocity_error"), 1e-7) << c.name;
    EXPECT_LT(num(row, "impulse_error"), 1e-6) << c.name;
    EXPECT_LT(num(row, "gluing"), 1e-10) << c.name;
  }
}

TEST_F(SolveCli, TaoTrescaCheckConfirmsTheFrictionalReference) {
  if (!talus::have_petsc()) GTEST_SKIP() << "built without PETSc";
  // The Tresca QP with the reference's normal impulses as bounds has the reference's
  // velocities if (and, for the check to mean anything, only if) the reference solves the
  // Coulomb problem: bounds from another solution (the frictionless one) must miss them.
  const std::string ref = (*dir_ / "ref.h5").string();
  double diff[2] = {0, 0};
  const std::string bounds[2] = {ref, (*dir_ / "fref.h5").string()};
  for (int k = 0; k < 2; ++k) {
    const fs::path t = *dir_ / ("tresca_" + std::to_string(k) + ".csv");
    const auto r = shell(kTalus + " solve " + *problem_ +
                         " --start cold --method tao --tao-type blmvm --tresca-bounds " +
                         bounds[k] + " --reference " + ref + " --tolerance 1e-12 " +
                         "--max-iterations 5000 --trace " + t.string() + " --overwrite");
    ASSERT_EQ(r.status, 0) << r.output;
    diff[k] = num(last_row(t), "velocity_error");
  }
  EXPECT_LT(diff[0], 1e-5);
  EXPECT_GT(diff[1], 1e-2);
}

TEST_F(SolveCli, TaoTrescaCheckSolvesItsQpToTheTolerance) {
  if (!talus::have_petsc()) GTEST_SKIP() << "built without PETSc";
  // The Tresca check stops on the natural-map residual of its own QP and says so. It used
  // to test the Coulomb residual of Tao's impulses instead, which that QP does not fix (1e-2
  // here): it never converged, ran to its caps and asked Tao for a projected gradient below
  // round-off. With the Jacobi scaling (the default) BLMVM brings the QP residual below 1e-9
  // in 1400 (1 rank) and 14 000 (2 ranks) iterations; the velocities agree with the NLGS
  // reference's (residual 8.4e-11) to 2.2e-7 and 1.4e-7 (measured 2026-12-16). Asked for
  // 1e-8: BLMVM's line search can end anywhere near 1e-9 (1.56e-9 at 2 ranks against the
  // reference of 2026-12-18, whose velocities are rebuilt from its impulses).
  const std::string ref = (*dir_ / "ref.h5").string();
  for (const int n : {1, 2}) {
    const fs::path t = *dir_ / ("tresca_qp_" + std::to_string(n) + ".csv");
    const auto r = shell((n == 1 ? kTalus : mpi(n)) + " solve " + *problem_ +
                         " --start cold --method tao --tao-type blmvm --tresca-bounds " + ref +
                         " --reference " + ref + " --tolerance 1e-8 --max-iterations 50000" +
                         " --trace " + t.string() + " --overwrite");
    ASSERT_EQ(r.status, 0) << r.output;
    EXPECT_NE(r.output.find("solve: converged"), std::string::npos) << r.output;
    const std::string key = "bound-constrained QP residual ";
    const auto at = r.output.find(key);
    ASSERT_NE(at, std::string::npos) << r.output;
    EXPECT_LT(std::stod(r.output.substr(at + key.size())), 1e-8) << r.output;
    EXPECT_LT(num(last_row(t), "velocity_error"), 1e-6) << n << " ranks: " << r.output;
  }
}

TEST_F(SolveCli, InteriorPointTrescaCheckAgreesWithTheNlgsReferenceToRoundOff) {
  if (!talus::have_petsc()) GTEST_SKIP() << "built without PETSc";
  // BQPIP (interior point, Newton systems by MUMPS's Cholesky factorisation, the fixed
  // variables removed, the infinite bounds made finite) on the Tresca QP with the bounds of
  // a tight NLGS reference (residual 3.6e-14, 73 000 sweeps): its velocities must be the
  // reference's to far better than BLMVM's 1e-7. Measured 2026-12-18: the QP residual
  // falls below 1e-10 after about 80 iterations and levels off at 1.9e-11 (1 rank) or
  // 2-5e-11 (2 ranks, MUMPS's sums in another order); velocities 0.9-2.4e-9 from the
  // reference's.
  const std::string ref = (*dir_ / "ref13.h5").string();
  const auto a = shell(kTalus + " solve " + *problem_ + " --start cold --tolerance 1e-13 " +
                       "--max-iterations 10000000 --save-solution " + ref + " --overwrite");
  ASSERT_EQ(a.status, 0) << a.output;
  ASSERT_NE(a.output.find("converged after"), std::string::npos) << a.output;
  for (const int n : {1, 2}) {
    const fs::path t = *dir_ / ("tresca_ip_" + std::to_string(n) + ".csv");
    const auto r =
        shell((n == 1 ? kTalus : mpi(n)) + " solve " + *problem_ +
              " --start cold --method tao --tao-type bqpip --tresca-bounds " + ref +
              " --reference " + ref + " --tolerance 1e-10 --trace " + t.string() + " --overwrite");
    ASSERT_EQ(r.status, 0) << r.output;
    EXPECT_NE(r.output.find("solve: converged"), std::string::npos) << r.output;
    const std::string key = "bound-constrained QP residual ";
    const auto at = r.output.find(key);
    ASSERT_NE(at, std::string::npos) << r.output;
    // The solve stops when this residual is below 1e-10; the line prints it with 3
    // significant digits, so 9.996e-11 reads "1e-10" (seen once under load).
    EXPECT_LE(std::stod(r.output.substr(at + key.size())), 1e-10) << r.output;
    // The finite stand-ins for the infinite bounds are far from the solution.
    const std::string use = "of which the solution uses ";
    const auto u = r.output.find(use);
    ASSERT_NE(u, std::string::npos) << r.output;
    EXPECT_LT(std::stod(r.output.substr(u + use.size())), 0.01) << r.output;
    EXPECT_LT(num(last_row(t), "velocity_error"), 1e-8) << n << " ranks: " << r.output;
  }
}

TEST_F(SolveCli, RestartFromASavedSolutionContinuesTheSolveBitForBit) {
  // With the velocities rebuilt from the impulses after every sweep (--rebuild-every 1) the
  // impulses are the whole state of the sweeps, so 180 sweeps, then 120 more from the
  // saved solution (--start SOL.h5), must end exactly where 300 sweeps in one go end, at 1,
  // 2 and 4 ranks.
  const talus::problem::ContactProblem p = talus::problem::read_problem(*problem_);
  for (const int n : {1, 2, 4}) {
    const std::string tag = std::to_string(n);
    const std::string run = (n == 1 ? kTalus : mpi(n)) + " solve " + *problem_ +
                            " --rebuild-every 1 --tolerance 1e-300 --overwrite ";
    const fs::path whole = *dir_ / ("whole_" + tag + ".h5");
    const fs::path first = *dir_ / ("first_" + tag + ".h5");
    const fs::path second = *dir_ / ("second_" + tag + ".h5");
    auto r = shell(run + "--start cold --max-iterations 300 --save-solution " + whole.string());
    ASSERT_EQ(r.status, 0) << r.output;
    r = shell(run + "--start cold --max-iterations 180 --save-solution " + first.string());
    ASSERT_EQ(r.status, 0) << r.output;
    r = shell(run + "--start " + first.string() + " --max-iterations 120 --save-solution " +
              second.string());
    ASSERT_EQ(r.status, 0) << r.output;
    EXPECT_NE(r.output.find("start from " + first.string()), std::string::npos) << r.output;
    const talus::problem::Solution a = talus::problem::read_solution(whole.string(), p);
    const talus::problem::Solution b = talus::problem::read_solution(second.string(), p);
    const talus::problem::Solution c = talus::problem::read_solution(first.string(), p);
    EXPECT_EQ(a.rn, b.rn) << n << " ranks";
    EXPECT_EQ(a.rt, b.rt) << n << " ranks";
    EXPECT_NE(a.rn, c.rn) << "the second part must have changed the impulses";
    EXPECT_EQ(a.residual, b.residual) << n << " ranks";
  }
  // A solution of another problem (step 10 of the column run: fewer contacts) is refused,
  // naming the file.
  const fs::path early = *dir_ / "early";
  auto r = shell(kTalus + " run " TALUS_SOURCE_DIR "/tests/data/problem_column.toml -o " +
                 early.string() + " --save-problem 10 --set solver.steps=10 -q --overwrite");
  ASSERT_EQ(r.status, 0) << r.output;
  const std::string early_problem = (early / "column.problem10.h5").string();
  ASSERT_NE(talus::problem::read_problem(early_problem).n_contacts(), p.n_contacts());
  const fs::path other = *dir_ / "other.h5";
  r = shell(kTalus + " solve " + early_problem + " --max-iterations 5 --save-solution " +
            other.string() + " --overwrite");
  ASSERT_EQ(r.status, 0) << r.output;
  r = shell(kTalus + " solve " + *problem_ + " --start " + other.string() + " --max-iterations 5");
  EXPECT_EQ(r.status, 2) << r.output;
  EXPECT_NE(r.output.find("other.h5"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("does not fit the problem"), std::string::npos) << r.output;
  r = shell(kTalus + " solve " + *problem_ + " --start " + (*dir_ / "missing.h5").string());
  EXPECT_EQ(r.status, 2) << r.output;
  EXPECT_NE(r.output.find("missing.h5 not found"), std::string::npos) << r.output;
}

TEST_F(SolveCli, DdmTwoRanksIsBitReproducibleAndConverges) {
  std::string traces[2];
  for (int k = 0; k < 2; ++k) {
    const fs::path t = *dir_ / ("ddm2_" + std::to_string(k) + ".csv");
    const auto r =
        shell(mpi(2) + " solve " + *problem_ + " --start cold --tolerance 1e-9 " + "--reference " +
              (*dir_ / "ref.h5").string() + " --trace " + t.string() + " --overwrite");
    ASSERT_EQ(r.status, 0) << r.output;
    traces[k] = without_seconds(t);
    const auto row = last_row(t);
    EXPECT_LT(num(row, "residual"), 1e-9);
    EXPECT_LT(num(row, "gluing"), 1e-9);
    EXPECT_LT(num(row, "velocity_error"), 0.05);
  }
  EXPECT_EQ(traces[0], traces[1]);
}

TEST_F(SolveCli, BadInputIsRefusedWithClearMessages) {
  // A missing problem file.
  auto r = shell(kTalus + " solve " + (*dir_ / "nope.h5").string());
  EXPECT_EQ(r.status, 2);
  EXPECT_NE(r.output.find("nope.h5 not found"), std::string::npos) << r.output;
  // A run's output file is not a problem.
  r = shell(kTalus + " solve " + (*dir_ / "column.h5").string());
  EXPECT_EQ(r.status, 2);
  EXPECT_NE(r.output.find("not a valid talus contact problem"), std::string::npos) << r.output;
  // A reference of another problem (the frictionless solution fits: same sizes; a solution
  // file given as the problem does not).
  r = shell(kTalus + " solve " + (*dir_ / "ref.h5").string());
  EXPECT_EQ(r.status, 2);
  EXPECT_NE(r.output.find("not a valid talus contact problem"), std::string::npos) << r.output;
  // An existing trace is not replaced without --overwrite, and is left as it was.
  const fs::path keep = *dir_ / "keep.csv";
  std::ofstream(keep) << "mine\n";
  r = shell(kTalus + " solve " + *problem_ + " --trace " + keep.string());
  EXPECT_EQ(r.status, 2);
  EXPECT_NE(r.output.find("--overwrite"), std::string::npos) << r.output;
  std::ifstream k(keep);
  std::string content;
  std::getline(k, content);
  EXPECT_EQ(content, "mine");
  // Unknown method, bad numbers.
  EXPECT_EQ(shell(kTalus + " solve " + *problem_ + " --method magic").status, 2);
  EXPECT_EQ(shell(kTalus + " solve " + *problem_ + " --omega 2.5").status, 2);
  r = shell(kTalus + " solve " + *problem_ + " --method tao --tao-scaling diag");
  EXPECT_EQ(r.status, 2);
  EXPECT_NE(r.output.find("--tao-scaling: needs jacobi or none"), std::string::npos) << r.output;
  // --save-problem needs a serial run, and a step the run reaches.
  const fs::path out = *dir_ / "par";
  r = shell(mpi(2) + " run " TALUS_SOURCE_DIR "/tests/data/problem_column.toml -o " + out.string() +
            " --save-problem 10 --set solver.steps=20");
  EXPECT_EQ(r.status, 2);
  EXPECT_NE(r.output.find("needs a serial run"), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(out / "column.h5"));
  r = shell(kTalus + " run " TALUS_SOURCE_DIR "/tests/data/problem_column.toml -o " + out.string() +
            " --save-problem 30 --set solver.steps=20");
  EXPECT_EQ(r.status, 2);
  EXPECT_NE(r.output.find("step 30 is not in 1..20"), std::string::npos) << r.output;
  r = shell(kTalus + " run " TALUS_SOURCE_DIR "/tests/data/problem_column.toml -o " + out.string() +
            " --save-problem 0");
  EXPECT_EQ(r.status, 2);
}

}  // namespace
