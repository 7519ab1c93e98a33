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

/// Checks the force window of run B's snapshots against run A's per-step snapshots (the same
/// trajectory: the snapshots do not change the dynamics): at each windowed snapshot of step s,
/// force_mean and moment_mean are the means of A's impulses over steps s-K+1..s, in the frame
/// of step s. Prints "mismatches 0 windows W" and exits 0 when they agree.
const char* kWindowCheck = R"PY(import sys
import h5py, numpy as np
a, b, K = h5py.File(sys.argv[1], "r"), h5py.File(sys.argv[2], "r"), int(sys.argv[3])
dt = float(a["parameters"].attrs["dt"])
per_step = {int(g.attrs["step"]): g for g in a["contacts/frames"].values()}
bad = windows = 0
for g in b["contacts/frames"].values():
    s = int(g.attrs["step"])
    if "force_mean" not in g:
        continue
    windows += 1
    bad += int(g.attrs["window_steps"]) != K
    bad += abs(float(g.attrs["window_seconds"]) - K * dt) > 1e-12
    keys = list(zip(g["body_i"][...], g["body_j"][...]))
    acc = {k: np.zeros(3) for k in keys}
    for step in range(s - K + 1, s + 1):
        h = per_step[step]
        for k, imp in zip(zip(h["body_i"][...], h["body_j"][...]), h["impulse"][...]):
            if k in acc:
                acc[k] += imp
    n = g["normal"][...]
    t = np.stack([n[:, 1], -n[:, 0]], axis=1)
    S = np.array([acc[k] for k in keys]) / (K * dt)
    f = S[:, :1] * n + S[:, 1:2] * t
    scale = np.abs(f).max() + 1e-300
    err = max(np.abs(f - g["force_mean"][...]).max() / scale,
              np.abs(S[:, 2] - g["moment_mean"][...]).max() / (np.abs(S[:, 2]).max() + 1e-300))
    print(s, len(keys), err)
    bad += err > 1e-12
print("mismatches", bad, "windows", windows)
sys.exit(1 if bad or windows < 3 else 0)
PY)PY";

/// With force windows, the on-the-fly analysis of a windowed snapshot's step is the snapshot's
/// own: mu* equal to the offline one (`talus analyse` of the window's forces) to round-off, and
/// the coordination observable the snapshot's count of interior contacts with a positive mean
/// normal force (2 n / N), held until the next snapshot and NaN before the first one. Prints
/// "windowed frames W mismatches 0".
const char* kWindowedOnTheFly = R"PY(import sys
import h5py, numpy as np
run, ana = h5py.File(sys.argv[1], "r"), h5py.File(sys.argv[2], "r")
obs = run["observables/shear"]
steps = list(obs["mu_star"]["step"][...])
mu_fly, z_fly = obs["mu_star"]["value"][...], obs["coordination"]["value"][...]
n_disks = run["particles/disks/radius"].shape[-1]
bad = frames = 0
first = None
for name in sorted(ana["frames"]):
    g, c = ana["frames/" + name], run["contacts/frames/" + name]
    if "force_mean" not in c:
        continue
    step = int(g.attrs["step"])
    row = steps.index(step)
    first = row if first is None else min(first, row)
    frames += 1
    mu_off = -float(g["stress"].attrs["mu_star"])
    fn = np.einsum("ij,ij->i", c["force_mean"][...], c["normal"][...])
    z = 2.0 * np.sum((fn > 0) & (c["body_j"][...] >= 0)) / n_disks
    print(name, step, mu_off, mu_fly[row], z, z_fly[row])
    bad += abs(mu_off - mu_fly[row]) > 1e-9 * abs(mu_fly[row]) + 1e-15
    bad += z != z_fly[row]
    # held until the next snapshot
    nxt = row + 1
    while nxt < len(steps) and nxt < len(z_fly) and steps[nxt] % 10 != 0:
        bad += z_fly[nxt] != z_fly[row]
        nxt += 1
if first is None or not np.isnan(z_fly[:first]).all():
    bad += 1
    print("before the first windowed snapshot:", steps[:first], z_fly[:first])
print("windowed frames", frames, "mismatches", bad)
sys.exit(1 if bad or frames < 3 else 0)
PY)PY";

