// talus run of a [landslide] on a prepared slope, end to end: the buoyancy of the water table
// against exact statics on a column of disks on a flat rupture surface (frictionless side walls:
// the floor carries everything), fully and partly submerged; the step and linear weakening on
// a disk sliding down SR; a slab's failure against limit equilibrium; the run ending at the
// deposit; Newmark's sliding block under an acceleration pulse; the input errors of the
// earthquake and weakening keys.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "json_field.hpp"
#include "shell.hpp"
#include "talus/geometry/disk_segment.hpp"
#include "talus/prep/slope_file.hpp"

namespace fs = std::filesystem;

namespace {

using talus_test::read_file;
using talus_test::Result;
using talus_test::shell;

const std::string kTalus = TALUS_BINARY;

const char* kColumn = R"({"type": "FeatureCollection", "name": "column", "units": "m", "features": [
 {"type": "Feature", "properties": {"name": "box", "role": "box"},
  "geometry": {"type": "Polygon", "coordinates": [[[0, 0], [8, 0], [8, 20], [0, 20], [0, 0]]]}},
 {"type": "Feature", "properties": {"name": "L", "role": "layer"},
  "geometry": {"type": "Polygon", "coordinates": [[[0, 0], [8, 0], [8, 4], [0, 4], [0, 0]]]}},
 {"type": "Feature", "properties": {"name": "SR", "role": "rupture_surface"},
  "geometry": {"type": "LineString", "coordinates": [[0, 0], [8, 0]]}},
 {"type": "Feature", "properties": {"name": "left", "role": "boundary"},
  "geometry": {"type": "LineString", "coordinates": [[0, 0], [0, 20]]}},
 {"type": "Feature", "properties": {"name": "right", "role": "boundary"},
  "geometry": {"type": "LineString", "coordinates": [[8, 0], [8, 20]]}}]})";

const char* kScene = R"(title = "buoyancy of a column"
gravity = [0.0, -9.81]
[[materials]]
name = "L"
density = 2600.0
[[materials]]
name = "floor"
[[materials]]
name = "side"
[[laws]]
a = "L"
b = ["L", "floor"]
friction = 0.3
[[laws]]
a = "L"
b = "side"
friction = 0.0
[solver]
dt = 1e-3
duration = 0.05
criterion = "residual"
tolerance = 1e-11
max_sweeps = 200000
[slope]
cross_section = "column.geojson"
file = "column.slope.h5"
d_min = 1.0
d_max = 1.5
[slope.layers]
L = "L"
[slope.walls]
SR = "floor"
left = "side"
right = "side"
[slope.settling]
hold_steps = 0
[landslide]
water_time = [0.0]
water_level = [30.0]
unit_weight = 9810.0
)";

/// The last row of observables/landslide/<name> in a run file.
double last(const fs::path& h5, const std::string& name) {
  const Result r =
      shell(std::string(TALUS_PYTHON) + " -c \"import h5py; f = h5py.File('" + h5.string() +
            "'); print(repr(float(f['observables/landslide/" + name + "/value'][-1])))\"");
  EXPECT_EQ(r.status, 0) << r.output;
  return std::stod(r.output);
}

/// The per-frame dataset particles/disks/<name>/value of a run file: [frame][disk], the disks
/// in global-id order.
std::vector<std::vector<double>> frame_series(const fs::path& h5, const std::string& name) {
  const Result r =
      shell(std::string(TALUS_PYTHON) + " -c \"import h5py; f = h5py.File('" + h5.string() +
            "'); [print(' '.join(repr(float(v)) for v in row)) for row in f['" +
            "particles/disks/" + name + "/value'][:]]\"");
  EXPECT_EQ(r.status, 0) << r.output;
  std::vector<std::vector<double>> out;
  std::istringstream in(r.output);
  for (std::string line; std::getline(in, line);) {
    std::istringstream ls(line);
    out.emplace_back();
    for (double v; ls >> v;) out.back().push_back(v);
  }
  return out;
}

}  // namespace

TEST(LandslideCli, BuoyancyOfAColumnIsExactFullyAndPartlySubmerged) {
  const fs::path dir = talus_test::scratch("landslide", "column");
  std::ofstream(dir / "column.geojson") << kColumn;
  std::ofstream(dir / "column.toml") << kScene;
  Result r = shell("cd " + dir.string() + " && " + kTalus + " prepare column.toml");
  ASSERT_EQ(r.status, 0) << r.output;
  const auto slope = talus::prep::read_slope((dir / "column.slope.h5").string());
  ASSERT_GT(slope.radius.size(), 15u);
  double weight = 0, volume = 0;
  for (double rad : slope.radius) {
    weight += 2600.0 * talus::kPi * rad * rad * 9.81;
    volume += talus::kPi * rad * rad;
  }
  // Fully under water: the floor carries the weight minus V gamma_w (cos theta = 1).
  r = shell("cd " + dir.string() + " && " + kTalus + " run column.toml -o full");
  ASSERT_EQ(r.status, 0) << r.output;
  const fs::path full = dir / "full" / "talus.h5";
  const double buoyancy = volume * 9810.0;
  EXPECT_NEAR(last(full, "U_SR"), buoyancy, 1e-12 * buoyancy);
  EXPECT_NEAR(last(full, "N_eff_SR"), weight - buoyancy, 1e-6 * (weight - buoyancy));
  EXPECT_NEAR(last(full, "N_SR"), weight, 1e-6 * weight);
  // The floor's friction may hold horizontal forces locked in by the settling (balanced by
  // the side walls' normal forces), within Coulomb's bound.
  EXPECT_LE(std::abs(last(full, "T_SR")), 0.3 * last(full, "N_eff_SR"));
  EXPECT_EQ(last(full, "submerged_disks"), static_cast<double>(slope.radius.size()));
  // The same on 2 ranks (sums over the ranks; the disks distributed by the decomposition).
  r = shell("cd " + dir.string() + " && " + talus_test::kMpi + "-n 2 " + kTalus +
            " run column.toml -o full2");
  ASSERT_EQ(r.status, 0) << r.output;
  const fs::path full2 = dir / "full2" / "talus.h5";
  EXPECT_NEAR(last(full2, "U_SR"), buoyancy, 1e-12 * buoyancy);
  EXPECT_NEAR(last(full2, "N_eff_SR"), weight - buoyancy, 1e-6 * (weight - buoyancy));
  EXPECT_EQ(last(full2, "submerged_disks"), static_cast<double>(slope.radius.size()));
  // Water at 2 m: each disk gets the buoyancy of its area below the table (partly submerged
  // disks: the circular segment), the floor carries the rest.
  r = shell("cd " + dir.string() + " && " + kTalus +
            " run column.toml --set landslide.water_level=[2.0] -o part");
  ASSERT_EQ(r.status, 0) << r.output;
  const fs::path part = dir / "part" / "talus.h5";
  double u = 0;
  int wet = 0;
  for (std::size_t k = 0; k < slope.radius.size(); ++k) {
    const double a = talus::geometry::disk_area_below(slope.radius[k], 2.0 - slope.position[k].y());
    u += a * 9810.0;
    wet += a > 0 ? 1 : 0;
  }
  ASSERT_GT(wet, 0);
  ASSERT_LT(wet, static_cast<int>(slope.radius.size()));
  EXPECT_NEAR(last(part, "U_SR"), u, 1e-6 * u);  // the disks have not moved (at rest)
  EXPECT_NEAR(last(part, "N_eff_SR") + last(part, "U_SR"), weight, 1e-6 * weight);
  EXPECT_EQ(last(part, "submerged_disks"), static_cast<double>(wet));
  // The last frame's submerged fractions are the same segments.
  const auto fraction = frame_series(part, "submerged");
  ASSERT_FALSE(fraction.empty());
  ASSERT_EQ(fraction.back().size(), slope.radius.size());
  double u_frame = 0;
  for (std::size_t k = 0; k < slope.radius.size(); ++k)
    u_frame += fraction.back()[k] * talus::kPi * slope.radius[k] * slope.radius[k] * 9810.0;
  EXPECT_NEAR(u_frame, u, 1e-6 * u);
  fs::remove_all(dir);
}

