// Microstructure estimators of talus::analysis against exact or known answers: stress,
// contact populations, skeleton, PDFs and their fits, fabric, profiles, pack/unpack/merge.
#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <cmath>
#include <random>
#include <vector>

#include "talus/analysis/contact_sample.hpp"
#include "talus/analysis/fabric.hpp"
#include "talus/analysis/pdf.hpp"
#include "talus/analysis/populations.hpp"
#include "talus/analysis/profile.hpp"
#include "talus/analysis/skeleton.hpp"
#include "talus/analysis/stress.hpp"
#include "talus/core/error.hpp"

using talus::kPi;
using talus::Real;
using talus::Vec2;
using namespace talus::analysis;

namespace {

ContactSample make_contact(Vec2 n, Vec2 branch, Real fn, Real ft, Real m = 0) {
  ContactSample c;
  c.normal = n;
  c.branch = branch;
  c.fn = fn;
  c.ft = ft;
  c.moment = m;
  return c;
}

ContactSample pair(talus::GlobalId i, talus::GlobalId j, Real fn = 1) {
  ContactSample c;
  c.i = i;
  c.j = j;
  c.normal = Vec2(1, 0);
  c.fn = fn;
  return c;
}

ContactSample wall_contact(talus::GlobalId i, Real fn = 1) {
  ContactSample c = pair(i, -1, fn);
  c.wall = true;
  return c;
}

// Random contacts: random normal, branch along n with random length, forces within the
// Coulomb and rolling cones (some on the thresholds), a share of tensile ones if asked.
std::vector<ContactSample> random_contacts(std::size_t n, unsigned seed, Real tensile_share = 0) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<Real> u(0, 1);
  std::vector<ContactSample> v;
  for (std::size_t k = 0; k < n; ++k) {
    const Real th = 2 * kPi * u(rng);
    const Vec2 nrm(std::cos(th), std::sin(th));
    ContactSample c;
    c.i = static_cast<talus::GlobalId>(k);
    c.j = static_cast<talus::GlobalId>(k + 1);
    c.wall = u(rng) < 0.1;
    c.normal = nrm;
    c.lever = 0.5 + u(rng);
    c.branch = c.lever * nrm + 0.01 * Vec2(u(rng) - 0.5, u(rng) - 0.5);
    c.mu_s = 0.5;
    c.mu_r = 0.1;
    c.fn = (u(rng) < tensile_share) ? -u(rng) : 3 * u(rng);
    const Real fn_pos = std::max(c.fn, 0.0);
    const Real s = u(rng) < 0.3 ? (u(rng) < 0.5 ? 1 : -1) : 2 * u(rng) - 1;
    c.ft = s * c.mu_s * fn_pos + (c.fn < 0 ? 0.1 * u(rng) : 0);
    const Real r = u(rng) < 0.3 ? (u(rng) < 0.5 ? 1 : -1) : 2 * u(rng) - 1;
    c.moment = r * c.mu_r * c.lever * fn_pos;
    v.push_back(c);
  }
  return v;
}

std::vector<double> add_vectors(const std::vector<double>& a, const std::vector<double>& b) {
  EXPECT_EQ(a.size(), b.size());
  std::vector<double> s(a.size());
  for (std::size_t k = 0; k < a.size(); ++k) s[k] = a[k] + b[k];
  return s;
}

}  // namespace

// ---- 1. stress ----

TEST(AnalysisContactSample, WallContactWithAGapHasTheLeverToTheMiddleOfTheGap) {
  // A disk of radius 0.5 centred at (0.3, 0.5 + 0.02) above a floor y = 0 (n = +y): gap 0.02,
  // contact point (0.3, 0.01) at the middle of the gap, so l = x_i - point = (0, 0.51), not
  // the centre-to-wall distance 0.52 nor the radius 0.5.
  ContactRecord r;
  r.i = 7;
  r.j = -1;
  r.wall = true;
  r.normal = Vec2(0, 1);
  r.gap = 0.02;
  r.radius_i = 0.5;
  r.radius_j = 9.0;        // ignored on a wall
  r.force = Vec2(-3, 10);  // fn = 10, ft = force . (n_y, -n_x) = force . (1, 0) = -3
  r.moment = 0.25;
  r.mu_s = 0.3;
  r.mu_r = 0.1;
  const ContactSample c = make_contact_sample(r);
  const Vec2 centre(0.3, 0.52), point = Vec2(0.3, 0.0) + 0.5 * r.gap * r.normal;
  EXPECT_TRUE(c.wall);
  EXPECT_EQ(c.i, 7);
  EXPECT_NEAR((c.branch - (centre - point)).norm(), 0.0, 1e-15);
  EXPECT_NEAR(c.branch.y(), 0.51, 1e-15);
  EXPECT_DOUBLE_EQ(c.fn, 10.0);
  EXPECT_DOUBLE_EQ(c.ft, -3.0);
  EXPECT_DOUBLE_EQ(c.lever, 0.5);
  EXPECT_DOUBLE_EQ(c.moment, 0.25);
  EXPECT_DOUBLE_EQ(c.mu_s, 0.3);
  EXPECT_DOUBLE_EQ(c.mu_r, 0.1);
  // Its share of the stress: f (x) l = [[-3 * 0], [...]]: sigma_xy V = f_x l_y = -3 * 0.51.
  StressAccumulator acc;
  acc.add(c);
  EXPECT_NEAR(acc.sum()(0, 1), -3 * 0.51, 1e-15);
  EXPECT_NEAR(acc.sum()(1, 1), 10 * 0.51, 1e-15);
  // An overlap (gap < 0) shortens the lever by half the overlap.
  r.gap = -0.004;
  EXPECT_NEAR(make_contact_sample(r).branch.y(), 0.498, 1e-15);
}

