// Validation: a static column of disks on a floor (forces = weights above) and head-on
// two-disk collisions (restitution 0, 1 and 1/2; equal and unequal masses).
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "talus/solver/simulation.hpp"

namespace {

using namespace talus;

contacts::LawTable one_law(int n_materials, const contacts::PairLaw& p) {
  contacts::LawTable laws(n_materials);
  for (int a = 0; a < n_materials; ++a)
    for (int b = a; b < n_materials; ++b) laws.set(a, b, p);
  return laws;
}

// 10 disks of different radii stacked on the line x = 0 on a floor y = 0, touching, at rest,
// mu_s = 0.5. Exact static answer: each disk-disk contact carries the weight of every disk
// above it (and of the upper disk itself), the floor carries the total weight, all
// tangential forces are 0. The first step from rest is already the static solution.
// Tolerance: relative 1e-9 of the weight, from the residual criterion at 1e-12 (the column
// is a chain, NLGS converges linearly to round-off).
TEST(Column, ContactForcesEqualWeightAbove) {
  constexpr int kN = 10;
  constexpr Real kG = 9.81, kRho = 2600;
  bodies::DiskStore d;
  std::vector<Real> y(kN), r(kN);
  for (int k = 0; k < kN; ++k) {
    r[k] = 0.3 + 0.07 * ((3 * k) % 5);  // 0.3 .. 0.58
    y[k] = k == 0 ? r[0] : y[k - 1] + r[k - 1] + r[k];
    // Global ids from the top down, so that the contact orientation (i = smaller id) is
    // exercised the other way round from the natural one.
    d.add(kN - 1 - k, Vec2(0, y[k]), r[k], kRho, 0);
  }
  std::vector<bodies::Wall> w;
  w.emplace_back("floor", bodies::Wall::Shape::line, std::vector<Vec2>{Vec2::Zero()}, Vec2(0, 1), 0,
                 bodies::AxisDrive{}, bodies::AxisDrive{}, 0.0);
  contacts::PairLaw p;
  p.friction = 0.5;
  solver::StepSettings s;
  s.dt = 1e-3;
  s.alert_distance = 0.02;
  s.gravity = Vec2(0, -kG);
  solver::NlgsSettings ns;
  ns.criterion = solver::Criterion::residual;
  ns.tolerance = 1e-12;
  solver::Simulation sim(std::move(d), std::move(w), one_law(1, p), geometry::PeriodicBox(), s, ns);
  for (int step = 0; step < 20; ++step) {
    const auto& rep = sim.step();
    ASSERT_TRUE(rep.solve.converged);
  }
  const auto& disks = sim.disks();
  std::vector<Real> above(kN + 1, 0.0);  // above[k]: weight of disks k..N-1
  for (int k = kN - 1; k >= 0; --k) above[k] = above[k + 1] + disks.mass()[k] * kG;
  const Real tol = 1e-9 * above[0];
  ASSERT_EQ(sim.contacts().size(), static_cast<std::size_t>(kN));
  for (std::size_t c = 0; c < sim.contacts().size(); ++c) {
    const auto& cs = sim.contacts().solve()[c];
    const Vec2 f = sim.contact_force(c);  // on body i
    if (cs.j >= kN) {                     // the floor: i is the bottom disk
      EXPECT_EQ(cs.i, 0);
      EXPECT_NEAR(f.x(), 0.0, tol);
      EXPECT_NEAR(f.y(), above[0], tol);
      continue;
    }
    const Index lower = std::min(cs.i, cs.j), upper = std::max(cs.i, cs.j);
    ASSERT_EQ(upper, lower + 1);
    // Force on the lower disk is -W ey, on the upper +W ey, W = weight from `upper` up.
    const Real sign = cs.i == lower ? -1.0 : 1.0;
    EXPECT_NEAR(f.x(), 0.0, tol) << "contact " << c;
    EXPECT_NEAR(f.y(), sign * above[upper], tol) << "contact " << c;
  }
  EXPECT_NEAR(sim.walls()[0].reaction().y(), -above[0], tol);
  EXPECT_NEAR(sim.walls()[0].reaction().x(), 0.0, tol);
  for (int k = 0; k < kN; ++k) {
    EXPECT_NEAR(disks.position()[k].y(), y[k], 1e-12);
    // Velocities: the converged impulses leave a residual velocity of order
    // tolerance * g dt * (column size), far below 1e-10 m/s.
    EXPECT_NEAR(disks.velocity()[k].norm(), 0.0, 1e-10);
  }
  EXPECT_LT(sim.last_report().max_penetration, 1e-12);
}

struct Collision {
  Real m0, m1;
  Vec2 v0, v1;  // after the run
  Real ke0, ke1;
  Real pen;       // largest overlap over the steps
  Real pen_last;  // overlap at the end
};

// Two disks on the x axis, touching, approaching with velocities u0 > 0 (left) and u1 < 0
// (right); no gravity, no walls; `steps` steps of 1e-3 s.
Collision collide(Real r0, Real r1, Real u0, Real u1, Real e, int steps) {
  bodies::DiskStore d;
  d.add(0, Vec2(-r0, 0), r0, 1000, 0, 0, Vec2(u0, 0));
  d.add(1, Vec2(r1, 0), r1, 1000, 0, 0, Vec2(u1, 0));
  contacts::PairLaw p;
  p.friction = 0.3;
  p.restitution_n = e;
  solver::StepSettings s;
  s.dt = 1e-3;
  s.alert_distance = 0.05;
  solver::NlgsSettings ns;
  ns.criterion = solver::Criterion::residual;
  ns.tolerance = 1e-12;
  solver::Simulation sim(std::move(d), {}, one_law(1, p), geometry::PeriodicBox(), s, ns);
  Collision c;
  c.m0 = sim.disks().mass()[0];
  c.m1 = sim.disks().mass()[1];
  c.ke0 = sim.disks().kinetic_energy();
  c.pen = 0;
  for (int k = 0; k < steps; ++k) c.pen = std::max(c.pen, sim.step().max_penetration);
  c.pen_last = sim.last_report().max_penetration;
  c.v0 = sim.disks().velocity()[0];
  c.v1 = sim.disks().velocity()[1];
  c.ke1 = sim.disks().kinetic_energy();
  return c;
}

// Exact: with ubar_n = u_n+ + e u_n- = 0 the relative normal velocity is reversed and scaled
// by e, momentum is conserved: v0' = (m0 u0 + m1 u1 - m1 e (u0 - u1)) / (m0 + m1), etc.
// The one-contact problem is solved exactly: tolerance 1e-12 m/s (round-off of O(1) values).
void expect_exact_collision(Real r0, Real r1, Real u0, Real u1, Real e) {
  const Collision c = collide(r0, r1, u0, u1, e, 50);
  const Real m0 = c.m0, m1 = c.m1, M = m0 + m1;
  const Real v0 = (m0 * u0 + m1 * u1 - m1 * e * (u0 - u1)) / M;
  const Real v1 = (m0 * u0 + m1 * u1 + m0 * e * (u0 - u1)) / M;
  EXPECT_NEAR(c.v0.x(), v0, 1e-12);
  EXPECT_NEAR(c.v1.x(), v1, 1e-12);
  EXPECT_NEAR(c.v0.y(), 0.0, 1e-12);
  EXPECT_NEAR(c.v1.y(), 0.0, 1e-12);
  // Momentum (relative 1e-12) and the exact energy loss (1 - e^2) * reduced-mass term.
  EXPECT_NEAR(m0 * c.v0.x() + m1 * c.v1.x(), m0 * u0 + m1 * u1, 1e-12 * M * std::abs(u0 - u1));
  const Real loss = 0.5 * (m0 * m1 / M) * (1 - e * e) * (u0 - u1) * (u0 - u1);
  EXPECT_NEAR(c.ke0 - c.ke1, loss, 1e-12 * c.ke0);
  // Relative normal velocity after: -e (u0 - u1) (v1 - v0 = e (u0 - u1) >= 0).
  EXPECT_NEAR(c.v1.x() - c.v0.x(), e * (u0 - u1), 1e-12);
  // Overlap: the disks start touching (gap 0) and approaching, so g* = (1 - theta) dt u_n- < 0
  // and the law acts on u_n+ only (no penetration growth, model.md section 4): within the
  // first step the gap becomes dt ((1 - theta) u_n- + theta u_n+) = -(dt / 2)(1 - e)|u0 - u1|
  // (theta = 1/2) and then stays constant (e < 1: u_n = 0; e = 1: gap 0 and separating).
  EXPECT_NEAR(c.pen, 0.5 * 1e-3 * (1 - e) * std::abs(u0 - u1), 1e-12);
  if (e == 0) {
    EXPECT_NEAR(c.pen_last, c.pen, 1e-12);
  }
}

TEST(Collision, PlasticEqualMasses) {
  expect_exact_collision(0.5, 0.5, 1.0, -1.0, 0.0);
}
TEST(Collision, ElasticEqualMassesExchangeVelocities) {
  const Collision c = collide(0.5, 0.5, 1.5, -0.25, 1.0, 50);
  EXPECT_NEAR(c.v0.x(), -0.25, 1e-12);
  EXPECT_NEAR(c.v1.x(), 1.5, 1e-12);
  EXPECT_NEAR(c.ke1, c.ke0, 1e-12 * c.ke0);
  expect_exact_collision(0.5, 0.5, 1.5, -0.25, 1.0);
}
TEST(Collision, PlasticUnequalMasses) {
  expect_exact_collision(0.25, 1.0, 2.0, -0.5, 0.0);
}
TEST(Collision, ElasticUnequalMasses) {
  expect_exact_collision(0.25, 1.0, 2.0, -0.5, 1.0);
}
TEST(Collision, PartialRestitutionUnequalMasses) {
  expect_exact_collision(1.0, 0.4, 0.3, -1.2, 0.5);
}

}  // namespace
