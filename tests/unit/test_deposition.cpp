// Geometric deposition (talus::prep::deposit): no overlaps, inside the box, every disk resting
// on two supports (or the floor), lowest reachable positions (exact small cases and a brute-force
// reference), packing fraction, reproducibility, periodic mode, bad inputs.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <limits>
#include <string>
#include <utility>
#include <vector>

#include "talus/core/error.hpp"
#include "talus/prep/deposition.hpp"

// Bit-identical results on every machine: no fused multiply-adds (GCC contracts a * b + c by
// default in C++ when the target has FMA, e.g. -march=native or aarch64).
#if defined(__clang__)
#pragma STDC FP_CONTRACT OFF
#elif defined(__GNUC__)
#pragma GCC optimize("fp-contract=off")
#endif

using talus::Real;
using talus::Vec2;
using talus::prep::deposit;
using talus::prep::DepositionResult;
using talus::prep::DepositionSpec;

namespace {

constexpr Real kTol = 1e-9;  // relative tolerance of contacts and overlaps

/// Radii with diameters in [d_min, d_max] uniform by volume fraction (density of d ~ 1/d^2),
/// by inverse CDF from splitmix64's raw output (the same numbers on every machine).
std::vector<Real> radii_uniform_volume(std::size_t n, Real d_min, Real d_max, std::uint64_t seed) {
  std::vector<Real> r(n);
  std::uint64_t s = seed;
  for (auto& v : r) {
    std::uint64_t z = (s += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    z ^= z >> 31;
    const Real u = static_cast<Real>(z >> 11) * 0x1.0p-53;
    v = 0.5 / (1 / d_min - u * (1 / d_min - 1 / d_max));
  }
  return r;
}

DepositionSpec box(Real x_min, Real x_max, Real y_floor, std::vector<Real> radii) {
  DepositionSpec s;
  s.x_min = x_min;
  s.x_max = x_max;
  s.y_floor = y_floor;
  s.radii = std::move(radii);
  return s;
}

/// Horizontal offset from a to b: plain, or minimum image when periodic.
Real offset(Real a, Real b, const DepositionSpec& s) {
  Real dx = b - a;
  if (s.periodic) {
    const Real len = s.x_max - s.x_min;
    dx -= len * std::round(dx / len);
  }
  return dx;
}

/// Number of overlapping pairs (brute force, all pairs).
int count_overlaps(const DepositionSpec& s, const DepositionResult& res) {
  int bad = 0;
  const auto& c = res.centres;
  for (std::size_t i = 0; i < c.size(); ++i)
    for (std::size_t j = i + 1; j < c.size(); ++j) {
      const Real dx = offset(c[i].x(), c[j].x(), s), dy = c[j].y() - c[i].y();
      const Real rr = (s.radii[i] + s.radii[j]) * (1 - kTol);
      if (dx * dx + dy * dy < rr * rr) ++bad;
    }
  return bad;
}

/// Disks that do not rest: not on the floor and (fewer than two contacts among the walls and
/// the disks placed before, or the centre's x outside the x-range of its contact points).
int count_not_resting(const DepositionSpec& s, const DepositionResult& res) {
  int bad = 0;
  const auto& c = res.centres;
  for (std::size_t k = 0; k < c.size(); ++k) {
    const Real r = s.radii[k];
    if (std::abs(c[k].y() - (s.y_floor + r)) <= kTol * r) continue;
    int contacts = 0;
    Real lo = std::numeric_limits<Real>::infinity(), hi = -lo;
    auto contact_at = [&](Real x) {
      ++contacts;
      lo = std::min(lo, x);
      hi = std::max(hi, x);
    };
    if (!s.periodic) {
      if (std::abs(c[k].x() - r - s.x_min) <= kTol * r) contact_at(s.x_min);
      if (std::abs(s.x_max - c[k].x() - r) <= kTol * r) contact_at(s.x_max);
    }
    for (std::size_t j = 0; j < k; ++j) {
      const Real dx = offset(c[k].x(), c[j].x(), s), dy = c[j].y() - c[k].y();
      const Real rr = r + s.radii[j], d = std::sqrt(dx * dx + dy * dy);
      if (std::abs(d - rr) <= kTol * rr) contact_at(c[k].x() + r * dx / d);
    }
    const Real tol = kTol * r;
    if (contacts < 2 || c[k].x() < lo - tol || c[k].x() > hi + tol) ++bad;
  }
  return bad;
}

/// Area of the disk (centre height yc, radius r) below the line y = t.
Real area_below(Real yc, Real r, Real t) {
  const Real u = std::clamp((t - yc) / r, Real(-1), Real(1));
  return r * r * (std::asin(u) + u * std::sqrt(1 - u * u) + 0.5 * talus::kPi);
}

/// Area fraction of the disks within the horizontal strip [a, b] of the box.
Real packing_fraction(const DepositionSpec& s, const DepositionResult& res, Real a, Real b) {
  Real area = 0;
  for (std::size_t k = 0; k < res.centres.size(); ++k)
    area += area_below(res.centres[k].y(), s.radii[k], b) -
            area_below(res.centres[k].y(), s.radii[k], a);
  return area / ((s.x_max - s.x_min) * (b - a));
}

std::uint64_t fnv1a(const std::vector<Vec2>& c) {
  std::uint64_t h = 1469598103934665603ull;
  for (const auto& p : c)
    for (int d = 0; d < 2; ++d) {
      std::uint64_t bits = 0;
      const Real v = p[d];
      std::memcpy(&bits, &v, sizeof bits);
      for (int b = 0; b < 8; ++b) {
        h ^= (bits >> (8 * b)) & 0xffu;
        h *= 1099511628211ull;
      }
    }
  return h;
}

/// Reference: the exact lowest resting position, reachable by a vertical fall, of a disk of
/// radius r among `placed`: brute force over the floor positions (corners, touching or grazing
/// each disk) and over the positions touching two supports (every pair of disks, a wall and
/// each disk) with the centre between them in x. Periodic: every disk with its two images.
Real brute_force_lowest(const DepositionSpec& s, const std::vector<Vec2>& placed, Real r) {
  const Real len = s.x_max - s.x_min, yr = s.y_floor + r;
  if (s.periodic && placed.empty()) return yr;
  std::vector<Vec2> c;  // the disks (and their images)
  std::vector<Real> rad;
  for (std::size_t i = 0; i < placed.size(); ++i)
    for (int shift = s.periodic ? -1 : 0; shift <= (s.periodic ? 1 : 0); ++shift) {
      c.push_back(placed[i] + Vec2(shift * len, 0));
      rad.push_back(s.radii[i]);
    }
  const std::size_t n = c.size();
  std::vector<Vec2> cand;
  if (!s.periodic) {
    cand.emplace_back(s.x_min + r, yr);
    cand.emplace_back(s.x_max - r, yr);
  }
  for (std::size_t i = 0; i < n; ++i) {
    const Vec2& ci = c[i];
    const Real ri = r + rad[i];
    if (std::abs(yr - ci.y()) < ri) {  // on the floor, touching disk i
      const Real sx = std::sqrt(ri * ri - (yr - ci.y()) * (yr - ci.y()));
      cand.emplace_back(ci.x() - sx, yr);
      cand.emplace_back(ci.x() + sx, yr);
    }
    cand.emplace_back(ci.x() - ri, yr);  // on the floor, grazing the side of disk i
    cand.emplace_back(ci.x() + ri, yr);
    if (!s.periodic)
      for (Real xw : {s.x_min + r, s.x_max - r}) {
        const bool inner = xw == s.x_min + r ? ci.x() >= xw : ci.x() <= xw;
        if (std::abs(xw - ci.x()) < ri && inner)
          cand.emplace_back(xw, ci.y() + std::sqrt(ri * ri - (xw - ci.x()) * (xw - ci.x())));
      }
    for (std::size_t j = i + 1; j < n; ++j) {
      const Vec2 d = c[j] - ci;
      const Real rj = r + rad[j], dd = d.norm();
      if (dd >= ri + rj || dd <= std::abs(ri - rj)) continue;
      const Real a = (ri * ri - rj * rj + dd * dd) / (2 * dd);
      const Real h = std::sqrt(std::max(Real(0), ri * ri - a * a));
      const Vec2 u = d / dd, nrm(-u.y(), u.x());
      for (const Vec2& p : {Vec2(ci + a * u + h * nrm), Vec2(ci + a * u - h * nrm)}) {
        const Real lo = std::min(ci.x(), c[j].x()), hi = std::max(ci.x(), c[j].x());
        if (p.x() >= lo - kTol * ri && p.x() <= hi + kTol * ri) cand.push_back(p);
      }
    }
  }
  std::sort(cand.begin(), cand.end(), [](const Vec2& p, const Vec2& q) { return p.y() < q.y(); });
  for (const Vec2& p : cand) {
    if (s.periodic && (p.x() < s.x_min || p.x() >= s.x_max)) continue;  // an image's turn
    if (!s.periodic && (p.x() < s.x_min + r - kTol * r || p.x() > s.x_max - r + kTol * r)) continue;
    if (p.y() < yr - kTol * r) continue;
    bool ok = true;
    for (std::size_t k = 0; k < n && ok; ++k) {
      const Real rr = (r + rad[k]) * (1 - kTol);
      const Vec2 d = c[k] - p;
      if (d.squaredNorm() < rr * rr) ok = false;                            // overlap
      if (d.y() > kTol * (r + rad[k]) && std::abs(d.x()) < rr) ok = false;  // blocks the fall
    }
    if (ok) return p.y();
  }
  return std::numeric_limits<Real>::quiet_NaN();
}

/// Number of disks placed lower (invalid) or higher (a missed support) than the brute force.
std::pair<int, int> compare_with_brute_force(const DepositionSpec& spec) {
  const auto res = deposit(spec);
  int lower = 0, higher = 0;
  for (std::size_t k = 0; k < res.centres.size(); ++k) {
    const std::vector<Vec2> before(res.centres.begin(), res.centres.begin() + k);
    const Real r = spec.radii[k];
    const Real ref = brute_force_lowest(spec, before, r);
    EXPECT_TRUE(std::isfinite(ref)) << "disk " << k;
    if (res.centres[k].y() < ref - kTol * r) ++lower;
    if (res.centres[k].y() > ref + kTol * r) ++higher;
  }
  return {lower, higher};
}

// ---- 1. no overlaps, inside the box -----------------------------------------------------------

TEST(Deposition, NoOverlapAndInsideTheBox) {
  const auto spec = box(10.0, 10.0 + 40 * 1.67, -3.0, radii_uniform_volume(2000, 1, 4, 7));
  const auto res = deposit(spec);
  ASSERT_EQ(res.centres.size(), spec.radii.size());
  EXPECT_EQ(count_overlaps(spec, res), 0);
  Real top = spec.y_floor;
  for (std::size_t k = 0; k < res.centres.size(); ++k) {
    const Real r = spec.radii[k];
    const Vec2& c = res.centres[k];
    EXPECT_GE(c.x() - r, spec.x_min - kTol * r) << "disk " << k;
    EXPECT_LE(c.x() + r, spec.x_max + kTol * r) << "disk " << k;
    EXPECT_GE(c.y() - r, spec.y_floor - kTol * r) << "disk " << k;
    top = std::max(top, c.y() + r);
  }
  EXPECT_EQ(res.top, top);
  EXPECT_GT(res.candidates, 0);
  EXPECT_GE(res.candidates, res.checks);
}

// ---- 2. every disk rests on the floor or on two supports on both sides ------------------------

TEST(Deposition, EveryDiskRests) {
  const auto spec = box(0.0, 40 * 1.67, 0.0, radii_uniform_volume(2000, 1, 4, 11));
  const auto res = deposit(spec);
  // By construction every position is a floor position or the touching point of two supports
  // with the centre between them (wall + disk with the disk on the inner side): none may fail.
  const int bad = count_not_resting(spec, res);
  EXPECT_EQ(bad, 0) << bad << " of " << spec.radii.size() << " disks do not rest";
}

// ---- 3. packing fraction -----------------------------------------------------------------------

TEST(Deposition, PackingFractionOfTheBulk) {
  // Thesis sample: 5000 disks, d in [1, 4] m uniform by volume fraction, box about 50 <d>
  // wide (<d> = 1.67 m).
  const Real d_max = 4;
  const auto spec = box(0.0, 83.5, 0.0, radii_uniform_volume(5000, 1, d_max, 3));
  const auto res = deposit(spec);
  const Real a = spec.y_floor + 2 * d_max, b = res.top - 2 * d_max;
  ASSERT_GT(b - a, 20 * d_max);
  const Real phi = packing_fraction(spec, res, a, b);
  std::printf("[ deposition ] packing fraction %.4f in y in [%.1f, %.1f] m (top %.1f m)\n", phi, a,
              b, res.top);
  RecordProperty("packing_fraction", std::to_string(phi));
  // Measured 0.8262 (seed 3; seeds 1-6: 0.8262-0.8275; periodic: 0.830-0.831; 20 000 disks
  // in a box 100 <d> wide: 0.833, the side walls' loose layers weigh less). Geometric deposits
  // of such polydisperse disks are typically 0.80-0.85 (the thesis's relaxed sample: 0.84).
  // Below 0.815: positions missed (disks placed too high, gaps); above 0.845: overlaps or a
  // wrong area.
  EXPECT_GT(phi, 0.815);
  EXPECT_LT(phi, 0.845);
}

// ---- 4. reproducibility ------------------------------------------------------------------------

TEST(Deposition, ReproducibleAndSeeded) {
  auto spec = box(0.0, 50.0, 0.0, radii_uniform_volume(1500, 1, 4, 5));
  const auto a = deposit(spec);
  const auto b = deposit(spec);
  ASSERT_EQ(a.centres.size(), b.centres.size());
  EXPECT_EQ(0, std::memcmp(a.centres.data(), b.centres.data(), a.centres.size() * sizeof(Vec2)));
  EXPECT_EQ(a.top, b.top);
  EXPECT_EQ(a.candidates, b.candidates);
  spec.seed = 2;
  const auto c = deposit(spec);
  int moved = 0;
  for (std::size_t k = 0; k < a.centres.size(); ++k) moved += a.centres[k] != c.centres[k];
  EXPECT_GT(moved, static_cast<int>(a.centres.size()) / 2) << "another seed, another sample";
}

TEST(Deposition, SameBitsOnEveryMachine) {
  // The hash of the bits of every centre of a fixed spec. It changes only if the algorithm
  // changes (then update it, saying why) or if a platform computes differently (a bug: the
  // result must not depend on the machine or the standard library).
  auto spec = box(0.0, 30.0, 0.0, radii_uniform_volume(400, 1, 4, 9));
  spec.seed = 42;
  const auto res = deposit(spec);
  EXPECT_EQ(fnv1a(res.centres), 0x8336010156408bf0ull) << std::hex << fnv1a(res.centres);
  spec.periodic = true;
  const auto per = deposit(spec);
  EXPECT_EQ(fnv1a(per.centres), 0x4c8b416b762b3949ull) << std::hex << fnv1a(per.centres);
}

// ---- 5. periodic mode --------------------------------------------------------------------------

TEST(Deposition, PeriodicNoOverlapAndWrapped) {
  auto spec = box(-20.0, 40.0, 1.0, radii_uniform_volume(2000, 1, 4, 13));
  spec.periodic = true;
  const auto res = deposit(spec);
  EXPECT_EQ(count_overlaps(spec, res), 0);
  for (std::size_t k = 0; k < res.centres.size(); ++k) {
    const Vec2& c = res.centres[k];
    EXPECT_GE(c.x(), spec.x_min) << "disk " << k;
    EXPECT_LT(c.x(), spec.x_max) << "disk " << k;
    EXPECT_GE(c.y() - spec.radii[k], spec.y_floor - kTol * spec.radii[k]) << "disk " << k;
  }
  EXPECT_EQ(count_not_resting(spec, res), 0);
  // Wrapping must not cost density: the bulk is as dense as in a box (measured 0.829).
  const Real phi = packing_fraction(spec, res, spec.y_floor + 8, res.top - 8);
  EXPECT_GT(phi, 0.815);
  EXPECT_LT(phi, 0.845);
}

TEST(Deposition, PeriodicSmallCellUsesImages) {
  // Width 4, three unit disks: the second touches both images of the first on the floor, the
  // third sits on top of the first two, at 1 + sqrt(3), half-way between them.
  auto spec = box(0.0, 4.0, 0.0, {1, 1, 1});
  spec.periodic = true;
  const auto res = deposit(spec);
  const auto& c = res.centres;
  EXPECT_NEAR(c[0].y(), 1.0, 1e-12);
  EXPECT_NEAR(c[1].y(), 1.0, 1e-12);
  EXPECT_NEAR(std::abs(offset(c[0].x(), c[1].x(), spec)), 2.0, 1e-12);
  EXPECT_NEAR(c[2].y(), 1.0 + std::sqrt(3.0), 1e-12);
  EXPECT_NEAR(std::abs(offset(c[0].x(), c[2].x(), spec)), 1.0, 1e-12);
  EXPECT_NEAR(std::abs(offset(c[1].x(), c[2].x(), spec)), 1.0, 1e-12);
}

// ---- 6. bad inputs ----------------------------------------------------------------------------

void expect_input_error(const DepositionSpec& spec, const std::string& needle) {
  try {
    deposit(spec);
    ADD_FAILURE() << "no InputError, expected one mentioning '" << needle << "'";
  } catch (const talus::InputError& e) {
    EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
  }
}

TEST(Deposition, BadInputsThrowInputError) {
  expect_input_error(box(0, 0, 0, {1}), "x_max");
  expect_input_error(box(5, 1, 0, {1}), "x_max");
  expect_input_error(box(0, 10, 0, {1, 1, 1, -1}), "disk 3");
  expect_input_error(box(0, 10, 0, {1, 0}), "disk 1");
  expect_input_error(box(0, 10, 0, {std::nan(""), 1}), "disk 0");
  expect_input_error(box(0, 10, 0, {1, std::numeric_limits<Real>::infinity()}), "disk 1");
  expect_input_error(box(0, 4, 0, {1, 2, 2.5}), "disk 2");
  expect_input_error(box(0, 4, 0, {1, 2, 2.5}), "wider than the box");
  auto fine = box(0, 10, 0, {1});
  fine.resolution = 0;
  expect_input_error(fine, "resolution");
  fine.resolution = 1;
  EXPECT_NO_THROW(deposit(fine));
  const auto empty = deposit(box(0, 10, 2, {}));
  EXPECT_TRUE(empty.centres.empty());
  EXPECT_EQ(empty.top, 2);
}

// ---- 7. lowest position, exact cases -------------------------------------------------------

TEST(Deposition, ThirdDiskInThePocketOfTwo) {
  // Width 4, radii {1, 1, 1}: two disks in the corners, the third on top of both, in the middle.
  for (std::uint64_t seed : {1, 2, 3}) {
    auto spec = box(0.0, 4.0, 0.5, {1, 1, 1});
    spec.seed = seed;
    const auto c = deposit(spec).centres;
    EXPECT_NEAR(c[0].y(), 1.5, 1e-12);
    EXPECT_NEAR(c[1].y(), 1.5, 1e-12);
    EXPECT_NEAR(std::min(c[0].x(), c[1].x()), 1.0, 1e-12);
    EXPECT_NEAR(std::max(c[0].x(), c[1].x()), 3.0, 1e-12);
    EXPECT_NEAR(c[2].x(), 2.0, 1e-12);
    EXPECT_NEAR(c[2].y(), 1.5 + std::sqrt(3.0), 1e-12);
  }
}

TEST(Deposition, SmallDisksFindTheLowestPockets) {
  {  // Width 2: a unit disk fills the floor; a disk of radius 0.5 rests on a wall and on it.
    const auto c = deposit(box(0.0, 2.0, 0.0, {1, 0.5})).centres;
    EXPECT_NEAR(c[0].x(), 1.0, 1e-12);
    EXPECT_NEAR(c[0].y(), 1.0, 1e-12);
    EXPECT_NEAR(std::abs(c[1].x() - 1.0), 0.5, 1e-12);
    EXPECT_NEAR(c[1].y(), 1.0 + std::sqrt(2.0), 1e-12);
  }
  {  // Width 3: the second unit disk cannot reach the floor; it rests on a wall and the first.
    const auto c = deposit(box(0.0, 3.0, 0.0, {1, 1})).centres;
    EXPECT_NEAR(c[0].y(), 1.0, 1e-12);
    EXPECT_NEAR(c[1].x(), 3.0 - c[0].x(), 1e-12);
    EXPECT_NEAR(c[1].y(), 1.0 + std::sqrt(3.0), 1e-12);
  }
  {  // Width 4, {1, 1, 0.5}: the small disk goes into the pocket between the two (lower than
     // against a wall, 1 + sqrt(2)); the corners are under the big disks' overhang.
    const auto c = deposit(box(0.0, 4.0, 0.0, {1, 1, 0.5})).centres;
    EXPECT_NEAR(c[2].x(), 2.0, 1e-12);
    EXPECT_NEAR(c[2].y(), 1.0 + std::sqrt(1.25), 1e-12);
  }
  {  // Width 4, {1, 1, 2}: the big disk fills the width, on top of the two.
    const auto c = deposit(box(0.0, 4.0, 0.0, {1, 1, 2})).centres;
    EXPECT_NEAR(c[2].x(), 2.0, 1e-12);
    EXPECT_NEAR(c[2].y(), 1.0 + 2 * std::sqrt(2.0), 1e-12);
  }
  {  // Width 3.2, {1, 0.4, 0.5}: the first disk takes a corner; the disk of radius 0.4 takes
     // a floor position: the other corner, or against the first disk's side (touching it on
     // the floor would put it under its overhang);
     // the last one has no floor left that it can reach: checked against the brute force.
    auto spec = box(0.0, 3.2, 0.0, {1, 0.4, 0.5});
    for (std::uint64_t seed = 1; seed <= 6; ++seed) {
      spec.seed = seed;
      const auto c = deposit(spec).centres;
      EXPECT_NEAR(c[1].y(), 0.4, 1e-12);
      const Real gap = std::abs(c[1].x() - c[0].x());  // the corner, or grazing disk 0's side
      EXPECT_TRUE(std::abs(gap - 1.8) < 1e-12 || std::abs(gap - 1.4) < 1e-12) << gap;
      const std::vector<Vec2> before(c.begin(), c.begin() + 2);
      EXPECT_NEAR(c[2].y(), brute_force_lowest(spec, before, 0.5), 1e-12) << "seed " << seed;
    }
  }
}

TEST(Deposition, LowestReachablePositionAgainstBruteForce) {
  // Every disk of a 300-disk pile (about 12 layers) is checked against the exact lowest
  // resting position reachable among the disks placed before it (all pairs, both intersection
  // points). The deposit cannot be lower (it would be invalid); it can be higher only through
  // the skyline's approximation (a support visible through a gap narrower than a column). With
  // the default resolution (columns of r_min / 16) no support is missed in these samples (nor
  // in others tried: seeds 17-20 at resolutions 1/64, 1/16, 1/4; at resolution 1, 4 and 5 of
  // 400 disks were higher for two of those seeds).
  {
    const auto spec = box(0.0, 25 * 1.67, 0.0, radii_uniform_volume(300, 1, 4, 17));
    const auto [lower, higher] = compare_with_brute_force(spec);
    EXPECT_EQ(lower, 0);
    EXPECT_EQ(higher, 0);
  }
  {  // periodic: the brute force works on every disk and its two images
    auto spec = box(-3.0, 15 * 1.67 - 3.0, 0.0, radii_uniform_volume(200, 1, 4, 23));
    spec.periodic = true;
    const auto [lower, higher] = compare_with_brute_force(spec);
    EXPECT_EQ(lower, 0);
    EXPECT_EQ(higher, 0);
  }
}

TEST(Deposition, CoarseSkylineStaysValid) {
  // The coarsest skyline (columns of r_min) misses some supports: positions may be higher,
  // but they stay valid and resting.
  auto spec = box(0.0, 40 * 1.67, 0.0, radii_uniform_volume(1500, 1, 4, 19));
  spec.resolution = 1;
  const auto res = deposit(spec);
  EXPECT_EQ(count_overlaps(spec, res), 0);
  EXPECT_EQ(count_not_resting(spec, res), 0);
}

}  // namespace

// ---- a polygon box (the landslide's box from a cross-section) --------------------------------

namespace {

/// Distance from p to the segment [a, b].
Real segment_distance(const Vec2& p, const Vec2& a, const Vec2& b) {
  const Vec2 d = b - a;
  const Real t = std::clamp((p - a).dot(d) / d.squaredNorm(), Real(0), Real(1));
  return (p - (a + t * d)).norm();
}

/// Whether p is inside the ring (even-odd rule; p is not on an edge here).
bool inside(const std::vector<Vec2>& ring, const Vec2& p) {
  bool in = false;
  for (std::size_t k = 0, j = ring.size() - 1; k < ring.size(); j = k++)
    if ((ring[k].y() > p.y()) != (ring[j].y() > p.y()) &&
        p.x() < (ring[j].x() - ring[k].x()) * (p.y() - ring[k].y()) / (ring[j].y() - ring[k].y()) +
                    ring[k].x())
      in = !in;
  return in;
}

/// Disks whose centre is outside the polygon or closer than their radius to one of its edges.
int count_outside(const std::vector<Vec2>& ring, const DepositionSpec& s,
                  const DepositionResult& res) {
  int bad = 0;
  for (std::size_t k = 0; k < res.centres.size(); ++k) {
    const Vec2& c = res.centres[k];
    bool ok = inside(ring, c);
    for (std::size_t e = 0; e < ring.size(); ++e)
      if (segment_distance(c, ring[e], ring[(e + 1) % ring.size()]) < s.radii[k] * (1 - kTol))
        ok = false;
    if (!ok) ++bad;
  }
  return bad;
}

// A V-shaped floor (slopes at 45 degrees meeting at the origin), vertical walls at x = -10 and
// 10, a flat lid at y = 20; counter-clockwise.
const std::vector<Vec2> kValley{Vec2(-10, 10), Vec2(0, 0), Vec2(10, 10), Vec2(10, 20),
                                Vec2(-10, 20)};

}  // namespace

TEST(Deposition, PolygonFirstDisksRestInTheValleyExactly) {
  DepositionSpec s;
  s.polygon = kValley;
  s.radii = {1.0, 1.0};
  const auto res = deposit(s);
  ASSERT_EQ(res.centres.size(), 2u);
  // The first at the bottom of the V: touching both slopes, centre sqrt(2) r above the vertex.
  EXPECT_NEAR(res.centres[0].x(), 0.0, 1e-12);
  EXPECT_NEAR(res.centres[0].y(), std::sqrt(2.0), 1e-12);
  // The second on one slope against the first: on the offset line y = |x| + sqrt(2), at
  // distance 2 from the first: x = +-sqrt(2), y = 2 sqrt(2).
  EXPECT_NEAR(std::abs(res.centres[1].x()), std::sqrt(2.0), 1e-9);
  EXPECT_NEAR(res.centres[1].y(), 2 * std::sqrt(2.0), 1e-9);
}

TEST(Deposition, PolygonSlopeFilledUntilFullStaysInsideWithoutOverlap) {
  // An inclined strip like a landslide's monocline: a floor at about 21 degrees with a kink
  // and a step, a lid 12 m above it, vertical ends; filled until no disk fits.
  const std::vector<Vec2> ring{Vec2(0, 0),   Vec2(30, 11), Vec2(32, 11), Vec2(60, 23),
                               Vec2(60, 35), Vec2(32, 23), Vec2(30, 23), Vec2(0, 12)};
  DepositionSpec s;
  s.polygon = ring;
  s.radii = radii_uniform_volume(3000, 0.5, 2.0, 7);
  s.until_full = true;
  const auto res = deposit(s);
  const std::size_t n = res.centres.size();
  ASSERT_GT(n, 100u);
  ASSERT_LT(n, s.radii.size());  // full before the list ran out
  DepositionSpec placed = s;
  placed.radii.resize(n);
  EXPECT_EQ(count_overlaps(placed, res), 0);
  EXPECT_EQ(count_outside(ring, placed, res), 0);
  // Dense: the disks cover most of the box (area 360 + 22 + ... = the ring's area).
  Real box_area = 0, disks = 0;
  for (std::size_t k = 0; k < ring.size(); ++k) {
    const Vec2& a = ring[k];
    const Vec2& b = ring[(k + 1) % ring.size()];
    box_area += 0.5 * (a.x() * b.y() - a.y() * b.x());
  }
  for (std::size_t k = 0; k < n; ++k) disks += talus::kPi * s.radii[k] * s.radii[k];
  std::printf("polygon slope: %zu disks, covered fraction %.3f\n", n, disks / box_area);
  EXPECT_GT(disks / box_area, 0.78);  // measured 0.809
  // The same ring clockwise gives the same deposit.
  DepositionSpec cw = s;
  cw.polygon.assign(ring.rbegin(), ring.rend());
  const auto again = deposit(cw);
  ASSERT_EQ(again.centres.size(), n);
  for (std::size_t k = 0; k < n; ++k) ASSERT_EQ(again.centres[k], res.centres[k]) << k;
}

TEST(Deposition, PolygonThatIsNotVerticallyConvexIsRefused) {
  // A C-shape open to the right: the vertical x = 6 crosses it twice.
  DepositionSpec s;
  s.polygon = {Vec2(0, 0), Vec2(10, 0), Vec2(10, 4),  Vec2(4, 4),
               Vec2(4, 6), Vec2(10, 6), Vec2(10, 10), Vec2(0, 10)};
  s.radii = {0.5};
  try {
    deposit(s);
    FAIL() << "no error";
  } catch (const talus::InputError& e) {
    ASSERT_EQ(e.diagnostics().size(), 1u);
    EXPECT_EQ(e.diagnostics()[0].key, "deposition.polygon");
    EXPECT_NE(e.diagnostics()[0].message.find("not vertically convex"), std::string::npos)
        << e.diagnostics()[0].message;
  }
  s.polygon = {Vec2(0, 0), Vec2(1, 1), Vec2(2, 2)};
  EXPECT_THROW(deposit(s), talus::InputError);  // zero area
  s.polygon = kValley;
  s.periodic = true;
  EXPECT_THROW(deposit(s), talus::InputError);
}

namespace {

/// Reference for a polygon box: the exact lowest resting position, reachable by a vertical
/// fall, of a disk of radius r among `placed`, by brute force over every position touching two
/// of: a disk, a corner of the floor, a floor segment, a wall (and the floor positions grazing
/// a disk's side); valid when inside the polygon at least r from every edge, overlapping no
/// disk, with no disk above it in the fall's strip, and at rest: the x of its contact points
/// (with everything it touches: disks, edges of the polygon) on both sides of its centre.
/// Independent of the depositor's floor height function: distances to the edges,
/// intersections by their own formulas.
Real brute_force_polygon(const std::vector<Vec2>& ring, const std::vector<Vec2>& placed,
                         const std::vector<Real>& radii, Real r) {
  std::vector<Vec2> floor;  // the lower chain: corners from the leftmost-lowest, x increasing
  std::size_t ll = 0;
  for (std::size_t k = 1; k < ring.size(); ++k)
    if (ring[k].x() < ring[ll].x() || (ring[k].x() == ring[ll].x() && ring[k].y() < ring[ll].y()))
      ll = k;
  floor.push_back(ring[ll]);
  for (std::size_t k = 1; k < ring.size(); ++k) {
    const Vec2& v = ring[(ll + k) % ring.size()];
    if (v.x() <= floor.back().x()) break;
    floor.push_back(v);
  }
  const Real x0 = floor.front().x() + r, x1 = floor.back().x() - r;
  std::vector<Vec2> cand;
  std::vector<std::pair<Vec2, Real>> circles;  // disks (R = r_i + r) and floor corners (R = r)
  for (std::size_t i = 0; i < placed.size(); ++i) circles.emplace_back(placed[i], radii[i] + r);
  for (const Vec2& v : floor) circles.emplace_back(v, r);
  struct Line {
    Vec2 p, t;
    Real len;
  };
  std::vector<Line> lines;  // floor segments offset by r, and the walls
  for (std::size_t k = 0; k + 1 < floor.size(); ++k) {
    const Vec2 d = floor[k + 1] - floor[k];
    const Vec2 t = d.normalized();
    lines.push_back(Line{floor[k] + r * Vec2(-t.y(), t.x()), t, d.norm()});
  }
  Real y_lo = ring[0].y(), y_hi = y_lo;  // the walls: vertical lines over the box's height
  for (const Vec2& v : ring) {
    y_lo = std::min(y_lo, v.y());
    y_hi = std::max(y_hi, v.y());
  }
  lines.push_back(Line{Vec2(x0, y_lo), Vec2(0, 1), y_hi - y_lo});
  lines.push_back(Line{Vec2(x1, y_lo), Vec2(0, 1), y_hi - y_lo});
  for (const Line& l : lines) {
    cand.push_back(l.p);
    cand.push_back(l.p + l.len * l.t);
  }
  for (std::size_t a = 0; a < circles.size(); ++a) {
    const auto& [ca, ra] = circles[a];
    for (Real x : {ca.x() - ra, ca.x() + ra})  // grazing a side: lowest point above the floor
      for (const Line& l : lines)
        if (l.t.x() != 0) {
          const Real lambda = (x - l.p.x()) / l.t.x();
          if (lambda >= 0 && lambda <= l.len) cand.push_back(l.p + lambda * l.t);
        }
    for (std::size_t b = a + 1; b < circles.size(); ++b) {
      const auto& [cb, rb] = circles[b];
      const Vec2 d = cb - ca;
      const Real dd = d.norm();
      if (dd >= ra + rb || dd <= std::abs(ra - rb)) continue;
      const Real m = (ra * ra - rb * rb + dd * dd) / (2 * dd);
      const Real h = std::sqrt(std::max(Real(0), ra * ra - m * m));
      const Vec2 u = d / dd, nrm(-u.y(), u.x());
      cand.push_back(ca + m * u + h * nrm);
      cand.push_back(ca + m * u - h * nrm);
    }
    for (const Line& l : lines) {
      const Vec2 w = l.p - ca;
      const Real bq = w.dot(l.t), disc = bq * bq - (w.squaredNorm() - ra * ra);
      if (disc < 0) continue;
      for (Real lambda : {-bq - std::sqrt(disc), -bq + std::sqrt(disc)})
        if (lambda >= 0 && lambda <= l.len) cand.push_back(l.p + lambda * l.t);
    }
  }
  for (std::size_t a = 0; a < lines.size(); ++a)
    for (std::size_t b = a + 1; b < lines.size(); ++b) {
      const Line& p = lines[a];
      const Line& q = lines[b];
      const Real den = p.t.x() * q.t.y() - p.t.y() * q.t.x();
      if (den == 0) continue;
      const Vec2 w = q.p - p.p;
      const Real lambda = (w.x() * q.t.y() - w.y() * q.t.x()) / den;
      cand.push_back(p.p + lambda * p.t);
    }
  std::sort(cand.begin(), cand.end(), [](const Vec2& p, const Vec2& q) { return p.y() < q.y(); });
  for (const Vec2& p : cand) {
    if (p.x() < x0 - kTol * r || p.x() > x1 + kTol * r || !inside(ring, p)) continue;
    bool ok = true;
    for (std::size_t e = 0; e < ring.size() && ok; ++e)
      if (segment_distance(p, ring[e], ring[(e + 1) % ring.size()]) < r * (1 - kTol)) ok = false;
    Real lo = std::numeric_limits<Real>::infinity(), hi = -lo;
    for (std::size_t k = 0; k < placed.size() && ok; ++k) {
      const Real rr = (r + radii[k]) * (1 - kTol);
      const Vec2 d = placed[k] - p;
      if (d.squaredNorm() < rr * rr) ok = false;                              // overlap
      if (d.y() > kTol * (r + radii[k]) && std::abs(d.x()) < rr) ok = false;  // blocks the fall
      if (std::abs(d.norm() - (r + radii[k])) <= 10 * kTol * (r + radii[k])) {
        const Real cx = p.x() + r * d.x() / d.norm();
        lo = std::min(lo, cx);
        hi = std::max(hi, cx);
      }
    }
    for (std::size_t e = 0; e < ring.size() && ok; ++e) {
      const Vec2& a = ring[e];
      const Vec2& b = ring[(e + 1) % ring.size()];
      if (std::abs(segment_distance(p, a, b) - r) > 10 * kTol * r) continue;
      const Vec2 d = b - a;
      const Real t = std::clamp((p - a).dot(d) / d.squaredNorm(), Real(0), Real(1));
      const Real cx = a.x() + t * d.x();
      lo = std::min(lo, cx);
      hi = std::max(hi, cx);
    }
    if (ok && lo <= p.x() + 10 * kTol * r && hi >= p.x() - 10 * kTol * r) return p.y();
  }
  return std::numeric_limits<Real>::quiet_NaN();
}

}  // namespace

TEST(Deposition, PolygonLowestReachablePositionAgainstBruteForce) {
  // A floor of inclined segments with a valley, a bump and a flat step, vertical ends, a lid;
  // every disk checked against the brute force among the disks placed before it.
  const std::vector<Vec2> ring{Vec2(0, 6),  Vec2(8, 1),  Vec2(11, 0),  Vec2(15, 2), Vec2(17, 1),
                               Vec2(22, 1), Vec2(30, 7), Vec2(30, 30), Vec2(0, 30)};
  DepositionSpec s;
  s.polygon = ring;
  s.radii = radii_uniform_volume(250, 0.6, 2.4, 29);
  const auto res = deposit(s);
  ASSERT_EQ(res.centres.size(), s.radii.size());
  EXPECT_EQ(count_outside(ring, s, res), 0);
  int lower = 0, higher = 0;
  for (std::size_t k = 0; k < res.centres.size(); ++k) {
    const std::vector<Vec2> before(res.centres.begin(), res.centres.begin() + k);
    const Real r = s.radii[k];
    const Real ref = brute_force_polygon(ring, before, s.radii, r);
    ASSERT_TRUE(std::isfinite(ref)) << "disk " << k;
    if (res.centres[k].y() < ref - kTol * r) ++lower;
    if (res.centres[k].y() > ref + kTol * r) ++higher;
  }
  EXPECT_EQ(lower, 0);
  EXPECT_EQ(higher, 0);
}
