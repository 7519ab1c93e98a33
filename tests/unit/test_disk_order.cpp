// The disks' storage order (issue 19, item 3): Z-order keys of positions, the store sorted by
// (key, global id) through removals, migrations' records and checkpoints, and a run whose disks
// are reordered solving the same steps as one whose disks are not.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>
#include <vector>

#include "talus/bodies/disk_store.hpp"
#include "talus/core/archive.hpp"
#include "talus/geometry/z_order.hpp"
#include "talus/io/scene_reader.hpp"
#include "talus/scenes/build.hpp"

using talus::GlobalId;
using talus::Index;
using talus::Real;
using talus::Vec2;
using talus::bodies::DiskRecord;
using talus::bodies::DiskStore;
using talus::geometry::z_order_index;
using talus::geometry::z_order_key;

TEST(ZOrder, CellsFollowTheZCurveAndKeysAreExactIntegers) {
  // The four cells of a 2x2 block in Z order, then the next block to the right.
  EXPECT_EQ(z_order_index(0, 0), 0u);
  EXPECT_EQ(z_order_index(1, 0), 1u);
  EXPECT_EQ(z_order_index(0, 1), 2u);
  EXPECT_EQ(z_order_index(1, 1), 3u);
  EXPECT_EQ(z_order_index(2, 0), 4u);
  EXPECT_EQ(z_order_index(0, 2), 8u);
  // The largest cell: 2^52 - 1, below 2^53 (exact as a double).
  const std::uint32_t top = (1u << talus::geometry::kZOrderBits) - 1;
  EXPECT_EQ(z_order_index(top, top), (std::uint64_t{1} << 52) - 1);
  const Real far = z_order_key(Vec2(1e30, 1e30), 1.0);
  EXPECT_EQ(far, std::ldexp(1.0, 52) - 1);
  EXPECT_EQ(z_order_key(Vec2(-1e30, -1e30), 1.0), 0.0);
  // A NaN coordinate counts as the lowest cell (no undefined conversion).
  const Real nan = std::numeric_limits<Real>::quiet_NaN();
  EXPECT_EQ(z_order_key(Vec2(nan, -1e30), 1.0), 0.0);
  // Cells of side 2 m, the grid centred on the origin: a negative and a positive neighbour.
  EXPECT_LT(z_order_key(Vec2(-0.5, 0.1), 2.0), z_order_key(Vec2(0.5, 0.1), 2.0));
  EXPECT_EQ(z_order_key(Vec2(0.2, 0.3), 2.0), z_order_key(Vec2(1.9, 1.9), 2.0));
}

TEST(ZOrder, StoredInKeyOrderNeighboursAreNearInIndex) {
  // 4096 disks on a 64 x 64 lattice, stored in a random order: the mean index distance between
  // lattice neighbours is about a third of the set; in Z order, a few lattice rows.
  std::vector<Vec2> p;
  for (int y = 0; y < 64; ++y)
    for (int x = 0; x < 64; ++x) p.emplace_back(2.0 * x + 1, 2.0 * y + 1);
  std::mt19937 rng(3);
  std::shuffle(p.begin(), p.end(), rng);
  DiskStore d;
  for (std::size_t k = 0; k < p.size(); ++k) d.add(static_cast<GlobalId>(k), p[k], 1.0, 1.0, 0);
  auto mean_neighbour_distance = [&]() {
    std::vector<Index> at(64 * 64);
    for (Index k = 0; k < d.n_local(); ++k) {
      const int x = static_cast<int>(d.position()[k].x() / 2),
                y = static_cast<int>(d.position()[k].y() / 2);
      at[static_cast<std::size_t>(64 * y + x)] = k;
    }
    double sum = 0;
    int n = 0;
    for (int y = 0; y < 64; ++y)
      for (int x = 0; x + 1 < 64; ++x) {
        sum += std::abs(at[64 * y + x] - at[64 * y + x + 1]) +
               std::abs(at[64 * x + y] - at[64 * (x + 1) + y]);
        n += 2;
      }
    return sum / n;
  };
  const double before = mean_neighbour_distance();
  std::vector<Real> keys;
  for (Index k = 0; k < d.n_local(); ++k) keys.push_back(z_order_key(d.position()[k], 2.0));
  d.reorder_owned(keys);
  const double after = mean_neighbour_distance();
  EXPECT_GT(before, 1000.0);
  EXPECT_LT(after, 100.0);
  for (Index k = 1; k < d.n_local(); ++k) EXPECT_LE(d.order_key()[k - 1], d.order_key()[k]);
}

