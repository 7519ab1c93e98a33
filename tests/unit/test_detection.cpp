// Cell-list detection against brute force: random polydisperse sets (size ratio up to 1:10),
// periodic images, narrow periodic boxes; wall pairs for lines, segments and polylines.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <tuple>
#include <vector>

#include "talus/detection/cell_list.hpp"
#include "talus/detection/verlet_pairs.hpp"

using talus::Index;
using talus::Real;
using talus::Vec2;
using talus::bodies::AxisDrive;
using talus::bodies::DiskStore;
using talus::bodies::Wall;
using talus::detection::CellList;
using talus::detection::DiskPair;
using talus::detection::WallPair;
using talus::geometry::PeriodicBox;

namespace {

/// n disks with radii uniform in [r_min, r_max], centres uniform in [x0, x1) x [y0, y1).
DiskStore random_disks(int n, Real r_min, Real r_max, Real x0, Real x1, Real y0, Real y1,
                       std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<Real> ur(r_min, r_max), ux(x0, x1), uy(y0, y1);
  DiskStore d;
  for (int k = 0; k < n; ++k) {
    const Real r = ur(rng);
    d.add(k, Vec2(ux(rng), uy(rng)), r, 1.0, 0);
  }
  return d;
}

void expect_same_pairs(const std::vector<DiskPair>& a, const std::vector<DiskPair>& b) {
  ASSERT_EQ(a.size(), b.size());
  for (std::size_t k = 0; k < a.size(); ++k) {
    ASSERT_EQ(a[k].i, b[k].i) << "pair " << k;
    ASSERT_EQ(a[k].j, b[k].j) << "pair " << k;
    ASSERT_NEAR((a[k].branch - b[k].branch).norm(), 0.0, 1e-12) << "pair " << k;
  }
}

/// Runs the cell list and the brute force and compares; returns the number of pairs.
std::size_t check_pairs(const DiskStore& d, const PeriodicBox& box, Real alert) {
  CellList cells;
  std::vector<DiskPair> fast, brute;
  cells.find_pairs(d, d.size(), box, alert, fast);
  CellList::find_pairs_brute(d, d.size(), box, alert, brute);
  expect_same_pairs(fast, brute);
  // Every pair once and i < j.
  for (std::size_t k = 0; k < fast.size(); ++k) {
    EXPECT_LT(fast[k].i, fast[k].j);
    if (k > 0) {
      EXPECT_TRUE(std::tie(fast[k - 1].i, fast[k - 1].j) < std::tie(fast[k].i, fast[k].j));
    }
  }
  return fast.size();
}

/// Brute-force wall pairs, written independently of the cell list.
std::vector<WallPair> wall_pairs_brute(const DiskStore& d, const std::vector<Wall>& walls,
                                       const PeriodicBox& box, Real alert) {
  std::vector<WallPair> out;
  for (Index k = 0; k < d.size(); ++k) {
    for (Index w = 0; w < static_cast<Index>(walls.size()); ++w) {
      const Wall& wall = walls[w];
      const Vec2 x = d.position()[k];
      const Real r = d.radius()[k];
      if (wall.shape() == Wall::Shape::line) {
        const Real dist = (x - wall.line_point()).dot(wall.line_normal());
        if (dist > 0 && dist - r < alert)
          out.push_back({k, w, 0, x - dist * wall.line_normal(), wall.line_normal(), dist});
        continue;
      }
      for (int s = 0; s < wall.n_segments(); ++s) {
        const auto seg = wall.segment(s);
        const Vec2 mid = 0.5 * (seg.a + seg.b);
        const Vec2 xi = mid + box.minimum_image(x - mid);
        Real t;
        const Vec2 q = talus::geometry::closest_point_on_segment(xi, seg.a, seg.b, t);
        if (t >= 1.0 && s + 1 < wall.n_segments()) continue;  // vertex owned by piece s + 1
        const Real dist = (xi - q).norm();
        if (dist > 0 && dist - r < alert)
          out.push_back({k, w, s, q + (x - xi), (xi - q) / dist, dist});
      }
    }
  }
  return out;
}

void expect_same_wall_pairs(const std::vector<WallPair>& a, const std::vector<WallPair>& b) {
  ASSERT_EQ(a.size(), b.size());
  for (std::size_t k = 0; k < a.size(); ++k) {
    ASSERT_EQ(a[k].disk, b[k].disk) << "pair " << k;
    ASSERT_EQ(a[k].wall, b[k].wall) << "pair " << k;
    ASSERT_EQ(a[k].piece, b[k].piece) << "pair " << k;
    EXPECT_NEAR((a[k].closest - b[k].closest).norm(), 0.0, 1e-12) << "pair " << k;
    EXPECT_NEAR((a[k].normal - b[k].normal).norm(), 0.0, 1e-12) << "pair " << k;
    EXPECT_NEAR(a[k].distance, b[k].distance, 1e-12) << "pair " << k;
  }
}

Wall fixed_wall(const char* name, Wall::Shape shape, std::vector<Vec2> points,
                const Vec2& normal = Vec2::Zero()) {
  return Wall(name, shape, std::move(points), normal, 0, AxisDrive{}, AxisDrive{}, 0.0);
}

}  // namespace

