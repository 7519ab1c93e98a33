// The NLGS trace of a saved problem reports the residual of its impulses: the residual it
// measures (and saves with the solution) is the one recomputed from the saved impulses with
// the velocities they give. The sweeps update the velocities incrementally; without
// rebuilding them at the sample points their round-off accumulates and the measured residual
// falls far below the impulses' own (on this problem after 300 000 sweeps 6.6e-17 reported
// against 2.4e-13; on the biaxial study problem 3.9e-16 against 7.3e-10).
#include <gtest/gtest.h>
#include <mpi.h>

#include "talus/problem/contact_problem.hpp"
#include "talus/problem/problem_file.hpp"
#include "talus/problem/trace.hpp"

TEST(TraceNlgs, ReportedResidualIsThatOfTheSavedImpulses) {
  int initialized = 0;
  MPI_Initialized(&initialized);
  if (!initialized) GTEST_SKIP() << "MPI not initialised (test_h5md_writer.cpp's environment)";
  using namespace talus::problem;
  ContactProblem p = read_problem(TALUS_SOURCE_DIR "/tests/data/column.problem1500.h5");
  for (auto& c : p.contacts) c.rn = c.rt = c.rs = 0;  // cold start
  TraceSettings s;
  s.max_iterations = 300000;  // about 3 s
  s.tolerance = 1e-17;        // not reached: every sweep is done
  s.max_seconds = 600;
  const TraceResult r = trace_nlgs(p, nullptr, NlgsVariant{}, s, MPI_COMM_SELF);
  ASSERT_FALSE(r.points.empty());
  const talus::Real reported = r.points.back().error.residual;
  std::vector<talus::contacts::ContactSolve> cs = p.contacts;
  for (std::size_t k = 0; k < cs.size(); ++k) {
    cs[k].rn = r.solution.rn[k];
    cs[k].rt = r.solution.rt[k];
    cs[k].rs = r.solution.rs[k];
  }
  const talus::Real own = errors(p, cs, start_bodies(p, cs), zero_solution(p)).residual;
  EXPECT_LT(own, 1e-13);
  EXPECT_NEAR(reported, own, 0.01 * own + 1e-16) << "reported " << reported << ", own " << own;
  EXPECT_EQ(r.solution.residual, reported);
}
