// The macroscopic strength of a straight wall line from the contact law of its disk-line
// contacts (thesis section 5.2.2, eqs. 5.1-5.4; docs/model.md, "Strength of a boundary line"),
// both ways: the line's friction angle phi*, adhesion A* and cohesion c from its mu_s and
// sigma_a, and the mu_s and sigma_a that give a target (phi*, c).
//
// All contacts between disks and a line share the line's normal, so their strengths add:
// along a length L of line carrying the contacts k (levers l_k, normal forces N_k, N/m),
//   sum T_k <= mu_s (sum N_k + sigma_a sum l_k)   (Coulomb with f_a = l_k sigma_a per contact)
// which, per unit length, is tau <= sigma tan phi* + c with
//   phi* = atan mu_s                         (eq. 5.1)
//   A*   = sigma_a sum l_k / L               (eq. 5.2)
//   c    = A* tan phi*                       (eq. 5.4).
// The thesis writes eq. 5.2 with sum d_k / L, the diameters of the disks on the line, and
// in a dense medium sum d_k / L ~ 1, A* ~ sigma_a (eq. 5.3). talus's lever of a disk on a
// wall is l = r (laws/part.hpp, StepInput::lever; docs/model.md, "Kinematics"), not d, so
// the factor here is sum l_k / L = sum r_k / L: 1/2 for the same dense row
// (kDenseLineLeverPerLength), and a line of sigma_a has A* ~ sigma_a / 2 in talus.
//
// Units (SI, 2D, forces per unit thickness N/m as everywhere in talus): sigma_a, A* and c in
// N/m^2 (a force per unit thickness per unit length: of contact for sigma_a, of line for A*
// and c); the thesis gives the same numbers as "kN/m" (Table 5.1, its 2D forces in N) and as
// "kPa" (Table 5.2). Angles in degrees, as the thesis's tables. Pure functions (no state, no
// communication: any rank may call them alone); errors are InputError naming every bad argument.
#pragma once

#include <algorithm>
#include <cmath>
#include <sstream>
#include <string>
#include <vector>

#include "talus/core/error.hpp"
#include "talus/core/types.hpp"