TEST(Detection, RandomPolydisperseOpenDomain) {
  for (std::uint64_t seed = 1; seed <= 20; ++seed) {
    // Size ratio 1:10, dense enough to have many pairs (overlaps allowed here).
    const DiskStore d = random_disks(400, 0.1, 1.0, 0, 20, -5, 15, seed);
    const std::size_t n = check_pairs(d, PeriodicBox(), 0.05);
    EXPECT_GT(n, 200u) << "seed " << seed;
  }
}

TEST(Detection, FewLargeManySmall) {
  // A handful of disks 10x larger than the rest sets a coarse cell size.
  DiskStore d = random_disks(500, 0.1, 0.15, 0, 30, 0, 30, 3);
  std::mt19937_64 rng(4);
  std::uniform_real_distribution<Real> u(0, 30);
  for (int k = 0; k < 10; ++k) d.add(1000 + k, Vec2(u(rng), u(rng)), 1.5, 1.0, 0);
  EXPECT_GT(check_pairs(d, PeriodicBox(), 0.02), 50u);
}

TEST(Detection, SparseSpreadOutSet) {
  // Sparse: the grid is coarsened to keep about n cells.
  const DiskStore d = random_disks(300, 0.1, 1.0, 0, 2000, 0, 2000, 5);
  check_pairs(d, PeriodicBox(), 0.1);
  // Clustered in two far-apart groups.
  DiskStore e = random_disks(200, 0.1, 1.0, 0, 10, 0, 10, 6);
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<Real> u(0, 10);
  for (int k = 0; k < 200; ++k) e.add(500 + k, Vec2(500 + u(rng), 300 + u(rng)), 0.5, 1.0, 0);
  EXPECT_GT(check_pairs(e, PeriodicBox(), 0.1), 100u);
}

TEST(Detection, PeriodicBoxWithDisksNearBothEdges) {
  for (std::uint64_t seed = 1; seed <= 20; ++seed) {
    const Real x0 = -3.0, x1 = 17.0;
    const PeriodicBox box(x0, x1);
    DiskStore d = random_disks(300, 0.1, 1.0, x0, x1, 0, 20, seed);
    // Disks straddling the periodic boundary: just inside each edge.
    std::mt19937_64 rng(100 + seed);
    std::uniform_real_distribution<Real> uy(0, 20), ur(0.1, 1.0), ue(0, 0.3);
    for (int k = 0; k < 40; ++k) {
      d.add(1000 + 2 * k, Vec2(x0 + ue(rng), uy(rng)), ur(rng), 1.0, 0);
      d.add(1001 + 2 * k, Vec2(std::nextafter(x1, x0) - ue(rng), uy(rng)), ur(rng), 1.0, 0);
    }
    CellList cells;
    std::vector<DiskPair> fast;
    cells.find_pairs(d, d.size(), box, 0.05, fast);
    // Some pairs exist only through the periodic image.
    int across = 0;
    for (const auto& p : fast) {
      const Vec2 raw = d.position()[p.i] - d.position()[p.j];
      if (std::abs(raw.x() - p.branch.x()) > 1) ++across;
    }
    EXPECT_GT(across, 0) << "seed " << seed;
    check_pairs(d, box, 0.05);
  }
}

