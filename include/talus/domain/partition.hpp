// Domain decomposition: weighted recursive coordinate bisection (RCB) of the disks over the
// ranks. Weights are typically contact counts, so that free surfaces and voids stay balanced.
#pragma once

#include <mpi.h>

#include <vector>

#include "talus/core/types.hpp"

namespace talus::domain {

/// Axis-aligned box (m); a side may be infinite (+-std::numeric_limits<Real>::infinity()).
struct Box {
  Vec2 lo, hi;
  /// lo <= x < hi per axis.
  bool contains(const Vec2& x) const;
};

/// One box per rank; together they tile the plane (the outer sides are infinite), so every
/// point has exactly one owner.
struct Partition {
  std::vector<Box> boxes;  ///< indexed by rank
  /// The rank whose box contains x (-1 only for a point no box holds: NaN or +infinity).
  int owner_of(const Vec2& x) const;
};

/// Collective over comm. Weighted recursive coordinate bisection of the points held by all
/// ranks (each rank passes its own points and non-negative, finite weights; points.size() ==
/// weights.size()). No rank ever gathers the points: every level reduces, over comm, small
/// per-group arrays (bounding boxes, weight sums below trial cuts), for all the groups of the
/// level at once, so the points never move.
///
/// A group of p ranks splits into floor(p/2) (lower side) and ceil(p/2) ranks with the weight
/// shared in that proportion, cutting along the axis of larger extent of the group's points.
/// The cut c makes the weight below c as close as possible to the target; points at c go to
/// the upper side. The cut is placed midway between the two neighbouring point coordinates.
/// When there are at least as many points as ranks, each side gets at least as many points as
/// it has ranks whenever some cut on either axis allows it (lattices, repeated coordinates);
/// the weight balance then gives way to that. A group whose points all have zero weight is
/// cut by point count.
///
/// Weights are summed in 64-bit fixed point (scaled by a power of two), so the sums are exact
/// and independent of the reduction order: the same input on the same rank count gives
/// bit-identical boxes on every rank, whatever the order of the points. Empty ranks allowed.
/// Throws RuntimeError on every rank if any rank passes bad input.
Partition recursive_bisection(const std::vector<Vec2>& points, const std::vector<Real>& weights,
                              MPI_Comm comm);

/// Max over ranks of the local weight divided by the mean (1 = perfect balance; 1 when the
/// total is zero). Collective.
Real imbalance(Real local_weight, MPI_Comm comm);

}  // namespace talus::domain
