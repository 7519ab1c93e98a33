// One contact's local problem and its impulses: what the exact local solve
// (laws/local_solve.hpp) and the parts' projections take and return.
#pragma once

#include <algorithm>
#include <limits>

#include "talus/core/types.hpp"

namespace talus::laws {

struct LocalProblem {
  Real wnn = 0, wnt = 0, wtt = 0, wtr = 0, wrr = 0;  ///< Delassus block (symmetric, W_nr = 0)
  Real un = 0, ut = 0, ur = 0;  ///< free local velocities incl. shifts (m/s, m/s, rad/s)
  Real mu = 0;                  ///< mu_s
  Real mu_r_l = 0;              ///< mu_r * l (m)
  Real na = 0;                  ///< adhesion impulse (N s/m)
  /// An open contact acts only when un + W_nt T + open_shift < 0 (it closes within the step:
  /// see contacts::ContactSolve::open_shift); -infinity: always (the plain law).
  Real open_shift = -std::numeric_limits<Real>::infinity();
};

struct LocalImpulse {
  Real n = 0, t = 0, s = 0;
};

/// The admissible impulses for a given normal impulse N (the Tresca box of N, what the global
/// solvers bound the unknowns by): N >= -Na, |T| <= mu (N + Na), |S| <= mu_r l (N + Na), with
/// N + Na taken as 0 when N is below -Na.
struct ImpulseBox {
  Real n_min = 0;  ///< -Na (N s/m)
  Real t_max = 0;  ///< N s/m
  Real s_max = 0;  ///< N s
};
inline ImpulseBox impulse_box(Real mu, Real mu_r_l, Real na, Real n) {
  const Real nn = std::max(Real(0), n + na);
  return ImpulseBox{-na, mu * nn, mu_r_l * nn};
}

}  // namespace talus::laws
