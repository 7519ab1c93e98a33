// Law part: Coulomb friction, T_max = mu_s (N + Na) (docs/model.md section 4).
#pragma once

#include <algorithm>
#include <array>

#include "talus/laws/local_problem.hpp"
#include "talus/laws/part.hpp"

namespace talus::laws {

struct CoulombFriction {
  struct Params {
    Real friction = 0.0;  ///< mu_s, Coulomb coefficient (-)
  };
  static constexpr std::array<Parameter<Params>, 1> parameters{{
      {"friction", &Params::friction, at_least(0), "-"},
  }};
  static constexpr unsigned features(const Params&) { return kNoFeature; }
  static void derive(const Params& p, const StepInput&, StepTerms& out) { out.mu = p.friction; }

  /// The sweep kernel's update of contact record `c` (contacts::ContactSolve: rt, mu, inv_wtt)
  /// without the rolling row, from its current relative tangential velocity u_t (impulse
  /// included, shift added) and nn = N' + Na: T' = clamp(T - u_t / W_tt, +-mu nn) with the
  /// stored 1 / W_tt.
  template <class Contact>
  static Real increment(const Contact& c, Real ut, Real nn) {
    const Real bound = c.mu * nn;
    return std::clamp(c.rt - ut * c.inv_wtt, -bound, bound);
  }
};

/// The exact projection of the tangential part without rolling, given N:
/// T = clamp(-(u_t + W_nt N) / W_tt, +-mu (N + Na)).
inline Real solve_tangential(const LocalProblem& p, Real n) {
  const Real bound = p.mu * (n + p.na);
  return std::clamp(-(p.ut + p.wnt * n) / p.wtt, -bound, bound);
}

}  // namespace talus::laws
