// The exact local 3-DOF solve (laws::solve_local) in every regime, each checked against the
// KKT / complementarity conditions of Signorini (with adhesion), Coulomb and rolling friction,
// and against the regime expected; and box_qp_2x2 against a brute-force minimiser.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>

#include "talus/laws/local_solve.hpp"

using talus::Real;
using talus::laws::box_qp_2x2;
using talus::laws::box_qp_2x2_reciprocal;
using talus::laws::LocalImpulse;
using talus::laws::LocalProblem;
using talus::laws::solve_local;

namespace {

/// Local velocities after the impulse: u = u_free + W r.
struct LocalVelocity {
  Real n, t, r;
};
LocalVelocity velocity_after(const LocalProblem& p, const LocalImpulse& r) {
  return {p.un + p.wnn * r.n + p.wnt * r.t, p.ut + p.wnt * r.n + p.wtt * r.t + p.wtr * r.s,
          p.ur + p.wtr * r.t + p.wrr * r.s};
}

/// Friction-type complementarity of one component x with bound b and velocity u: |x| <= b;
/// x = -b when u > 0, x = b when u < 0; u = 0 when |x| < b.
::testing::AssertionResult friction_kkt(const char* what, Real x, Real b, Real u, Real tol) {
  if (std::abs(x) > b + tol)
    return ::testing::AssertionFailure() << what << ": |" << x << "| > bound " << b;
  if (u > tol && std::abs(x + b) > tol)
    return ::testing::AssertionFailure()
           << what << ": u = " << u << " > 0 but x = " << x << " != -" << b;
  if (u < -tol && std::abs(x - b) > tol)
    return ::testing::AssertionFailure()
           << what << ": u = " << u << " < 0 but x = " << x << " != " << b;
  return ::testing::AssertionSuccess();
}

/// All the KKT conditions of the local problem (rolling row included when `rolling`).
::testing::AssertionResult kkt(const LocalProblem& p, const LocalImpulse& r, bool rolling,
                               Real tol = 1e-10) {
  const LocalVelocity u = velocity_after(p, r);
  if (r.n < -p.na - tol) return ::testing::AssertionFailure() << "N = " << r.n << " < -Na";
  if (u.n < -tol) return ::testing::AssertionFailure() << "u_n = " << u.n << " < 0";
  if (std::abs((r.n + p.na) * u.n) > tol)
    return ::testing::AssertionFailure() << "(N + Na) u_n = " << (r.n + p.na) * u.n << " != 0";
  const Real nn = r.n + p.na;
  auto t = friction_kkt("Coulomb", r.t, p.mu * nn, u.t, tol);
  if (!t) return t;
  if (rolling) {
    auto s = friction_kkt("rolling", r.s, p.mu_r_l * nn, u.r, tol);
    if (!s) return s;
  } else if (r.s != 0) {
    return ::testing::AssertionFailure() << "S = " << r.s << " without rolling";
  }
  return ::testing::AssertionSuccess();
}

/// A disk (mass m, radius rad, I = m rad^2 / 2) on a fixed wall: the local Delassus block.
LocalProblem disk_on_wall(Real m = 2.0, Real rad = 0.5) {
  const Real inertia = 0.5 * m * rad * rad;
  LocalProblem p;
  p.wnn = 1 / m;
  p.wtt = 1 / m + rad * rad / inertia;
  p.wtr = rad / inertia;
  p.wrr = 1 / inertia;
  p.mu = 0.4;
  p.mu_r_l = 0.1 * rad;
  return p;
}

}  // namespace

TEST(LocalSolve, OpenContactHasZeroImpulse) {
  LocalProblem p = disk_on_wall();
  p.un = 0.3;  // separating
  p.ut = -1.2;
  p.ur = 4.0;
  for (bool rolling : {false, true}) {
    const LocalImpulse r = solve_local(p, rolling);
    EXPECT_TRUE(kkt(p, r, rolling));
    EXPECT_EQ(r.n, 0.0);
    EXPECT_EQ(r.t, 0.0);
    EXPECT_EQ(r.s, 0.0);
  }
}

TEST(LocalSolve, StickWithoutRolling) {
  LocalProblem p = disk_on_wall();
  p.un = -1.0;  // approaching: N = 1 / wnn = 2
  p.ut = 0.1;   // small: |T| = 0.1 / wtt < mu N
  const LocalImpulse r = solve_local(p, false);
  EXPECT_TRUE(kkt(p, r, false));
  EXPECT_NEAR(r.n, 2.0, 1e-14);
  EXPECT_LT(std::abs(r.t), p.mu * r.n);
  EXPECT_NEAR(velocity_after(p, r).t, 0.0, 1e-14);
  EXPECT_NEAR(r.t, -0.1 / p.wtt, 1e-14);
}

