// What every contact-law part is made of (laws/registry.hpp lists the parts):
//  - its parameters as a table (key, member, allowed range, unit): the scene reader parses and
//    validates them, the resolved scene text writes them and the law table stores them from
//    this one declaration, so that a parameter is named once, in its part's header;
//  - the kernel feature it needs when a pair law uses it (rolling row, adhesion, impacts), from
//    which the sweep kernel is chosen;
//  - `derive`: the per-contact constants of the step (StepTerms) from its parameters and the
//    start-of-step state (StepInput), in the registry's order;
//  - the pieces of the local solve it owns: the incremental update the sweep kernel inlines and
//    the exact projection the residual and the reference solve (laws/local_solve.hpp) reuse.
#pragma once

#include <limits>
#include <string_view>

#include "talus/core/types.hpp"

namespace talus::laws {

/// An allowed interval of a parameter (what io::Range says in the reader's messages).
struct ParameterRange {
  Real lo = -std::numeric_limits<Real>::infinity();
  Real hi = std::numeric_limits<Real>::infinity();
  bool lo_open = false, hi_open = false;
};
constexpr ParameterRange at_least(Real v) {
  return {v, std::numeric_limits<Real>::infinity(), false, false};
}
constexpr ParameterRange above(Real v) {
  return {v, std::numeric_limits<Real>::infinity(), true, false};
}
constexpr ParameterRange between(Real a, Real b) {
  return {a, b, false, false};
}

/// One scene key of a part, `[[laws]] <key> = ...`, stored in `Params::*member`. Its default
/// is the member's initialiser.
template <class Params>
struct Parameter {
  std::string_view key;
  Real Params::*member;
  ParameterRange range;
  std::string_view unit;  ///< "-", "N/m^2", ...
};

/// Kernel features a part may need (a bit set; solver::KernelFeatures is made from it).
enum Feature : unsigned {
  kNoFeature = 0,
  kRollingRow = 1u << 0,  ///< the rolling row (S) in the local solve
  kAdhesion = 1u << 1,    ///< an adhesion impulse Na > 0 in the normal and friction bounds
  kImpacts = 1u << 2,     ///< impacts from an open gap (ContactSolve::open_shift)
};

/// The start-of-step state of one contact that the parts derive their constants from.
struct StepInput {
  Real dt = 0, theta = 0;       ///< time step (s), theta of the scheme (-)
  Real lever = 0;               ///< l: r_i + r_j, or r_i on a wall (m)
  Real un = 0, ut = 0, ur = 0;  ///< start-of-step relative velocities (m/s, m/s, rad/s)
  Real g_star = 0;              ///< predicted gap g + (1 - theta) dt u_n (m)
  bool bonded = false;          ///< an intact cement bond
};

/// The per-contact constants of one step (the law's columns of contacts::ContactSolve).
struct StepTerms {
  Real shift_n = 0, shift_t = 0, shift_r = 0;  ///< formal-velocity shifts (m/s, m/s, rad/s)
  Real mu = 0;                                 ///< mu_s (-)
  Real mu_r_l = 0;                             ///< mu_r l (m)
  Real na = 0;                                 ///< adhesion impulse Na (N s/m)
};

}  // namespace talus::laws
