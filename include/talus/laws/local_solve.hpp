// The exact solve of one contact's local problem (3 degrees of freedom: n, t, rolling),
// given its free local velocity and its local Delassus block W:
//
//   u = u_free + W r,   r = (N, T, S)
//   Signorini with adhesion:  u_n >= 0, N >= -Na, (N + Na) u_n = 0
//   Coulomb:                  |T| <= mu (N + Na), T = -sign(u_t) mu (N + Na) when u_t != 0
//   rolling friction:         |S| <= mu_r l (N + Na), same on w
//
// u_free includes the formal-velocity shifts (restitution, gap prediction). An impact from an
// open gap (restitution) adds a switch: the contact acts only if it closes within the step
// (LocalProblem::open_shift), and then aims at Newton's rebound velocity. For disks and
// for disks on walls W_nr = 0; W_nt = 0 except on a dynamic wall with unequal axis masses.
// With W_nt = 0 the solve is exact in one pass: N in closed form, then (T, S) as a 2x2 box QP
// by active sets; with W_nt != 0 the two parts are alternated to a fixed point.
//
// This is the exact reference solve, the oracle the tests check the sweep kernels against: it
// composes the parts' exact projections (solve_normal in laws/signorini.hpp, solve_tangential
// in laws/coulomb.hpp, box_qp_2x2 in laws/rolling.hpp). The residual (solver::Nlgs::residual)
// and the coupled kernel call it as it is.
#pragma once

#include <cmath>

#include "talus/laws/coulomb.hpp"
#include "talus/laws/local_problem.hpp"
#include "talus/laws/rolling.hpp"
#include "talus/laws/signorini.hpp"

namespace talus::laws {

/// Exact local solve. Rolling = false ignores the rolling row (S = 0).
template <bool Rolling, bool Coupled>
inline LocalImpulse solve_local(const LocalProblem& p) {
  LocalImpulse r;
  // A coupled block needs the fixed point; W_nt = 0 (every disk-disk contact) needs one pass.
  const int passes = Coupled && p.wnt != 0 ? 50 : 1;
  for (int it = 0; it < passes; ++it) {
    const LocalImpulse prev = r;
    r.n = solve_normal(p, Coupled ? r.t : 0.0);
    const Real nn = r.n + p.na;
    if constexpr (Rolling) {
      box_qp_2x2(p.wtt, p.wtr, p.wrr, p.ut + p.wnt * r.n, p.ur, p.mu * nn, p.mu_r_l * nn, r.t, r.s);
    } else {
      r.t = solve_tangential(p, r.n);
    }
    if constexpr (Coupled) {
      const Real scale = std::abs(r.n) + std::abs(r.t) + std::abs(r.s) + 1e-300;
      if (std::abs(r.n - prev.n) + std::abs(r.t - prev.t) + std::abs(r.s - prev.s) <= 1e-15 * scale)
        break;
    }
  }
  return r;
}

/// Runtime-dispatched form, for tests and tools.
inline LocalImpulse solve_local(const LocalProblem& p, bool rolling) {
  const bool coupled = p.wnt != 0;
  if (rolling) return coupled ? solve_local<true, true>(p) : solve_local<true, false>(p);
  return coupled ? solve_local<false, true>(p) : solve_local<false, false>(p);
}

}  // namespace talus::laws
