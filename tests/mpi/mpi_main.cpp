// main of the MPI suite: every rank runs every test; only rank 0 prints gtest's output (the
// other ranks print just their failed assertions, tagged with the rank). The exit status is
// the same on every rank: non-zero if any rank failed. An exception escaping a test on one
// rank aborts the whole job (MPI_Abort) rather than leaving the other ranks waiting in a
// collective.
#include <gtest/gtest.h>
#include <mpi.h>

#include <cstdio>
#include <exception>
#include <string>

#include "talus/parallel/environment.hpp"

namespace {

/// On ranks other than 0: failed assertions only, to stderr, with the rank.
class FailurePrinter : public ::testing::EmptyTestEventListener {
 public:
  explicit FailurePrinter(int rank) : rank_(rank) {}
  // The test's name is kept from OnTestStart: asking gtest for it inside OnTestPartResult
  // would take a lock gtest already holds there (a deadlock).
  void OnTestStart(const ::testing::TestInfo& info) override {
    test_ = std::string(info.test_suite_name()) + "." + info.name();
  }
  void OnTestPartResult(const ::testing::TestPartResult& result) override {
    if (!result.failed()) return;
    std::fprintf(stderr, "[rank %d] %s: %s:%d: failure\n%s\n", rank_, test_.c_str(),
                 result.file_name() ? result.file_name() : "?", result.line_number(),
                 result.message());
  }

 private:
  int rank_;
  std::string test_;
};

[[noreturn]] void abort_job(int rank, const char* what) {
  std::fprintf(stderr, "[rank %d] exception escaped a test: %s; aborting all ranks\n", rank, what);
  std::fflush(stderr);
  talus::parallel::Environment::abort(3);
}

}  // namespace

int main(int argc, char** argv) {
  int status = 0;
  {
    talus::parallel::Environment env(&argc, &argv);
    ::testing::InitGoogleTest(&argc, argv);
    // Let exceptions out of the tests, so that the catch below sees them (gtest would
    // otherwise record a failure and go on to the next test, out of step with the other ranks).
    GTEST_FLAG_SET(catch_exceptions, false);
    ::testing::TestEventListeners& listeners = ::testing::UnitTest::GetInstance()->listeners();
    if (env.rank() != 0) {
      delete listeners.Release(listeners.default_result_printer());
      listeners.Append(new FailurePrinter(env.rank()));
    }
    int failed = 0;
    try {
      failed = RUN_ALL_TESTS() != 0 ? 1 : 0;
    } catch (const std::exception& e) {
      abort_job(env.rank(), e.what());
    } catch (...) {
      abort_job(env.rank(), "unknown exception");
    }
    int failed_ranks = 0;
    MPI_Allreduce(&failed, &failed_ranks, 1, MPI_INT, MPI_SUM, env.comm());
    if (failed_ranks > 0 && env.rank() == 0)
      std::fprintf(stderr, "talus_mpi_tests: failures on %d of %d ranks (see above)\n",
                   failed_ranks, env.size());
    status = failed_ranks > 0 ? 1 : 0;
  }
  return status;
}
