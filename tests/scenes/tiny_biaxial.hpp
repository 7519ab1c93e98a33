// The tiny biaxial scene of the end-to-end tests: 80 cemented disks (μ_s 0.4, bonds 1 MN/m),
// about 1 700 relaxation steps, confinement to step 1 000 and shear to eps1 = axial_strain
// (about 2 400 test steps at 0.03). Its sample goes to <dir>/prepared/tiny.sample.h5.
#pragma once

#include <filesystem>
#include <fstream>

namespace talus_test {

inline std::filesystem::path write_tiny_biaxial(const std::filesystem::path& dir,
                                                double axial_strain) {
  namespace fs = std::filesystem;
  const fs::path scene = dir / "tiny.toml";
  std::ofstream(scene) << R"(# talus prepare tiny.toml && talus run tiny.toml
[[materials]]
name = "grain"
[[materials]]
name = "wall"
[[laws]]
a = "grain"
b = "grain"
friction = 0.4
bond_strength = 1e6
[[laws]]
a = "grain"
b = "wall"
[sample]
file = ")" << (dir / "prepared" / "tiny.sample.h5").string()
                       << R"("
material = "grain"
wall_material = "wall"
count = 80
d_min = 1.0
d_max = 2.0
width = 10.0
seed = 5
[sample.relaxation]
dt = 1e-3
[biaxial]
pressure = 1e6
v_max = 2.0
ramp_time = 0.1
axial_strain = )" << axial_strain
                       << R"(
average_steps = 50
confine_max_steps = 1000
[solver]
dt = 2e-4
tolerance = 1e-3
[output]
file = "tiny.h5"
frame_every = 200
observables_every = 5
progress_seconds = 1
)";
  return scene;
}

}  // namespace talus_test