TEST(AnalysisContactSample, DiskPairBranchIsTheLineOfCentres) {
  // Disks of radii 0.4 (i) and 0.6 (j) with a gap of 0.01 along n = (0.6, 0.8): x_i - x_j =
  // 1.01 n; the lever is r_i + r_j.
  ContactRecord r;
  r.i = 1;
  r.j = 2;
  r.normal = Vec2(0.6, 0.8);
  r.gap = 0.01;
  r.radius_i = 0.4;
  r.radius_j = 0.6;
  r.force = 5 * r.normal;
  const ContactSample c = make_contact_sample(r);
  EXPECT_FALSE(c.wall);
  EXPECT_NEAR((c.branch - 1.01 * r.normal).norm(), 0.0, 1e-15);
  EXPECT_DOUBLE_EQ(c.lever, 1.0);
  EXPECT_NEAR(c.fn, 5.0, 1e-15);
  EXPECT_NEAR(c.ft, 0.0, 1e-15);
}

TEST(AnalysisStress, HandMadeTwoContacts) {
  // c1: n = x, t = (0,-1), f = (2,-1), l = (0.5,0) -> f l^T = [[1,0],[-0.5,0]]
  // c2: n = y, t = (1,0),  f = (0.5,3), l = (0,0.4) -> f l^T = [[0,0.2],[0,1.2]]
  StressAccumulator acc;
  acc.add(make_contact(Vec2(1, 0), Vec2(0.5, 0), 2, 1));
  acc.add(make_contact(Vec2(0, 1), Vec2(0, 0.4), 3, 0.5));
  const Stress s = acc.result(2.0);
  EXPECT_EQ(s.count, 2);
  EXPECT_DOUBLE_EQ(s.sigma(0, 0), 0.5);
  EXPECT_DOUBLE_EQ(s.sigma(0, 1), 0.1);
  EXPECT_DOUBLE_EQ(s.sigma(1, 0), -0.25);
  EXPECT_DOUBLE_EQ(s.sigma(1, 1), 0.6);
  EXPECT_DOUBLE_EQ(s.p, 0.55);
  EXPECT_NEAR(s.mu_star, -0.15 / 1.1, 1e-15);
  EXPECT_NEAR(s.skew, 0.5 * (0.1 + 0.25), 1e-15);
  // Principal values of the symmetric part, against Eigen.
  const Mat2 sym = 0.5 * (s.sigma + s.sigma.transpose());
  Eigen::SelfAdjointEigenSolver<Mat2> es(sym);
  EXPECT_NEAR(s.sigma1, es.eigenvalues()(1), 1e-14);
  EXPECT_NEAR(s.sigma2, es.eigenvalues()(0), 1e-14);
  EXPECT_NEAR(s.sigma1, 0.55 + std::sqrt(0.05 * 0.05 + 0.075 * 0.075), 1e-15);
  EXPECT_NEAR(s.q, std::sqrt(0.05 * 0.05 + 0.075 * 0.075), 1e-15);
  const Vec2 e1 = es.eigenvectors().col(1);
  const Vec2 dir(std::cos(s.angle), std::sin(s.angle));
  EXPECT_NEAR(std::abs(e1.dot(dir)), 1.0, 1e-12);
  EXPECT_GT(s.angle, -kPi / 2);
  EXPECT_LE(s.angle, kPi / 2);
}

TEST(AnalysisStress, PrincipalAngleAndWallPolicy) {
  const Principal p = principal((Mat2() << 1, 0, 0, 3).finished());
  EXPECT_DOUBLE_EQ(p.major, 3);
  EXPECT_DOUBLE_EQ(p.minor, 1);
  EXPECT_DOUBLE_EQ(p.angle, kPi / 2);
  // Wall contact: l from the contact point to the centre.
  ContactSample w = make_contact(Vec2(0, 1), Vec2(0, 0.5), 4, 0);
  w.wall = true;
  StressAccumulator inc(WallPolicy::include), exc(WallPolicy::exclude);
  const ContactSample d = make_contact(Vec2(1, 0), Vec2(1, 0), 1, 0);
  for (auto* a : {&inc, &exc}) {
    a->add(w);
    a->add(d);
  }
  EXPECT_EQ(inc.count(), 2);
  EXPECT_EQ(exc.count(), 1);
  EXPECT_DOUBLE_EQ(inc.result(1).sigma(1, 1), 2.0);
  EXPECT_DOUBLE_EQ(exc.result(1).sigma(1, 1), 0.0);
  EXPECT_DOUBLE_EQ(inc.result(1).sigma(0, 0), 1.0);
  EXPECT_TRUE(std::isnan(StressAccumulator().result(1).mu_star));
  EXPECT_THROW(inc.result(0), talus::RuntimeError);
  EXPECT_THROW(inc.merge(exc), talus::RuntimeError);
}

// ---- 2. populations ----

