// NLGS: specialised versus full sweep kernel, convergence measures, the iteration cap and
// its warning, the shuffled order, relaxation. The contact problems come from a small
// packing settled with the Simulation, then re-solved from zero impulses.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <vector>

#include "talus/core/log.hpp"
#include "talus/solver/delassus.hpp"
#include "talus/solver/nlgs.hpp"
#include "talus/solver/simulation.hpp"

using talus::Index;
using talus::Real;
using talus::Vec2;
using talus::contacts::ContactList;
using talus::contacts::ContactSolve;
using talus::solver::Criterion;
using talus::solver::KernelFeatures;
using talus::solver::Nlgs;
using talus::solver::NlgsSettings;
using talus::solver::SolverBodies;
using talus::solver::SolveReport;

namespace {

constexpr Real kDt = 2e-3;
const Vec2 kGravity(0, -9.81);

/// Disks (d uniform in [d_min, d_max]) deposited one by one, each at the lowest height
/// where it touches the floor or the disks already placed, filling rows left to right.
talus::bodies::DiskStore deposit(int n, Real d_min, Real d_max, Real width, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<Real> ud(d_min, d_max);
  std::vector<Vec2> x;
  std::vector<Real> rad;
  talus::bodies::DiskStore disks;
  Real cursor = 0;
  for (int k = 0; k < n; ++k) {
    const Real r = 0.5 * ud(rng);
    if (cursor + 2 * r > width) cursor = 0;
    const Real xc = cursor + r;
    cursor += 2 * r;
    Real y = r;
    for (std::size_t j = 0; j < x.size(); ++j) {
      const Real dx = xc - x[j].x(), reach = r + rad[j];
      if (std::abs(dx) < reach) y = std::max(y, x[j].y() + std::sqrt(reach * reach - dx * dx));
    }
    y += 1e-3 * r;
    x.emplace_back(xc, y);
    rad.push_back(r);
    disks.add(k, x.back(), r, 2600.0, 0);
  }
  return disks;
}

std::vector<talus::bodies::Wall> box_walls(Real width) {
  using talus::bodies::AxisDrive;
  using talus::bodies::Wall;
  std::vector<Wall> w;
  w.emplace_back("floor", Wall::Shape::line, std::vector<Vec2>{Vec2(0, 0)}, Vec2(0, 1), 0,
                 AxisDrive{}, AxisDrive{}, 0.0);
  w.emplace_back("left", Wall::Shape::line, std::vector<Vec2>{Vec2(0, 0)}, Vec2(1, 0), 0,
                 AxisDrive{}, AxisDrive{}, 0.0);
  w.emplace_back("right", Wall::Shape::line, std::vector<Vec2>{Vec2(width, 0)}, Vec2(-1, 0), 0,
                 AxisDrive{}, AxisDrive{}, 0.0);
  return w;
}

/// A contact problem: contacts with zero impulses and the free velocities of the bodies.
struct Problem {
  ContactList contacts;
  SolverBodies bodies;
  KernelFeatures features;
};

/// Settles `n` disks for `steps` steps with the given law, then builds the problem of one
/// more step from the final state (free velocities v + g dt, impulses reset to zero).
Problem settled_problem(int n, const talus::contacts::PairLaw& law, int steps,
                        std::uint64_t seed = 1) {
  const Real width = 12.0;
  talus::contacts::LawTable laws(1);
  laws.set(0, 0, law);
  talus::solver::StepSettings s;
  s.dt = kDt;
  s.alert_distance = 0.02;
  s.gravity = kGravity;
  NlgsSettings ns;
  ns.tolerance = 1e-6;
  ns.max_sweeps = 2000;
  talus::solver::Simulation sim(deposit(n, 0.3, 0.9, width, seed), box_walls(width),
                                std::move(laws), talus::geometry::PeriodicBox(), s, ns);
  if (law.bond_strength > 0) sim.create_bonds();
  talus::log::Level old = talus::log::level();
  talus::log::set_level(talus::log::Level::quiet);
  for (int k = 0; k < steps; ++k) sim.step();
  talus::log::set_level(old);

  Problem p;
  p.contacts = sim.contacts();
  for (auto& c : p.contacts.solve()) c.rn = c.rt = c.rs = 0;
  const auto& d = sim.disks();
  const Index nd = d.size();
  p.bodies.resize(nd + static_cast<Index>(sim.walls().size()));
  for (Index k = 0; k < nd; ++k) {
    p.bodies.v[k] = d.velocity()[k] + kDt * kGravity;
    p.bodies.w[k] = d.omega()[k];
    p.bodies.inv_mass[k] = Vec2::Constant(1 / d.mass()[k]);
    p.bodies.inv_inertia[k] = 1 / d.inertia()[k];
  }
  for (std::size_t w = 0; w < sim.walls().size(); ++w) {
    p.bodies.v[nd + w] = Vec2::Zero();
    p.bodies.w[nd + w] = 0;
    p.bodies.inv_mass[nd + w] = Vec2::Zero();
    p.bodies.inv_inertia[nd + w] = 0;
  }
  p.features.rolling = law.rolling_friction > 0;
  p.features.cohesion = law.bond_strength > 0 || law.residual_adhesion > 0;
  return p;
}

talus::contacts::PairLaw frictional_law() {
  talus::contacts::PairLaw law;
  law.friction = 0.5;
  return law;
}

/// The frictional problem, built once for all the tests.
const Problem& frictional_problem() {
  static const Problem p = settled_problem(150, frictional_law(), 150);
  return p;
}

NlgsSettings tight(Criterion c = Criterion::residual, Real tol = 1e-10) {
  NlgsSettings s;
  s.criterion = c;
  s.tolerance = tol;
  s.max_sweeps = 20000;
  return s;
}

/// Solves a copy of the problem; returns the report, the copies hold the solution.
SolveReport solve_copy(const Problem& p, const NlgsSettings& s, ContactList& contacts,
                       SolverBodies& bodies, std::int64_t step = 1) {
  contacts = p.contacts;
  bodies = p.bodies;
  Nlgs nlgs(s, p.features);
  return nlgs.solve(contacts, bodies, step);
}

/// Counts the contacts with compressive normal impulse.
int active(const ContactList& c) {
  int k = 0;
  for (const auto& s : c.solve()) k += s.rn > 0;
  return k;
}

void expect_same_solution(const ContactList& a, const SolverBodies& ba, const ContactList& b,
                          const SolverBodies& bb, Real tol) {
  ASSERT_EQ(a.size(), b.size());
  Real scale = 0;
  for (const auto& c : a.solve()) scale = std::max(scale, std::abs(c.rn));
  for (std::size_t k = 0; k < a.size(); ++k) {
    EXPECT_NEAR(a.solve()[k].rn, b.solve()[k].rn, tol * scale) << "contact " << k;
    EXPECT_NEAR(a.solve()[k].rt, b.solve()[k].rt, tol * scale) << "contact " << k;
    EXPECT_NEAR(a.solve()[k].rs, b.solve()[k].rs, tol * scale) << "contact " << k;
  }
  for (std::size_t k = 0; k < ba.size(); ++k) {
    EXPECT_NEAR((ba.v[k] - bb.v[k]).norm(), 0.0, 1e-6) << "body " << k;
    EXPECT_NEAR(ba.w[k], bb.w[k], 1e-6) << "body " << k;
  }
}

/// Ten sweeps of the scene's kernel and of the all-features kernel from the same start: the
/// same iterates to round-off. The two final iterates are left in d1, e1 and d2, e2.
void expect_same_iterates_as_full(const Problem& p, ContactList& d1, SolverBodies& e1,
                                  ContactList& d2, SolverBodies& e2) {
  d1 = d2 = p.contacts;
  e1 = e2 = p.bodies;
  Nlgs spec(tight(), p.features);
  NlgsSettings fs = tight();
  fs.force_full_kernel = true;
  Nlgs full(fs, p.features);
  for (int k = 0; k < 10; ++k) {
    const Real s1 = spec.sweep(d1.solve(), e1);
    const Real s2 = full.sweep(d2.solve(), e2);
    EXPECT_NEAR(s1, s2, 1e-12 * std::abs(s1)) << "sweep " << k;
  }
  expect_same_solution(d1, e1, d2, e2, 1e-12);
}

}  // namespace

