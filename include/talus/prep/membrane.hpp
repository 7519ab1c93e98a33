// Membranes of the biaxial test: the lateral walls of a relaxed sample are replaced by
// chains of boundary disks loaded by horizontal forces that sum to p H (thesis chapter 3).
//
// - Chain selection (`boundary_chain`, serial, at the end of the preparation): the disks of
//   the lateral boundary, in order from the floor to the top wall, found by walking the outer
//   face of the near-contact graph (two disks are neighbours when their gap is below
//   gap_fraction * (r_i + r_j)) with the wall on the walker's side: from the disk on the floor
//   nearest to the wall, each step turns to the neighbour nearest to the wall side (the first
//   one met rotating from the way back towards the wall), up to the top wall and along it to
//   the disk touching it nearest to the wall (no corner disk is left outside). Loops (a dead-end
//   branch walked out and back) are cut out, so every disk appears once and consecutive disks are
//   neighbours: membrane links between them keep the chain closed.
// - Forces (`membrane_forces`): p H shared in proportion to the height each disk covers,
//   between the midpoints of its neighbours' heights (the first from the floor, the last up
//   to the top wall), so that the forces sum to p H exactly whatever the chain's shape. The
//   biaxial test applies it to the membrane's disks sorted by height.
// - Mean width (`mean_width`): the area between the outer edges of the two chains, closed
//   by the floor and the top wall, divided by the height.
#pragma once

#include <vector>

#include "talus/core/types.hpp"

namespace talus::prep {

enum class Side { left, right };

/// Indices into x / r of the boundary chain along the wall at x = wall_x on `side`, from
/// the floor (y_floor) to the top wall (y_top), m. A disk touches a wall when its gap to it is
/// below gap_fraction * its diameter. Throws RuntimeError when no disk touches the wall or
/// the walk cannot reach the top wall (the packing is not connected along that side).
std::vector<Index> boundary_chain(const std::vector<Vec2>& x, const std::vector<Real>& r, Side side,
                                  Real wall_x, Real y_floor, Real y_top, Real gap_fraction);

/// Disks touching the wall (gap below gap_fraction * diameter) that are not in `chain`:
/// rattlers against the wall that no near contact joins to the chain. They are loaded like the
/// membrane's disks (so that they are not left outside the sample) but carry no links.
std::vector<Index> loose_wall_disks(const std::vector<Vec2>& x, const std::vector<Real>& r,
                                    Side side, Real wall_x, Real gap_fraction,
                                    const std::vector<Index>& chain);

/// Heights covered by the chain's disks (m), given their centre heights y (in chain order,
/// floor to top) and the floor and top-wall heights: h_k = max(0, m_k - m_{k-1}) with m_k the
/// midpoint of y_k and y_{k+1}, m_{-1} = y_floor and m_{n-1} = y_top.
std::vector<Real> covered_heights(const std::vector<Real>& y, Real y_floor, Real y_top);

/// Force magnitudes (N/m) on the chain's disks: p (N/m) times H = y_top - y_floor, shared in
/// proportion to covered_heights (equal shares when they are all zero). Sums to p H.
std::vector<Real> membrane_forces(const std::vector<Real>& y, Real y_floor, Real y_top, Real p);

/// The sample's outline for the containment check of the biaxial test: the polygon through
/// the chains' centres (left chain floor to top, then the right chain top to floor), closed
/// along the floor and the top wall. Chains in floor-to-top order.
std::vector<Vec2> membrane_polygon(const std::vector<Vec2>& left, const std::vector<Vec2>& right,
                                   Real y_floor, Real y_top);

/// 0 when p is inside `polygon` (even-odd rule), else the distance from p to its edges (m).
Real distance_outside(const std::vector<Vec2>& polygon, const Vec2& p);

/// Mean width <L> (m): area of the polygon through the outer edges (x - r on the left chain,
/// x + r on the right chain) of the two chains, closed by the floor and the top wall, over
/// the height y_top - y_floor. Chains in floor-to-top order.
Real mean_width(const std::vector<Vec2>& left, const std::vector<Real>& left_r,
                const std::vector<Vec2>& right, const std::vector<Real>& right_r, Real y_floor,
                Real y_top);

}  // namespace talus::prep
