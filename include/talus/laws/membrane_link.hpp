// The membrane link's law: an unbreakable rope between two chain neighbours (or a membrane
// end and its wall) of length l0 = BondHistory::gap0, so that a chain of boundary disks stays
// closed (docs/model.md section 5, membranes). It is chosen by the contact's bond state
// (contacts::BondState::link), not by the pair of materials:
//  - taut (predicted gap g* above half the length): a frictionless contact whose normal is
//    turned round, its compression the rope's tension: while g* is below the length the gap
//    may open up to it (end-of-step gap <= l0), and once it is there the two bodies may not
//    separate, so a rope pulled taut stays taut without rebound, as a contact pushed shut
//    stays shut. solver::Simulation turns the normal round before the solve and back after it;
//  - slack: an ordinary unbonded contact of the pair's law (the disks may approach and touch,
//    so the chain can shorten), that never pulls.
#pragma once

#include <algorithm>

#include "talus/laws/part.hpp"

namespace talus::laws {

struct MembraneLink {
  /// The link is nearer its length than contact: solved as the rope.
  static bool taut(Real g_star, Real length) { return g_star > 0.5 * length; }
  /// A taut link's terms: the gap may open up to the length within the step; frictionless,
  /// free to roll, no adhesion.
  static StepTerms taut_terms(const StepInput& in, Real length) {
    StepTerms out;
    out.shift_n = std::max(Real(0), length - in.g_star) / (in.theta * in.dt);
    return out;
  }
  /// Warm start of a taut link along the turned normal (stored as the contact's own impulse,
  /// a tension r_n < 0): last step's tension.
  static Real taut_warm_start(Real rn) { return std::max(Real(0), -rn); }
  /// Warm start of a slack link: no tension.
  static Real slack_warm_start(Real rn) { return std::max(Real(0), rn); }
  /// A new link's length: the gap at its creation (m), none when overlapping.
  static Real length(Real gap) { return std::max(gap, Real(0)); }
  /// The same with a stretch allowance (a fraction of l).
  static Real length(Real gap, Real stretch, Real lever) { return length(gap) + stretch * lever; }
};

}  // namespace talus::laws