TEST(LocalSolve, StickWithRollingBothRowsZero) {
  LocalProblem p = disk_on_wall();
  p.un = -1.0;
  p.ut = 0.05;
  p.ur = -0.02;
  const LocalImpulse r = solve_local(p, true);
  EXPECT_TRUE(kkt(p, r, true));
  const LocalVelocity u = velocity_after(p, r);
  EXPECT_NEAR(u.t, 0.0, 1e-13);
  EXPECT_NEAR(u.r, 0.0, 1e-13);
  EXPECT_LT(std::abs(r.t), p.mu * r.n);
  EXPECT_LT(std::abs(r.s), p.mu_r_l * r.n);
}

TEST(LocalSolve, SlidePositiveAndNegative) {
  for (Real sign : {1.0, -1.0}) {
    LocalProblem p = disk_on_wall();
    p.un = -1.0;
    p.ut = sign * 5.0;  // large: friction saturates
    const LocalImpulse r = solve_local(p, false);
    EXPECT_TRUE(kkt(p, r, false));
    EXPECT_NEAR(r.n, 2.0, 1e-14);
    EXPECT_NEAR(r.t, -sign * p.mu * r.n, 1e-14) << "sign " << sign;
    // Still sliding in the same direction, slower.
    const Real ut = velocity_after(p, r).t;
    EXPECT_GT(sign * ut, 0.0);
    EXPECT_LT(sign * ut, 5.0);
  }
}

TEST(LocalSolve, RollBothWays) {
  for (Real sign : {1.0, -1.0}) {
    LocalProblem p = disk_on_wall();
    p.un = -1.0;
    // Tangential free velocity that cancels the rolling row's coupling so that T sticks:
    // rolling S alone would give u_t = W_tr S; take u_t free = -W_tr S_max.
    p.ur = sign * 3.0;
    const Real s_max = p.mu_r_l * 2.0;
    p.ut = sign * p.wtr * s_max;
    const LocalImpulse r = solve_local(p, true);
    EXPECT_TRUE(kkt(p, r, true));
    EXPECT_NEAR(r.n, 2.0, 1e-14);
    EXPECT_NEAR(r.s, -sign * s_max, 1e-13) << "sign " << sign;
    EXPECT_LT(std::abs(r.t), p.mu * r.n - 1e-6);  // T not at its bound
    EXPECT_NEAR(velocity_after(p, r).t, 0.0, 1e-13);
    EXPECT_GT(sign * velocity_after(p, r).r, 0.0);
  }
}

TEST(LocalSolve, SlideAndRollTogether) {
  for (Real st : {1.0, -1.0}) {
    for (Real sr : {1.0, -1.0}) {
      LocalProblem p = disk_on_wall();
      p.un = -0.5;
      p.ut = st * 20.0;
      p.ur = sr * 80.0;
      const LocalImpulse r = solve_local(p, true);
      EXPECT_TRUE(kkt(p, r, true));
      EXPECT_NEAR(r.n, 1.0, 1e-14);
      EXPECT_NEAR(r.t, -st * p.mu * r.n, 1e-13);
      EXPECT_NEAR(r.s, -sr * p.mu_r_l * r.n, 1e-13);
    }
  }
}

TEST(LocalSolve, BondedOpenPullsAtMinusNa) {
  LocalProblem p = disk_on_wall();
  p.na = 0.05;
  p.un = 1.0;  // pulled apart faster than the bond can hold: N = -Na
  p.ut = 0.3;
  p.ur = -0.7;
  for (bool rolling : {false, true}) {
    const LocalImpulse r = solve_local(p, rolling);
    EXPECT_TRUE(kkt(p, r, rolling));
    EXPECT_DOUBLE_EQ(r.n, -p.na);
    EXPECT_GT(velocity_after(p, r).n, 0.0);  // still opening
    // mu (N + Na) = 0: no friction, no rolling resistance.
    EXPECT_EQ(r.t, 0.0);
    EXPECT_EQ(r.s, 0.0);
  }
}