TEST(Nlgs, ProblemIsDenseAndFrictional) {
  const Problem& p = frictional_problem();
  EXPECT_GT(p.contacts.size(), 200u);
  ContactList c;
  SolverBodies b;
  const SolveReport r = solve_copy(p, tight(), c, b);
  EXPECT_TRUE(r.converged);
  EXPECT_GT(active(c), 150);  // about 1 or more active contact per disk
  EXPECT_LT(r.residual, 1e-10);
}

TEST(Nlgs, KernelNamesFollowFeatures) {
  EXPECT_EQ(Nlgs(NlgsSettings{}, KernelFeatures{}).kernel_name(), "frictional");
  EXPECT_EQ(Nlgs(NlgsSettings{}, KernelFeatures{true, false, false}).kernel_name(),
            "frictional+rolling");
  EXPECT_EQ(Nlgs(NlgsSettings{}, KernelFeatures{false, true, false}).kernel_name(),
            "frictional+cohesion");
  NlgsSettings full;
  full.force_full_kernel = true;
  EXPECT_EQ(Nlgs(full, KernelFeatures{}).kernel_name(), "full");
}

TEST(Nlgs, SpecialisedAndFullKernelsGiveTheSameSolution) {
  const Problem& p = frictional_problem();
  ASSERT_FALSE(p.features.rolling || p.features.cohesion || p.features.coupled);
  NlgsSettings s = tight();
  ContactList c1, c2;
  SolverBodies b1, b2;
  const SolveReport r1 = solve_copy(p, s, c1, b1);
  s.force_full_kernel = true;
  const SolveReport r2 = solve_copy(p, s, c2, b2);
  EXPECT_TRUE(r1.converged);
  EXPECT_TRUE(r2.converged);
  expect_same_solution(c1, b1, c2, b2, 1e-8);
  // Sweep by sweep as well: the same iterates from the same start.
  ContactList d1, d2;
  SolverBodies e1, e2;
  expect_same_iterates_as_full(p, d1, e1, d2, e2);
}

