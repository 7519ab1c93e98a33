// Geometric deposition of polydisperse disks (thesis, chapter 3): the disks are placed one by
// one, in the given order, each at the lowest resting position it can reach by a vertical fall:
// on the floor, or touching two supports (a wall and a disk, or two disks) with its centre
// between them in x. The samples are very dense and not in mechanical equilibrium (a
// relaxation stage under gravity follows).
//
// Candidates, for a new disk of radius r (R_i = r_i + r):
//   - on the floor (y = y_floor + r): the two wall corners; touching disk i (the two points at
//     distance R_i), or, when disk i's centre is above y_floor + r (touching it there would be
//     under its overhang), grazing its side (x = x_i -+ R_i). With the blocking and overlapping
//     intervals of the floor, these are all the ends of the reachable floor segments;
//   - wall + disk i: x = x_min + r (resp. x_max - r), upper intersection with (c_i, R_i), when
//     the disk is on the inner side (x_i >= x, resp. x_i <= x);
//   - disk i + disk j: the upper intersection of (c_i, R_i) and (c_j, R_j), when it is above
//     both centres and between them in x;
//   - periodic mode, first disk only: a seeded random abscissa on the floor.
// A candidate is valid when it is inside the box, overlaps no placed disk (exact test with a
// uniform grid of all disks; tolerance 1e-9 (r + r_k)) and is reachable: no placed disk k has
// |x_k - x| < r + r_k and y_k > y (then the strip swept by the fall is free; an exact test, run
// on the grid only when a per-column bound of the disks' heights says a blocker is possible).
// Candidates are popped lowest first from a heap ordered by (y, x, supports) and the first
// valid one wins. Ties (valid candidates within 1e-9 r of the lowest; e.g. all floor positions
// while the floor is not full) are broken by a seeded choice: different seeds, different
// samples.
//
// Speed: the supports of a reachable position are visible from above (the contact point lies
// on the upper envelope of the pile), so candidates come only from the "surface" disks. The
// surface is tracked with a skyline: columns of width resolution * r_min over [x_min, x_max);
// each column stores the disk whose upper boundary is highest at the column's centre, and a
// disk is on the surface while it is the top of at least one column (per-disk column counts,
// updated incrementally when a disk is placed: the new disk becomes the top of the columns
// under it). Floor candidates are generated only while some column still sees the floor.
// Surface disks are binned in x (bins >= 4 r_max wide) so that pair candidates are generated
// only for disks closer than r_i + r_j + 2r. The cost per disk is proportional to the surface
// (the box width), not to the number of disks buried: 20 000 disks in a box 100 <d> wide take
// about half a second.
//
// Approximation (the resolution): a disk visible from above only through a gap narrower than
// one column may hold no column and then is not used as a support. The chosen position is then
// still valid (no overlap, reachable, resting), but possibly higher than the true lowest one.
// A finer resolution reduces this (cost: about 2 r / (resolution r_min) column updates per
// disk). The unit tests compare with a brute force over all disks: with the default 1/16 no
// disk was placed higher than the exact lowest position; with 1 (columns of r_min) about 1%.
//
// Reproducibility: the result depends only on the spec: no std:: distributions (ties are
// broken with a splitmix64 generator seeded with `seed`, numbers derived from its raw output),
// the heap order is a strict total order, and the source is compiled without fused
// multiply-adds, so the result is bit-identical on any IEEE-754 machine (not with -ffast-math).
#pragma once

#include <cstdint>
#include <vector>

#include "talus/core/types.hpp"

namespace talus::prep {

/// What to deposit, and where.
struct DepositionSpec {
  Real x_min = 0, x_max = 0;  ///< m: the vertical walls (or the periodic interval when periodic)
  Real y_floor = 0;           ///< m: the floor (a horizontal line), disks go above it
  bool periodic = false;      ///< periodic along x (no lateral walls; x wraps into [x_min, x_max))
  std::vector<Real> radii;    ///< m, in order of deposition (> 0)
  /// Skyline column width as a fraction of the smallest radius, in (0, 1]. The skyline decides
  /// which disks can support the next one (those visible from above); a disk visible only
  /// through a gap narrower than a column may be missed (the disk is then placed at a valid but
  /// possibly slightly higher position). Smaller is more exact and slower.
  Real resolution = 1.0 / 16;
  std::uint64_t seed = 1;  ///< seeds the choice between equally low positions
  /// Optional (the landslide's box from a cross-section): deposit into this polygon instead of
  /// the box [x_min, x_max] above y_floor, which are then taken from it. A ring of at least
  /// three corners, either orientation, without the repeated closing point, *vertically
  /// convex* (every vertical line through it meets it in one interval; vertical edges only at
  /// its left and right ends): its lower boundary is the floor (segments and corners support
  /// disks), its ends are the walls, its upper boundary is a lid no disk may cross (a disk
  /// enters through it, so it blocks no fall). Not with `periodic`.
  std::vector<Vec2> polygon;
  /// With a polygon: stop at the first disk that finds no valid position (the box is full)
  /// instead of failing; DepositionResult::centres then holds the disks placed, in order.
  bool until_full = false;
};

/// The deposited sample.
struct DepositionResult {
  std::vector<Vec2> centres;    ///< m, same order as spec.radii
  Real top = 0;                 ///< m: max over disks of y + r (y_floor when there is no disk)
  std::int64_t candidates = 0;  ///< candidate positions computed (queued), over all disks
  std::int64_t checks = 0;      ///< candidates tested for validity (popped), over all disks
};

/// Deposits spec.radii one by one, each at its lowest reachable position (see above; with a
/// polygon, the floor candidates are also the valleys of its lower boundary and the positions
/// touching one of its segments or corners and a disk or a wall, and a candidate must stay at
/// least r from the floor and the lid). Throws InputError for an invalid spec (x_max <= x_min,
/// non-finite bounds, a radius <= 0 or non-finite, a disk wider than the box, resolution
/// outside (0, 1], a polygon that is degenerate or not vertically convex, naming the corner),
/// naming the disk; throws RuntimeError if no valid position exists for a disk (in a box
/// without a lid this should not happen; with `until_full` it ends the deposition).
DepositionResult deposit(const DepositionSpec& spec);

}  // namespace talus::prep
