// talus run of a [landslide] on a prepared slope, end to end: the buoyancy of the water table
// against exact statics on a column of disks on a flat rupture surface (frictionless side walls:
// the floor carries everything), fully and partly submerged.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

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