namespace {

/// One disk on a rupture surface dipping 30 degrees (a layer that holds one disk of d = 1 m).
const char* kIncline =
    R"({"type": "FeatureCollection", "name": "incline", "units": "m", "features": [
 {"type": "Feature", "properties": {"name": "box", "role": "box"},
  "geometry": {"type": "Polygon", "coordinates": [[[0, -5], [20, -5], [20, 15], [0, 15], [0, -5]]]}},
 {"type": "Feature", "properties": {"name": "L", "role": "layer"},
  "geometry": {"type": "Polygon", "coordinates": [[[2, 8.845299461620748], [3.6, 7.921539030917347],
     [3.6, 9.221539030917347], [2, 10.145299461620748], [2, 8.845299461620748]]]}},
 {"type": "Feature", "properties": {"name": "SR", "role": "rupture_surface"},
  "geometry": {"type": "LineString", "coordinates": [[0, 10], [20, -1.547005383792516]]}},
 {"type": "Feature", "properties": {"name": "left", "role": "boundary"},
  "geometry": {"type": "LineString", "coordinates": [[0, -5], [0, 15]]}},
 {"type": "Feature", "properties": {"name": "right", "role": "boundary"},
  "geometry": {"type": "LineString", "coordinates": [[20, -5], [20, 15]]}}]})";

const char* kInclineScene = R"(title = "weakening of one disk on SR"
gravity = [0.0, -9.81]
[[materials]]
name = "L"
density = 2600.0
[[materials]]
name = "sr"
[[materials]]
name = "side"
[[laws]]
a = "L"
b = "L"
friction = 0.3
[[laws]]
a = "L"
b = "sr"
friction = 0.3
rolling_friction = 0.7
[[laws]]
a = "L"
b = "side"
[solver]
dt = 1e-3
duration = 1.5
criterion = "residual"
tolerance = 1e-12
[output]
observables_every = 1
[slope]
cross_section = "incline.geojson"
file = "incline.slope.h5"
d_min = 1.0
d_max = 1.0
[slope.layers]
L = "L"
[slope.walls]
SR = "sr"
left = "side"
right = "side"
[slope.settling]
wall_friction = 1.0
hold_steps = 0
[landslide]
unit_weight = 0.0
weakening_distance = 2.0
weakened_friction = 0.0
)";

/// Every row of observables/landslide/<name>.
std::vector<double> rows(const fs::path& h5, const std::string& name) {
  const Result r = shell(std::string(TALUS_PYTHON) + " -c \"import h5py; f = h5py.File('" +
                         h5.string() + "'); print(' '.join(repr(float(v)) for v in f['" +
                         "observables/landslide/" + name + "/value'][:]))\"");
  EXPECT_EQ(r.status, 0) << r.output;
  std::vector<double> out;
  std::istringstream in(r.output);
  for (double v; in >> v;) out.push_back(v);
  return out;
}

}  // namespace