// The sweep's schedule swaps only updates on disjoint moving bodies: a permutation that keeps
// the list order of every two contacts sharing a moving body, so that Gauss-Seidel gives the
// list order's iterates bit for bit, and consecutive updates share a body far less often.
TEST(Nlgs, ScheduleKeepsTheListOrdersIterates) {
  talus::contacts::PairLaw law = frictional_law();
  law.rolling_friction = 0.1;
  const Problem p = settled_problem(150, law, 60, 5);
  const auto& cs = p.contacts.solve();
  ASSERT_GT(cs.size(), 150u);
  Nlgs nlgs(tight(), p.features);
  std::vector<std::uint32_t> order;
  nlgs.schedule(cs, p.bodies, order);
  ASSERT_EQ(order.size(), cs.size());
  std::vector<std::size_t> pos(cs.size(), cs.size());
  for (std::size_t k = 0; k < order.size(); ++k) {
    ASSERT_LT(order[k], cs.size());
    ASSERT_EQ(pos[order[k]], cs.size()) << "contact " << order[k] << " twice";
    pos[order[k]] = k;
  }
  auto moving = [&](Index b) {
    return p.bodies.inv_mass[b] != Vec2::Zero() || p.bodies.inv_inertia[b] != 0;
  };
  auto share = [&](const ContactSolve& a, const ContactSolve& b) {
    for (Index x : {a.i, a.j})
      for (Index y : {b.i, b.j})
        if (x == y && moving(x)) return true;
    return false;
  };
  std::size_t swapped = 0, chained_list = 0, chained_schedule = 0;
  for (std::size_t a = 0; a < cs.size(); ++a) {
    swapped += pos[a] != a;
    for (std::size_t b = a + 1; b < cs.size(); ++b)
      if (share(cs[a], cs[b])) {
        EXPECT_LT(pos[a], pos[b]) << "contacts " << a << ", " << b;
      }
    if (a > 0) {
      chained_list += share(cs[a - 1], cs[a]);
      chained_schedule += share(cs[order[a - 1]], cs[order[a]]);
    }
  }
  EXPECT_GT(swapped, cs.size() / 10);
  EXPECT_LT(2 * chained_schedule, chained_list);
  // The same iterates, sweep by sweep, bit for bit.
  ContactList d1 = p.contacts, d2 = p.contacts;
  SolverBodies e1 = p.bodies, e2 = p.bodies;
  for (int k = 0; k < 30; ++k) {
    nlgs.sweep(d1.solve(), e1, order);
    nlgs.sweep(d2.solve(), e2);  // list order
  }
  for (std::size_t c = 0; c < cs.size(); ++c) {
    EXPECT_EQ(d1.solve()[c].rn, d2.solve()[c].rn) << "contact " << c;
    EXPECT_EQ(d1.solve()[c].rt, d2.solve()[c].rt) << "contact " << c;
    EXPECT_EQ(d1.solve()[c].rs, d2.solve()[c].rs) << "contact " << c;
  }
  for (std::size_t b = 0; b < e1.size(); ++b) {
    EXPECT_EQ(e1.v[b], e2.v[b]) << "body " << b;
    EXPECT_EQ(e1.w[b], e2.w[b]) << "body " << b;
  }
  // A list of another length is refused.
  order.pop_back();
  EXPECT_THROW(nlgs.sweep(d1.solve(), e1, order), std::exception);
}