TEST(AnalysisPopulations, ClassifyEachClassAndThresholds) {
  auto c = [](Real ft, Real m, Real fn = 1) {
    ContactSample s = make_contact(Vec2(1, 0), Vec2(1, 0), fn, ft, m);
    s.mu_s = 0.5;
    s.mu_r = 0.1;
    s.lever = 1;
    return s;
  };
  EXPECT_EQ(classify(c(0.5, 0.01)), Population::s_nr);
  EXPECT_EQ(classify(c(0.1, 0.1)), Population::ns_r);
  EXPECT_EQ(classify(c(-0.5, -0.1)), Population::s_r);
  EXPECT_EQ(classify(c(0.2, 0.05)), Population::ns_nr);
  EXPECT_FALSE(classify(c(0, 0, 0)).has_value());
  EXPECT_FALSE(classify(c(0, 0, -1)).has_value());
  // Tolerance eta = 1e-3: the thresholds are (1 - 1e-3) 0.5 = 0.4995 and 0.0999.
  EXPECT_TRUE(is_sliding(c(0.4996, 0)));
  EXPECT_TRUE(is_sliding(c(-0.4996, 0)));
  EXPECT_FALSE(is_sliding(c(0.4994, 0)));
  EXPECT_TRUE(is_rolling(c(0, 0.09991)));
  EXPECT_FALSE(is_rolling(c(0, -0.09989)));
  EXPECT_FALSE(is_sliding(c(0.4996, 0), 0.0));  // eta = 0: exactly on the cone only
  EXPECT_STREQ(population_name(Population::s_nr), "s-nr");
  EXPECT_STREQ(population_name(Population::ns_r), "ns-r");
  EXPECT_STREQ(population_name(Population::s_r), "s-r");
  EXPECT_STREQ(population_name(Population::ns_nr), "ns-nr");

  PopulationAccumulator acc;
  for (const auto& s : {c(0.5, 0.01), c(0.5, 0), c(0.1, 0.1), c(-0.5, -0.1), c(0, 0, 0)}) {
    acc.add(s);
  }
  const PopulationResult r = acc.result(1);
  EXPECT_EQ(r.force_carrying, 4);
  EXPECT_EQ(r[Population::s_nr].count, 2);
  EXPECT_DOUBLE_EQ(r[Population::s_nr].fraction, 0.5);
  EXPECT_DOUBLE_EQ(r[Population::ns_r].fraction, 0.25);
  EXPECT_DOUBLE_EQ(r[Population::s_r].fraction, 0.25);
  EXPECT_DOUBLE_EQ(r[Population::ns_nr].fraction, 0.0);
  EXPECT_EQ(r.other.count, 1);
  EXPECT_DOUBLE_EQ(r.other.fraction, 0.2);
}

TEST(AnalysisPopulations, KOnAKnownCase) {
  // A (s-nr): n = x, l = x, fn = 1, ft = -0.5 -> f = (1, 0.5), f l^T = [[1,0],[0.5,0]].
  // B (ns-r): n = y, l = y, fn = 1, ft = 0.1, M = 0.1 -> f = (0.1, 1), [[0,0.1],[0,1]].
  // Trace 2: mu*_s-nr = 0.25, mu*_ns-r = 0.05, k = 0.2 / 0.3.
  ContactSample a = make_contact(Vec2(1, 0), Vec2(1, 0), 1, -0.5, 0);
  ContactSample b = make_contact(Vec2(0, 1), Vec2(0, 1), 1, 0.1, 0.1);
  for (auto* s : {&a, &b}) {
    s->mu_s = 0.5;
    s->mu_r = 0.1;
    s->lever = 1;
  }
  PopulationAccumulator acc;
  acc.add(a);
  acc.add(b);
  const PopulationResult r = acc.result(3.0);
  EXPECT_DOUBLE_EQ(r[Population::s_nr].mu_star, 0.25);
  EXPECT_DOUBLE_EQ(r[Population::ns_r].mu_star, 0.05);
  EXPECT_DOUBLE_EQ(r[Population::s_r].mu_star, 0.0);
  EXPECT_NEAR(r.k, 2.0 / 3.0, 1e-15);
  EXPECT_NEAR(r.total.mu_star, 0.3, 1e-15);
  EXPECT_DOUBLE_EQ(r[Population::s_nr].sigma(1, 0), 0.5 / 3.0);
}

TEST(AnalysisPopulations, PartialFrictionSumsToMuStar) {
  for (const Real tensile : {0.0, 0.2}) {
    const auto contacts = random_contacts(2000, 7, tensile);
    PopulationAccumulator acc;
    StressAccumulator st;
    for (const auto& c : contacts) {
      acc.add(c);
      st.add(c);
    }
    const PopulationResult r = acc.result(5.0);
    const Stress s = st.result(5.0);
    Real sum = 0;
    std::int64_t n = 0;
    for (const auto& p : r.populations) {
      sum += p.mu_star;
      n += p.count;
      EXPECT_GT(p.count, 0);
    }
    EXPECT_EQ(n, r.force_carrying);
    EXPECT_NEAR(sum + r.other.mu_star, s.mu_star, 1e-12);
    EXPECT_NEAR(r.total.mu_star, s.mu_star, 1e-12);
    if (tensile == 0) {
      EXPECT_NEAR(sum, s.mu_star, 1e-12);  // contacts without force carry nothing
    } else {
      EXPECT_NE(r.other.mu_star, 0.0);
    }
    Real fsum = 0;
    for (const auto& p : r.populations) fsum += p.fraction;
    EXPECT_NEAR(fsum, 1.0, 1e-14);
  }
}

