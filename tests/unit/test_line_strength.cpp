// The strength of a boundary line (thesis section 5.2.2, eqs. 5.1-5.4, Table 5.2;
// laws/line_strength.hpp): the relation both ways against the thesis's table, and a bonded
// block of disks on a line that holds below the slope the relation predicts and slides
// above it.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <limits>
#include <memory>
#include <ostream>
#include <string>
#include <vector>

#include "talus/core/error.hpp"
#include "talus/laws/line_strength.hpp"
#include "talus/solver/simulation.hpp"

using talus::InputError;
using talus::kPi;
using talus::Real;
using talus::Vec2;
using talus::bodies::AxisDrive;
using talus::bodies::DiskStore;
using talus::bodies::Wall;
using talus::contacts::BondState;
using talus::contacts::LawTable;
using talus::contacts::PairLaw;
using talus::geometry::PeriodicBox;
using talus::laws::kDenseLineLeverPerLength;
using talus::laws::line_contact_params;
using talus::laws::line_lever_per_length_of_diameters;
using talus::laws::line_limit_slope_deg;
using talus::laws::line_strength;
using talus::laws::LineContactParams;
using talus::laws::LineStrength;
using talus::solver::NlgsSettings;
using talus::solver::Simulation;
using talus::solver::StepSettings;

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