TEST(LandslideCli, ADiskOnTheRuptureSurfaceIsWeakenedAtTheCriticalDistance) {
  // Rolling held (mu_r 0.7 > tan 30), sliding not (mu_s 0.3 < tan 30): the disk slides at
  // a = g (sin 30 - 0.3 cos 30); beyond D_c = 2 m its friction with SR is 0: a = g sin 30. The
  // switch comes within one step's travel of D_c. (Settling: friction 1 holds it.)
  const fs::path dir = talus_test::scratch("landslide", "incline");
  std::ofstream(dir / "incline.geojson") << kIncline;
  std::ofstream(dir / "incline.toml") << kInclineScene;
  Result r = shell("cd " + dir.string() + " && " + kTalus + " prepare incline.toml");
  ASSERT_EQ(r.status, 0) << r.output;
  ASSERT_EQ(talus::prep::read_slope((dir / "incline.slope.h5").string()).radius.size(), 1u);
  r = shell("cd " + dir.string() + " && " + kTalus + " run incline.toml -o run");
  ASSERT_EQ(r.status, 0) << r.output;
  const fs::path h5 = dir / "run" / "talus.h5";
  const auto v = rows(h5, "v_max"), x = rows(h5, "centre_x"), y = rows(h5, "centre_y"),
             weak = rows(h5, "weakened_disks");
  ASSERT_GT(v.size(), 1000u);
  const double dt = 1e-3, g = 9.81, s = 0.5;
  std::size_t first_weak = 0;
  while (first_weak < weak.size() && weak[first_weak] < 0.5) ++first_weak;
  ASSERT_LT(first_weak, weak.size()) << "never weakened";
  ASSERT_GT(first_weak, 10u);
  // Where it started (the first row is after the first step: back it up by its travel).
  const double x0 = x[0] - 0.5 * v[0] * dt * std::cos(talus::kPi / 6),
               y0 = y[0] + 0.5 * v[0] * dt * std::sin(talus::kPi / 6);
  const auto dist = [&](std::size_t k) { return std::hypot(x[k] - x0, y[k] - y0); };
  // Weakened in the step after the one that took it beyond D_c.
  EXPECT_GT(dist(first_weak - 1), 2.0);
  EXPECT_LE(dist(first_weak - 1) - 2.0, v[first_weak - 1] * dt);
  // Accelerations before and after, from the speed rows away from the switch.
  const std::size_t a = first_weak / 2, b = first_weak - 5, c = first_weak + 5,
                    e = std::min(v.size() - 1, first_weak + 300);
  EXPECT_NEAR((v[b] - v[a]) / ((b - a) * dt), g * (s - 0.3 * std::cos(talus::kPi / 6)), 1e-3 * g);
  EXPECT_NEAR((v[e] - v[c]) / ((e - c) * dt), g * s, 1e-3 * g);
  fs::remove_all(dir);
}

namespace {

/// A slab 4 m thick on a planar SR dipping 15 degrees, resting against the head wall, its toe
/// free (no buttress): a frictional-cohesive block whose limit water level follows from
/// statics.
const char* kSlab =
    R"({"type": "FeatureCollection", "name": "slab", "units": "m", "features": [{"type": "Feature", "properties": {"name": "box", "role": "box"}, "geometry": {"type": "Polygon", "coordinates": [[[0, -10], [80, -10], [80, 30], [0, 30], [0, -10]]]}}, {"type": "Feature", "properties": {"name": "L", "role": "layer"}, "geometry": {"type": "Polygon", "coordinates": [[[0, 15.0], [60, -1.076951545867363], [60, -0.17695154586736306], [30, 11.10262894870665], [0, 19.141104721640332], [0, 15.0]]]}}, {"type": "Feature", "properties": {"name": "SR", "role": "rupture_surface"}, "geometry": {"type": "LineString", "coordinates": [[0, 15], [80, -6.435935394489817]]}}, {"type": "Feature", "properties": {"name": "head", "role": "boundary"}, "geometry": {"type": "LineString", "coordinates": [[0, -10], [0, 30]]}}, {"type": "Feature", "properties": {"name": "end", "role": "boundary"}, "geometry": {"type": "LineString", "coordinates": [[80, -10], [80, 30]]}}]}
)";

const char* kSlabScene = R"(title = "slab on a planar SR"
gravity = [0.0, -9.81]
[[materials]]
name = "L"
density = 2600.0
[[materials]]
name = "sr"
[[materials]]
name = "side"
[[laws]]
a = "L"
b = "L"
friction = 0.3
rolling_friction = 0.1
bond_strength = 1.0e5
[[laws]]
a = "L"
b = "sr"
friction = 0.3
bond_strength = 2.0e4
[[laws]]
a = "L"
b = "side"
[solver]
dt = 2e-3
duration = 50.0
criterion = "residual"
tolerance = 1e-4
[output]
frame_every = 0
[slope]
cross_section = "slab.geojson"
file = "slab.slope.h5"
d_min = 0.5
d_max = 0.8
[slope.layers]
L = "L"
[slope.walls]
SR = "sr"
head = "side"
end = "side"
[slope.settling]
wall_friction = 1.0
wall_rolling_friction = 1.0
hold_steps = 200
[landslide]
water_time = [0.0, 80.0]
water_level = [0.0, 4.0]
unit_weight = 9810.0
)";

}  // namespace

TEST(LandslideCli, SlabOnAPlanarRuptureSurfaceFailsAtTheLimitEquilibriumWaterLevel) {
  // Limit equilibrium (docs/model.md "Landslide"): the slab slides when
  //   mu_SR (W cos(theta) - U(h)) + c_SR L_SR = W sin(theta),
  // U(h) = sum_k A_k(h) gamma_w cos(theta) from the disks' submerged segments, c_SR L_SR =
  // mu_SR sigma_a sum l of the bonds with SR (the preparation's measured line cohesion).
  const fs::path dir = talus_test::scratch("landslide", "slab");
  std::ofstream(dir / "slab.geojson") << kSlab;
  std::ofstream(dir / "slab.toml") << kSlabScene;
  Result r = shell("cd " + dir.string() + " && " + kTalus + " prepare slab.toml");
  ASSERT_EQ(r.status, 0) << r.output;
  ASSERT_NE(r.output.find(": stable"), std::string::npos) << r.output;
  const auto s = talus::prep::read_slope((dir / "slab.slope.h5").string());
  const std::string prep = read_file(dir / "slab.slope.settle.summary.json");
  const double length = talus_test::json_number(prep, "length", "\"name\": \"SR\""),
               c = talus_test::json_number(prep, "cohesion", "\"name\": \"SR\"");
  ASSERT_TRUE(std::isfinite(length) && std::isfinite(c)) << prep;
  const double th = 15.0 * talus::kPi / 180, mu = 0.3;
  const talus::Vec2 n(std::sin(th), std::cos(th)), a(0.0, 15.0);
  double w = 0;
  for (std::size_t k = 0; k < s.radius.size(); ++k)
    w += 2600.0 * talus::kPi * s.radius[k] * s.radius[k] * 9.81;
  const auto resistance = [&](double h) {
    double u = 0;
    for (std::size_t k = 0; k < s.radius.size(); ++k)
      u += talus::geometry::disk_area_below(s.radius[k], h - (s.position[k] - a).dot(n)) * 9810.0 *
           std::cos(th);
    return mu * (w * std::cos(th) - u) + c * length - w * std::sin(th);
  };
  double lo = 0, hi = 4;
  ASSERT_GT(resistance(lo), 0);  // stands dry
  ASSERT_LT(resistance(hi), 0);  // slides submerged
  for (int it = 0; it < 60; ++it) (resistance(0.5 * (lo + hi)) > 0 ? lo : hi) = 0.5 * (lo + hi);
  const double h_le = lo;
  r = shell("cd " + dir.string() + " && " + kTalus + " run slab.toml -o run");
  ASSERT_EQ(r.status, 0) << r.output;
  const std::string sum = read_file(dir / "run" / "talus.summary.json");
  const double h = talus_test::json_number(sum, "failure_water_level");
  ASSERT_TRUE(std::isfinite(h)) << sum;
  std::printf("slab: failure at h_w = %.3f m, limit equilibrium %.3f m (ratio %.3f)\n", h, h_le,
              h / h_le);
  // Measured 2.403-2.405 m against 2.350 m (+2.3 %); converged: 2.420 at dt 1e-3, 2.421 at dt 4e-3
  // with tolerance 1e-6 (+3.0 %). At dt 4e-3 with tolerance 1e-4 the bonds with SR break early
  // and the slab fails at 2.11 m (-10 %): this scene's numerics are checked, not assumed. The
  // frictional estimate without the bonds is 1.1 m.
  EXPECT_NEAR(h / h_le, 1.0, 0.10);
  fs::remove_all(dir);
}

