// The strength of a boundary line (thesis section 5.2.2, eqs. 5.1-5.4, Table 5.2;
// laws/line_strength.hpp): the relation both ways against the thesis's table.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <vector>

#include "talus/core/error.hpp"
#include "talus/laws/line_strength.hpp"

using talus::InputError;
using talus::kPi;
using talus::Real;
using talus::laws::kDenseLineLeverPerLength;
using talus::laws::line_contact_params;
using talus::laws::line_lever_per_length_of_diameters;
using talus::laws::line_limit_slope_deg;
using talus::laws::line_strength;
using talus::laws::LineContactParams;
using talus::laws::LineStrength;

namespace {

Real tan_deg(Real deg) {
  return std::tan(deg * kPi / 180.0);
}

/// The number of diagnostics of the InputError `f` throws (-1 when it throws none).
template <class F>
int diagnostics_of(F f) {
  try {
    f();
  } catch (const InputError& e) {
    return static_cast<int>(e.diagnostics().size());
  }
  return -1;
}

}  // namespace

// Table 5.2 of the thesis (peak: SR phi* 16.7 deg, c 30 kPa; BF 35 deg, 70 kPa; residual:
// SR 16.7, BF 26.6, SS 11.3 deg, c 0; weakened: SR 0, SS 11.3 deg, c 0) with the thesis's
// dense factor sum d / L = 1 (eq. 5.3) gives back the contact parameters it was made from.
TEST(LineStrength, Table52GivesTheThesisContactParameters) {
  const Real thesis_factor = 1.0;  // sum d / L = 1 as the lever sum: the thesis's l = d on a line
  struct Row {
    Real phi_deg, c, mu, sigma_a;
  };
  const Row rows[] = {
      {16.7, 30e3, 0.3, 100e3},  // SR, peak
      {35.0, 70e3, 0.7, 100e3},  // BF, peak
      {16.7, 0, 0.3, 0},         // SR, residual
      {26.6, 0, 0.5, 0},         // BF, residual
      {11.3, 0, 0.2, 0},         // SS, residual and weakened
      {0.0, 0, 0.0, 0},          // SR, weakened (mu_SR -> 0 beyond D_c)
  };
  for (const Row& r : rows) {
    const LineContactParams p = line_contact_params(r.phi_deg, r.c, thesis_factor);
    // The table's angles are rounded to 0.1 degree: tan 16.7 = 0.30001, tan 35 = 0.70021,
    // tan 26.6 = 0.50065, tan 11.3 = 0.19980.
    EXPECT_NEAR(p.friction, r.mu, 1e-3) << r.phi_deg;
    EXPECT_NEAR(p.bond_strength, r.sigma_a, 0.001 * r.sigma_a + 1e-9) << r.phi_deg;
    EXPECT_DOUBLE_EQ(p.friction, tan_deg(r.phi_deg));
  }
  // talus's lever on a wall is r, so a dense row has sum l / L = 1/2 and needs twice the
  // thesis's sigma_a for the same cohesion: 200 kN/m^2 for SR and BF.
  EXPECT_NEAR(line_contact_params(16.7, 30e3).bond_strength, 200e3, 200.0);
  EXPECT_NEAR(line_contact_params(35.0, 70e3).bond_strength, 200e3, 200.0);
  EXPECT_DOUBLE_EQ(kDenseLineLeverPerLength, 0.5);
  EXPECT_DOUBLE_EQ(line_lever_per_length_of_diameters(0.9), 0.45);
}

TEST(LineStrength, ContactParametersGiveTheTableStrengths) {
  // Thesis factor 1: SR (mu_s 0.3, sigma_a 100 kN/m) -> 16.70 deg, A* 100 kPa, c 30 kPa.
  const LineStrength sr = line_strength({0.3, 100e3}, 1.0);
  EXPECT_NEAR(sr.friction_angle_deg, 16.70, 0.005);
  EXPECT_DOUBLE_EQ(sr.adhesion, 100e3);
  EXPECT_NEAR(sr.cohesion, 30e3, 1e-9);
  const LineStrength bf = line_strength({0.7, 100e3}, 1.0);
  EXPECT_NEAR(bf.friction_angle_deg, 34.99, 0.005);
  EXPECT_NEAR(bf.cohesion, 70e3, 1e-9);
  EXPECT_NEAR(line_strength({0.5, 0}, 1.0).friction_angle_deg, 26.57, 0.005);  // BF residual
  EXPECT_NEAR(line_strength({0.2, 0}, 1.0).friction_angle_deg, 11.31, 0.005);  // SS
  // The same contact parameters in talus (dense row, l = r): half the adhesion.
  const LineStrength sr_talus = line_strength({0.3, 100e3});
  EXPECT_DOUBLE_EQ(sr_talus.adhesion, 50e3);
  EXPECT_NEAR(sr_talus.cohesion, 15e3, 1e-9);
  EXPECT_DOUBLE_EQ(sr_talus.friction_angle_deg, sr.friction_angle_deg);
  // A frictionless line has no cohesion, whatever its adhesion (eq. 5.4).
  const LineStrength slick = line_strength({0.0, 100e3}, 1.0);
  EXPECT_EQ(slick.friction_angle_deg, 0.0);
  EXPECT_EQ(slick.adhesion, 100e3);
  EXPECT_EQ(slick.cohesion, 0.0);
}

