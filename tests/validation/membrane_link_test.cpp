// Validation: membrane links are ropes (docs/model.md, "Membranes"). A link between two chain
// neighbours has a length L = max(g0, 0) + stretch (r_i + r_j) fixed when it is made; exact
// answers for two disks of mass m, no gravity:
//  - pulled apart by opposite forces F, the disks accelerate freely (no force while the gap
//    is below L: the theta scheme is exact for constant accelerations), then the rope stops
//    them, without rebound, within one step's travel of L, and pulls with exactly F;
//  - pushed together, they approach freely (the link does not hold them apart) and touch as
//    any contact does (stopped within one step's travel), then the contact pushes with F;
//  - a chain squeezed along its length shortens freely into a column in contact, no link
//    pulls.
// One step's travel: the theta scheme's overshoot at a closing contact, (1 - theta) dt u-.
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "talus/solver/simulation.hpp"

namespace {

using namespace talus;

constexpr Real kR = 0.5, kRho = 2600, kDt = 1e-3;

/// A simulation of these bodies with steps of kDt, solved to a residual of 1e-12.
solver::Simulation tight_sim(bodies::DiskStore d, std::vector<bodies::Wall> walls,
                             contacts::LawTable laws, int max_sweeps) {
  solver::StepSettings s;
  s.dt = kDt;
  s.alert_distance = 0.05;
  solver::NlgsSettings ns;
  ns.criterion = solver::Criterion::residual;
  ns.tolerance = 1e-12;
  ns.max_sweeps = max_sweeps;
  return solver::Simulation(std::move(d), std::move(walls), std::move(laws),
                            geometry::PeriodicBox(), s, ns);
}

/// n disks of radius kR in a row along x, gap0 apart, mu_s 0.3.
solver::Simulation row_of_disks(int n, Real gap0, Real rolling_friction, int max_sweeps) {
  bodies::DiskStore d;
  for (int k = 0; k < n; ++k) d.add(k, Vec2(k * (2 * kR + gap0), 0), kR, kRho, 0);
  contacts::LawTable laws(1);
  contacts::PairLaw p;
  p.friction = 0.3;
  p.rolling_friction = rolling_friction;
  laws.set(0, 0, p);
  return tight_sim(std::move(d), {}, std::move(laws), max_sweeps);
}

solver::Simulation pair_sim(Real gap0) {
  return row_of_disks(2, gap0, 0.1, 10000);
}

Real gap_of(const solver::Simulation& sim) {
  const auto& x = sim.disks().position();
  return (x[1] - x[0]).norm() - 2 * kR;
}

/// The normal impulse of the one contact of the pair (N s/m): < 0 is a tension.
Real normal_impulse(const solver::Simulation& sim) {
  const auto& c = sim.contacts();
  EXPECT_EQ(c.size(), 1u);
  if (c.size() != 1) return 0;
  // Reported along the line of centres from j to i (disk 0 is i: the lower global id).
  return c.solve()[0].rn;
}

}  // namespace

TEST(MembraneLink, RopeLetsTheGapGrowFreelyThenHoldsItAtItsLengthWithTheAppliedForce) {
  const Real gap0 = 0.01, stretch = 0.1, F = 2e4;
  const Real length = gap0 + stretch * 2 * kR;
  solver::Simulation sim = pair_sim(gap0);
  ASSERT_EQ(sim.add_links({{0, 1}}, 0.02, stretch), 1);
  const Real m = sim.disks().mass()[0];
  sim.disks().external_force()[0] = Vec2(-F, 0);
  sim.disks().external_force()[1] = Vec2(F, 0);
  // Free separation: each disk at F/m, so gap(t) = gap0 + (F/m) t^2 up to L.
  const Real t_taut = std::sqrt((length - gap0) * m / F);
  int step = 0;
  for (; (step + 1) * kDt < t_taut - 2 * kDt; ++step) {
    sim.step();
    const Real t = (step + 1) * kDt;
    EXPECT_NEAR(gap_of(sim), gap0 + F / m * t * t, 1e-12) << "step " << step;
    EXPECT_NEAR(sim.disks().velocity()[1].x(), F / m * t, 1e-12);
  }
  // Taut: the gap stops within one step's travel of L, the disks move together, the rope
  // pulls with F.
  const Real travel = 0.5 * kDt * 2 * F / m * (t_taut + kDt);
  Real gap_before = 0;
  for (int k = 0; k < 200; ++k, ++step) {
    sim.step();
    ASSERT_TRUE(sim.last_report().solve.converged);
    EXPECT_LE(gap_of(sim), length + travel) << "step " << step;
    if (k == 100) gap_before = gap_of(sim);
  }
  EXPECT_GE(gap_of(sim), length - 1e-12);
  EXPECT_NEAR(gap_of(sim), gap_before, 1e-12);  // held, no rebound
  EXPECT_NEAR(sim.disks().velocity()[1].x() - sim.disks().velocity()[0].x(), 0, 1e-12);
  EXPECT_NEAR(normal_impulse(sim) / kDt, -F, 1e-6 * F);
  EXPECT_NEAR(sim.contact_force(0).x(), F, 1e-6 * F);  // on disk 0, towards disk 1
  EXPECT_EQ(sim.contacts().info()[0].bond, contacts::BondState::link);
}

