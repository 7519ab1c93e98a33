// A Verlet list over the cell list: the candidate pairs within alert + skin of the last build,
// reused while no disk has moved far enough for a pair outside them to come within the alert
// distance. Each step filters the candidates with the alert distance of that step by the same
// arithmetic as CellList::find_pairs, so the pairs (and their order and branch vectors) are
// those a fresh find_pairs would give, bit for bit.
#pragma once

#include <cstdint>
#include <vector>

#include "talus/bodies/disk_store.hpp"
#include "talus/detection/cell_list.hpp"
#include "talus/geometry/periodic_box.hpp"

namespace talus::detection {

class VerletPairs {
 public:
  /// skin (m): the candidates' margin beyond the alert distance; 0: a find_pairs every step.
  void set_skin(Real skin) { skin_ = skin > 0 ? skin : 0; }
  Real skin() const { return skin_; }

  /// The disk pairs among disks [0, n) with gap < alert (as CellList::find_pairs, sorted by
  /// (i, j)): from the candidates when they still hold, else after a new build of `cells`.
  void find_pairs(CellList& cells, const bodies::DiskStore& disks, Index n,
                  const geometry::PeriodicBox& box, Real alert, std::vector<DiskPair>& out);
  /// The largest displacement of a disk since `cells` were built (m): what a query of those
  /// cells must add to its reach (CellList::find_wall_pairs' slack).
  Real moved() const { return moved_; }
  /// Forgets the candidates (the disks were added, removed or reordered): the next
  /// find_pairs builds.
  void invalidate() { valid_ = false; }
  /// Builds so far (for the benchmarks).
  std::int64_t builds() const { return builds_; }

 private:
  Real skin_ = 0;
  bool valid_ = false;
  Real alert_built_ = 0, r_max_ = 0, moved_ = 0;
  std::vector<Vec2> x_built_;
  std::vector<GlobalId> gid_built_;
  std::vector<DiskPair> candidates_;
  std::int64_t builds_ = 0;
};

}  // namespace talus::detection
