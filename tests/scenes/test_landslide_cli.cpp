// talus run of a [landslide] on a prepared slope, end to end: the buoyancy of the water table
// against exact statics on a column of disks on a flat rupture surface (frictionless side walls:
// the floor carries everything), fully and partly submerged.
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
  std::string prep;
  {
    std::ifstream in(dir / "slab.slope.settle.summary.json");
    std::stringstream ss;
    ss << in.rdbuf();
    prep = ss.str();
  }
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
  std::string sum;
  {
    std::ifstream in(dir / "run" / "talus.summary.json");
    std::stringstream ss;
    ss << in.rdbuf();
    sum = ss.str();
  }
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
  std::string sum;
  {
    std::ifstream in(dir / "run" / "talus.summary.json");
    std::stringstream ss;
    ss << in.rdbuf();
    sum = ss.str();
  }
  const double g = 9.81, th = talus::kPi / 6, a = g * (std::sin(th) - 0.3 * std::cos(th));
  const double travel = (20.0 - slope.radius[0] - slope.position[0].x()) / std::cos(th);
  const double t_hit = std::sqrt(2 * travel / a),
               deposit = talus_test::json_number(sum, "deposit_time");
  EXPECT_NEAR(deposit, t_hit + 0.2, 0.05) << sum;
  EXPECT_LT(rows(dir / "run" / "talus.h5", "v_max").size(), 6000u);  // ended before 10 s
  fs::remove_all(dir);
}
