// Cement bonds: creation below delta_cre * l, rupture in each mode (tension, sliding,
// rolling) and irreversibility.
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "talus/solver/simulation.hpp"

using talus::Real;
using talus::Vec2;
using talus::bodies::AxisDrive;
using talus::bodies::DiskStore;
using talus::bodies::Wall;
using talus::contacts::BondState;
using talus::contacts::LawTable;
using talus::contacts::PairLaw;
using talus::geometry::PeriodicBox;
using talus::solver::NlgsSettings;
using talus::solver::Simulation;
using talus::solver::StepSettings;

namespace {

constexpr Real kDt = 1e-3;

PairLaw bond_law(Real sigma_a) {
  PairLaw law;
  law.friction = 0.5;
  law.rolling_friction = 0.1;
  law.bond_strength = sigma_a;
  return law;  // delta_cre = eps_n = eps_t = 0.02
}

std::vector<Wall> floor_wall() {
  std::vector<Wall> w;
  w.emplace_back("floor", Wall::Shape::line, std::vector<Vec2>{Vec2(0, 0)}, Vec2(0, 1), 0,
                 AxisDrive{}, AxisDrive{}, 0.0);
  return w;
}

StepSettings step_settings() {
  StepSettings s;
  s.dt = kDt;
  s.alert_distance = 0.2;
  s.gravity = Vec2::Zero();
  return s;
}

NlgsSettings nlgs_settings() {
  NlgsSettings n;
  n.criterion = talus::solver::Criterion::residual;
  n.tolerance = 1e-10;
  n.max_sweeps = 1000;
  return n;
}

/// One disk (radius 1) at height 1 + gap above a fixed floor.
std::unique_ptr<Simulation> disk_on_floor(Real gap, Real sigma_a, Real density = 1.0) {
  DiskStore d;
  d.add(0, Vec2(0, 1.0 + gap), 1.0, density, 0);
  LawTable laws(1);
  laws.set(0, 0, bond_law(sigma_a));
  return std::make_unique<Simulation>(std::move(d), floor_wall(), std::move(laws), PeriodicBox(),
                                      step_settings(), nlgs_settings());
}

/// Steps with the disk's velocity imposed before each step, until the bond leaves `intact`
/// or `max_steps` pass. Returns the number of steps.
int drive_until_broken(Simulation& sim, const Vec2& v, Real omega, int max_steps) {
  for (int k = 1; k <= max_steps; ++k) {
    sim.disks().velocity()[0] = v;
    sim.disks().omega()[0] = omega;
    sim.step();
    if (sim.contacts().info().at(0).bond != BondState::intact) return k;
  }
  return max_steps;
}

}  // namespace

TEST(Bonds, CreatedOnlyBelowDeltaCreTimesLever) {
  // Disk on a wall: l = r = 1, delta_cre l = 0.02.
  for (auto [gap, expected] : {std::pair{0.01, 1}, std::pair{0.019, 1}, std::pair{0.021, 0},
                               std::pair{0.05, 0}, std::pair{-0.001, 1}}) {
    auto sim = disk_on_floor(gap, 1e4);
    EXPECT_EQ(sim->create_bonds(), expected) << "gap " << gap;
    ASSERT_EQ(sim->contacts().size(), 1u) << "gap " << gap;  // detected in any case
    EXPECT_EQ(sim->contacts().info()[0].bond == BondState::intact, expected == 1);
  }
  // Two disks (radii 1 and 2): l = 3, delta_cre l = 0.06.
  for (auto [gap, expected] : {std::pair{0.05, 1}, std::pair{0.07, 0}}) {
    DiskStore d;
    d.add(0, Vec2(0, 10), 1.0, 1.0, 0);
    d.add(1, Vec2(3.0 + gap, 10), 2.0, 1.0, 0);
    LawTable laws(1);
    laws.set(0, 0, bond_law(1e4));
    Simulation sim(std::move(d), floor_wall(), std::move(laws), PeriodicBox(), step_settings(),
                   nlgs_settings());
    EXPECT_EQ(sim.create_bonds(), expected) << "gap " << gap;
  }
}

TEST(Bonds, NoBondsWithoutBondStrength) {
  auto sim = disk_on_floor(0.005, 0.0);
  EXPECT_EQ(sim->create_bonds(), 0);
  EXPECT_EQ(sim->contacts().info()[0].bond, BondState::none);
}

