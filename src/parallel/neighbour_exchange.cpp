#include "talus/parallel/neighbour_exchange.hpp"

#include <climits>
#include <cstddef>
#include <string>

#include "talus/core/error.hpp"

namespace talus::parallel {

namespace {

template <class T>
MPI_Datatype mpi_type();
template <>
MPI_Datatype mpi_type<double>() {
  return MPI_DOUBLE;
}
template <>
MPI_Datatype mpi_type<std::int64_t>() {
  return MPI_INT64_T;
}

void check_mpi(int code, const char* what) {
  if (code == MPI_SUCCESS) return;
  char text[MPI_MAX_ERROR_STRING];
  int length = 0;
  MPI_Error_string(code, text, &length);
  throw RuntimeError(std::string("neighbour exchange: ") + what +
                     " failed: " + std::string(text, static_cast<std::size_t>(length)));
}

template <class T>
std::vector<std::vector<T>> exchange_impl(const std::vector<int>& neighbours,
                                          const std::vector<std::vector<T>>& send, MPI_Comm comm,
                                          int tag) {
  int rank = 0, size = 1;
  MPI_Comm_rank(comm, &rank);
  MPI_Comm_size(comm, &size);

  // Every check before the first message, so a rejected call leaves nothing pending.
  if (send.size() != neighbours.size())
    throw RuntimeError("neighbour exchange: " + std::to_string(send.size()) + " send buffers for " +
                       std::to_string(neighbours.size()) +
                       " neighbours (one buffer per neighbour expected)");
  for (const int n : neighbours) {
    if (n == rank)
      throw RuntimeError("neighbour exchange: rank " + std::to_string(rank) +
                         " lists itself as a neighbour (self-exchange is not allowed; copy "
                         "the data locally instead)");
    if (n < 0 || n >= size)
      throw RuntimeError("neighbour exchange: neighbour rank " + std::to_string(n) +
                         " is out of range [0, " + std::to_string(size) + ")");
  }
  int* tag_ub = nullptr;
  int has_ub = 0;
  MPI_Comm_get_attr(comm, MPI_TAG_UB, &tag_ub, &has_ub);
  const long long max_tag = has_ub && tag_ub ? *tag_ub : 32767;
  if (tag < 0 || 2LL * tag + 1 > max_tag)
    throw RuntimeError("neighbour exchange: tag " + std::to_string(tag) +
                       " out of range (counts use 2 tag, data 2 tag + 1, at most " +
                       std::to_string(max_tag) + ")");
  for (const auto& buffer : send)
    if (buffer.size() > static_cast<std::size_t>(INT_MAX))
      throw RuntimeError("neighbour exchange: a buffer of " + std::to_string(buffer.size()) +
                         " values exceeds the MPI count limit");

  const int count_tag = 2 * tag, data_tag = 2 * tag + 1;
  const std::size_t n = neighbours.size();
  std::vector<std::int64_t> send_counts(n), recv_counts(n, 0);
  for (std::size_t k = 0; k < n; ++k) send_counts[k] = static_cast<std::int64_t>(send[k].size());

  std::vector<MPI_Request> requests;
  requests.reserve(2 * n);
  for (std::size_t k = 0; k < n; ++k) {
    requests.emplace_back();
    check_mpi(MPI_Irecv(&recv_counts[k], 1, MPI_INT64_T, neighbours[k], count_tag, comm,
                        &requests.back()),
              "MPI_Irecv (counts)");
  }
  for (std::size_t k = 0; k < n; ++k) {
    requests.emplace_back();
    check_mpi(MPI_Isend(&send_counts[k], 1, MPI_INT64_T, neighbours[k], count_tag, comm,
                        &requests.back()),
              "MPI_Isend (counts)");
  }
  check_mpi(MPI_Waitall(static_cast<int>(requests.size()), requests.data(), MPI_STATUSES_IGNORE),
            "MPI_Waitall (counts)");

  // Zero-size buffers send no data message; both sides know the count, so both skip it.
  std::vector<std::vector<T>> received(n);
  requests.clear();
  const MPI_Datatype type = mpi_type<T>();
  for (std::size_t k = 0; k < n; ++k) {
    if (recv_counts[k] < 0 || recv_counts[k] > INT_MAX)
      throw RuntimeError("neighbour exchange: rank " + std::to_string(neighbours[k]) +
                         " announced an invalid buffer size " + std::to_string(recv_counts[k]));
    if (recv_counts[k] == 0) continue;
    received[k].resize(static_cast<std::size_t>(recv_counts[k]));
    requests.emplace_back();
    check_mpi(MPI_Irecv(received[k].data(), static_cast<int>(recv_counts[k]), type, neighbours[k],
                        data_tag, comm, &requests.back()),
              "MPI_Irecv (data)");
  }
  for (std::size_t k = 0; k < n; ++k) {
    if (send[k].empty()) continue;
    requests.emplace_back();
    check_mpi(MPI_Isend(send[k].data(), static_cast<int>(send[k].size()), type, neighbours[k],
                        data_tag, comm, &requests.back()),
              "MPI_Isend (data)");
  }
  check_mpi(MPI_Waitall(static_cast<int>(requests.size()), requests.data(), MPI_STATUSES_IGNORE),
            "MPI_Waitall (data)");
  return received;
}

}  // namespace

std::vector<std::vector<double>> exchange(const std::vector<int>& neighbours,
                                          const std::vector<std::vector<double>>& send,
                                          MPI_Comm comm, int tag) {
  return exchange_impl(neighbours, send, comm, tag);
}

std::vector<std::vector<std::int64_t>> exchange(const std::vector<int>& neighbours,
                                                const std::vector<std::vector<std::int64_t>>& send,
                                                MPI_Comm comm, int tag) {
  return exchange_impl(neighbours, send, comm, tag);
}

}  // namespace talus::parallel
