// One contact as the microstructure estimators of talus::analysis see it (thesis chapter 4).
// The estimators are pure: they never look at the solver's data structures; the caller fills
// ContactSample from the contact list (owned contacts only, so that every contact is counted
// once over the ranks) and feeds it to the accumulators.
//
// Conventions (the solver's, see docs/model.md):
//  - n (`normal`) is the unit normal from body j to body i; t = perp_cw(n) = (n_y, -n_x);
//  - the force on body i is f = fn n + ft t (N/m); fn > 0 is compression;
//  - `moment` is the rolling moment M on body i (N = N m/m);
//  - `branch` l: from the centre of j (its periodic image) to the centre of i (m). For a
//    contact between a disk i and a wall (`wall` = true): from the contact point to the
//    centre of i, and j is the wall's key (any value: the estimators ignore it).
//  - 2D, per unit thickness: a "volume" V is an area (m^2); stresses are N/m.
#pragma once

#include "talus/core/types.hpp"

namespace talus::analysis {

struct ContactSample {
  GlobalId i = 0;  ///< disk i (the body the force acts on)
  GlobalId j = 0;  ///< disk j, or a wall key (ignored) when `wall`
  bool wall = false;
  Vec2 normal = Vec2::Zero();  ///< unit normal from j to i
  Vec2 branch = Vec2::Zero();  ///< l (m), see the header comment
  Real fn = 0;                 ///< normal force on i (N/m), > 0 in compression
  Real ft = 0;                 ///< tangential force on i along t = perp_cw(n) (N/m)
  Real moment = 0;             ///< rolling moment on i (N)
  Real ut = 0;                 ///< sliding velocity (m/s)
  Real ur = 0;                 ///< relative rotation velocity w = omega_i - omega_j (rad/s)
  Real mu_s = 0;               ///< sliding friction coefficient of the contact's law
  Real mu_r = 0;               ///< rolling friction coefficient of the contact's law
  Real lever = 0;              ///< l = r_i + r_j (disk-disk) or r_i (wall) (m)
};

/// Which contacts with a wall an accumulator takes. `include`: wall contacts count, with the
/// branch from the contact point to the disk centre (the Love-Weber sum over the disks, the
/// walls being outside V). `exclude`: only disk-disk contacts count (an estimate of the
/// stress inside the packing, or a fabric of the inner network).
enum class WallPolicy { include, exclude };

/// t = perp_cw(n).
inline Vec2 tangent(const ContactSample& c) {
  return perp_cw(c.normal);
}
/// f = fn n + ft t, the force on body i (N/m).
inline Vec2 contact_force(const ContactSample& c) {
  return c.fn * c.normal + c.ft * perp_cw(c.normal);
}
/// Whether the contact carries a force: fn > threshold (default 0: strictly positive).
inline bool force_carrying(const ContactSample& c, Real threshold = 0) {
  return c.fn > threshold;
}
/// Whether the wall policy lets the contact in.
inline bool accepted(const ContactSample& c, WallPolicy walls) {
  return !c.wall || walls == WallPolicy::include;
}

}  // namespace talus::analysis
