// Validation: impacts that start from an open gap (issue 14, part 2). Newton's impact law
// must hold at the moment of contact wherever in the step it happens, and no force may act
// across a gap that stays open. Exact answers:
//  - a disk dropped from rest at height h onto a floor reaches it at t = sqrt(2 h / g) with
//    v = sqrt(2 g h) and leaves it at rho_n v, so that afterwards v(t) = rho_n v - g (t - t_imp)
//    and its apex is rho_n^2 h above the floor. Free flight is exact in the theta = 1/2
//    scheme (constant acceleration), so the velocities after the bounce must be exact to
//    round-off (1e-6 relative is asked) and the apex within one step's travel v dt;
//  - two disks closing a gap at constant velocities leave with Newton's relative velocity and
//    the momentum they had;
//  - a Newton's cradle whose striker starts short of the chain ends as the same cradle
//    started in contact (Moreau's simultaneous impact law: for a striker and two balls,
//    -v/3, 2v/3, 2v/3).
#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <vector>

#include "talus/solver/simulation.hpp"

namespace {

using namespace talus;

constexpr Real kG = 9.81;

contacts::LawTable one_law(int n_materials, const contacts::PairLaw& p) {
  contacts::LawTable laws(n_materials);
  for (int a = 0; a < n_materials; ++a)
    for (int b = a; b < n_materials; ++b) laws.set(a, b, p);
  return laws;
}

/// A fixed floor along y = 0.
std::vector<bodies::Wall> floor_at_zero() {
  std::vector<bodies::Wall> w;
  w.emplace_back("floor", bodies::Wall::Shape::line, std::vector<Vec2>{Vec2::Zero()}, Vec2(0, 1), 0,
                 bodies::AxisDrive{}, bodies::AxisDrive{}, 0.0);
  return w;
}

solver::NlgsSettings tight() {
  solver::NlgsSettings ns;
  ns.criterion = solver::Criterion::residual;
  ns.tolerance = 1e-12;
  return ns;
}

struct Drop {
  Real v_after = 0;    // rebound velocity extrapolated back to the impact instant (m/s)
  Real apex_gap = 0;   // gap at the apex of the first rebound (m)
  Real rest_gap = 0;   // gap at the end (rho = 0: the disk at rest on the floor) (m)
  Real v_end = 0;      // velocity at the end (m/s)
  Real step_frac = 0;  // fraction of its step at which the impact fell
  bool bounced = false;
};

// A disk of radius 0.05 m released from rest with its lowest point h above a floor, dt 1e-3.
Drop drop(Real h, Real rho, Real dt = 1e-3) {
  const Real r = 0.05;
  bodies::DiskStore d;
  d.add(0, Vec2(0, r + h), r, 2600, 0);
  std::vector<bodies::Wall> w = floor_at_zero();
  contacts::PairLaw p;
  p.friction = 0.3;
  p.restitution_n = rho;
  solver::StepSettings s;
  s.dt = dt;
  s.alert_distance = 0.01;
  s.gravity = Vec2(0, -kG);
  solver::Simulation sim(std::move(d), std::move(w), one_law(1, p), geometry::PeriodicBox(), s,
                         tight());
  const Real t_imp = std::sqrt(2 * h / kG);
  Drop out;
  out.step_frac = t_imp / dt - std::floor(t_imp / dt);
  Real v_prev = 0;
  const int n_steps = static_cast<int>(3 * t_imp / dt) + 20;
  for (int k = 0; k < n_steps; ++k) {
    sim.step();
    EXPECT_TRUE(sim.last_report().solve.converged);
    const Real v = sim.disks().velocity()[0].y();
    const Real y = sim.disks().position()[0].y();
    if (!out.bounced && v > v_prev - kG * dt + 1e-9) {
      // The first step whose velocity is not the free fall's: the impact step.
      out.bounced = true;
      out.v_after = v + kG * (sim.time() - t_imp);
      if (v > 0) out.apex_gap = y - r + v * v / (2 * kG);  // free flight from here is exact
    }
    v_prev = v;
  }
  out.rest_gap = sim.disks().position()[0].y() - r;
  out.v_end = sim.disks().velocity()[0].y();
  return out;
}

// Drop heights whose impacts fall at 16 different fractions of a step.
std::vector<Real> drop_heights(Real dt) {
  std::vector<Real> h;
  for (int k = 0; k < 16; ++k) {
    const Real t = (142 + (k + 0.37) / 16.0) * dt;  // impact about 0.14 s after the release
    h.push_back(0.5 * kG * t * t);
  }
  return h;
}

class DropOnFloor : public ::testing::TestWithParam<Real> {};

TEST_P(DropOnFloor, RebondsWithNewtonsVelocityWhereverInTheStepTheImpactFalls) {
  const Real rho = GetParam(), dt = 1e-3;
  Real min_frac = 1, max_frac = 0;
  for (Real h : drop_heights(dt)) {
    SCOPED_TRACE("h = " + std::to_string(h));
    const Drop d = drop(h, rho, dt);
    min_frac = std::min(min_frac, d.step_frac);
    max_frac = std::max(max_frac, d.step_frac);
    const Real v_imp = std::sqrt(2 * kG * h);
    ASSERT_TRUE(d.bounced);
    if (rho > 0) {
      EXPECT_NEAR(d.v_after, rho * v_imp, 1e-6 * rho * v_imp);
      EXPECT_NEAR(d.apex_gap, rho * rho * h, v_imp * dt);
    } else {
      // Inelastic: the disk stays on the floor, at rest, within one step's travel of it.
      EXPECT_NEAR(d.v_end, 0.0, 1e-9);
      EXPECT_NEAR(d.rest_gap, 0.0, v_imp * dt);
    }
  }
  EXPECT_LT(min_frac, 0.1);  // the impacts really fell all over the step
  EXPECT_GT(max_frac, 0.9);
}

INSTANTIATE_TEST_SUITE_P(Restitution, DropOnFloor, ::testing::Values(0.0, 0.5, 1.0));

// The case: 1 m/s onto a floor from 75 um, rho_n = 0.5, dt 1e-4, no gravity: the disk
// used to stop dead 25 um above the floor.
TEST(ImpactFromOpenGap, DiskOnFloorLeavesAtHalfItsSpeed) {
  const Real r = 0.05, gap = 75e-6;
  bodies::DiskStore d;
  d.add(0, Vec2(0, r + gap), r, 2600, 0, 0, Vec2(0, -1));
  std::vector<bodies::Wall> w = floor_at_zero();
  contacts::PairLaw p;
  p.restitution_n = 0.5;
  solver::StepSettings s;
  s.dt = 1e-4;
  s.alert_distance = 1e-3;
  solver::Simulation sim(std::move(d), std::move(w), one_law(1, p), geometry::PeriodicBox(), s,
                         tight());
  for (int k = 0; k < 5; ++k) sim.step();
  EXPECT_NEAR(sim.disks().velocity()[0].y(), 0.5, 1e-12);
  // Exact: the impact at 75 us, then 0.5 m/s: the gap after 5e-4 s is 0.5 (5e-4 - 75e-6).
  EXPECT_NEAR(sim.disks().position()[0].y() - r, 0.5 * (5e-4 - 75e-6), 1e-4 * 1.0);
}

// No force across a gap that stays open: a disk passing 10 um above a floor at 1 m/s
// downwards for half a step's travel, then pulled back (no gravity): it never touches.
TEST(ImpactFromOpenGap, NoForceAcrossAGapThatStaysOpen) {
  const Real r = 0.05, dt = 1e-4;
  bodies::DiskStore d;
  d.add(0, Vec2(0, r + 2e-4), r, 2600, 0, 0, Vec2(3.0, -1));  // closes 1e-4 of 2e-4 per step
  std::vector<bodies::Wall> w = floor_at_zero();
  contacts::PairLaw p;
  p.friction = 0.5;
  p.restitution_n = 0.7;
  solver::StepSettings s;
  s.dt = dt;
  s.alert_distance = 1e-3;
  solver::Simulation sim(std::move(d), std::move(w), one_law(1, p), geometry::PeriodicBox(), s,
                         tight());
  sim.step();  // gap 2e-4 -> 1e-4: open all along
  EXPECT_EQ(sim.disks().velocity()[0].y(), -1.0);
  EXPECT_EQ(sim.disks().velocity()[0].x(), 3.0);
  EXPECT_EQ(sim.contacts().size(), 1u);
  EXPECT_EQ(sim.contacts().solve()[0].rn, 0.0);
  EXPECT_EQ(sim.contacts().solve()[0].rt, 0.0);
}

// Two disks approaching with a gap that closes at `frac` of a step, no gravity.
void expect_two_disk_impact(Real rho, Real frac) {
  const Real r0 = 0.25, r1 = 0.4, u0 = 1.3, u1 = -0.6, dt = 1e-3;
  const Real gap = (7 + frac) * dt * (u0 - u1);
  bodies::DiskStore d;
  d.add(0, Vec2(-r0 - gap, 0), r0, 1000, 0, 0, Vec2(u0, 0));
  d.add(1, Vec2(r1, 0), r1, 1000, 0, 0, Vec2(u1, 0));
  contacts::PairLaw p;
  p.friction = 0.3;
  p.restitution_n = rho;
  solver::StepSettings s;
  s.dt = dt;
  s.alert_distance = 0.05;
  solver::Simulation sim(std::move(d), {}, one_law(1, p), geometry::PeriodicBox(), s, tight());
  const Real m0 = sim.disks().mass()[0], m1 = sim.disks().mass()[1], M = m0 + m1;
  for (int k = 0; k < 30; ++k) {
    sim.step();
    EXPECT_TRUE(sim.last_report().solve.converged);
  }
  // With rho = 0 the plain law (the gap prediction) lands the disks at the end of the step
  // and stops them in the next: the same final state.
  const Real v0 = (m0 * u0 + m1 * u1 - m1 * rho * (u0 - u1)) / M;
  const Real v1 = (m0 * u0 + m1 * u1 + m0 * rho * (u0 - u1)) / M;
  const Real scale = std::abs(u0 - u1);
  EXPECT_NEAR(sim.disks().velocity()[0].x(), v0, 1e-9 * scale);
  EXPECT_NEAR(sim.disks().velocity()[1].x(), v1, 1e-9 * scale);
  EXPECT_NEAR(m0 * sim.disks().velocity()[0].x() + m1 * sim.disks().velocity()[1].x(),
              m0 * u0 + m1 * u1, 1e-12 * M * scale);
  // They never overlap by more than one step's travel.
  const Real dist = (sim.disks().position()[1] - sim.disks().position()[0]).norm();
  EXPECT_GT(dist - r0 - r1, -dt * scale);
}

TEST(ImpactFromOpenGap, TwoDisksLeaveWithNewtonsVelocities) {
  for (Real rho : {0.0, 0.5, 1.0})
    for (Real frac : {0.02, 0.25, 0.5, 0.77, 0.98}) {
      SCOPED_TRACE("rho " + std::to_string(rho) + ", impact at " + std::to_string(frac));
      expect_two_disk_impact(rho, frac);
    }
}

// A striker and a chain of `n` touching disks on the x axis, rho = 1, frictionless, no
// gravity; the striker starts `gap` short of the chain at 1 m/s. Returns the velocities.
std::vector<Real> cradle(int n, Real gap) {
  const Real r = 0.1, dt = 1e-3;
  bodies::DiskStore d;
  d.add(0, Vec2(-r - gap, 0), r, 1000, 0, 0, Vec2(1, 0));
  for (int k = 0; k < n; ++k) d.add(k + 1, Vec2(r + 2 * r * k, 0), r, 1000, 0);
  contacts::PairLaw p;
  p.restitution_n = 1.0;
  solver::StepSettings s;
  s.dt = dt;
  s.alert_distance = 0.01;
  solver::Simulation sim(std::move(d), {}, one_law(1, p), geometry::PeriodicBox(), s, tight());
  for (int k = 0; k < 20; ++k) {
    sim.step();
    EXPECT_TRUE(sim.last_report().solve.converged);
  }
  std::vector<Real> v;
  for (int k = 0; k <= n; ++k) v.push_back(sim.disks().velocity()[k].x());
  return v;
}

TEST(ImpactFromOpenGap, CradleWithAGapEndsAsTheCradleInContact) {
  const std::vector<Real> touching = cradle(2, 0.0);
  ASSERT_EQ(touching.size(), 3u);
  // Moreau's law on the touching cradle: the unique solution of its complementarity problem.
  EXPECT_NEAR(touching[0], -1.0 / 3, 1e-9);
  EXPECT_NEAR(touching[1], 2.0 / 3, 1e-9);
  EXPECT_NEAR(touching[2], 2.0 / 3, 1e-9);
  for (Real gap : {1e-4, 3.7e-4, 2.05e-3}) {
    SCOPED_TRACE("gap " + std::to_string(gap));
    const std::vector<Real> v = cradle(2, gap);
    for (std::size_t k = 0; k < v.size(); ++k) EXPECT_NEAR(v[k], touching[k], 1e-9);
  }
  const std::vector<Real> touching5 = cradle(5, 0.0), gapped5 = cradle(5, 1e-4);
  for (std::size_t k = 0; k < touching5.size(); ++k) EXPECT_NEAR(gapped5[k], touching5[k], 1e-9);
  // Energy is conserved (rho = 1) and the disks do not all leave at one speed.
  Real e = 0;
  for (Real v : gapped5) e += v * v;
  EXPECT_NEAR(e, 1.0, 1e-9);
  EXPECT_GT(gapped5.back() - gapped5.front(), 0.5);
}

}  // namespace