TEST(Detection, NarrowPeriodicBoxesOneToFourColumns) {
  // Cell size 2 r_max + alert = 2.1: widths giving 1, 2, 3 and 4 columns.
  for (Real width : {2.5, 3.0, 4.5, 6.4, 8.5}) {
    for (std::uint64_t seed = 1; seed <= 10; ++seed) {
      const PeriodicBox box(0.0, width);
      DiskStore d = random_disks(200, 0.1, 0.5, 0, width, 0, 40, seed);
      d.add(999, Vec2(0.5 * width, 20), 1.0, 1.0, 0);  // the largest disk sets the cell size
      const std::size_t n = check_pairs(d, box, 0.1);
      EXPECT_GT(n, 20u) << "width " << width << " seed " << seed;
    }
  }
}

TEST(Detection, EmptyAndSingleDisk) {
  CellList cells;
  std::vector<DiskPair> out;
  DiskStore none;
  cells.find_pairs(none, 0, PeriodicBox(), 0.1, out);
  EXPECT_TRUE(out.empty());
  DiskStore one;
  one.add(0, Vec2(1, 1), 0.5, 1.0, 0);
  cells.find_pairs(one, 1, PeriodicBox(0, 10), 0.1, out);
  EXPECT_TRUE(out.empty());
}

TEST(Detection, WallPairsRandomSegmentsPolylinesLines) {
  for (bool periodic : {false, true}) {
    for (std::uint64_t seed = 1; seed <= 10; ++seed) {
      const PeriodicBox box = periodic ? PeriodicBox(0.0, 20.0) : PeriodicBox();
      const DiskStore d = random_disks(400, 0.1, 1.0, 0, 20, 0, 20, seed);
      std::vector<Wall> walls;
      walls.push_back(fixed_wall("floor", Wall::Shape::line, {Vec2(0, 1.0)}, Vec2(0, 1)));
      walls.push_back(fixed_wall("roof", Wall::Shape::line, {Vec2(0, 19.0)}, Vec2(0, -1)));
      // A segment crossing the periodic boundary region, another inside.
      walls.push_back(fixed_wall("seg", Wall::Shape::segment, {Vec2(-1, 5), Vec2(3, 6)}));
      walls.push_back(fixed_wall("seg2", Wall::Shape::segment, {Vec2(8, 12), Vec2(12, 9)}));
      // A zig-zag polyline with convex and concave vertices, one vertex near x = 20.
      walls.push_back(fixed_wall(
          "zigzag", Wall::Shape::polyline,
          {Vec2(2, 15), Vec2(6, 13), Vec2(10, 16), Vec2(14, 13), Vec2(19.8, 15), Vec2(23, 14)}));
      CellList cells;
      std::vector<DiskPair> pairs;
      std::vector<WallPair> fast;
      cells.find_pairs(d, d.size(), box, 0.1, pairs);
      cells.find_wall_pairs(d, d.size(), walls, box, 0.1, fast);
      std::vector<WallPair> brute = wall_pairs_brute(d, walls, box, 0.1);
      std::sort(brute.begin(), brute.end(), [](const WallPair& p, const WallPair& q) {
        return std::tie(p.disk, p.wall, p.piece) < std::tie(q.disk, q.wall, q.piece);
      });
      expect_same_wall_pairs(fast, brute);
      EXPECT_GT(fast.size(), 40u);
    }
  }
}

TEST(Detection, PolylineInteriorVertexCountedOnce) {
  // A roof-shaped polyline: the disk above the apex touches the vertex only.
  std::vector<Wall> walls;
  walls.push_back(fixed_wall("roof", Wall::Shape::polyline, {Vec2(0, 0), Vec2(5, 2), Vec2(10, 0)}));
  DiskStore d;
  d.add(0, Vec2(5, 2.5), 0.45, 1.0, 0);  // above the apex (convex vertex), gap 0.05
  d.add(1, Vec2(1, 5), 0.5, 1.0, 0);     // far away
  CellList cells;
  std::vector<DiskPair> pairs;
  std::vector<WallPair> out;
  cells.find_pairs(d, d.size(), PeriodicBox(), 0.1, pairs);
  cells.find_wall_pairs(d, d.size(), walls, PeriodicBox(), 0.1, out);
  ASSERT_EQ(out.size(), 1u);
  EXPECT_EQ(out[0].disk, 0);
  EXPECT_EQ(out[0].piece, 1);  // the vertex belongs to the piece that starts there
  EXPECT_NEAR((out[0].closest - Vec2(5, 2)).norm(), 0, 1e-12);
  EXPECT_NEAR((out[0].normal - Vec2(0, 1)).norm(), 0, 1e-12);
  EXPECT_NEAR(out[0].distance, 0.5, 1e-12);
}

