// The MPI environment: initialised once by the executable (RAII), it tells the logger this
// rank's number. Tests and tools that need MPI create one too.
#pragma once

#include <mpi.h>

#include <cstdint>
#include <string>
#include <vector>

namespace talus::parallel {

class Environment {
 public:
  /// Initialises MPI if nobody has; finalises it in the destructor only if it initialised it.
  Environment(int* argc, char*** argv);
  ~Environment();
  Environment(const Environment&) = delete;
  Environment& operator=(const Environment&) = delete;

  int rank() const { return rank_; }
  int size() const { return size_; }
  MPI_Comm comm() const { return MPI_COMM_WORLD; }
  /// Ends every rank of the job at once (a failure only this rank saw). Never returns.
  [[noreturn]] static void abort(int status);

 private:
  bool owns_ = false;
  int rank_ = 0, size_ = 1;
};

/// The communicator type, for the modules that hold or pass on a communicator without calling
/// MPI themselves (only the modules of TALUS_MPI_MODULES in CMakeLists.txt call MPI).
using Comm = MPI_Comm;
/// No communicator (a command that runs without MPI is handed it).
inline Comm no_comm() {
  return MPI_COMM_NULL;
}
/// This rank's number in `comm`, and the number of ranks of `comm`.
int rank(Comm comm);
int size(Comm comm);

/// Logical AND of `ok` over all ranks (collective).
bool all_ok(bool ok, MPI_Comm comm);
/// Sum over ranks (collective).
double sum(double value, MPI_Comm comm);
long long sum(long long value, MPI_Comm comm);
/// Maximum over ranks (collective).
double max(double value, MPI_Comm comm);
/// Element-wise reductions of `n` values over the ranks, in place: every rank gets the result
/// (collective).
void sum_in_place(double* values, int n, Comm comm);
void sum_in_place(int* values, int n, Comm comm);
void min_in_place(int* values, int n, Comm comm);
void max_in_place(double* values, int n, Comm comm);
void max_in_place(int* values, int n, Comm comm);
/// Rank 0's `n` values, or its string, on every rank (collective).
void broadcast(int* values, int n, Comm comm);
void broadcast(std::string& text, Comm comm);
/// Replaces `values` by the concatenation of every rank's, in rank order (collective).
void all_gather(std::vector<std::int64_t>& values, Comm comm);

}  // namespace talus::parallel