TEST(ShearCli, ForceWindowAveragesTheStepsBeforeEachSnapshotAndSurvivesARestart) {
  // Snapshots every 10 steps, each with its contacts' mean force over the last 4 steps
  // (output.contacts_average = 2 ms at dt = 0.5 ms). Checked: exactly the mean of the
  // per-step impulses of those steps (a second run with a snapshot at every step); the same
  // at 2 ranks on the first snapshot (solves to 1e-6: 1e-3 of the largest force); a run that
  // fails after a checkpoint taken inside a window (step 28, window 27..30) and restarts
  // writes the same file bit for bit; `talus analyse` reads the window; a window longer than
  // the steps between two snapshots is refused before anything is written.
  const fs::path dir = talus_test::scratch("scli", "window");
  const fs::path scene = write_scene(dir);
  std::ofstream(dir / "window.py") << kWindowCheck;
  Result r = shell(kTalus + " prepare " + scene.string());
  ASSERT_EQ(r.status, 0) << r.output;
  const std::string base = kTalus + " run " + scene.string() + " --set solver.steps=40 ";
  const std::string win =
      "--set output.contacts_every=10 --set output.contacts_average=2e-3 "
      "--set output.frame_every=10 ";
  r = shell(base + "--set output.contacts_every=1 -o " + (dir / "steps").string());
  ASSERT_EQ(r.status, 0) << r.output;
  r = shell(base + win + "-o " + (dir / "win").string());
  ASSERT_EQ(r.status, 0) << r.output;
  r = shell(std::string(TALUS_PYTHON) + " " + (dir / "window.py").string() + " " +
            (dir / "steps" / "tiny_shear.h5").string() + " " +
            (dir / "win" / "tiny_shear.h5").string() + " 4");
  EXPECT_EQ(r.status, 0) << r.output;
  EXPECT_NE(r.output.find("mismatches 0 windows 4"), std::string::npos) << r.output;

  // Two ranks: the first window's mean forces agree with one rank's.
  r = shell(kMpi + "-n 2 " + base + win + "-o " + (dir / "win2").string());
  ASSERT_EQ(r.status, 0) << r.output;
  std::ostringstream py;
  py << TALUS_PYTHON << " -c \"import h5py, numpy as np, sys\n"
     << "a = h5py.File('" << (dir / "win" / "tiny_shear.h5").string()
     << "')['contacts/frames/000000']\n"
     << "b = h5py.File('" << (dir / "win2" / "tiny_shear.h5").string()
     << "')['contacts/frames/000000']\n"
     << "same = (a['body_i'][...] == b['body_i'][...]).all() and "
        "(a['body_j'][...] == b['body_j'][...]).all()\n"
     << "fa, fb = a['force_mean'][...], b['force_mean'][...]\n"
     << "d = np.abs(fa - fb).max() / np.abs(fa).max()\n"
     << "print('same contacts', same, 'difference', d, int(b.attrs['window_steps']))\n"
     << "sys.exit(0 if same and d < 1e-3 and int(b.attrs['window_steps']) == 4 else 1)\"";
  r = shell(py.str());
  EXPECT_EQ(r.status, 0) << r.output;

  // A checkpoint inside a window, a failure, a restart: the same file as the run above.
  const std::string part = "-o " + (dir / "part").string();
  r = shell("TALUS_TEST_FAIL_RANK=0 TALUS_TEST_FAIL_STEP=29 " + base + win + part +
            " --checkpoint-steps 7");
  EXPECT_NE(r.status, 0) << r.output;
  r = shell(base + win + part + " --restart");
  ASSERT_EQ(r.status, 0) << r.output;
  EXPECT_NE(r.output.find("resumed from the checkpoint of step 28"), std::string::npos) << r.output;
  r = shell(std::string(TALUS_PYTHON) + " " + TALUS_SOURCE_DIR + "/tools/compare_runs.py " +
            (dir / "win" / "tiny_shear.h5").string() + " " +
            (dir / "part" / "tiny_shear.h5").string());
  EXPECT_EQ(r.status, 0) << r.output;

  // The analysis takes the window's forces.
  r = shell(kTalus + " analyse " + (dir / "win" / "tiny_shear.h5").string() + " --frames all");
  ASSERT_EQ(r.status, 0) << r.output;
  r = shell(std::string(TALUS_PYTHON) + " -c \"import h5py\nf = h5py.File('" +
            (dir / "win" / "tiny_shear.analysis.h5").string() +
            "')\nprint(sorted(int(g.attrs['force_window_steps']) for g in "
            "f['frames'].values()))\"");
  EXPECT_NE(r.output.find("[4, 4, 4, 4]"), std::string::npos) << r.output;
  // ... and the on-the-fly analysis of those steps is the snapshot's.
  std::ofstream(dir / "windowed.py") << kWindowedOnTheFly;
  r = shell(std::string(TALUS_PYTHON) + " " + (dir / "windowed.py").string() + " " +
            (dir / "win" / "tiny_shear.h5").string() + " " +
            (dir / "win" / "tiny_shear.analysis.h5").string());
  EXPECT_EQ(r.status, 0) << r.output;
  EXPECT_NE(r.output.find("windowed frames 4 mismatches 0"), std::string::npos) << r.output;

  // Too long a window: an input error naming the key, no output folder content.
  r = shell(base + "--set output.contacts_every=10 --set output.contacts_average=6e-3 -o " +
            (dir / "long").string());
  EXPECT_EQ(r.status, 2) << r.output;
  EXPECT_NE(r.output.find("output.contacts_average = 0.006 s is 12 steps"), std::string::npos)
      << r.output;
  EXPECT_FALSE(fs::exists(dir / "long" / "tiny_shear.h5"));
  EXPECT_FALSE(fs::exists(dir / "long" / "tiny_shear.h5.tmp"));
  fs::remove_all(dir);
}