TEST(Detection, PolylineConcaveCornerTouchesBothPieces) {
  // A V-shaped valley: a disk sitting in it touches both pieces (two contacts).
  std::vector<Wall> walls;
  walls.push_back(
      fixed_wall("valley", Wall::Shape::polyline, {Vec2(-5, 5), Vec2(0, 0), Vec2(5, 5)}));
  DiskStore d;
  const Real r = 1.0;
  d.add(0, Vec2(0, std::sqrt(2.0) * r + 0.01), r, 1.0, 0);
  CellList cells;
  std::vector<DiskPair> pairs;
  std::vector<WallPair> out;
  cells.find_pairs(d, 1, PeriodicBox(), 0.1, pairs);
  cells.find_wall_pairs(d, 1, walls, PeriodicBox(), 0.1, out);
  ASSERT_EQ(out.size(), 2u);
  EXPECT_EQ(out[0].piece, 0);
  EXPECT_EQ(out[1].piece, 1);
  EXPECT_NEAR(out[0].normal.dot(Vec2(1, 1).normalized()), 1.0, 1e-12);
  EXPECT_NEAR(out[1].normal.dot(Vec2(-1, 1).normalized()), 1.0, 1e-12);
}

TEST(Detection, SegmentThroughPeriodicImage) {
  // A short segment near x_min; a disk near x_max touches it through the periodic image.
  const PeriodicBox box(0.0, 10.0);
  std::vector<Wall> walls;
  walls.push_back(fixed_wall("ledge", Wall::Shape::segment, {Vec2(0.0, 1.0), Vec2(1.0, 1.0)}));
  DiskStore d;
  d.add(0, Vec2(9.9, 1.55), 0.5, 1.0, 0);  // image at x = -0.1: closest point (0, 1)
  d.add(1, Vec2(5.0, 1.55), 0.5, 1.0, 0);  // far from the ledge
  CellList cells;
  std::vector<DiskPair> pairs;
  std::vector<WallPair> out;
  cells.find_pairs(d, d.size(), box, 0.1, pairs);
  cells.find_wall_pairs(d, d.size(), walls, box, 0.1, out);
  ASSERT_EQ(out.size(), 1u);
  EXPECT_EQ(out[0].disk, 0);
  // The closest point is given in the frame of the disk's own position (x = 10).
  EXPECT_NEAR((out[0].closest - Vec2(10.0, 1.0)).norm(), 0, 1e-12);
  EXPECT_NEAR(out[0].distance, std::hypot(0.1, 0.55), 1e-12);
  // Without periodicity, no contact.
  cells.find_pairs(d, d.size(), PeriodicBox(), 0.1, pairs);
  cells.find_wall_pairs(d, d.size(), walls, PeriodicBox(), 0.1, out);
  EXPECT_TRUE(out.empty());
}

TEST(Detection, LineWallAlertAndLostDisks) {
  std::vector<Wall> walls;
  walls.push_back(fixed_wall("floor", Wall::Shape::line, {Vec2(0, 0)}, Vec2(0, 2)));  // normalised
  DiskStore d;
  d.add(0, Vec2(0, 0.55), 0.5, 1.0, 0);  // gap 0.05 < alert
  d.add(1, Vec2(3, 0.65), 0.5, 1.0, 0);  // gap 0.15 > alert
  d.add(2, Vec2(6, 0.3), 0.5, 1.0, 0);   // overlapping: contact
  d.add(3, Vec2(9, -0.2), 0.5, 1.0, 0);  // centre below the line: lost, not a contact
  CellList cells;
  std::vector<DiskPair> pairs;
  std::vector<WallPair> out;
  cells.find_pairs(d, d.size(), PeriodicBox(), 0.1, pairs);
  cells.find_wall_pairs(d, d.size(), walls, PeriodicBox(), 0.1, out);
  ASSERT_EQ(out.size(), 2u);
  EXPECT_EQ(out[0].disk, 0);
  EXPECT_EQ(out[1].disk, 2);
  EXPECT_NEAR(out[0].distance, 0.55, 1e-14);
  EXPECT_NEAR((out[1].closest - Vec2(6, 0)).norm(), 0, 1e-14);
}

