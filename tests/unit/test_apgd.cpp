// APGD (solver/apgd.hpp): exact answers on one-contact problems (a disk at rest on a floor, a
// block on a slope below and above its friction angle, a rolling disk braked by rolling
// friction, a bonded contact in tension and sliding), the cone projection against a brute
// force minimisation, agreement with NLGS on a saved multi-contact problem (velocities when
// frictionless, the residual with friction, rolling friction and adhesion), the stopping rule
// and its non-converged count, and short runs of the Simulation with either method.
#include <gtest/gtest.h>
#include <mpi.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <vector>

#include "talus/core/error.hpp"
#include "talus/core/log.hpp"
#include "talus/problem/contact_problem.hpp"
#include "talus/problem/problem_file.hpp"
#include "talus/solver/apgd.hpp"
#include "talus/solver/delassus.hpp"
#include "talus/solver/nlgs.hpp"
#include "talus/solver/simulation.hpp"

using talus::Real;
using talus::Vec2;
using talus::contacts::ContactList;
using talus::contacts::ContactSolve;
using talus::solver::Apgd;
using talus::solver::ApgdSettings;
using talus::solver::KernelFeatures;
using talus::solver::Nlgs;
using talus::solver::NlgsSettings;
using talus::solver::SolverBodies;
using talus::solver::SolveReport;
using talus::solver::StepCounters;

namespace {

constexpr Real kDt = 1e-3, kG = 9.81;

/// One disk (body 0: radius r, mass m, inertia I; inv_inertia 0 makes it a block that cannot
/// roll) on a fixed wall (body 1) whose normal is n, with free velocities (v, w) and the
/// contact's law.
struct OneContact {
  ContactList list;
  SolverBodies bodies;
  KernelFeatures features;
};

OneContact one_contact(Vec2 n, Vec2 v_free, Real w_free, Real mass, Real inv_inertia, Real radius,
                       Real mu, Real mu_r = 0, Real na = 0) {
  OneContact p;
  p.bodies.resize(2);
  p.bodies.v[0] = v_free;
  p.bodies.w[0] = w_free;
  p.bodies.inv_mass[0] = Vec2::Constant(1 / mass);
  p.bodies.inv_inertia[0] = inv_inertia;
  p.bodies.v[1] = Vec2::Zero();
  p.bodies.w[1] = 0;
  p.bodies.inv_mass[1] = Vec2::Zero();
  p.bodies.inv_inertia[1] = 0;
  ContactSolve c;
  c.n = n.normalized();
  c.i = 0;
  c.j = 1;
  c.ri = radius;
  c.rj = 0;
  c.mu = mu;
  c.mu_r_l = mu_r * radius;  // the lever on a wall is r_i
  c.na = na;
  talus::solver::set_delassus_block(c, p.bodies.inv_mass[0], p.bodies.inv_mass[1],
                                    p.bodies.inv_inertia[0], p.bodies.inv_inertia[1]);
  p.list.solve().push_back(c);
  p.list.info().resize(1);
  p.features.rolling = mu_r > 0;
  p.features.cohesion = na > 0;
  return p;
}

ApgdSettings tight_apgd(Real tol = 1e-12) {
  ApgdSettings s;
  s.tolerance = tol;
  s.max_iterations = 100000;
  return s;
}

SolveReport solve_apgd(OneContact& p, Real tol = 1e-12) {
  Apgd apgd(tight_apgd(tol), p.features);
  StepCounters counters;
  const SolveReport r = apgd.solve(p.list, p.bodies, 1, counters);
  EXPECT_TRUE(r.converged) << "residual " << r.residual;
  EXPECT_EQ(counters.not_converged, 0);
  return r;
}

}  // namespace

TEST(Apgd, DiskAtRestOnAFloorTakesItsWeightTimesDt) {
  const Real m = 2.5, r = 0.3;
  OneContact p = one_contact(Vec2(0, 1), Vec2(0, -kG * kDt), 0, m, 1 / (0.5 * m * r * r), r, 0.4);
  solve_apgd(p);
  const ContactSolve& c = p.list.solve()[0];
  EXPECT_NEAR(c.rn, m * kG * kDt, 1e-12 * m * kG * kDt);
  EXPECT_NEAR(c.rt, 0, 1e-15);
  EXPECT_NEAR(p.bodies.v[0].norm(), 0, 1e-13);
}

