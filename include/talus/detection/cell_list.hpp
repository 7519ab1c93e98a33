// Contact detection with a cell list: every pair of disks whose gap is below the alert
// distance, periodic images along x included, in time linear in the number of disks; and
// every (disk, wall piece) pair within the alert distance.
#pragma once

#include <cmath>
#include <cstdint>
#include <vector>

#include "talus/bodies/disk_store.hpp"
#include "talus/bodies/wall.hpp"
#include "talus/geometry/periodic_box.hpp"

namespace talus::detection {

/// A candidate pair of disks (local indices, i < j) with its minimum-image branch
/// vector x_i - x_j (m).
struct DiskPair {
  Index i, j;
  Vec2 branch;
};

/// A candidate (disk, wall piece) with the closest point on the piece (m).
struct WallPair {
  Index disk;
  Index wall;
  Index piece;
  Vec2 closest;   ///< closest point of the piece, in the frame of the disk's (image) position
  Vec2 normal;    ///< unit normal from the wall to the disk
  Real distance;  ///< centre-to-wall distance (m)
};

/// The x component of PeriodicBox::minimum_image for a box of the given length: the same
/// value (up to the sign of a zero), without the division and the call to std::round when the
/// difference is already the nearest image, which is almost every candidate pair: for
/// |d| <= L/4 the quotient d / L rounds to zero, and for |d / L| < 1/2 round gives zero.
inline Real minimum_image_x(Real dx, Real length) {
  if (std::abs(dx) <= 0.25 * length) return dx;
  const Real q = dx / length;
  return std::abs(q) < 0.5 ? dx : dx - length * std::round(q);
}

/// The detection's pair test, one arithmetic for every caller (the cell list's scan, the reused
/// candidates of verlet_pairs.hpp, which must find the same pairs bit for bit): the branch
/// (dx, dy) = x_a - x_b, with the minimum image along x in a periodic box of that length, and
/// whether the centres are nearer than r_a + r_b + alert.
inline bool pair_within(Real xa, Real ya, Real ra, Real xb, Real yb, Real rb, Real alert,
                        bool periodic, Real length, Real& dx, Real& dy) {
  dx = xa - xb;
  if (periodic) dx = minimum_image_x(dx, length);
  dy = ya - yb;
  const Real reach = ra + rb + alert;
  return dx * dx + dy * dy < reach * reach;
}

class CellList {
 public:
  /// Finds the disk pairs among disks [0, n) with gap < alert (m). Output sorted by (i, j).
  /// The cells are matched to the size distribution (half of r_mean + r_max + alert wide) and
  /// each disk scans the cells its own reach r_i + r_max + alert covers, each pair once.
  void find_pairs(const bodies::DiskStore& disks, Index n, const geometry::PeriodicBox& box,
                  Real alert, std::vector<DiskPair>& out);
  /// Finds (disk, wall piece) pairs with gap < alert, using the cells of the last find_pairs,
  /// from whose positions no disk has moved more than `slack` (m). A polyline's interior
  /// vertex belongs to the piece that starts there. Sorted by (disk, wall, piece).
  void find_wall_pairs(const bodies::DiskStore& disks, Index n,
                       const std::vector<bodies::Wall>& walls, const geometry::PeriodicBox& box,
                       Real alert, std::vector<WallPair>& out, Real slack = 0) const;

  /// Distance tests of the last find_pairs (candidates examined, pairs found or not).
  std::int64_t tests() const { return tests_; }

  /// Brute-force references (O(n^2) and O(n * pieces)), for tests.
  static void find_pairs_brute(const bodies::DiskStore& disks, Index n,
                               const geometry::PeriodicBox& box, Real alert,
                               std::vector<DiskPair>& out);

 private:
  void cells_of(const Vec2& lo, const Vec2& hi, int& cx0, int& cx1, int& cy0, int& cy1) const;
  /// Sorts pairs of disks [0, n) by (i, j) in linear time.
  void sort_pairs(Index n, std::vector<DiskPair>& pairs);
  Real cell_size_ = 1;
  Real r_max_ = 0;
  Real x0_ = 0, y0_ = 0;
  int nx_ = 1, ny_ = 1;
  bool periodic_ = false;
  std::vector<Index> cell_start_, cell_items_;
  std::vector<int> cell_of_;  // each disk's cell
  std::int64_t tests_ = 0;
  std::vector<Real> cell_x_, cell_y_, cell_r_;  // centres and radii in cell order (m)
  std::vector<Index> pair_start_, pair_fill_;   // counting sort of the pairs by i
  std::vector<DiskPair> pair_buffer_;
};

}  // namespace talus::detection