namespace {

/// The detection before the cells were matched to the size distribution (commit 09346b0):
/// cells 2 r_max + alert wide, a half stencil of the 8 neighbours, the pairs sorted by (i, j).
/// Kept here as the reference the new cells must agree with bit for bit; `tests` counts its
/// distance tests.
std::vector<DiskPair> find_pairs_wide_cells(const DiskStore& disks, Index n, const PeriodicBox& box,
                                            Real alert, std::int64_t& tests) {
  std::vector<DiskPair> out;
  tests = 0;
  if (n == 0) return out;
  const auto& x = disks.position();
  Real r_max = 0;
  Vec2 lo = x[0], hi = x[0];
  for (Index k = 0; k < n; ++k) {
    r_max = std::max(r_max, disks.radius()[k]);
    lo = lo.cwiseMin(x[k]);
    hi = hi.cwiseMax(x[k]);
  }
  const bool periodic = box.periodic();
  Real cell = 2 * r_max + alert;
  const Real area = std::max((hi.x() - lo.x()) * (hi.y() - lo.y()), Real(0));
  if (area > 4.0 * n * cell * cell) cell = std::sqrt(area / (4.0 * n));
  int nx;
  Real x0;
  if (periodic) {
    x0 = box.x_min();
    nx = std::max(1, static_cast<int>(std::floor(box.length() / cell)));
    if (nx < 3) nx = 1;
  } else {
    x0 = lo.x();
    nx = static_cast<int>(std::floor((hi.x() - lo.x()) / cell)) + 1;
  }
  const int ny = static_cast<int>(std::floor((hi.y() - lo.y()) / cell)) + 1;
  const Real col = periodic ? box.length() / nx : cell;
  std::vector<std::vector<Index>> cells(static_cast<std::size_t>(nx) * ny);
  for (Index k = 0; k < n; ++k) {
    const int cx = std::clamp(static_cast<int>(std::floor((x[k].x() - x0) / col)), 0, nx - 1);
    const int cy = std::clamp(static_cast<int>(std::floor((x[k].y() - lo.y()) / cell)), 0, ny - 1);
    cells[static_cast<std::size_t>(cy * nx + cx)].push_back(k);
  }
  auto test = [&](Index a, Index b) {
    ++tests;
    Real dx = x[a].x() - x[b].x();
    if (periodic) dx = talus::detection::minimum_image_x(dx, box.length());
    const Real dy = x[a].y() - x[b].y();
    const Real reach = disks.radius()[a] + disks.radius()[b] + alert;
    if (dx * dx + dy * dy < reach * reach) {
      const Vec2 branch(dx, dy);
      out.push_back(a < b ? DiskPair{a, b, branch} : DiskPair{b, a, -branch});
    }
  };
  static const int kStencil[4][2] = {{1, 0}, {-1, 1}, {0, 1}, {1, 1}};
  for (int cy = 0; cy < ny; ++cy) {
    for (int cx = 0; cx < nx; ++cx) {
      const auto& here = cells[static_cast<std::size_t>(cy * nx + cx)];
      for (std::size_t a = 0; a < here.size(); ++a) {
        for (std::size_t b = a + 1; b < here.size(); ++b) test(here[a], here[b]);
        for (const auto& s : kStencil) {
          int qx = cx + s[0];
          const int qy = cy + s[1];
          if (qy >= ny || (nx == 1 && s[0] != 0)) continue;
          if (periodic) {
            qx = (qx + nx) % nx;
          } else if (qx < 0 || qx >= nx) {
            continue;
          }
          for (Index b : cells[static_cast<std::size_t>(qy * nx + qx)]) test(here[a], b);
        }
      }
    }
  }
  std::sort(out.begin(), out.end(), [](const DiskPair& p, const DiskPair& q) {
    return std::tie(p.i, p.j) < std::tie(q.i, q.j);
  });
  return out;
}

/// n disks of diameters in [d_min, d_max] uniform by volume fraction (number density ~ 1/d^2,
/// the shear scene's distribution), covering `fraction` of [0, w) x [0, h) (overlaps allowed).
DiskStore volume_uniform_disks(Real d_min, Real d_max, Real w, Real h, Real fraction,
                               std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<Real> u(0, 1);
  DiskStore d;
  Real covered = 0;
  for (int k = 0; covered < fraction * w * h; ++k) {
    const Real dd = 1 / (1 / d_min + (1 / d_max - 1 / d_min) * u(rng));
    d.add(k, Vec2(w * u(rng), h * u(rng)), 0.5 * dd, 1.0, 0);
    covered += 0.25 * M_PI * dd * dd;
  }
  return d;
}

}  // namespace

