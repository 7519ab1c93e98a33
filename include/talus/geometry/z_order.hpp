// Z-order (Morton) keys: positions close along the curve are mostly close in the plane, so
// bodies stored in key order are reached with locality by the loops over their contacts (the
// sweeps) and their cells (the detection). On an 80 000-disk pile stored along either curve
// over the same cells, the Z curve and a Hilbert curve swept alike (24.7 ns per contact and
// sweep, docs/notes/2026-12-25-growth-locality.md); the Z key is the simpler.
#pragma once

#include <cmath>
#include <cstdint>

#include "talus/core/types.hpp"

namespace talus::geometry {

/// Bits per axis of z_order_key: 2^26 cells along each axis, a key below 2^52, exact as a
/// double.
inline constexpr int kZOrderBits = 26;

/// The bits of v (below 2^kZOrderBits) spread to the even bit positions.
inline std::uint64_t spread_bits(std::uint64_t v) {
  v &= (std::uint64_t{1} << kZOrderBits) - 1;
  v = (v | (v << 16)) & 0x0000FFFF0000FFFFull;
  v = (v | (v << 8)) & 0x00FF00FF00FF00FFull;
  v = (v | (v << 4)) & 0x0F0F0F0F0F0F0F0Full;
  v = (v | (v << 2)) & 0x3333333333333333ull;
  v = (v | (v << 1)) & 0x5555555555555555ull;
  return v;
}

/// Index along the Z-order curve of the cell (ix, iy), each in [0, 2^kZOrderBits).
inline std::uint64_t z_order_index(std::uint32_t ix, std::uint32_t iy) {
  return spread_bits(ix) | (spread_bits(iy) << 1);
}

/// Key of position x on the Z-order curve over square cells of side `cell` (m, > 0), the grid
/// centred on the origin (cells beyond 2^25 from it are clamped to the edge; a NaN coordinate
/// counts as the lowest cell): a double holding an integer below 2^52.
inline Real z_order_key(const Vec2& x, Real cell) {
  constexpr Real half = static_cast<Real>(1u << (kZOrderBits - 1));
  auto axis = [&](Real v) {
    Real c = std::floor(v / cell) + half;
    c = c >= 0 ? (c > 2 * half - 1 ? 2 * half - 1 : c) : 0;
    return static_cast<std::uint32_t>(c);
  };
  return static_cast<Real>(z_order_index(axis(x.x()), axis(x.y())));
}

}  // namespace talus::geometry
