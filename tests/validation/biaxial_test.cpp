// Validation of the sample preparation and the biaxial test (thesis chapter 3) on a small
// sample: 200 disks, d in [1, 2] m, in a box 14 m wide, relaxed, then sheared at p = 1 MN/m
// (mu_s = 0.5, mu_r = 0.1) to eps1 = 0.2 at 2 m/s (inertial number below 7e-3).
//
// - the relaxed sample is static under its load, dense (packing fraction) and well connected
//   (coordination), and its file holds membranes along both walls;
// - the membrane forces sum to p H on each side at every step, so sigma2 = p;
// - a cohesionless frictional sample shows a peak, softening and dilation;
// - cement (sigma_a = 4 p) raises the peak, the residual angle stays close;
// - two runs from the saved prepared sample are identical, bit for bit.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <map>

#include <unistd.h>

#include "talus/io/scene_reader.hpp"
#include "talus/prep/sample_file.hpp"
#include "talus/protocols/biaxial.hpp"
#include "talus/protocols/preparation.hpp"
#include "talus/protocols/registry.hpp"

namespace {

using namespace talus;
namespace fs = std::filesystem;

constexpr Real kP = 1e6;

std::string scene_text(const std::string& sample_file, Real bond_strength) {
  return R"(
[[materials]]
name = "grain"
density = 2600.0
[[materials]]
name = "wall"
[[laws]]
a = "grain"
b = "grain"
friction = 0.5
rolling_friction = 0.1
bond_strength = )" +
         std::to_string(bond_strength) + R"(
[[laws]]
a = "grain"
b = "wall"
[sample]
file = ")" +
         sample_file +
         R"("
material = "grain"
wall_material = "wall"
count = 200
d_min = 1.0
d_max = 2.0
width = 14.0
seed = 3
[sample.relaxation]
pressure = 1.0e6
dt = 1e-3
max_steps = 30000
[biaxial]
pressure = 1.0e6
v_max = 2.0
ramp_time = 0.2
axial_strain = 0.2
average_steps = 500
confine_max_steps = 3000
[solver]
dt = 2e-4
tolerance = 5e-4
criterion = "sum_n"   # the thesis's rule, as the thesis ran it:
residual_guard = 0    # on 200 disks the guard moves the softening (docs/notes/2026-12-18-residual-guard.md)
)";
}

/// Runs a protocol to its end (at most `cap` steps), as the run driver does; `before` sees
/// the loads of each coming step, `after` the protocol after each step. Returns the number of
/// steps, or -1 when the cap was reached.
std::int64_t drive(protocols::ProtocolRun& run, std::int64_t cap,
                   const std::function<void(solver::Simulation&)>& before = {},
                   const std::function<void(const protocols::Protocol&)>& after = {}) {
  solver::Simulation& sim = *run.plan.simulation;
  run.protocol->start(sim);
  for (std::int64_t s = 0; s < cap; ++s) {
    run.protocol->before_step(sim);
    if (before) before(sim);
    sim.step();
    const bool done = run.protocol->after_step(sim);
    if (after) after(*run.protocol);
    if (done) return s + 1;
  }
  return -1;
}

struct Fixture {
  fs::path dir;
  std::string sample;
  prep::PreparedSample prepared;
  Real relaxed_wall_drift = 0, relaxed_disk_drift = 0;
};

/// Removes the suite's temporary folder at exit.
struct Cleanup {
  fs::path dir;
  ~Cleanup() {
    std::error_code ec;
    if (!dir.empty()) fs::remove_all(dir, ec);
  }
} g_cleanup;

/// Prepares the sample once for the whole suite.
const Fixture& fixture() {
  static Fixture f = [] {
    Fixture x;
    x.dir = fs::temp_directory_path() / ("talus_biaxial_" + std::to_string(::getpid()));
    fs::remove_all(x.dir);
    fs::create_directories(x.dir);
    g_cleanup.dir = x.dir;
    x.sample = (x.dir / "sample.h5").string();
    const auto spec = protocols::read_scene_string(scene_text(x.sample, 0.0), "biaxial_test.toml");
    protocols::ProtocolRun run = protocols::make_preparation(spec, 0, 1);
    const std::int64_t steps = drive(run, protocols::sample_spec(spec).relax_max_steps);
    EXPECT_GT(steps, 0) << "the relaxation did not end";
    EXPECT_EQ(run.protocol->write_files(protocols::RunFiles{}, 0), "");
    // Static: 100 more steps under the same load without damping barely move anything.
    solver::Simulation& sim = *run.plan.simulation;
    // Rattlers may wander in their cages: the measure is the mass-weighted rms drift.
    const auto x0 = sim.disks().position();
    const Real w0 = sim.walls()[2].displacement().x();
    for (int k = 0; k < 100; ++k) sim.step();
    Real m = 0, md2 = 0;
    for (Index k = 0; k < sim.disks().n_local(); ++k) {
      m += sim.disks().mass()[k];
      md2 += sim.disks().mass()[k] * (sim.disks().position()[k] - x0[k]).squaredNorm();
    }
    x.relaxed_disk_drift = std::sqrt(md2 / m);
    x.relaxed_wall_drift = std::abs(sim.walls()[2].displacement().x() - w0);
    x.prepared = prep::read_sample(x.sample);
    return x;
  }();
  return f;
}

