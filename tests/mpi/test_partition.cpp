// Recursive coordinate bisection: every point has exactly one owner, the boxes tile the plane
// and are bit-identical on every rank, the weight is balanced (also with clustered points,
// empty ranks, lattices, zero or skewed weights), and the result is deterministic.
#include <gtest/gtest.h>
#include <mpi.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>
#include <random>
#include <vector>

#include "talus/core/error.hpp"
#include "talus/domain/partition.hpp"
#include "talus/parallel/environment.hpp"

using talus::Real;
using talus::Vec2;
using talus::domain::Box;
using talus::domain::imbalance;
using talus::domain::Partition;
using talus::domain::recursive_bisection;

namespace {

constexpr Real kInf = std::numeric_limits<Real>::infinity();

int rank_of() {
  int r = 0;
  MPI_Comm_rank(MPI_COMM_WORLD, &r);
  return r;
}
int size_of() {
  int s = 1;
  MPI_Comm_size(MPI_COMM_WORLD, &s);
  return s;
}
bool all_ok(bool ok) {
  return talus::parallel::all_ok(ok, MPI_COMM_WORLD);
}

struct Cloud {
  std::vector<Vec2> points;
  std::vector<Real> weights;
};

/// This rank's share (an equal split of `total`) of a seeded cloud: `make(rng)` gives one
/// point and its weight. Each rank draws the whole sequence and keeps its slice, so the
/// global cloud does not depend on the rank count.
template <class Make>
Cloud share(int total, unsigned seed, Make make, bool only_rank0 = false) {
  std::mt19937_64 rng(seed);
  const int p = size_of(), r = rank_of();
  const int begin = only_rank0 ? (r == 0 ? 0 : total) : (total / p) * r + std::min(r, total % p);
  const int end =
      only_rank0 ? (r == 0 ? total : total) : begin + total / p + (r < total % p ? 1 : 0);
  Cloud c;
  for (int i = 0; i < total; ++i) {
    auto [x, w] = make(rng);
    if (i >= begin && i < end) {
      c.points.push_back(x);
      c.weights.push_back(w);
    }
  }
  return c;
}

std::pair<Vec2, Real> uniform_point(std::mt19937_64& rng) {
  std::uniform_real_distribution<Real> u(0, 1);
  const Real x = 3 * u(rng), y = u(rng);  // a 3 x 1 sample
  return {Vec2(x, y), 0.1 + u(rng)};      // random weights in [0.1, 1.1)
}

/// Boxes of rank 0 broadcast and compared bit for bit with this rank's.
bool boxes_identical_everywhere(const Partition& part) {
  std::vector<Real> mine;
  for (const Box& b : part.boxes) mine.insert(mine.end(), {b.lo.x(), b.lo.y(), b.hi.x(), b.hi.y()});
  std::vector<Real> root = mine;
  MPI_Bcast(root.data(), static_cast<int>(root.size()), MPI_DOUBLE, 0, MPI_COMM_WORLD);
  return all_ok(std::memcmp(root.data(), mine.data(), mine.size() * sizeof(Real)) == 0);
}

int boxes_containing(const Partition& part, const Vec2& x) {
  int n = 0;
  for (const Box& b : part.boxes) n += b.contains(x) ? 1 : 0;
  return n;
}

/// Weight owned by each rank, summed over all ranks' points.
std::vector<Real> owned(const Partition& part, const Cloud& c, bool by_count = false) {
  std::vector<Real> w(part.boxes.size(), 0);
  for (std::size_t i = 0; i < c.points.size(); ++i) {
    const int o = part.owner_of(c.points[i]);
    if (o >= 0) w[static_cast<std::size_t>(o)] += by_count ? 1 : c.weights[i];
  }
  MPI_Allreduce(MPI_IN_PLACE, w.data(), static_cast<int>(w.size()), MPI_DOUBLE, MPI_SUM,
                MPI_COMM_WORLD);
  return w;
}

Real imbalance_of(const std::vector<Real>& w) {
  Real total = 0, largest = 0;
  for (const Real x : w) total += x, largest = std::max(largest, x);
  return total > 0 ? largest / (total / static_cast<Real>(w.size())) : 1;
}

/// The checks every partition must pass: one box per rank, identical on all ranks, each
/// point of the cloud in exactly one box, probe points (random, far away, box corners) in
/// exactly one box with the same owner on every rank.
void expect_valid(const Partition& part, const Cloud& c) {
  ASSERT_EQ(part.boxes.size(), static_cast<std::size_t>(size_of()));
  EXPECT_TRUE(boxes_identical_everywhere(part));
  bool each_once = true;
  for (const Vec2& x : c.points) each_once = each_once && boxes_containing(part, x) == 1;
  EXPECT_TRUE(all_ok(each_once)) << "a point of the cloud is in zero or several boxes";

  std::vector<Vec2> probes;
  std::mt19937_64 rng(99);  // the same probes on every rank
  std::uniform_real_distribution<Real> u(-10, 10);
  for (int k = 0; k < 2000; ++k) probes.emplace_back(u(rng), u(rng));
  for (const Real big : {1e30, -1e30, 1e300})
    probes.insert(probes.end(), {Vec2(big, 0), Vec2(0, big), Vec2(big, -big)});
  for (const Box& b : part.boxes)
    for (const Real x : {b.lo.x(), b.hi.x()})
      for (const Real y : {b.lo.y(), b.hi.y()})
        if (std::isfinite(x) && std::isfinite(y)) probes.emplace_back(x, y);
  std::vector<int> owners;
  bool tiled = true;
  for (const Vec2& x : probes) {
    tiled = tiled && boxes_containing(part, x) == 1;
    owners.push_back(part.owner_of(x));
  }
  EXPECT_TRUE(all_ok(tiled)) << "a probe point is in zero or several boxes";
  std::vector<int> root = owners;
  MPI_Bcast(root.data(), static_cast<int>(root.size()), MPI_INT, 0, MPI_COMM_WORLD);
  EXPECT_TRUE(all_ok(root == owners)) << "owner_of differs between ranks";
}

void report(const char* what, Real value) {
  if (rank_of() == 0)
    std::printf("[ figure   ] %s at %d ranks: imbalance %.4f\n", what, size_of(), value);
}

bool same_boxes(const Partition& a, const Partition& b) {
  if (a.boxes.size() != b.boxes.size()) return false;
  for (std::size_t r = 0; r < a.boxes.size(); ++r) {
    const Box &x = a.boxes[r], &y = b.boxes[r];
    if (std::memcmp(x.lo.data(), y.lo.data(), 2 * sizeof(Real)) != 0 ||
        std::memcmp(x.hi.data(), y.hi.data(), 2 * sizeof(Real)) != 0)
      return false;
  }
  return true;
}

}  // namespace

