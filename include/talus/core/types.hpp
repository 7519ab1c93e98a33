// Basic numeric types of talus: scalars, 2D vectors, indices.
#pragma once

#include <Eigen/Core>
#include <cstdint>

namespace talus {

/// Floating-point type of every physical quantity (SI units, 2D: per unit thickness).
using Real = double;
/// A 2D vector (position in m, velocity in m/s, force in N/m ...).
using Vec2 = Eigen::Matrix<Real, 2, 1>;
/// Index into a rank-local array.
using Index = std::int32_t;
/// Identifier of a disk that is the same on every rank and across runs.
using GlobalId = std::int64_t;

/// Cross product of two 2D vectors (the z component).
inline Real cross(const Vec2& a, const Vec2& b) {
  return a.x() * b.y() - a.y() * b.x();
}
/// `a` rotated by -90 degrees: (a_y, -a_x). talus's tangent is t = perp_cw(n).
inline Vec2 perp_cw(const Vec2& a) {
  return Vec2(a.y(), -a.x());
}
/// `a` rotated by +90 degrees: (-a_y, a_x).
inline Vec2 perp_ccw(const Vec2& a) {
  return Vec2(-a.y(), a.x());
}
/// Rotation of `a` by angle `theta` (rad, counter-clockwise).
inline Vec2 rotate(const Vec2& a, Real theta) {
  const Real c = std::cos(theta), s = std::sin(theta);
  return Vec2(c * a.x() - s * a.y(), s * a.x() + c * a.y());
}

inline constexpr Real kPi = 3.14159265358979323846;

}  // namespace talus
