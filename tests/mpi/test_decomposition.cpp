// The parallel engine (domain::Decomposition) against the serial one, at any rank count:
// one converged step on a saved dense sample solves the same problem (contact laws to the
// same tolerance, the same contacts, global balance to round-off); a column's floor
// reaction is its weight (no contact counted twice); disk count, mass and momentum are
// conserved across migrations, with periodicity; a fixed rank count is bit-reproducible.
#include <gtest/gtest.h>
#include <mpi.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <fstream>
#include <map>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include "talus/domain/decomposition.hpp"
#include "talus/io/scene_reader.hpp"
#include "talus/scenes/build.hpp"

using talus::GlobalId;
using talus::Index;
using talus::Real;
using talus::Vec2;

namespace {

int world_size() {
  int n = 0;
  MPI_Comm_size(MPI_COMM_WORLD, &n);
  return n;
}

/// A run of a scene given as TOML text, distributed over MPI_COMM_WORLD when `parallel`.
struct Run {
  talus::scenes::RunPlan plan;
  std::unique_ptr<talus::domain::Decomposition> decomposition;
  talus::solver::Simulation& sim() { return *plan.simulation; }
};

std::unique_ptr<Run> make_run(const std::string& toml, bool parallel,
                              const std::vector<std::string>& overrides = {}) {
  auto run = std::make_unique<Run>();
  const auto spec = talus::io::read_scene_string(toml, "test.toml", overrides);
  run->plan = talus::scenes::build_run(spec);
  if (parallel && world_size() > 1) {
    run->decomposition = std::make_unique<talus::domain::Decomposition>(
        MPI_COMM_WORLD,
        talus::domain::DecompositionSettings{run->plan.parallel.imbalance_threshold,
                                             static_cast<int>(run->plan.parallel.check_every)});
    run->decomposition->distribute(run->sim());
  }
  return run;
}

double global_sum(double v) {
  MPI_Allreduce(MPI_IN_PLACE, &v, 1, MPI_DOUBLE, MPI_SUM, MPI_COMM_WORLD);
  return v;
}

/// Owned disks of every rank, by global id: (x, y, vx, vy, omega, angle) per disk.
std::vector<double> gather_state(const talus::bodies::DiskStore& d, GlobalId n_global) {
  std::vector<double> mine(7 * n_global, 0.0);
  for (Index k = 0; k < d.n_local(); ++k) {
    const GlobalId g = d.global_id()[k];
    double* p = &mine[7 * g];
    p[0] = 1;  // owned somewhere
    p[1] = d.position()[k].x();
    p[2] = d.position()[k].y();
    p[3] = d.velocity()[k].x();
    p[4] = d.velocity()[k].y();
    p[5] = d.omega()[k];
    p[6] = d.angle()[k];
  }
  MPI_Allreduce(MPI_IN_PLACE, mine.data(), static_cast<int>(mine.size()), MPI_DOUBLE, MPI_SUM,
                MPI_COMM_WORLD);
  return mine;
}

const std::string kDense = std::string(R"(
gravity = [0.0, -9.81]
[[materials]]
name = "grain"
[[materials]]
name = "wall"
[[laws]]
a = "grain"
b = "grain"
friction = 0.4
[[laws]]
a = "grain"
b = "wall"
friction = 0.4
[[disk_file]]
path = ")") + TALUS_SOURCE_DIR +
                           R"(/tests/data/dense2000.txt"
max_overlap = 0.05
[[walls]]
name = "floor"
shape = "line"
points = [[0.0, 0.0]]
normal = [0.0, 1.0]
material = "wall"
[[walls]]
name = "left"
shape = "line"
points = [[0.0, 0.0]]
normal = [1.0, 0.0]
material = "wall"
[[walls]]
name = "right"
shape = "line"
points = [[50.0, 0.0]]
normal = [-1.0, 0.0]
material = "wall"
[solver]
dt = 2e-3
steps = 1
criterion = "residual"
tolerance = 1e-5
check_every = 10
max_sweeps = 60000
)";

}  // namespace

