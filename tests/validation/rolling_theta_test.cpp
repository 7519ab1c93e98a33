// Validation: a disk rolling on a floor against rolling friction, and the theta-scheme on a
// free body.
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "talus/core/error.hpp"
#include "talus/solver/simulation.hpp"

namespace {

using namespace talus;

// Disk on the floor y = 0 (n = ey, t = perp_cw(n) = ex, u_t = v_x + r w), moving right at
// v0 with w0 = -v0 / r (no slip). With rolling friction the rolling velocity w < 0 gives
// S = +S_max, s = S/dt = mu_r r m g (l = r on a wall). Rolling without slip (needs
// mu_s >= 2 mu_r / 3): m a = f, I dw/dt = r f + s, a + r dw/dt = 0, I = m r^2 / 2
//   => a = -(2/3) mu_r g, f = -(2/3) mu_r m g.
// Stopping time t_s = 3 v0 / (2 mu_r g), distance d_s = 3 v0^2 / (4 mu_r g); then at rest
// (f = s = 0 is admissible). Here mu_r = 0.15, g = 10, v0 = 1: a = -1 m/s^2, t_s = 1 s,
// d_s = 0.5 m, a whole number of steps of 1e-3 s.
TEST(Rolling, RollingFrictionStopsDiskAtExactDistance) {
  constexpr Real kG = 10, kR = 0.5, kV0 = 1, kMuR = 0.15, kDt = 1e-3;
  bodies::DiskStore d;
  d.add(0, Vec2(0, kR), kR, 2000, 0, 0, Vec2(kV0, 0), -kV0 / kR);
  std::vector<bodies::Wall> w;
  w.emplace_back("floor", bodies::Wall::Shape::line, std::vector<Vec2>{Vec2::Zero()}, Vec2(0, 1), 1,
                 bodies::AxisDrive{}, bodies::AxisDrive{}, 0.0);
  contacts::LawTable laws(2);
  contacts::PairLaw p;
  p.friction = 0.5;
  p.rolling_friction = kMuR;
  laws.set(0, 0, p);
  laws.set(0, 1, p);
  laws.set(1, 1, p);
  solver::StepSettings s;
  s.dt = kDt;
  s.alert_distance = 0.02;
  s.gravity = Vec2(0, -kG);
  solver::NlgsSettings ns;
  ns.criterion = solver::Criterion::residual;
  ns.tolerance = 1e-12;
  solver::Simulation sim(std::move(d), std::move(w), std::move(laws), geometry::PeriodicBox(), s,
                         ns);
  const Real a = (2.0 / 3.0) * kMuR * kG;               // deceleration, 1 m/s^2
  const Real t_stop = 3 * kV0 / (2 * kMuR * kG);        // 1 s
  const Real d_stop = 3 * kV0 * kV0 / (4 * kMuR * kG);  // 0.5 m
  int stop_step = -1;
  for (int k = 1; k <= 1500; ++k) {
    sim.step();
    const Real v = sim.disks().velocity()[0].x(), om = sim.disks().omega()[0];
    if (k == 500) {
      // Mid-way: exact linear decrease (round-off over 500 exact steps: 1e-12).
      EXPECT_NEAR(v, kV0 - a * k * kDt, 1e-12);
      EXPECT_NEAR(v + kR * om, 0.0, 1e-12);  // no slip
      EXPECT_NEAR(sim.contact_force(0).x(), -a * sim.disks().mass()[0], 1e-9);
    }
    if (stop_step < 0 && std::abs(v) < 1e-12 && std::abs(om) < 1e-12) stop_step = k;
  }
  // It stops at t_s, to within one step (the last step takes the remainder of v0).
  ASSERT_GT(stop_step, 0);
  EXPECT_NEAR(stop_step * kDt, t_stop, 1.0001 * kDt);
  // Distance: trapezoidal positions are exact for a piecewise linear velocity; the last,
  // partial step is off by at most a dt^2 / 2 = 5e-7 m.
  EXPECT_NEAR(sim.disks().position()[0].x(), d_stop, a * kDt * kDt);
  // Rotation: the angle turned equals -distance / r (no slip).
  EXPECT_NEAR(sim.disks().angle()[0], -sim.disks().position()[0].x() / kR, 1e-9);
  // At rest for the remaining 500 steps.
  EXPECT_NEAR(sim.disks().velocity()[0].norm(), 0.0, 1e-12);
  EXPECT_NEAR(sim.disks().omega()[0], 0.0, 1e-12);
  EXPECT_NEAR(sim.disks().position()[0].y(), kR, 1e-12);
}

// Free fall, no contacts: v_k = v0 + g t_k exactly, and with
// x+ = x- + dt ((1 - theta) v- + theta v+):
//   x_k = x0 + v0 t + g t^2 / 2 + (theta - 1/2) g dt t,   t = k dt
// (theta = 0.5: the exact trajectory; theta = 1: implicit Euler, x0 + v0 t + g dt^2 k(k+1)/2).
// Tolerance 1e-12 relative to the displacement scale (round-off of 1000 additions).
void expect_free_fall(Real theta) {
  constexpr Real kDt = 1e-3;
  constexpr int kSteps = 1000;
  const Vec2 g(0.7, -9.81), x0(1, 2), v0(3, 4);
  const Real w0 = 2.5;
  bodies::DiskStore d;
  d.add(0, x0, 0.1, 2600, 0, 0.3, v0, w0);
  contacts::LawTable laws(1);
  laws.set(0, 0, contacts::PairLaw{});
  solver::StepSettings s;
  s.dt = kDt;
  s.theta = theta;
  s.alert_distance = 0.01;
  s.gravity = g;
  solver::Simulation sim(std::move(d), {}, std::move(laws), geometry::PeriodicBox(), s,
                         solver::NlgsSettings{});
  for (int k = 0; k < kSteps; ++k) {
    const auto& rep = sim.step();
    ASSERT_EQ(rep.n_contacts, 0);
  }
  const Real t = kSteps * kDt;
  const Vec2 x = x0 + v0 * t + 0.5 * g * t * t + (theta - 0.5) * g * kDt * t;
  const Vec2 v = v0 + g * t;
  const Real scale = 1e-12 * (v0.norm() * t + g.norm() * t * t + 1);
  EXPECT_NEAR(sim.disks().position()[0].x(), x.x(), scale);
  EXPECT_NEAR(sim.disks().position()[0].y(), x.y(), scale);
  EXPECT_NEAR(sim.disks().velocity()[0].x(), v.x(), 1e-12 * g.norm());
  EXPECT_NEAR(sim.disks().velocity()[0].y(), v.y(), 1e-12 * g.norm());
  EXPECT_NEAR(sim.disks().angle()[0], 0.3 + w0 * t, 1e-12);
  EXPECT_NEAR(sim.disks().omega()[0], w0, 1e-15);
  EXPECT_NEAR(sim.time(), t, 1e-12);
  // For theta != 1/2 the offset (theta - 1/2) g dt t (4.9e-3 m at theta = 1) is far above the
  // tolerance: the test tells the schemes apart.
  if (theta != 0.5) {
    const Vec2 parabola = x0 + v0 * t + 0.5 * g * t * t;
    EXPECT_GT((sim.disks().position()[0] - parabola).norm(), 1e6 * scale);
  }
}

TEST(ThetaScheme, FreeFallExactForThetaHalf) {
  expect_free_fall(0.5);
}
TEST(ThetaScheme, FreeFallDiscreteFormulaThetaOne) {
  expect_free_fall(1.0);
}
TEST(ThetaScheme, FreeFallDiscreteFormulaThetaThreeQuarters) {
  expect_free_fall(0.75);
}

// Invalid settings are clear errors, not silent runs.
TEST(ThetaScheme, InvalidSettingsAreRejected) {
  auto make = [](Real theta, Real dt, Real alert) {
    bodies::DiskStore d;
    d.add(0, Vec2::Zero(), 0.1, 2600, 0);
    contacts::LawTable laws(1);
    laws.set(0, 0, contacts::PairLaw{});
    solver::StepSettings s;
    s.theta = theta;
    s.dt = dt;
    s.alert_distance = alert;
    solver::Simulation sim(std::move(d), {}, std::move(laws), geometry::PeriodicBox(), s,
                           solver::NlgsSettings{});
  };
  EXPECT_THROW(make(0.3, 1e-3, 0.01), RuntimeError);
  EXPECT_THROW(make(1.2, 1e-3, 0.01), RuntimeError);
  EXPECT_THROW(make(0.5, 0.0, 0.01), RuntimeError);
  EXPECT_THROW(make(0.5, 1e-3, 0.0), RuntimeError);
  EXPECT_NO_THROW(make(0.5, 1e-3, 0.01));
}

}  // namespace