TEST(Partition, BoxContainsIsHalfOpen) {
  const Box b{Vec2(0, 0), Vec2(1, kInf)};
  EXPECT_TRUE(b.contains(Vec2(0, 0)));
  EXPECT_TRUE(b.contains(Vec2(0.5, 1e300)));
  EXPECT_FALSE(b.contains(Vec2(1, 0.5)));
  EXPECT_FALSE(b.contains(Vec2(-1e-300, 0.5)));
}

TEST(Partition, RandomPointsBalancedAndTiled) {
  const Cloud c = share(4000, 1, uniform_point);
  const Partition part = recursive_bisection(c.points, c.weights, MPI_COMM_WORLD);
  expect_valid(part, c);
  const auto w = owned(part, c);
  const Real imb = imbalance_of(w);
  EXPECT_LT(imb, 1.05);
  report("4000 uniform points, random weights", imb);
  // imbalance() of each rank's owned weight agrees with the direct figure.
  EXPECT_DOUBLE_EQ(imbalance(w[static_cast<std::size_t>(rank_of())], MPI_COMM_WORLD), imb);
}

TEST(Partition, DeterministicAndIndependentOfPointOrderAndPlacement) {
  const Cloud c = share(4000, 2, uniform_point);
  const Partition a = recursive_bisection(c.points, c.weights, MPI_COMM_WORLD);
  const Partition b = recursive_bisection(c.points, c.weights, MPI_COMM_WORLD);
  EXPECT_TRUE(all_ok(same_boxes(a, b)));
  // the same points, locally reversed ...
  Cloud r = c;
  std::reverse(r.points.begin(), r.points.end());
  std::reverse(r.weights.begin(), r.weights.end());
  EXPECT_TRUE(all_ok(same_boxes(a, recursive_bisection(r.points, r.weights, MPI_COMM_WORLD))));
  // ... and all of them on rank 0 (the sums are exact, so the order of reduction is moot)
  const Cloud on0 = share(4000, 2, uniform_point, /*only_rank0=*/true);
  const Partition z = recursive_bisection(on0.points, on0.weights, MPI_COMM_WORLD);
  EXPECT_TRUE(all_ok(same_boxes(a, z)));
  expect_valid(z, on0);
}