TEST(AnalysisPopulations, FrictionlessContactsAreSlidingAndRolling) {
  auto contacts = random_contacts(300, 11);
  PopulationAccumulator acc;
  for (auto c : contacts) {
    c.mu_s = 0;
    c.mu_r = 0;
    acc.add(c);
  }
  const PopulationResult r = acc.result(1);
  EXPECT_EQ(r[Population::s_r].count, r.force_carrying);
  EXPECT_DOUBLE_EQ(r[Population::s_r].fraction, 1.0);
  EXPECT_NEAR(r[Population::s_r].mu_star, r.total.mu_star, 1e-12);
  EXPECT_TRUE(std::isnan(r.k));
}

// ---- 3. skeleton ----

TEST(AnalysisSkeleton, LoopWithDanglingChainAndIsolatedDisk) {
  // Square loop 0-1-2-3-0, chain 0-4-5, isolated disk 6, and a zero-force contact 6-1.
  const std::vector<Real> radii = {0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7};
  const std::vector<ContactSample> c = {pair(0, 1), pair(1, 2),    pair(2, 3),   pair(3, 0),
                                        pair(0, 4), pair(4, 5, 2), pair(6, 1, 0)};
  const Real v = 10;
  const SkeletonResult r = compute_skeleton(radii, c, v);
  EXPECT_EQ(r.in_skeleton, (std::vector<std::uint8_t>{1, 1, 1, 1, 0, 0, 0}));
  EXPECT_EQ(r.contact_in_skeleton, (std::vector<std::uint8_t>{1, 1, 1, 1, 0, 0, 0}));
  EXPECT_EQ(r.disk_contacts, 6);
  EXPECT_EQ(r.without_contact, 1);
  EXPECT_EQ(r.skeleton_disks, 4);
  EXPECT_EQ(r.skeleton_disk_contacts, 4);
  EXPECT_DOUBLE_EQ(r.z, 12.0 / 7.0);
  EXPECT_DOUBLE_EQ(r.z_skeleton, 2.0);
  EXPECT_DOUBLE_EQ(r.floating_fraction, 3.0 / 7.0);
  EXPECT_NEAR(r.nu, kPi * (0.01 + 0.04 + 0.09 + 0.16 + 0.25 + 0.36 + 0.49) / v, 1e-15);
  EXPECT_NEAR(r.nu_skeleton, kPi * (0.01 + 0.04 + 0.09 + 0.16) / v, 1e-15);
}

TEST(AnalysisSkeleton, TriangleSurvivesPairDoesNot) {
  const std::vector<Real> radii(3, 0.5);
  const SkeletonResult t =
      compute_skeleton(radii, std::vector{pair(0, 1), pair(1, 2), pair(2, 0)}, 1);
  EXPECT_EQ(t.skeleton_disks, 3);
  EXPECT_DOUBLE_EQ(t.z_skeleton, 2.0);
  EXPECT_DOUBLE_EQ(t.floating_fraction, 0.0);
  EXPECT_DOUBLE_EQ(t.nu_skeleton, t.nu);

  const SkeletonResult p = compute_skeleton(std::vector<Real>(2, 0.5), std::vector{pair(0, 1)}, 1);
  EXPECT_EQ(p.skeleton_disks, 0);
  EXPECT_DOUBLE_EQ(p.z, 1.0);
  EXPECT_TRUE(std::isnan(p.z_skeleton));
  EXPECT_DOUBLE_EQ(p.floating_fraction, 1.0);
  EXPECT_DOUBLE_EQ(p.nu_skeleton, 0.0);
  EXPECT_DOUBLE_EQ(p.nu, 2 * kPi * 0.25);
}

TEST(AnalysisSkeleton, WallContactsCount) {
  const std::vector<Real> radii(2, 0.5);
  // wall - 0 - 1 - wall: a chain between two walls carries force.
  const std::vector<ContactSample> chain = {wall_contact(0), pair(0, 1), wall_contact(1)};
  const SkeletonResult a = compute_skeleton(radii, chain, 1);
  EXPECT_EQ(a.skeleton_disks, 2);
  EXPECT_EQ(a.wall_contacts, 2);
  EXPECT_EQ(a.skeleton_wall_contacts, 2);
  EXPECT_DOUBLE_EQ(a.z, 2.0);
  EXPECT_DOUBLE_EQ(a.z_skeleton, 2.0);
  // Without wall contacts the chain is a dangling pair.
  const SkeletonResult b = compute_skeleton(radii, chain, 1, {0, false});
  EXPECT_EQ(b.skeleton_disks, 0);
  EXPECT_EQ(b.wall_contacts, 0);
  EXPECT_DOUBLE_EQ(b.z, 1.0);
  // wall - 0 - 1: disk 1 hangs on one contact, then 0 on the wall only.
  const SkeletonResult c = compute_skeleton(radii, std::vector{wall_contact(0), pair(0, 1)}, 1);
  EXPECT_EQ(c.skeleton_disks, 0);
  // A disk in a corner (two walls) stays.
  const SkeletonResult d =
      compute_skeleton(radii, std::vector{wall_contact(0), wall_contact(0)}, 1);
  EXPECT_EQ(d.in_skeleton, (std::vector<std::uint8_t>{1, 0}));
  // Threshold: contacts with fn <= 0.5 do not count.
  const SkeletonResult e =
      compute_skeleton(std::vector<Real>(3, 0.5),
                       std::vector{pair(0, 1), pair(1, 2), pair(2, 0, 0.5)}, 1, {0.5, true});
  EXPECT_EQ(e.skeleton_disks, 0);
  EXPECT_EQ(e.disk_contacts, 2);
  EXPECT_THROW(compute_skeleton(radii, std::vector{pair(0, 2)}, 1), talus::RuntimeError);
}

