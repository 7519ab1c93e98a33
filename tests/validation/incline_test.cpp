// Validation: a disk on an inclined line wall, against the exact rigid-body answers.
//
// Frame and signs (talus): the line passes through the origin with unit normal
// n = (-sin a, cos a) (towards the disk), so the tangent t = perp_cw(n) = (cos a, sin a)
// points uphill. Gravity is (0, -g). For the disk (body i) on the wall (body j):
//   u_t = v.t + r w,   rolling velocity = w,   torque of T on the disk = +r T, S on the disk = +S.
// Per unit time (f = T/dt, s = S/dt), N = m g cos a:
//   m a_t = -m g sin a + f,   I dw/dt = r f + s,   |f| <= mu_s N,   |s| <= mu_r r N  (l = r).
// Exact regimes (I = m r^2 / 2):
//   static            : f = m g sin a, s = -r f  =>  needs tan a <= mu_s AND tan a <= mu_r
//   slide, no rolling : a_t = -g (sin a - mu_s cos a), w = 0      (tan a > mu_s, mu_r >= mu_s)
//   roll without slip : a_t = -(2/3) g (sin a - mu_r cos a), dw/dt = -a_t / r
//                       (tan a > mu_r, needs tan a <= 3 mu_s - 2 mu_r; mu_r = 0 gives 2/3 g sin a)
//   slide and roll    : a_t = -g (sin a - mu_s cos a), dw/dt = 2 g cos a (mu_s - mu_r) / r
//                       (tan a > 3 mu_s - 2 mu_r and mu_s > mu_r)
// The theta-scheme integrates a constant acceleration exactly in velocity, and the one-contact
// problem is solved exactly, so velocities after K steps equal K dt times these accelerations
// up to round-off.
#include <gtest/gtest.h>

#include <cmath>
#include <memory>

#include "talus/solver/simulation.hpp"