TEST(Apgd, BlockOnASlopeSticksBelowAndSlidesAboveTheFrictionAngle) {
  // Gravity tilted by alpha against a floor of normal (0, 1): the tangent is t = (1, 0), the
  // weight's tangential part -g sin(alpha) along t. A block (no rotation) of mass m.
  const Real m = 1.7, mu = 0.5;
  for (const Real alpha_deg : {20.0, 35.0}) {
    const Real alpha = alpha_deg * M_PI / 180;
    const Vec2 v_free = kG * kDt * Vec2(-std::sin(alpha), -std::cos(alpha));
    OneContact p = one_contact(Vec2(0, 1), v_free, 0, m, 0.0, 0.2, mu);
    solve_apgd(p);
    const ContactSolve& c = p.list.solve()[0];
    const Real n_exact = m * kG * kDt * std::cos(alpha);
    EXPECT_NEAR(c.rn, n_exact, 1e-11 * n_exact) << alpha_deg;
    if (std::tan(alpha) < mu) {  // sticks: the whole tangential weight is carried
      EXPECT_NEAR(c.rt, m * kG * kDt * std::sin(alpha), 1e-11 * n_exact) << alpha_deg;
      EXPECT_NEAR(p.bodies.v[0].norm(), 0, 1e-12) << alpha_deg;
    } else {  // slides: T = mu N, the block accelerates at g (sin - mu cos)
      EXPECT_NEAR(c.rt, mu * n_exact, 1e-11 * n_exact) << alpha_deg;
      EXPECT_NEAR(p.bodies.v[0].x(), -kG * kDt * (std::sin(alpha) - mu * std::cos(alpha)), 1e-12)
          << alpha_deg;
      EXPECT_NEAR(p.bodies.v[0].y(), 0, 1e-13) << alpha_deg;
    }
  }
}

TEST(Apgd, RollingFrictionBrakesARollingDiskByItsExactImpulse) {
  // A disk rolling without slip (v_x = -r w, so u_t = v_x + r w = 0) on a floor under gravity,
  // mu large: it keeps rolling without slip, and rolling friction gives S = -sign(w) mu_r r N
  // with N = m g dt; the no-slip condition then needs T = -2 S / (3 r) (I = m r^2 / 2).
  const Real m = 3.0, r = 0.5, w0 = 4.0, mu = 0.8, mu_r = 0.2;
  const Real inertia = 0.5 * m * r * r;
  OneContact p = one_contact(Vec2(0, 1), Vec2(-r * w0, -kG * kDt), w0, m, 1 / inertia, r, mu, mu_r);
  solve_apgd(p);
  const ContactSolve& c = p.list.solve()[0];
  const Real n = m * kG * kDt, s = -mu_r * r * n;
  // To the round-off floor, relative to the bodies' speeds (r w0 / W_nn = 6 N s/m here).
  EXPECT_NEAR(c.rn, n, 1e-9 * n);
  EXPECT_NEAR(c.rs, s, 1e-9 * std::abs(s));
  EXPECT_NEAR(c.rt, -2 * s / (3 * r), 1e-9 * std::abs(s / r));
  EXPECT_NEAR(p.bodies.v[0].x() + r * p.bodies.w[0], 0, 1e-11);  // still no slip
  EXPECT_NEAR(p.bodies.w[0], w0 + s / (3 * inertia), 1e-11 * w0);
}

