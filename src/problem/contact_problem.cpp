#include "talus/problem/contact_problem.hpp"

#include <cmath>
#include <numeric>
#include <sstream>

#include "talus/core/error.hpp"
#include "talus/solver/simulation.hpp"

namespace talus::problem {

using contacts::ContactSolve;

ContactProblem capture(const solver::Simulation& sim, const contacts::ContactList& list,
                       const solver::SolverBodies& bodies) {
  if (sim.coupling() != nullptr)
    throw InputError(
        "saving a contact problem needs a serial run (1 rank): a rank's share of a "
        "parallel run is not the whole problem");
  ContactProblem p;
  p.step = sim.step_index() + 1;
  p.dt = sim.step_settings().dt;
  p.n_disks = sim.disks().size();
  p.features.rolling = false;
  p.features.cohesion = false;
  p.features.coupled = false;
  p.position.assign(sim.disks().position().begin(), sim.disks().position().begin() + p.n_disks);
  p.radius.assign(sim.disks().radius().begin(), sim.disks().radius().begin() + p.n_disks);
  p.contacts = list.solve();
  p.lever.resize(list.size());
  p.keys.resize(list.size());
  for (std::size_t k = 0; k < list.size(); ++k) {
    const ContactSolve& c = p.contacts[k];
    p.lever[k] = list.info()[k].lever;
    p.keys[k] = list.info()[k].key;
    p.features.rolling = p.features.rolling || c.mu_r_l > 0;
    p.features.cohesion = p.features.cohesion || c.na > 0;
    p.features.coupled = p.features.coupled || c.wnt != 0;
  }
  // Undo the warm start's contribution: v_free = v - M^-1 H^T r_warm.
  p.free = bodies;
  std::vector<ContactSolve> negated = p.contacts;
  for (ContactSolve& c : negated) {
    c.rn = -c.rn;
    c.rt = -c.rt;
    c.rs = -c.rs;
  }
  solver::Nlgs::apply_impulses(negated, p.free);
  return p;
}

void validate(const ContactProblem& p, const std::string& where) {
  auto fail = [&](const std::string& what) { throw InputError(where + ": " + what); };
  const auto nb = static_cast<Index>(p.n_bodies());
  if (p.free.w.size() != p.free.v.size() || p.free.inv_mass.size() != p.free.v.size() ||
      p.free.inv_inertia.size() != p.free.v.size())
    fail("the body arrays have different lengths");
  if (p.n_disks < 0 || p.n_disks > nb) fail("n_disks is larger than the number of bodies");
  if (p.position.size() != static_cast<std::size_t>(p.n_disks) ||
      p.radius.size() != static_cast<std::size_t>(p.n_disks))
    fail("positions or radii do not match n_disks");
  if (p.lever.size() != p.contacts.size() || p.keys.size() != p.contacts.size())
    fail("the contact arrays have different lengths");
  if (!(p.dt > 0) || !std::isfinite(p.dt)) fail("dt must be finite and > 0");
  for (Index b = 0; b < nb; ++b) {
    const auto k = static_cast<std::size_t>(b);
    if (!p.free.v[k].allFinite() || !std::isfinite(p.free.w[k]) ||
        !p.free.inv_mass[k].allFinite() || !std::isfinite(p.free.inv_inertia[k]) ||
        p.free.inv_mass[k].minCoeff() < 0 || p.free.inv_inertia[k] < 0) {
      std::ostringstream os;
      os << "body " << b << " has a non-finite velocity or a negative or non-finite inverse mass";
      fail(os.str());
    }
  }
  for (std::size_t k = 0; k < p.contacts.size(); ++k) {
    const ContactSolve& c = p.contacts[k];
    std::ostringstream os;
    os << "contact " << k << " (" << p.keys[k].a << ", " << p.keys[k].b << ")";
    if (c.i < 0 || c.i >= p.n_disks || c.j < 0 || c.j >= nb || c.i == c.j)
      fail(os.str() + " has body indices outside the problem");
    const Real vals[] = {c.n.x(), c.n.y(), c.ri,      c.rj,      c.wnn,     c.wnt, c.wtt,
                         c.wtr,   c.wrr,   c.shift_n, c.shift_t, c.shift_r, c.mu,  c.mu_r_l,
                         c.na,    c.rn,    c.rt,      c.rs,      p.lever[k]};
    for (Real v : vals)
      if (!std::isfinite(v)) fail(os.str() + " has a non-finite value");
    if (std::abs(c.n.norm() - 1) > 1e-9) fail(os.str() + " has a normal that is not a unit vector");
    if (!(c.wnn > 0) || !(c.wtt > 0) || c.mu < 0 || c.mu_r_l < 0 || c.na < 0 || !(p.lever[k] > 0))
      fail(os.str() + " has W_nn or W_tt <= 0, a negative friction or adhesion, or a lever <= 0");
    // The rolling kernel's 2x2 solve divides by W_rr and by the (T, S) block's determinant.
    if (!(c.wrr > 0) || !(c.wtt * c.wrr - c.wtr * c.wtr > 0))
      fail(os.str() + " has W_rr <= 0 or a (T, S) block W_tt W_rr - W_tr^2 <= 0");
  }
}

solver::SolverBodies start_bodies(const ContactProblem& p,
                                  const std::vector<ContactSolve>& contacts) {
  solver::SolverBodies b = p.free;
  solver::Nlgs::apply_impulses(contacts, b);
  return b;
}

Solution solution_of(const std::vector<ContactSolve>& contacts, const solver::SolverBodies& b) {
  Solution s;
  s.rn.resize(contacts.size());
  s.rt.resize(contacts.size());
  s.rs.resize(contacts.size());
  for (std::size_t k = 0; k < contacts.size(); ++k) {
    s.rn[k] = contacts[k].rn;
    s.rt[k] = contacts[k].rt;
    s.rs[k] = contacts[k].rs;
  }
  s.v = b.v;
  s.w = b.w;
  return s;
}

void error_sums(const ContactProblem& p, const std::vector<ContactSolve>& iterate,
                const std::vector<std::size_t>& ids, const solver::SolverBodies& bodies,
                const std::vector<char>& count_body, const Solution& ref, double sums[6]) {
  for (int k = 0; k < 6; ++k) sums[k] = 0;
  std::vector<ContactSolve> unsplit(iterate.size());
  for (std::size_t q = 0; q < iterate.size(); ++q) {
    const std::size_t k = ids[q];
    const ContactSolve& c = iterate[q];
    const Real l = p.lever[k];
    const Real dn = c.rn - ref.rn[k], dt = c.rt - ref.rt[k], ds = (c.rs - ref.rs[k]) / l;
    sums[0] += dn * dn + dt * dt + ds * ds;
    const Real sl = ref.rs[k] / l;
    sums[1] += ref.rn[k] * ref.rn[k] + ref.rt[k] * ref.rt[k] + sl * sl;
    unsplit[q] = p.contacts[k];
    unsplit[q].rn = c.rn;
    unsplit[q].rt = c.rt;
    unsplit[q].rs = c.rs;
  }
  for (std::size_t b = 0; b < p.n_bodies(); ++b) {
    if (!count_body[b]) continue;
    const Vec2 im = p.free.inv_mass[b];
    const Real ii = p.free.inv_inertia[b];
    const Vec2 dv = bodies.v[b] - ref.v[b], dr = ref.v[b] - p.free.v[b];
    const Real dw = bodies.w[b] - ref.w[b], drw = ref.w[b] - p.free.w[b];
    for (int a = 0; a < 2; ++a)
      if (im[a] > 0) {
        sums[2] += dv[a] * dv[a] / im[a];
        sums[3] += dr[a] * dr[a] / im[a];
      }
    if (ii > 0) {
      sums[2] += dw * dw / ii;
      sums[3] += drw * drw / ii;
    }
  }
  solver::Nlgs::residual_sums(unsplit, bodies, p.features.rolling, sums[4], sums[5]);
}

Errors errors_from_sums(const double s[6]) {
  auto ratio = [](double num, double den) {
    if (num == 0) return 0.0;
    return den > 0 ? std::sqrt(num / den) : std::sqrt(num);
  };
  return Errors{ratio(s[0], s[1]), ratio(s[2], s[3]), ratio(s[4], s[5])};
}

Errors errors(const ContactProblem& p, const std::vector<ContactSolve>& iterate,
              const solver::SolverBodies& bodies, const Solution& reference) {
  std::vector<std::size_t> ids(iterate.size());
  std::iota(ids.begin(), ids.end(), std::size_t{0});
  std::vector<char> all(p.n_bodies(), 1);
  double s[6];
  error_sums(p, iterate, ids, bodies, all, reference, s);
  return errors_from_sums(s);
}

}  // namespace talus::problem
