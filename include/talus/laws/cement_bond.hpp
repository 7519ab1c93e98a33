// Law part: cement bonds (docs/model.md section 5) and the residual adhesion of unbonded
// touching contacts. A bond adds the adhesion Na = l sigma_a dt to the normal and friction
// bounds; it is created at a chosen instant for the pairs nearer than delta_cre l and breaks,
// for good, when one of its two recorded material points leaves the ellipse of half-axes
// eps_n l, eps_t l around the other. Its history (the recorded points, the accumulated sliding
// and rolling) goes with the contact when it migrates and into checkpoints.
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <optional>

#include "talus/core/archive.hpp"
#include "talus/laws/part.hpp"

namespace talus::laws {

/// A bond's history: the initial contact point as a material point of each body. The same
/// record holds a membrane link's length (laws/membrane_link.hpp).
struct BondHistory {
  Vec2 point_i = Vec2::Zero();  ///< in i's body frame (m)
  Vec2 point_j = Vec2::Zero();  ///< in j's body frame (m); absolute initial point for a wall
  Real gap0 = 0;                ///< gap when the bond was created; a link's length (m)
  Real slide = 0;               ///< accumulated sliding displacement int u_t dt (m)
  Real roll = 0;                ///< accumulated relative rotation int w dt (rad)

  /// Its size in doubles when a contact migrates (domain::Decomposition).
  static constexpr int kPacked = 7;
  void pack(double* out) const {
    out[0] = point_i.x();
    out[1] = point_i.y();
    out[2] = point_j.x();
    out[3] = point_j.y();
    out[4] = gap0;
    out[5] = slide;
    out[6] = roll;
  }
  void unpack(const double* in) {
    point_i = Vec2(in[0], in[1]);
    point_j = Vec2(in[2], in[3]);
    gap0 = in[4];
    slide = in[5];
    roll = in[6];
  }
  /// Saves or loads it (checkpoints).
  void checkpoint(core::Archive& ar) { ar(point_i, point_j, gap0, slide, roll); }
};

/// How a bond broke: the largest of its relative motions since creation.
enum class RuptureMode { tension, sliding, rolling };

/// An intact bond's motion at the end of a step, as the solver measures it (end-of-step
/// velocities and positions): what CementBond::end_of_step needs.
struct BondMotion {
  Real dt = 0;            ///< the step (s)
  Real slide_rate = 0;    ///< relative tangential velocity of the contact points (m/s)
  Real spin_rate = 0;     ///< relative spin w_i - w_j (rad/s)
  Real d_n = 0, d_t = 0;  ///< separation of the two recorded material points along n, t (m)
  Real lever = 0;         ///< l (m)
};

struct CementBond {
  using History = BondHistory;
  struct Params {
    Real bond_strength = 0.0;      ///< sigma_a of cement bonds (N/m^2 in 2D: f_a = l sigma_a, N/m)
    Real residual_adhesion = 0.0;  ///< sigma_a for unbonded touching contacts (same units)
    Real bond_create_gap = 0.02;   ///< delta_cre (-): bond if gap < delta_cre * l
    Real bond_eps_n = 0.02;        ///< epsilon_n (-): ellipse half-axis eps_n * l (normal)
    Real bond_eps_t = 0.02;        ///< epsilon_t (-): ellipse half-axis eps_t * l (tangential)
  };
  static constexpr std::array<Parameter<Params>, 5> parameters{{
      {"bond_strength", &Params::bond_strength, at_least(0), "N/m^2"},
      {"residual_adhesion", &Params::residual_adhesion, at_least(0), "N/m^2"},
      {"bond_create_gap", &Params::bond_create_gap, at_least(0), "-"},
      {"bond_eps_n", &Params::bond_eps_n, above(0), "-"},
      {"bond_eps_t", &Params::bond_eps_t, above(0), "-"},
  }};
  static constexpr unsigned features(const Params& p) {
    return p.bond_strength > 0 || p.residual_adhesion > 0 ? kAdhesion : kNoFeature;
  }
  /// The adhesion impulse: l sigma_a dt for an intact bond, the residual adhesion for a
  /// touching (predicted gap g* <= 0) unbonded contact, else 0.
  static void derive(const Params& p, const StepInput& in, StepTerms& out) {
    if (in.bonded)
      out.na = in.lever * p.bond_strength * in.dt;
    else if (in.g_star <= 0)
      out.na = in.lever * p.residual_adhesion * in.dt;
    else
      out.na = 0;
  }

  /// The law makes bonds at all (sigma_a > 0).
  static bool bonds(const Params& p) { return p.bond_strength > 0; }
  /// A contact of gap `gap` and lever l becomes bonded at the creation instant.
  static bool creates(const Params& p, Real gap, Real lever) {
    return bonds(p) && gap < p.bond_create_gap * lever;
  }
  /// The largest separation of a bond's bodies before it breaks, over l (-): how far bonded
  /// pairs are kept in the problem (the ghost layer's reach); 0 for a law without bonds.
  static Real reach_fraction(const Params& p) {
    return bonds(p) ? p.bond_create_gap + p.bond_eps_n + p.bond_eps_t : 0;
  }
  /// The ellipse criterion on the separation (d_n, d_t) of the two material points (m).
  static bool breaks(const Params& p, Real d_n, Real d_t, Real lever) {
    const Real en = d_n / (p.bond_eps_n * lever);
    const Real et = d_t / (p.bond_eps_t * lever);
    return !(en * en + et * et <= 1);
  }
  /// The rupture mode from the relative motions since creation (m): opening of the centres
  /// along the normal, sliding of the contact points, rolling arc l/2 |int w dt|. (Rolling
  /// moves the material points mostly along the normal at first, so the terms of the ellipse
  /// alone would call a bending failure "tension".)
  static RuptureMode mode(Real opening, Real sliding, Real rolling) {
    if (opening >= sliding && opening >= rolling) return RuptureMode::tension;
    return sliding >= rolling ? RuptureMode::sliding : RuptureMode::rolling;
  }
  /// The end of a step for an intact bond: its sliding and rolling accumulate, then the
  /// ellipse decides; a broken bond's mode (`opening()`: the centres' opening along the normal
  /// since creation, m, asked only then) is returned, nothing while it holds.
  template <class Opening>
  static std::optional<RuptureMode> end_of_step(const Params& p, const BondMotion& m, History& h,
                                                Opening&& opening) {
    h.slide += m.dt * m.slide_rate;
    h.roll += m.dt * m.spin_rate;
    if (!breaks(p, m.d_n, m.d_t, m.lever)) return std::nullopt;
    return mode(std::max(Real(0), opening()), std::abs(h.slide), 0.5 * m.lever * std::abs(h.roll));
  }
};

}  // namespace talus::laws