// ---- 4. PDF ----

namespace {
// P(xi) = A xi^0.3 (xi < 1), A exp(-1.5 (xi - 1)) (xi >= 1), by inverse CDF.
std::vector<Real> sample_law(std::size_t n, unsigned seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<Real> u(0, 1);
  const Real below = (1 / 1.3) / (1 / 1.3 + 1 / 1.5);
  std::vector<Real> xs(n);
  for (auto& x : xs) {
    const Real v = 1 - u(rng);  // (0, 1]
    x = (u(rng) < below) ? std::pow(v, 1 / 1.3) : 1 - std::log(v) / 1.5;
  }
  return xs;
}
}  // namespace

TEST(AnalysisPdf, BinsAndFitLine) {
  const PdfBins b = PdfBins::hybrid(0.01, 2, 3, 2);
  ASSERT_EQ(b.size(), 4u);
  EXPECT_NEAR(b.edges()[1], 0.1, 1e-15);
  EXPECT_EQ(b.edges()[2], 1.0);
  EXPECT_EQ(b.edges()[3], 2.0);
  EXPECT_EQ(b.find(0.001), -1);
  EXPECT_EQ(b.find(0.01), 0);
  EXPECT_EQ(b.find(1.0), 2);
  EXPECT_EQ(b.find(3.0), 4);
  EXPECT_THROW(PdfBins({1.0, 0.5}), talus::RuntimeError);
  const LineFit f = fit_line({0, 1, 2, 3}, {1, 3, 5, 7});
  EXPECT_NEAR(f.slope, 2, 1e-14);
  EXPECT_NEAR(f.intercept, 1, 1e-14);
  EXPECT_NEAR(f.slope_error, 0, 1e-7);
  // y = x + (1, -1, -1, 1): the noise has no linear part, so slope 1, intercept 0,
  // residuals +-1, RSS = 4, S_xx = 5, se = sqrt(4 / (4 - 2) / 5).
  const LineFit g = fit_line({0, 1, 2, 3}, {1, 0, 1, 4});
  EXPECT_NEAR(g.slope, 1, 1e-14);
  EXPECT_NEAR(g.slope_error, std::sqrt(0.4), 1e-14);
  EXPECT_TRUE(std::isnan(fit_line({1}, {1}).slope));
  EXPECT_TRUE(std::isnan(fit_line({1, 2}, {1, 2}).slope_error));
}

TEST(AnalysisPdf, FitsRecoverKnownExponents) {
  const auto xs = sample_law(1000000, 2024);
  const PdfBins bins = PdfBins::hybrid(0.01, 20, 6, 20);
  PdfAccumulator all(bins, 1.0), a(bins, 1.0), b(bins, 1.0);
  for (std::size_t k = 0; k < xs.size(); ++k) {
    all.add_normalised(xs[k]);
    (k % 3 == 0 ? a : b).add_normalised(xs[k]);
  }
  const PdfResult r = all.result();
  EXPECT_EQ(r.total, 1000000);
  EXPECT_EQ(r.alpha_points, 20);
  EXPECT_EQ(r.beta_points, 20);
  EXPECT_LT(r.alpha_error, 0.02);
  EXPECT_LT(r.beta_error, 0.02);
  EXPECT_NEAR(r.alpha, 0.3, 4 * r.alpha_error);
  EXPECT_NEAR(r.beta, 1.5, 4 * r.beta_error);
  // The density integrates to the in-range share.
  Real integral = 0;
  for (std::size_t k = 0; k < r.density.size(); ++k) {
    integral += r.density[k] * (r.edges[k + 1] - r.edges[k]);
  }
  EXPECT_NEAR(integral, 1.0 - static_cast<Real>(r.below + r.above) / r.total, 1e-12);
  // Merge is exact.
  const auto pa = a.pack(), pb = b.pack();
  a.merge(b);
  EXPECT_EQ(a.pack(), all.pack());
  EXPECT_EQ(add_vectors(pa, pb), all.pack());
  const PdfResult m = PdfAccumulator::unpack(add_vectors(pa, pb).data(), bins, 1.0).result();
  EXPECT_EQ(m.counts, r.counts);
  EXPECT_EQ(m.alpha, r.alpha);
  EXPECT_EQ(m.beta, r.beta);
  EXPECT_THROW(a.merge(PdfAccumulator(bins, 2.0)), talus::RuntimeError);
}

