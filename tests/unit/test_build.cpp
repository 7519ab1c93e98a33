// Building a run from a SceneSpec: seeded disk generation (no overlaps, inside the box,
// reproducible, diameters uniform by volume fraction), global ids, loads, kernel features.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "talus/core/error.hpp"
#include "talus/scenes/build.hpp"

using namespace talus;
using scenes::SceneSpec;

namespace {

SceneSpec base_scene() {
  SceneSpec s;
  s.source_file = "test.toml";
  s.materials.push_back({"grain", 2600.0});
  s.materials.push_back({"steel", 7800.0});
  scenes::PairLawSpec gg;
  gg.material_a = gg.material_b = "grain";
  gg.friction = 0.3;
  s.pair_laws.push_back(gg);
  scenes::PairLawSpec gs = gg;
  gs.material_b = "steel";
  s.pair_laws.push_back(gs);
  s.solver.dt = 1e-4;
  s.solver.steps = 10;
  return s;
}

scenes::DiskGeneratorSpec generator(std::int64_t count, std::uint64_t seed) {
  scenes::DiskGeneratorSpec g;
  g.x_min = 0;
  g.x_max = 60;
  g.y_min = 0;
  g.y_max = 60;
  g.count = count;
  g.d_min = 1;
  g.d_max = 4;
  g.material = "grain";
  g.seed = seed;
  return g;
}

}  // namespace

TEST(Build, GeneratedDisksDoNotOverlapAndStayInTheBox) {
  SceneSpec s = base_scene();
  s.disk_generators.push_back(generator(300, 7));
  const scenes::RunPlan plan = scenes::build_run(s);
  const auto& d = plan.simulation->disks();
  ASSERT_EQ(d.n_local(), 300);
  for (Index i = 0; i < d.n_local(); ++i) {
    const Vec2 x = d.position()[i];
    const Real r = d.radius()[i];
    EXPECT_GE(x.x() - r, 0.0);
    EXPECT_LE(x.x() + r, 60.0);
    EXPECT_GE(x.y() - r, 0.0);
    EXPECT_LE(x.y() + r, 60.0);
    EXPECT_GE(2 * r, 1.0 - 1e-12);
    EXPECT_LE(2 * r, 4.0 + 1e-12);
    for (Index j = i + 1; j < d.n_local(); ++j)
      EXPECT_GE((x - d.position()[j]).norm(), r + d.radius()[j] - 1e-12) << i << " " << j;
  }
  EXPECT_EQ(d.global_id().front(), 0);
  EXPECT_EQ(d.global_id().back(), 299);
}

TEST(Build, GenerationIsReproducibleFromTheSeed) {
  SceneSpec a = base_scene(), b = base_scene(), c = base_scene();
  a.disk_generators.push_back(generator(100, 42));
  b.disk_generators.push_back(generator(100, 42));
  c.disk_generators.push_back(generator(100, 43));
  const auto pa = scenes::build_run(a), pb = scenes::build_run(b), pc = scenes::build_run(c);
  bool same_ab = true, same_ac = true;
  for (Index k = 0; k < 100; ++k) {
    same_ab &= pa.simulation->disks().position()[k] == pb.simulation->disks().position()[k];
    same_ac &= pa.simulation->disks().position()[k] == pc.simulation->disks().position()[k];
  }
  EXPECT_TRUE(same_ab);
  EXPECT_FALSE(same_ac);
}

TEST(Build, DiametersAreUniformByVolumeFraction) {
  // With p(d) ~ 1/d^2 on [1, 4], the area (volume) fraction carried by each of 3 equal
  // diameter bins is 1/3. 200 000 samples: the standard error of each fraction is < 0.3 %.
  scenes::DiskGeneratorSpec g = generator(200000, 3);
  const std::vector<Real> d = scenes::sample_diameters(g);
  double total = 0, bins[3] = {0, 0, 0};
  for (Real v : d) {
    ASSERT_GE(v, 1.0);
    ASSERT_LE(v, 4.0);
    const int b = std::min(2, static_cast<int>((v - 1.0) / 1.0));
    bins[b] += v * v;
    total += v * v;
  }
  for (double b : bins) EXPECT_NEAR(b / total, 1.0 / 3.0, 0.01);
  // The uniform-in-d option gives equal counts per bin instead.
  g.distribution = "uniform";
  const std::vector<Real> u = scenes::sample_diameters(g);
  const auto low = std::count_if(u.begin(), u.end(), [](Real v) { return v < 2.0; });
  EXPECT_NEAR(static_cast<double>(low) / u.size(), 1.0 / 3.0, 0.01);
}

