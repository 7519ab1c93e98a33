// The local Delassus block of a contact, W = H_c M^-1 H_c^T for its 3 rows (n, t, rolling),
// from the inverse masses (per axis) and inverse inertias of its two bodies. W_nr = 0 for
// disks and walls; W_nt != 0 only when a body's axis masses differ (a dynamic wall).
#pragma once

#include "talus/contacts/contact_list.hpp"
#include "talus/core/types.hpp"

namespace talus::solver {

/// The reciprocals of the block's diagonal the sweep multiplies by (W_nn, W_tt > 0: every
/// contact has a disk, of finite mass).
inline void set_inverse_diagonal(contacts::ContactSolve& c) {
  c.inv_wnn = 1 / c.wnn;
  c.inv_wtt = 1 / c.wtt;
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