TEST(AnalysisPdf, TwoPassesOverContacts) {
  // |ft| = 2 xi with xi from the law: the tangential-force PDF of xi = |ft| / <|ft|>.
  const auto xs = sample_law(200000, 5);
  std::vector<ContactSample> contacts;
  for (std::size_t k = 0; k < xs.size(); ++k) {
    ContactSample c = make_contact(Vec2(1, 0), Vec2(1, 0), 1, (k % 2 ? 2 : -2) * xs[k]);
    contacts.push_back(c);
  }
  contacts.push_back(make_contact(Vec2(1, 0), Vec2(1, 0), 0, 100));  // not force-carrying
  const SampleFilter f{Quantity::tangential_force};
  MeanAccumulator m1(f), m2(f);
  for (std::size_t k = 0; k < contacts.size(); ++k) (k % 2 ? m1 : m2).add(contacts[k]);
  const auto p1 = m1.pack(), p2 = m2.pack();
  m1.merge(m2);
  EXPECT_EQ(m1.count(), 200000);
  EXPECT_EQ(add_vectors(p1, p2), m1.pack());
  const PdfResult r = compute_pdf(contacts, f);
  EXPECT_EQ(r.total, 200000);
  // The same as binning |ft| / <|ft|> by hand, <|ft|> summed in the same order.
  MeanAccumulator serial(f);
  for (const auto& c : contacts) serial.add(c);
  Real mean_xi = 0;
  for (const Real x : xs) mean_xi += x;
  mean_xi /= static_cast<Real>(xs.size());
  EXPECT_NEAR(serial.mean(), 2 * mean_xi, 1e-9);
  PdfAccumulator by_hand(PdfBins::hybrid(), serial.mean(), f);
  for (const auto& c : contacts) {
    if (c.fn > 0) by_hand.add_normalised(std::abs(c.ft) / serial.mean());
  }
  EXPECT_EQ(by_hand.result().counts, r.counts);
  EXPECT_EQ(by_hand.result().above, r.above);
}

// ---- 5. fabric ----

TEST(AnalysisFabric, IsotropicUniaxialAndTwoDirections) {
  std::vector<ContactSample> iso;
  for (int k = 0; k < 360; ++k) {
    const Real th = kPi * k / 360.0;
    const Vec2 n(std::cos(th), std::sin(th));
    iso.push_back(make_contact(n, n, 1, 0));
  }
  const FabricResult ri = compute_fabric(iso);
  EXPECT_NEAR(ri.a, 0, 1e-12);
  EXPECT_NEAR(ri.f1, 0.5, 1e-12);
  EXPECT_NEAR(ri.f2, 0.5, 1e-12);
  EXPECT_EQ(ri.count, 360);

  std::vector<ContactSample> uni;
  const Real theta = 0.3;
  const Vec2 n(std::cos(theta), std::sin(theta));
  for (int k = 0; k < 10; ++k) uni.push_back(make_contact(k % 2 ? n : Vec2(-n), n, 1 + k, 0));
  const FabricResult ru = compute_fabric(uni);
  EXPECT_NEAR(ru.a, 2, 1e-12);
  EXPECT_NEAR(ru.f1, 1, 1e-12);
  EXPECT_NEAR(ru.f2, 0, 1e-12);
  EXPECT_NEAR(ru.theta, theta, 1e-12);

  // 3 along x, 1 along y: F = diag(0.75, 0.25), a = 1, theta = 0; plus one contact without
  // force, which is not in the fabric.
  std::vector<ContactSample> two = {
      make_contact(Vec2(1, 0), Vec2(1, 0), 1, 0), make_contact(Vec2(1, 0), Vec2(1, 0), 1, 0),
      make_contact(Vec2(-1, 0), Vec2(-1, 0), 1, 0), make_contact(Vec2(0, 1), Vec2(0, 1), 1, 0),
      make_contact(Vec2(0, 1), Vec2(0, 1), 0, 0)};
  const FabricResult rt = compute_fabric(two);
  EXPECT_EQ(rt.count, 4);
  EXPECT_NEAR(rt.a, 1, 1e-15);
  EXPECT_NEAR(rt.theta, 0, 1e-15);
  EXPECT_NEAR(rt.fabric(0, 0), 0.75, 1e-15);
  // The major stress direction is x too (S = diag(3, 1)): a' = a.
  EXPECT_NEAR(rt.a_prime, 1, 1e-15);
}

TEST(AnalysisFabric, SignedAnisotropyChangesSignBetweenClasses) {
  // Weak contacts (fn = 0.5) along x, strong (fn = 1.5) along y: <fn> = 1, the major stress
  // direction is y, so a'(weak) = -2 and a'(strong) = +2; centres 0.5 and 1.5 -> xi0 = 1.
  std::vector<ContactSample> c;
  for (int k = 0; k < 8; ++k) {
    c.push_back(make_contact(Vec2(1, 0), Vec2(1, 0), 0.5, 0));
    c.push_back(make_contact(Vec2(0, 1), Vec2(0, 1), 1.5, 0));
  }
  FabricSettings s;
  s.class_edges = {0, 0.25, 0.75, 1.25, 2};
  const FabricResult r = compute_fabric(c, s);
  ASSERT_EQ(r.classes.size(), 5u);
  EXPECT_NEAR(r.stress_angle, kPi / 2, 1e-15);
  EXPECT_EQ(r.classes[1].count, 8);
  EXPECT_EQ(r.classes[3].count, 8);
  EXPECT_DOUBLE_EQ(r.classes[1].fraction, 0.5);
  EXPECT_NEAR(r.classes[1].a_prime, -2, 1e-14);
  EXPECT_NEAR(r.classes[3].a_prime, 2, 1e-14);
  EXPECT_TRUE(std::isnan(r.classes[0].a_prime));
  EXPECT_NEAR(r.classes[1].xi_mean, 0.5, 1e-15);
  EXPECT_NEAR(r.xi0, 1.0, 1e-14);
  EXPECT_NEAR(r.a, 0, 1e-15);  // the total fabric is isotropic
  EXPECT_TRUE(std::isinf(r.classes[4].upper));
  // No sign change: every class along y.
  std::vector<ContactSample> y(4, make_contact(Vec2(0, 1), Vec2(0, 1), 1, 0));
  y[0].fn = 0.3;
  EXPECT_TRUE(std::isnan(compute_fabric(y, s).xi0));
}