TEST(LocalSolve, BondedHoldsWhenAdhesionSuffices) {
  LocalProblem p = disk_on_wall();
  p.na = 0.5;
  p.un = 0.2;  // pulled, but N = -u_n / W_nn = -0.4 > -Na: the bond holds
  const LocalImpulse r = solve_local(p, false);
  EXPECT_TRUE(kkt(p, r, false));
  EXPECT_NEAR(r.n, -0.4, 1e-14);
  EXPECT_NEAR(velocity_after(p, r).n, 0.0, 1e-14);
}

TEST(LocalSolve, BondedStickResistsWithZeroNormal) {
  LocalProblem p = disk_on_wall();
  p.na = 0.5;
  p.un = 0.0;  // N = 0
  p.ut = 0.02;
  p.ur = 0.01;
  for (bool rolling : {false, true}) {
    const LocalImpulse r = solve_local(p, rolling);
    EXPECT_TRUE(kkt(p, r, rolling));
    EXPECT_EQ(r.n, 0.0);
    EXPECT_NE(r.t, 0.0);  // the cement resists sliding although N = 0
    const LocalVelocity u = velocity_after(p, r);
    EXPECT_NEAR(u.t, 0.0, 1e-13);
    if (rolling) {
      EXPECT_NE(r.s, 0.0);
      EXPECT_NEAR(u.r, 0.0, 1e-13);
    }
    // Without the bond the same contact has no friction at all.
    LocalProblem q = p;
    q.na = 0;
    const LocalImpulse r0 = solve_local(q, rolling);
    EXPECT_EQ(r0.t, 0.0);
    EXPECT_EQ(r0.s, 0.0);
  }
}

TEST(LocalSolve, BondedSlidesAtMuNa) {
  LocalProblem p = disk_on_wall();
  p.na = 0.5;
  p.un = 0.0;
  p.ut = -10.0;
  const LocalImpulse r = solve_local(p, false);
  EXPECT_TRUE(kkt(p, r, false));
  EXPECT_NEAR(r.t, p.mu * p.na, 1e-14);
}

TEST(LocalSolve, CoupledCaseConvergesToKktPoint) {
  // A disk on a dynamic wall with unequal axis masses: W_nt != 0. Random problems.
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<Real> u01(0, 1), sym(-1, 1);
  int n_sliding = 0, n_sticking = 0, n_open = 0;
  for (int k = 0; k < 500; ++k) {
    LocalProblem p = disk_on_wall(0.5 + 2 * u01(rng), 0.2 + u01(rng));
    // W_nt bounded so that the 3x3 block stays positive definite and the alternation
    // contracts: |W_nt| < 0.5 sqrt(W_nn W_tt).
    p.wnt = 0.5 * sym(rng) * std::sqrt(p.wnn * p.wtt);
    p.un = 2 * sym(rng) - 0.5;
    p.ut = 3 * sym(rng);
    p.ur = 3 * sym(rng);
    p.mu = 0.1 + 0.5 * u01(rng);
    p.na = u01(rng) < 0.3 ? 0.2 * u01(rng) : 0.0;
    for (bool rolling : {false, true}) {
      const LocalImpulse r = solve_local(p, rolling);
      ASSERT_TRUE(kkt(p, r, rolling, 1e-9)) << "case " << k << " rolling " << rolling;
      const Real bound = p.mu * (r.n + p.na);
      if (r.n + p.na == 0)
        ++n_open;
      else if (std::abs(std::abs(r.t) - bound) < 1e-12)
        ++n_sliding;
      else
        ++n_sticking;
    }
  }
  // The random set visits every regime.
  EXPECT_GT(n_open, 10);
  EXPECT_GT(n_sliding, 10);
  EXPECT_GT(n_sticking, 10);
}

TEST(LocalSolve, CoupledSingleCaseMatchesUncoupledStructure) {
  // With W_nt != 0 the normal impulse depends on T: check against the closed form of the
  // fixed point in a sliding case, N = -(u_n + W_nt T) / W_nn with T = -mu N.
  LocalProblem p = disk_on_wall();
  p.wnt = 0.3;
  p.un = -1.0;
  p.ut = 10.0;  // slides forward: T = -mu N
  const LocalImpulse r = solve_local(p, false);
  EXPECT_TRUE(kkt(p, r, false));
  const Real n_exact = -p.un / (p.wnn - p.wnt * p.mu);
  EXPECT_NEAR(r.n, n_exact, 1e-12);
  EXPECT_NEAR(r.t, -p.mu * n_exact, 1e-12);
}

