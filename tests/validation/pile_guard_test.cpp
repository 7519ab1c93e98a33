// Validation: the stopping rule must not hide an unconverged step (issue 14, part 1).
// A settled pile of 2000 disks (input/bench/pile2000.toml, tests/data/dense2000.txt) on a floor
// between two walls, under gravity, mu 0.4, started from rest, solved with the thesis's sum_n
// criterion at 1e-4. Without the residual guard sum_n stops some steps far from the solution (law
// residuals up to 8e-3, some after one sweep) and reports them converged: the pile sags and
// rebounds, the floor force spans 0.24-1.30 times the weight over the steps. With the guard (the
// default, 1e-3) no step is reported converged above the guard and the floor force stays within
// 0.83-0.86 W (the side walls carry the rest by friction). And the absolute floor of the
// measures: two disks moving together after an inelastic impact have round-off impulses,
// which a tight relative tolerance never meets; such steps stop and count as converged.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "talus/io/scene_reader.hpp"
#include "talus/scenes/build.hpp"
#include "talus/solver/simulation.hpp"

namespace {

using namespace talus;

// The scene of the pile (also run by tools/guard_effect.py): one file, read as a user would.
std::string pile_scene() {
  return std::string(TALUS_SOURCE_DIR) + "/input/bench/pile2000.toml";
}

struct PileRun {
  int steps = 0;
  int converged_above_guard = 0;  // steps reported converged with residual > 1e-3
  int one_sweep = 0;              // steps that stopped after one sweep
  std::int64_t not_converged = 0, guard_extended = 0;
  Real floor_min = 0, floor_max = 0;  // floor force / weight over the steps after the first 5
  Real max_kinetic = 0;               // J/m
  double sweeps = 0;
};

PileRun run_pile(const std::vector<std::string>& overrides) {
  const scenes::SceneSpec spec = io::read_scene(pile_scene(), overrides);
  scenes::RunPlan plan = scenes::build_run(spec);
  solver::Simulation& sim = *plan.simulation;
  Real weight = 0;
  for (Index k = 0; k < sim.disks().n_local(); ++k) weight += sim.disks().mass()[k] * 9.81;
  PileRun out;
  out.floor_min = 1e300;
  out.floor_max = 0;
  for (std::int64_t k = 0; k < plan.n_steps; ++k) {
    const auto& rep = sim.step();
    ++out.steps;
    out.sweeps += rep.solve.sweeps;
    if (rep.solve.converged && rep.solve.residual > 1e-3) ++out.converged_above_guard;
    if (rep.solve.sweeps == 1) ++out.one_sweep;
    out.max_kinetic = std::max(out.max_kinetic, rep.kinetic_energy);
    if (k >= 5) {
      const Real f = sim.walls()[0].reaction().y() / weight;
      out.floor_min = std::min(out.floor_min, -f);
      out.floor_max = std::max(out.floor_max, -f);
    }
    out.not_converged = rep.solve.not_converged_steps;
    out.guard_extended = rep.solve.guard_extended_steps;
  }
  return out;
}

TEST(ResidualGuard, PileFromRestIsNeverReportedConvergedFarFromTheSolution) {
  const PileRun off = run_pile({"solver.residual_guard=0"});
  const PileRun on = run_pile({});
  std::printf(
      "guard off: %d one-sweep steps, %d converged above 1e-3, floor %.3f..%.3f W, "
      "max KE %.3g J/m, %.0f sweeps\n",
      off.one_sweep, off.converged_above_guard, off.floor_min, off.floor_max, off.max_kinetic,
      off.sweeps);
  std::printf(
      "guard on : %d one-sweep steps, %d converged above 1e-3, floor %.3f..%.3f W, "
      "max KE %.3g J/m, %.0f sweeps, %lld guard-extended, %lld not converged\n",
      on.one_sweep, on.converged_above_guard, on.floor_min, on.floor_max, on.max_kinetic, on.sweeps,
      static_cast<long long>(on.guard_extended), static_cast<long long>(on.not_converged));
  // The scene shows the failure the guard is for: sum_n alone stops far from the solution.
  EXPECT_GT(off.converged_above_guard, 0);
  EXPECT_EQ(off.guard_extended, 0);
  // With the guard: never silent, and the guard did the work.
  EXPECT_EQ(on.converged_above_guard, 0);
  EXPECT_GT(on.guard_extended, 0);
  EXPECT_EQ(on.not_converged, 0);
  // Unguarded, the floor force swings by more than half the weight; guarded, it stays within
  // 10 % of the weight below it (the walls' friction carries the rest).
  EXPECT_GT(off.floor_max - off.floor_min, 0.5);
  EXPECT_GT(on.floor_min, 0.75);
  EXPECT_LT(on.floor_max, 1.0);
  EXPECT_LT(on.floor_max - on.floor_min, 0.1);
  EXPECT_LT(on.max_kinetic, 0.25 * off.max_kinetic);
}

// Two disks moving together after an inelastic impact, no gravity: from the second step on
// their impulses are round-off, and the relative measures are O(1) ratios of round-off.
// Unequal radii, a common velocity that is not a binary fraction and a normal off the axes,
// so that the round-off is not zero.
TEST(RoundOffFloor, BodiesMovingTogetherConvergeAtOnceForEveryCriterion) {
  for (const auto crit :
       {solver::Criterion::sum_n, solver::Criterion::quad, solver::Criterion::residual}) {
    const Vec2 n(std::cos(0.3), std::sin(0.3));
    const Real r0 = 0.37, r1 = 0.61;
    bodies::DiskStore d;
    d.add(0, -r0 * n, r0, 1000, 0, 0, 0.7 * n + Vec2(0.0, 0.1));
    d.add(1, r1 * n, r1, 1000, 0, 0, -0.3 * n + Vec2(0.0, 0.1));
    contacts::LawTable laws(1);
    contacts::PairLaw p;
    p.friction = 0.3;
    laws.set(0, 0, p);
    solver::StepSettings s;
    s.dt = 1e-3;
    s.alert_distance = 0.05;
    solver::NlgsSettings ns;
    ns.criterion = crit;
    ns.tolerance = 1e-14;
    ns.max_sweeps = 500;
    solver::Simulation sim(std::move(d), {}, laws, geometry::PeriodicBox(), s, ns);
    const Real m0 = sim.disks().mass()[0], m1 = sim.disks().mass()[1];
    const Vec2 v_common = (m0 * (0.7 * n) + m1 * (-0.3 * n)) / (m0 + m1) + Vec2(0.0, 0.1);
    int worst = 0;
    for (int k = 0; k < 20; ++k) {
      const auto& rep = sim.step();
      SCOPED_TRACE("criterion " + std::to_string(static_cast<int>(crit)) + ", step " +
                   std::to_string(k + 1));
      EXPECT_TRUE(rep.solve.converged);
      if (k > 0) worst = std::max(worst, rep.solve.sweeps);
    }
    EXPECT_LT(worst, 10) << "criterion " << static_cast<int>(crit);
    for (int b = 0; b < 2; ++b) {
      EXPECT_NEAR(sim.disks().velocity()[b].x(), v_common.x(), 1e-12);
      EXPECT_NEAR(sim.disks().velocity()[b].y(), v_common.y(), 1e-12);
    }
    EXPECT_EQ(sim.last_report().solve.not_converged_steps, 0);
  }
}

}  // namespace
