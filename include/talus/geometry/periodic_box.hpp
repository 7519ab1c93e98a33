// Periodicity along x: positions are kept in [x_min, x_max); distances use the minimum image.
#pragma once

#include <algorithm>
#include <cmath>

#include "talus/core/types.hpp"

namespace talus::geometry {

class PeriodicBox {
 public:
  PeriodicBox() = default;
  PeriodicBox(Real x_min, Real x_max) : periodic_(true), x_min_(x_min), length_(x_max - x_min) {}

  bool periodic() const { return periodic_; }
  Real x_min() const { return x_min_; }
  Real length() const { return length_; }

  /// Minimum-image form of a difference vector d (m).
  Vec2 minimum_image(Vec2 d) const {
    if (periodic_) d.x() -= length_ * std::round(d.x() / length_);
    return d;
  }
  /// Brings a position back into [x_min, x_max).
  void wrap(Vec2& x) const {
    if (!periodic_) return;
    Real s = x.x() - x_min_;
    s -= length_ * std::floor(s / length_);
    if (s >= length_) s = 0;  // round-off at the upper edge
    x.x() = x_min_ + s;
  }

 private:
  bool periodic_ = false;
  Real x_min_ = 0, length_ = 0;
};

/// Closest point of segment [a, b] to p, and its parameter t in [0, 1].
inline Vec2 closest_point_on_segment(const Vec2& p, const Vec2& a, const Vec2& b, Real& t) {
  const Vec2 ab = b - a;
  const Real len2 = ab.squaredNorm();
  t = len2 > 0 ? std::clamp((p - a).dot(ab) / len2, Real(0), Real(1)) : Real(0);
  return a + t * ab;
}

}  // namespace talus::geometry