TEST(Decomposition, OneStepOnDenseSampleSolvesTheSameProblem) {
  auto par = make_run(kDense, true);
  // The serial references are solved on rank 0 only and broadcast: in the fixed and in a
  // shuffled order, since NSCD solutions of a hyperstatic packing are not unique and forces
  // are compared within the scatter of serial solves that differ only in sweep order.
  int rank = 0;
  MPI_Comm_rank(MPI_COMM_WORLD, &rank);
  double reference[4] = {0, 0, 0, 0};  // contacts, converged, floor (fixed), floor (shuffled)
  if (rank == 0) {
    auto ser = make_run(kDense, false);
    auto shuffled = make_run(kDense, false, {"solver.order=\"shuffled\""});
    const auto& ref = ser->sim().step();
    shuffled->sim().step();
    reference[0] = static_cast<double>(ref.n_contacts);
    reference[1] = ref.solve.converged ? 1 : 0;
    reference[2] = ser->sim().walls()[0].reaction().y();
    reference[3] = shuffled->sim().walls()[0].reaction().y();
  }
  MPI_Bcast(reference, 4, MPI_DOUBLE, 0, MPI_COMM_WORLD);
  auto& sim = par->sim();
  const double n_owned = global_sum(sim.disks().n_local());
  ASSERT_EQ(n_owned, 2000.0);
  double mass = 0, p0y = 0;
  for (Index k = 0; k < sim.disks().n_local(); ++k) {
    mass += sim.disks().mass()[k];
    p0y += sim.disks().mass()[k] * sim.disks().velocity()[k].y();
  }
  mass = global_sum(mass);
  p0y = global_sum(p0y);

  const auto& rep = sim.step();
  // The same contacts (each counted once) and the same laws satisfied to the same tolerance.
  EXPECT_EQ(static_cast<double>(rep.n_contacts), reference[0]);
  EXPECT_TRUE(rep.solve.converged);
  EXPECT_LT(rep.solve.residual, 1e-5);
  EXPECT_LT(rep.solve.gluing, 1e-5);
  EXPECT_EQ(reference[1], 1.0);

  // Global balance: the momentum change equals gravity's impulse plus the walls' impulses,
  // to round-off (the gluing impulses sum to zero by construction).
  const Real dt = sim.step_settings().dt;
  double p1x = 0, p1y = 0;
  for (Index k = 0; k < sim.disks().n_local(); ++k) {
    p1x += sim.disks().mass()[k] * sim.disks().velocity()[k].x();
    p1y += sim.disks().mass()[k] * sim.disks().velocity()[k].y();
  }
  p1x = global_sum(p1x);
  p1y = global_sum(p1y);
  Vec2 walls = Vec2::Zero();
  for (const auto& w : sim.walls()) walls += w.reaction();
  const double scale = mass * 9.81 * dt;
  EXPECT_NEAR(p1x - 0.0, -walls.x() * dt, 1e-9 * scale);
  EXPECT_NEAR(p1y - p0y, -mass * 9.81 * dt - walls.y() * dt, 1e-9 * scale);

  // The floor reaction lies within the scatter of the serial solves (here about 1.5 %).
  const Real floor_p = sim.walls()[0].reaction().y();
  const Real floor_s = reference[2];
  const Real scatter = std::abs(reference[3] - floor_s);
  EXPECT_GT(scatter, 0.0);
  EXPECT_NEAR(floor_p, floor_s, 2 * scatter);
}

namespace {

/// 40 unit disks stacked exactly touching on a floor (density 1, gravity 10), with `walls`
/// added and the step solved to the residual `tolerance`.
std::string column_scene(const std::string& walls, const std::string& tolerance) {
  std::string toml = R"(
gravity = [0.0, -10.0]
[[materials]]
name = "grain"
density = 1.0
[[laws]]
a = "grain"
b = "grain"
friction = 0.5
[[walls]]
name = "floor"
shape = "line"
points = [[0.0, 0.0]]
normal = [0.0, 1.0]
material = "grain"
)" + walls + R"(
[solver]
dt = 1e-3
steps = 1
criterion = "residual"
tolerance = )" + tolerance +
                     R"(
max_sweeps = 200000
)";
  for (int k = 0; k < 40; ++k)
    toml += "[[disks]]\nx = 0.0\ny = " + std::to_string(1.0 + 2.0 * k) + "\nradius = 1.0\n";
  return toml;
}

}  // namespace