TEST(ShearCli, WindowedCoordinationDoesNotDependOnTheTimeStep) {
  // Issue 14, part 5 (docs/model.md, "Force windows"). Four 300-disk samples of
  // input/shear_small.toml, each sheared for 0.5 s at dt 5e-4 and 1e-4, contact snapshots every
  // 25 ms with the scene's 5 ms force window. Over so short a time the two runs of a sample
  // stay close, so the comparison is paired; one sample's ratios scatter by about 3.5 %
  // (floating) and 2 % (Z, nu') from sample to sample, and by as much when only the round-off
  // of the solve changes (docs/notes/2026-12-25-per-contact-kernel.md), so the test takes the
  // mean over the four. Measured 2026-12-25: windowed Z 1.013, floating 0.966, nu' 1.012, while
  // the one-step count of the same snapshots falls (0.940): weak contacts lose and regain their
  // impulse at a rate per step. If the window were lost (or reduced to one step), the first
  // checks would fail; if the one-step count stopped depending on dt, the last would, and this
  // test would no longer show what the window is for.
  const fs::path dir = talus_test::scratch("scli", "dtpair");
  const std::string scene = std::string(TALUS_SOURCE_DIR) + "/input/shear_small.toml";
  std::string files;
  for (int seed = 1; seed <= 4; ++seed) {
    std::string tag = "s";  // (appended: GCC 12 warns falsely on "s" + std::string)
    tag += std::to_string(seed);
    const std::string sample =
        " --set sample.count=300 --set sample.width=15 --set sample.seed=" + std::to_string(seed) +
        " --set sample.file=" + (dir / (tag + ".sample.h5")).string() +
        " --set output.progress_seconds=0";
    Result r = shell(kTalus + " prepare " + scene + sample);
    ASSERT_EQ(r.status, 0) << r.output;
    for (const char* dt : {"5e-4", "1e-4"}) {
      const int every = std::string(dt) == "5e-4" ? 50 : 250;  // 25 ms
      std::string leg = tag;
      leg.append("_dt").append(dt);
      const fs::path out = dir / leg;
      r = shell(kTalus + " run " + scene + sample + " --set solver.dt=" + dt +
                " --set shear.gamma=0.04 --set output.frame_every=" + std::to_string(every) +
                " --set output.contacts_every=" + std::to_string(every) + " -o " + out.string());
      ASSERT_EQ(r.status, 0) << r.output;
      r = shell(kTalus + " analyse " + (out / "shear_small.h5").string() + " --frames all");
      ASSERT_EQ(r.status, 0) << r.output;
      files.append(" ").append((out / "shear_small.h5").string());
    }
  }
  Result r = shell(std::string(TALUS_PYTHON) + " " + TALUS_SOURCE_DIR +
                   "/tests/scenes/shear_dt_pair.py" + files);
  ASSERT_EQ(r.status, 0) << r.output;
  const std::size_t last = r.output.find("ratios ");
  ASSERT_NE(last, std::string::npos) << r.output;
  double z_window = 0, floating = 0, nu = 0, z_step = 0;
  int snapshots = 0, pairs = 0;
  ASSERT_EQ(std::sscanf(r.output.c_str() + last,
                        "ratios z_window %lf floating %lf nu_skeleton %lf z_step %lf snapshots %d "
                        "pairs %d",
                        &z_window, &floating, &nu, &z_step, &snapshots, &pairs),
            6)
      << r.output;
  EXPECT_EQ(pairs, 4) << r.output;
  EXPECT_GE(snapshots, 15) << r.output;
  EXPECT_NEAR(z_window, 1.0, 0.03) << r.output;
  EXPECT_NEAR(floating, 1.0, 0.05) << r.output;
  EXPECT_NEAR(nu, 1.0, 0.03) << r.output;
  EXPECT_LT(z_step, 0.97) << r.output;
  fs::remove_all(dir);
}

