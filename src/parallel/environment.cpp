#include "talus/parallel/environment.hpp"

#include "talus/core/log.hpp"

namespace talus::parallel {

Environment::Environment(int* argc, char*** argv) {
  int initialised = 0;
  MPI_Initialized(&initialised);
  if (!initialised) {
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

}  // namespace talus::parallel