TEST(Nlgs, SpecialisedAndFullKernelsAgreeWithRollingAndCohesion) {
  talus::contacts::PairLaw law = frictional_law();
  law.rolling_friction = 0.1;
  law.bond_strength = 5e3;  // weak bonds: some contacts pull
  const Problem p = settled_problem(100, law, 60, 3);
  ASSERT_TRUE(p.features.rolling && p.features.cohesion);
  int bonded = 0;
  for (const auto& c : p.contacts.solve()) bonded += c.na > 0;
  EXPECT_GT(bonded, 50);
  // This problem has a slow mode (the residual stalls near 3e-7 for ~20000 sweeps before
  // it drops to round-off): solve to 1e-6.
  NlgsSettings s = tight(Criterion::residual, 1e-6);
  ContactList c1, c2;
  SolverBodies b1, b2;
  EXPECT_TRUE(solve_copy(p, s, c1, b1).converged);
  s.force_full_kernel = true;
  EXPECT_TRUE(solve_copy(p, s, c2, b2).converged);
  expect_same_solution(c1, b1, c2, b2, 1e-8);
  int pulling = 0;
  for (const auto& c : c1.solve()) pulling += c.rn < 0;
  EXPECT_GT(pulling, 0);  // adhesion is used
  // The frictional kernel ignores rolling and adhesion: a different solution.
  Problem q = p;
  q.features = KernelFeatures{};
  ContactList c3;
  SolverBodies b3;
  // (Its residual, which counts the adhesion, would not vanish: stop on sum_n.)
  EXPECT_TRUE(solve_copy(q, tight(Criterion::sum_n, 1e-10), c3, b3).converged);
  Real diff = 0;
  for (std::size_t k = 0; k < c1.size(); ++k)
    diff = std::max(diff, std::abs(c1.solve()[k].rn - c3.solve()[k].rn));
  EXPECT_GT(diff, 0.0);
}

