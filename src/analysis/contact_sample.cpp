#include "talus/analysis/contact_sample.hpp"

namespace talus::analysis {

Vec2 contact_branch(bool wall, const Vec2& normal, Real gap, Real radius_i, Real radius_j) {
  // The contact point is at the middle of the gap: r_j + gap/2 from j's centre (on a wall, the
  // wall's surface plus gap/2), r_i + gap/2 from i's.
  return wall ? (radius_i + 0.5 * gap) * normal : (radius_i + radius_j + gap) * normal;
}

ContactSample make_contact_sample(const ContactRecord& r) {
  ContactSample c;
  c.i = r.i;
  c.j = r.j;
  c.wall = r.wall;
  c.normal = r.normal;
  c.branch = contact_branch(r.wall, r.normal, r.gap, r.radius_i, r.radius_j);
  c.fn = r.force.dot(r.normal);
  c.ft = r.force.dot(perp_cw(r.normal));
  c.moment = r.moment;
  c.ut = r.ut;
  c.ur = r.ur;
  c.mu_s = r.mu_s;
  c.mu_r = r.mu_r;
  c.lever = r.wall ? r.radius_i : r.radius_i + r.radius_j;
  return c;
}

}  // namespace talus::analysis
