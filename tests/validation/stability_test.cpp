// Validation: the stability study's cases that must hold (docs/stability.md, issue 6), run
// through the engine from the scene files of input/stability/ (with --set style overrides
// that shorten the long runs): a column of 200 touching disks carries exactly its weight, a
// wedged zero-gap arch and perfect lattices do not move, and the extreme cases (mass ratio
// 1:10^4, mu_s = 0 and 10, mu_r = 1, sigma_a = 10 p, dt = 1e-6 and 1e-2) stay finite,
// create no energy and keep the overlaps small. tools/stability.py runs the same cases in
// full and writes the table.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "talus/core/error.hpp"
#include "talus/io/scene_reader.hpp"
#include "talus/scenes/build.hpp"

namespace {

using namespace talus;

std::string scene_path(const std::string& name) {
  return std::string(TALUS_SOURCE_DIR) + "/input/stability/" + name;
}

// What a run of a scene measured, over every step.
struct Outcome {
  std::int64_t steps = 0;
  std::int64_t not_converged = 0;
  int max_sweeps = 0;
  Real r_min = 0;
  Real weight = 0;             // N/m
  Real energy_scale = 0;       // J/m: weight x initial height of the disks
  Real max_energy_excess = 0;  // J/m: max_t E(t) - E(0) - W_ext(0, t)
  Real max_penetration = 0;    // m
  Real max_displacement = 0;   // m, largest distance of a disk from its initial position
  Real max_kinetic = 0;        // J/m
  Real max_speed = 0;          // m/s, largest body speed at the start of a step
  Real scheme_bound = 0;       // m: max over steps of (1 - theta) dt 2 v_max
  bool finite = true;
  std::int64_t bonds_created = 0, bonds_intact = 0;
  Real top_at_bonds = 0;  // m: y displacement of the wall named "top" when the bonds were made
};

// Runs the scene `name` with `overrides` for at most `max_steps` steps (0: the scene's), with
// the scene's bonds. Energy: E = kinetic energy (disks and dynamic walls) + sum m (-g . x);
// W_ext adds, per step, the imposed force of each dynamic wall axis at t + theta dt times
// the axis' displacement, and minus the reaction of a velocity-driven axis times its
// displacement (the work of the wall on the disks).
Outcome run_scene(const std::string& name, const std::vector<std::string>& overrides,
                  std::int64_t max_steps, scenes::RunPlan* keep = nullptr) {
  const scenes::SceneSpec spec = io::read_scene(scene_path(name), overrides);
  scenes::RunPlan plan = scenes::build_run(spec);
  solver::Simulation& sim = *plan.simulation;
  const auto& ds = sim.disks();
  const Vec2 g = sim.step_settings().gravity;
  const Real dt = sim.step_settings().dt, theta = sim.step_settings().theta;
  Outcome out;
  out.r_min = ds.min_radius();
  Real mass = 0, y_lo = 1e300, y_hi = -1e300;
  for (Index k = 0; k < ds.n_local(); ++k) {
    mass += ds.mass()[k];
    y_lo = std::min(y_lo, ds.position()[k].y() - ds.radius()[k]);
    y_hi = std::max(y_hi, ds.position()[k].y() + ds.radius()[k]);
  }
  out.weight = mass * g.norm();
  out.energy_scale = out.weight * (y_hi - y_lo);
  const std::vector<Vec2> x0 = ds.position();
  auto energy = [&]() {
    Real e = ds.kinetic_energy();
    for (Index k = 0; k < ds.n_local(); ++k) e -= ds.mass()[k] * g.dot(ds.position()[k]);
    for (const bodies::Wall& w : sim.walls()) e += 0.5 * w.mass() * w.velocity().squaredNorm();
    return e;
  };
  const Real e0 = energy();
  Real work = 0;
  const std::int64_t n = max_steps > 0 ? std::min(max_steps, plan.n_steps) : plan.n_steps;
  for (std::int64_t step = 0; step < n; ++step) {
    if (plan.create_bonds && step == plan.bond_step) {
      out.bonds_created = sim.create_bonds();
      for (const bodies::Wall& w : sim.walls())
        if (w.name() == "top") out.top_at_bonds = w.displacement().y();
    }
    std::vector<Vec2> before;
    for (const bodies::Wall& w : sim.walls()) before.push_back(w.displacement());
    const Real t_mid = sim.time() + theta * dt;
    Real v_max = 0;
    for (Index k = 0; k < ds.n_local(); ++k) v_max = std::max(v_max, ds.velocity()[k].norm());
    for (const bodies::Wall& w : sim.walls()) v_max = std::max(v_max, w.velocity().norm());
    out.max_speed = std::max(out.max_speed, v_max);
    out.scheme_bound = std::max(out.scheme_bound, (1 - theta) * dt * 2 * v_max);
    const auto& rep = sim.step();
    for (std::size_t w = 0; w < sim.walls().size(); ++w) {
      const bodies::Wall& wall = sim.walls()[w];
      const Vec2 du = wall.displacement() - before[w];
      const Vec2 f = wall.external_force(t_mid);
      for (int axis = 0; axis < 2; ++axis) {
        if (wall.drive(axis).dynamic()) work += f[axis] * du[axis];
        if (wall.drive(axis).kind == bodies::AxisDrive::Kind::velocity)
          work -= wall.reaction()[axis] * du[axis];
      }
    }
    out.max_energy_excess = std::max(out.max_energy_excess, energy() - e0 - work);
    out.max_penetration = std::max(out.max_penetration, rep.max_penetration);
    out.max_kinetic = std::max(out.max_kinetic, rep.kinetic_energy);
    out.max_sweeps = std::max(out.max_sweeps, rep.solve.sweeps);
    out.not_converged = rep.solve.not_converged_steps;
    out.finite =
        out.finite && std::isfinite(rep.kinetic_energy) && std::isfinite(rep.solve.residual);
    for (Index k = 0; k < ds.n_local(); ++k)
      out.max_displacement = std::max(out.max_displacement, (ds.position()[k] - x0[k]).norm());
    ++out.steps;
  }
  out.bonds_intact = sim.last_report().bonds_intact;
  std::printf("  [%s", name.c_str());
  for (const auto& o : overrides) std::printf(" %s", o.c_str());
  std::printf(
      "] steps=%ld nc=%ld sweeps<=%d E+/WH=%.2e pen/r=%.2e pen/bound=%.2f moved/r=%.2e "
      "KEmax/WH=%.2e bonds %ld->%ld\n",
      static_cast<long>(out.steps), static_cast<long>(out.not_converged), out.max_sweeps,
      out.max_energy_excess / out.energy_scale, out.max_penetration / out.r_min,
      out.scheme_bound > 0 ? out.max_penetration / out.scheme_bound : 0.0,
      out.max_displacement / out.r_min, out.max_kinetic / out.energy_scale,
      static_cast<long>(out.bonds_created), static_cast<long>(out.bonds_intact));
  if (keep) *keep = std::move(plan);
  return out;
}

// Vertical reaction of the walls named in `names` (force of the disks on them, N/m, > 0 when
// they carry the disks).
Real carried(const solver::Simulation& sim, const std::vector<std::string>& names) {
  Real r = 0;
  for (const bodies::Wall& w : sim.walls())
    if (std::find(names.begin(), names.end(), w.name()) != names.end()) r -= w.reaction().y();
  return r;
}

// ---- exact equilibria -----------------------------------------------------------------

// 200 disks stacked touching on a floor (input/stability/column200.toml). The first step
// starts from zero impulses and does not reach the 1e-10 residual within the cap (the load
// has to travel down 200 contacts; the study measures it); from the warm start on, every
// step converges. After 50 steps: the floor carries the weight to 1e-6, every contact the
// weight above it to 1e-6 of the total, no disk moved by 1e-8 r, no overlap beyond 1e-9 r.
TEST(Stability, Column200CarriesItsWeight) {
  scenes::RunPlan plan;
  const Outcome o = run_scene("column200.toml", {}, 50, &plan);
  const solver::Simulation& sim = *plan.simulation;
  ASSERT_TRUE(o.finite);
  EXPECT_LE(o.not_converged, 1);
  EXPECT_NEAR(carried(sim, {"floor"}), o.weight, 1e-6 * o.weight);
  const auto& ds = sim.disks();
  ASSERT_EQ(ds.n_local(), 200);
  std::vector<Real> above(201, 0.0);  // weight of disks k..199 (ids bottom up)
  for (int k = 199; k >= 0; --k) above[k] = above[k + 1] + ds.mass()[k] * 9.81;
  ASSERT_EQ(sim.contacts().size(), 200u);
  for (std::size_t c = 0; c < sim.contacts().size(); ++c) {
    const auto& cs = sim.contacts().solve()[c];
    const Vec2 f = sim.contact_force(c);  // on body i, the lower disk of a disk pair
    const Real expected = cs.j >= 200 ? above[0] : -above[cs.j];
    EXPECT_NEAR(f.y(), expected, 1e-6 * o.weight) << "contact " << c;
    EXPECT_NEAR(f.x(), 0.0, 1e-9 * o.weight) << "contact " << c;
  }
  EXPECT_LE(o.max_displacement, 1e-8 * o.r_min);
  EXPECT_LE(o.max_penetration, 1e-9 * o.r_min);
  EXPECT_LE(o.max_energy_excess, 1e-9 * o.energy_scale);
}

// The same column with gaps of 1e-6 m, at a 1e-6 residual to keep the test short: the gaps
// close under gravity. With theta = 1/2 a contact that closes within a step ends it still
// closing and overlaps by about its gap at the next one (at the study's 1e-10 residual:
// 1.00002 gaps; at 1e-6 the unconverged velocities add up to 35 %): overlaps below 1.5 gaps,
// each disk sinks by at most 2.2 x the gaps below it, no energy is created, and the floor
// then carries the weight (1e-4).
TEST(Stability, Column200GapsClose) {
  scenes::RunPlan plan;
  const Outcome o = run_scene(
      "column200.toml", {"disk_file.0.path=\"data/column200_gap.txt\"", "solver.tolerance=1e-6"},
      60, &plan);
  ASSERT_TRUE(o.finite);
  EXPECT_LE(o.max_penetration, 1.5e-6);
  EXPECT_LE(o.max_displacement, 2.2 * 199e-6);
  EXPECT_LE(o.max_energy_excess, 1e-9 * o.energy_scale);
  EXPECT_NEAR(carried(*plan.simulation, {"floor"}), o.weight, 1e-4 * o.weight);
}

// Two disks wedged at zero gap in a 90-degree V (input/stability/arch_wedge.toml): the
// statically determinate answer is N = m g between the disks, sqrt(2) m g on each wall, no
// tangential force; nothing moves (1e-12 r) over 1000 steps.
TEST(Stability, WedgedArchHolds) {
  scenes::RunPlan plan;
  const Outcome o = run_scene("arch_wedge.toml", {}, 0, &plan);
  const solver::Simulation& sim = *plan.simulation;
  ASSERT_TRUE(o.finite);
  EXPECT_EQ(o.not_converged, 0);
  EXPECT_LE(o.max_displacement, 1e-12 * o.r_min);
  EXPECT_NEAR(carried(sim, {"left", "right"}), o.weight, 1e-9 * o.weight);
  const Real mg = 0.5 * o.weight;
  ASSERT_EQ(sim.contacts().size(), 3u);
  for (std::size_t c = 0; c < sim.contacts().size(); ++c) {
    const auto& cs = sim.contacts().solve()[c];
    const Real n_force = sim.contact_force(c).dot(cs.n);
    const Real t_force = sim.contact_force(c).dot(Vec2(cs.n.y(), -cs.n.x()));
    const Real expected = cs.j < 2 ? mg : std::sqrt(2.0) * mg;
    EXPECT_NEAR(n_force, expected, 1e-9 * mg) << "contact " << c;
    EXPECT_NEAR(t_force, 0.0, 1e-9 * mg) << "contact " << c;
  }
}

// Perfect lattices of touching disks under gravity and a top force = their weight: they stay
// put (1e-10 r) and the floor and side walls carry weight + top force (1e-9).
// The scene's residual tolerance (1e-10) leaves the square lattice's carried load exact to
// 1e-10 to 1e-8 depending on the solve's round-off path (measured 2026-12-25: 1.3e-10 and
// 1.1e-8 for tolerances 1e-10 and 0.999e-10; docs/notes/2026-12-25-per-contact-kernel.md);
// at 1e-11 it is within 2.2e-10 on every path tried (tolerance changed by 1e-3 relative, two
// kernels), so the test solves to 1e-11 (at 1e-12 the triangular lattice hits the cap).
void expect_lattice_holds(std::vector<std::string> overrides) {
  overrides.push_back("solver.tolerance=1e-11");
  scenes::RunPlan plan;
  const Outcome o = run_scene("lattice_square.toml", overrides, 0, &plan);
  ASSERT_TRUE(o.finite);
  EXPECT_EQ(o.not_converged, 0);
  EXPECT_LE(o.max_displacement, 1e-10 * o.r_min);
  EXPECT_LE(o.max_penetration, 1e-10 * o.r_min);
  EXPECT_LE(o.max_energy_excess, 1e-9 * o.energy_scale);
  const Real load = o.weight + 2.0e6;
  EXPECT_NEAR(carried(*plan.simulation, {"floor", "left", "right"}), load, 1e-9 * load);
}
TEST(Stability, SquareLatticeStaysPut) {
  expect_lattice_holds({});
}
TEST(Stability, TriangularLatticeStaysPut) {
  char top[96];
  std::snprintf(top, sizeof top, "walls.3.points=[[0.0, %.17g]]",
                0.5 + 9 * std::sqrt(3.0) * 0.5 + 0.5);
  expect_lattice_holds({"disk_file.0.path=\"data/lattice_triangular.txt\"", top});
}

// ---- extreme parameters ---------------------------------------------------------------
// Shortened runs of the study's dynamic scenes: finite, no energy created beyond 1e-6 W H
// (round-off and the residual tolerance: measured <= 1e-15; a scheme or solver that made
// energy would be far above), and overlaps within the theta-scheme's own allowance
// (1 - theta) dt 2 v_max (measured ratios 0.3-0.45) and below `pen_fraction` r_min.
void expect_sane(const Outcome& o, Real pen_fraction) {
  EXPECT_TRUE(o.finite);
  EXPECT_LE(o.max_energy_excess, 1e-6 * o.energy_scale);
  EXPECT_LE(o.max_penetration, o.scheme_bound);
  EXPECT_LE(o.max_penetration, pen_fraction * o.r_min);
}

// Mass ratio 1:10^4 (heavy disks on light ones): the light disks are squeezed and thrown at
// several m/s, so the impact overlaps reach about half of r_min, within the scheme bound
// (measured 0.44 r_min, and 0.58 r_min after a change of round-off in the sweep: one
// impact's draw); 2 % of the steps hit the sweep cap (measured 42 of 800).
TEST(Stability, MassRatio1e4) {
  const Outcome o = run_scene("mass_ratio.toml", {"materials.1.density=2.6e7"}, 800);
  expect_sane(o, 0.75);
  EXPECT_LE(o.not_converged, 0.1 * o.steps);
}
TEST(Stability, Frictionless) {
  const Outcome o = run_scene("packing.toml", {"laws.0.friction=0.0", "laws.1.friction=0.0"}, 1000);
  expect_sane(o, 0.2);
  EXPECT_EQ(o.not_converged, 0);
}
// mu_s = 10: NLGS needs many more sweeps (measured: 185 of 1000 steps at the 2000 cap), but
// the state stays sane.
TEST(Stability, VeryRough) {
  const Outcome o =
      run_scene("packing.toml", {"laws.0.friction=10.0", "laws.1.friction=10.0"}, 1000);
  expect_sane(o, 0.2);
  EXPECT_LE(o.not_converged, 0.4 * o.steps);
}
TEST(Stability, RollingFrictionOne) {
  const Outcome o = run_scene("packing.toml", {"laws.0.rolling_friction=1.0"}, 1000);
  expect_sane(o, 0.2);
  EXPECT_LE(o.not_converged, 0.05 * o.steps);  // measured 18 of 1000
}
// sigma_a = 10 p: the cemented block stands when the side wall leaves: every bond intact and
// the top wall settles by less than 1 % of r_min after the bonding.
TEST(Stability, CohesionTenTimesConfinement) {
  scenes::RunPlan plan;
  const Outcome o = run_scene("cemented_block.toml", {"laws.0.bond_strength=2e4"}, 0, &plan);
  expect_sane(o, 0.2);
  EXPECT_LE(o.not_converged, 0.01 * o.steps);
  ASSERT_GT(o.bonds_created, 100);
  // The block holds: its top does not move (below). A few bonds may break where the block
  // meets the removed wall: changing the stopping tolerance by 1e-4 to 1e-3 (relative), with
  // either kernel, breaks 0 to 6 of 128-150 bonds (2026-12-25,
  // docs/notes/2026-12-25-per-contact-kernel.md); a block that failed would break far more.
  EXPECT_GE(o.bonds_intact, 0.95 * o.bonds_created);
  ASSERT_EQ(plan.simulation->walls()[3].name(), "top");
  EXPECT_NEAR(plan.simulation->walls()[3].displacement().y(), o.top_at_bonds, 0.01 * o.r_min);
}
TEST(Stability, TimeStep1e6) {
  const Outcome o = run_scene("timestep.toml", {"solver.dt=1e-6"}, 20000);
  expect_sane(o, 0.01);
  EXPECT_EQ(o.not_converged, 0);
}
// dt = 1e-2 on mm grains: g dt^2 is a radius and the overlaps reach ~2.3 r_min (the study
// marks this case as failing its physical threshold); only the scheme bound, finiteness and
// energy are required, the overlap is capped at 3 r_min so that a blow-up still fails.
TEST(Stability, TimeStep1e2) {
  const Outcome o = run_scene("timestep.toml", {"solver.dt=1e-2"}, 0);
  expect_sane(o, 3.0);
}

// A NaN in the input never reaches the engine: the reader names the key and the reason.
TEST(Stability, NanInputRefused) {
  try {
    io::read_scene(scene_path("packing.toml"),
                   {"disks=[{x = 0.01, y = 0.045, radius = 0.001, material = \"grain\", "
                    "vx = nan}]"});
    FAIL() << "a NaN velocity was accepted";
  } catch (const InputError& e) {
    const std::string msg = e.what();
    EXPECT_NE(msg.find("disks.0.vx"), std::string::npos) << msg;
    EXPECT_NE(msg.find("finite"), std::string::npos) << msg;
  }
}

}  // namespace