TEST(LandslideCli, ACementedSlabBelowItsLimitHoldsAtTheLandslideScenesTolerance) {
  // The slab of the limit-equilibrium test (limit h_w = 2.35 m) under a water table that rises
  // to 2.2 m over 40 s and stays, 80 s at dt 4e-3, solved with the shipped landslide scenes'
  // tolerance (input/landslide_small.toml): it stays where it is (mean displacement < 1 mm).
  // Solved to 1e-4, the same slab creeps (0.1 mm after 10 s, 4 mm after 38 s), its bonds with
  // SR break one after another and it fails at h_w = 2.15 m, below its limit: a loose solve's
  // residual velocities add up over the static phase's thousands of steps
  // (docs/notes/2026-12-25-landslide-tolerance.md, where the small slope's failure level moves
  // from 5.0 m at 1e-3 to none at 1e-6).
  double tolerance = 0;
  {
    std::ifstream in(std::string(TALUS_SOURCE_DIR) + "/input/landslide_small.toml");
    bool solver = false;
    for (std::string line; std::getline(in, line);) {
      if (!line.empty() && line[0] == '[') solver = line.rfind("[solver]", 0) == 0;
      if (solver && line.rfind("tolerance", 0) == 0)
        tolerance = std::stod(line.substr(line.find('=') + 1));
    }
  }
  ASSERT_GT(tolerance, 0);
  const fs::path dir = talus_test::scratch("landslide", "creep");
  std::ofstream(dir / "slab.geojson") << kSlab;
  std::ofstream(dir / "slab.toml") << kSlabScene;
  Result r = shell("cd " + dir.string() + " && " + kTalus + " prepare slab.toml");
  ASSERT_EQ(r.status, 0) << r.output;
  const auto run = [&](const std::string& out, double tol) {
    std::ostringstream cmd;
    cmd << "cd " << dir.string() << " && " << kTalus << " run slab.toml -o " << out
        << " --set solver.dt=4e-3 --set solver.duration=80.0 --set solver.tolerance=" << tol
        << " --set 'landslide.water_time=[0.0, 40.0]' --set 'landslide.water_level=[0.0, 2.2]'";
    const Result res = shell(cmd.str());
    EXPECT_EQ(res.status, 0) << res.output;
    return read_file(dir / out / "talus.summary.json");
  };
  std::string sum = run("scene", tolerance);
  EXPECT_NE(sum.find("\"failed\": false"), std::string::npos) << "tolerance " << tolerance << sum;
  const auto slip = rows(dir / "scene" / "talus.h5", "mean_slip");
  ASSERT_EQ(slip.size(), 20000u);
  std::printf("slab below its limit, tolerance %g: mean displacement %.3g m after 80 s\n",
              tolerance, slip.back());
  EXPECT_LT(slip.back(), 1e-3);  // measured 1.2e-4 m at 1e-6
  sum = run("loose", 1e-4);
  EXPECT_NE(sum.find("\"failed\": true"), std::string::npos) << sum;
  // Stopped by a signal before its end, the run's summary says it did not complete.
  // (SIGTERM once its output file exists: the run's signal handler is in place by then.)
  r = shell("cd " + dir.string() + " && (" + kTalus +
            " run slab.toml -o signal --set solver.dt=4e-3 --set solver.duration=80.0"
            " --set solver.tolerance=1e-6 & pid=$!; for i in $(seq 600); do"
            " [ -e signal/talus.h5.tmp ] && break; sleep 0.05; done; sleep 1; kill -TERM $pid;"
            " wait $pid; echo \"stopped: $?\")");
  EXPECT_NE(r.output.find("stopped: 1"), std::string::npos) << r.output;
  sum = read_file(dir / "signal" / "talus.summary.json");
  EXPECT_NE(sum.find("\"completed\": false"), std::string::npos) << sum << r.output;
  fs::remove_all(dir);
}

TEST(LandslideCli, TheRunEndsAtTheDepositAfterTheFailure) {
  // The disk of the incline, not weakened (D_c 100 m), slides at g (sin 30 - 0.3 cos 30) down
  // to the end wall, stops there (no restitution) and the run ends rest_steps = 200 steps
  // later, not at solver.duration.
  const fs::path dir = talus_test::scratch("landslide", "deposit");
  std::ofstream(dir / "incline.geojson") << kIncline;
  std::ofstream(dir / "incline.toml") << kInclineScene;
  Result r = shell("cd " + dir.string() + " && " + kTalus + " prepare incline.toml");
  ASSERT_EQ(r.status, 0) << r.output;
  const auto slope = talus::prep::read_slope((dir / "incline.slope.h5").string());
  ASSERT_EQ(slope.radius.size(), 1u);
  r = shell("cd " + dir.string() + " && " + kTalus +
            " run incline.toml --set solver.duration=10.0 --set landslide.weakening_distance=100.0"
            " -o run");
  ASSERT_EQ(r.status, 0) << r.output;
  EXPECT_NE(r.output.find("the mass is at rest at t = "), std::string::npos) << r.output;
  const std::string sum = read_file(dir / "run" / "talus.summary.json");
  const double g = 9.81, th = talus::kPi / 6, a = g * (std::sin(th) - 0.3 * std::cos(th));
  const double travel = (20.0 - slope.radius[0] - slope.position[0].x()) / std::cos(th);
  const double t_hit = std::sqrt(2 * travel / a),
               deposit = talus_test::json_number(sum, "deposit_time");
  EXPECT_NEAR(deposit, t_hit + 0.2, 0.05) << sum;
  EXPECT_LT(rows(dir / "run" / "talus.h5", "v_max").size(), 6000u);  // ended before 10 s
  fs::remove_all(dir);
}