// A scene with a dynamic wall of unequal axis masses takes the fast local solve for every
// contact whose block is uncoupled (W_nt = 0) and the general one for the others, chosen per
// contact: the same solution and the same iterates (to round-off) as the all-features kernel,
// which takes the general solve everywhere. Bodies with unequal axis masses here are some of
// the disks, so that many contacts at all angles are coupled.
TEST(Nlgs, CoupledContactsTakeTheGeneralSolveOneByOne) {
  talus::contacts::PairLaw law = frictional_law();
  law.rolling_friction = 0.1;
  law.bond_strength = 5e3;
  Problem p = settled_problem(120, law, 60, 4);
  const Index n_heavy = 40;  // the first disks: twice the mass along y
  for (Index k = 0; k < n_heavy; ++k) p.bodies.inv_mass[k].y() *= 0.5;
  int coupled = 0, uncoupled = 0, axis_wall = 0;
  for (auto& c : p.contacts.solve()) {
    talus::solver::set_delassus_block(c, p.bodies.inv_mass[c.i], p.bodies.inv_mass[c.j],
                                      p.bodies.inv_inertia[c.i], p.bodies.inv_inertia[c.j]);
    if (c.wnt != 0) {
      ++coupled;
    } else {
      ++uncoupled;
      // A heavy disk on the floor or a side wall: normal along an axis, W_nt = 0 exactly.
      axis_wall += c.i < n_heavy && c.j >= static_cast<Index>(p.bodies.size()) - 3;
    }
  }
  ASSERT_GT(coupled, 40);
  ASSERT_GT(uncoupled, 100);
  EXPECT_GT(axis_wall, 0);
  p.features.coupled = true;
  EXPECT_EQ(Nlgs(NlgsSettings{}, p.features).kernel_name(), "frictional+rolling+cohesion+coupled");
  NlgsSettings s = tight(Criterion::residual, 1e-7);
  ContactList c1, c2;
  SolverBodies b1, b2;
  const SolveReport r1 = solve_copy(p, s, c1, b1);
  s.force_full_kernel = true;
  const SolveReport r2 = solve_copy(p, s, c2, b2);
  EXPECT_TRUE(r1.converged);
  EXPECT_TRUE(r2.converged);
  expect_same_solution(c1, b1, c2, b2, 1e-6);
  ContactList d1, d2;
  SolverBodies e1, e2;
  expect_same_iterates_as_full(p, d1, e1, d2, e2);
  // The residual of the dispatching kernel's iterate, with the general solve's value.
  EXPECT_NEAR(Nlgs::residual(d1.solve(), e1, true), Nlgs::residual(d2.solve(), e2, true),
              1e-9 * Nlgs::residual(d2.solve(), e2, true));
  // Treating the coupled contacts as uncoupled (the fast form ignores W_nt) is not the same
  // solution: the per-contact choice matters.
  Problem q = p;
  q.features.coupled = false;
  ContactList c3;
  SolverBodies b3;
  talus::log::Level old = talus::log::level();
  talus::log::set_level(talus::log::Level::quiet);
  solve_copy(q, tight(Criterion::sum_n, 1e-10), c3, b3);
  talus::log::set_level(old);
  Real diff = 0;
  for (std::size_t k = 0; k < c1.size(); ++k)
    diff = std::max(diff, std::abs(c1.solve()[k].rt - c3.solve()[k].rt));
  EXPECT_GT(diff, 1e-6 * std::abs(c1.solve()[0].rn) + 1e-12);
}

TEST(Nlgs, ConvergenceMeasuresGoToZero) {
  const Problem& p = frictional_problem();
  talus::log::Level old = talus::log::level();
  talus::log::set_level(talus::log::Level::quiet);  // the capped solves warn
  std::vector<SolveReport> reports;
  for (int sweeps : {2, 10, 50, 250, 1250}) {
    NlgsSettings s = tight(Criterion::residual, 1e-300);
    s.max_sweeps = sweeps;
    ContactList c;
    SolverBodies b;
    reports.push_back(solve_copy(p, s, c, b));
    EXPECT_EQ(reports.back().sweeps, sweeps);
  }
  talus::log::set_level(old);
  const SolveReport& first = reports.front();
  const SolveReport& last = reports.back();
  EXPECT_GT(first.crit_sum_n, 0.0);
  EXPECT_GT(first.crit_quad, 0.0);
  EXPECT_GT(first.residual, 0.0);
  EXPECT_LT(last.crit_sum_n, 1e-6);
  EXPECT_LT(last.crit_quad, 1e-6);
  EXPECT_LT(last.residual, 1e-6);
  EXPECT_LT(last.crit_sum_n, 1e-3 * first.crit_sum_n);
  EXPECT_LT(last.crit_quad, 1e-3 * first.crit_quad);
  EXPECT_LT(last.residual, 1e-3 * first.residual);
  // The residual decreases from each checkpoint to the next.
  for (std::size_t k = 1; k < reports.size(); ++k)
    EXPECT_LT(reports[k].residual, reports[k - 1].residual) << "checkpoint " << k;
}

TEST(Nlgs, EachCriterionStopsBelowItsTolerance) {
  const Problem& p = frictional_problem();
  for (Criterion c : {Criterion::sum_n, Criterion::quad, Criterion::residual}) {
    ContactList cl;
    SolverBodies b;
    const SolveReport r = solve_copy(p, tight(c, 1e-6), cl, b);
    ASSERT_TRUE(r.converged);
    const Real measure = c == Criterion::sum_n  ? r.crit_sum_n
                         : c == Criterion::quad ? r.crit_quad
                                                : r.residual;
    EXPECT_LT(measure, 1e-6);
    EXPECT_GT(r.sweeps, 1);
    // The residual is always reported, and the contact laws hold to it.
    EXPECT_EQ(r.residual, Nlgs::residual(cl.solve(), b, false));
  }
}