/// The shear-stage rows of a biaxial run, and per-step checks.
struct BiaxialRun {
  std::vector<protocols::BiaxialRow> rows;
  std::vector<std::vector<double>> values;  // every step's protocol values
  protocols::BiaxialSummary summary;
  Real worst_force_sum_error = 0;  // |sum of membrane forces on a side - p H| / (p H)
  Real worst_sigma2_error = 0;     // |sigma2 - p| / p
  bool completed = false;
};

BiaxialRun run_biaxial(Real bond_strength) {
  const auto& f = fixture();
  const auto spec =
      protocols::read_scene_string(scene_text(f.sample, bond_strength), "biaxial_test.toml");
  protocols::ProtocolRun run = protocols::make_biaxial(spec, 0, 1);
  const auto cols = run.protocol->columns();
  std::map<std::string, std::size_t> col;
  for (std::size_t k = 0; k < cols.size(); ++k) col[cols[k].first] = k;
  BiaxialRun out;
  const auto& top = run.plan.simulation->walls()[1];
  const Real y_top0 = f.prepared.y_top;
  auto before = [&](solver::Simulation& sim) {
    // The loads of the coming step: each side's forces sum to p H.
    Real left = 0, right = 0;
    for (Index k = 0; k < sim.disks().n_local(); ++k) {
      const Real fx = sim.disks().external_force()[k].x();
      (fx > 0 ? left : right) += fx;
    }
    const Real ph = kP * (y_top0 + top.displacement().y() - f.prepared.y_floor);
    out.worst_force_sum_error =
        std::max({out.worst_force_sum_error, std::abs(left - ph) / ph, std::abs(-right - ph) / ph});
  };
  auto after = [&](const protocols::Protocol& p) {
    const std::vector<double> v = p.values();
    out.worst_sigma2_error = std::max(out.worst_sigma2_error, std::abs(v[col["sigma2"]] - kP) / kP);
    if (v[col["stage"]] != 1) return;
    out.values.push_back(v);
    protocols::BiaxialRow r;
    r.eps_q = v[col["eps_q"]];
    r.eps_p = v[col["eps_p"]];
    r.sigma1 = v[col["sigma1"]];
    r.sigma2 = v[col["sigma2"]];
    r.phi_deg = v[col["phi_deg"]];
    out.rows.push_back(r);
  };
  out.completed = drive(run, 40000, before, after) > 0;
  out.summary = protocols::summarize_biaxial(out.rows, protocols::biaxial_spec(spec));
  return out;
}

/// Each run once for the suite.
const BiaxialRun& frictional() {
  static const BiaxialRun r = run_biaxial(0.0);
  return r;
}
const BiaxialRun& cemented() {
  static const BiaxialRun r = run_biaxial(4 * kP);
  return r;
}

}  // namespace

TEST(BiaxialPreparation, RelaxedSampleIsStaticDenseAndHasMembranes) {
  const auto& f = fixture();
  const auto& s = f.prepared;
  ASSERT_EQ(s.radius.size(), 200u);
  // Static: over 100 steps of 1 ms under the relaxation load, without the damping, the rms
  // drift of the disks and the drift of the pushed wall stay below 1e-3 of the smallest
  // diameter (at the static limit, 2 mm/s, 0.1 s would give 2e-4 m).
  EXPECT_LT(f.relaxed_disk_drift, 1e-3);
  EXPECT_LT(f.relaxed_wall_drift, 1e-3);
  // Packing fraction of the box (walls included, so below a bulk value ~0.84) and
  // coordination of a frictionless sample (isostatic: 4 without rattlers).
  EXPECT_GT(s.packing_fraction, 0.78);
  EXPECT_LT(s.packing_fraction, 0.87);
  EXPECT_GT(s.coordination_nonrattler, 3.3);
  EXPECT_LT(s.coordination_nonrattler, 4.2);
  // Membranes from the floor to the top along both walls.
  for (const auto* m : {&s.membrane_left, &s.membrane_right}) {
    ASSERT_GE(m->size(), 8u);
    const Vec2 lo = s.position[m->front()], hi = s.position[m->back()];
    EXPECT_LT(lo.y() - s.radius[m->front()], s.y_floor + 0.1);
    EXPECT_GT(hi.y() + s.radius[m->back()], s.y_top - 0.1);
  }
}

