// Neighbour exchange: ring and all-pairs patterns with varying and zero sizes, doubles and
// int64, large buffers, and the rejected calls (self-neighbour, wrong buffer count).
#include <gtest/gtest.h>
#include <mpi.h>

#include <cstdint>
#include <set>
#include <string>
#include <vector>

#include "talus/core/error.hpp"
#include "talus/parallel/environment.hpp"
#include "talus/parallel/neighbour_exchange.hpp"

using talus::parallel::exchange;

namespace {

int rank_of(MPI_Comm comm = MPI_COMM_WORLD) {
  int r = 0;
  MPI_Comm_rank(comm, &r);
  return r;
}
int size_of(MPI_Comm comm = MPI_COMM_WORLD) {
  int s = 1;
  MPI_Comm_size(comm, &s);
  return s;
}

/// Size of the buffer `from` sends to `to` (zero for some pairs).
std::size_t size_for(int from, int to, int salt) {
  return static_cast<std::size_t>((from * 7 + to * 3 + salt) % 11);
}
double value_d(int from, int to, std::size_t k) {
  return 1000.0 * from + 10.0 * to + 0.001 * static_cast<double>(k) + 0.5;
}
std::int64_t value_i(int from, int to, std::size_t k) {
  return (std::int64_t{1} << 40) * from + (std::int64_t{1} << 20) * to +
         static_cast<std::int64_t>(k) - 7;
}

template <class T, class F>
std::vector<std::vector<T>> buffers_for(const std::vector<int>& neighbours, int salt, F value) {
  const int me = rank_of();
  std::vector<std::vector<T>> send;
  for (const int n : neighbours) {
    std::vector<T> b(size_for(me, n, salt));
    for (std::size_t k = 0; k < b.size(); ++k) b[k] = value(me, n, k);
    send.push_back(std::move(b));
  }
  return send;
}

template <class T, class F>
void check_received(const std::vector<int>& neighbours, const std::vector<std::vector<T>>& received,
                    int salt, F value) {
  const int me = rank_of();
  ASSERT_EQ(received.size(), neighbours.size());
  for (std::size_t i = 0; i < neighbours.size(); ++i) {
    const int from = neighbours[i];
    ASSERT_EQ(received[i].size(), size_for(from, me, salt)) << "from rank " << from;
    for (std::size_t k = 0; k < received[i].size(); ++k)
      EXPECT_EQ(received[i][k], value(from, me, k)) << "from rank " << from << " item " << k;
  }
}

/// Distinct ring neighbours (left, right), fewer when the ring is short.
std::vector<int> ring_neighbours() {
  const int me = rank_of(), p = size_of();
  std::set<int> s{(me + p - 1) % p, (me + 1) % p};
  s.erase(me);
  return {s.begin(), s.end()};
}

std::vector<int> all_others() {
  std::vector<int> out;
  for (int r = 0; r < size_of(); ++r)
    if (r != rank_of()) out.push_back(r);
  return out;
}

}  // namespace

TEST(NeighbourExchange, RingDoubles) {
  const auto nb = ring_neighbours();
  for (int salt = 0; salt < 4; ++salt) {
    const auto got = exchange(nb, buffers_for<double>(nb, salt, value_d), MPI_COMM_WORLD, salt);
    check_received(nb, got, salt, value_d);
  }
}

TEST(NeighbourExchange, RingInt64) {
  const auto nb = ring_neighbours();
  for (int salt = 0; salt < 4; ++salt) {
    const auto got = exchange(nb, buffers_for<std::int64_t>(nb, salt, value_i), MPI_COMM_WORLD, 3);
    check_received(nb, got, salt, value_i);
  }
}

TEST(NeighbourExchange, AllPairsBothTypesVaryingSizes) {
  const auto nb = all_others();
  for (int salt = 0; salt < 11; ++salt) {  // every pair meets a zero size on some salt
    check_received(nb, exchange(nb, buffers_for<double>(nb, salt, value_d), MPI_COMM_WORLD), salt,
                   value_d);
    check_received(nb, exchange(nb, buffers_for<std::int64_t>(nb, salt, value_i), MPI_COMM_WORLD),
                   salt, value_i);
  }
}