// ---------------------------------------------------------------------------------------------
// A bonded block of disks on an inclined line (gravity tilted by theta instead of the line).
//
// The block: n = 10 equal disks (radius r, surface density rho) in a row along the line y = 0,
// touching each other and the line, all bonded: to each other with effectively unbreakable
// bonds (sigma_a 1e9 N/m^2, mu_s = mu_r = 1), to the line with the line's law (Table 5.2's SR:
// mu_s 0.3, or BF: mu_s 0.7; sigma_a 100 kN/m^2, mu_r 0.1, eps_n = eps_t = 0.02, no residual
// adhesion). The row is rigid, so all its line contacts have the same velocity and the sum of
// the line's Coulomb bounds,
//   sum T <= mu_s (W cos theta + sigma_a sum l),   sum l = n r = L / 2,
// decides: the block holds below theta_c = phi* + asin(c cos phi* / w) with c = mu_s A*,
// A* = sigma_a sum l / L (line_limit_slope_deg; w = W / L) and slides above it. Rolling
// friction does not enter: a rigid row does not roll (w = 0 at every contact); the moment of
// the weight is carried by the spread of the normal forces along the row (for n = 10 they vary
// by about +-3 m g sin theta / n, less than m g cos theta here: no contact needs tension) and by
// S within its bound. (A lone bonded disk would roll: its moment about its centre is
// T r + S = 0, so it holds only while |T| <= mu_r (N + Na); hence the bonds between the
// disks.) Below theta_c the bonded contacts do not move at all (rigid contacts: u_t = 0 while
// |T| < T_max), so their material points stay together and no bond breaks. Above, the block
// slides at a0 = g (sin theta - mu_s cos theta) - mu_s sigma_a sum l / M until it has slid
// eps_t l = 0.02 r, when every line bond breaks in sliding mode (t_break = sqrt(2 eps_t r /
// a0)); then at a1 = g (sin theta - mu_s cos theta).
namespace {

constexpr int kDisks = 10;
constexpr Real kDensity = 2600;   // kg/m^2
constexpr Real kGravity = 9.81;   // m/s^2
constexpr Real kLineSigma = 1e5;  // N/m^2, SR and BF at their peak (Table 5.1's sigma_a)
constexpr Real kEpsT = 0.02;

/// A line of Table 5.2 under a block of disks of one radius.
struct LineCase {
  const char* name;
  Real friction;  ///< mu_s of the line (-)
  Real radius;    ///< of the block's disks (m; the landslide's disks are metre-sized)
  Real dt;        ///< s
};
void PrintTo(const LineCase& line, std::ostream* os) {
  *os << line.name << " (mu_s " << line.friction << ", r " << line.radius << " m, dt " << line.dt
      << " s)";
}

PairLaw disk_disk_law() {
  PairLaw law;
  law.friction = 1.0;
  law.rolling_friction = 1.0;
  law.bond_strength = 1e9;
  return law;
}

PairLaw disk_line_law(const LineCase& line) {
  PairLaw law;
  law.friction = line.friction;
  law.rolling_friction = 0.1;
  law.bond_strength = kLineSigma;
  law.bond_eps_n = 0.02;
  law.bond_eps_t = kEpsT;
  return law;
}

Real block_mass(const LineCase& line) {
  return kDisks * kDensity * kPi * line.radius * line.radius;
}

/// The block's weight per unit length of its contact with the line, W / L (N/m^2).
Real block_weight_per_length(const LineCase& line) {
  return block_mass(line) * kGravity / (2 * line.radius * kDisks);
}

/// The line's strength from the levers of the block's contacts on it as talus counts them
/// (l = r: sum l / L = 1/2).
LineStrength block_line_strength(const LineCase& line) {
  const Real lever_per_length = kDisks * line.radius / (2 * line.radius * kDisks);
  return line_strength({line.friction, kLineSigma}, lever_per_length);
}

/// The slope (degrees) beyond which the relation says the block slides.
Real predicted_limit_deg(const LineCase& line) {
  return line_limit_slope_deg(block_line_strength(line), block_weight_per_length(line));
}

struct BlockRun {
  Real displacement = 0;  ///< mean displacement along the line at the end (m)
  Real speed = 0;         ///< mean velocity along the line at the end (m/s)
  Real max_speed = 0;     ///< largest speed of a disk at any step (m/s)
  Real t_break = -1;      ///< end of the step in which the line bonds broke (s); -1: never
  Real a_cohesive = 0;    ///< mean acceleration before the bonds broke (m/s^2)
  Real a_after = 0;       ///< mean acceleration from t_break + 0.1 s to the end (m/s^2)
  std::int64_t bonds_created = 0, intact = 0, sliding = 0, tension = 0, rolling = 0;
  std::int64_t not_converged = 0;
  std::int64_t sweeps = 0;  ///< NLGS sweeps over the run
  Real lever_sum = 0;       ///< sum of the levers of the bonded disk-line contacts (m)
};

BlockRun run_block(const LineCase& line, Real theta_deg, Real duration) {
  const Real r = line.radius;
  DiskStore d;
  for (int k = 0; k < kDisks; ++k) d.add(k, Vec2(r * (1 + 2 * k), r), r, kDensity, 0);
  std::vector<Wall> walls;
  walls.emplace_back("line", Wall::Shape::line, std::vector<Vec2>{Vec2(0, 0)}, Vec2(0, 1), 1,
                     AxisDrive{}, AxisDrive{}, 0.0);
  LawTable laws(2);
  laws.set(0, 0, disk_disk_law());
  laws.set(0, 1, disk_line_law(line));
  laws.set(1, 1, disk_line_law(line));  // no line-line contacts; defined for completeness
  StepSettings s;
  s.dt = line.dt;
  s.alert_distance = 0.1 * r;
  const Real theta = theta_deg * kPi / 180.0;
  s.gravity = kGravity * Vec2(std::sin(theta), -std::cos(theta));
  NlgsSettings n;
  n.criterion = talus::solver::Criterion::residual;
  n.tolerance = 1e-10;
  n.max_sweeps = 20000;
  Simulation sim(std::move(d), std::move(walls), std::move(laws), PeriodicBox(), s, n);

  BlockRun out;
  out.bonds_created = sim.create_bonds();
  for (const auto& c : sim.contacts().info())
    if (c.wall >= 0 && c.bond == BondState::intact) out.lever_sum += c.lever;

  const auto mean_x = [&] {
    Real x = 0;
    for (int k = 0; k < kDisks; ++k) x += sim.disks().position()[k].x();
    return x / kDisks;
  };
  const auto mean_vx = [&] {
    Real v = 0;
    for (int k = 0; k < kDisks; ++k) v += sim.disks().velocity()[k].x();
    return v / kDisks;
  };
  const Real x0 = mean_x();
  const int steps = static_cast<int>(std::lround(duration / line.dt));
  Real t_after = -1, v_after = 0;
  for (int k = 1; k <= steps; ++k) {
    const auto& report = sim.step();
    out.sweeps += report.solve.sweeps;
    for (int i = 0; i < kDisks; ++i)
      out.max_speed = std::max(out.max_speed, sim.disks().velocity()[i].norm());
    const std::int64_t broken =
        report.bonds_broken_sliding + report.bonds_broken_tension + report.bonds_broken_rolling;
    if (out.t_break < 0 && broken > 0) {
      out.t_break = sim.time();
      out.a_cohesive = 2 * (mean_x() - x0) / (sim.time() * sim.time());
    }
    if (out.t_break > 0 && t_after < 0 && sim.time() >= out.t_break + 0.1 - 1e-12) {
      t_after = sim.time();
      v_after = mean_vx();
    }
  }
  const auto& last = sim.last_report();
  out.displacement = mean_x() - x0;
  out.speed = mean_vx();
  if (t_after > 0 && sim.time() > t_after)
    out.a_after = (out.speed - v_after) / (sim.time() - t_after);
  out.intact = last.bonds_intact;
  out.sliding = last.bonds_broken_sliding;
  out.tension = last.bonds_broken_tension;
  out.rolling = last.bonds_broken_rolling;
  out.not_converged = last.solve.not_converged_steps;
  return out;
}

void print(const char* what, const LineCase& line, Real theta_deg, const BlockRun& r) {
  std::printf(
      "[ block ] %s %s theta %.3f deg dt %.0e: displacement %.3e m, max speed %.3e m/s, "
      "t_break %.4f s, a_cohesive %.4f, a_after %.4f m/s^2, bonds intact %lld sliding %lld "
      "tension %lld rolling %lld, %lld sweeps\n",
      line.name, what, theta_deg, line.dt, r.displacement, r.max_speed, r.t_break, r.a_cohesive,
      r.a_after, static_cast<long long>(r.intact), static_cast<long long>(r.sliding),
      static_cast<long long>(r.tension), static_cast<long long>(r.rolling),
      static_cast<long long>(r.sweeps));
}

}  // namespace