TEST(MembraneLink, SlackLinkLetsTheDisksApproachAndTouchLikeAnyContact) {
  const Real gap0 = 0.02, F = 2e4;
  solver::Simulation sim = pair_sim(gap0);
  ASSERT_EQ(sim.add_links({{0, 1}}, 0.05, 0.1), 1);
  const Real m = sim.disks().mass()[0];
  sim.disks().external_force()[0] = Vec2(F, 0);
  sim.disks().external_force()[1] = Vec2(-F, 0);
  const Real t_touch = std::sqrt(gap0 * m / F);
  int step = 0;
  for (; (step + 1) * kDt < t_touch - 2 * kDt; ++step) {
    sim.step();
    const Real t = (step + 1) * kDt;
    EXPECT_NEAR(gap_of(sim), gap0 - F / m * t * t, 1e-12) << "step " << step;
    EXPECT_GE(normal_impulse(sim), 0.0);
  }
  const Real travel = 0.5 * kDt * 2 * F / m * (t_touch + kDt);
  Real gap_before = 0;
  for (int k = 0; k < 200; ++k, ++step) {
    sim.step();
    ASSERT_TRUE(sim.last_report().solve.converged);
    EXPECT_GE(gap_of(sim), -travel) << "step " << step;
    if (k == 100) gap_before = gap_of(sim);
  }
  EXPECT_LE(gap_of(sim), 1e-12);
  EXPECT_NEAR(gap_of(sim), gap_before, 1e-12);
  EXPECT_NEAR(normal_impulse(sim) / kDt, F, 1e-6 * F);
  EXPECT_NEAR(sim.contact_force(0).x(), -F, 1e-6 * F);  // on disk 0, pushed back
}

TEST(MembraneLink, SqueezedChainShortensToAColumnInContactWithoutAnyLinkPulling) {
  // Five disks in a row 0.01 m apart, each link at its length (stretch 0), squeezed by
  // opposite forces F on the two end disks: the gaps close freely, the chain ends as a column
  // of touching disks (span 8 r, less the closing overshoots) and every contact pushes with F.
  // A link that held its gap would keep the span at 8 r + 0.04 m.
  const int n = 5;
  const Real gap0 = 0.01;
  solver::Simulation sim = row_of_disks(n, gap0, 0.0, 100000);
  std::vector<std::pair<GlobalId, GlobalId>> pairs;
  for (int k = 0; k + 1 < n; ++k) pairs.emplace_back(k, k + 1);
  ASSERT_EQ(sim.add_links(pairs, 0.02, 0.0), n - 1);
  const Real F = 2e4;
  sim.disks().external_force()[0] = Vec2(F, 0);
  sim.disks().external_force()[n - 1] = Vec2(-F, 0);
  Real least_rn = 0;
  for (int k = 0; k < 2000; ++k) {
    sim.step();
    ASSERT_TRUE(sim.last_report().solve.converged) << "step " << k;
    for (std::size_t c = 0; c < sim.contacts().size(); ++c) {
      ASSERT_EQ(sim.contacts().info()[c].bond, contacts::BondState::link);
      least_rn = std::min(least_rn, sim.contacts().solve()[c].rn);
    }
  }
  const auto& x = sim.disks().position();
  const Real span = x[n - 1].x() - x[0].x();
  EXPECT_LE(span, (n - 1) * 2 * kR + 1e-12);
  EXPECT_GE(span, (n - 1) * 2 * kR - (n - 1) * 0.5 * kDt * 1.0);  // approach speeds < 1 m/s
  for (std::size_t c = 0; c < sim.contacts().size(); ++c)
    EXPECT_NEAR(sim.contacts().solve()[c].rn / kDt, F, 1e-6 * F) << "contact " << c;
  EXPECT_GE(least_rn, 0.0);  // no link ever pulled
}