TEST(Partition, SomeRanksEmpty) {
  // All points on rank 0; the other ranks pass nothing.
  const Cloud c = share(4000, 3, uniform_point, /*only_rank0=*/true);
  const Partition part = recursive_bisection(c.points, c.weights, MPI_COMM_WORLD);
  expect_valid(part, c);
  const Real imb = imbalance_of(owned(part, c));
  EXPECT_LT(imb, 1.05);
  report("4000 uniform points held by rank 0 only", imb);
  // Odd ranks empty (at 1 rank: nobody).
  const Cloud half = share(4000, 4, uniform_point);
  Cloud odd_empty = half;
  if (rank_of() % 2) odd_empty = Cloud{};
  const Partition p2 = recursive_bisection(odd_empty.points, odd_empty.weights, MPI_COMM_WORLD);
  expect_valid(p2, odd_empty);
  EXPECT_LT(imbalance_of(owned(p2, odd_empty)), 1.05);
}

TEST(Partition, ClusteredBalancedByWeightNotArea) {
  // A dense heap in [0, 1]^2 (75 % of the points, > 99 % of the weight), a void, and sparse
  // light "free-flying" disks (weight 0.01: few contacts) spread over [5, 50] x [0, 10].
  const auto make = [](std::mt19937_64& rng) -> std::pair<Vec2, Real> {
    std::uniform_real_distribution<Real> u(0, 1);
    if (u(rng) < 0.75) return {Vec2(u(rng), u(rng)), 1 + 5 * u(rng)};
    return {Vec2(5 + 45 * u(rng), 10 * u(rng)), 0.01};
  };
  const Cloud c = share(4000, 5, make);
  const Partition part = recursive_bisection(c.points, c.weights, MPI_COMM_WORLD);
  expect_valid(part, c);
  const Real imb = imbalance_of(owned(part, c));
  EXPECT_LT(imb, 1.05);
  report("clustered (heap + void + light disks)", imb);
  // Balanced by weight: every rank owns part of the heap (a split by area would give the
  // whole heap to one rank) ...
  std::vector<Real> heap(part.boxes.size(), 0);
  for (const Vec2& x : c.points)
    if (x.x() <= 1) heap[static_cast<std::size_t>(part.owner_of(x))] += 1;
  MPI_Allreduce(MPI_IN_PLACE, heap.data(), static_cast<int>(heap.size()), MPI_DOUBLE, MPI_SUM,
                MPI_COMM_WORLD);
  for (std::size_t r = 0; r < heap.size(); ++r) EXPECT_GT(heap[r], 0) << "rank " << r;
  // ... and not by count: the rank holding the light disks has many more points.
  const Real by_count = imbalance_of(owned(part, c, /*by_count=*/true));
  if (size_of() >= 2) {
    EXPECT_GT(by_count, 1.2);
  }
}

TEST(Partition, ZeroWeightsSplitByCount) {
  Cloud c = share(4000, 6, uniform_point);
  std::fill(c.weights.begin(), c.weights.end(), 0.0);
  const Partition part = recursive_bisection(c.points, c.weights, MPI_COMM_WORLD);
  expect_valid(part, c);
  const Real imb = imbalance_of(owned(part, c, /*by_count=*/true));
  EXPECT_LT(imb, 1.05);
  report("4000 uniform points, all weights zero (by count)", imb);
}

