// talus run of a [landslide] on a prepared slope, end to end: the buoyancy of the water table
// against exact statics on a column of disks on a flat rupture surface (frictionless side walls:
// the floor carries everything), fully and partly submerged.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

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