namespace {

/// Two touching disks of radius kR resting on a frictionless floor (y = 0), mu_s 0.3 between
/// them, cement of sigma_a 1 MN/m on every contact.
solver::Simulation pair_on_floor() {
  bodies::DiskStore d;
  d.add(0, Vec2(0, kR), kR, kRho, 0);
  d.add(1, Vec2(2 * kR, kR), kR, kRho, 0);
  contacts::LawTable laws(2);
  contacts::PairLaw grains;
  grains.friction = 0.3;
  grains.bond_strength = 1e6;
  laws.set(0, 0, grains);
  laws.set(0, 1, contacts::PairLaw{});  // disk-floor: frictionless, no cement
  using bodies::AxisDrive;
  using bodies::Wall;
  std::vector<Wall> w;
  w.emplace_back("floor", Wall::Shape::line, std::vector<Vec2>{Vec2::Zero()}, Vec2(0, 1), 1,
                 AxisDrive{}, AxisDrive{}, 0.0);
  return tight_sim(std::move(d), std::move(w), std::move(laws), 10000);
}

}  // namespace

TEST(MembraneAnchor, AnchoredDiskSlidesAlongItsWallButCannotLeaveItAndIsNotCemented) {
  // A membrane chain's end anchored to its wall (the biaxial test's default): disk 0's contact
  // with the floor becomes a link of length 0. Pulled up by F and sideways by G, the disk stays
  // on the floor (lifted by at most one step's travel, the theta scheme's overshoot at a link
  // going taut, then held there), the anchor pulls with exactly F, and it slides freely along
  // the floor: x(t) = G t^2 / (2 m) exactly. Disk 1, free, lifts off at F / m.
  solver::Simulation sim = pair_on_floor();
  ASSERT_EQ(sim.anchor_to_walls({{0, 0}}), 1);
  // Cement on every contact but those of the excluded disk 0: only disk 1's contacts... and
  // disk 1 touches only disk 0 and the (uncemented) floor: no bond at all.
  EXPECT_EQ(sim.create_bonds({0}), 0);
  const Real F = 3e4, G = 1e4;
  const Real m = sim.disks().mass()[0];
  sim.disks().external_force()[0] = Vec2(-G, F);
  sim.disks().external_force()[1] = Vec2(0, F);
  const Real travel = F / m * kDt * kDt;
  Real held = 0;
  for (int step = 1; step <= 100; ++step) {
    sim.step();
    ASSERT_TRUE(sim.last_report().solve.converged) << "step " << step;
    const Real t = step * kDt;
    const Real lift = sim.disks().position()[0].y() - kR;
    EXPECT_GE(lift, -1e-12) << "step " << step;
    EXPECT_LE(lift, travel) << "step " << step;
    if (step > 3) {
      EXPECT_NEAR(lift, held, 1e-12) << "step " << step;
    }
    if (step == 3) held = lift;
    EXPECT_NEAR(sim.disks().position()[0].x(), -0.5 * G / m * t * t, 1e-12) << "step " << step;
    EXPECT_NEAR(sim.disks().position()[1].y(), kR + 0.5 * F / m * t * t, 1e-12) << "step " << step;
  }
  bool found = false;
  for (std::size_t k = 0; k < sim.contacts().size(); ++k) {
    const auto& c = sim.contacts().info()[k];
    EXPECT_NE(c.bond, contacts::BondState::intact) << "contact " << k;
    if (c.wall != 0 || c.key.a != 0) continue;
    found = true;
    EXPECT_EQ(c.bond, contacts::BondState::link);
    EXPECT_NEAR(sim.contact_force(k).y(), -F, 1e-6 * F);  // on the disk, towards the floor
  }
  EXPECT_TRUE(found) << "the anchor is gone";

  // Without the exclusion the same pair is cemented (one disk-disk bond), so the exclusion is
  // what keeps an anchored end free of the sample's cement.
  solver::Simulation plain = pair_on_floor();
  EXPECT_EQ(plain.create_bonds(), 1);
}
