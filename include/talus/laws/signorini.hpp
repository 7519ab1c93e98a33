// Law part: Signorini's condition with adhesion on the normal impulse, with the gap prediction
// (docs/model.md section 4). No parameters of its own: the adhesion Na comes from the bond
// part (laws/cement_bond.hpp), impacts from restitution (laws/restitution.hpp).
#pragma once

#include <algorithm>
#include <array>

#include "talus/laws/local_problem.hpp"
#include "talus/laws/part.hpp"

namespace talus::laws {

struct SignoriniNormal {
  struct Params {};
  static constexpr std::array<Parameter<Params>, 0> parameters{};
  static constexpr unsigned features(const Params&) { return kNoFeature; }

  /// Gap prediction: a candidate open at the predicted gap g* > 0 acts on u_n + g* / (theta dt)
  /// (it acts only if it would close within the step).
  static void derive(const Params&, const StepInput& in, StepTerms& out) {
    if (in.g_star > 0) out.shift_n += in.g_star / (in.theta * in.dt);
  }

  /// The sweep kernel's update of contact record `c` (contacts::ContactSolve: rn, na, inv_wnn)
  /// from its current relative normal velocity u_n (impulse included, shift added):
  /// N' = max(-Na, N - u_n / W_nn) with the stored 1 / W_nn; Na = 0 without adhesion.
  template <bool Adhesion, class Contact>
  static Real increment(const Contact& c, Real un) {
    return std::max(Adhesion ? -c.na : 0.0, c.rn - un * c.inv_wnn);
  }
};

/// The exact projection of the normal part, given the tangential impulse T (through W_nt):
/// N = max(-Na, -(u_n + W_nt T) / W_nn); 0 for an open contact that does not close within the
/// step (u_n + W_nt T + open_shift >= 0).
inline Real solve_normal(const LocalProblem& p, Real t) {
  const Real un = p.un + p.wnt * t;
  if (!(un + p.open_shift < 0)) return 0;
  return std::max(-p.na, -un / p.wnn);
}

}  // namespace talus::laws
