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
#pragma once

#include <algorithm>
#include <cmath>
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

/// Minimises 0.5 x^T A x + b^T x over |x_0| <= c0, |x_1| <= c1 (A symmetric positive
/// definite, c >= 0), exactly: the unique KKT point among the nine active sets.
inline void box_qp_2x2(Real a00, Real a01, Real a11, Real b0, Real b1, Real c0, Real c1, Real& x0,
                       Real& x1) {
  // A point box (an inactive contact, N + Na = 0, or a frictionless link): x = 0, what the
  // search below returns too (at the corner the gradient b points away from, hence the signs
  // of the zeros), without its nine tests and six divisions: about 40 % of the contacts of a
  // settled packing are inactive, and the tests' outcomes are what mispredicts there.
  if (c0 == 0 && c1 == 0) {
    x0 = std::copysign(Real(0), -b0);
    x1 = std::copysign(Real(0), -b1);
    return;
  }
  // Free / free.
  const Real det = a00 * a11 - a01 * a01;
  x0 = (-b0 * a11 + b1 * a01) / det;
  x1 = (-b1 * a00 + b0 * a01) / det;
  if (std::abs(x0) <= c0 && std::abs(x1) <= c1) return;
  // One at a bound, the other free: x0 = +-c0.
  for (int s = -1; s <= 1; s += 2) {
    const Real y0 = s * c0;
    const Real y1 = -(b1 + a01 * y0) / a11;
    const Real g0 = a00 * y0 + a01 * y1 + b0;  // gradient along x0
    if (std::abs(y1) <= c1 && s * g0 <= 0) {
      x0 = y0;
      x1 = y1;
      return;
    }
  }
  for (int s = -1; s <= 1; s += 2) {
    const Real y1 = s * c1;
    const Real y0 = -(b0 + a01 * y1) / a00;
    const Real g1 = a01 * y0 + a11 * y1 + b1;
    if (std::abs(y0) <= c0 && s * g1 <= 0) {
      x0 = y0;
      x1 = y1;
      return;
    }
  }
  // Both at bounds: the gradient must point outwards on each.
  for (int s0 = -1; s0 <= 1; s0 += 2) {
    for (int s1 = -1; s1 <= 1; s1 += 2) {
      const Real y0 = s0 * c0, y1 = s1 * c1;
      const Real g0 = a00 * y0 + a01 * y1 + b0;
      const Real g1 = a01 * y0 + a11 * y1 + b1;
      if (s0 * g0 <= 0 && s1 * g1 <= 0) {
        x0 = y0;
        x1 = y1;
        return;
      }
    }
  }
  // Unreachable for a positive definite A; keep the projection of the free solution.
  x0 = std::clamp(x0, -c0, c0);
  x1 = std::clamp(x1, -c1, c1);
}

/// The same minimiser without divisions or an active-set search, from the stored 1 / a00,
/// 1 / a11 and 1 / det (det = a00 a11 - a01^2 > 0): the sweep kernel's form. Eliminating x1,
/// phi(x0) = min over |x1| <= c1 is convex with phi'(x0) = a00 x0 + a01 x1*(x0) + b0, where
/// x1*(x0) = clamp(-(b1 + a01 x0) / a11, +-c1); phi' is continuous, piecewise linear and
/// increasing. When the free minimiser's x1 is inside its bounds, phi' vanishes at the free
/// x0 = -(b0 + a01 x1_free) / a00; otherwise on the piece where x1 sits at the bound the
/// free x1 overshoots (phi' is positive on the inner piece beyond the free x0), at
/// x0 = -(b0 + a01 x1_bound) / a00: in both cases at -(b0 + a01 clamp(x1_free)) / a00. Then
/// x0 = clamp(that, +-c0) and x1 = x1*(x0): 10 flops and three clamps, where box_qp_2x2
/// tries up to nine active sets with up to six divisions. (The clamps are left to the
/// compiler, which makes some of them branches: forced to min/max instructions they made the
/// sweep 10-20 % slower, a longer dependency chain through the bodies' velocities.)
inline void box_qp_2x2_reciprocal(Real a00, Real a01, Real inv_a00, Real inv_a11, Real inv_det,
                                  Real b0, Real b1, Real c0, Real c1, Real& x0, Real& x1) {
  const Real x1_free = (a01 * b0 - a00 * b1) * inv_det;
  x0 = std::clamp(-(b0 + a01 * std::clamp(x1_free, -c1, c1)) * inv_a00, -c0, c0);
  x1 = std::clamp(-(b1 + a01 * x0) * inv_a11, -c1, c1);
}

/// Normal part: N = max(-Na, -(u_n + W_nt T) / W_nn); 0 for an open contact that does not
/// close within the step (u_n + W_nt T + open_shift >= 0).
inline Real solve_normal(const LocalProblem& p, Real t) {
  const Real un = p.un + p.wnt * t;
  if (!(un + p.open_shift < 0)) return 0;
  return std::max(-p.na, -un / p.wnn);
}

/// Tangential part without rolling: T = clamp(-(u_t + W_nt N) / W_tt, +-mu (N + Na)).
inline Real solve_tangential(const LocalProblem& p, Real n) {
  const Real bound = p.mu * (n + p.na);
  return std::clamp(-(p.ut + p.wnt * n) / p.wtt, -bound, bound);
}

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