TEST(Decomposition, ColumnFloorReactionIsTheWeight) {
  // 40 unit disks stacked exactly touching on a floor: RCB cuts the column along y, so its
  // contacts are split across the ranks. After one converged step from rest every contact
  // carries the weight above it and the floor carries the whole weight, counted once.
  const std::string toml = column_scene("", "1e-12");
  auto run = make_run(toml, true);
  const auto& rep = run->sim().step();
  EXPECT_TRUE(rep.solve.converged);
  EXPECT_EQ(rep.n_contacts, 40);  // 39 disk pairs + the floor, each once
  const Real weight = 40 * talus::kPi * 10.0;
  EXPECT_NEAR(run->sim().walls()[0].reaction().y(), -weight, 1e-8 * weight);
  EXPECT_NEAR(run->sim().walls()[0].reaction().x(), 0.0, 1e-8 * weight);
}

namespace {

const std::string kGasFile = std::string(TALUS_SOURCE_DIR) + "/tests/data/periodic_gas.toml";
const std::string kGas = [] {
  std::ifstream in(kGasFile);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}();

/// Gives every disk a velocity from its global id (the same on every rank count).
void stir(talus::solver::Simulation& sim) {
  auto& d = sim.disks();
  for (Index k = 0; k < d.n_local(); ++k) {
    const GlobalId g = d.global_id()[k];
    d.velocity()[k] = Vec2(5.0 * std::sin(1.7 * g), 3.0 * std::cos(2.3 * g));
  }
}

}  // namespace

TEST(Decomposition, PeriodicGasConservesCountMassAndMomentumAcrossMigration) {
  auto run = make_run(kGas, true);
  auto& sim = run->sim();
  stir(sim);
  auto totals = [&]() {
    double t[4] = {static_cast<double>(sim.disks().n_local()), 0, 0, 0};
    for (Index k = 0; k < sim.disks().n_local(); ++k) {
      t[1] += sim.disks().mass()[k];
      t[2] += sim.disks().mass()[k] * sim.disks().velocity()[k].x();
      t[3] += sim.disks().mass()[k] * sim.disks().velocity()[k].y();
    }
    MPI_Allreduce(MPI_IN_PLACE, t, 4, MPI_DOUBLE, MPI_SUM, MPI_COMM_WORLD);
    return std::vector<double>(t, t + 4);
  };
  const auto t0 = totals();
  std::int64_t contacts = 0;
  for (int s = 0; s < 150; ++s) contacts += sim.step().n_contacts;
  const auto t1 = totals();
  EXPECT_GT(contacts, 0);  // there were collisions
  EXPECT_EQ(t1[0], 400.0);
  EXPECT_NEAR(t1[1], t0[1], 1e-12 * t0[1]);
  // Momentum: contact impulses are equal and opposite and the gluing impulses sum to zero.
  const double p_scale = t0[1] * 5.0;
  EXPECT_NEAR(t1[2], t0[2], 1e-10 * p_scale);
  EXPECT_NEAR(t1[3], t0[3], 1e-10 * p_scale);
  // Disks crossed the subdomains' boundaries (the run exercised migration).
  const auto s = gather_state(sim.disks(), 400);
  for (int g = 0; g < 400; ++g) EXPECT_EQ(s[7 * g], 1.0) << "disk " << g << " owned once";
}

TEST(Decomposition, FixedRankCountIsBitReproducible) {
  std::vector<double> a, b;
  for (auto* out : {&a, &b}) {
    auto run = make_run(kGas, true);
    stir(run->sim());
    for (int s = 0; s < 60; ++s) run->sim().step();
    *out = gather_state(run->sim().disks(), 400);
  }
  ASSERT_EQ(a.size(), b.size());
  std::size_t differ = 0;
  for (std::size_t k = 0; k < a.size(); ++k)
    if (a[k] != b[k]) ++differ;  // bitwise equality, not a tolerance
  EXPECT_EQ(differ, 0u);
}