TEST(LineStrengthBlock, PredictedLimits) {
  // SR, r = 1 m: w = rho pi r g / 2 = 40.06 kN/m^2, c = 0.3 * 100e3 / 2 = 15 kN/m^2:
  // theta_c = 16.70 + asin(15e3 cos 16.70 / 40.06e3) = 37.71 degrees. BF, r = 2 m:
  // w = 80.13 kN/m^2, c = 35 kN/m^2: theta_c = 34.99 + asin(35e3 cos 34.99 / 80.13e3) = 55.96.
  // (With the thesis's l = d, sum l / L = 1, they would be 62.5 and 80.7 degrees.)
  EXPECT_NEAR(predicted_limit_deg({"SR", 0.3, 1.0, 1e-3}), 37.71, 0.01);
  EXPECT_NEAR(predicted_limit_deg({"BF", 0.7, 2.0, 1e-3}), 55.96, 0.01);
}

class LineStrengthBlockTest : public ::testing::TestWithParam<LineCase> {};

// theta_c - 2 degrees: after 1 s the block has not moved and every bond is intact.
TEST_P(LineStrengthBlockTest, HoldsBelowThePredictedLimit) {
  const LineCase& line = GetParam();
  const Real theta_deg = predicted_limit_deg(line) - 2.0;
  const BlockRun run = run_block(line, theta_deg, 1.0);
  print("held", line, theta_deg, run);
  ASSERT_EQ(run.bonds_created, 2 * kDisks - 1);           // 9 between disks, 10 on the line
  EXPECT_DOUBLE_EQ(run.lever_sum, kDisks * line.radius);  // l = r on the line: sum l / L = 1/2
  EXPECT_EQ(run.intact, 2 * kDisks - 1);
  EXPECT_EQ(run.sliding + run.tension + run.rolling, 0);
  EXPECT_LT(std::abs(run.displacement), 1e-6 * line.radius);  // eps_t l = 0.02 r breaks
  EXPECT_LT(run.max_speed, 1e-6);
  EXPECT_EQ(run.not_converged, 0);
}

// theta_c + 2 degrees: the line bonds break in sliding mode when the block has slid eps_t r,
// at the time its cohesive acceleration predicts, and then the block slides at
// g (sin theta - mu_s cos theta).
TEST_P(LineStrengthBlockTest, SlidesAboveThePredictedLimit) {
  const LineCase& line = GetParam();
  const Real theta_deg = predicted_limit_deg(line) + 2.0;
  const Real theta = theta_deg * kPi / 180.0;
  const Real a1 = kGravity * (std::sin(theta) - line.friction * std::cos(theta));
  const Real a0 = a1 - line.friction * kLineSigma * kDisks * line.radius / block_mass(line);
  const Real t_break = std::sqrt(2 * kEpsT * line.radius / a0);
  const BlockRun run = run_block(line, theta_deg, 1.0);
  print("slid", line, theta_deg, run);
  std::printf("[ block ] %s predicted: t_break %.4f s, a0 %.4f, a1 %.4f m/s^2\n", line.name,
              t_break, a0, a1);
  ASSERT_EQ(run.bonds_created, 2 * kDisks - 1);
  EXPECT_EQ(run.sliding, kDisks);  // every line bond, in sliding mode
  EXPECT_EQ(run.tension + run.rolling, 0);
  EXPECT_EQ(run.intact, kDisks - 1);  // the block's own bonds
  ASSERT_GT(run.t_break, 0);
  EXPECT_NEAR(run.t_break, t_break, 0.01 * t_break + line.dt);
  EXPECT_NEAR(run.a_cohesive, a0, 0.01 * a0);
  EXPECT_NEAR(run.a_after, a1, 0.01 * a1);
  EXPECT_GT(run.displacement, 0.5 * a1 * (1.0 - t_break) * (1.0 - t_break));
  EXPECT_EQ(run.not_converged, 0);
}

// Two time steps each: the outcome and the numbers do not depend on dt.
INSTANTIATE_TEST_SUITE_P(
    Table52, LineStrengthBlockTest,
    ::testing::Values(LineCase{"SR", 0.3, 1.0, 1e-3}, LineCase{"SR", 0.3, 1.0, 5e-4},
                      LineCase{"BF", 0.7, 2.0, 1e-3}, LineCase{"BF", 0.7, 2.0, 5e-4}),
    [](const auto& info) {
      return std::string(info.param.name) + (info.param.dt == 1e-3 ? "_dt1e3" : "_dt5e4");
    });
