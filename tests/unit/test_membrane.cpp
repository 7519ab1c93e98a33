// Membranes of the biaxial test: chain selection, force shares, mean width; prepared-sample
// files; the biaxial summary (peak, residual, dilatancy) on synthetic curves.
#include <gtest/gtest.h>
#include <hdf5.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <random>

#include <unistd.h>

#include "talus/core/error.hpp"
#include "talus/prep/membrane.hpp"
#include "talus/prep/sample_file.hpp"
#include "talus/protocols/biaxial.hpp"

namespace {

using namespace talus;
using prep::Side;
namespace fs = std::filesystem;

// A square lattice of touching disks of radius 1, columns x = 1, 3, ..., rows y = 1, 3, ...:
// between walls x = 0 and x = 2 nx, floor 0, top 2 ny.
void square_lattice(int nx, int ny, std::vector<Vec2>& x, std::vector<Real>& r) {
  for (int j = 0; j < ny; ++j)
    for (int i = 0; i < nx; ++i) {
      x.emplace_back(1 + 2 * i, 1 + 2 * j);
      r.push_back(1.0);
    }
}

TEST(Membrane, SquareLatticeChainIsTheOuterColumn) {
  std::vector<Vec2> x;
  std::vector<Real> r;
  square_lattice(5, 8, x, r);
  const auto left = prep::boundary_chain(x, r, Side::left, 0.0, 0.0, 16.0, 0.02);
  const auto right = prep::boundary_chain(x, r, Side::right, 10.0, 0.0, 16.0, 0.02);
  ASSERT_EQ(left.size(), 8u);
  ASSERT_EQ(right.size(), 8u);
  for (int j = 0; j < 8; ++j) {
    EXPECT_EQ(left[j], 5 * j) << j;
    EXPECT_EQ(right[j], 5 * j + 4) << j;
  }
}

// A hexagonal packing with alternate rows shifted by r: odd rows do not touch the left wall.
// The chain must go bottom to top through touching disks only, each once, and include every
// disk that touches the wall.
TEST(Membrane, HexagonalChainIsConnectedAndCoversTheWall) {
  std::vector<Vec2> x;
  std::vector<Real> r;
  const Real h = std::sqrt(3.0);
  const int ny = 9;
  for (int j = 0; j < ny; ++j)
    for (int i = 0; i < 6; ++i) {
      if (j % 2 == 1 && i == 5) continue;
      x.emplace_back(1 + 2 * i + (j % 2), 1 + h * j);
      r.push_back(1.0);
    }
  const Real top = 2 + h * (ny - 1);
  const auto chain = prep::boundary_chain(x, r, Side::left, 0.0, 0.0, top, 0.02);
  ASSERT_GE(chain.size(), static_cast<std::size_t>(ny));
  EXPECT_NEAR(x[chain.front()].y(), 1.0, 1e-12);
  EXPECT_NEAR(x[chain.back()].y() + 1, top, 1e-9);
  std::vector<int> seen(x.size(), 0);
  for (std::size_t k = 0; k < chain.size(); ++k) {
    EXPECT_EQ(seen[chain[k]]++, 0) << "disk listed twice";
    if (k + 1 < chain.size()) {
      const Real gap = (x[chain[k]] - x[chain[k + 1]]).norm() - 2;
      EXPECT_LT(gap, 0.04 + 1e-12) << "consecutive disks do not touch";
    }
  }
  for (std::size_t k = 0; k < x.size(); ++k)
    if (x[k].x() - r[k] < 1e-9) {
      EXPECT_EQ(seen[k], 1) << "wall disk " << k << " not in chain";
    }
  // One disk per row: the walk hugs the wall (odd rows' first disk at x = 2).
  EXPECT_EQ(chain.size(), static_cast<std::size_t>(ny));
}

TEST(Membrane, CornerRattlerIsLoose) {
  std::vector<Vec2> x;
  std::vector<Real> r;
  square_lattice(3, 4, x, r);
  // The top-left disk (index 9) becomes a small rattler in the corner, touching the left and
  // top walls and no disk: the chain turns in front of it, it is loaded as a loose disk.
  x[9] = Vec2(0.3, 7.7);
  r[9] = 0.3;
  const auto chain = prep::boundary_chain(x, r, Side::left, 0.0, 0.0, 8.0, 0.02);
  EXPECT_EQ(chain, (std::vector<Index>{0, 3, 6, 7, 10}));
  const auto loose = prep::loose_wall_disks(x, r, Side::left, 0.0, 0.02, chain);
  ASSERT_EQ(loose.size(), 1u);
  EXPECT_EQ(loose[0], 9);
}

TEST(Membrane, NoDiskAgainstTheWallIsAnError) {
  std::vector<Vec2> x;
  std::vector<Real> r;
  square_lattice(3, 3, x, r);
  try {
    prep::boundary_chain(x, r, Side::left, -1.0, 0.0, 6.0, 0.02);
    FAIL() << "expected an error";
  } catch (const RuntimeError& e) {
    EXPECT_NE(std::string(e.what()).find("left wall"), std::string::npos) << e.what();
  }
}

TEST(Membrane, DisconnectedSideIsAnError) {
  std::vector<Vec2> x;
  std::vector<Real> r;
  square_lattice(1, 3, x, r);
  x[2].y() += 0.5;  // a gap between the second and third disk of the column
  EXPECT_THROW(prep::boundary_chain(x, r, Side::left, 0.0, 0.0, 6.5, 0.02), RuntimeError);
}

TEST(Membrane, ForcesSumToPressureTimesHeight) {
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<Real> u(0.0, 50.0);
  for (int trial = 0; trial < 20; ++trial) {
    std::vector<Real> y(2 + trial);
    for (Real& v : y) v = u(rng);  // any order: shares are clipped at 0, the sum holds
    const Real p = 3.5e6, floor = -1.0, top = 52.0;
    const auto f = prep::membrane_forces(y, floor, top, p);
    Real sum = 0;
    for (Real v : f) {
      EXPECT_GE(v, 0.0);
      sum += v;
    }
    EXPECT_NEAR(sum, p * (top - floor), 1e-9 * p * (top - floor));
  }
}

TEST(Membrane, CoveredHeightsOfARegularColumn) {
  // Disks at y = 1, 3, 5, 7 between floor 0 and top 8: heights 2, 2, 2, 2.
  const auto h = prep::covered_heights({1, 3, 5, 7}, 0, 8);
  for (Real v : h) EXPECT_DOUBLE_EQ(v, 2.0);
  // Uneven: y = 1, 2, 6 under top 10: [0, 1.5], [1.5, 4], [4, 10].
  const auto g = prep::covered_heights({1, 2, 6}, 0, 10);
  EXPECT_DOUBLE_EQ(g[0], 1.5);
  EXPECT_DOUBLE_EQ(g[1], 2.5);
  EXPECT_DOUBLE_EQ(g[2], 6.0);
}

TEST(Membrane, MeanWidthOfStraightColumns) {
  std::vector<Vec2> left, right;
  std::vector<Real> rl, rr;
  for (int j = 0; j < 5; ++j) {
    left.emplace_back(1, 1 + 2 * j);
    right.emplace_back(9, 1 + 2 * j);
    rl.push_back(1);
    rr.push_back(1);
  }
  EXPECT_NEAR(prep::mean_width(left, rl, right, rr, 0, 10), 10.0, 1e-12);
  // Bulge the middle disks outward by 1: the area grows by the two triangles-trapezoids.
  left[2].x() -= 1;
  right[2].x() += 1;
  const Real w = prep::mean_width(left, rl, right, rr, 0, 10);
  // Each side adds a triangle of base 4 (y from 3 to 7) and height 1: area 2.
  EXPECT_NEAR(w, 10.0 + 2 * 2.0 / 10.0, 1e-12);
}

TEST(Membrane, PolygonAndDistanceOutside) {
  // Straight chains at x = 1 and x = 9 from y = 1 to y = 9, floor 0, top wall 10: the polygon
  // is the rectangle [1, 9] x [0, 10].
  std::vector<Vec2> left, right;
  for (int j = 0; j < 5; ++j) {
    left.emplace_back(1, 1 + 2 * j);
    right.emplace_back(9, 1 + 2 * j);
  }
  const std::vector<Vec2> poly = prep::membrane_polygon(left, right, 0, 10);
  ASSERT_EQ(poly.size(), 14u);
  EXPECT_EQ(poly.front(), Vec2(1, 0));
  EXPECT_EQ(poly[6], Vec2(1, 10));
  EXPECT_EQ(poly[7], Vec2(9, 10));
  EXPECT_EQ(poly.back(), Vec2(9, 0));
  EXPECT_EQ(prep::distance_outside(poly, Vec2(5, 5)), 0);
  EXPECT_EQ(prep::distance_outside(poly, Vec2(1.5, 9.5)), 0);
  EXPECT_NEAR(prep::distance_outside(poly, Vec2(11, 5)), 2, 1e-15);
  EXPECT_NEAR(prep::distance_outside(poly, Vec2(-0.5, 4)), 1.5, 1e-15);
  EXPECT_NEAR(prep::distance_outside(poly, Vec2(12, 14)), 5, 1e-14);  // from the corner (9, 10)
  EXPECT_NEAR(prep::distance_outside(poly, Vec2(5, -0.25)), 0.25, 1e-15);
  // A chain bent inwards: a point between it and the old wall is outside.
  right[2].x() = 6;
  const std::vector<Vec2> bent = prep::membrane_polygon(left, right, 0, 10);
  // (from the segment (9, 3)-(6, 5): |(-3, 2) x (-1, 2)| / sqrt(13))
  EXPECT_NEAR(prep::distance_outside(bent, Vec2(8, 5)), 4 / std::sqrt(13.0), 1e-12);
  EXPECT_EQ(prep::distance_outside(bent, Vec2(5, 5)), 0);
}

// ---- prepared sample files ------------------------------------------------------------------

fs::path temp_dir(const std::string& name) {
  const fs::path d =
      fs::temp_directory_path() / ("talus_test_" + name + "_" + std::to_string(::getpid()));
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

prep::PreparedSample example_sample() {
  prep::PreparedSample s;
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<Real> u(0.0, 1.0);
  for (int k = 0; k < 30; ++k) {
    s.position.emplace_back(10 * u(rng), 20 * u(rng) + 1e-17 * k);
    s.radius.push_back(0.5 + u(rng));
  }
  s.material = "grain";
  s.density = 2600;
  s.x_left = 0;
  s.x_right = 10.25;
  s.y_floor = 0;
  s.y_top = 21.5;
  s.membrane_left = {0, 3, 5};
  s.membrane_right = {1, 2};
  s.loose_left = {7};
  s.packing_fraction = 0.83;
  s.coordination = 3.7;
  s.coordination_nonrattler = 3.95;
  s.relaxation_steps = 1234;
  s.relaxation_time = 1.234;
  s.preparation = "[sample]\ncount = 30\n";
  s.talus_version = "test";
  return s;
}

TEST(SampleFile, RoundTripIsExact) {
  const fs::path d = temp_dir("sample_rt");
  const std::string path = (d / "sub" / "s.h5").string();
  const prep::PreparedSample s = example_sample();
  prep::write_sample(path, s);
  EXPECT_FALSE(fs::exists(path + ".tmp"));
  const prep::PreparedSample t = prep::read_sample(path);
  ASSERT_EQ(t.position.size(), s.position.size());
  for (std::size_t k = 0; k < s.position.size(); ++k) {
    EXPECT_EQ(t.position[k], s.position[k]);  // bit for bit
    EXPECT_EQ(t.radius[k], s.radius[k]);
  }
  EXPECT_EQ(t.membrane_left, s.membrane_left);
  EXPECT_EQ(t.membrane_right, s.membrane_right);
  EXPECT_EQ(t.loose_left, s.loose_left);
  EXPECT_TRUE(t.loose_right.empty());
  EXPECT_EQ(t.preparation, s.preparation);
  EXPECT_EQ(t.material, "grain");
  EXPECT_EQ(t.x_right, 10.25);
  EXPECT_EQ(t.relaxation_steps, 1234);
  EXPECT_DOUBLE_EQ(t.coordination, 3.7);
  fs::remove_all(d);
}

std::string input_error_text(const std::string& path) {
  try {
    prep::read_sample(path);
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

TEST(SampleFile, BadFilesAreInputErrorsNamingTheFile) {
  const fs::path d = temp_dir("sample_bad");
  const std::string missing = (d / "none.h5").string();
  std::string msg = input_error_text(missing);
  EXPECT_NE(msg.find(missing), std::string::npos) << msg;
  EXPECT_NE(msg.find("talus prepare"), std::string::npos) << msg;

  const std::string text = (d / "text.h5").string();
  std::ofstream(text) << "not hdf5\n";
  msg = input_error_text(text);
  EXPECT_NE(msg.find("not an HDF5 file"), std::string::npos) << msg;

  // An HDF5 file that is not a sample.
  const std::string other = (d / "other.h5").string();
  H5Fclose(H5Fcreate(other.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT));
  msg = input_error_text(other);
  EXPECT_NE(msg.find("not a valid talus prepared sample"), std::string::npos) << msg;

  // A membrane id out of range.
  prep::PreparedSample s = example_sample();
  s.membrane_right = {1, 99};
  const std::string bad_id = (d / "bad_id.h5").string();
  prep::write_sample(bad_id, s);
  msg = input_error_text(bad_id);
  EXPECT_NE(msg.find("99"), std::string::npos) << msg;

  // Two coincident disks (issue 20: they gave a "W_nn = 0" solver failure, exit 1).
  s = example_sample();
  ASSERT_GE(s.position.size(), 3u);
  s.position[2] = s.position[0];
  const std::string twins = (d / "twins.h5").string();
  prep::write_sample(twins, s);
  msg = input_error_text(twins);
  EXPECT_NE(msg.find("disks 0 and 2 have the same centre"), std::string::npos) << msg;
  EXPECT_NE(msg.find(twins), std::string::npos) << msg;
  fs::remove_all(d);
}

// ---- the summary --------------------------------------------------------------------------

TEST(BiaxialSummary, PeakResidualAndDilatancyOfASyntheticCurve) {
  // sin(phi) rises to 0.6 at eps_q = 0.05, then decays to 0.4; eps_p = -0.2 eps_q + 0.001.
  std::vector<protocols::BiaxialRow> rows;
  const Real p = 2e6;
  for (int k = 0; k <= 1000; ++k) {
    const Real e = 0.0004 * k;  // to eps_q = 0.4
    const Real q = e < 0.05 ? 0.6 * e / 0.05 : 0.4 + 0.2 * std::exp(-(e - 0.05) / 0.03);
    protocols::BiaxialRow r;
    r.eps_q = e;
    r.eps_p = -0.2 * e + 0.001;
    r.sigma2 = p;
    r.sigma1 = p * (1 + q) / (1 - q);
    r.phi_deg = std::asin(q) * 180 / kPi;
    rows.push_back(r);
  }
  protocols::BiaxialSpec
      b;  // defaults: residual [0.7, 1] of the final eps_q, dilatancy [0.01, 0.05]
  const auto s = protocols::summarize_biaxial(rows, b);
  ASSERT_TRUE(s.has_peak && s.has_residual && s.has_dilatancy && s.has_max);
  // The largest phi of a row, and the peak of the smoothed curve (a 0.002 window, 5 rows, at
  // 0.0504: 36.577 deg, 0.29 deg below the corner), followed by the softening.
  EXPECT_NEAR(s.max_phi_deg, std::asin(0.6) * 180 / kPi, 1e-9);
  EXPECT_NEAR(s.max_eps_q, 0.05, 1e-12);
  EXPECT_EQ(s.peak.status, analysis::PeakStatus::found);
  EXPECT_NEAR(s.peak_phi_deg, 36.577, 0.01);
  EXPECT_LT(s.peak_phi_deg, s.max_phi_deg);
  EXPECT_NEAR(s.peak_eps_q, 0.05, 0.001);
  EXPECT_NEAR(s.peak_sigma2, p, 1e-6);
  EXPECT_NEAR(s.peak_from, 0.0, 1e-12);
  EXPECT_NEAR(s.peak_to, s.residual_from, 1e-12);  // default: up to the residual window
  EXPECT_NEAR(s.residual_from, 0.28, 1e-12);
  EXPECT_NEAR(s.residual_to, 0.4, 1e-12);
  // Over [0.28, 0.4] the curve is within 2e-4 of 0.4 in sin(phi).
  EXPECT_NEAR(s.residual_phi_deg, std::asin(0.4) * 180 / kPi, 0.05);
  EXPECT_NEAR(s.psi_deg, std::asin(0.2) * 180 / kPi, 1e-9);
  // Absolute residual window.
  b.residual_relative = false;
  b.residual_from = 0.05;
  b.residual_to = 0.0501;
  const auto t = protocols::summarize_biaxial(rows, b);
  EXPECT_NEAR(t.residual_phi_deg, std::asin(0.6) * 180 / kPi, 1e-6);
  EXPECT_EQ(t.residual_rows, 1);
  // Judged against a residual at the peak's height, the curve never softened: no peak, but
  // still the largest phi of a row.
  EXPECT_FALSE(t.has_peak);
  EXPECT_EQ(t.peak.status, analysis::PeakStatus::no_softening);
  EXPECT_TRUE(t.has_max);
  // An explicit peak window after the corner: the largest smoothed angle in it is at its
  // start, and the curve softens from there by more than peak_drop.
  b.residual_relative = true;
  b.residual_from = 0.7;
  b.residual_to = 1.0;
  b.peak_from = 0.1;
  b.peak_to = 0.2;
  const auto u = protocols::summarize_biaxial(rows, b);
  ASSERT_TRUE(u.has_peak);
  EXPECT_NEAR(u.peak_eps_q, 0.1, 0.0005);
}

TEST(BiaxialSummary, EmptyHistoryHasNothing) {
  const auto s = protocols::summarize_biaxial({}, protocols::BiaxialSpec{});
  EXPECT_FALSE(s.has_peak || s.has_residual || s.has_dilatancy);
}

}  // namespace