TEST(Apgd, BondedContactHoldsInTensionAndSlidesAtItsAdhesiveBound) {
  // A block pulled off a floor at v0 and along it at vt: a bond of adhesion Na = 2 m v0 holds
  // it (N = -m v0), and the Coulomb bound mu (N + Na) = mu m v0 is below the m vt that would
  // stop it: T = -mu m v0 and it slides on at vt - mu v0.
  const Real m = 1.3, v0 = 0.02, mu = 0.3, vt = 2 * mu * v0;
  OneContact p = one_contact(Vec2(0, 1), Vec2(vt, v0), 0, m, 0.0, 0.25, mu, 0, 2 * m * v0);
  solve_apgd(p);
  const ContactSolve& c = p.list.solve()[0];
  EXPECT_NEAR(c.rn, -m * v0, 1e-12 * m * v0);
  EXPECT_NEAR(c.rt, -mu * m * v0, 1e-12 * m * v0);
  EXPECT_NEAR(p.bodies.v[0].y(), 0, 1e-13);
  EXPECT_NEAR(p.bodies.v[0].x(), vt - mu * v0, 1e-13);
  // A weaker bond (Na = m v0 / 2) lets go: N = -Na, the block leaves at v0 - Na / m, T = 0.
  OneContact q = one_contact(Vec2(0, 1), Vec2(vt, v0), 0, m, 0.0, 0.25, mu, 0, 0.5 * m * v0);
  solve_apgd(q);
  EXPECT_NEAR(q.list.solve()[0].rn, -0.5 * m * v0, 1e-12 * m * v0);
  EXPECT_NEAR(q.list.solve()[0].rt, 0, 1e-15);
  EXPECT_NEAR(q.bodies.v[0].y(), 0.5 * v0, 1e-13);
}

TEST(Apgd, IterationCapCountsAndWarnsAsNlgs) {
  // One disk against a floor and a tilted wall: one iteration does not solve it, and a
  // tolerance of 1e-300 is never met; the step is counted on top of the run's earlier ones.
  const Real m = 1.0;
  OneContact p = one_contact(Vec2(0, 1), Vec2(0.3, -1.0), 0, m, 2.0, 1.0, 0.5);
  ApgdSettings s = tight_apgd(1e-300);
  s.max_iterations = 1;
  Apgd apgd(s, p.features);
  StepCounters counters;
  counters.not_converged = 4;  // the run's earlier steps
  ContactSolve c2 = p.list.solve()[0];
  c2.n = Vec2(1, 1).normalized();
  talus::solver::set_delassus_block(c2, p.bodies.inv_mass[0], p.bodies.inv_mass[1],
                                    p.bodies.inv_inertia[0], p.bodies.inv_inertia[1]);
  p.list.solve().push_back(c2);
  p.list.info().resize(2);
  const talus::log::Level old = talus::log::level();
  talus::log::set_level(talus::log::Level::quiet);
  const SolveReport r = apgd.solve(p.list, p.bodies, 7, counters);
  talus::log::set_level(old);
  EXPECT_FALSE(r.converged);
  EXPECT_EQ(r.sweeps, 1);
  EXPECT_GT(r.residual, 0);
  EXPECT_EQ(counters.not_converged, 5);
  EXPECT_EQ(r.not_converged_steps, 5);
}

TEST(Apgd, RefusesImpactSwitches) {
  OneContact p = one_contact(Vec2(0, 1), Vec2(0, -1), 0, 1.0, 2.0, 1.0, 0.5);
  p.list.solve()[0].open_shift = 0.1;
  Apgd apgd(tight_apgd(), p.features);
  StepCounters counters;
  EXPECT_THROW(apgd.solve(p.list, p.bodies, 1, counters), talus::RuntimeError);
}

namespace {

/// The saved column problem of the solver tests (379 contacts, mu 0.5), or null without MPI
/// (read_problem needs it; test_h5md_writer.cpp's environment starts it).
const talus::problem::ContactProblem* column() {
  int initialized = 0;
  MPI_Initialized(&initialized);
  if (!initialized) return nullptr;
  static const talus::problem::ContactProblem p =
      talus::problem::read_problem(TALUS_SOURCE_DIR "/tests/data/column.problem1500.h5");
  return &p;
}

struct Solved {
  std::vector<ContactSolve> contacts;
  SolverBodies bodies;
  SolveReport report;
};

Solved nlgs_solve(const talus::problem::ContactProblem& p, Real tol) {
  Solved s;
  ContactList list;
  list.solve() = p.contacts;
  list.info().resize(p.contacts.size());
  s.bodies = talus::problem::start_bodies(p, p.contacts);
  NlgsSettings ns;
  ns.tolerance = tol;
  ns.max_sweeps = 2000000;
  Nlgs nlgs(ns, p.features);
  s.report = nlgs.solve(list, s.bodies, 1);
  s.contacts = list.solve();
  return s;
}

Solved apgd_solve(const talus::problem::ContactProblem& p, Real tol) {
  Solved s;
  ContactList list;
  list.solve() = p.contacts;
  list.info().resize(p.contacts.size());
  s.bodies = talus::problem::start_bodies(p, p.contacts);
  Apgd apgd(tight_apgd(tol), p.features);
  StepCounters counters;
  s.report = apgd.solve(list, s.bodies, 1, counters);
  s.contacts = list.solve();
  return s;
}

talus::problem::Solution as_solution(const Solved& s) {
  return talus::problem::solution_of(s.contacts, s.bodies);
}

}  // namespace