TEST(ShearCli, FloatingParticlesAreFewAtLowFrictionAndMostAtHigh) {
  // Thesis section 4.3.3 (issue 14, part 5): in medium S1 (mu_s 0.4, mu_r 0) "almost all
  // particles belong to the load-bearing skeleton"; in S2 (mu_s 0.7, mu_r 0.5) "most are
  // floating" and the skeleton is thin columns, so its compacity nu' is far lower. One
  // 300-disk sample of input/shear_small.toml sheared to gamma = 0.3 in each medium, contact
  // snapshots every 0.2 s with the scene's 5 ms force windows, the skeleton of talus analyse.
  // Measured 2026-12-25: floating 0.21 and 0.60, nu' 0.72 and 0.40 (the 600-disk scene, two
  // samples, gamma 0.4-1: 0.26-0.27 and 0.66-0.74; docs/notes/2026-12-25-shear-floating-s1-s2.md).
  const fs::path dir = talus_test::scratch("scli", "s1s2");
  const std::string scene = std::string(TALUS_SOURCE_DIR) + "/input/shear_small.toml";
  const std::string sample = " --set sample.count=300 --set sample.width=15 --set sample.file=" +
                             (dir / "s300.sample.h5").string() + " --set output.progress_seconds=0";
  Result r = shell(kTalus + " prepare " + scene + sample);
  ASSERT_EQ(r.status, 0) << r.output;
  double floating[2] = {0, 0}, nu[2] = {0, 0}, z[2] = {0, 0};
  const char* media[2][3] = {{"S1", "0.4", "0"}, {"S2", "0.7", "0.5"}};
  for (int m = 0; m < 2; ++m) {
    const fs::path out = dir / media[m][0];
    r = shell(kTalus + " run " + scene + sample + " --set laws.0.friction=" + media[m][1] +
              " --set laws.0.rolling_friction=" + media[m][2] +
              " --set shear.gamma=0.3 --set output.frame_every=400 --set output.contacts_every=400"
              " -o " +
              out.string());
    ASSERT_EQ(r.status, 0) << r.output;
    r = shell(kTalus + " analyse " + (out / "shear_small.h5").string() + " --frames all");
    ASSERT_EQ(r.status, 0) << r.output;
    r = shell(std::string(TALUS_PYTHON) + " " + TALUS_SOURCE_DIR +
              "/tests/scenes/skeleton_means.py " + (out / "shear_small.h5").string());
    ASSERT_EQ(r.status, 0) << r.output;
    int snapshots = 0;
    ASSERT_EQ(std::sscanf(r.output.c_str(), "floating %lf nu_skeleton %lf z %lf snapshots %d",
                          &floating[m], &nu[m], &z[m], &snapshots),
              4)
        << r.output;
    EXPECT_GE(snapshots, 10) << r.output;
  }
  EXPECT_LT(floating[0], 0.35) << "S1";
  EXPECT_GT(floating[1], 0.5) << "S2";
  EXPECT_GT(floating[1] - floating[0], 0.25);
  EXPECT_LT(nu[1], nu[0] - 0.2);
  EXPECT_LT(z[1], z[0]);
  fs::remove_all(dir);
}