TEST(LandslideCli, AMotionThatStopsBeforeTheMassHasMovedIsNotAFailure) {
  // The slab of the limit-equilibrium test with its end wall 5 cm past the toe: as the water
  // rises the slab slides (its mean speed above the limit for hundreds of steps), hits the
  // wall after a few centimetres and stops. With failure_displacement 0.2 <d> (13 cm) that
  // is not a failure and the run goes on to solver.duration; with 0.02 <d> (1.3 cm) it is,
  // and the run ends at the deposit against the wall.
  const fs::path dir = talus_test::scratch("landslide", "arrest");
  std::string geo = kSlab;
  const std::string end = "[[80, -10], [80, 30]]";
  ASSERT_NE(geo.find(end), std::string::npos);
  geo.replace(geo.find(end), end.size(), "[[60.05, -10], [60.05, 30]]");
  std::ofstream(dir / "slab.geojson") << geo;
  std::ofstream(dir / "slab.toml") << kSlabScene;
  Result r = shell("cd " + dir.string() + " && " + kTalus + " prepare slab.toml");
  ASSERT_EQ(r.status, 0) << r.output;
  const auto summary = [&](const std::string& run) {
    return read_file(dir / run / "talus.summary.json");
  };
  const std::string common =
      " --set solver.duration=36.0 --set 'landslide.water_time=[0.0, 40.0]'"
      " --set 'landslide.water_level=[0.0, 4.0]' --set landslide.failure_displacement=";
  r = shell("cd " + dir.string() + " && " + kTalus + " run slab.toml -o stopped" + common + "0.2");
  ASSERT_EQ(r.status, 0) << r.output;
  EXPECT_NE(r.output.find("not a failure"), std::string::npos) << r.output;
  std::string sum = summary("stopped");
  EXPECT_NE(sum.find("\"failed\": false"), std::string::npos) << sum;
  EXPECT_NE(sum.find("\"completed\": true"), std::string::npos) << sum;  // to its duration
  const auto slip = rows(dir / "stopped" / "talus.h5", "mean_slip");
  ASSERT_EQ(slip.size(), 18000u);  // to solver.duration
  EXPECT_GT(slip.back(), 0.01);    // it did move ...
  EXPECT_LT(slip.back(), 0.13);    // ... less than the limit
  r = shell("cd " + dir.string() + " && " + kTalus + " run slab.toml -o failed" + common + "0.02");
  ASSERT_EQ(r.status, 0) << r.output;
  sum = summary("failed");
  EXPECT_NE(sum.find("\"failed\": true"), std::string::npos) << sum;
  const double h = talus_test::json_number(sum, "failure_water_level"),
               deposit = talus_test::json_number(sum, "deposit_time");
  EXPECT_GT(h, 1.5) << sum;  // the slab's own failure (2.4 m on the open toe), not the start's
  EXPECT_LT(deposit, 35.0) << sum;  // then at rest against the wall: the run ends
  fs::remove_all(dir);
}