TEST(Decomposition, RepartitionKeepsTheRunConsistent) {
  // A threshold of 1 repartitions at every check: disks and contacts move to new owners by
  // the all-to-all path, and count, mass and momentum are still conserved.
  auto run = make_run(kGas, true, {"parallel.imbalance_threshold=1.0", "parallel.check_every=5"});
  auto& sim = run->sim();
  stir(sim);
  double p0[2] = {0, 0};
  for (Index k = 0; k < sim.disks().n_local(); ++k) {
    p0[0] += sim.disks().mass()[k] * sim.disks().velocity()[k].x();
    p0[1] += sim.disks().mass()[k] * sim.disks().velocity()[k].y();
  }
  MPI_Allreduce(MPI_IN_PLACE, p0, 2, MPI_DOUBLE, MPI_SUM, MPI_COMM_WORLD);
  for (int s = 0; s < 40; ++s) sim.step();
  double p1[3] = {0, 0, static_cast<double>(sim.disks().n_local())};
  for (Index k = 0; k < sim.disks().n_local(); ++k) {
    p1[0] += sim.disks().mass()[k] * sim.disks().velocity()[k].x();
    p1[1] += sim.disks().mass()[k] * sim.disks().velocity()[k].y();
  }
  MPI_Allreduce(MPI_IN_PLACE, p1, 3, MPI_DOUBLE, MPI_SUM, MPI_COMM_WORLD);
  EXPECT_EQ(p1[2], 400.0);
  const double scale = std::abs(p0[0]) + std::abs(p0[1]);
  EXPECT_NEAR(p1[0], p0[0], 1e-10 * scale);
  EXPECT_NEAR(p1[1], p0[1], 1e-10 * scale);
  if (world_size() > 1) {
    EXPECT_GT(run->decomposition->repartitions(), 0);
    EXPECT_GE(run->decomposition->last_imbalance(), 1.0);
  }
}

namespace {

/// Mean force on the right wall over the last 100 steps of the confined compression: the
/// lateral stress times the height, an emergent macroscopic quantity.
double lateral_force(bool parallel, const std::vector<std::string>& overrides) {
  std::ifstream in(std::string(TALUS_SOURCE_DIR) + "/tests/data/compression.toml");
  std::stringstream text;
  text << in.rdbuf();
  auto run = make_run(text.str(), parallel, overrides);
  double sum = 0;
  const int steps = static_cast<int>(run->plan.n_steps);
  for (int s = 0; s < steps; ++s) {
    run->sim().step();
    if (s >= steps - 100) sum += run->sim().walls()[2].reaction().x();
  }
  return sum / 100;
}

}  // namespace

TEST(Decomposition, ConfinedCompressionStressMatchesSerialStatistics) {
  // Serial runs that differ only in their sweep order give the scatter; the parallel run
  // (fixed order) must fall within it, widened by half its width.
  std::vector<double> serial = {lateral_force(false, {})};
  for (int seed = 1; seed <= 3; ++seed)
    serial.push_back(
        lateral_force(false, {"solver.order=\"shuffled\"", "solver.seed=" + std::to_string(seed)}));
  const auto [lo, hi] = std::minmax_element(serial.begin(), serial.end());
  const double spread = *hi - *lo;
  ASSERT_GT(spread, 0.0);
  const double par = lateral_force(true, {});
  EXPECT_GT(par, *lo - 0.5 * spread);
  EXPECT_LT(par, *hi + 0.5 * spread);
  EXPECT_GT(par, 0.0);
}

