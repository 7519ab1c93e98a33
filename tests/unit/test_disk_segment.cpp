// The submerged area of a disk under a straight water line (geometry/disk_segment.hpp): exact
// values, complementarity, and the integral of the chord length.
#include <gtest/gtest.h>

#include <cmath>

#include "talus/geometry/disk_segment.hpp"

using talus::kPi;
using talus::geometry::disk_area_below;

TEST(DiskSegment, ExactValuesAndComplement) {
  const double r = 1.7;
  EXPECT_EQ(disk_area_below(r, -r), 0.0);
  EXPECT_EQ(disk_area_below(r, -2 * r), 0.0);
  EXPECT_DOUBLE_EQ(disk_area_below(r, r), kPi * r * r);
  EXPECT_DOUBLE_EQ(disk_area_below(r, 5 * r), kPi * r * r);
  EXPECT_NEAR(disk_area_below(r, 0), 0.5 * kPi * r * r, 1e-14);  // half under water: half
  // A chord at r/2 above the centre: the cap above it is r^2 (pi/3 - sqrt(3)/4).
  EXPECT_NEAR(disk_area_below(r, 0.5 * r), kPi * r * r - r * r * (kPi / 3 - std::sqrt(3.0) / 4),
              1e-13);
  for (double s = -r; s <= r; s += 0.01 * r)
    EXPECT_NEAR(disk_area_below(r, s) + disk_area_below(r, -s), kPi * r * r, 1e-12) << s;
}

TEST(DiskSegment, DerivativeIsTheChordLength) {
  const double r = 0.8, h = 1e-6;
  for (double s = -0.95 * r; s <= 0.95 * r; s += 0.05 * r) {
    const double slope = (disk_area_below(r, s + h) - disk_area_below(r, s - h)) / (2 * h);
    EXPECT_NEAR(slope, 2 * std::sqrt(r * r - s * s), 1e-6) << s;
  }
}