TEST(LandslideCli, LinearWeakeningLowersTheFrictionWithSlipAndTheFramesShowIt) {
  // The incline's disk with the linear law: mu_SR falls from 0.3 at D = 0.5 m to 0 at D_c =
  // 2 m in 16 levels (level j: mu = 0.3 (1 - j/16), j the nearest level below 16 until D > D_c).
  // Its speed at every step follows v^2 = 2 g (sin(30) s - cos(30) int_0^s mu ds); the frames
  // hold the slip D and the weakened fraction j/16 of each disk.
  const fs::path dir = talus_test::scratch("landslide", "linear");
  std::ofstream(dir / "incline.geojson") << kIncline;
  std::ofstream(dir / "incline.toml") << kInclineScene;
  Result r = shell("cd " + dir.string() + " && " + kTalus + " prepare incline.toml");
  ASSERT_EQ(r.status, 0) << r.output;
  const auto slope = talus::prep::read_slope((dir / "incline.slope.h5").string());
  ASSERT_EQ(slope.radius.size(), 1u);
  r = shell("cd " + dir.string() + " && " + kTalus +
            " run incline.toml --set landslide.weakening='\"linear\"'"
            " --set landslide.weakening_start=0.5 --set landslide.weakening_levels=16"
            " --set output.frame_every=10 -o run");
  ASSERT_EQ(r.status, 0) << r.output;
  const fs::path h5 = dir / "run" / "talus.h5";
  const double g = 9.81, th = talus::kPi / 6, d1 = 0.5, dc = 2.0;
  const auto level = [&](double s) {
    if (s > dc) return 16;
    if (s <= d1) return 0;
    return std::min(15, static_cast<int>(std::floor((s - d1) / (dc - d1) * 16 + 0.5)));
  };
  // The model's v^2(s): the friction of each step is the level at its start.
  const auto x = rows(h5, "centre_x"), y = rows(h5, "centre_y"), v = rows(h5, "v_max");
  ASSERT_GT(v.size(), 1000u);
  const talus::Vec2 x0 = slope.position[0];
  double work = 0, s_prev = 0, worst = 0;  // int mu ds along the path, largest relative error
  int checked = 0;
  for (std::size_t k = 0; k < x.size(); ++k) {
    const double s = std::hypot(x[k] - x0.x(), y[k] - x0.y());
    work += 0.3 * (1.0 - level(s_prev) / 16.0) * (s - s_prev);
    s_prev = s;
    if (s < 0.2 || s > 3.0) continue;
    const double v2 = 2 * g * (std::sin(th) * s - std::cos(th) * work);
    worst = std::max(worst, std::abs(v[k] * v[k] - v2) / v2);
    ++checked;
  }
  ASSERT_GT(checked, 200);
  EXPECT_LT(worst, 2e-3);
  // Against the continuous linear law at D_c: within the levels' resolution (|dmu| / 16).
  std::size_t k_dc = 0;
  while (k_dc < x.size() && std::hypot(x[k_dc] - x0.x(), y[k_dc] - x0.y()) < dc) ++k_dc;
  ASSERT_LT(k_dc, x.size());
  const double s_dc = std::hypot(x[k_dc] - x0.x(), y[k_dc] - x0.y());
  const double v2_linear =
      2 * g * (std::sin(th) * s_dc - std::cos(th) * (0.3 * d1 + 0.3 * (dc - d1) / 2));
  EXPECT_NEAR(v[k_dc] * v[k_dc] / v2_linear, 1.0,
              0.3 / 16 * std::cos(th) * dc / (std::sin(th) * dc - std::cos(th) * 0.375));
  // The frames: slip, weakened = level / 16 of the slip at the step's start (the frame's slip
  // less one step's travel), never decreasing, 1 beyond D_c.
  const auto slip = frame_series(h5, "slip"), weakened = frame_series(h5, "weakened"),
             submerged = frame_series(h5, "submerged");
  const int frames = static_cast<int>(slip.size());
  ASSERT_GT(frames, 50);
  ASSERT_EQ(weakened.size(), slip.size());
  ASSERT_EQ(submerged.size(), slip.size());
  EXPECT_EQ(slip[0].at(0), 0.0);
  double w_prev = 0;
  int partial = 0;
  for (int f = 0; f < frames; ++f) {
    const double s = slip[f].at(0), w = weakened[f].at(0);
    EXPECT_GE(w, w_prev);
    w_prev = w;
    const double lo = level(std::max(0.0, s - 0.02)) / 16.0, hi = level(s) / 16.0;
    EXPECT_GE(w, lo - 1e-12) << "frame " << f << " slip " << s;
    EXPECT_LE(w, hi + 1e-12) << "frame " << f << " slip " << s;
    partial += w > 0 && w < 1 ? 1 : 0;
    EXPECT_LT(submerged[f].at(0), 1e-12);  // the table at SR: the disk above it
  }
  EXPECT_GT(partial, 3);
  EXPECT_EQ(w_prev, 1.0);
  fs::remove_all(dir);
}

namespace {

/// A block of cemented disks 12 m long and 1.5 m thick on a rupture surface dipping 10
/// degrees (mu 0.4: it stands), far from the box's ends.
const char* kBlock =
    R"({"type": "FeatureCollection", "name": "block", "units": "m", "features": [
 {"type": "Feature", "properties": {"name": "box", "role": "box"},
  "geometry": {"type": "Polygon", "coordinates": [[[0, -5], [60, -5], [60, 20], [0, 20], [0, -5]]]}},
 {"type": "Feature", "properties": {"name": "L", "role": "layer"},
  "geometry": {"type": "Polygon", "coordinates": [[[10.0, 8.236730192915351], [22.0, 6.120806424413771],
     [22.0, 7.643946342242389], [10.0, 9.759870110743968], [10.0, 8.236730192915351]]]}},
 {"type": "Feature", "properties": {"name": "SR", "role": "rupture_surface"},
  "geometry": {"type": "LineString", "coordinates": [[0, 10], [60, -0.5796188425078981]]}},
 {"type": "Feature", "properties": {"name": "head", "role": "boundary"},
  "geometry": {"type": "LineString", "coordinates": [[0, -5], [0, 20]]}},
 {"type": "Feature", "properties": {"name": "end", "role": "boundary"},
  "geometry": {"type": "LineString", "coordinates": [[60, -5], [60, 20]]}}]})";

/// The base accelerates by -4 m/s^2 along x for 0.5 s (the inertial force pushes the block
/// downhill), a rectangular pulse (ramps of 0.1 ms).
const char* kBlockScene = R"(title = "Newmark's sliding block"
gravity = [0.0, -9.81]
[[materials]]
name = "L"
density = 2600.0
[[materials]]
name = "sr"
[[materials]]
name = "side"
[[laws]]
a = "L"
b = "L"
friction = 1.0
rolling_friction = 1.0
bond_strength = 1.0e8
[[laws]]
a = "L"
b = "sr"
friction = 0.4
[[laws]]
a = "L"
b = "side"
[solver]
dt = 1e-3
duration = 4.0
criterion = "residual"
tolerance = 1e-6
[output]
observables_every = 1
frame_every = 0
[slope]
cross_section = "block.geojson"
file = "block.slope.h5"
d_min = 0.4
d_max = 0.6
[slope.layers]
L = "L"
[slope.walls]
SR = "sr"
head = "side"
end = "side"
[slope.settling]
wall_friction = 1.0
wall_rolling_friction = 1.0
hold_steps = 200
[landslide]
unit_weight = 0.0
weakening_distance = 100.0
[landslide.earthquake]
time = [0.0, 0.2, 0.2001, 0.7, 0.7001, 10.0]
acceleration_x = [0.0, 0.0, -4.0, -4.0, 0.0, 0.0]
acceleration_y = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
)";

}  // namespace