namespace {

using namespace talus;

constexpr Real kG = 9.81;
constexpr Real kR = 0.5;
constexpr Real kDt = 1e-3;

struct InclineRun {
  Real a_t = 0;        // mean tangential acceleration over the run (m/s^2), t uphill
  Real omega_dot = 0;  // mean angular acceleration (rad/s^2)
  Real v_n = 0;        // normal velocity at the end (m/s)
  Real displacement = 0;
  Vec2 force = Vec2::Zero();  // contact force on the disk at the last step (N/m)
  Real mass = 0;
  int contacts = 0;
};

InclineRun run_incline(Real alpha, Real mu_s, Real mu_r, int steps, bool segment = false) {
  const Vec2 n(-std::sin(alpha), std::cos(alpha));
  const Vec2 t = perp_cw(n);
  bodies::DiskStore d;
  const Vec2 x0 = kR * n;  // touching the line through the origin, at rest
  d.add(0, x0, kR, 2000.0, 0);
  std::vector<bodies::Wall> w;
  if (segment) {
    // A long segment along the slope: same contact as the line while the disk is over it.
    w.emplace_back("incline", bodies::Wall::Shape::segment, std::vector<Vec2>{-50.0 * t, 50.0 * t},
                   Vec2::Zero(), 1, bodies::AxisDrive{}, bodies::AxisDrive{}, 0.0);
  } else {
    w.emplace_back("incline", bodies::Wall::Shape::line, std::vector<Vec2>{Vec2::Zero()}, n, 1,
                   bodies::AxisDrive{}, bodies::AxisDrive{}, 0.0);
  }
  contacts::LawTable laws(2);
  contacts::PairLaw p;
  p.friction = mu_s;
  p.rolling_friction = mu_r;
  laws.set(0, 0, p);
  laws.set(0, 1, p);
  laws.set(1, 1, p);
  solver::StepSettings s;
  s.dt = kDt;
  s.alert_distance = 0.05 * kR;
  s.gravity = Vec2(0, -kG);
  solver::NlgsSettings ns;
  ns.criterion = solver::Criterion::residual;
  ns.tolerance = 1e-12;
  solver::Simulation sim(std::move(d), std::move(w), std::move(laws), geometry::PeriodicBox(), s,
                         ns);
  for (int k = 0; k < steps; ++k) sim.step();
  InclineRun r;
  const Real time = steps * kDt;
  r.a_t = sim.disks().velocity()[0].dot(t) / time;
  r.omega_dot = sim.disks().omega()[0] / time;
  r.v_n = sim.disks().velocity()[0].dot(n);
  r.displacement = (sim.disks().position()[0] - x0).norm();
  r.mass = sim.disks().mass()[0];
  r.contacts = static_cast<int>(sim.contacts().size());
  if (r.contacts > 0) r.force = sim.contact_force(0);
  return r;
}

// (a) Below both thresholds: tan a = 0.3 < mu_s = 0.5 and < mu_r = 0.4: no motion at all, and
// the contact force balances the weight exactly: f = (0, m g).
// Tolerances: velocities are sums of 500 round-off-sized residuals (< 1e-12 m/s); the force
// is exact to relative 1e-10 (converged to residual 1e-12).
TEST(Incline, StaticBelowSlidingAndRollingThresholds) {
  const Real alpha = std::atan(0.3);
  const InclineRun r = run_incline(alpha, 0.5, 0.4, 500);
  ASSERT_EQ(r.contacts, 1);
  EXPECT_NEAR(r.a_t, 0.0, 1e-10);
  EXPECT_NEAR(r.omega_dot, 0.0, 1e-10);
  EXPECT_LT(r.displacement, 1e-12);
  EXPECT_NEAR(r.force.x(), 0.0, 1e-10 * r.mass * kG);
  EXPECT_NEAR(r.force.y(), r.mass * kG, 1e-10 * r.mass * kG);
}

// Same on a long segment wall instead of a line (same exact answer).
TEST(Incline, StaticOnSegmentWall) {
  const Real alpha = std::atan(0.3);
  const InclineRun r = run_incline(alpha, 0.5, 0.4, 500, /*segment=*/true);
  ASSERT_EQ(r.contacts, 1);
  EXPECT_LT(r.displacement, 1e-12);
  EXPECT_NEAR(r.force.y(), r.mass * kG, 1e-10 * r.mass * kG);
}

// (a') tan a below mu_s but above mu_r: the static condition tan a <= mu_r fails, so the disk
// must roll (without slip since tan a = 0.3 <= 3 mu_s - 2 mu_r = 1.3).
TEST(Incline, RollsWhenOnlySlidingIsBlocked) {
  const Real alpha = std::atan(0.3), mu_r = 0.2;
  const InclineRun r = run_incline(alpha, 0.5, mu_r, 500);
  const Real a = -(2.0 / 3.0) * kG * (std::sin(alpha) - mu_r * std::cos(alpha));
  // Relative 1e-9: round-off over 500 exact steps.
  EXPECT_NEAR(r.a_t, a, 1e-9 * kG);
  EXPECT_NEAR(r.omega_dot, -a / kR, 1e-9 * kG / kR);
}

// (b) Rolling blocked (mu_r = 5 > mu_s): onset of sliding at tan a = mu_s. Just below (0.1 %)
// the disk stays; just above it slides without rotating at a = g (sin a - mu_s cos a)
// (about 4e-3 m/s^2 here, so the 1e-9 g tolerance resolves it to better than 1e-5 relative).
TEST(Incline, SlidingOnsetWithRollingBlocked) {
  const Real mu_s = 0.4, mu_r = 5.0;
  {
    const Real alpha = std::atan(mu_s * (1 - 1e-3));
    const InclineRun r = run_incline(alpha, mu_s, mu_r, 1000);
    EXPECT_NEAR(r.a_t, 0.0, 1e-10);
    EXPECT_NEAR(r.omega_dot, 0.0, 1e-10);
    EXPECT_LT(r.displacement, 1e-12);
  }
  {
    const Real alpha = std::atan(mu_s * (1 + 1e-3));
    const InclineRun r = run_incline(alpha, mu_s, mu_r, 1000);
    const Real a = -kG * (std::sin(alpha) - mu_s * std::cos(alpha));
    ASSERT_LT(a, -1e-3);
    EXPECT_NEAR(r.a_t, a, 1e-9 * kG);
    EXPECT_NEAR(r.omega_dot, 0.0, 1e-9);
    EXPECT_NEAR(r.v_n, 0.0, 1e-12);  // stays on the plane
  }
}

// (b') Well beyond the onset: tan a = 1, mu_s = 0.3, rolling blocked (mu_r = 2).
TEST(Incline, SlidingAccelerationWithRollingBlocked) {
  const Real alpha = kPi / 4, mu_s = 0.3;
  const InclineRun r = run_incline(alpha, mu_s, 2.0, 500);
  const Real a = -kG * (std::sin(alpha) - mu_s * std::cos(alpha));
  EXPECT_NEAR(r.a_t, a, 1e-9 * kG);
  EXPECT_NEAR(r.omega_dot, 0.0, 1e-9);
  // Normal force m g cos a: the normal component of the contact force.
  const Vec2 n(-std::sin(alpha), std::cos(alpha));
  EXPECT_NEAR(r.force.dot(n), r.mass * kG * std::cos(alpha), 1e-9 * r.mass * kG);
  EXPECT_NEAR(r.force.dot(perp_cw(n)), mu_s * r.mass * kG * std::cos(alpha), 1e-9 * r.mass * kG);
}

// (c) No rolling friction, mu_s >= tan a / 3: rolling without slipping at (2/3) g sin a.
TEST(Incline, RollingWithoutSlipNoRollingFriction) {
  const Real alpha = std::atan(0.6), mu_s = 0.25;  // tan a / 3 = 0.2 <= 0.25
  const InclineRun r = run_incline(alpha, mu_s, 0.0, 500);
  const Real a = -(2.0 / 3.0) * kG * std::sin(alpha);
  EXPECT_NEAR(r.a_t, a, 1e-9 * kG);
  EXPECT_NEAR(r.omega_dot, -a / kR, 1e-9 * kG / kR);
  // Friction force m g sin a / 3 (uphill), below mu_s N.
  const Vec2 n(-std::sin(alpha), std::cos(alpha));
  EXPECT_NEAR(r.force.dot(perp_cw(n)), r.mass * kG * std::sin(alpha) / 3, 1e-9 * r.mass * kG);
}

// (c') No rolling friction, mu_s < tan a / 3: slides and rolls, a = g (sin a - mu_s cos a),
// dw/dt = 2 mu_s g cos a / r.
TEST(Incline, SlidingAndRollingNoRollingFriction) {
  const Real alpha = std::atan(0.6), mu_s = 0.1;  // tan a / 3 = 0.2 > 0.1
  const InclineRun r = run_incline(alpha, mu_s, 0.0, 500);
  EXPECT_NEAR(r.a_t, -kG * (std::sin(alpha) - mu_s * std::cos(alpha)), 1e-9 * kG);
  EXPECT_NEAR(r.omega_dot, 2 * mu_s * kG * std::cos(alpha) / kR, 1e-9 * kG / kR);
}

// (d) Rolling friction, mu_s large: the disk stays while tan a <= mu_r (threshold exactly
// mu_r because l = r for a disk on a wall: the rolling moment needed is r m g sin a and the
// available one mu_r r m g cos a). Beyond, it rolls without slip at
// a = (2/3) g (sin a - mu_r cos a).
TEST(Incline, RollingOnsetWithRollingFriction) {
  const Real mu_s = 1.0, mu_r = 0.15;
  {
    const InclineRun r = run_incline(std::atan(mu_r * (1 - 1e-3)), mu_s, mu_r, 1000);
    EXPECT_NEAR(r.a_t, 0.0, 1e-10);
    EXPECT_NEAR(r.omega_dot, 0.0, 1e-10);
    EXPECT_LT(r.displacement, 1e-12);
  }
  {
    const Real alpha = std::atan(mu_r * (1 + 1e-3));
    const InclineRun r = run_incline(alpha, mu_s, mu_r, 1000);
    const Real a = -(2.0 / 3.0) * kG * (std::sin(alpha) - mu_r * std::cos(alpha));
    ASSERT_LT(a, -5e-4);
    EXPECT_NEAR(r.a_t, a, 1e-9 * kG);
    EXPECT_NEAR(r.omega_dot, -a / kR, 1e-9 * kG / kR);
  }
  {
    const Real alpha = std::atan(0.5);  // well beyond, still <= 3 mu_s - 2 mu_r = 2.7
    const InclineRun r = run_incline(alpha, mu_s, mu_r, 500);
    const Real a = -(2.0 / 3.0) * kG * (std::sin(alpha) - mu_r * std::cos(alpha));
    EXPECT_NEAR(r.a_t, a, 1e-9 * kG);
    EXPECT_NEAR(r.omega_dot, -a / kR, 1e-9 * kG / kR);
  }
}

// (d') Rolling friction with tan a > 3 mu_s - 2 mu_r (and > mu_s > mu_r): slides and rolls,
// f = mu_s N, s = -mu_r r N: a = -g (sin a - mu_s cos a), dw/dt = 2 g cos a (mu_s - mu_r) / r.
TEST(Incline, SlidingAndRollingWithRollingFriction) {
  const Real mu_s = 0.3, mu_r = 0.1, alpha = std::atan(1.0);  // 3 mu_s - 2 mu_r = 0.7 < 1
  const InclineRun r = run_incline(alpha, mu_s, mu_r, 500);
  EXPECT_NEAR(r.a_t, -kG * (std::sin(alpha) - mu_s * std::cos(alpha)), 1e-9 * kG);
  EXPECT_NEAR(r.omega_dot, 2 * kG * std::cos(alpha) * (mu_s - mu_r) / kR, 1e-9 * kG / kR);
}

}  // namespace