TEST(BiaxialTest, MembraneForcesSumToPressureTimesHeightAndSigma2IsP) {
  const auto& r = frictional();
  ASSERT_TRUE(r.completed);
  EXPECT_LT(r.worst_force_sum_error, 1e-12);
  EXPECT_LT(r.worst_sigma2_error, 1e-12);
}

TEST(BiaxialTest, FrictionalSampleShowsPeakSofteningAndDilation) {
  const auto& r = frictional();
  ASSERT_TRUE(r.completed);
  const auto& s = r.summary;
  ASSERT_TRUE(s.has_peak && s.has_residual && s.has_dilatancy);
  std::printf(
      "frictional: peak %.2f deg at eps_q %.4f, residual %.2f deg (std %.2f), psi %.2f deg, "
      "final eps_p %.4f\n",
      s.peak_phi_deg, s.peak_eps_q, s.residual_phi_deg, s.residual_phi_std_deg, s.psi_deg,
      r.rows.back().eps_p);
  // Softening: the residual angle is clearly below the peak (by more than the residual
  // window's standard deviation of phi, and by 5 degrees).
  EXPECT_GT(s.peak_phi_deg - s.residual_phi_deg, s.residual_phi_std_deg);
  EXPECT_GT(s.peak_phi_deg - s.residual_phi_deg, 5.0);
  // Softening from an early peak: the largest phi of the first half of the test is above the
  // residual by 5 degrees. (Not "the peak is in the first half": on 200 disks phi fluctuates
  // by 5-9 degrees (std) at large strain, and a late spike can top the early peak; a change
  // of round-off in the solver moved the largest phi from eps_q 0.19 to 0.34 at equal height.)
  Real early = -90;
  for (const auto& row : r.rows)
    if (row.eps_q <= 0.5 * r.rows.back().eps_q) early = std::max(early, row.phi_deg);
  EXPECT_GT(early - s.residual_phi_deg, 5.0);
  // Dilation: eps_p < 0 at the end and a positive dilatancy angle at the start.
  EXPECT_LT(r.rows.back().eps_p, -0.01);
  EXPECT_GT(s.psi_deg, 1.0);
  // A dense frictional 2D sample: angles in the range of the thesis (phi*_P 25-45 deg).
  EXPECT_GT(s.peak_phi_deg, 20.0);
  EXPECT_LT(s.peak_phi_deg, 55.0);
}

TEST(BiaxialTest, CementRaisesThePeakNotTheResidual) {
  const auto& a = frictional();
  const auto& b = cemented();
  ASSERT_TRUE(a.completed && b.completed);
  std::printf(
      "sigma_a = 0: peak %.2f, residual %.2f (std %.2f); sigma_a = 4 p: peak %.2f, residual "
      "%.2f (std %.2f)\n",
      a.summary.peak_phi_deg, a.summary.residual_phi_deg, a.summary.residual_phi_std_deg,
      b.summary.peak_phi_deg, b.summary.residual_phi_deg, b.summary.residual_phi_std_deg);
  EXPECT_GT(b.summary.peak_phi_deg, a.summary.peak_phi_deg + 5.0);
  // The residual angles agree within their windows' fluctuations (the sum of the two standard
  // deviations of phi): on 200 disks one run's residual angle is one draw. Changes of round-off
  // in the solver alone gave 26.2, 19.0 and 21.5 degrees without cement, 25.1, 27.2 and 29.2
  // with it (std 5-9 degrees), while the peaks stayed 36 and 58.
  EXPECT_NEAR(b.summary.residual_phi_deg, a.summary.residual_phi_deg,
              a.summary.residual_phi_std_deg + b.summary.residual_phi_std_deg);
}

TEST(BiaxialTest, RunsFromTheSavedSampleAreIdentical) {
  const auto& a = frictional();
  const BiaxialRun b = run_biaxial(0.0);
  ASSERT_EQ(a.values.size(), b.values.size());
  for (std::size_t k = 0; k < a.values.size(); ++k)
    ASSERT_EQ(a.values[k], b.values[k]) << "row " << k;
}
