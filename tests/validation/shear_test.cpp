// Validation of the simple shear test (thesis chapter 4) on a small periodic sample: 250 disks,
// d in [0.6, 2.4] m, period 18 m, sigma = 1 MN/m, rough walls (mu_s = mu_r = 1), top wall at
// 2.5 m/s to gamma = 1.5 (inertial number below 1e-2).
//
// - frictionless disks give mu* between 0.05 and 0.2 and no dilation at the critical state;
// - in the steady state the stress tensor from the contacts gives the wall's tau / sigma;
// - the partial friction coefficients of the four contact populations sum to mu*;
// - the mean horizontal velocity is linear in height (the shear is not localised);
// - block-averaged means and standard errors on known series.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <map>

#include <unistd.h>

#include "talus/analysis/profile.hpp"
#include "talus/io/scene_reader.hpp"
#include "talus/protocols/preparation.hpp"
#include "talus/protocols/registry.hpp"
#include "talus/protocols/shear.hpp"

namespace {

using namespace talus;
namespace fs = std::filesystem;

std::string scene_text(const std::string& sample, Real mu_s, Real mu_r) {
  return R"(
[[materials]]
name = "grain"
[[materials]]
name = "wall"
[[laws]]
a = "grain"
b = "grain"
friction = )" +
         std::to_string(mu_s) + "\nrolling_friction = " + std::to_string(mu_r) + R"(
[[laws]]
a = "grain"
b = "wall"
friction = 1.0
rolling_friction = 1.0
[sample]
file = ")" +
         sample + R"("
material = "grain"
wall_material = "wall"
count = 250
d_min = 0.6
d_max = 2.4
width = 18.0
periodic = true
[sample.relaxation]
dt = 1e-3
[shear]
pressure = 1.0e6
velocity = 2.5
ramp_time = 0.2
gamma = 1.5
analysis_every = 5
[solver]
dt = 5e-4
tolerance = 5e-3
)";
}

struct Cleanup {
  fs::path dir;
  ~Cleanup() {
    std::error_code ec;
    if (!dir.empty()) fs::remove_all(dir, ec);
  }
} g_cleanup;

const std::string& sample_file() {
  static const std::string path = [] {
    const fs::path d = fs::temp_directory_path() / ("talus_shear_" + std::to_string(::getpid()));
    fs::remove_all(d);
    fs::create_directories(d);
    g_cleanup.dir = d;
    const std::string file = (d / "sample.h5").string();
    const auto spec = protocols::read_scene_string(scene_text(file, 0, 0), "shear_test.toml");
    protocols::ProtocolRun run = protocols::make_preparation(spec, 0, 1);
    solver::Simulation& sim = *run.plan.simulation;
    run.protocol->start(sim);
    bool done = false;
    for (std::int64_t s = 0; s < protocols::sample_spec(spec).relax_max_steps && !done; ++s) {
      run.protocol->before_step(sim);
      sim.step();
      done = run.protocol->after_step(sim);
    }
    EXPECT_TRUE(done);
    EXPECT_EQ(run.protocol->write_files(protocols::RunFiles{}, 0), "");
    return file;
  }();
  return path;
}

struct ShearRun {
  std::map<std::string, std::vector<double>> series;  // every step's protocol values
  Real worst_partial_sum_error = 0;
  analysis::ProfileResult profile;  // mean v_x(y) at the end
  Real height = 0, top_speed = 0;
  bool completed = false;
};

ShearRun run_shear(Real mu_s, Real mu_r) {
  const auto spec =
      protocols::read_scene_string(scene_text(sample_file(), mu_s, mu_r), "shear_test.toml");
  protocols::ProtocolRun run = protocols::make_shear(spec, 0, 1);
  solver::Simulation& sim = *run.plan.simulation;
  const auto cols = run.protocol->columns();
  ShearRun out;
  run.protocol->start(sim);
  for (std::int64_t s = 0; s < 200000 && !out.completed; ++s) {
    run.protocol->before_step(sim);
    sim.step();
    out.completed = run.protocol->after_step(sim);
    const auto v = run.protocol->values();
    for (std::size_t k = 0; k < cols.size(); ++k) out.series[cols[k].first].push_back(v[k]);
    const Real parts = out.series["mu_star_s_nr"].back() + out.series["mu_star_ns_r"].back() +
                       out.series["mu_star_s_r"].back() + out.series["mu_star_ns_nr"].back();
    out.worst_partial_sum_error =
        std::max(out.worst_partial_sum_error, std::abs(parts - out.series["mu_star"].back()));
  }
  out.height = out.series["height"].back();
  out.top_speed = sim.walls()[1].velocity().x();
  analysis::ProfileAccumulator prof(0.0, out.height, 6);
  for (Index k = 0; k < sim.disks().n_local(); ++k)
    prof.add(sim.disks().position()[k].y(), sim.disks().velocity()[k].x(), sim.disks().mass()[k]);
  out.profile = prof.result();
  return out;
}

