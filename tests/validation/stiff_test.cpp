// Validation: stiff and extreme cases on a small bidisperse packing (size ratio 1:10, mass
// ratio 1:100) settling in a box under gravity: frictionless and very rough contacts, strong
// rolling friction, a confining force 100x the packing's weight, and a time step 10x larger.
// Each run must stay finite, create no energy beyond the work of gravity and of the imposed
// wall force, and keep the overlaps small against the smallest radius.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>
#include <vector>

#include "talus/solver/simulation.hpp"

namespace {

using namespace talus;

constexpr Real kG = 9.81, kRho = 2600;
constexpr Real kBig = 0.5, kSmall = 0.05;  // radii: ratio 1:10, masses 1:100
constexpr Real kWidth = 3.3;
constexpr int kBigPerRow = 3, kSmallPerRow = 31;
constexpr Real kDtUsual = 5e-4;

struct PackingCase {
  Real mu_s = 0.5;
  Real mu_r = 0.0;
  Real dt = kDtUsual;
  Real theta = 0.5;
  Real top_force_factor = 0;  // top wall force / packing weight (0: no top wall)
  int steps = 200;
  Real alert = 0.2;      // alert distance / smallest radius
  Real ramp_time = 0.0;  // s, ramp of the top wall force
};

struct PackingOutcome {
  int n_disks = 0;
  Real weight = 0;             // N/m
  Real energy_scale = 0;       // J/m: weight * (g-independent) height scale
  Real max_energy_excess = 0;  // max over steps of E(t) - E(0), J/m
  Real max_penetration = 0;    // m
  Real final_kinetic = 0;      // J/m
  Real max_kinetic = 0;        // J/m
  Real top_displacement = 0;   // m
  Real top_reaction = 0;       // N/m, y component of the top wall reaction (last step)
  Real floor_reaction = 0;     // N/m
  std::int64_t not_converged = 0;
  int max_sweeps = 0;
  Real max_speed = 0;  // m/s, largest body speed at the start of a step
};

PackingOutcome run_packing(const PackingCase& pc) {
  std::mt19937_64 rng(2024);
  std::uniform_real_distribution<Real> jitter(-1.0, 1.0);
  bodies::DiskStore d;
  GlobalId id = 0;
  Real y = 0;
  const Real gap = 0.002;
  for (int layer = 0; layer < 2; ++layer) {
    y += kBig + gap;
    for (int k = 0; k < kBigPerRow; ++k)
      d.add(id++, Vec2(0.55 + 1.1 * k + 0.02 * jitter(rng), y), kBig, kRho, 0);
    y += kBig;
    for (int row = 0; row < 2; ++row) {
      y += kSmall + gap;
      for (int k = 0; k < kSmallPerRow; ++k)
        d.add(id++, Vec2(0.06 + 0.105 * k + 0.002 * jitter(rng), y), kSmall, kRho, 0);
      y += kSmall;
    }
  }
  const Real top = y + gap;
  PackingOutcome out;
  out.n_disks = d.n_local();
  Real mass = 0;
  for (Index k = 0; k < d.n_local(); ++k) mass += d.mass()[k];
  out.weight = mass * kG;
  out.energy_scale = out.weight * top;

  using bodies::AxisDrive;
  using bodies::Wall;
  std::vector<Wall> w;
  w.emplace_back("floor", Wall::Shape::line, std::vector<Vec2>{Vec2::Zero()}, Vec2(0, 1), 0,
                 AxisDrive{}, AxisDrive{}, 0.0);
  w.emplace_back("left", Wall::Shape::line, std::vector<Vec2>{Vec2::Zero()}, Vec2(1, 0), 0,
                 AxisDrive{}, AxisDrive{}, 0.0);
  w.emplace_back("right", Wall::Shape::line, std::vector<Vec2>{Vec2(kWidth, 0)}, Vec2(-1, 0), 0,
                 AxisDrive{}, AxisDrive{}, 0.0);
  Real top_force = 0;
  if (pc.top_force_factor > 0) {
    top_force = -pc.top_force_factor * out.weight;
    AxisDrive fy;
    fy.kind = AxisDrive::Kind::force;
    fy.value = top_force;
    fy.ramp_time = pc.ramp_time;
    // A segment spanning the box, mass of the packing.
    w.emplace_back("top", Wall::Shape::segment,
                   std::vector<Vec2>{Vec2(kWidth + 1, top), Vec2(-1, top)}, Vec2::Zero(), 0,
                   AxisDrive{}, fy, mass);
  }
  contacts::LawTable laws(1);
  contacts::PairLaw p;
  p.friction = pc.mu_s;
  p.rolling_friction = pc.mu_r;
  laws.set(0, 0, p);
  solver::StepSettings s;
  s.dt = pc.dt;
  s.theta = pc.theta;
  s.alert_distance = pc.alert * kSmall;
  s.gravity = Vec2(0, -kG);
  solver::NlgsSettings ns;
  ns.criterion = solver::Criterion::quad;
  ns.tolerance = 1e-5;
  ns.max_sweeps = 1000;
  solver::Simulation sim(std::move(d), std::move(w), std::move(laws), geometry::PeriodicBox(), s,
                         ns);
  auto energy = [&]() {
    const auto& ds = sim.disks();
    Real e = ds.kinetic_energy();
    for (Index k = 0; k < ds.n_local(); ++k) e += ds.mass()[k] * kG * ds.position()[k].y();
    if (top_force != 0) {
      const Wall& tw = sim.walls()[3];
      e += 0.5 * tw.mass() * tw.velocity().squaredNorm();
      e -= top_force * tw.displacement().y();  // potential of the constant imposed force
    }
    return e;
  };
  const Real e0 = energy();
  auto max_speed = [&]() {
    Real v = 0;
    for (const Vec2& u : sim.disks().velocity()) v = std::max(v, u.norm());
    for (const Wall& tw : sim.walls()) v = std::max(v, tw.velocity().norm());
    return v;
  };
  for (int k = 0; k < pc.steps; ++k) {
    out.max_speed = std::max(out.max_speed, max_speed());
    const auto& rep = sim.step();
    out.max_penetration = std::max(out.max_penetration, rep.max_penetration);
    out.max_energy_excess = std::max(out.max_energy_excess, energy() - e0);
    out.max_kinetic = std::max(out.max_kinetic, rep.kinetic_energy);
    out.max_sweeps = std::max(out.max_sweeps, rep.solve.sweeps);
    out.not_converged = rep.solve.not_converged_steps;
  }
  out.final_kinetic = sim.last_report().kinetic_energy;
  out.floor_reaction = sim.walls()[0].reaction().y();
  if (top_force != 0) {
    out.top_displacement = sim.walls()[3].displacement().y();
    out.top_reaction = sim.walls()[3].reaction().y();
  }
  std::printf(
      "  [packing mu_s=%g mu_r=%g dt=%g top=%g alert=%g ramp=%g] n=%d excess/scale=%.3e "
      "pen/rmin=%.3e "
      "KEmax/scale=%.3e KEend/scale=%.3e sweeps<=%d nc=%ld vmax=%.3g pen/((1-th)dt 2vmax)=%.3f "
      "floor/W=%.4f top/W=%.4f dy=%.3e\n",
      pc.mu_s, pc.mu_r, pc.dt, pc.top_force_factor, pc.alert, pc.ramp_time, out.n_disks,
      out.max_energy_excess / out.energy_scale, out.max_penetration / kSmall,
      out.max_kinetic / out.energy_scale, out.final_kinetic / out.energy_scale, out.max_sweeps,
      static_cast<long>(out.not_converged), out.max_speed,
      pc.theta < 1 ? out.max_penetration / ((1 - pc.theta) * pc.dt * 2 * out.max_speed) : 0.0,
      -out.floor_reaction / out.weight, out.top_reaction / out.weight, out.top_displacement);
  return out;
}

// Checks of every stiff run:
//  - finite state (Simulation::step throws on NaN; the final kinetic energy is finite);
//  - no energy created: E(t) = E_kin + sum m g y - F_top y_top <= E(0) + 1e-9 E_scale. The
//    observed excess is round-off (~1e-15 E_scale); any physical creation by the scheme or a
//    non-converged solve would be far above 1e-9;
//  - overlaps bounded by `pen_fraction` of the smallest radius, and, for theta < 1, by the
//    scheme's own mechanism: a contact that closes within the step with g* <= 0 only gets
//    u_n+ >= 0 (model.md section 4), leaving an overlap of at most (1 - theta) dt |u_n-|,
//    and |u_n-| <= 2 v_max (observed ratio <= 0.45).
void expect_sane(const PackingCase& pc, const PackingOutcome& o, Real pen_fraction) {
  EXPECT_EQ(o.n_disks, 2 * (kBigPerRow + 2 * kSmallPerRow));
  EXPECT_TRUE(std::isfinite(o.final_kinetic));
  EXPECT_LE(o.max_energy_excess, 1e-9 * o.energy_scale);
  EXPECT_LE(o.max_penetration, pen_fraction * kSmall);
  if (pc.theta < 1) {
    EXPECT_LE(o.max_penetration, (1 - pc.theta) * pc.dt * 2 * o.max_speed);
  }
}

void run_and_check(const PackingCase& pc, Real pen_fraction) {
  PackingOutcome o;
  ASSERT_NO_THROW(o = run_packing(pc));
  expect_sane(pc, o, pen_fraction);
}

// Usual time step (5e-4 s), no top wall: overlaps stay below 2 % of the small radius
// (observed <= 0.7 %: falls of ~1-2 m/s give (dt/2) 2 v ~ 1e-3 m at most).
TEST(Stiff, BidispersePackingSettles) {
  run_and_check({}, 0.02);
}
TEST(Stiff, Frictionless) {
  PackingCase c;
  c.mu_s = 0;
  run_and_check(c, 0.02);
}
TEST(Stiff, VeryRough) {
  PackingCase c;
  c.mu_s = 10;
  run_and_check(c, 0.02);
}
TEST(Stiff, StrongRollingFriction) {
  PackingCase c;
  c.mu_r = 1;
  run_and_check(c, 0.02);
}
// A force-driven top wall with 100x the packing's weight, applied at once: the wall hits the
// packing at up to ~40 m/s. theta = 0.5: overlaps up to 20 % r_min (observed 9 %).
TEST(Stiff, Confinement100TimesWeight) {
  PackingCase c;
  c.top_force_factor = 100;
  run_and_check(c, 0.2);
}
// Same with theta = 1 (no (1 - theta) dt u_n- overlap): below 5 % r_min (observed 1.5 %).
TEST(Stiff, Confinement100TimesWeightImplicitEuler) {
  PackingCase c;
  c.top_force_factor = 100;
  c.theta = 1;
  run_and_check(c, 0.05);
}
// Time step 10x the usual one (5e-3 s): overlaps below 20 % r_min (observed 8 %).
TEST(Stiff, TimeStepTenTimesUsual) {
  PackingCase c;
  c.dt = 10 * kDtUsual;
  run_and_check(c, 0.2);
}
// Both extremes at once, theta = 0.5. The impact speeds (~35 m/s) times dt / 2 exceed the
// small radius: the scheme lets the overlaps reach ~1 r_min (observed 1.07). Only the
// scheme bound (1 - theta) dt 2 v_max, finiteness and the energy inequality are required; the
// overlap fraction is capped at 2 r_min so that a blow-up would still fail.
TEST(Stiff, TimeStepTenTimesUsualConfined) {
  PackingCase c;
  c.dt = 10 * kDtUsual;
  c.top_force_factor = 100;
  run_and_check(c, 2.0);
}

}  // namespace