TEST(NeighbourExchange, NeighbourOrderIsKept) {
  auto nb = all_others();
  std::vector<int> reversed(nb.rbegin(), nb.rend());  // each rank its own order
  if (rank_of() % 2) nb = reversed;
  check_received(nb, exchange(nb, buffers_for<double>(nb, 1, value_d), MPI_COMM_WORLD), 1, value_d);
}

TEST(NeighbourExchange, ZeroSizeBuffers) {
  const auto nb = all_others();
  const std::vector<std::vector<double>> empty_d(nb.size());
  const std::vector<std::vector<std::int64_t>> empty_i(nb.size());
  const auto got_d = exchange(nb, empty_d, MPI_COMM_WORLD, 1);
  const auto got_i = exchange(nb, empty_i, MPI_COMM_WORLD, 2);
  ASSERT_EQ(got_d.size(), nb.size());
  ASSERT_EQ(got_i.size(), nb.size());
  for (const auto& b : got_d) EXPECT_TRUE(b.empty());
  for (const auto& b : got_i) EXPECT_TRUE(b.empty());
}

TEST(NeighbourExchange, NoNeighbours) {
  EXPECT_TRUE(exchange({}, std::vector<std::vector<double>>{}, MPI_COMM_WORLD).empty());
  EXPECT_TRUE(exchange({}, std::vector<std::vector<std::int64_t>>{}, MPI_COMM_WORLD).empty());
}

TEST(NeighbourExchange, LargeBuffers) {
  // Beyond the eager limit: the rendezvous protocol must complete for every pair at once.
  const auto nb = all_others();
  const int me = rank_of();
  std::vector<std::vector<double>> send;
  for (const int n : nb) {
    std::vector<double> b(400000 + static_cast<std::size_t>(n));
    for (std::size_t k = 0; k < b.size(); ++k) b[k] = value_d(me, n, k);
    send.push_back(std::move(b));
  }
  const auto got = exchange(nb, send, MPI_COMM_WORLD, 7);
  ASSERT_EQ(got.size(), nb.size());
  for (std::size_t i = 0; i < nb.size(); ++i) {
    ASSERT_EQ(got[i].size(), 400000u + static_cast<std::size_t>(me));
    bool same = true;
    for (std::size_t k = 0; k < got[i].size(); ++k)
      same = same && got[i][k] == value_d(nb[i], me, k);
    EXPECT_TRUE(same) << "from rank " << nb[i];
  }
}

TEST(NeighbourExchange, SelfNeighbourRejected) {
  // Rejected before any message, on every rank (each lists itself): nothing is left pending.
  const std::vector<int> nb{rank_of()};
  try {
    exchange(nb, std::vector<std::vector<double>>(1), MPI_COMM_WORLD);
    ADD_FAILURE() << "a self-neighbour was accepted";
  } catch (const talus::RuntimeError& e) {
    EXPECT_NE(std::string(e.what()).find("itself"), std::string::npos) << e.what();
  }
  EXPECT_THROW(exchange(nb, std::vector<std::vector<std::int64_t>>(1), MPI_COMM_WORLD),
               talus::RuntimeError);
}

TEST(NeighbourExchange, BadCallsRejected) {
  const auto nb = all_others();
  // one buffer too many
  EXPECT_THROW(exchange(nb, std::vector<std::vector<double>>(nb.size() + 1), MPI_COMM_WORLD),
               talus::RuntimeError);
  // out-of-range rank, negative tag
  EXPECT_THROW(exchange({size_of()}, std::vector<std::vector<double>>(1), MPI_COMM_WORLD),
               talus::RuntimeError);
  EXPECT_THROW(exchange(nb, std::vector<std::vector<double>>(nb.size()), MPI_COMM_WORLD, -1),
               talus::RuntimeError);
  // the communicator is still usable afterwards
  check_received(nb, exchange(nb, buffers_for<double>(nb, 2, value_d), MPI_COMM_WORLD), 2, value_d);
}