TEST(Bonds, StrongBondHoldsAgainstPull) {
  // sigma_a l dt = 1e4 * 1 * 1e-3 = 10 N s/m > m v = pi * 0.1: the disk, in contact, is held.
  auto sim = disk_on_floor(-0.001, 1e4);
  ASSERT_EQ(sim->create_bonds(), 1);
  sim->disks().velocity()[0] = Vec2(0, 0.1);
  sim->step();
  EXPECT_NEAR(sim->disks().velocity()[0].y(), 0.0, 1e-9);
  EXPECT_LT(sim->contacts().solve()[0].rn, 0.0);  // tensile impulse
  EXPECT_EQ(sim->contacts().info()[0].bond, BondState::intact);
}

TEST(Bonds, BondAcrossAnOpenGapPullsWithItsAdhesionAndPushesOnlyOnceClosed) {
  // Disk at rest 5 mm above the floor, bonded (delta_cre l = 0.02 m): the cement pulls with
  // f_a = sigma_a l, never pushes across the gap, so the disk falls at f_a / m exactly (the
  // theta scheme is exact for a constant acceleration) until the gap closes; then it rests
  // on the floor, held (no rebound), and the bond is intact.
  const Real sigma_a = 2.0, gap0 = 0.005;
  auto sim = disk_on_floor(gap0, sigma_a);
  ASSERT_EQ(sim->create_bonds(), 1);
  const Real m = sim->disks().mass()[0];
  const Real a = sigma_a * 1.0 / m;  // l = r = 1
  const Real t_close = std::sqrt(2 * gap0 / a);
  int k = 1;
  for (; k * kDt < t_close - kDt; ++k) {
    sim->step();
    const Real t = k * kDt;
    EXPECT_NEAR(sim->disks().velocity()[0].y(), -a * t, 1e-12) << "step " << k;
    EXPECT_NEAR(sim->disks().position()[0].y() - 1.0, gap0 - 0.5 * a * t * t, 1e-12);
    EXPECT_NEAR(sim->contacts().solve()[0].rn, -sigma_a * kDt, 1e-15);  // a pull, exactly Na
  }
  for (int j = 0; j < 50; ++j) sim->step();
  EXPECT_NEAR(sim->disks().velocity()[0].y(), 0.0, 1e-9);
  EXPECT_LE(sim->disks().position()[0].y() - 1.0, 1e-12);                     // closed
  EXPECT_GE(sim->disks().position()[0].y() - 1.0, -0.5 * kDt * a * t_close);  // one step's travel
  EXPECT_EQ(sim->contacts().info()[0].bond, BondState::intact);
}

TEST(Bonds, RuptureInTension) {
  // Weak bond, heavy disk: the bond cannot stop it; eps_n l = 0.02 m at 1 m/s: ~20 steps.
  auto sim = disk_on_floor(0.005, 1.0, 1000.0);
  ASSERT_EQ(sim->create_bonds(), 1);
  const int steps = drive_until_broken(*sim, Vec2(0, 1.0), 0.0, 100);
  EXPECT_GE(steps, 15);
  EXPECT_LE(steps, 25);
  EXPECT_EQ(sim->contacts().info()[0].bond, BondState::broken_tension);
  EXPECT_EQ(sim->last_report().bonds_broken_tension, 1);
  EXPECT_EQ(sim->last_report().bonds_broken_sliding, 0);
  EXPECT_EQ(sim->last_report().bonds_broken_rolling, 0);
  EXPECT_EQ(sim->last_report().bonds_intact, 0);
}

TEST(Bonds, RuptureBySliding) {
  auto sim = disk_on_floor(0.0, 1.0, 1000.0);
  ASSERT_EQ(sim->create_bonds(), 1);
  // Translation along the floor without rotation: u_t = v_x.
  const int steps = drive_until_broken(*sim, Vec2(1.0, 0), 0.0, 100);
  EXPECT_LT(steps, 100);
  EXPECT_EQ(sim->contacts().info()[0].bond, BondState::broken_sliding);
  EXPECT_EQ(sim->last_report().bonds_broken_sliding, 1);
  EXPECT_EQ(sim->last_report().bonds_broken_tension, 0);
}