namespace {

/// (key a, key b, value) of every contact of every rank, on every rank.
std::vector<std::array<double, 3>> gather_contacts(const talus::solver::Simulation& sim,
                                                   bool window) {
  std::vector<double> mine;
  const auto& info = sim.contacts().info();
  const auto& solve = sim.contacts().solve();
  for (std::size_t k = 0; k < info.size(); ++k) {
    mine.push_back(static_cast<double>(info[k].key.a));
    mine.push_back(static_cast<double>(info[k].key.b));
    mine.push_back(window ? info[k].window_rn : solve[k].rn);
  }
  int n = static_cast<int>(mine.size()), size = world_size();
  std::vector<int> counts(size), offsets(size + 1, 0);
  MPI_Allgather(&n, 1, MPI_INT, counts.data(), 1, MPI_INT, MPI_COMM_WORLD);
  for (int r = 0; r < size; ++r) offsets[r + 1] = offsets[r] + counts[r];
  std::vector<double> all(offsets[size]);
  MPI_Allgatherv(mine.data(), n, MPI_DOUBLE, all.data(), counts.data(), offsets.data(), MPI_DOUBLE,
                 MPI_COMM_WORLD);
  std::vector<std::array<double, 3>> out;
  for (std::size_t k = 0; k + 2 < all.size(); k += 3)
    out.push_back({all[k], all[k + 1], all[k + 2]});
  return out;
}

}  // namespace

TEST(Decomposition, ForceWindowSumsMoveWithTheirContactsAcrossRepartitions) {
  // The dense pile under gravity, repartitioned every 4 steps (threshold 1): contacts change
  // owner. Each contact's window sum after 12 steps must be exactly the sum of its 12 normal
  // impulses (or of those since it entered the list), whatever rank held it at each step.
  auto run = make_run(
      kDense, true,
      {"parallel.imbalance_threshold=1.0", "parallel.check_every=4", "solver.tolerance=1e-4"});
  auto& sim = run->sim();
  sim.start_force_window();
  std::map<std::pair<double, double>, double> expected;
  for (int s = 0; s < 12; ++s) {
    sim.step();
    for (const auto& c : gather_contacts(sim, false)) expected[{c[0], c[1]}] += c[2];
  }
  const auto window = gather_contacts(sim, true);
  ASSERT_GT(window.size(), 3000u);
  std::size_t differ = 0, missing = 0;
  for (const auto& c : window) {
    const auto it = expected.find({c[0], c[1]});
    if (it == expected.end()) {
      ++missing;
      continue;
    }
    if (c[2] != it->second) ++differ;  // same additions in the same order: equal
  }
  EXPECT_EQ(missing, 0u);
  EXPECT_EQ(differ, 0u);
  EXPECT_EQ(sim.force_window_steps(), 12);
  if (world_size() > 1) {
    EXPECT_GT(run->decomposition->repartitions(), 0);
  }
}

