// Benchmark of one NLGS sweep on a dense frictional packing: the kernel specialised to the
// scene's features versus the all-features kernel (NlgsSettings::force_full_kernel), on the
// same contacts. Reports contact updates per second (items processed = contacts per sweep).
//
// The packing: 5000 disks, d uniform in [1, 4] m, deposited one by one at the lowest height
// where each touches the floor or the disks already placed (the lowest of a few random
// abscissae), then settled under gravity for 800 steps in a box (floor and two side walls)
// with the Simulation: about 1.7 contacts per disk, 1 active. The contact problem of the
// last step (impulses, end-of-step velocities) is copied and swept repeatedly.
#include <benchmark/benchmark.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <random>
#include <string>
#include <vector>

#include "talus/core/log.hpp"
#include "talus/solver/nlgs.hpp"
#include "talus/solver/simulation.hpp"

namespace {

using talus::Index;
using talus::Real;
using talus::Vec2;
using talus::contacts::ContactSolve;
using talus::solver::KernelFeatures;
using talus::solver::Nlgs;
using talus::solver::NlgsSettings;
using talus::solver::SolverBodies;

constexpr int kDisks = 5000;
constexpr Real kWidth = 500.0;  // m: a shallow pile (about 15 layers) settles in fewer steps
constexpr Real kDt = 2e-3;      // s
constexpr int kSettleSteps = 800;
const Vec2 kGravity(0, -9.81);

/// Disks deposited one by one: of a few random abscissae, each takes the one where it rests
/// lowest (touching the floor, a side wall or a disk already placed); this fills the pockets
/// of the surface and gives a dense, polydisperse, random packing.
talus::bodies::DiskStore deposit(int n, Real d_min, Real d_max, Real width, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<Real> ud(d_min, d_max), u01(0, 1);
  const Real bin = d_max;
  const int n_bins = static_cast<int>(std::ceil(width / bin));
  std::vector<std::vector<int>> bins(n_bins);
  std::vector<Vec2> x;
  std::vector<Real> rad;
  talus::bodies::DiskStore disks;
  for (int k = 0; k < n; ++k) {
    const Real r = 0.5 * ud(rng);
    Vec2 best(0, 1e300);
    for (int attempt = 0; attempt < 12; ++attempt) {
      const Real xc = r + (width - 2 * r) * u01(rng);
      Real y = r;
      const int b0 = std::max(0, static_cast<int>((xc - r - d_max) / bin));
      const int b1 = std::min(n_bins - 1, static_cast<int>((xc + r + d_max) / bin));
      for (int b = b0; b <= b1; ++b) {
        for (int j : bins[b]) {
          const Real dx = xc - x[j].x(), reach = r + rad[j];
          if (std::abs(dx) < reach) y = std::max(y, x[j].y() + std::sqrt(reach * reach - dx * dx));
        }
      }
      if (y < best.y()) best = Vec2(xc, y);
    }
    best.y() += 1e-3 * r;
    x.push_back(best);
    rad.push_back(r);
    bins[std::min(n_bins - 1, static_cast<int>(best.x() / bin))].push_back(k);
    disks.add(k, best, r, 2600.0, 0);
  }
  return disks;
}

struct Scene {
  std::vector<ContactSolve> contacts;
  std::vector<Real> lever;
  SolverBodies bodies;
  Index n_disks = 0;
  std::size_t n_active = 0;
  std::string kernel;
};

Scene build_scene() {
  using talus::bodies::AxisDrive;
  using talus::bodies::Wall;
  const auto t0 = std::chrono::steady_clock::now();
  std::vector<Wall> walls;
  walls.emplace_back("floor", Wall::Shape::line, std::vector<Vec2>{Vec2(0, 0)}, Vec2(0, 1), 0,
                     AxisDrive{}, AxisDrive{}, 0.0);
  walls.emplace_back("left", Wall::Shape::line, std::vector<Vec2>{Vec2(0, 0)}, Vec2(1, 0), 0,
                     AxisDrive{}, AxisDrive{}, 0.0);
  walls.emplace_back("right", Wall::Shape::line, std::vector<Vec2>{Vec2(kWidth, 0)}, Vec2(-1, 0), 0,
                     AxisDrive{}, AxisDrive{}, 0.0);
  talus::contacts::LawTable laws(1);
  talus::contacts::PairLaw law;
  law.friction = 0.5;
  laws.set(0, 0, law);
  talus::solver::StepSettings s;
  s.dt = kDt;
  s.alert_distance = 0.05;
  s.gravity = kGravity;
  NlgsSettings ns;
  ns.criterion = talus::solver::Criterion::quad;
  ns.tolerance = 1e-3;
  ns.max_sweeps = 1000;
  talus::log::set_level(talus::log::Level::error);  // capped settling steps are fine here
  talus::solver::Simulation sim(deposit(kDisks, 1.0, 4.0, kWidth, 1), std::move(walls),
                                std::move(laws), talus::geometry::PeriodicBox(), s, ns);
  for (int k = 0; k < kSettleSteps; ++k) sim.step();
  talus::log::set_level(talus::log::Level::info);

  Scene sc;
  sc.kernel = sim.kernel_name();
  sc.contacts = sim.contacts().solve();
  for (const auto& ci : sim.contacts().info()) sc.lever.push_back(ci.lever);
  const auto& d = sim.disks();
  sc.n_disks = d.size();
  const Index nw = static_cast<Index>(sim.walls().size());
  sc.bodies.resize(sc.n_disks + nw);
  for (Index k = 0; k < sc.n_disks; ++k) {
    // End-of-step velocities: the free velocities plus the contribution of the impulses.
    sc.bodies.v[k] = d.velocity()[k];
    sc.bodies.w[k] = d.omega()[k];
    sc.bodies.inv_mass[k] = Vec2::Constant(1 / d.mass()[k]);
    sc.bodies.inv_inertia[k] = 1 / d.inertia()[k];
  }
  for (Index w = 0; w < nw; ++w) {  // fixed walls, after the disks
    sc.bodies.v[sc.n_disks + w] = Vec2::Zero();
    sc.bodies.w[sc.n_disks + w] = 0;
    sc.bodies.inv_mass[sc.n_disks + w] = Vec2::Zero();
    sc.bodies.inv_inertia[sc.n_disks + w] = 0;
  }
  for (const auto& c : sc.contacts) sc.n_active += c.rn > 0;
  const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::fprintf(stderr,
               "bench_kernel: %d disks settled %d steps in %.1f s (last step %d sweeps); "
               "%zu contacts (%.2f per disk), %zu active (%.2f per disk); scene kernel %s\n",
               kDisks, kSettleSteps, secs, sim.last_report().solve.sweeps, sc.contacts.size(),
               double(sc.contacts.size()) / kDisks, sc.n_active, double(sc.n_active) / kDisks,
               sc.kernel.c_str());
  return sc;
}

const Scene& scene() {
  static const Scene sc = build_scene();
  return sc;
}

enum class Variant { frictional, rolling, cohesion };

/// One sweep per iteration with the kernel for `features` (or the full one).
void run_sweeps(benchmark::State& state, Variant variant, bool full) {
  const Scene& sc = scene();
  std::vector<ContactSolve> contacts = sc.contacts;
  KernelFeatures f;
  if (variant == Variant::rolling) {
    f.rolling = true;
    for (std::size_t k = 0; k < contacts.size(); ++k) contacts[k].mu_r_l = 0.1 * sc.lever[k];
  } else if (variant == Variant::cohesion) {
    // Bond-like adhesion on the active contacts: Na = l sigma_a dt, sigma_a = 1e4 N/m^2.
    f.cohesion = true;
    for (std::size_t k = 0; k < contacts.size(); ++k)
      if (contacts[k].rn > 0) contacts[k].na = sc.lever[k] * 1e4 * kDt;
  }
  SolverBodies bodies = sc.bodies;
  NlgsSettings s;
  s.force_full_kernel = full;
  Nlgs nlgs(s, f);
  for (int k = 0; k < 20; ++k) nlgs.sweep(contacts, bodies);  // settle into this law
  for (auto _ : state) {
    benchmark::DoNotOptimize(nlgs.sweep(contacts, bodies));
    benchmark::ClobberMemory();
  }
  const auto n = static_cast<double>(contacts.size());
  state.SetItemsProcessed(state.iterations() * static_cast<std::int64_t>(contacts.size()));
  state.counters["contacts"] = n;
  state.counters["updates_per_s"] =
      benchmark::Counter(n, benchmark::Counter::kIsIterationInvariantRate);
  state.SetLabel(nlgs.kernel_name());
}

void BM_Sweep_Specialised_Frictional(benchmark::State& s) {
  run_sweeps(s, Variant::frictional, false);
}
void BM_Sweep_Full_Frictional(benchmark::State& s) {
  run_sweeps(s, Variant::frictional, true);
}
void BM_Sweep_Specialised_Rolling(benchmark::State& s) {
  run_sweeps(s, Variant::rolling, false);
}
void BM_Sweep_Full_Rolling(benchmark::State& s) {
  run_sweeps(s, Variant::rolling, true);
}
void BM_Sweep_Specialised_Cohesion(benchmark::State& s) {
  run_sweeps(s, Variant::cohesion, false);
}
void BM_Sweep_Full_Cohesion(benchmark::State& s) {
  run_sweeps(s, Variant::cohesion, true);
}

BENCHMARK(BM_Sweep_Specialised_Frictional)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_Sweep_Full_Frictional)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_Sweep_Specialised_Rolling)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_Sweep_Full_Rolling)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_Sweep_Specialised_Cohesion)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_Sweep_Full_Cohesion)->Unit(benchmark::kMicrosecond);

}  // namespace

BENCHMARK_MAIN();
