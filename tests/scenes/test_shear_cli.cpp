// talus prepare and talus run on a simple shear scene, end to end: the periodic prepared
// sample, the run's outputs and summary, and the on-the-fly contact analysis summed over the
// ranks: after the first step, the 1- and 2-rank runs give the same mu*, partial frictions,
// fabric anisotropy and coordination (frictionless contacts, solved to 1e-6: the one-step
// solutions agree to about that tolerance; compared to 1e-3, while a missing reduction over the
// ranks would be off by tens of per cent). And the on-the-fly and the offline (`talus analyse`)
// analyses agree on the same snapshots.
#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include "shell.hpp"

namespace fs = std::filesystem;

namespace {

using talus_test::Result;
using talus_test::shell;

using talus_test::kMpi;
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

/// Compares the on-the-fly analysis of a run (observables/shear) with `talus analyse`'s file;
/// prints "mismatches 0" and exits 0 when they agree (see the test below).
const char* kCompare = R"PY(import sys
import h5py, numpy as np
run, ana = h5py.File(sys.argv[1], "r"), h5py.File(sys.argv[2], "r")
obs = run["observables/shear"]
steps = list(obs["mu_star"]["step"][...])
mu_fly, vol_fly = obs["mu_star"]["value"][...], obs["volume"]["value"][...]
r = run["particles/disks/radius"][...]
bad, frames, old_gap = 0, 0, 0.0
for name in sorted(ana["frames"]):
    g = ana["frames/" + name]
    step = int(g.attrs["step"])
    row = steps.index(step)
    mu_off = -float(g["stress"].attrs["mu_star"])  # the top wall moves along +x
    vol_off = float(g.attrs["volume"])
    frames += 1
    print(name, step, mu_off, mu_fly[row], vol_off, vol_fly[row])
    bad += abs(mu_off - mu_fly[row]) > 1e-9 * abs(mu_fly[row]) + 1e-15
    bad += abs(vol_off - vol_fly[row]) > 1e-12 * vol_fly[row]
    # The former on-the-fly lever on the walls: (r_i + gap) n.
    c = run["contacts/frames/" + name]
    bi, bj, n, gap, f = (c[k][...] for k in ("body_i", "body_j", "normal", "gap", "force"))
    S = np.zeros((2, 2))
    for k in range(len(bi)):
        wall = bj[k] < 0
        l = ((r[bi[k]] + gap[k]) if wall else (r[bi[k]] + r[bj[k]] + gap[k])) * n[k]
        S += np.outer(f[k], l)
    mu_old = -(S[0, 1] + S[1, 0]) / (S[0, 0] + S[1, 1])
    old_gap = max(old_gap, abs(mu_old - mu_fly[row]) / (abs(mu_fly[row]) + 1e-15))
print("frames", frames, "mismatches", bad, "former wall lever off by (relative)", old_gap)
sys.exit(1 if bad or frames < 4 or old_gap < 1e-7 else 0)
PY)PY";

TEST(ShearCli, OnTheFlyAndOfflineAnalysesAgreeOnTheSameSnapshots) {
  // The shear protocol's on-the-fly analysis and `talus analyse` build their contact samples
  // with the same function (analysis::make_contact_sample): on every contact snapshot, the
  // offline mu* and volume are the on-the-fly ones of the same step (mu* with the sign of the
  // shear) to round-off. The check also recomputes mu* with the former on-the-fly wall lever
  // (|l| = r_i + gap instead of r_i + gap/2) and requires that it differs: the run's wall
  // contacts have gaps large enough for the test to see a wrong lever (here about 1e-6 of mu*,
  // 1000 times the tolerance).
  const fs::path dir = talus_test::scratch("scli", "offline");
  const fs::path scene = write_scene(dir);
  std::ofstream(dir / "compare.py") << kCompare;
  Result r = shell(kTalus + " prepare " + scene.string());
  ASSERT_EQ(r.status, 0) << r.output;
  for (int ranks : {1, 2}) {
    std::ostringstream cmd, out;
    out << "r" << ranks;
    const fs::path run = dir / out.str() / "tiny_shear.h5";
    cmd << kMpi << "-n " << ranks << " " << kTalus << " run " << scene.string()
        << " --set solver.steps=40 --set output.frame_every=10 -o " << (dir / out.str()).string();
    r = shell(cmd.str());
    ASSERT_EQ(r.status, 0) << r.output;
    r = shell(kTalus + " analyse " + run.string() + " --frames all");
    ASSERT_EQ(r.status, 0) << r.output;
    r = shell(std::string(TALUS_PYTHON) + " " + (dir / "compare.py").string() + " " + run.string() +
              " " + (dir / out.str() / "tiny_shear.analysis.h5").string());
    EXPECT_EQ(r.status, 0) << r.output;
    EXPECT_NE(r.output.find("mismatches 0"), std::string::npos) << r.output;
    std::printf("%d rank(s): %s", ranks, r.output.c_str());
  }
  fs::remove_all(dir);
}