TEST(LandslideCli, ABlockUnderAnAccelerationPulseSlidesNewmarksDisplacement) {
  // Newmark (1965): a rigid block on a plane dipping beta with friction mu, under a base
  // acceleration a_b(t), slides downhill while g sin(beta) - a_bx cos(beta) exceeds
  // mu (g cos(beta) + a_bx sin(beta)) (in the box's frame the block feels g - a_b), and slows
  // at the same law until it sticks. Its permanent displacement from that ODE, integrated
  // finely with the same record, against the run's block of cemented disks: within 5 %.
  const fs::path dir = talus_test::scratch("landslide", "newmark");
  std::ofstream(dir / "block.geojson") << kBlock;
  std::ofstream(dir / "block.toml") << kBlockScene;
  Result r = shell("cd " + dir.string() + " && " + kTalus + " prepare block.toml");
  ASSERT_EQ(r.status, 0) << r.output;
  ASSERT_NE(r.output.find(": stable"), std::string::npos) << r.output;
  r = shell("cd " + dir.string() + " && " + kTalus + " run block.toml -o run");
  ASSERT_EQ(r.status, 0) << r.output;
  const fs::path h5 = dir / "run" / "talus.h5";
  const auto cx = rows(h5, "centre_x"), cy = rows(h5, "centre_y"), ax = rows(h5, "base_ax");
  ASSERT_GT(cx.size(), 1000u);
  const auto slope = talus::prep::read_slope((dir / "block.slope.h5").string());
  double m = 0;
  talus::Vec2 c0 = talus::Vec2::Zero();
  for (std::size_t k = 0; k < slope.radius.size(); ++k) {
    const double mk = slope.radius[k] * slope.radius[k];
    m += mk;
    c0 += mk * slope.position[k];
  }
  c0 /= m;
  const double beta = 10.0 * talus::kPi / 180, mu = 0.4, g = 9.81;
  const talus::Vec2 down(std::cos(beta), -std::sin(beta));
  const double moved = (talus::Vec2(cx.back(), cy.back()) - c0).dot(down);
  // The record as the run sees it (observables base_ax) and as the ODE integrates it.
  EXPECT_NEAR(ax[100], 0.0, 1e-12);
  EXPECT_NEAR(ax[400], -4.0, 1e-12);
  const auto a_b = [](double t) {
    if (t < 0.2 || t > 0.7001) return 0.0;
    if (t < 0.2001) return -4.0 * (t - 0.2) / 1e-4;
    if (t <= 0.7) return -4.0;
    return -4.0 * (0.7001 - t) / 1e-4;
  };
  double v = 0, s = 0;
  const double h = 1e-6;
  for (double t = 0; t < 4.0; t += h) {
    const double drive = g * std::sin(beta) - a_b(t) * std::cos(beta),
                 press = g * std::cos(beta) + a_b(t) * std::sin(beta);
    if (v > 0 || drive > mu * press) {
      v = std::max(0.0, v + h * (drive - mu * press));
      s += h * v;
    }
  }
  std::printf("Newmark block: %zu disks, moved %.4f m, Newmark %.4f m (ratio %.4f)\n",
              slope.radius.size(), moved, s, moved / s);
  ASSERT_GT(s, 0.3);
  EXPECT_NEAR(moved / s, 1.0, 0.05);
  fs::remove_all(dir);
}

TEST(LandslideCli, EarthquakeErosionAndWeakeningProblemsAreInputErrors) {
  // Each a clear message at its key (exit 2) from `talus check`, before anything runs.
  const fs::path dir = talus_test::scratch("landslide", "problems");
  std::ofstream(dir / "incline.geojson") << kIncline;
  std::ofstream(dir / "bad_row.csv") << "t, ax, ay\n0, 0, 0\n0.5, 1.0\n1.0, x, 0\n";
  std::ofstream(dir / "backwards.csv") << "# a record\n0 0 0\n1 0 0\n0.5 0 0\n";
  struct Case {
    const char* extra;
    const char* expected;
  };
  const Case cases[] = {
      {"[landslide.earthquake]\nfile = \"missing.csv\"\n", "missing.csv: cannot open the file"},
      {"[landslide.earthquake]\nfile = \"bad_row.csv\"\n", "bad_row.csv:3: has 2 numbers"},
      {"[landslide.earthquake]\nfile = \"bad_row.csv\"\n", "bad_row.csv:4: 'x' is not a finite"},
      {"[landslide.earthquake]\nfile = \"backwards.csv\"\n", "must increase strictly (sample 3"},
      {"[landslide.earthquake]\nfile = \"bad_row.csv\"\ntime = [0.0, 1.0]\n", "either as file"},
      {"[landslide.earthquake]\ntime = [0.0, 1.0]\nacceleration_x = [0.0]\nacceleration_y = "
       "[0.0, 0.0]\n",
       "has 2 times for 1 and 2 accelerations"},
      {"[landslide.earthquake]\ntime = [0.0, 1.0]\nacceleration_x = [0.0, 1.0]\n",
       "acceleration_y"},
      {"[landslide.erosion]\ntime = [0.0, 1.0]\nx_min = [0.0]\nx_max = [1.0, 1.0]\ny_min = "
       "[0.0, 0.0]\ny_max = [1.0, 1.0]\n",
       "landslide.erosion.x_min: has 1 values for 2 times"},
      {"[landslide.erosion]\ntime = [0.0]\nx_min = [2.0]\nx_max = [1.0]\ny_min = [0.0]\ny_max = "
       "[1.0]\n",
       "the window of row 1 is empty"},
      {"[landslide.erosion]\ntime = [0.0]\nx_min = [0.0]\nx_max = [1.0]\ny_min = [0.0]\n", "y_max"},
  };
  for (const Case& c : cases) {
    std::ofstream(dir / "bad.toml") << kInclineScene << c.extra;
    const Result r = shell("cd " + dir.string() + " && " + kTalus + " check bad.toml");
    EXPECT_EQ(r.status, 2) << c.extra << r.output;
    EXPECT_NE(r.output.find(c.expected), std::string::npos) << c.extra << r.output;
  }
  // The linear law's keys, only with it; D_1 below D_c.
  std::ofstream(dir / "incline.toml") << kInclineScene;
  Result r = shell("cd " + dir.string() + " && " + kTalus +
                   " check incline.toml --set landslide.weakening_start=1.0");
  EXPECT_EQ(r.status, 2) << r.output;
  EXPECT_NE(r.output.find("only with weakening = \"linear\""), std::string::npos) << r.output;
  r = shell("cd " + dir.string() + " && " + kTalus +
            " check incline.toml --set landslide.weakening='\"linear\"'"
            " --set landslide.weakening_start=3.0");
  EXPECT_EQ(r.status, 2) << r.output;
  EXPECT_NE(r.output.find("must be below weakening_distance"), std::string::npos) << r.output;
  r = shell("cd " + dir.string() + " && " + kTalus +
            " check incline.toml --set landslide.weakening='\"linear\"'"
            " --set landslide.weakening_levels=1");
  EXPECT_EQ(r.status, 2) << r.output;
  EXPECT_NE(r.output.find("weakening_levels"), std::string::npos) << r.output;
  fs::remove_all(dir);
}