/// Mean of a series over the last 60 % of gamma.
Real critical_mean(const ShearRun& r, const std::string& name) {
  const auto& g = r.series.at("gamma");
  const auto& v = r.series.at(name);
  const Real from = 0.4 * g.back();
  double s = 0;
  int n = 0;
  for (std::size_t k = 0; k < g.size(); ++k)
    if (g[k] >= from) {
      s += v[k];
      ++n;
    }
  return s / n;
}

const ShearRun& frictionless() {
  static const ShearRun r = run_shear(0.0, 0.0);
  return r;
}
const ShearRun& frictional() {
  static const ShearRun r = run_shear(0.4, 0.1);
  return r;
}

}  // namespace

TEST(ShearTest, FrictionlessDisksGiveALowFrictionAndNoDilation) {
  const auto& r = frictionless();
  ASSERT_TRUE(r.completed);
  const Real mu = critical_mean(r, "mu_star");
  std::printf("frictionless: mu* %.4f, tau/sigma %.4f\n", mu, critical_mean(r, "mu_wall"));
  EXPECT_GT(mu, 0.05);
  EXPECT_LT(mu, 0.2);
  // No dilation at the critical state: the packing fraction moves by less than 0.005 between
  // the start and the end of the window (averages over the first and last tenth of it).
  const auto& g = r.series.at("gamma");
  const auto& nu = r.series.at("packing_fraction");
  double a = 0, b = 0;
  int na = 0, nb = 0;
  for (std::size_t k = 0; k < g.size(); ++k) {
    if (g[k] >= 0.6 && g[k] < 0.69) a += nu[k], ++na;
    if (g[k] >= 1.41) b += nu[k], ++nb;
  }
  EXPECT_LT(std::abs(b / nb - a / na), 0.005) << a / na << " -> " << b / nb;
}

TEST(ShearTest, ContactStressMatchesTheWallsAndPartialFrictionsSumToMuStar) {
  const auto& r = frictional();
  ASSERT_TRUE(r.completed);
  const Real mu = critical_mean(r, "mu_star"), wall = critical_mean(r, "mu_wall");
  std::printf("frictional: mu* %.4f, tau/sigma %.4f\n", mu, wall);
  EXPECT_NEAR(mu, wall, 0.05);
  EXPECT_GT(mu, 0.25);  // mu_s = 0.4, mu_r = 0.1: well above the frictionless value
  EXPECT_LT(r.worst_partial_sum_error, 1e-9);
}

TEST(ShearTest, VelocityProfileIsLinear) {
  const auto& r = frictional();
  ASSERT_TRUE(r.completed);
  // Least-squares line of the mean v_x against y over the bins: R^2 > 0.8 and a slope near
  // the imposed rate v / H (the rough walls carry the disks next to them).
  const auto& p = r.profile;
  double sx = 0, sy = 0, sxx = 0, sxy = 0, syy = 0;
  int n = 0;
  for (std::size_t k = 0; k < p.centers.size(); ++k) {
    if (!(p.counts[k] > 0)) continue;
    const double x = p.centers[k], y = p.mean[k];
    sx += x, sy += y, sxx += x * x, sxy += x * y, syy += y * y, ++n;
  }
  ASSERT_GE(n, 5);
  const double cov = sxy - sx * sy / n, vx = sxx - sx * sx / n, vy = syy - sy * sy / n;
  const double r2 = cov * cov / (vx * vy), slope = cov / vx;
  std::printf("profile: slope %.4f 1/s (v/H = %.4f), R^2 %.3f\n", slope, r.top_speed / r.height,
              r2);
  EXPECT_GT(r2, 0.8);
  EXPECT_GT(slope, 0.3 * r.top_speed / r.height);
  EXPECT_LT(slope, 1.5 * r.top_speed / r.height);
}

TEST(ShearBlockMean, KnownSeries) {
  // Ten blocks of ten rows, block k holding the value k: mean 4.5, block means 0..9, their
  // standard deviation sqrt(55/6), error sqrt(55/6 / 10).
  std::vector<Real> v;
  for (int k = 0; k < 10; ++k)
    for (int r = 0; r < 10; ++r) v.push_back(k);
  const auto b = protocols::block_mean(v, 10);
  EXPECT_DOUBLE_EQ(b.mean, 4.5);
  EXPECT_NEAR(b.error, std::sqrt(55.0 / 6.0 / 10.0), 1e-12);
  EXPECT_EQ(b.rows, 100);
  // A constant series has no error; one block has no error estimate.
  EXPECT_EQ(protocols::block_mean(std::vector<Real>(50, 2.0), 5).error, 0.0);
  EXPECT_TRUE(std::isnan(protocols::block_mean(std::vector<Real>(50, 2.0), 1).error));
}
