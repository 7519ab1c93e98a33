#include "talus/solver/nlgs.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <numeric>
#include <random>
#include <sstream>
#include <utility>

#include "talus/core/error.hpp"
#include "talus/core/log.hpp"
#include "talus/laws/coulomb.hpp"
#include "talus/laws/local_solve.hpp"
#include "talus/laws/rolling.hpp"
#include "talus/laws/signorini.hpp"

namespace talus::solver {

using contacts::ContactSolve;

namespace {

/// Measures accumulated over one sweep (only on check sweeps).
struct SweepMeasures {
  Real sum_n = 0;
  Real dr_w_dr = 0;  // sum dr^T W dr
  Real r_w_r = 0;    // sum r^T W r
};

/// The relative residual from its W-norm sums: sqrt(num / den), sqrt(num) when den = 0.
inline Real residual_ratio(double num, double den) {
  if (num == 0) return 0;
  return den > 0 ? std::sqrt(num / den) : std::sqrt(num);
}

inline Real w_norm2(const ContactSolve& c, Real dn, Real dt, Real ds) {
  return c.wnn * dn * dn + 2 * c.wnt * dn * dt + c.wtt * dt * dt + 2 * c.wtr * dt * ds +
         c.wrr * ds * ds;
}

/// The kernel's template code: one bit per feature. kCoupled: some contacts need the general
/// local solve (needs_general), chosen per contact; kGeneral: every contact takes it (the
/// all-features reference kernel, NlgsSettings::force_full_kernel).
enum KernelBit : unsigned {
  kRolling = 1u << 0,
  kCohesion = 1u << 1,
  kCoupled = 1u << 2,
  kGeneral = 1u << 3
};
constexpr unsigned kKernelBits = 4;

/// Whether contact c needs the general local solve: a coupled block (W_nt != 0, a contact
/// with a dynamic wall of unequal axis masses whose normal is not along an axis) or an
/// impact from an open gap (ContactSolve::open_shift). Every other contact, on such a wall
/// too (a flat wall's normal along its axis gives W_nt = 0 exactly), takes the fast form.
inline bool needs_general(const ContactSolve& c) {
  return c.wnt != 0 || c.open_shift != -std::numeric_limits<Real>::infinity();
}

/// The exact local solve of contact c with the others frozen, from the bodies' current
/// velocities (its own impulse included), for W_nt = 0 and no impact switch: the rows in the
/// incremental form N' = max(-Na, N - u_n / W_nn), T' = clamp(T - u_t / W_tt, +-mu (N' + Na)),
/// multiplying by the stored reciprocals (a division on the chain from one update to the
/// next costs several times a product's latency).
template <bool Rolling, bool Cohesion>
inline laws::LocalImpulse fast_local(const ContactSolve& c, const Vec2* __restrict v,
                                     const Real* __restrict w) {
  const Index i = c.i, j = c.j;
  const Vec2 t = perp_cw(c.n);
  const Vec2 dv = v[i] - v[j];
  laws::LocalImpulse r;
  const Real un = dv.dot(c.n) + c.shift_n;  // current local velocities
  const Real ut = dv.dot(t) + c.ri * w[i] + c.rj * w[j] + c.shift_t;
  r.n = laws::SignoriniNormal::increment<Cohesion>(c, un);
  const Real nn = Cohesion ? r.n + c.na : r.n;
  if constexpr (Rolling) {
    // The 2x2 box QP over (T, S) takes the free velocities (this contact's T, S removed).
    const Real ur = w[i] - w[j] + c.shift_r;
    laws::box_qp_2x2_reciprocal(c.wtt, c.wtr, c.inv_wtt, c.inv_wrr, c.inv_det_tr,
                                ut - c.wtt * c.rt - c.wtr * c.rs, ur - c.wtr * c.rt - c.wrr * c.rs,
                                c.mu * nn, c.mu_r_l * nn, r.t, r.s);
  } else {
    r.t = laws::CoulombFriction::increment(c, ut, nn);
  }
  return r;
}

/// The same solution by laws::solve_local, from the free velocities (this contact's impulse
/// removed): the W_nt fixed point and the impact switch.
template <bool Rolling, bool Cohesion>
inline laws::LocalImpulse general_local(const ContactSolve& c, const Vec2* __restrict v,
                                        const Real* __restrict w) {
  const Index i = c.i, j = c.j;
  const Vec2 t = perp_cw(c.n);
  const Vec2 dv = v[i] - v[j];
  laws::LocalProblem p;
  p.wnn = c.wnn;
  p.wtt = c.wtt;
  p.wnt = c.wnt;
  p.un = dv.dot(c.n) - c.wnn * c.rn - c.wnt * c.rt + c.shift_n;
  p.ut = dv.dot(t) + c.ri * w[i] + c.rj * w[j] - c.wtt * c.rt - c.wnt * c.rn + c.shift_t;
  if constexpr (Rolling) {
    p.wtr = c.wtr;
    p.wrr = c.wrr;
    p.ut -= c.wtr * c.rs;
    p.ur = w[i] - w[j] - c.wtr * c.rt - c.wrr * c.rs + c.shift_r;
    p.mu_r_l = c.mu_r_l;
  }
  p.mu = c.mu;
  if constexpr (Cohesion) p.na = c.na;
  p.open_shift = c.open_shift;
  return laws::solve_local<Rolling, true>(p);
}

/// The local solution the kernel of template code `Code` takes for contact c.
template <unsigned Code>
inline laws::LocalImpulse local_impulse(const ContactSolve& c, const Vec2* __restrict v,
                                        const Real* __restrict w) {
  constexpr bool Rolling = (Code & kRolling) != 0;
  constexpr bool Cohesion = (Code & kCohesion) != 0;
  if constexpr ((Code & kGeneral) != 0) {
    return general_local<Rolling, Cohesion>(c, v, w);
  } else if constexpr ((Code & kCoupled) != 0) {
    if (needs_general(c)) return general_local<Rolling, Cohesion>(c, v, w);
  }
  return fast_local<Rolling, Cohesion>(c, v, w);
}

/// One contact update of the sweep kernel: the exact local solve with the other contacts
/// frozen, then the bodies' velocities.
template <unsigned Code, bool Measure>
inline void update_contact(ContactSolve& c, Vec2* __restrict v, Real* __restrict w,
                           const Vec2* __restrict im, const Real* __restrict ii, Real relaxation,
                           SweepMeasures& m) {
  constexpr bool Rolling = (Code & kRolling) != 0;
  const Index i = c.i, j = c.j;
  const Vec2 t = perp_cw(c.n);
  laws::LocalImpulse r = local_impulse<Code>(c, v, w);
  if (relaxation != 1.0) {
    r.n = (1 - relaxation) * c.rn + relaxation * r.n;
    r.t = (1 - relaxation) * c.rt + relaxation * r.t;
    r.s = (1 - relaxation) * c.rs + relaxation * r.s;
  }
  const Real dn = r.n - c.rn, dt = r.t - c.rt;
  const Real ds = Rolling ? r.s - c.rs : 0.0;
  const Vec2 f = dn * c.n + dt * t;
  v[i] += im[i].cwiseProduct(f);
  v[j] -= im[j].cwiseProduct(f);
  if constexpr (Rolling) {
    w[i] += ii[i] * (c.ri * dt + ds);
    w[j] += ii[j] * (c.rj * dt - ds);
  } else {
    w[i] += ii[i] * (c.ri * dt);
    w[j] += ii[j] * (c.rj * dt);
  }
  c.rn = r.n;
  c.rt = r.t;
  if constexpr (Rolling) c.rs = r.s;
  m.sum_n += r.n;
  if constexpr (Measure) {
    m.dr_w_dr += w_norm2(c, dn, dt, ds);
    m.r_w_r += w_norm2(c, c.rn, c.rt, c.rs);
  }
}

/// The template code of a solve's kernel: the scene's features (the law parts its pair laws
/// use, laws/registry.hpp, and the walls), or the all-features kernel when forced.
constexpr unsigned kernel_code(const NlgsSettings& s, const KernelFeatures& f) {
  if (s.force_full_kernel) return kRolling | kCohesion | kCoupled | kGeneral;
  return (f.rolling ? kRolling : 0u) | (f.cohesion ? kCohesion : 0u) |
         (f.coupled || f.impacts ? kCoupled : 0u);
}

/// The sweep kernel of template code `Code`, so that a frictional, non-cohesive scene runs
/// the shortest loop (no rolling row, no adhesion loads). Contacts are taken in the order of
/// `order` (Nlgs::schedule: the list order's Gauss-Seidel sweep, with independent neighbours
/// swapped so the core can overlap consecutive updates), or in list order when it is null.
template <unsigned Code, bool Measure>
SweepMeasures sweep_kernel(std::vector<ContactSolve>& contacts, SolverBodies& bodies,
                           const std::uint32_t* order, Real relaxation) {
  SweepMeasures m;
  Vec2* __restrict v = bodies.v.data();
  Real* __restrict w = bodies.w.data();
  const Vec2* __restrict im = bodies.inv_mass.data();
  const Real* __restrict ii = bodies.inv_inertia.data();
  ContactSolve* const c = contacts.data();
  const std::size_t n = contacts.size();
  if (order) {
    for (std::size_t k = 0; k < n; ++k)
      update_contact<Code, Measure>(c[order[k]], v, w, im, ii, relaxation, m);
  } else {
    for (std::size_t k = 0; k < n; ++k)
      update_contact<Code, Measure>(c[k], v, w, im, ii, relaxation, m);
  }
  return m;
}

using KernelFn = SweepMeasures (*)(std::vector<ContactSolve>&, SolverBodies&, const std::uint32_t*,
                                   Real);

/// Every combination of features, instantiated from the feature bits: entry `code` is the
/// kernel of template code `code`.
template <bool Measure, unsigned... Code>
constexpr std::array<KernelFn, sizeof...(Code)> kernel_table(
    std::integer_sequence<unsigned, Code...>) {
  return {&sweep_kernel<Code, Measure>...};
}

template <bool Measure>
KernelFn pick_kernel(unsigned code) {
  // One dispatch per sweep.
  static constexpr auto table =
      kernel_table<Measure>(std::make_integer_sequence<unsigned, 1u << kKernelBits>{});
  return table[code];
}

/// The residual's sums over the contacts with the local solution of template code `Code`:
/// the sweep's own arithmetic (so that a converged sweep's iterate has zero residual to
/// round-off of the same operations).
template <unsigned Code>
void residual_pass(const std::vector<ContactSolve>& contacts, const SolverBodies& bodies,
                   double& num, double& den) {
  constexpr bool Rolling = (Code & kRolling) != 0;
  const Vec2* v = bodies.v.data();
  const Real* w = bodies.w.data();
  for (const ContactSolve& c : contacts) {
    const laws::LocalImpulse r = local_impulse<Code>(c, v, w);
    const Real dn = r.n - c.rn, dtt = r.t - c.rt, ds = (Rolling ? r.s : 0.0) - c.rs;
    num += w_norm2(c, dn, dtt, ds);
    den += w_norm2(c, c.rn, c.rt, c.rs);
  }
}

}  // namespace

void round_off_sums(const std::vector<ContactSolve>& contacts, const SolverBodies& bodies,
                    std::vector<Real>& speed, double sums[4]) {
  // Each body's speed once (a body has about four contacts): the same values as per contact.
  speed.resize(bodies.size());
  for (std::size_t k = 0; k < bodies.size(); ++k) speed[k] = bodies.v[k].norm();
  sums[0] = static_cast<double>(contacts.size());
  sums[1] = sums[2] = sums[3] = 0;
  for (const auto& c : contacts) {
    sums[1] += c.rn;
    const std::size_t i = static_cast<std::size_t>(c.i), j = static_cast<std::size_t>(c.j);
    const Real u = speed[i] + speed[j] + c.ri * std::abs(bodies.w[i]) +
                   c.rj * std::abs(bodies.w[j]) + std::abs(c.shift_n) + std::abs(c.shift_t);
    const Real p = u * c.inv_wnn + std::abs(c.rn) + std::abs(c.rt);
    sums[2] += p;
    sums[3] += p * p * c.wnn;
  }
}

void Nlgs::set_tolerance(Real tolerance) {
  TALUS_REQUIRE(tolerance > 0, "NLGS tolerance must be > 0");
  settings_.tolerance = tolerance;
}

Nlgs::Nlgs(NlgsSettings settings, KernelFeatures features)
    : settings_(settings), features_(features) {
  TALUS_REQUIRE(settings_.tolerance > 0, "NLGS tolerance must be > 0");
  TALUS_REQUIRE(settings_.max_sweeps >= 1 && settings_.check_every >= 1, "bad NLGS sweep counts");
  TALUS_REQUIRE(settings_.relaxation > 0 && settings_.relaxation < 2, "relaxation outside (0, 2)");
}

std::string Nlgs::kernel_name() const {
  const KernelFeatures& f = features_;
  if (settings_.force_full_kernel) return f.impacts ? "full+impacts" : "full";
  std::string name = "frictional";
  if (f.rolling) name += "+rolling";
  if (f.cohesion) name += "+cohesion";
  if (f.coupled) name += "+coupled";
  if (f.impacts) name += "+impacts";
  return name;
}

void Nlgs::apply_impulses(const std::vector<ContactSolve>& contacts, SolverBodies& bodies) {
  for (const ContactSolve& c : contacts) {
    const Vec2 f = c.rn * c.n + c.rt * perp_cw(c.n);
    bodies.v[c.i] += bodies.inv_mass[c.i].cwiseProduct(f);
    bodies.v[c.j] -= bodies.inv_mass[c.j].cwiseProduct(f);
    bodies.w[c.i] += bodies.inv_inertia[c.i] * (c.ri * c.rt + c.rs);
    bodies.w[c.j] += bodies.inv_inertia[c.j] * (c.rj * c.rt - c.rs);
  }
}

void Nlgs::schedule(const std::vector<ContactSolve>& contacts, const SolverBodies& bodies,
                    std::vector<std::uint32_t>& order) {
  // Gauss-Seidel's result depends only on the relative order of updates that share a moving
  // body: updates on disjoint bodies read and write disjoint data, so swapping them gives the
  // same iterates, bit for bit (a fixed wall, zero inverse mass and inertia, is written with
  // zero changes: it links nothing). In key order a body's contacts come together and each
  // update waits for the previous one through their shared body; this order swaps such a
  // contact with the next one when that one is independent of both, so that consecutive
  // updates are independent. One pass, a look-ahead of one contact.
  const std::size_t n = contacts.size();
  order.resize(n);
  if (n == 0) return;
  // The moving bodies of each contact; a fixed one gets a number no other contact has.
  auto moving = [&](Index b) {
    const auto k = static_cast<std::size_t>(b);
    return bodies.inv_mass[k].x() != 0 || bodies.inv_mass[k].y() != 0 || bodies.inv_inertia[k] != 0;
  };
  std::vector<std::int64_t>& ends = schedule_ends_;
  ends.resize(2 * n);
  for (std::size_t k = 0; k < n; ++k) {
    const auto& c = contacts[k];
    const auto sk = static_cast<std::int64_t>(k);
    ends[2 * k] = moving(c.i) ? c.i : -1 - 2 * sk;
    ends[2 * k + 1] = moving(c.j) ? c.j : -2 - 2 * sk;
  }
  auto shares = [&](std::size_t a, std::size_t b) {
    const std::int64_t ai = ends[2 * a], aj = ends[2 * a + 1];
    const std::int64_t bi = ends[2 * b], bj = ends[2 * b + 1];
    return ai == bi || ai == bj || aj == bi || aj == bj;
  };
  std::size_t out = 0, last = 0;
  order[out++] = 0;
  std::size_t k = 1;
  while (k < n) {
    if (k + 1 < n && shares(k, last) && !shares(k + 1, last) && !shares(k + 1, k)) {
      order[out++] = static_cast<std::uint32_t>(k + 1);
      order[out++] = static_cast<std::uint32_t>(k);
      k += 2;
    } else {
      order[out++] = static_cast<std::uint32_t>(k);
      k += 1;
    }
    last = order[out - 1];
  }
}

Real Nlgs::sweep(std::vector<ContactSolve>& contacts, SolverBodies& bodies) {
  return pick_kernel<false>(kernel_code(settings_, features_))(contacts, bodies, nullptr,
                                                               settings_.relaxation)
      .sum_n;
}

Real Nlgs::sweep(std::vector<ContactSolve>& contacts, SolverBodies& bodies,
                 const std::vector<std::uint32_t>& order) {
  TALUS_REQUIRE(order.size() == contacts.size(), "NLGS sweep order of another contact list");
  return pick_kernel<false>(kernel_code(settings_, features_))(contacts, bodies, order.data(),
                                                               settings_.relaxation)
      .sum_n;
}

namespace {

/// The exact local solution r* of contact c with the others frozen, as the sweep computes it
/// (the fast form, or the general solve for the contacts that need it), with the adhesion.
laws::LocalImpulse local_solution(const ContactSolve& c, const SolverBodies& bodies, bool roll) {
  return roll ? local_impulse<kRolling | kCohesion | kCoupled>(c, bodies.v.data(), bodies.w.data())
              : local_impulse<kCohesion | kCoupled>(c, bodies.v.data(), bodies.w.data());
}

}  // namespace

void Nlgs::residual_sums(const std::vector<ContactSolve>& contacts, const SolverBodies& bodies,
                         bool rolling, double& num, double& den) {
  // Natural-map residual in the local W-norm: for each contact, the exact local solution
  // r* with the other contacts frozen; the residual is zero exactly when r = r* everywhere.
  // The sweep's arithmetic (local_impulse), with the adhesion and the per-contact choice of
  // the general solve: one pass specialised to rolling or not.
  num = 0;
  den = 0;
  if (rolling)
    residual_pass<kRolling | kCohesion | kCoupled>(contacts, bodies, num, den);
  else
    residual_pass<kCohesion | kCoupled>(contacts, bodies, num, den);
}

void Nlgs::lmgc90_sums(const std::vector<ContactSolve>& contacts, const SolverBodies& bodies,
                       bool rolling, Lmgc90Sums& s) {
  s = Lmgc90Sums{};
  for (const ContactSolve& c : contacts) {
    const bool roll = rolling && c.mu_r_l > 0;
    const laws::LocalImpulse r = local_solution(c, bodies, roll);
    const Real rs = roll ? r.s : 0.0;
    // W r (normal, tangential components) of the current impulse and of the local solution;
    // the discrepancy of the local velocities Dv = W (r - r*), the rolling coupling included.
    const Real wr_n = c.wnn * c.rn + c.wnt * c.rt,
               wr_t = c.wnt * c.rn + c.wtt * c.rt + c.wtr * c.rs;
    const Real ws_n = c.wnn * r.n + c.wnt * r.t, ws_t = c.wnt * r.n + c.wtt * r.t + c.wtr * rs;
    const Real dv_n = wr_n - ws_n, dv_t = wr_t - ws_t;
    const Real mean_n = 0.5 * (c.rn + r.n), mean_t = 0.5 * (c.rt + r.t);
    const Real rr = mean_n * mean_n + mean_t * mean_t;
    const Real dvdv = dv_n * dv_n + dv_t * dv_t;
    s.change += w_norm2(c, c.rn - r.n, c.rt - r.t, c.rs - rs);
    if (rr == 0) continue;  // a vanishing contact: not counted (LMGC90's Nvnish)
    s.n += 1;
    s.dvdv += dvdv;
    s.max_dvdv = std::max(s.max_dvdv, dvdv);
    s.dvdvrr += dvdv * rr;
    s.max_dvdvrr = std::max(s.max_dvdvrr, dvdv * rr);
    s.dvor += mean_n * dv_n + mean_t * dv_t;
    s.wrr += 0.5 * (wr_n * c.rn + wr_t * c.rt + ws_n * r.n + ws_t * r.t);
    s.wrwr += 0.5 * (wr_n * wr_n + wr_t * wr_t + ws_n * ws_n + ws_t * ws_t);
  }
}

Lmgc90Check Lmgc90Check::from(const Lmgc90Sums& s, Real tol) {
  Lmgc90Check m;
  if (!(s.n >= 1 && s.wrr > 0 && s.wrwr > 0)) return m;
  const Real quad_wr = std::sqrt(s.wrwr / s.n), mean_wrr = s.wrr / s.n;
  m.quad_dv = std::sqrt(s.dvdv / s.n) / (quad_wr * tol);
  m.maxm_dv = std::sqrt(s.max_dvdv) / (quad_wr * tol);
  m.quad_dvr = std::sqrt(s.dvdvrr / s.n) / (mean_wrr * tol);
  m.maxm_dvr = std::sqrt(s.max_dvdvrr) / (mean_wrr * tol);
  m.mean_dvor = s.dvor / (s.wrr * tol);
  return m;
}

Real Nlgs::residual(const std::vector<ContactSolve>& contacts, const SolverBodies& bodies,
                    bool rolling) {
  return global_residual(contacts, bodies, rolling, nullptr);
}

Real Nlgs::global_residual(const std::vector<ContactSolve>& contacts, const SolverBodies& bodies,
                           bool rolling, Coupling* coupling) {
  double sums[2];
  residual_sums(contacts, bodies, rolling, sums[0], sums[1]);
  if (coupling) coupling->sum(sums, 2);
  return residual_ratio(sums[0], sums[1]);
}

SolveReport Nlgs::solve(contacts::ContactList& list, SolverBodies& bodies, std::int64_t step,
                        Coupling* coupling) {
  SolveReport report;
  auto& contacts = list.solve();
  if (settings_.shuffled && contacts.size() > 1) {
    std::vector<std::size_t> perm(contacts.size());
    std::iota(perm.begin(), perm.end(), std::size_t{0});
    std::mt19937_64 rng(settings_.seed ^
                        (0x9E3779B97F4A7C15ull * static_cast<std::uint64_t>(step + 1)));
    std::shuffle(perm.begin(), perm.end(), rng);
    list.permute(perm);
  }
  const unsigned code = kernel_code(settings_, features_);
  const KernelFn plain = pick_kernel<false>(code);
  const KernelFn measured = pick_kernel<true>(code);
  const bool rolling = (code & kRolling) != 0;
  // Sums over all ranks (identity in a serial run), so that every rank takes the same
  // decisions from the same global numbers: ratios are formed after the reduction.
  auto reduce = [&](double* v, int n) {
    if (coupling) coupling->sum(v, n);
  };

  // The step's scales for the absolute floor (kRoundOffFloor): per contact, the impulse
  // p = u / W_nn that changes its relative velocity by the bodies' own speeds u, plus the
  // warm start's |N| + |T|, and its energy p^2 W_nn. Velocities are known to round-off of u,
  // impulses to round-off of p.
  double global[4];
  round_off_sums(contacts, bodies, speeds_, global);
  reduce(global, 4);
  if (global[0] == 0) {
    report.converged = true;
    report.not_converged_steps = counters_.not_converged;
    report.guard_extended_steps = counters_.guard_extended;
    return report;
  }
  const Real floor_impulse = kRoundOffFloor * global[2];
  const Real floor_energy = kRoundOffFloor * kRoundOffFloor * global[3];
  const bool guarded = settings_.criterion != Criterion::residual && settings_.residual_guard > 0;
  // The residual costs one sweep: after a failed guard it is checked again a quarter of the
  // sweeps so far later, so the guard adds at most about a quarter to the sweeps it needs.
  int next_guard = 0;
  int criterion_sweeps = 0;  // the sweep at which the chosen measure first held (0: never)
  int residual_at = 0;       // the sweep whose residual report.residual holds (0: none)
  auto residual_now = [&](int s, bool& at_floor) {
    double sums[2];
    residual_sums(contacts, bodies, rolling, sums[0], sums[1]);
    reduce(sums, 2);
    residual_at = s;
    at_floor = sums[0] <= floor_energy;
    report.residual = residual_ratio(sums[0], sums[1]);
    return report.residual;
  };
  // Sweeps between checks need no communication besides the gluing: the local sums of
  // the last two sweeps are kept and reduced, with the other measures, at the check.
  Real sum_prev_global = global[1];
  const int n_wall_glue = coupling ? coupling->wall_glue_values() : 0;
  std::vector<double> wall_glue(static_cast<std::size_t>(n_wall_glue));
  std::vector<double> check_sums(5 + static_cast<std::size_t>(n_wall_glue));
  double local_prev = 0, local_now = 0;
  for (const auto& c : contacts) local_now += c.rn;
  for (int s = 1; s <= settings_.max_sweeps; ++s) {
    const bool check = (s % settings_.check_every == 0) || s == settings_.max_sweeps;
    // The first sweep in list order (a step that needs one sweep does not pay for the
    // schedule); the next ones in the schedule's order: the same iterates, faster.
    if (s == 2) schedule(contacts, bodies, order_);
    const std::uint32_t* order = s == 1 ? nullptr : order_.data();
    const SweepMeasures m = check ? measured(contacts, bodies, order, settings_.relaxation)
                                  : plain(contacts, bodies, order, settings_.relaxation);
    double glue = 0;
    // The dynamic walls' gluing rides on the check's reduction (or has its own without one).
    if (coupling) {
      coupling->average_interface_deferred(bodies, glue, wall_glue.data());
      if (!check && n_wall_glue > 0) {
        reduce(wall_glue.data(), n_wall_glue);
        coupling->glue_walls(bodies, wall_glue.data());
      }
    }
    report.sweeps = s;
    local_prev = local_now;
    local_now = m.sum_n;
    Real change = 0;
    if (!coupling) {
      change = std::abs(m.sum_n - sum_prev_global);
      report.crit_sum_n = m.sum_n != 0 ? change / std::abs(m.sum_n) : (change == 0 ? 0.0 : 1.0);
      sum_prev_global = m.sum_n;
    }
    if (!check) continue;
    double* sums = check_sums.data();
    sums[0] = local_prev;
    sums[1] = local_now;
    sums[2] = m.dr_w_dr;
    sums[3] = m.r_w_r;
    sums[4] = glue;
    if (coupling) {
      std::copy(wall_glue.begin(), wall_glue.end(), sums + 5);
      reduce(sums, 5 + n_wall_glue);
      if (n_wall_glue > 0) sums[4] += coupling->glue_walls(bodies, sums + 5);
      change = std::abs(sums[1] - sums[0]);
      report.crit_sum_n = sums[1] != 0 ? change / std::abs(sums[1]) : (change == 0 ? 0.0 : 1.0);
    }
    report.crit_quad = sums[3] > 0 ? std::sqrt(sums[2] / sums[3]) : std::sqrt(sums[2]);
    report.gluing = sums[3] > 0 ? std::sqrt(sums[4] / sums[3]) : std::sqrt(sums[4]);
    if (s < settings_.min_sweeps) continue;
    const bool glued = report.gluing < settings_.tolerance || sums[4] <= floor_energy;
    if (!glued) continue;
    bool met = false, floor = false;
    switch (settings_.criterion) {
      case Criterion::sum_n:
        floor = change <= floor_impulse;
        met = report.crit_sum_n < settings_.tolerance || floor;
        break;
      case Criterion::quad:
        floor = sums[2] <= floor_energy;
        met = report.crit_quad < settings_.tolerance || floor;
        break;
      case Criterion::residual:
        met = residual_now(s, floor) < settings_.tolerance || floor;
        break;
      case Criterion::lmgc90: {
        Lmgc90Sums ls;
        lmgc90_sums(contacts, bodies, rolling, ls);
        double sum[7] = {ls.n, ls.wrwr, ls.dvdv, ls.dvdvrr, ls.wrr, ls.dvor, ls.change};
        double mx[2] = {ls.max_dvdv, ls.max_dvdvrr};
        reduce(sum, 7);
        if (coupling) coupling->max(mx, 2);
        ls = Lmgc90Sums{sum[0], sum[1], sum[2], sum[3], sum[4], sum[5], mx[0], mx[1], sum[6]};
        report.lmgc90 = Lmgc90Check::from(ls, settings_.tolerance);
        floor = ls.change <= floor_energy;
        met = report.lmgc90.converged() || floor;
        break;
      }
    }
    if (!met) continue;
    if (guarded && !floor) {
      if (criterion_sweeps == 0) criterion_sweeps = s;
      if (s < next_guard) continue;
      bool at_floor = false;
      if (!(residual_now(s, at_floor) <= settings_.residual_guard || at_floor)) {
        next_guard = s + std::max(settings_.check_every, s / 4);
        continue;
      }
    }
    report.converged = true;
    break;
  }
  // Extended: the chosen measure held before the step stopped (or never stopped).
  if (criterion_sweeps > 0 && !(report.converged && criterion_sweeps == report.sweeps))
    ++counters_.guard_extended;
  if (residual_at != report.sweeps) {
    bool at_floor = false;
    residual_now(report.sweeps, at_floor);
  }
  if (!report.converged) {
    ++counters_.not_converged;
    // The first ones are reported one by one; after that they are counted (observables
    // and progress lines) so a long run's log stays readable.
    constexpr std::int64_t kReported = 10;
    if (counters_.not_converged > kReported) {
      report.not_converged_steps = counters_.not_converged;
      report.guard_extended_steps = counters_.guard_extended;
      return report;
    }
    std::ostringstream os;
    os << "step " << step << ": NLGS did not converge in " << settings_.max_sweeps
       << " sweeps (sum_n " << report.crit_sum_n << ", quad " << report.crit_quad << ", residual "
       << report.residual;
    if (settings_.criterion == Criterion::lmgc90)
      os << ", LMGC90 QuadDV " << report.lmgc90.quad_dv << " QuadDVR " << report.lmgc90.quad_dvr
         << " MeanDVoR " << report.lmgc90.mean_dvor << " (each < 1)";
    if (coupling) os << ", gluing " << report.gluing;
    os << ", tolerance " << settings_.tolerance;
    if (guarded) os << ", residual guard " << settings_.residual_guard;
    os << "); " << counters_.not_converged << " non-converged step(s) so far"
       << (counters_.not_converged == kReported ? "; further ones are only counted" : "");
    if (coupling)
      log::global_warning(os.str());
    else
      log::warning(os.str());
  }
  report.not_converged_steps = counters_.not_converged;
  report.guard_extended_steps = counters_.guard_extended;
  return report;
}

}  // namespace talus::solver