TEST(Bonds, RuptureByRolling) {
  auto sim = disk_on_floor(0.0, 1.0, 1000.0);
  ASSERT_EQ(sim->create_bonds(), 1);
  // Rolling to +x (omega < 0 with t = (1, 0)) with a slip u_t = v_x + r omega = 0.2 m/s,
  // small against l |w| = 1 m/s: the tangential offset grows, rotation dominates.
  const int steps = drive_until_broken(*sim, Vec2(1.2, 0), -1.0, 500);
  EXPECT_LT(steps, 500);
  EXPECT_EQ(sim->contacts().info()[0].bond, BondState::broken_rolling);
  EXPECT_EQ(sim->last_report().bonds_broken_rolling, 1);
  EXPECT_EQ(sim->last_report().bonds_broken_sliding, 0);
  EXPECT_EQ(sim->last_report().bonds_broken_tension, 0);
}

TEST(Bonds, PureRollingBreaksInRollingMode) {
  // Rolling without slip (u_t = v_x + r omega = 0): the material points separate mostly
  // along the normal (cycloid), yet the failure is bending: the mode must say rolling.
  auto sim = disk_on_floor(0.0, 1.0, 1000.0);
  ASSERT_EQ(sim->create_bonds(), 1);
  const int steps = drive_until_broken(*sim, Vec2(1.0, 0), -1.0, 2000);
  EXPECT_LT(steps, 2000);
  EXPECT_EQ(sim->contacts().info()[0].bond, BondState::broken_rolling);
  EXPECT_EQ(sim->last_report().bonds_broken_rolling, 1);
  EXPECT_EQ(sim->last_report().bonds_broken_tension, 0);
}

TEST(Bonds, BrokenBondNeverComesBackAndLosesAdhesion) {
  auto sim = disk_on_floor(0.005, 1.0, 1000.0);
  ASSERT_EQ(sim->create_bonds(), 1);
  drive_until_broken(*sim, Vec2(0, 1.0), 0.0, 100);
  ASSERT_EQ(sim->contacts().info()[0].bond, BondState::broken_tension);
  // Push the disk back onto the floor, within the alert distance all along.
  for (int k = 0; k < 40; ++k) {
    sim->disks().velocity()[0] = Vec2(0, -1.0);
    sim->step();
    ASSERT_EQ(sim->contacts().size(), 1u);
    EXPECT_EQ(sim->contacts().info()[0].bond, BondState::broken_tension) << "step " << k;
    EXPECT_EQ(sim->contacts().solve()[0].na, 0.0) << "step " << k;
  }
  // Touching again: bond creation does not revive a broken bond.
  EXPECT_EQ(sim->create_bonds(), 0);
  EXPECT_EQ(sim->contacts().info()[0].bond, BondState::broken_tension);
  // Pulled again, nothing resists: the velocity is unchanged by the contact.
  sim->disks().velocity()[0] = Vec2(0, 0.5);
  sim->step();
  EXPECT_GE(sim->contacts().solve()[0].rn, 0.0);
  EXPECT_NEAR(sim->disks().velocity()[0].y(), 0.5, 1e-12);
  EXPECT_EQ(sim->last_report().bonds_broken_tension, 1);
  EXPECT_EQ(sim->last_report().bonds_intact, 0);
}

TEST(Bonds, IntactBondHoldsBeyondAlertDistanceUntilRupture) {
  // With eps_n l = 0.5 > alert 0.2, an intact bond stays in the problem beyond the alert
  // distance (the contact is kept although detection does not see it).
  DiskStore d;
  d.add(0, Vec2(0, 1.005), 1.0, 1000.0, 0);
  LawTable laws(1);
  PairLaw law = bond_law(1.0);
  law.bond_eps_n = 0.5;
  laws.set(0, 0, law);
  Simulation sim(std::move(d), floor_wall(), std::move(laws), PeriodicBox(), step_settings(),
                 nlgs_settings());
  ASSERT_EQ(sim.create_bonds(), 1);
  int steps = 0;
  bool seen_beyond_alert = false;
  while (steps < 1000 && sim.contacts().info().at(0).bond == BondState::intact) {
    sim.disks().velocity()[0] = Vec2(0, 1.0);
    sim.step();
    ++steps;
    ASSERT_EQ(sim.contacts().size(), 1u);
    if (sim.contacts().info()[0].gap > 0.2 && sim.contacts().info()[0].bond == BondState::intact)
      seen_beyond_alert = true;
  }
  EXPECT_TRUE(seen_beyond_alert);
  EXPECT_EQ(sim.contacts().info()[0].bond, BondState::broken_tension);
  EXPECT_GT(steps, 400);
  EXPECT_LT(steps, 600);
}
