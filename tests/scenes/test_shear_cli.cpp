// talus prepare and talus run on a simple shear scene, end to end: the periodic prepared
// sample, the run's outputs and summary, and the on-the-fly contact analysis summed over the
// ranks: after the first step, the 1- and 2-rank runs give the same mu*, partial frictions,
// fabric anisotropy and coordination (frictionless contacts, solved to 1e-6: the one-step
// solutions agree to about that tolerance; compared to 1e-3, while a missing reduction over the
// ranks would be off by tens of per cent).
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include "shell.hpp"

namespace fs = std::filesystem;

namespace {

using talus_test::Result;
using talus_test::shell;

const std::string kMpi =
    "OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 "
    "OMPI_MCA_rmaps_base_oversubscribe=1 timeout 300 mpiexec ";
const std::string kTalus = TALUS_BINARY;

fs::path write_scene(const fs::path& dir) {
  const fs::path scene = dir / "tiny_shear.toml";
  std::ofstream(scene) << R"(# talus prepare tiny_shear.toml && talus run tiny_shear.toml
[[materials]]
name = "grain"
[[materials]]
name = "wall"
[[laws]]
a = "grain"
b = "grain"
[[laws]]
a = "grain"
b = "wall"
[sample]
file = ")" << (dir / "tiny_shear.sample.h5").string()
                       << R"("
material = "grain"
wall_material = "wall"
count = 80
d_min = 0.6
d_max = 2.4
width = 10.0
periodic = true
[sample.relaxation]
dt = 1e-3
[shear]
pressure = 1e6
velocity = 2.5
ramp_time = 0.0
gamma = 0.05
analysis_every = 1
[solver]
dt = 5e-4
criterion = "residual"
tolerance = 1e-6
max_sweeps = 200000
[output]
file = "tiny_shear.h5"
frame_every = 0
observables_every = 1
)";
  return scene;
}

}  // namespace

TEST(ShearCli, OnTheFlyAnalysisIsTheSameAtOneAndTwoRanks) {
  const fs::path dir = talus_test::scratch("scli", "ranks");
  const fs::path scene = write_scene(dir);
  Result r = shell(kTalus + " prepare " + scene.string());
  ASSERT_EQ(r.status, 0) << r.output;
  EXPECT_NE(r.output.find("periodic (no membranes)"), std::string::npos) << r.output;
  for (int ranks : {1, 2}) {
    std::ostringstream cmd, out;
    out << "r" << ranks;
    cmd << kMpi << "-n " << ranks << " " << kTalus << " run " << scene.string()
        << " --set solver.steps=1 -o " << (dir / out.str()).string();
    r = shell(cmd.str());
    ASSERT_EQ(r.status, 0) << r.output;
  }
  EXPECT_TRUE(fs::exists(dir / "r1" / "tiny_shear.summary.json"));
  EXPECT_TRUE(fs::exists(dir / "r2" / "tiny_shear.summary.json"));
  // Compare the analysis columns of the first step.
  std::ostringstream py;
  py << TALUS_PYTHON << " -c \"import h5py, sys\n"
     << "names = ['mu_star', 'mu_star_s_nr', 'mu_star_ns_r', 'mu_star_s_r', 'mu_star_ns_nr',"
     << " 'fabric_anisotropy', 'coordination', 'mu_wall', 'packing_fraction']\n"
     << "a = h5py.File('" << (dir / "r1" / "tiny_shear.h5").string() << "')['observables/shear']\n"
     << "b = h5py.File('" << (dir / "r2" / "tiny_shear.h5").string() << "')['observables/shear']\n"
     << "bad = 0\n"
     << "for n in names:\n"
     << "    x, y = a[n]['value'][0], b[n]['value'][0]\n"
     << "    print(n, x, y)\n"
     << "    bad += abs(x - y) > 1e-3 * max(1.0, abs(x))\n"
     << "print('mismatches', bad)\n"
     << "sys.exit(1 if bad else 0)\"";
  r = shell(py.str());
  EXPECT_EQ(r.status, 0) << r.output;
  EXPECT_NE(r.output.find("mismatches 0"), std::string::npos) << r.output;
  fs::remove_all(dir);
}