TEST(Detection, SizeMatchedCellsFindTheWideCellsPairsBitForBit) {
  // The shear scene's 1:4 sizes, open and periodic, dense and loose, alerts small and large:
  // the same pairs in the same order with bit-identical branch vectors, from fewer tests.
  std::int64_t old_tests = 0, new_tests = 0;
  for (bool periodic : {false, true}) {
    for (Real fraction : {0.3, 0.85}) {
      for (Real alert : {0.005, 0.3}) {
        for (std::uint64_t seed = 1; seed <= 4; ++seed) {
          const Real w = 40, h = 30;
          const DiskStore d = volume_uniform_disks(0.6, 2.4, w, h, fraction, seed);
          const PeriodicBox box = periodic ? PeriodicBox(0.0, w) : PeriodicBox();
          std::int64_t t = 0;
          const std::vector<DiskPair> ref = find_pairs_wide_cells(d, d.size(), box, alert, t);
          CellList cells;
          std::vector<DiskPair> got;
          cells.find_pairs(d, d.size(), box, alert, got);
          ASSERT_EQ(got.size(), ref.size()) << periodic << " " << fraction << " " << alert;
          for (std::size_t k = 0; k < ref.size(); ++k) {
            ASSERT_EQ(got[k].i, ref[k].i) << "pair " << k;
            ASSERT_EQ(got[k].j, ref[k].j) << "pair " << k;
            ASSERT_EQ(got[k].branch.x(), ref[k].branch.x()) << "pair " << k;
            ASSERT_EQ(got[k].branch.y(), ref[k].branch.y()) << "pair " << k;
          }
          if (periodic && fraction > 0.5) {
            int across = 0;
            for (const auto& p : got)
              if (std::abs(d.position()[p.i].x() - d.position()[p.j].x() - p.branch.x()) > 1)
                ++across;
            EXPECT_GT(across, 0);
          }
          old_tests += t;
          new_tests += cells.tests();
        }
      }
    }
  }
  // A deterministic count, not a timing: the matched cells test well under the wide cells'
  // candidates on this distribution.
  EXPECT_LT(new_tests, old_tests / 2) << new_tests << " vs " << old_tests;
}

TEST(Detection, SizeMatchedCellsNarrowPeriodicBoxes) {
  // Widths around 2 k + 1 columns of the finer cells, where the scan falls back to one column.
  for (Real width : {2.0, 3.5, 5.0, 7.5, 11.0}) {
    for (std::uint64_t seed = 1; seed <= 5; ++seed) {
      const DiskStore d = volume_uniform_disks(0.6, 2.4, width, 30, 0.8, seed);
      const PeriodicBox box(0.0, width);
      std::int64_t t = 0;
      const std::vector<DiskPair> ref = find_pairs_wide_cells(d, d.size(), box, 0.05, t);
      CellList cells;
      std::vector<DiskPair> got;
      cells.find_pairs(d, d.size(), box, 0.05, got);
      ASSERT_EQ(got.size(), ref.size()) << "width " << width;
      for (std::size_t k = 0; k < ref.size(); ++k) {
        ASSERT_EQ(got[k].i, ref[k].i);
        ASSERT_EQ(got[k].j, ref[k].j);
        ASSERT_EQ(got[k].branch.x(), ref[k].branch.x());
        ASSERT_EQ(got[k].branch.y(), ref[k].branch.y());
      }
      check_pairs(d, box, 0.05);
    }
  }
}

