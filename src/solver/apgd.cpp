#include "talus/solver/apgd.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>
#include <string>

#include "talus/core/error.hpp"
#include "talus/core/log.hpp"

namespace talus::solver {

using contacts::ContactSolve;

namespace {

/// The projection of z = (zn, zt, zs) onto the admissible impulses of one contact,
/// {N >= -Na, |T| <= mu (N + Na), |S| <= b (N + Na)} (b = mu_r l), in the metric
/// wn dN^2 + wt dT^2 + wr dS^2. For a given N' = N + Na the best T and S are the clamps of zt
/// and zs; what remains is the convex function of N' >= 0
///   phi(N') = wn (N' - n0)^2 + wt (|zt| - mu N')_+^2 + wr (|zs| - b N')_+^2,  n0 = zn + Na,
/// whose derivative is continuous, increasing and linear between the breakpoints |zt| / mu and
/// |zs| / b: its root is found on the segment where the derivative changes sign. Exact.
inline void project_cone(Real wn, Real wt, Real wr, Real mu, Real b, Real na, Real zn, Real zt,
                         Real zs, Real& n, Real& t, Real& s) {
  const Real n0 = zn + na, a = std::abs(zt), c = std::abs(zs);
  // phi'(N') / 2, with the terms switched on (a term is on where N' is below its breakpoint).
  auto slope = [&](Real np, bool t_on, bool s_on) {
    return wn * (np - n0) - (t_on ? wt * mu * (a - mu * np) : 0.0) -
           (s_on ? wr * b * (c - b * np) : 0.0);
  };
  auto root = [&](bool t_on, bool s_on) {
    const Real num = wn * n0 + (t_on ? wt * mu * a : 0.0) + (s_on ? wr * b * c : 0.0);
    const Real den = wn + (t_on ? wt * mu * mu : 0.0) + (s_on ? wr * b * b : 0.0);
    return num / den;
  };
  constexpr Real inf = std::numeric_limits<Real>::infinity();
  const Real pt = mu > 0 ? a / mu : inf, ps = b > 0 ? c / b : inf;
  Real np = 0;
  if (slope(0, true, true) < 0) {
    // Breakpoints in increasing order; on [0, lo] both terms are on, on [lo, hi] only the
    // one with the larger breakpoint, beyond hi none. An infinite breakpoint belongs to a
    // term of zero weight (mu or b = 0), on or off alike.
    const bool t_first = pt <= ps;
    const Real lo = t_first ? pt : ps, hi = t_first ? ps : pt;
    if (lo == inf || slope(lo, true, true) >= 0)
      np = root(true, true);
    else if (hi == inf || slope(hi, !t_first, t_first) >= 0)
      np = root(!t_first, t_first);
    else
      np = root(false, false);
    np = std::max(np, Real(0));
  }
  n = np - na;
  t = std::copysign(std::min(a, mu * np), zt);
  s = std::copysign(std::min(c, b * np), zs);
}

/// Relative local velocities u = H v + shift of contact c.
struct LocalVelocity {
  Real n, t, r;
};
inline LocalVelocity local_velocity(const ContactSolve& c, const Vec2* v, const Real* w) {
  const Vec2 dv = v[c.i] - v[c.j];
  return {dv.dot(c.n) + c.shift_n, dv.dot(perp_cw(c.n)) + c.ri * w[c.i] + c.rj * w[c.j] + c.shift_t,
          w[c.i] - w[c.j] + c.shift_r};
}

}  // namespace

void Apgd::set_tolerance(Real tolerance) {
  TALUS_REQUIRE(tolerance > 0, "APGD tolerance must be > 0");
  settings_.tolerance = tolerance;
}

Apgd::Apgd(ApgdSettings settings, KernelFeatures features)
    : settings_(settings), features_(features) {
  TALUS_REQUIRE(settings_.tolerance > 0, "APGD tolerance must be > 0");
  TALUS_REQUIRE(
      settings_.max_iterations >= 1 && settings_.check_every >= 1 && settings_.shift_every >= 1,
      "bad APGD iteration counts");
}

void Apgd::scatter(const std::vector<ContactSolve>& contacts, const std::vector<Real>& x,
                   std::vector<Vec2>& v, std::vector<Real>& w) const {
  // v = v_free + M^-1 H^T x, from scratch: no round-off carried from one iterate to the next.
  v = v_free_;
  w = w_free_;
  const std::size_t nc = contacts.size();
  for (std::size_t k = 0; k < nc; ++k) {
    const ContactSolve& c = contacts[k];
    const Real rn = x[3 * k], rt = x[3 * k + 1], rs = x[3 * k + 2];
    const Vec2 f = rn * c.n + rt * perp_cw(c.n);
    const auto i = static_cast<std::size_t>(c.i), j = static_cast<std::size_t>(c.j);
    v[i] += inv_mass_[i].cwiseProduct(f);
    v[j] -= inv_mass_[j].cwiseProduct(f);
    w[i] += inv_inertia_[i] * (c.ri * rt + rs);
    w[j] += inv_inertia_[j] * (c.rj * rt - rs);
  }
}

void Apgd::update_shift(const std::vector<ContactSolve>& contacts, const SolverBodies& b) {
  const bool rolling = features_.rolling;
  shift_.resize(contacts.size());
  for (std::size_t k = 0; k < contacts.size(); ++k) {
    const ContactSolve& c = contacts[k];
    const LocalVelocity u = local_velocity(c, b.v.data(), b.w.data());
    shift_[k] = c.mu * std::abs(u.t) + (rolling ? c.mu_r_l * std::abs(u.r) : 0.0);
  }
  since_shift_ = 0;
}

void Apgd::start(std::vector<ContactSolve>& contacts, const SolverBodies& free_bodies,
                 SolverBodies& bodies) {
  const std::size_t nb = free_bodies.size(), nc = contacts.size();
  for (const ContactSolve& c : contacts)
    if (c.open_shift != -std::numeric_limits<Real>::infinity())
      throw RuntimeError(
          "APGD: a contact has an impact switch (restitution_n > 0), which is not a convex "
          "set of impulses; solve such scenes with solver.method = \"nlgs\"");
  v_free_ = free_bodies.v;
  w_free_ = free_bodies.w;
  inv_mass_ = free_bodies.inv_mass;
  inv_inertia_ = free_bodies.inv_inertia;
  mass_.resize(nb);
  inertia_.resize(nb);
  for (std::size_t b = 0; b < nb; ++b) {
    const Vec2 im = free_bodies.inv_mass[b];
    mass_[b] = Vec2(im.x() > 0 ? 1 / im.x() : 0.0, im.y() > 0 ? 1 / im.y() : 0.0);
    inertia_[b] = free_bodies.inv_inertia[b] > 0 ? 1 / free_bodies.inv_inertia[b] : 0.0;
  }
  x_old_.resize(3 * nc);
  x_trial_.resize(3 * nc);
  const bool rolling = features_.rolling;
  for (std::size_t k = 0; k < nc; ++k) {
    ContactSolve& c = contacts[k];
    if (!rolling) c.rs = 0;  // no rolling row: S = 0, as the residual takes it
    x_old_[3 * k] = c.rn;
    x_old_[3 * k + 1] = c.rt;
    x_old_[3 * k + 2] = c.rs;
  }
  bodies = free_bodies;
  scatter(contacts, x_old_, bodies.v, bodies.w);
  v_old_ = bodies.v;
  w_old_ = bodies.w;
  v_y_ = bodies.v;
  w_y_ = bodies.w;
  theta_ = 1;
  beta_ = 0;
  if (!(lipschitz_ > 0) || !std::isfinite(lipschitz_)) lipschitz_ = 1;
  if (settings_.shift_every > 1) update_shift(contacts, bodies);
}

void Apgd::iterate(std::vector<ContactSolve>& contacts, SolverBodies& bodies) {
  const std::size_t nc = contacts.size(), nb = bodies.size();
  const bool rolling = features_.rolling;
  const bool frozen = settings_.shift_every > 1;
  if (frozen && since_shift_ >= settings_.shift_every) {
    // A new convex problem: the momentum of the last one does not belong to it.
    update_shift(contacts, bodies);
    theta_ = 1;
    beta_ = 0;
  }
  // The extrapolated point y = x + beta (x - x_old): its velocities by linearity.
  const Real beta = beta_;
  for (std::size_t b = 0; b < nb; ++b) {
    v_y_[b] = bodies.v[b] + beta * (bodies.v[b] - v_old_[b]);
    w_y_[b] = bodies.w[b] + beta * (bodies.w[b] - w_old_[b]);
  }
  const Vec2* vy = v_y_.data();
  const Real* wy = w_y_.data();
  double restart_dot = 0;
  for (int attempt = 0;; ++attempt) {
    const Real step = 1 / lipschitz_;
    double dx2 = 0;  // |x_trial - y|^2 in the metric diag(W)
    restart_dot = 0;
    for (std::size_t k = 0; k < nc; ++k) {
      const ContactSolve& c = contacts[k];
      const Real yn = c.rn + beta * (c.rn - x_old_[3 * k]);
      const Real yt = c.rt + beta * (c.rt - x_old_[3 * k + 1]);
      const Real ys = c.rs + beta * (c.rs - x_old_[3 * k + 2]);
      const LocalVelocity u = local_velocity(c, vy, wy);
      // The gradient W y + b with the De Saxce shift, frozen or taken at y.
      const Real shift =
          frozen ? shift_[k] : c.mu * std::abs(u.t) + (rolling ? c.mu_r_l * std::abs(u.r) : 0.0);
      const Real gn = u.n + shift, gt = u.t, gs = rolling ? u.r : 0.0;
      Real n, t, s;
      project_cone(c.wnn, c.wtt, c.wrr, c.mu, rolling ? c.mu_r_l : 0.0, c.na,
                   yn - step * gn * c.inv_wnn, yt - step * gt * c.inv_wtt,
                   rolling ? ys - step * gs * c.inv_wrr : 0.0, n, t, s);
      x_trial_[3 * k] = n;
      x_trial_[3 * k + 1] = t;
      x_trial_[3 * k + 2] = s;
      const Real dn = n - yn, dt = t - yt, ds = s - ys;
      dx2 += c.wnn * dn * dn + c.wtt * dt * dt + (rolling ? c.wrr * ds * ds : 0.0);
      restart_dot += gn * (n - c.rn) + gt * (t - c.rt) + gs * (s - c.rs);
    }
    scatter(contacts, x_trial_, v_trial_, w_trial_);
    // Sufficient decrease of the quadratic: (x - y)^T W (x - y) = |M^-1/2 H^T (x - y)|^2 (the
    // kinetic norm of the velocity change) at most L |x - y|^2 in the scaled metric.
    double kinetic = 0;
    for (std::size_t b = 0; b < nb; ++b) {
      const Vec2 dv = v_trial_[b] - vy[b];
      const Real dw = w_trial_[b] - wy[b];
      kinetic +=
          mass_[b].x() * dv.x() * dv.x() + mass_[b].y() * dv.y() * dv.y() + inertia_[b] * dw * dw;
    }
    if (kinetic <= lipschitz_ * dx2 * (1 + 1e-12) || attempt >= 60) break;
    lipschitz_ *= 2;
    ++backtracks_;
  }
  // Accept: x_old <- x, x <- trial, and the velocities alike.
  for (std::size_t k = 0; k < nc; ++k) {
    ContactSolve& c = contacts[k];
    x_old_[3 * k] = c.rn;
    x_old_[3 * k + 1] = c.rt;
    x_old_[3 * k + 2] = c.rs;
    c.rn = x_trial_[3 * k];
    c.rt = x_trial_[3 * k + 1];
    c.rs = x_trial_[3 * k + 2];
  }
  v_old_.swap(bodies.v);
  w_old_.swap(bodies.w);
  bodies.v.swap(v_trial_);
  bodies.w.swap(w_trial_);
  if (settings_.restart && restart_dot > 0) {
    // The step went uphill along the gradient: restart the momentum.
    theta_ = 1;
    beta_ = 0;
    ++restarts_;
  } else {
    const Real th = theta_;
    const Real next = 0.5 * (-th * th + th * std::sqrt(th * th + 4));
    beta_ = th * (1 - th) / (th * th + next);
    theta_ = next;
  }
  lipschitz_ *= 0.9;
  ++since_shift_;
}

SolveReport Apgd::solve(contacts::ContactList& list, SolverBodies& bodies, std::int64_t step,
                        StepCounters& counters) {
  SolveReport report;
  std::vector<ContactSolve>& contacts = list.solve();
  const bool rolling = features_.rolling;
  double global[4];
  round_off_sums(contacts, bodies, speed_, global);
  if (global[0] == 0) {
    report.converged = true;
    report.not_converged_steps = counters.not_converged;
    report.guard_extended_steps = counters.guard_extended;
    return report;
  }
  const Real floor_energy = kRoundOffFloor * kRoundOffFloor * global[3];
  // The free velocities: the warm start's contribution taken off the bodies.
  SolverBodies free_bodies = bodies;
  for (const ContactSolve& c : contacts) {
    const Vec2 f = c.rn * c.n + c.rt * perp_cw(c.n);
    free_bodies.v[c.i] -= free_bodies.inv_mass[c.i].cwiseProduct(f);
    free_bodies.v[c.j] += free_bodies.inv_mass[c.j].cwiseProduct(f);
    free_bodies.w[c.i] -= free_bodies.inv_inertia[c.i] * (c.ri * c.rt + c.rs);
    free_bodies.w[c.j] -= free_bodies.inv_inertia[c.j] * (c.rj * c.rt - c.rs);
  }
  start(contacts, free_bodies, bodies);
  int checked_at = -1;
  auto check = [&](int it) {
    double num = 0, den = 0;
    Nlgs::residual_sums(contacts, bodies, rolling, num, den);
    checked_at = it;
    report.residual = num == 0 ? 0.0 : (den > 0 ? std::sqrt(num / den) : std::sqrt(num));
    return report.residual < settings_.tolerance || num <= floor_energy;
  };
  // The warm start may already be a solution (a pile at rest): no iteration then.
  if (settings_.min_iterations <= 0 && check(0)) report.converged = true;
  for (int it = 1; it <= settings_.max_iterations && !report.converged; ++it) {
    iterate(contacts, bodies);
    report.sweeps = it;
    if (it < settings_.min_iterations) continue;
    if (it % settings_.check_every != 0 && it != settings_.max_iterations) continue;
    if (check(it)) report.converged = true;
  }
  if (checked_at != report.sweeps) check(report.sweeps);
  if (!report.converged) {
    ++counters.not_converged;
    constexpr std::int64_t kReported = 10;  // as NLGS: the first ones one by one, then counted
    if (counters.not_converged <= kReported) {
      std::ostringstream os;
      os << "step " << step << ": APGD did not converge in " << settings_.max_iterations
         << " iterations (residual " << report.residual << ", tolerance " << settings_.tolerance
         << "); " << counters.not_converged << " non-converged step(s) so far"
         << (counters.not_converged == kReported ? "; further ones are only counted" : "");
      log::warning(os.str());
    }
  }
  report.not_converged_steps = counters.not_converged;
  report.guard_extended_steps = counters.guard_extended;
  return report;
}

}  // namespace talus::solver