TEST(DiskOrder, TheStoreKeepsKeyThenIdOrderThroughRemovalsRecordsAndCheckpoints) {
  DiskStore d;
  // Ids 0..5 with keys 3, 1, 1, 0, 2, 1: the order is (key, id).
  const std::vector<Real> keys = {3, 1, 1, 0, 2, 1};
  for (GlobalId g = 0; g < 6; ++g) d.add(g, Vec2(static_cast<Real>(g), 0.0), 0.5, 1.0, 0);
  EXPECT_EQ(d.order_key()[0], 0.0);  // 0 until reordered: the store is by id
  d.reorder_owned(keys);
  const std::vector<GlobalId> expected = {3, 1, 2, 5, 4, 0};
  EXPECT_EQ(d.global_id(), expected);
  // A disk's record carries its key through a pack (migration, ghosts) and back.
  std::vector<double> buf;
  d.record(2).pack(buf);
  ASSERT_EQ(buf.size(), static_cast<std::size_t>(DiskRecord::kPacked));
  const DiskRecord r = DiskRecord::unpack(buf.data());
  EXPECT_EQ(r.global_id, 2);
  EXPECT_EQ(r.order_key, 1.0);
  // Removing a disk keeps the others' order; an arriving disk takes its key's place.
  std::vector<char> keep(6, 1);
  keep[2] = 0;  // id 2
  d.keep_owned(keep);
  DiskRecord arriving = d.record(0);
  arriving.global_id = 9;
  arriving.order_key = 1.5;
  d.add_owned(arriving);
  d.sort_owned();
  const std::vector<GlobalId> after = {3, 1, 5, 9, 4, 0};
  EXPECT_EQ(d.global_id(), after);
  // A checkpoint restores the same store, keys included.
  talus::core::Archive out;
  d.checkpoint(out);
  talus::core::Archive in(out.bytes());
  DiskStore back;
  back.checkpoint(in);
  EXPECT_TRUE(in.at_end());
  EXPECT_EQ(back.global_id(), after);
  EXPECT_EQ(back.order_key(), d.order_key());
}

TEST(DiskOrder, AReorderedRunSolvesTheSameStepsAndIsReproducible) {
  auto make = [](const std::string& every) {
    // tests/data/periodic_gas.toml, solved tightly: the states compare to 1e-6 below.
    auto spec = talus::io::read_scene(
        std::string(TALUS_SOURCE_DIR) + "/tests/data/periodic_gas.toml",
        {"solver.reorder_every=" + every, "solver.tolerance=1e-10", "solver.max_sweeps=5000"});
    auto plan = talus::scenes::build_run(spec);
    auto& d = plan.simulation->disks();
    for (Index k = 0; k < d.n_local(); ++k) {
      const GlobalId g = d.global_id()[k];
      d.velocity()[k] = Vec2(5.0 * std::sin(1.7 * g), 3.0 * std::cos(2.3 * g));
    }
    return plan;
  };
  // The state by global id: (x, y, vx, vy, omega) per disk.
  auto state = [](const talus::solver::Simulation& sim) {
    const DiskStore& d = sim.disks();
    std::vector<double> s(5 * 400);
    for (Index k = 0; k < d.n_local(); ++k) {
      double* p = &s[5 * static_cast<std::size_t>(d.global_id()[k])];
      p[0] = d.position()[k].x();
      p[1] = d.position()[k].y();
      p[2] = d.velocity()[k].x();
      p[3] = d.velocity()[k].y();
      p[4] = d.omega()[k];
    }
    return s;
  };
  auto plain = make("0"), reordered = make("5"), again = make("5");
  std::int64_t contacts = 0;
  for (int s = 0; s < 20; ++s) {
    contacts += plain.simulation->step().n_contacts;
    reordered.simulation->step();
    again.simulation->step();
  }
  EXPECT_GT(contacts, 0);
  EXPECT_EQ(plain.simulation->reorders(), 0);
  EXPECT_EQ(reordered.simulation->reorders(), 4);  // before steps 1, 6, 11, 16
  const DiskStore& d = reordered.simulation->disks();
  ASSERT_EQ(d.n_local(), 400);
  for (Index k = 1; k < d.n_local(); ++k) EXPECT_LE(d.order_key()[k - 1], d.order_key()[k]);
  EXPECT_FALSE(std::is_sorted(d.global_id().begin(), d.global_id().end()));
  // The same steps: the solve is converged to 1e-10 in both, so the states agree to about
  // that over 20 steps of a dilute gas (the sweep order is all that differs).
  const auto a = state(*plain.simulation), b = state(*reordered.simulation);
  double worst = 0;
  for (std::size_t k = 0; k < a.size(); ++k) worst = std::max(worst, std::abs(a[k] - b[k]));
  EXPECT_LT(worst, 1e-6);
  EXPECT_GT(worst, 0.0);  // the order did change the iterates
  // Bit-reproducible with the same settings.
  EXPECT_EQ(b, state(*again.simulation));
}