TEST(Partition, LatticeNeverLeavesABoxEmpty) {
  // Many repeated coordinates: a 21 x 7 lattice, unit weights, and a single column.
  for (const auto& [nx, ny] : {std::pair{21, 7}, std::pair{1, 40}, std::pair{3, 2}}) {
    const auto make = [nx = nx, ny = ny, k = 0](std::mt19937_64&) mutable -> std::pair<Vec2, Real> {
      const int i = k % nx, j = (k / nx) % ny;
      ++k;
      return {Vec2(0.5 * i, 0.5 * j), 1.0};
    };
    const Cloud c = share(nx * ny, 7, make);
    const Partition part = recursive_bisection(c.points, c.weights, MPI_COMM_WORLD);
    expect_valid(part, c);
    const auto n = owned(part, c, /*by_count=*/true);
    if (nx * ny >= size_of()) {
      for (std::size_t r = 0; r < n.size(); ++r)
        EXPECT_GT(n[r], 0) << nx << " x " << ny << " lattice, rank " << r;
    }
    if (nx == 21) report("21 x 7 lattice", imbalance_of(n));
  }
}

TEST(Partition, SkewedWeightsStillGiveEveryRankAPoint) {
  // One point carries almost all the weight: the weight cannot be balanced, but no box is
  // left without points.
  const auto make = [k = 0](std::mt19937_64& rng) mutable -> std::pair<Vec2, Real> {
    std::uniform_real_distribution<Real> u(0, 1);
    const Real w = k++ == 0 ? 1e6 : 1.0;
    return {Vec2(u(rng), u(rng)), w};
  };
  const Cloud c = share(12, 8, make);
  const Partition part = recursive_bisection(c.points, c.weights, MPI_COMM_WORLD);
  expect_valid(part, c);
  const auto n = owned(part, c, /*by_count=*/true);
  for (std::size_t r = 0; r < n.size(); ++r) EXPECT_GT(n[r], 0) << "rank " << r;
}

TEST(Partition, DegenerateInputs) {
  // No points at all.
  const Cloud none;
  expect_valid(recursive_bisection(none.points, none.weights, MPI_COMM_WORLD), none);
  // Fewer points than ranks.
  const Cloud few = share(1, 9, uniform_point);
  expect_valid(recursive_bisection(few.points, few.weights, MPI_COMM_WORLD), few);
  // All points at one place: one rank owns them all, the boxes still tile.
  Cloud same = share(100, 10, uniform_point);
  std::fill(same.points.begin(), same.points.end(), Vec2(1, -2));
  const Partition part = recursive_bisection(same.points, same.weights, MPI_COMM_WORLD);
  expect_valid(part, same);
  const auto n = owned(part, same, /*by_count=*/true);
  EXPECT_EQ(*std::max_element(n.begin(), n.end()), 100.0);
  // Huge and tiny coordinates and weights.
  Cloud wide = share(1000, 11, uniform_point);
  for (std::size_t i = 0; i < wide.points.size(); ++i) {
    wide.points[i] = wide.points[i].cwiseProduct(Vec2(1e200, 1e-200));
    wide.weights[i] *= 1e-250;
  }
  const Partition pw = recursive_bisection(wide.points, wide.weights, MPI_COMM_WORLD);
  expect_valid(pw, wide);
  EXPECT_LT(imbalance_of(owned(pw, wide)), 1.1);
}

TEST(Partition, BadInputThrowsOnEveryRank) {
  // Only the last rank passes a mismatched weight vector; every rank must throw (collectively
  // detected, so nobody waits in a reduction).
  Cloud c = share(100, 12, uniform_point);
  if (rank_of() == size_of() - 1) c.weights.push_back(1.0);
  EXPECT_THROW(recursive_bisection(c.points, c.weights, MPI_COMM_WORLD), talus::RuntimeError);
  Cloud neg = share(100, 13, uniform_point);
  if (rank_of() == 0 && !neg.weights.empty()) neg.weights[0] = -1;
  EXPECT_THROW(recursive_bisection(neg.points, neg.weights, MPI_COMM_WORLD), talus::RuntimeError);
}

TEST(Partition, ImbalanceFunction) {
  const Real w = rank_of() + 1.0, p = size_of();
  EXPECT_DOUBLE_EQ(imbalance(w, MPI_COMM_WORLD), p / ((p + 1) / 2));
  EXPECT_EQ(imbalance(0.0, MPI_COMM_WORLD), 1.0);
}
