// The local Delassus block of a contact, W = H_c M^-1 H_c^T for its 3 rows (n, t, rolling),
// from the inverse masses (per axis) and inverse inertias of its two bodies. W_nr = 0 for
// disks and walls; W_nt != 0 only when a body's axis masses differ (a dynamic wall).
#pragma once

#include "talus/contacts/contact_list.hpp"
#include "talus/core/types.hpp"

namespace talus::solver {

/// The reciprocals the sweep multiplies by: of the block's diagonal (W_nn, W_tt > 0: every
/// contact has a disk, of finite mass), and of W_rr and of the (T, S) block's determinant for
/// the rolling row (W_rr > 0 and det > 0 for a disk, whose inertia is finite; a contact whose
/// determinant is not positive gets 0, which problem validation refuses for rolling contacts).
inline void set_inverse_diagonal(contacts::ContactSolve& c) {
  c.inv_wnn = 1 / c.wnn;
  c.inv_wtt = 1 / c.wtt;
  const Real det = c.wtt * c.wrr - c.wtr * c.wtr;
  c.inv_wrr = c.wrr > 0 ? 1 / c.wrr : 0;
  c.inv_det_tr = det > 0 ? 1 / det : 0;
}

inline void set_delassus_block(contacts::ContactSolve& c, const Vec2& ai, const Vec2& aj, Real ii,
                               Real ij) {
  const Vec2 t = perp_cw(c.n);
  const Vec2 nn = c.n.cwiseProduct(c.n), tt = t.cwiseProduct(t);
  c.wnn = nn.dot(ai + aj);
  c.wnt = c.n.x() * c.n.y() * ((ai.x() - ai.y()) + (aj.x() - aj.y()));
  c.wtt = tt.dot(ai + aj) + c.ri * c.ri * ii + c.rj * c.rj * ij;
  c.wtr = c.ri * ii - c.rj * ij;
  c.wrr = ii + ij;
  set_inverse_diagonal(c);
}

}  // namespace talus::solver