TEST(LandslideCli, ErosionRemovesTheDisksEnteringItsWindowAtOneAndTwoRanksAndRestarts) {
  // The column's right part is eroded: from t = 0.02 s the window x in [x_min(t), 8] removes
  // every disk whose centre is in it, x_min moving from 5 m to 3 m by t = 0.3 s.
  // Checked: the removed disks keep their rows in the frames (eroded = 1, their centres in the
  // window), the observables' count and mass are theirs, the first removal is the same at 1
  // and 2 ranks, and a 2-rank run killed after a removal and restarted is bit-identical.
  const fs::path dir = talus_test::scratch("landslide", "erosion");
  std::ofstream(dir / "column.geojson") << kColumn;
  std::ofstream(dir / "column.toml")
      << kScene << "[landslide.erosion]\ntime = [0.02, 0.3]\nx_min = [5.0, 3.0]\n"
      << "x_max = [8.0, 8.0]\ny_min = [-1.0, -1.0]\ny_max = [20.0, 20.0]\n";
  Result r = shell("cd " + dir.string() + " && " + kTalus + " prepare column.toml");
  ASSERT_EQ(r.status, 0) << r.output;
  const auto slope = talus::prep::read_slope((dir / "column.slope.h5").string());
  const std::string run =
      " run column.toml --set solver.tolerance=1e-6 --set "
      "solver.duration=0.4 --set landslide.water_level=[0.0] "
      "--set output.frame_every=100 --set output.observables_every=1";
  r = shell("cd " + dir.string() + " && " + kTalus + run + " -o one");
  ASSERT_EQ(r.status, 0) << r.output;
  const fs::path one = dir / "one" / "talus.h5";
  const auto eroded = frame_series(one, "eroded"), slip = frame_series(one, "slip");
  const auto pos_x = [&](const fs::path& h5) {
    const Result p =
        shell(std::string(TALUS_PYTHON) + " -c \"import h5py; f = h5py.File('" + h5.string() +
              "'); print(' '.join(repr(float(v)) for v in "
              "f['particles/disks/position/value'][-1, :, 0]))\"");
    std::vector<double> out;
    std::istringstream in(p.output);
    for (double v; in >> v;) out.push_back(v);
    return out;
  };
  const auto x_last = pos_x(one);
  ASSERT_EQ(eroded.back().size(), slope.radius.size());
  ASSERT_EQ(x_last.size(), slope.radius.size());
  int n_eroded = 0, first = 0;
  double mass = 0;
  for (std::size_t k = 0; k < slope.radius.size(); ++k) {
    if (eroded.back()[k] != 1.0) {
      EXPECT_EQ(eroded.back()[k], 0.0);
      continue;
    }
    ++n_eroded;
    mass += 2600.0 * talus::kPi * slope.radius[k] * slope.radius[k];
    EXPECT_GE(x_last[k], 3.0) << "disk " << k << " removed outside the window";
    first += slope.position[k].x() >= 5.0 ? 1 : 0;
  }
  const auto count = rows(one, "eroded_disks"), step_count = rows(one, "eroded_step_disks"),
             removed_mass = rows(one, "eroded_mass");
  ASSERT_FALSE(count.empty());
  EXPECT_EQ(count.back(), n_eroded);
  EXPECT_NEAR(removed_mass.back(), mass, 1e-9 * mass);
  EXPECT_GT(n_eroded, first) << "the moving window removes more";
  // The first removal (step 20, t = 0.02 s): the disks at rest with centres at x >= 5.
  ASSERT_GT(step_count.size(), 25u);
  EXPECT_EQ(step_count[19], 0.0);
  EXPECT_EQ(step_count[20], first);
  // 2 ranks: the same first removal; the same rows in the frames.
  r = shell("cd " + dir.string() + " && " + talus_test::kMpi + "-n 2 " + kTalus + run + " -o two");
  ASSERT_EQ(r.status, 0) << r.output;
  const fs::path two = dir / "two" / "talus.h5";
  EXPECT_EQ(rows(two, "eroded_step_disks")[20], first);
  EXPECT_EQ(frame_series(two, "eroded").back().size(), slope.radius.size());
  // Killed at step 250 after a checkpoint at 200, restarted: the same file as without a kill.
  r = shell("cd " + dir.string() + " && TALUS_TEST_FAIL_RANK=1 TALUS_TEST_FAIL_STEP=250 " +
            talus_test::kMpi + "-n 2 " + kTalus + run + " -o part --checkpoint-steps 100");
  EXPECT_NE(r.status, 0) << r.output;
  r = shell("cd " + dir.string() + " && " + talus_test::kMpi + "-n 2 " + kTalus + run +
            " -o part --restart");
  ASSERT_EQ(r.status, 0) << r.output;
  EXPECT_NE(r.output.find("resumed from the checkpoint of step 200"), std::string::npos)
      << r.output;
  r = shell(std::string(TALUS_PYTHON) + " " + TALUS_SOURCE_DIR + "/tools/compare_runs.py " +
            two.string() + " " + (dir / "part" / "talus.h5").string());
  EXPECT_EQ(r.status, 0) << r.output;
  // A window over the whole column: the run ends when no disk is left, every row eroded.
  r = shell("cd " + dir.string() + " && " + kTalus + run +
            " --set 'landslide.erosion.x_min=[-1.0, -1.0]' -o all");
  ASSERT_EQ(r.status, 0) << r.output;
  EXPECT_NE(r.output.find("no disk is left at t = 0.021 s (the erosion removed all " +
                          std::to_string(slope.radius.size()) + ")"),
            std::string::npos)
      << r.output;
  const auto all = frame_series(dir / "all" / "talus.h5", "eroded");
  ASSERT_FALSE(all.empty());
  EXPECT_EQ(all.back().size(), slope.radius.size());
  for (double e : all.back()) EXPECT_EQ(e, 1.0);
  fs::remove_all(dir);
}