TEST(Nlgs, IterationCapWarnsAndCountsNonConvergedSteps) {
  const Problem& p = frictional_problem();
  talus::log::Level old = talus::log::level();
  talus::log::set_level(talus::log::Level::quiet);
  NlgsSettings s = tight(Criterion::residual, 1e-12);
  s.max_sweeps = 3;
  Nlgs nlgs(s, p.features);
  const long w0 = talus::log::warning_count();
  ContactList c = p.contacts;
  SolverBodies b = p.bodies;
  SolveReport r = nlgs.solve(c, b, 1);
  EXPECT_FALSE(r.converged);
  EXPECT_EQ(r.sweeps, 3);
  EXPECT_EQ(r.not_converged_steps, 1);
  EXPECT_EQ(talus::log::warning_count(), w0 + 1);
  c = p.contacts;
  b = p.bodies;
  r = nlgs.solve(c, b, 2);
  EXPECT_FALSE(r.converged);
  EXPECT_EQ(r.not_converged_steps, 2);
  EXPECT_EQ(talus::log::warning_count(), w0 + 2);
  // A converged solve neither warns nor counts.
  Nlgs ok(tight(Criterion::residual, 1e-8), p.features);
  c = p.contacts;
  b = p.bodies;
  r = ok.solve(c, b, 3);
  EXPECT_TRUE(r.converged);
  EXPECT_EQ(r.not_converged_steps, 0);
  EXPECT_EQ(talus::log::warning_count(), w0 + 2);
  // Every capped step is counted, however many (the log may stop repeating the warning).
  for (int k = 3; k <= 12; ++k) {
    c = p.contacts;
    b = p.bodies;
    r = nlgs.solve(c, b, k + 1);
    EXPECT_EQ(r.not_converged_steps, k);
  }
  EXPECT_GE(talus::log::warning_count(), w0 + 3);
  talus::log::set_level(old);
}

TEST(Nlgs, ShuffledOrderIsReproducible) {
  const Problem& p = frictional_problem();
  auto run = [&](std::uint64_t seed, std::int64_t step, ContactList& c, SolverBodies& b) {
    NlgsSettings s = tight();
    s.shuffled = true;
    s.seed = seed;
    return solve_copy(p, s, c, b, step);
  };
  auto same_order = [](const ContactList& a, const ContactList& b) {
    for (std::size_t k = 0; k < a.size(); ++k)
      if (!(a.info()[k].key == b.info()[k].key)) return false;
    return true;
  };
  ContactList a, b, c, d;
  SolverBodies ba, bb, bc, bd;
  const SolveReport ra = run(42, 7, a, ba);
  const SolveReport rb = run(42, 7, b, bb);
  run(43, 7, c, bc);
  run(42, 8, d, bd);
  EXPECT_TRUE(ra.converged);
  EXPECT_TRUE(same_order(a, b));
  EXPECT_FALSE(same_order(a, p.contacts));  // actually shuffled
  EXPECT_FALSE(same_order(a, c));           // another seed, another order
  EXPECT_FALSE(same_order(a, d));           // another step, another order
  // Same seed: bitwise the same run.
  EXPECT_EQ(ra.sweeps, rb.sweeps);
  for (std::size_t k = 0; k < a.size(); ++k) {
    EXPECT_EQ(a.solve()[k].rn, b.solve()[k].rn);
    EXPECT_EQ(a.solve()[k].rt, b.solve()[k].rt);
  }
  // The info array follows the solve array: key (gid i, ...) with gid = local index here.
  for (std::size_t k = 0; k < c.size(); ++k) EXPECT_EQ(c.info()[k].key.a, c.solve()[k].i);
}

TEST(Nlgs, RelaxationStillConverges) {
  const Problem& p = frictional_problem();
  ContactList c0;
  SolverBodies b0;
  const SolveReport r0 = solve_copy(p, tight(Criterion::residual, 1e-9), c0, b0);
  ASSERT_TRUE(r0.converged);
  for (Real omega : {0.6, 1.3}) {
    NlgsSettings s = tight(Criterion::residual, 1e-9);
    s.relaxation = omega;
    ContactList c;
    SolverBodies b;
    const SolveReport r = solve_copy(p, s, c, b);
    EXPECT_TRUE(r.converged) << "relaxation " << omega;
    EXPECT_LT(r.residual, 1e-9);
    EXPECT_NE(r.sweeps, r0.sweeps) << "relaxation " << omega << " changes the iterates";
  }
}

