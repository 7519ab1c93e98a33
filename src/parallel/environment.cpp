#include "talus/parallel/environment.hpp"

#include <cstdlib>

#include "talus/core/log.hpp"

namespace talus::parallel {

namespace {

/// Open MPI 4.1's `lockedfile` shared-file-pointer component, when it is asked at
/// MPI_File_open (every parallel HDF5 file) whether it can serve the file, builds a name from
/// the file's path into a fixed buffer: a path of about 245 characters or more overflows it and
/// the process aborts (exit 134, tests/scenes/test_long_path_cli.cpp). talus uses no shared
/// file pointer (MPI_File_*_shared, *_ordered), so `lockedfile` is excluded before MPI_Init
/// reads its parameters and `sm` serves the files (long paths work with it). Not `individual`
/// (what remains when `sm` is excluded too): it keeps <file>.data.<rank> and
/// <file>.metadata.<rank> beside the file and leaves them behind when the file's close fails
/// (a full disk: FaultsCli.AFullDiskEnds...). A user's own choice (OMPI_MCA_sharedfp, also
/// what mpirun --mca sharedfp sets) is kept. Other MPI libraries do not define OPEN_MPI.
///
/// Open MPI 4.1's collective-write components `vulcan`, `dynamic` and `dynamic_gen2` (ompio
/// takes vulcan from 3 processes on) print a failed write ("vulcan_write_all: fbtl_pwritev
/// failed", a full disk) and return success: HDF5 goes on writing a file that is not on the
/// disk, and the run fails, if at all, only later at the XDMF. `two_phase` returns the error,
/// so the write that failed stops the run (FaultsCli.AFullDiskEnds... at 3 ranks). A user's
/// own choice (OMPI_MCA_fcoll, mpirun --mca fcoll) is kept.
void choose_open_mpi_io_components() {
#ifdef OPEN_MPI
  setenv("OMPI_MCA_sharedfp", "^lockedfile", /*overwrite=*/0);
  setenv("OMPI_MCA_fcoll", "two_phase", /*overwrite=*/0);
#endif
}

}  // namespace

Environment::Environment(int* argc, char*** argv) {
  int initialised = 0;
  MPI_Initialized(&initialised);
  if (!initialised) {
    choose_open_mpi_io_components();
    MPI_Init(argc, argv);
    owns_ = true;
  }
  MPI_Comm_rank(MPI_COMM_WORLD, &rank_);
  MPI_Comm_size(MPI_COMM_WORLD, &size_);
  log::set_rank(rank_, size_);
}

Environment::~Environment() {
  int finalised = 0;
  MPI_Finalized(&finalised);
  if (owns_ && !finalised) MPI_Finalize();
}

void Environment::abort(int status) {
  MPI_Abort(MPI_COMM_WORLD, status);
  __builtin_unreachable();
}

bool all_ok(bool ok, MPI_Comm comm) {
  int local = ok ? 1 : 0, global = 0;
  MPI_Allreduce(&local, &global, 1, MPI_INT, MPI_MIN, comm);
  return global == 1;
}

double sum(double value, MPI_Comm comm) {
  double out = 0;
  MPI_Allreduce(&value, &out, 1, MPI_DOUBLE, MPI_SUM, comm);
  return out;
}

long long sum(long long value, MPI_Comm comm) {
  long long out = 0;
  MPI_Allreduce(&value, &out, 1, MPI_LONG_LONG, MPI_SUM, comm);
  return out;
}

double max(double value, MPI_Comm comm) {
  double out = 0;
  MPI_Allreduce(&value, &out, 1, MPI_DOUBLE, MPI_MAX, comm);
  return out;
}

int rank(Comm comm) {
  int r = 0;
  MPI_Comm_rank(comm, &r);
  return r;
}

int size(Comm comm) {
  int n = 1;
  MPI_Comm_size(comm, &n);
  return n;
}

void sum_in_place(double* values, int n, Comm comm) {
  MPI_Allreduce(MPI_IN_PLACE, values, n, MPI_DOUBLE, MPI_SUM, comm);
}

void all_gather(std::vector<std::int64_t>& values, Comm comm) {
  int size = 1;
  MPI_Comm_size(comm, &size);
  const int mine = static_cast<int>(values.size());
  std::vector<int> counts(static_cast<std::size_t>(size)), offsets(static_cast<std::size_t>(size));
  MPI_Allgather(&mine, 1, MPI_INT, counts.data(), 1, MPI_INT, comm);
  int total = 0;
  for (int r = 0; r < size; ++r) {
    offsets[static_cast<std::size_t>(r)] = total;
    total += counts[static_cast<std::size_t>(r)];
  }
  std::vector<std::int64_t> all(static_cast<std::size_t>(total));
  MPI_Allgatherv(values.data(), mine, MPI_INT64_T, all.data(), counts.data(), offsets.data(),
                 MPI_INT64_T, comm);
  values = std::move(all);
}

void sum_in_place(int* values, int n, Comm comm) {
  MPI_Allreduce(MPI_IN_PLACE, values, n, MPI_INT, MPI_SUM, comm);
}

void min_in_place(int* values, int n, Comm comm) {
  MPI_Allreduce(MPI_IN_PLACE, values, n, MPI_INT, MPI_MIN, comm);
}

void max_in_place(double* values, int n, Comm comm) {
  MPI_Allreduce(MPI_IN_PLACE, values, n, MPI_DOUBLE, MPI_MAX, comm);
}

void max_in_place(int* values, int n, Comm comm) {
  MPI_Allreduce(MPI_IN_PLACE, values, n, MPI_INT, MPI_MAX, comm);
}

void broadcast(int* values, int n, Comm comm) {
  MPI_Bcast(values, n, MPI_INT, 0, comm);
}

void broadcast(std::string& text, Comm comm) {
  int len = static_cast<int>(text.size());
  MPI_Bcast(&len, 1, MPI_INT, 0, comm);
  text.resize(static_cast<std::size_t>(len));
  if (len > 0) MPI_Bcast(text.data(), len, MPI_CHAR, 0, comm);
}

}  // namespace talus::parallel