TEST(AnalysisFabric, StrongAndWeakNetworksAndTheirOrientations) {
  // Weak contacts (fn = 0.5) at 12 degrees and -12 degrees (n or -n), strong (fn = 1.5, 2.5)
  // at 97 degrees: <fn> = 1, the strong network is xi >= 1.
  std::vector<ContactSample> c;
  const Real deg = kPi / 180;
  auto dir = [](Real a) { return Vec2(std::cos(a), std::sin(a)); };
  for (int k = 0; k < 6; ++k) {
    c.push_back(make_contact(dir(12 * deg), dir(12 * deg), 0.5, 0));
    c.push_back(make_contact(-dir(-12 * deg), -dir(-12 * deg), 0.5, 0));
  }
  for (int k = 0; k < 3; ++k) {
    c.push_back(make_contact(dir(97 * deg), dir(97 * deg), 1.5, 0));
    c.push_back(make_contact(-dir(97 * deg), -dir(97 * deg), 2.5, 0));
  }
  c.push_back(make_contact(Vec2(1, 0), Vec2(1, 0), 0, 0));  // no force: in neither network
  ContactSample on_wall = make_contact(Vec2(0, 1), Vec2(0, 1), 1, 0);
  on_wall.wall = true;  // a wall's contact: in the fabric, not in the networks
  c.push_back(on_wall);
  const FabricResult r = compute_fabric(c);
  EXPECT_EQ(r.weak.count, 12);
  EXPECT_EQ(r.strong.count, 6);
  ASSERT_EQ(r.orientation_edges.size(), 37u);
  EXPECT_DOUBLE_EQ(r.orientation_edges.back(), kPi);
  ASSERT_EQ(r.weak.orientation.size(), 36u);
  const Real width = kPi / 36;
  // 12 degrees is in bin 2 ([10, 15) degrees), -12 folds to 168: bin 33; 97: bin 19.
  for (int k = 0; k < 36; ++k) {
    const Real weak = (k == 2 || k == 33) ? 0.5 / width : 0.0;
    EXPECT_NEAR(r.weak.orientation[k], weak, 1e-9) << k;
    EXPECT_NEAR(r.strong.orientation[k], k == 19 ? 1 / width : 0.0, 1e-9) << k;
  }
  Real integral = 0;
  for (const Real p : r.weak.orientation) integral += p * width;
  EXPECT_NEAR(integral, 1, 1e-12);
  // Weak: F = [[cos^2 12, 0], [0, sin^2 12]] (the +-12 degrees cancel F_xy): a = 2 cos 24.
  EXPECT_NEAR(r.weak.a, 2 * std::cos(24 * deg), 1e-12);
  EXPECT_NEAR(r.weak.theta, 0, 1e-12);
  EXPECT_NEAR(r.strong.a, 2, 1e-12);
  EXPECT_NEAR(r.strong.theta, 97 * deg - kPi, 1e-12);  // (-pi/2, pi/2]
  // The networks' contacts are the force-carrying grain-grain ones; the classes (which hold
  // the wall's contact too) agree but for it.
  std::int64_t strong_classes = 0;
  for (const auto& cl : r.classes) strong_classes += cl.lower >= 1 ? cl.count : 0;
  EXPECT_EQ(strong_classes, r.strong.count + 1);
  EXPECT_EQ(r.count, r.strong.count + r.weak.count + 1);
  // An isotropic network has P = 1 / pi in every bin.
  std::vector<ContactSample> iso;
  for (int k = 0; k < 360; ++k) {
    const Vec2 n = dir(kPi * (k + 0.5) / 360.0);
    iso.push_back(make_contact(n, n, 1, 0));
  }
  for (const Real p : compute_fabric(iso).strong.orientation) EXPECT_NEAR(p, 1 / kPi, 1e-12);
  // Without any contact (talus analyse on a frame without force): NaN fabrics, empty classes
  // and networks, the edges still there.
  const FabricResult none = FabricAccumulator(1).result();
  EXPECT_EQ(none.count, 0);
  EXPECT_TRUE(std::isnan(none.a) && std::isnan(none.theta) && std::isnan(none.xi0));
  ASSERT_EQ(none.classes.size(), 13u);
  for (const auto& cl : none.classes) {
    EXPECT_EQ(cl.count, 0);
    EXPECT_TRUE(std::isnan(cl.fraction) && std::isnan(cl.xi_mean) && std::isnan(cl.a_prime) &&
                std::isnan(cl.mu_star));
  }
  EXPECT_TRUE(std::isinf(none.classes.back().upper));
  EXPECT_EQ(none.orientation_edges.size(), 37u);
  for (const auto* net : {&none.strong, &none.weak}) {
    EXPECT_EQ(net->count, 0);
    EXPECT_TRUE(std::isnan(net->a) && std::isnan(net->theta));
    ASSERT_EQ(net->orientation.size(), 36u);
    EXPECT_TRUE(std::isnan(net->orientation[0]));
  }
  EXPECT_EQ(compute_fabric(iso).weak.count, 0);
  EXPECT_TRUE(std::isnan(compute_fabric(iso).weak.a));
}