namespace {

/// The pairs and their branch vectors, bit for bit (a zero's sign aside).
void expect_identical_pairs(const std::vector<DiskPair>& a, const std::vector<DiskPair>& b) {
  ASSERT_EQ(a.size(), b.size());
  for (std::size_t k = 0; k < a.size(); ++k) {
    ASSERT_EQ(a[k].i, b[k].i) << "pair " << k;
    ASSERT_EQ(a[k].j, b[k].j) << "pair " << k;
    ASSERT_EQ(a[k].branch.x(), b[k].branch.x()) << "pair " << k;
    ASSERT_EQ(a[k].branch.y(), b[k].branch.y()) << "pair " << k;
  }
}

}  // namespace

TEST(VerletPairs, GiveAFreshCellListsPairsAndWallPairsBitForBitWhileTheDisksMove) {
  // 400 disks (1:10 sizes) jiggle with steps of random length, now and then one jumps far and
  // the alert distance changes from step to step: at every step the reused candidates give
  // the pairs a new cell list finds, in the same order with the same branches, and the wall
  // pairs found on the old cells with the displacement as slack are those of new cells.
  for (bool periodic : {false, true}) {
    const PeriodicBox box = periodic ? PeriodicBox(0.0, 20.0) : PeriodicBox();
    DiskStore d = random_disks(400, 0.1, 1.0, 0, 20, 0, 20, 7);
    std::vector<Wall> walls;
    walls.push_back(fixed_wall("floor", Wall::Shape::line, {Vec2(0, 1.0)}, Vec2(0, 1)));
    walls.push_back(fixed_wall("seg", Wall::Shape::segment, {Vec2(-1, 5), Vec2(3, 6)}));
    walls.push_back(fixed_wall(
        "zigzag", Wall::Shape::polyline,
        {Vec2(2, 15), Vec2(6, 13), Vec2(10, 16), Vec2(14, 13), Vec2(19.8, 15), Vec2(23, 14)}));
    std::mt19937_64 rng(periodic ? 11 : 12);
    std::uniform_real_distribution<Real> u(-1, 1), step(0, 0.004), alert_of(0.05, 0.1);
    CellList reused_cells;
    talus::detection::VerletPairs verlet;
    verlet.set_skin(0.1);
    int steps = 0;
    for (; steps < 300; ++steps) {
      const Real s = step(rng);
      for (Index k = 0; k < d.size(); ++k) {
        Vec2& x = d.position()[k];
        x += s * Vec2(u(rng), u(rng));
        if (periodic) x.x() = box.x_min() + std::fmod(x.x() - box.x_min() + 20.0, 20.0);
      }
      if (steps % 97 == 50) d.position()[steps % 400] += Vec2(0.5, 0.3);  // a jump
      const Real alert = alert_of(rng);
      std::vector<DiskPair> reused, fresh;
      verlet.find_pairs(reused_cells, d, d.size(), box, alert, reused);
      CellList cells;
      cells.find_pairs(d, d.size(), box, alert, fresh);
      expect_identical_pairs(reused, fresh);
      std::vector<WallPair> reused_walls, fresh_walls;
      reused_cells.find_wall_pairs(d, d.size(), walls, box, alert, reused_walls, verlet.moved());
      cells.find_wall_pairs(d, d.size(), walls, box, alert, fresh_walls);
      expect_same_wall_pairs(reused_walls, fresh_walls);
      if (HasFatalFailure()) return;
    }
    // The candidates were reused most of the time, and rebuilt when they had to be.
    EXPECT_GT(verlet.builds(), 5) << "periodic " << periodic;
    EXPECT_LT(verlet.builds(), steps / 3) << "periodic " << periodic;
    // A reordering the caller does not announce rebuilds too.
    const std::int64_t before = verlet.builds();
    std::vector<DiskPair> pairs;
    DiskStore swapped;
    for (Index k = d.size() - 1; k >= 0; --k)
      swapped.add(d.global_id()[k], d.position()[k], d.radius()[k], 1.0, 0);
    verlet.find_pairs(reused_cells, swapped, swapped.size(), box, 0.05, pairs);
    EXPECT_EQ(verlet.builds(), before + 1);
  }
}
