// Validation: the force window of the contact snapshots (output.contacts_average, issue 14
// part 5). A contact's window sums must be the impulses of the window's steps, so that the
// mean force over the window is exact mechanics: for a disk dropped onto a floor, the floor's
// normal impulse summed over any window equals the disk's momentum change plus its weight times
// the window's duration (the theta scheme's momentum balance holds step by step), whether the
// contact was in the list when the window started or entered it later, and the mean force of a
// window at rest is the weight.
#include <gtest/gtest.h>

#include <cmath>
#include <memory>
#include <vector>

#include "talus/solver/simulation.hpp"

namespace {

using namespace talus;

constexpr Real kG = 9.81;

struct Drop {
  std::unique_ptr<solver::Simulation> sim;
  Real mass;
};

// A disk of radius 0.5 `gap` above a frictional floor, moving sideways at `vx` (it slides,
// then rolls), gravity, restitution 0.
Drop drop(Real gap, Real vx = 0.4) {
  bodies::DiskStore d;
  d.add(0, Vec2(0.3, 0.5 + gap), 0.5, 2600, 0, 0, Vec2(vx, 0));
  std::vector<bodies::Wall> w;
  w.emplace_back("floor", bodies::Wall::Shape::line, std::vector<Vec2>{Vec2::Zero()}, Vec2(0, 1), 0,
                 bodies::AxisDrive{}, bodies::AxisDrive{}, 0.0);
  contacts::PairLaw p;
  p.friction = 0.3;
  p.rolling_friction = 0.1;
  contacts::LawTable laws(1);
  laws.set(0, 0, p);
  solver::StepSettings s;
  s.dt = 1e-3;
  s.alert_distance = 0.01;
  s.gravity = Vec2(0, -kG);
  solver::NlgsSettings ns;
  ns.criterion = solver::Criterion::residual;
  ns.tolerance = 1e-12;
  auto sim = std::make_unique<solver::Simulation>(std::move(d), std::move(w), std::move(laws),
                                                  geometry::PeriodicBox(), s, ns);
  const Real m = sim->disks().mass()[0];
  return Drop{std::move(sim), m};
}

// Runs `steps` steps from a fresh window; checks the window sums against the per-step
// impulses (same additions in the same order: equal) and against the momentum balance.
void check_window(solver::Simulation& sim, Real mass, int steps) {
  const Real dt = sim.step_settings().dt;
  sim.start_force_window();
  EXPECT_EQ(sim.force_window_steps(), 0);
  for (const auto& c : sim.contacts().info()) EXPECT_EQ(c.window_rn, 0.0);
  const Vec2 v0 = sim.disks().velocity()[0];
  Real sum_n = 0, sum_t = 0, sum_s = 0;
  for (int k = 0; k < steps; ++k) {
    sim.step();
    ASSERT_LE(sim.contacts().size(), 1u);
    if (sim.contacts().size() == 1) {
      sum_n += sim.contacts().solve()[0].rn;
      sum_t += sim.contacts().solve()[0].rt;
      sum_s += sim.contacts().solve()[0].rs;
    }
  }
  EXPECT_EQ(sim.force_window_steps(), steps);
  ASSERT_EQ(sim.contacts().size(), 1u);
  const auto& c = sim.contacts().info()[0];
  EXPECT_EQ(c.window_rn, sum_n);
  EXPECT_EQ(c.window_rt, sum_t);
  EXPECT_EQ(c.window_rs, sum_s);
  // Momentum: m (v_end - v_start) = sum of impulses - m g T (n = +y from the floor to the disk,
  // t = (n_y, -n_x) = +x).
  const Vec2 v1 = sim.disks().velocity()[0];
  const Real span = steps * dt;
  EXPECT_NEAR(c.window_rn, mass * (v1.y() - v0.y()) + mass * kG * span, 1e-10 * mass * kG * span);
  EXPECT_NEAR(c.window_rt, mass * (v1.x() - v0.x()), 1e-10 * mass * kG * span);
}

}  // namespace

TEST(ForceWindow, SumsAreTheWindowsImpulsesAndGiveTheMomentumChangeOfAnImpact) {
  // 2 mm above the floor, inside the alert distance: the contact is in the list from the
  // start; the disk lands after about 20 steps, within the window.
  Drop d = drop(0.002);
  for (int k = 0; k < 5; ++k) d.sim->step();
  ASSERT_EQ(d.sim->contacts().size(), 1u);
  check_window(*d.sim, d.mass, 40);
  EXPECT_LT(d.sim->disks().position()[0].y(), 0.5 + 1e-6);  // it has landed
}

TEST(ForceWindow, ContactEnteringDuringTheWindowStartsFromZero) {
  // 30 mm above the floor, beyond the alert distance (10 mm): no contact when the window
  // starts; it enters the list after about 60 steps and lands after about 78.
  Drop d = drop(0.03);
  d.sim->step();
  ASSERT_EQ(d.sim->contacts().size(), 0u);
  check_window(*d.sim, d.mass, 120);
}

TEST(ForceWindow, MeanForceOfAWindowAtRestIsTheWeight) {
  Drop d = drop(0.0, 0.0);
  for (int k = 0; k < 5; ++k) d.sim->step();
  ASSERT_NEAR(d.sim->disks().velocity()[0].norm(), 0.0, 1e-9);
  d.sim->start_force_window();
  for (int k = 0; k < 10; ++k) d.sim->step();
  const auto& c = d.sim->contacts().info()[0];
  const Real dt = d.sim->step_settings().dt;
  EXPECT_NEAR(c.window_rn / (10 * dt), d.mass * kG, 1e-9 * d.mass * kG);
  EXPECT_NEAR(c.window_rt / (10 * dt), 0.0, 1e-9 * d.mass * kG);
}

TEST(ForceWindow, StepStartsTheRunsWindowsBeforeEachSnapshot) {
  // set_force_windows(4, 10): step() itself starts a window 4 steps before every multiple of
  // 10, so at steps 10, 20, 30 the window is full and holds exactly the last 4 steps'
  // impulses; at the steps between it is not a full snapshot window.
  Drop d = drop(0.0, 0.0);
  solver::Simulation& sim = *d.sim;
  sim.set_force_windows(4, 10);
  std::vector<Real> rn;  // the contact's normal impulse of every step
  for (int k = 1; k <= 30; ++k) {
    sim.step();
    ASSERT_EQ(sim.contacts().size(), 1u);
    rn.push_back(sim.contacts().solve()[0].rn);
    const bool snapshot = k % 10 == 0;
    EXPECT_EQ(sim.force_window_full(), snapshot) << "step " << k;
    if (k % 10 >= 7) {
      EXPECT_EQ(sim.force_window_steps(), k % 10 - 6) << "step " << k;
    }
    if (snapshot) {
      EXPECT_EQ(sim.force_window_steps(), 4);
      const Real sum = rn[k - 4] + rn[k - 3] + rn[k - 2] + rn[k - 1];
      EXPECT_EQ(sim.contacts().info()[0].window_rn, sum) << "step " << k;
    }
  }
}
