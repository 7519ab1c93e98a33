// Law part: restitution, the formal velocities u_n+ + rho_n u_n-, u_t+ + rho_t u_t-,
// w+ + rho_r w- (docs/model.md section 4; all zero in the thesis). An impact from an open gap
// (rho_n > 0) needs the impact law of contacts::ContactSolve::open_shift
// (solver::Simulation::prepare_impacts), which only the full kernel's local solve handles.
#pragma once

#include <algorithm>
#include <array>
#include <cmath>

#include "talus/laws/part.hpp"

namespace talus::laws {

struct Restitution {
  struct Params {
    Real restitution_n = 0.0;  ///< rho_n (-), formal velocity u_n+ + rho_n u_n-
    Real restitution_t = 0.0;  ///< rho_t (-)
    Real restitution_r = 0.0;  ///< rho_r (-)
  };
  static constexpr std::array<Parameter<Params>, 3> parameters{{
      {"restitution_n", &Params::restitution_n, between(0, 1), "-"},
      {"restitution_t", &Params::restitution_t, between(0, 1), "-"},
      {"restitution_r", &Params::restitution_r, between(0, 1), "-"},
  }};
  static constexpr unsigned features(const Params& p) { return impacts(p) ? kImpacts : kNoFeature; }
  /// Impacts from an open gap switch on within the sweep (rho_n > 0).
  static constexpr bool impacts(const Params& p) { return p.restitution_n > 0; }
  struct Impact;
  static Impact impact(const Params& p, Real g0, Real u0, Real a, Real dt, Real theta);

  /// The shifts' restitution terms. Before SignoriniNormal::derive, which adds the gap term.
  static void derive(const Params& p, const StepInput& in, StepTerms& out) {
    out.shift_n = p.restitution_n * in.un;
    out.shift_t = p.restitution_t * in.ut;
    out.shift_r = p.restitution_r * in.ur;
  }
};

/// Newton's impact law at the moment of contact, for a contact open at the start of the step
/// (gap g0 > 0) with rho_n > 0 (solver::Simulation::prepare_impacts): its normal shift and
/// its switch (contacts::ContactSolve::open_shift).
struct Restitution::Impact {
  Real shift_n = 0;     ///< m/s
  Real open_shift = 0;  ///< m/s
};

/// The relative normal motion under the external loads alone, g0 + u0 tau + a tau^2 / 2
/// (u0 the start-of-step normal velocity, a from the free velocities), gives the instant tau
/// of the impact and the approach velocity u_imp = u0 + a tau; the end-of-step target is the
/// rebound -rho_n u_imp followed by the free motion over the rest of the step, so that the
/// velocity after the step is the exact one. Pushed shut by other contacts instead (no
/// closure under the loads alone), the approach velocity is u0. The contact acts only if it
/// closes within the step: the end-of-step gap g0 + dt ((1 - theta) u0 + theta u) < 0 for the
/// velocity u it would have without its own impulse.
inline Restitution::Impact Restitution::impact(const Params& p, Real g0, Real u0, Real a, Real dt,
                                               Real theta) {
  // Smallest root in (0, dt] of g0 + u0 tau + a tau^2 / 2 = 0, in the form without
  // cancellation: tau = 2 g0 / (-u0 + sqrt(u0^2 - 2 a g0)).
  Real target = -p.restitution_n * std::min(u0, Real(0));
  const Real disc = u0 * u0 - 2 * a * g0;
  if (disc >= 0) {
    const Real den = -u0 + std::sqrt(disc);
    const Real tau = den > 0 ? 2 * g0 / den : dt + 1;
    if (tau <= dt) target = -p.restitution_n * (u0 + a * tau) + a * (dt - tau);
  }
  const Real g_star = g0 + (1 - theta) * dt * u0;
  Impact out;
  out.shift_n = -target;
  out.open_shift = target + g_star / (theta * dt);
  return out;
}

}  // namespace talus::laws