TEST(LineStrength, RoundTripsBothWays) {
  for (Real phi : {0.5, 11.3, 16.7, 26.6, 35.0, 60.0, 89.0})
    for (Real c : {0.0, 1.0, 30e3, 70e3, 4e6})
      for (Real lever : {0.25, 0.5, 1.0}) {
        const LineStrength s = line_strength(line_contact_params(phi, c, lever), lever);
        EXPECT_NEAR(s.friction_angle_deg, phi, 1e-12 * phi);
        EXPECT_NEAR(s.cohesion, c, 1e-12 * c);
        EXPECT_NEAR(s.adhesion, c / tan_deg(phi), 1e-12 * s.adhesion);
      }
  for (Real mu : {0.01, 0.2, 0.3, 0.7, 2.0})
    for (Real sigma : {0.0, 25e3, 100e3, 20e6}) {
      const LineContactParams p = line_contact_params(line_strength({mu, sigma}).friction_angle_deg,
                                                      line_strength({mu, sigma}).cohesion);
      EXPECT_NEAR(p.friction, mu, 1e-14 * mu);
      EXPECT_NEAR(p.bond_strength, sigma, 1e-12 * sigma);
    }
}

TEST(LineStrength, RejectsWhatNoLineCanHave) {
  const Real nan = std::numeric_limits<Real>::quiet_NaN();
  EXPECT_EQ(diagnostics_of([] { line_contact_params(0.0, 30e3); }), 1);  // c with phi* = 0
  EXPECT_EQ(diagnostics_of([] { line_contact_params(-1.0, 0); }), 1);
  EXPECT_EQ(diagnostics_of([] { line_contact_params(90.0, 30e3); }), 1);
  EXPECT_EQ(diagnostics_of([] { line_contact_params(120.0, 0); }), 1);
  EXPECT_EQ(diagnostics_of([] { line_contact_params(16.7, -1.0); }), 1);
  EXPECT_EQ(diagnostics_of([] { line_contact_params(16.7, 30e3, 0.0); }), 1);
  EXPECT_EQ(diagnostics_of([] { line_contact_params(16.7, 30e3, -0.5); }), 1);
  EXPECT_EQ(diagnostics_of([&] { line_contact_params(nan, 30e3); }), 1);
  EXPECT_EQ(diagnostics_of([&] { line_contact_params(16.7, nan); }), 1);
  EXPECT_EQ(diagnostics_of([] { line_contact_params(95.0, -1.0, 0.0); }), 3);  // all of them
  EXPECT_EQ(diagnostics_of([] { line_strength({-0.1, 100e3}); }), 1);
  EXPECT_EQ(diagnostics_of([] { line_strength({0.3, -1.0}); }), 1);
  EXPECT_EQ(diagnostics_of([] { line_strength({0.3, 100e3}, 0.0); }), 1);
  EXPECT_EQ(diagnostics_of([] { line_strength({-0.3, -1.0}, -1.0); }), 3);
  EXPECT_EQ(diagnostics_of([] { line_limit_slope_deg({16.7, 0, 0}, 0.0); }), 1);
  EXPECT_EQ(diagnostics_of([] { line_contact_params(16.7, 30e3); }), -1);
  EXPECT_EQ(diagnostics_of([] { line_contact_params(0.0, 0.0); }), -1);
  try {
    line_contact_params(16.7, -1.0);
  } catch (const InputError& e) {
    EXPECT_EQ(e.diagnostics().at(0).key, "cohesion");
  }
}

TEST(LineStrength, LimitSlopeOfARigidBlock) {
  const LineStrength s = line_strength({0.3, 100e3});  // c = 15 kN/m^2
  const Real w = 80e3;                                 // N/m^2
  const Real theta = line_limit_slope_deg(s, w) * kPi / 180.0;
  // At the limit the block's weight along the line equals the line's strength under it.
  EXPECT_NEAR(std::sin(theta) - 0.3 * std::cos(theta), s.cohesion / w, 1e-14);
  EXPECT_GT(theta * 180.0 / kPi, s.friction_angle_deg);
  EXPECT_DOUBLE_EQ(line_limit_slope_deg(line_strength({0.3, 0}), w), s.friction_angle_deg);
  EXPECT_EQ(line_limit_slope_deg(s, 1e3), 90.0);  // light block: holds even on a wall
}