TEST(LocalSolve, RandomUncoupledProblemsSatisfyKkt) {
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<Real> u01(0, 1), sym(-1, 1);
  for (int k = 0; k < 2000; ++k) {
    // Two disks: W from masses, radii (I = m r^2 / 2).
    const Real mi = 0.1 + u01(rng), mj = 0.1 + u01(rng);
    const Real ri = 0.1 + u01(rng), rj = 0.1 + u01(rng);
    const Real ii = 1 / (0.5 * mi * ri * ri), ij = 1 / (0.5 * mj * rj * rj);
    LocalProblem p;
    p.wnn = 1 / mi + 1 / mj;
    p.wtt = p.wnn + ri * ri * ii + rj * rj * ij;
    p.wtr = ri * ii - rj * ij;
    p.wrr = ii + ij;
    p.un = 2 * sym(rng);
    p.ut = 4 * sym(rng);
    p.ur = 10 * sym(rng);
    p.mu = u01(rng);
    p.mu_r_l = 0.2 * u01(rng) * (ri + rj);
    p.na = u01(rng) < 0.5 ? u01(rng) : 0.0;
    for (bool rolling : {false, true})
      ASSERT_TRUE(kkt(p, solve_local(p, rolling), rolling, 1e-9)) << "case " << k;
  }
}

// ---- box_qp_2x2 ---------------------------------------------------------------------------

namespace {

Real qp_objective(Real a00, Real a01, Real a11, Real b0, Real b1, Real x0, Real x1) {
  return 0.5 * (a00 * x0 * x0 + 2 * a01 * x0 * x1 + a11 * x1 * x1) + b0 * x0 + b1 * x1;
}

/// Projected gradient with step 1 / lambda_max, many iterations (reference minimiser).
void projected_gradient(Real a00, Real a01, Real a11, Real b0, Real b1, Real c0, Real c1, Real& x0,
                        Real& x1) {
  const Real tr = a00 + a11, det = a00 * a11 - a01 * a01;
  const Real lmax = 0.5 * tr + std::sqrt(0.25 * tr * tr - det);
  const Real step = 1 / lmax;
  x0 = 0;
  x1 = 0;
  for (int it = 0; it < 40000; ++it) {
    const Real g0 = a00 * x0 + a01 * x1 + b0, g1 = a01 * x0 + a11 * x1 + b1;
    x0 = std::clamp(x0 - step * g0, -c0, c0);
    x1 = std::clamp(x1 - step * g1, -c1, c1);
  }
}

}  // namespace

TEST(BoxQp2x2, MatchesBruteForceOnRandomSpdProblems) {
  std::mt19937_64 rng(2024);
  std::uniform_real_distribution<Real> u01(0, 1), sym(-1, 1);
  int n_interior = 0, n_one_bound = 0, n_corner = 0;
  for (int k = 0; k < 600; ++k) {
    // A = R diag(l0, l1) R^T with eigenvalues in [0.1, 10] (condition number <= 100).
    const Real th = 3.14159 * u01(rng);
    const Real l0 = 0.1 + 9.9 * u01(rng), l1 = 0.1 + 9.9 * u01(rng);
    const Real c = std::cos(th), s = std::sin(th);
    const Real a00 = l0 * c * c + l1 * s * s, a11 = l0 * s * s + l1 * c * c;
    const Real a01 = (l0 - l1) * c * s;
    const Real b0 = 5 * sym(rng), b1 = 5 * sym(rng);
    Real c0 = 2 * u01(rng), c1 = 2 * u01(rng);
    if (k % 50 == 0) c0 = 0;  // degenerate boxes (open contact)
    if (k % 70 == 0) c1 = 0;
    Real x0, x1, y0, y1;
    box_qp_2x2(a00, a01, a11, b0, b1, c0, c1, x0, x1);
    projected_gradient(a00, a01, a11, b0, b1, c0, c1, y0, y1);
    ASSERT_LE(std::abs(x0), c0 + 1e-15) << "case " << k;
    ASSERT_LE(std::abs(x1), c1 + 1e-15) << "case " << k;
    EXPECT_NEAR(x0, y0, 1e-8) << "case " << k;
    EXPECT_NEAR(x1, y1, 1e-8) << "case " << k;
    const Real f = qp_objective(a00, a01, a11, b0, b1, x0, x1);
    // Never worse than any point of a 41 x 41 grid of the box.
    Real fmin = f;
    for (int i = 0; i <= 40; ++i)
      for (int j = 0; j <= 40; ++j)
        fmin = std::min(
            fmin, qp_objective(a00, a01, a11, b0, b1, c0 * (i / 20.0 - 1), c1 * (j / 20.0 - 1)));
    EXPECT_GE(fmin, f - 1e-12) << "case " << k;
    const int at_bound = (c0 > 0 && std::abs(std::abs(x0) - c0) < 1e-12) +
                         (c1 > 0 && std::abs(std::abs(x1) - c1) < 1e-12);
    (at_bound == 0 ? n_interior : at_bound == 1 ? n_one_bound : n_corner)++;
  }
  // The random set exercises every family of active sets.
  EXPECT_GT(n_interior, 20);
  EXPECT_GT(n_one_bound, 20);
  EXPECT_GT(n_corner, 20);
}