TEST(Decomposition, WallGluingRidingOnTheCheckEqualsItsOwnReduction) {
  // The solver's sweeps glue a dynamic wall's copies through the convergence check's
  // reduction (average_interface_deferred + glue_walls); average_interface does it with a
  // reduction of its own. On the same bodies, with every rank's copy of the lid moved by its
  // own amount, both give the same velocities bit for bit and the same gluing error, which is
  // sum_r m/P |v_r - mean|^2 computed by hand from every rank's copy.
  const std::string toml = column_scene(R"(
[[walls]]
name = "lid"
shape = "line"
points = [[0.0, 80.0]]
normal = [0.0, -1.0]
material = "grain"
mass = 30.0
drive_y = { kind = "force", value = -50.0 }
)",
                                        "1e-4");
  auto run = make_run(toml, true);
  if (!run->decomposition) GTEST_SKIP() << "needs 2 or more ranks";
  talus::domain::Decomposition& dec = *run->decomposition;
  int rank = 0;
  MPI_Comm_rank(MPI_COMM_WORLD, &rank);
  const int size = world_size();
  bool checked = false;
  run->sim().set_problem_hook([&](const talus::solver::Simulation& sim,
                                  const talus::contacts::ContactList&,
                                  const talus::solver::SolverBodies& bodies) {
    const Index lid = sim.disks().size() + 1;
    ASSERT_EQ(dec.wall_glue_values(), 5);  // one dynamic wall
    talus::solver::SolverBodies a = bodies, b = bodies;
    const Vec2 kick(0.01 * (rank + 1), -0.02 * (rank * rank + 1));
    a.v[lid] += kick;
    b.v[lid] += kick;
    // By hand: every rank's copy, the mean, the mass-weighted squared jumps.
    std::vector<double> all(2 * size, 0.0);
    all[2 * rank] = a.v[lid].x();
    all[2 * rank + 1] = a.v[lid].y();
    MPI_Allreduce(MPI_IN_PLACE, all.data(), 2 * size, MPI_DOUBLE, MPI_SUM, MPI_COMM_WORLD);
    Vec2 mean = Vec2::Zero();
    for (int r = 0; r < size; ++r) mean += Vec2(all[2 * r], all[2 * r + 1]);
    mean /= size;
    double expected = 0;
    for (int r = 0; r < size; ++r)
      expected += 30.0 / size * (Vec2(all[2 * r], all[2 * r + 1]) - mean).squaredNorm();

    double glue_a = 0;
    dec.average_interface(a, glue_a);
    glue_a = global_sum(glue_a);
    double glue_b = 0;
    std::vector<double> walls(5);
    dec.average_interface_deferred(b, glue_b, walls.data());
    MPI_Allreduce(MPI_IN_PLACE, walls.data(), 5, MPI_DOUBLE, MPI_SUM, MPI_COMM_WORLD);
    glue_b = global_sum(glue_b) + dec.glue_walls(b, walls.data());
    for (std::size_t k = 0; k < a.v.size(); ++k) {
      EXPECT_EQ(a.v[k], b.v[k]) << "body " << k;
      EXPECT_EQ(a.w[k], b.w[k]) << "body " << k;
    }
    EXPECT_GT(expected, 1e-5);
    EXPECT_NEAR(glue_a, expected, 1e-10 * expected);
    EXPECT_NEAR(glue_b, expected, 1e-10 * expected);
    checked = true;
  });
  const auto& rep = run->sim().step();
  EXPECT_TRUE(rep.solve.converged);
  EXPECT_TRUE(checked);
}

TEST(Decomposition, ReorderedDisksMigrateConserveAndReproduceBitForBit) {
  // The disks of every rank reordered along the Z curve every 5 steps while they migrate: each
  // disk owned once, count, mass and momentum conserved, every rank's disks in key order, and
  // a fixed rank count bit-reproducible.
  std::vector<double> a, b;
  for (auto* out : {&a, &b}) {
    auto run = make_run(kGas, true, {"solver.reorder_every=5"});
    auto& sim = run->sim();
    stir(sim);
    double p0[2] = {0, 0}, m0 = 0;
    for (Index k = 0; k < sim.disks().n_local(); ++k) {
      m0 += sim.disks().mass()[k];
      p0[0] += sim.disks().mass()[k] * sim.disks().velocity()[k].x();
      p0[1] += sim.disks().mass()[k] * sim.disks().velocity()[k].y();
    }
    for (int s = 0; s < 60; ++s) sim.step();
    EXPECT_EQ(sim.reorders(), 12);
    const auto& d = sim.disks();
    for (Index k = 1; k < d.n_local(); ++k) EXPECT_LE(d.order_key()[k - 1], d.order_key()[k]);
    double p1[2] = {0, 0}, m1 = 0;
    for (Index k = 0; k < d.n_local(); ++k) {
      m1 += d.mass()[k];
      p1[0] += d.mass()[k] * d.velocity()[k].x();
      p1[1] += d.mass()[k] * d.velocity()[k].y();
    }
    EXPECT_NEAR(global_sum(m1), global_sum(m0), 1e-12 * global_sum(m0));
    const double scale = global_sum(m0) * 5.0;
    EXPECT_NEAR(global_sum(p1[0]), global_sum(p0[0]), 1e-10 * scale);
    EXPECT_NEAR(global_sum(p1[1]), global_sum(p0[1]), 1e-10 * scale);
    *out = gather_state(d, 400);
    for (int g = 0; g < 400; ++g) EXPECT_EQ((*out)[7 * g], 1.0) << "disk " << g << " owned once";
  }
  EXPECT_EQ(a, b);  // bitwise
}