namespace talus::laws {

/// sum l_k / L of a dense row of disks touching a line (sum d_k / L = 1, the thesis's
/// eq. 5.3) with talus's lever l = r of a disk on a wall (-).
inline constexpr Real kDenseLineLeverPerLength = 0.5;

/// The contact parameters of a line: those of the pair law between the disks and the line.
struct LineContactParams {
  Real friction = 0;       ///< mu_s (-)
  Real bond_strength = 0;  ///< sigma_a of the disk-line bonds (N/m^2: f_a = l sigma_a, N/m)
};

/// A line's macroscopic strength (Mohr-Coulomb along the line: tau <= sigma tan phi* + c).
struct LineStrength {
  Real friction_angle_deg = 0;  ///< phi* (degrees)
  Real adhesion = 0;            ///< A* (N/m^2)
  Real cohesion = 0;            ///< c (N/m^2)
};

namespace detail {
inline Real degrees(Real rad) {
  return rad * 180.0 / kPi;
}
inline Real radians(Real deg) {
  return deg * kPi / 180.0;
}
/// Adds a diagnostic for `key` unless `ok`.
inline void check_argument(std::vector<Diagnostic>& errors, bool ok, const char* key, Real value,
                           const char* expected) {
  if (ok) return;
  std::ostringstream os;
  os << value << ": must be " << expected;
  errors.push_back(Diagnostic{"", 0, key, os.str()});
}
inline void check_lever(std::vector<Diagnostic>& errors, Real lever_per_length) {
  check_argument(errors, std::isfinite(lever_per_length) && lever_per_length > 0,
                 "lever_per_length", lever_per_length,
                 "> 0 (sum of the levers l = r of the disk-line contacts per unit length)");
}
}  // namespace detail

/// sum l_k / L from the thesis's sum d_k / L (-): talus's lever of a disk on a wall is its
/// radius, so half the diameters.
inline Real line_lever_per_length_of_diameters(Real diameters_per_length) {
  return diameters_per_length / 2;
}

/// Eqs. 5.1, 5.2, 5.4: a line's phi*, A* and c from its contact parameters and the sum of the
/// levers of its contacts per unit length (-; default: a dense row). InputError on mu_s < 0,
/// sigma_a < 0, lever_per_length <= 0 or a non-finite argument.
inline LineStrength line_strength(const LineContactParams& p,
                                  Real lever_per_length = kDenseLineLeverPerLength) {
  std::vector<Diagnostic> errors;
  detail::check_argument(errors, std::isfinite(p.friction) && p.friction >= 0, "friction",
                         p.friction, ">= 0");
  detail::check_argument(errors, std::isfinite(p.bond_strength) && p.bond_strength >= 0,
                         "bond_strength", p.bond_strength, ">= 0 (N/m^2)");
  detail::check_lever(errors, lever_per_length);
  if (!errors.empty()) throw InputError(std::move(errors));
  LineStrength s;
  s.friction_angle_deg = detail::degrees(std::atan(p.friction));
  s.adhesion = p.bond_strength * lever_per_length;
  s.cohesion = s.adhesion * p.friction;
  return s;
}

/// The inverse: the mu_s = tan phi* and sigma_a = c / (tan phi* sum l_k / L) that give a line
/// the friction angle phi* (degrees) and cohesion c (N/m^2). InputError unless phi* is in
/// (0, 90) degrees, c >= 0 and lever_per_length > 0; phi* = 0 is accepted with c = 0 only
/// (mu_s = 0 and sigma_a = 0: a frictionless line has no cohesion whatever its adhesion,
/// Table 5.2's weakened rupture surface).
inline LineContactParams line_contact_params(Real friction_angle_deg, Real cohesion,
                                             Real lever_per_length = kDenseLineLeverPerLength) {
  std::vector<Diagnostic> errors;
  const bool frictionless = friction_angle_deg == 0 && cohesion == 0;
  detail::check_argument(errors,
                         frictionless || (std::isfinite(friction_angle_deg) &&
                                          friction_angle_deg > 0 && friction_angle_deg < 90),
                         "friction_angle", friction_angle_deg,
                         "in (0, 90) degrees (0 only with cohesion 0: c = A* tan phi*)");
  detail::check_argument(errors, std::isfinite(cohesion) && cohesion >= 0, "cohesion", cohesion,
                         ">= 0 (N/m^2)");
  detail::check_lever(errors, lever_per_length);
  if (!errors.empty()) throw InputError(std::move(errors));
  LineContactParams p;
  if (frictionless) return p;
  p.friction = std::tan(detail::radians(friction_angle_deg));
  p.bond_strength = cohesion / (p.friction * lever_per_length);
  return p;
}

/// The steepest slope (degrees, in [phi*, 90]) at which a rigid block of weight w per unit
/// length of its contact with the line (N/m^2: weight per unit thickness over that length)
/// stays on a line of strength `s`: W sin theta <= mu_s (W cos theta + A* L), i.e.
/// sin(theta - phi*) <= c cos phi* / w, theta_c = phi* + asin(c cos phi* / w); 90 when the
/// block holds even on a vertical line. Sliding only: the block's tipping and the tension of
/// its upper bonds are not checked. InputError on w <= 0.
inline Real line_limit_slope_deg(const LineStrength& s, Real weight_per_length) {
  std::vector<Diagnostic> errors;
  detail::check_argument(errors, std::isfinite(weight_per_length) && weight_per_length > 0,
                         "weight_per_length", weight_per_length, "> 0 (N/m^2)");
  if (!errors.empty()) throw InputError(std::move(errors));
  const Real phi = detail::radians(s.friction_angle_deg);
  const Real x = s.cohesion * std::cos(phi) / weight_per_length;
  return std::min(90.0, s.friction_angle_deg + detail::degrees(std::asin(std::min(1.0, x))));
}

}  // namespace talus::laws
