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
//    make_contact_sample builds it from the contact's start-of-step geometry (contact_branch);
//    every caller (the protocols' on-the-fly analyses, `talus analyse`) goes through it.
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

/// A contact as the solver holds it or a run's contact snapshot stores it (docs/output.md,
/// `contacts/frames`): what a ContactSample is built from.
struct ContactRecord {
  GlobalId i = 0;              ///< disk i (the body the force acts on)
  GlobalId j = 0;              ///< disk j, or a wall key (ignored) when `wall`
  bool wall = false;           ///< j is a wall
  Vec2 normal = Vec2::Zero();  ///< unit normal from j to i, at the start of the step
  Real gap = 0;                ///< gap at the start of the step (m), < 0 when overlapping
  Real radius_i = 0;           ///< r_i (m)
  Real radius_j = 0;           ///< r_j (m); ignored on a wall
  Vec2 force = Vec2::Zero();   ///< force on i, global frame (N/m)
  Real moment = 0;             ///< rolling moment on i (N)
  Real ut = 0;                 ///< sliding velocity (m/s), 0 when unknown
  Real ur = 0;                 ///< relative rotation velocity (rad/s), 0 when unknown
  Real mu_s = 0;               ///< sliding friction coefficient of the contact's law
  Real mu_r = 0;               ///< rolling friction coefficient of the contact's law
};

/// The branch l of a contact (m), from the geometry its force was computed on (the start of
/// the step), with the contact point at the middle of the gap on the line of centres (the
/// solver's convention, docs/model.md):
///  - two disks: l = (r_i + r_j + gap) n = x_i - x_j (j's periodic image);
///  - a disk on a wall: l = (r_i + gap / 2) n = x_i - contact point, the part of the line of
///    centres inside the disk's cell (the wall is outside V).
/// `radius_j` is ignored on a wall. Pure; any rank.
Vec2 contact_branch(bool wall, const Vec2& normal, Real gap, Real radius_i, Real radius_j);

/// The sample of a contact: fn = force . n, ft = force . t, branch = contact_branch(...),
/// lever = r_i + r_j (two disks) or r_i (a wall); the other fields copied. Pure; any rank.
ContactSample make_contact_sample(const ContactRecord& r);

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
