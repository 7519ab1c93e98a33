// Law part: rolling friction, S_max = mu_r l (N + Na) (docs/model.md section 4). With it, the
// tangential and rolling impulses (T, S) minimise a strictly convex 2x2 box QP.
#pragma once

#include <algorithm>
#include <array>
#include <cmath>

#include "talus/laws/part.hpp"

namespace talus::laws {

struct RollingFriction {
  struct Params {
    Real rolling_friction = 0.0;  ///< mu_r, rolling coefficient (-); S_max = mu_r l (N + Na)
  };
  static constexpr std::array<Parameter<Params>, 1> parameters{{
      {"rolling_friction", &Params::rolling_friction, at_least(0), "-"},
  }};
  static constexpr unsigned features(const Params& p) {
    return p.rolling_friction > 0 ? kRollingRow : kNoFeature;
  }
  static void derive(const Params& p, const StepInput& in, StepTerms& out) {
    out.mu_r_l = p.rolling_friction * in.lever;
  }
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

}  // namespace talus::laws