TEST(Nlgs, Lmgc90CheckMatchesItsDefinitionOnOneContact) {
  // A frictionless disk (m = 2 kg/m) on a fixed floor: free normal velocity -0.02 m/s, W_nn =
  // 0.5, so the local solution is r* = 0.04; the iterate r = 0.03. By hand (docs/model.md):
  // Dv = W (r - r*) = -0.005, R = 0.035, WRR = (0.5 0.03^2 + 0.5 0.04^2)/2 = 6.25e-4,
  // WRWR = (0.015^2 + 0.02^2)/2 = 3.125e-4: QuadDV = 0.005 / sqrt(3.125e-4) = 0.2828427,
  // QuadDVR = 0.005 * 0.035 / 6.25e-4 = 0.28, MeanDVoR = -0.035 * 0.005 / 6.25e-4 = -0.28
  // (tolerance 1).
  SolverBodies b;
  b.resize(2);
  b.inv_mass = {Vec2(0.5, 0.5), Vec2::Zero()};
  b.inv_inertia = {2.0, 0.0};
  b.v = {Vec2(0, -0.02 + 0.5 * 0.03), Vec2::Zero()};
  b.w = {0.0, 0.0};
  ContactSolve c;
  c.n = Vec2(0, 1);
  c.i = 0;
  c.j = 1;
  c.ri = 0.5;
  c.wnn = 0.5;
  c.wtt = 0.5 + 0.25 * 2.0;
  c.inv_wnn = 2.0;
  c.inv_wtt = 1.0 / c.wtt;
  c.rn = 0.03;
  talus::solver::Lmgc90Sums s;
  Nlgs::lmgc90_sums({c}, b, false, s);
  EXPECT_EQ(s.n, 1.0);
  const auto m = talus::solver::Lmgc90Check::from(s, 1.0);
  EXPECT_NEAR(m.quad_dv, 0.005 / std::sqrt(3.125e-4), 1e-12);
  EXPECT_NEAR(m.quad_dvr, 0.28, 1e-12);
  EXPECT_NEAR(m.mean_dvor, -0.28, 1e-12);
  EXPECT_NEAR(m.maxm_dv, m.quad_dv, 1e-12);  // one contact: the largest is the mean
  // The tolerance divides every measure: converged at 0.3 (0.943, 0.933, 0.933), not at 0.2.
  EXPECT_TRUE(talus::solver::Lmgc90Check::from(s, 0.3).converged());
  EXPECT_FALSE(talus::solver::Lmgc90Check::from(s, 0.2).converged());
  // At the solution every measure is 0.
  c.rn = 0.04;
  b.v[0] = Vec2(0, -0.02 + 0.5 * 0.04);
  Nlgs::lmgc90_sums({c}, b, false, s);
  const auto z = talus::solver::Lmgc90Check::from(s, 1e-6);
  EXPECT_NEAR(z.quad_dv, 0.0, 1e-9);
  EXPECT_TRUE(z.converged());
}

TEST(Nlgs, Lmgc90CriterionStopsTheSweepsWhenItsThreeMeasuresHold) {
  const Problem& p = frictional_problem();
  ContactList cl;
  SolverBodies b;
  NlgsSettings s = tight(Criterion::lmgc90, 1e-4);
  s.residual_guard = 0;  // LMGC90's rule alone
  const SolveReport r = solve_copy(p, s, cl, b);
  ASSERT_TRUE(r.converged);
  EXPECT_GT(r.sweeps, 1);
  EXPECT_LT(r.lmgc90.quad_dv, 1.0);
  EXPECT_LT(r.lmgc90.quad_dvr, 1.0);
  EXPECT_LT(std::abs(r.lmgc90.mean_dvor), 1.0);
  // One sweep fewer would not have met it: the stop is the rule's, not the cap's.
  NlgsSettings fewer = s;
  fewer.max_sweeps = r.sweeps - 1;
  ContactList c2;
  SolverBodies b2;
  const talus::log::Level old = talus::log::level();
  talus::log::set_level(talus::log::Level::quiet);  // the capped solve warns
  EXPECT_FALSE(solve_copy(p, fewer, c2, b2).converged);
  talus::log::set_level(old);
}