TEST(Apgd, FrictionlessColumnGivesNlgsVelocities) {
  const auto* pc = column();
  if (!pc) GTEST_SKIP() << "MPI not initialised";
  talus::problem::ContactProblem p = *pc;
  for (auto& c : p.contacts) {
    c.mu = c.mu_r_l = 0;
    c.rt = c.rs = 0;
  }
  const Solved a = apgd_solve(p, 1e-11), n = nlgs_solve(p, 1e-11);
  ASSERT_TRUE(a.report.converged) << a.report.residual;
  ASSERT_TRUE(n.report.converged) << n.report.residual;
  // The residual APGD reports is Nlgs::residual of its iterate, recomputed here.
  EXPECT_NEAR(a.report.residual, Nlgs::residual(a.contacts, a.bodies, false), 1e-15);
  EXPECT_LT(a.report.residual, 1e-11);
  // Frictionless: the velocities are unique; both solutions agree to the tolerances' effect.
  const auto e = talus::problem::errors(p, a.contacts, a.bodies, as_solution(n));
  EXPECT_LT(e.velocity, 1e-7) << "impulse error " << e.impulse;
}

TEST(Apgd, FrictionalColumnReachesTheResidualOfNlgs) {
  const auto* pc = column();
  if (!pc) GTEST_SKIP() << "MPI not initialised";
  const talus::problem::ContactProblem& p = *pc;
  const Solved a = apgd_solve(p, 1e-10), n = nlgs_solve(p, 1e-10);
  ASSERT_TRUE(a.report.converged) << a.report.residual;
  ASSERT_TRUE(n.report.converged) << n.report.residual;
  EXPECT_LT(Nlgs::residual(a.contacts, a.bodies, false), 1e-10);
  // Frictional solutions need not be unique (docs/solver_accuracy.md): the two solutions of
  // this column are 5e-3 apart in velocity (measured), both at a residual below 1e-10. So the
  // residual is the comparison; the velocities only have to be of the same solution family.
  const auto e = talus::problem::errors(p, a.contacts, a.bodies, as_solution(n));
  EXPECT_LT(e.velocity, 0.05);
}

TEST(Apgd, RollingAndCohesiveColumnReachesTheResidual) {
  // The same contacts with rolling friction (mu_r 0.1, lever l) and an adhesion of a tenth of
  // the mean normal impulse on every contact: every law part of the cone at once.
  const auto* pc = column();
  if (!pc) GTEST_SKIP() << "MPI not initialised";
  talus::problem::ContactProblem p = *pc;
  Real mean_n = 0;
  for (const auto& c : p.contacts) mean_n += std::abs(c.rn) / static_cast<Real>(p.n_contacts());
  for (std::size_t k = 0; k < p.n_contacts(); ++k) {
    p.contacts[k].mu_r_l = 0.1 * p.lever[k];
    p.contacts[k].na = 0.1 * mean_n;
  }
  p.features.rolling = p.features.cohesion = true;
  const Solved a = apgd_solve(p, 1e-9), n = nlgs_solve(p, 1e-9);
  ASSERT_TRUE(a.report.converged) << a.report.residual;
  ASSERT_TRUE(n.report.converged) << n.report.residual;
  EXPECT_LT(Nlgs::residual(a.contacts, a.bodies, true), 1e-9);
  int tension = 0, rolling_bound = 0;
  for (const auto& c : a.contacts) {
    tension += c.rn < 0;
    rolling_bound += c.mu_r_l > 0 && std::abs(std::abs(c.rs) - c.mu_r_l * (c.rn + c.na)) <
                                         1e-9 * (std::abs(c.rn) + c.na);
    EXPECT_GE(c.rn, -c.na * (1 + 1e-12));
    EXPECT_LE(std::abs(c.rt), c.mu * (c.rn + c.na) * (1 + 1e-12) + 1e-300);
    EXPECT_LE(std::abs(c.rs), c.mu_r_l * (c.rn + c.na) * (1 + 1e-12) + 1e-300);
  }
  EXPECT_GT(tension, 0);  // the adhesion is used
}

