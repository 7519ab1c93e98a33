// Validation: cement bonds between two disks under tension and shear.
//
// Two disks of radius r = 0.5 touching at the origin (centres (-r, 0) and (r, 0)), bonded by
// create_bonds (gap 0 < delta_cre l), sigma_a = 1000 N/m^2, so f_a = l sigma_a = 1000 N/m
// with l = r_i + r_j = 1 m. Rupture when a recorded point leaves the ellipse of half-axes
// eps_n l = eps_t l = 0.02 m around the other. No gravity.
#include <gtest/gtest.h>

#include <cmath>
#include <memory>

#include "talus/solver/simulation.hpp"

namespace {

using namespace talus;
using contacts::BondState;

constexpr Real kR = 0.5, kRho = 1000, kSigma = 1000, kDt = 1e-3;
constexpr Real kFa = 2 * kR * kSigma;  // N/m

std::unique_ptr<solver::Simulation> bonded_pair(Real mu_s) {
  bodies::DiskStore d;
  d.add(0, Vec2(-kR, 0), kR, kRho, 0);
  d.add(1, Vec2(kR, 0), kR, kRho, 0);
  contacts::LawTable laws(1);
  contacts::PairLaw p;
  p.friction = mu_s;
  p.bond_strength = kSigma;
  laws.set(0, 0, p);
  solver::StepSettings s;
  s.dt = kDt;
  s.alert_distance = 0.01;  // smaller than the rupture distance: the intact bond stays anyway
  solver::NlgsSettings ns;
  ns.criterion = solver::Criterion::residual;
  ns.tolerance = 1e-12;
  auto sim = std::make_unique<solver::Simulation>(std::move(d), std::vector<bodies::Wall>{},
                                                  std::move(laws), geometry::PeriodicBox(), s, ns);
  EXPECT_EQ(sim->create_bonds(), 1);
  return sim;
}

// Pulls disk 0 by -F ex and disk 1 by +F ex.
void pull(solver::Simulation& sim, Real f) {
  sim.disks().external_force()[0] = Vec2(-f, 0);
  sim.disks().external_force()[1] = Vec2(f, 0);
}

// F = 0.9 f_a: the bond holds (N = -F dt >= -Na), nothing moves over 2000 steps; the contact
// carries exactly the tension F. Tolerances: positions and velocities round-off (1e-12), force
// relative 1e-10.
TEST(Bond, TensionBelowStrengthHolds) {
  auto sim = bonded_pair(0.5);
  pull(*sim, 0.9 * kFa);
  for (int k = 0; k < 2000; ++k) sim->step();
  EXPECT_EQ(sim->last_report().bonds_intact, 1);
  EXPECT_EQ(sim->last_report().bonds_broken_tension, 0);
  EXPECT_NEAR(sim->disks().position()[0].x(), -kR, 1e-12);
  EXPECT_NEAR(sim->disks().position()[1].x(), kR, 1e-12);
  EXPECT_NEAR(sim->disks().velocity()[0].norm(), 0.0, 1e-12);
  EXPECT_NEAR(sim->disks().velocity()[1].norm(), 0.0, 1e-12);
  ASSERT_EQ(sim->contacts().size(), 1u);
  // Force on body i (disk 0, the smaller id): n from 1 to 0 = -ex; tension = +F ex on disk 0.
  EXPECT_NEAR(sim->contact_force(0).x(), 0.9 * kFa, 1e-10 * kFa);
}

// F = 1.1 f_a: N = -Na, each disk accelerates away at a = (F - f_a) / m, the gap grows as
// a t^2 (theta = 0.5 integrates it exactly) and the bond breaks in tension at the first step
// where a t^2 > eps_n l = 0.02 m. Afterwards there is no adhesion: acceleration F / m.
TEST(Bond, TensionAboveStrengthBreaksInTension) {
  auto sim = bonded_pair(0.5);
  const Real f = 1.1 * kFa;
  pull(*sim, f);
  const Real m = sim->disks().mass()[0];
  const Real a = (f - kFa) / m;
  // First step k with a (k dt)^2 > 0.02 (checked to be away from the boundary).
  const Real k_exact = std::sqrt(0.02 / a) / kDt;
  const int k_break = static_cast<int>(std::floor(k_exact)) + 1;
  ASSERT_GT(k_break - k_exact, 0.01);
  ASSERT_GT(k_exact - (k_break - 1), 0.01);
  for (int k = 1; k < k_break; ++k) {
    const auto& rep = sim->step();
    ASSERT_EQ(rep.bonds_intact, 1) << "step " << k;
  }
  // Before rupture: velocity exactly (F - f_a) t / m (1e-12 relative round-off).
  const Real t_before = (k_break - 1) * kDt;
  EXPECT_NEAR(sim->disks().velocity()[1].x(), a * t_before, 1e-10 * a * t_before);
  EXPECT_NEAR(sim->disks().velocity()[0].x(), -a * t_before, 1e-10 * a * t_before);
  const auto& rep = sim->step();
  EXPECT_EQ(rep.bonds_intact, 0);
  EXPECT_EQ(rep.bonds_broken_tension, 1);
  EXPECT_EQ(rep.bonds_broken_sliding + rep.bonds_broken_rolling, 0);
  // After rupture: no adhesion, free acceleration F / m.
  const Real v_after = sim->disks().velocity()[1].x();
  for (int k = 0; k < 100; ++k) sim->step();
  EXPECT_NEAR(sim->disks().velocity()[1].x() - v_after, f / m * 100 * kDt, 1e-10 * f / m);
  // The broken contact (if still listed) has lost its adhesion for good.
  for (const auto& ci : sim->contacts().info()) EXPECT_EQ(ci.bond, BondState::broken_tension);
  for (const auto& cs : sim->contacts().solve()) EXPECT_EQ(cs.na, 0.0);
}

// A broken bond between touching disks gives no adhesion: after a rupture, push the disks
// back together and pull again with a small force: they separate freely.
TEST(Bond, BrokenBondHasNoAdhesion) {
  auto sim = bonded_pair(0.5);
  pull(*sim, 1.5 * kFa);
  int steps = 0;
  while (sim->last_report().bonds_broken_tension == 0 && steps < 5000) {
    sim->step();
    ++steps;
  }
  ASSERT_EQ(sim->last_report().bonds_broken_tension, 1);
  // Bring them back into contact at rest, then pull with 1 % of f_a.
  sim->disks().position()[0] = Vec2(-kR, 0);
  sim->disks().position()[1] = Vec2(kR, 0);
  sim->disks().velocity()[0] = Vec2::Zero();
  sim->disks().velocity()[1] = Vec2::Zero();
  pull(*sim, 0.01 * kFa);
  const Real m = sim->disks().mass()[0];
  for (int k = 0; k < 10; ++k) sim->step();
  EXPECT_NEAR(sim->disks().velocity()[1].x(), 0.01 * kFa / m * 10 * kDt, 1e-12);
  EXPECT_EQ(sim->last_report().bonds_intact, 0);
}

// Shear. Disk 0 gets -F ey, disk 1 +F ey, and both a torque -r F, so that the total moment
// is zero: the static solution is T = F dt, S = 0, N = 0 (t = perp_cw(n) = +ey with
// n = -ex from disk 1 to disk 0). The bond holds while F <= mu_s f_a (T_max = mu_s (N + Na))
// and slides beyond with |T| = mu_s Na, both disks spinning alike (w = 0): the rupture is in
// sliding mode.
void shear(solver::Simulation& sim, Real f) {
  sim.disks().external_force()[0] = Vec2(0, -f);
  sim.disks().external_force()[1] = Vec2(0, f);
  sim.disks().external_torque()[0] = -kR * f;
  sim.disks().external_torque()[1] = -kR * f;
}

TEST(Bond, ShearBelowStrengthHolds) {
  const Real mu_s = 0.5;
  auto sim = bonded_pair(mu_s);
  shear(*sim, 0.9 * mu_s * kFa);
  for (int k = 0; k < 2000; ++k) sim->step();
  EXPECT_EQ(sim->last_report().bonds_intact, 1);
  EXPECT_NEAR(sim->disks().velocity()[0].norm(), 0.0, 1e-12);
  EXPECT_NEAR(sim->disks().omega()[0], 0.0, 1e-12);
  EXPECT_NEAR(sim->disks().position()[1].y(), 0.0, 1e-12);
  EXPECT_NEAR(sim->contact_force(0).y(), 0.9 * mu_s * kFa, 1e-10 * kFa);
  EXPECT_NEAR(sim->contacts().solve()[0].rs, 0.0, 1e-12 * kFa * kDt);
}

TEST(Bond, ShearAboveStrengthBreaksInSliding) {
  const Real mu_s = 0.5;
  auto sim = bonded_pair(mu_s);
  shear(*sim, 1.2 * mu_s * kFa);
  sim->step();
  // First step: sliding at the Coulomb bound of the cement, mu_s f_a (relative 1e-10).
  EXPECT_NEAR(sim->contact_force(0).y(), mu_s * kFa, 1e-10 * kFa);
  EXPECT_NEAR(sim->disks().omega()[0], sim->disks().omega()[1], 1e-12);
  int steps = 1;
  while (sim->last_report().bonds_intact == 1 && steps < 20000) {
    sim->step();
    ++steps;
  }
  const auto& rep = sim->last_report();
  EXPECT_EQ(rep.bonds_intact, 0);
  EXPECT_EQ(rep.bonds_broken_sliding, 1);
  EXPECT_EQ(rep.bonds_broken_tension + rep.bonds_broken_rolling, 0);
}

// A disk bonded to a floor (line y = 0): l = r for a disk on a wall, so f_a = r sigma_a =
// 500 N/m. Pulled up by F (no gravity): holds for F = 0.9 f_a, breaks in tension for
// F = 1.1 f_a once the gap exceeds eps_n l = 0.01 m, i.e. at the first step with
// (F - f_a)/m t^2 / 2 > 0.01 (theta = 0.5 integrates the constant acceleration exactly).
std::unique_ptr<solver::Simulation> bonded_to_floor() {
  bodies::DiskStore d;
  d.add(0, Vec2(0, kR), kR, kRho, 0);
  std::vector<bodies::Wall> w;
  w.emplace_back("floor", bodies::Wall::Shape::line, std::vector<Vec2>{Vec2::Zero()}, Vec2(0, 1), 0,
                 bodies::AxisDrive{}, bodies::AxisDrive{}, 0.0);
  contacts::LawTable laws(1);
  contacts::PairLaw p;
  p.friction = 0.5;
  p.bond_strength = kSigma;
  laws.set(0, 0, p);
  solver::StepSettings s;
  s.dt = kDt;
  s.alert_distance = 0.005;
  solver::NlgsSettings ns;
  ns.criterion = solver::Criterion::residual;
  ns.tolerance = 1e-12;
  auto sim = std::make_unique<solver::Simulation>(std::move(d), std::move(w), std::move(laws),
                                                  geometry::PeriodicBox(), s, ns);
  EXPECT_EQ(sim->create_bonds(), 1);
  return sim;
}

TEST(Bond, DiskBondedToWallUsesLeverR) {
  const Real fa = kR * kSigma;
  {
    auto sim = bonded_to_floor();
    sim->disks().external_force()[0] = Vec2(0, 0.9 * fa);
    for (int k = 0; k < 1000; ++k) sim->step();
    EXPECT_EQ(sim->last_report().bonds_intact, 1);
    EXPECT_NEAR(sim->disks().position()[0].y(), kR, 1e-12);
    // The disk pulls the floor up with 0.9 f_a (relative 1e-10).
    EXPECT_NEAR(sim->walls()[0].reaction().y(), 0.9 * fa, 1e-10 * fa);
  }
  {
    auto sim = bonded_to_floor();
    const Real f = 1.1 * fa;
    sim->disks().external_force()[0] = Vec2(0, f);
    const Real a = (f - fa) / sim->disks().mass()[0];
    const Real k_exact = std::sqrt(2 * 0.01 / a) / kDt;
    const int k_break = static_cast<int>(std::floor(k_exact)) + 1;
    ASSERT_GT(k_break - k_exact, 0.01);
    ASSERT_GT(k_exact - (k_break - 1), 0.01);
    for (int k = 1; k < k_break; ++k) ASSERT_EQ(sim->step().bonds_intact, 1) << "step " << k;
    const auto& rep = sim->step();
    EXPECT_EQ(rep.bonds_intact, 0);
    EXPECT_EQ(rep.bonds_broken_tension, 1);
  }
}

}  // namespace
