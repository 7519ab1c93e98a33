// The local Delassus block of a contact, W = H_c M^-1 H_c^T for its 3 rows (n, t, rolling),
// from the inverse masses (per axis) and inverse inertias of its two bodies. W_nr = 0 for
// disks and walls; W_nt != 0 only when a body's axis masses differ (a dynamic wall).
#pragma once

#include "talus/contacts/contact_list.hpp"
#include "talus/core/types.hpp"

namespace talus::solver {

inline void set_delassus_block(contacts::ContactSolve& c, const Vec2& ai, const Vec2& aj, Real ii,
                               Real ij) {
  const Vec2 t = perp_cw(c.n);
  const Vec2 nn = c.n.cwiseProduct(c.n), tt = t.cwiseProduct(t);
  c.wnn = nn.dot(ai + aj);
  c.wnt = c.n.x() * c.n.y() * ((ai.x() - ai.y()) + (aj.x() - aj.y()));
  c.wtt = tt.dot(ai + aj) + c.ri * c.ri * ii + c.rj * c.rj * ij;
  c.wtr = c.ri * ii - c.rj * ij;
  c.wrr = ii + ij;
}

}  // namespace talus::solver