namespace {

/// A small pile settling in a box 4 wide: rows of disks (radii 0.47-0.5) on a hexagonal
/// lattice of spacing 1.02, four and three to a row, falling a few hundredths into place.
talus::solver::Simulation pile(const NlgsSettings& ns, Real mu) {
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<Real> ud(0.47, 0.5);
  talus::bodies::DiskStore disks;
  const Real width = 4.0;
  int id = 0;
  for (int row = 0; row < 6; ++row) {
    const int count = row % 2 == 0 ? 4 : 3;
    for (int k = 0; k < count; ++k) {
      const Real x = (row % 2 == 0 ? 0.5 : 1.0) + k;
      disks.add(id++, Vec2(x, 0.51 + 1.02 * std::sqrt(0.75) * row), ud(rng), 2600.0, 0);
    }
  }
  using talus::bodies::AxisDrive;
  using talus::bodies::Wall;
  std::vector<Wall> w;
  w.emplace_back("floor", Wall::Shape::line, std::vector<Vec2>{Vec2(0, 0)}, Vec2(0, 1), 0,
                 AxisDrive{}, AxisDrive{}, 0.0);
  w.emplace_back("left", Wall::Shape::line, std::vector<Vec2>{Vec2(0, 0)}, Vec2(1, 0), 0,
                 AxisDrive{}, AxisDrive{}, 0.0);
  w.emplace_back("right", Wall::Shape::line, std::vector<Vec2>{Vec2(width, 0)}, Vec2(-1, 0), 0,
                 AxisDrive{}, AxisDrive{}, 0.0);
  talus::contacts::LawTable laws(1);
  talus::contacts::PairLaw law;
  law.friction = mu;
  law.defined = true;
  laws.set(0, 0, law);
  talus::solver::StepSettings s;
  s.dt = 2e-3;
  s.alert_distance = 0.03;
  s.gravity = Vec2(0, -kG);
  return talus::solver::Simulation(std::move(disks), std::move(w), std::move(laws),
                                   talus::geometry::PeriodicBox(), s, ns);
}

}  // namespace

TEST(Apgd, ShortRunsMatchNlgsRunsWithinTheSolveTolerance) {
  // The same pile stepped 400 times by each method at a tight tolerance. Frictionless, every
  // step's velocities are unique, so the runs differ only by the solves' errors; with friction
  // the pile comes to rest on the floor either way.
  for (const Real mu : {0.0, 0.5}) {
    NlgsSettings a, n;
    a.method = talus::solver::Method::apgd;
    a.tolerance = n.tolerance = 1e-9;
    a.max_sweeps = n.max_sweeps = 200000;
    talus::solver::Simulation sa = pile(a, mu), sn = pile(n, mu);
    std::int64_t iterations = 0;
    for (int k = 0; k < 400; ++k) {
      sa.step();
      sn.step();
      iterations += sa.last_report().solve.sweeps;
      ASSERT_TRUE(sa.last_report().solve.converged) << "step " << k;
      ASSERT_LT(sa.last_report().solve.residual, 1e-9) << "step " << k;
    }
    EXPECT_EQ(sa.last_report().solve.not_converged_steps, 0);
    EXPECT_GT(iterations, 400);
    Real dx = 0, ke_a = sa.disks().kinetic_energy(), ke_n = sn.disks().kinetic_energy();
    for (talus::Index k = 0; k < sa.disks().size(); ++k)
      dx = std::max(dx, (sa.disks().position()[k] - sn.disks().position()[k]).norm());
    // Measured at 1e-9: frictionless 6.4e-7 m apart (radii 0.5 m; the frictionless pile
    // rearranges by sliding, which amplifies the solves' differences), kinetic energies 1.2e-5
    // apart; frictional 1.8e-9 m and 2.4e-8.
    EXPECT_LT(dx, mu == 0 ? 1e-5 : 1e-7) << "mu " << mu;
    EXPECT_NEAR(ke_a, ke_n, (mu == 0 ? 1e-4 : 1e-6) * ke_n) << "mu " << mu;
  }
}