// The branch-free elimination (the rolling kernel's form) against the active-set search, on
// blocks like a contact's (W_tt, W_tr, W_rr spanning orders of magnitude, nearly singular
// ones included) and on every family of active sets, and against the reference minimiser.
TEST(BoxQp2x2, ReciprocalFormMatchesTheActiveSetSearch) {
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<Real> u01(0, 1), sym(-1, 1);
  int families[3] = {0, 0, 0};
  for (int k = 0; k < 20000; ++k) {
    const Real a00 = std::exp(6 * sym(rng)), a11 = std::exp(6 * sym(rng));
    const Real a01 = sym(rng) * (1 - std::pow(10.0, -6 * u01(rng))) * std::sqrt(a00 * a11);
    const Real det = a00 * a11 - a01 * a01;
    const Real b0 = 3 * sym(rng) * a00, b1 = 3 * sym(rng) * a11;
    Real c0 = u01(rng), c1 = u01(rng);
    if (k % 5 == 0) c0 = 0;  // an inactive contact, or mu = 0
    if (k % 7 == 0) c1 = 0;  // mu_r = 0
    Real x0, x1, y0, y1;
    box_qp_2x2(a00, a01, a11, b0, b1, c0, c1, x0, x1);
    box_qp_2x2_reciprocal(a00, a01, 1 / a00, 1 / a11, 1 / det, b0, b1, c0, c1, y0, y1);
    ASSERT_LE(std::abs(y0), c0) << "case " << k;
    ASSERT_LE(std::abs(y1), c1) << "case " << k;
    // Both are exact: they differ by round-off amplified by the block's condition number.
    const Real cond = (a00 + a11) * (a00 + a11) / det;
    const Real tol = 1e-14 * cond * (1 + std::abs(x0) + std::abs(x1));
    EXPECT_NEAR(y0, x0, tol) << "case " << k;
    EXPECT_NEAR(y1, x1, tol) << "case " << k;
    const Real f = qp_objective(a00, a01, a11, b0, b1, x0, x1);
    EXPECT_LE(qp_objective(a00, a01, a11, b0, b1, y0, y1) - f, 1e-13 * (1 + std::abs(f)))
        << "case " << k;
    const int at_bound = (c0 > 0 && std::abs(x0) == c0) + (c1 > 0 && std::abs(x1) == c1);
    families[at_bound]++;
  }
  for (int f : families) EXPECT_GT(f, 1000);
  // And against projected gradient on well-conditioned blocks.
  for (int k = 0; k < 300; ++k) {
    const Real a00 = 0.5 + u01(rng), a11 = 0.5 + u01(rng), a01 = 0.4 * sym(rng);
    const Real b0 = 3 * sym(rng), b1 = 3 * sym(rng), c0 = u01(rng), c1 = u01(rng);
    Real x0, x1, y0, y1;
    box_qp_2x2_reciprocal(a00, a01, 1 / a00, 1 / a11, 1 / (a00 * a11 - a01 * a01), b0, b1, c0, c1,
                          x0, x1);
    projected_gradient(a00, a01, a11, b0, b1, c0, c1, y0, y1);
    EXPECT_NEAR(x0, y0, 1e-10) << "case " << k;
    EXPECT_NEAR(x1, y1, 1e-10) << "case " << k;
  }
}

TEST(BoxQp2x2, FreeMinimumInsideTheBoxIsReturnedExactly) {
  // A x = -b with x = (0.3, -0.2).
  const Real a00 = 3, a01 = 1, a11 = 2;
  const Real b0 = -(3 * 0.3 + 1 * -0.2), b1 = -(1 * 0.3 + 2 * -0.2);
  Real x0, x1;
  box_qp_2x2(a00, a01, a11, b0, b1, 1, 1, x0, x1);
  EXPECT_NEAR(x0, 0.3, 1e-15);
  EXPECT_NEAR(x1, -0.2, 1e-15);
}