TEST(AnalysisFabric, PartialFrictionSumsToMuStar) {
  const auto contacts = random_contacts(3000, 3, 0.1);
  StressAccumulator st;
  for (const auto& c : contacts) st.add(c);
  const FabricResult r = compute_fabric(contacts);
  Real sum = r.mu_star_other, frac = 0;
  std::int64_t n = 0;
  for (const auto& k : r.classes) {
    sum += k.mu_star;
    frac += k.count > 0 ? k.fraction : 0;
    n += k.count;
  }
  EXPECT_EQ(n, r.count);
  EXPECT_NEAR(sum, st.result(1).mu_star, 1e-12);
  EXPECT_NEAR(r.mu_star, st.result(1).mu_star, 1e-12);
  EXPECT_NEAR(frac, 1, 1e-14);
  // a' of the total fabric = a cos 2 (theta_F - theta_s).
  EXPECT_NEAR(r.a_prime, r.a * std::cos(2 * (r.theta - r.stress_angle)), 1e-12);
}

// ---- profile ----

TEST(AnalysisProfile, LinearProfileAndWeights) {
  ProfileAccumulator p(0, 10, 5);
  for (int k = 0; k < 100; ++k) {
    const Real y = 0.05 + 0.1 * k;
    p.add(y, 2 * y);
  }
  p.add(-1, 100);
  p.add(10, 100);
  const ProfileResult r = p.result();
  ASSERT_EQ(r.mean.size(), 5u);
  for (std::size_t k = 0; k < 5; ++k) {
    EXPECT_NEAR(r.mean[k], 2 * r.centers[k], 1e-12);
    EXPECT_EQ(r.counts[k], 20);
  }
  EXPECT_EQ(r.outside, 2);
  ProfileAccumulator w(0, 1, 1);
  w.add(0.5, 1, 3);
  w.add(0.5, 5, 1);
  EXPECT_DOUBLE_EQ(w.result().mean[0], 2.0);
  EXPECT_DOUBLE_EQ(w.result().stddev[0], std::sqrt(3.0));
  EXPECT_TRUE(std::isnan(ProfileAccumulator(0, 1, 2).result().mean[0]));
}

// ---- 6. pack / unpack / merge ----

TEST(AnalysisPack, PackedMergeIsTheSumOfThePackedParts) {
  const auto contacts = random_contacts(1000, 42, 0.1);
  StressAccumulator sa, sb;
  PopulationAccumulator pa, pb;
  const Real mean = 1.5;
  FabricAccumulator fa(mean), fb(mean);
  const SampleFilter filter{Quantity::moment};
  MeanAccumulator ma(filter), mb(filter);
  PdfAccumulator da(PdfBins::hybrid(), mean, filter), db(PdfBins::hybrid(), mean, filter);
  ProfileAccumulator ra(-1, 1, 7), rb(-1, 1, 7);
  for (std::size_t k = 0; k < contacts.size(); ++k) {
    const auto& c = contacts[k];
    const bool first = k < 400;
    (first ? sa : sb).add(c);
    (first ? pa : pb).add(c);
    (first ? fa : fb).add(c);
    (first ? ma : mb).add(c);
    (first ? da : db).add(c);
    (first ? ra : rb).add(c.normal.y(), c.fn, c.lever);
  }
  auto check = [](auto& a, const auto& b, auto unpacked) {
    const auto sum = add_vectors(a.pack(), b.pack());
    a.merge(b);
    EXPECT_EQ(a.pack(), sum);
    EXPECT_EQ(unpacked(sum.data()).pack(), sum);
  };
  check(sa, sb, [](const double* d) { return StressAccumulator::unpack(d); });
  check(pa, pb, [](const double* d) { return PopulationAccumulator::unpack(d); });
  check(fa, fb, [&](const double* d) { return FabricAccumulator::unpack(d, mean); });
  check(ma, mb, [&](const double* d) { return MeanAccumulator::unpack(d, filter); });
  check(da, db, [&](const double* d) {
    return PdfAccumulator::unpack(d, PdfBins::hybrid(), mean, filter);
  });
  check(ra, rb, [](const double* d) { return ProfileAccumulator::unpack(d, -1, 1, 7); });
  EXPECT_EQ(sa.pack().size(), StressAccumulator::kPackSize);
  EXPECT_EQ(pa.pack().size(), PopulationAccumulator::kPackSize);
  EXPECT_EQ(fa.pack().size(), fa.pack_size());
  EXPECT_EQ(da.pack().size(), da.pack_size());
  // The merged accumulators give the results of one accumulator over every contact.
  StressAccumulator s_all;
  PopulationAccumulator p_all;
  FabricAccumulator f_all(mean);
  for (const auto& c : contacts) {
    s_all.add(c);
    p_all.add(c);
    f_all.add(c);
  }
  EXPECT_EQ(sa.count(), s_all.count());
  EXPECT_NEAR((sa.sum() - s_all.sum()).norm(), 0, 1e-12 * s_all.sum().norm());
  const auto r1 = pa.result(1), r2 = p_all.result(1);
  for (int k = 0; k < kPopulationCount; ++k) {
    EXPECT_EQ(r1.populations[k].count, r2.populations[k].count);
    EXPECT_NEAR(r1.populations[k].mu_star, r2.populations[k].mu_star, 1e-12);
  }
  const auto q1 = fa.result(), q2 = f_all.result();
  EXPECT_NEAR(q1.a, q2.a, 1e-12);
  EXPECT_NEAR(q1.mu_star, q2.mu_star, 1e-12);
  EXPECT_EQ(StressAccumulator::unpack(sa.pack().data()).result(2).sigma, sa.result(2).sigma);
}
