// The part of a disk below a straight line: the submerged area of a disk under a water table.
#pragma once

#include <algorithm>
#include <cmath>

#include "talus/core/types.hpp"

namespace talus::geometry {

/// Area (m^2) of the part of a disk of radius r whose points lie less than `s` above its
/// centre along a direction (the circular segment under a chord at signed distance s from the
/// centre): 0 for s <= -r, pi r^2 for s >= r, r^2 acos(-s/r) + s sqrt(r^2 - s^2) between.
inline Real disk_area_below(Real r, Real s) {
  if (s <= -r) return 0;
  if (s >= r) return kPi * r * r;
  return r * r * std::acos(-s / r) + s * std::sqrt(std::max(r * r - s * s, Real(0)));
}

}  // namespace talus::geometry