TEST(Build, OvercrowdedGeneratorIsAnInputError) {
  SceneSpec s = base_scene();
  scenes::DiskGeneratorSpec g = generator(2000, 1);
  g.x_max = 20;
  g.y_max = 20;
  g.max_attempts = 50;
  g.line = 12;
  s.disk_generators.push_back(g);
  try {
    scenes::build_run(s);
    FAIL() << "expected an InputError";
  } catch (const InputError& e) {
    ASSERT_EQ(e.diagnostics().size(), 1u);
    EXPECT_EQ(e.diagnostics()[0].line, 12);
    EXPECT_NE(e.diagnostics()[0].message.find("too small"), std::string::npos);
  }
}

TEST(Build, LoadsAndKernelFeatures) {
  SceneSpec s = base_scene();
  scenes::DiskSpec d;
  d.radius = 0.5;
  d.material = "grain";
  for (int k = 0; k < 4; ++k) {
    d.position = Vec2(2.0 * k, 0);
    s.disks.push_back(d);
  }
  scenes::DiskLoadSpec load;
  load.first = 1;
  load.last = 2;
  load.force = Vec2(3, -4);
  s.loads.push_back(load);
  auto plan = scenes::build_run(s);
  const auto& f = plan.simulation->disks().external_force();
  EXPECT_EQ(f[0], Vec2::Zero());
  EXPECT_EQ(f[1], Vec2(3, -4));
  EXPECT_EQ(f[2], Vec2(3, -4));
  EXPECT_EQ(f[3], Vec2::Zero());
  EXPECT_EQ(plan.simulation->kernel_name(), "frictional");
  EXPECT_NEAR(plan.simulation->step_settings().alert_distance, 0.05, 1e-15);

  s.pair_laws[0].rolling_friction = 0.1;
  s.pair_laws[0].bond_strength = 1e5;
  EXPECT_EQ(scenes::build_run(s).simulation->kernel_name(), "frictional+rolling+cohesion");
  s.solver.kernel = "full";
  EXPECT_EQ(scenes::build_run(s).simulation->kernel_name(), "full");
}

TEST(Build, SharesSplitTheDisksAndKeepTheirLoads) {
  // A parallel run starts from round-robin shares: together they hold every disk once, each
  // with its own global id and load, and the same default alert distance.
  SceneSpec s = base_scene();
  s.disk_generators.push_back(generator(50, 9));
  scenes::DiskLoadSpec load;
  load.first = 10;
  load.last = 19;
  load.force = Vec2(0, -7);
  s.loads.push_back(load);
  const auto whole = scenes::build_run(s);
  std::vector<int> seen(50, 0);
  for (int share = 0; share < 3; ++share) {
    const auto part = scenes::build_run(s, share, 3);
    const auto& d = part.simulation->disks();
    EXPECT_EQ(part.simulation->step_settings().alert_distance,
              whole.simulation->step_settings().alert_distance);
    for (Index k = 0; k < d.n_local(); ++k) {
      const GlobalId g = d.global_id()[k];
      EXPECT_EQ(g % 3, share);
      ++seen[g];
      EXPECT_EQ(d.position()[k], whole.simulation->disks().position()[g]);
      EXPECT_EQ(d.external_force()[k], (g >= 10 && g <= 19) ? Vec2(0, -7) : Vec2(0, 0));
    }
  }
  for (int g = 0; g < 50; ++g) EXPECT_EQ(seen[g], 1) << g;
}
