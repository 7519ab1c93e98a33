#include "talus/detection/verlet_pairs.hpp"

#include <algorithm>
#include <cmath>

namespace talus::detection {

void VerletPairs::find_pairs(CellList& cells, const bodies::DiskStore& disks, Index n,
                             const geometry::PeriodicBox& box, Real alert,
                             std::vector<DiskPair>& out) {
  const auto& x = disks.position();
  const auto& r = disks.radius();
  const bool periodic = box.periodic();
  const Real length = box.length();
  if (skin_ <= 0) {
    cells.find_pairs(disks, n, box, alert, out);
    moved_ = 0;
    return;
  }
  // A pair outside the candidates was at least r_i + r_j + alert_built + skin apart, so it is
  // still beyond r_i + r_j + alert while twice the largest displacement stays below
  // alert_built + skin - alert (less a margin for the rounding of the distances).
  bool build = !valid_ || static_cast<std::size_t>(n) != gid_built_.size();
  const auto& gid = disks.global_id();
  if (!build) {
    // The same disks in the same places (a change the caller did not announce rebuilds too).
    for (Index k = 0; k < n && !build; ++k) build = gid[k] != gid_built_[k];
  }
  if (!build) {
    Real d2_max = 0;
    for (Index k = 0; k < n; ++k) {
      Real dx = x[k].x() - x_built_[k].x();
      if (periodic) dx = minimum_image_x(dx, length);
      const Real dy = x[k].y() - x_built_[k].y();
      d2_max = std::max(d2_max, dx * dx + dy * dy);
    }
    moved_ = std::sqrt(d2_max);
    const Real margin = 1e-9 * (2 * r_max_ + alert_built_ + skin_);
    build = 2 * moved_ + margin >= alert_built_ + skin_ - alert;
  }
  if (build) {
    cells.find_pairs(disks, n, box, alert + skin_, candidates_);
    x_built_.assign(x.begin(), x.begin() + n);
    gid_built_.assign(gid.begin(), gid.begin() + n);
    r_max_ = 0;
    for (Index k = 0; k < n; ++k) r_max_ = std::max(r_max_, r[k]);
    alert_built_ = alert;
    moved_ = 0;
    valid_ = true;
    ++builds_;
  }
  // The candidates within this step's alert distance, by the cell list's own test, in the
  // candidates' (i, j) order.
  out.clear();
  for (const DiskPair& p : candidates_) {
    Real dx, dy;
    if (pair_within(x[p.i].x(), x[p.i].y(), r[p.i], x[p.j].x(), x[p.j].y(), r[p.j], alert, periodic,
                    length, dx, dy))
      out.push_back({p.i, p.j, Vec2(dx, dy)});
  }
}

}  // namespace talus::detection
