// End-to-end runs of the talus executable: exit codes, output files, and that bad input
// writes nothing and never replaces a user's existing results.
#include <gtest/gtest.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include "shell.hpp"
#include "talus/core/build_info.hpp"

namespace fs = std::filesystem;

namespace {

using talus_test::Result;

Result run(const std::string& args) {
  return talus_test::shell(std::string(TALUS_BINARY) + " " + args);
}

fs::path scratch(const std::string& name) {
  return talus_test::scratch("cli", name);
}

void write(const fs::path& p, const std::string& text) {
  std::ofstream(p) << text;
}

const std::string kSmall = std::string(TALUS_SOURCE_DIR) + "/input/small.toml";

const char* kTwoDisks = R"(
title = "two disks"
[[materials]]
name = "grain"
[[laws]]
a = "grain"
b = "grain"
friction = 0.3
[[disks]]
x = 0.0
y = 0.0
radius = 1.0
material = "grain"
[[disks]]
x = 2.5
y = 0.0
radius = 1.0
material = "grain"
vx = -1.0
[solver]
dt = 1e-3
steps = 20
[output]
frame_every = 10
progress_seconds = 0.0
)";

}  // namespace

TEST(Cli, VersionAndHelp) {
  Result v = run("--version");
  EXPECT_EQ(v.status, 0);
  EXPECT_NE(v.output.find("talus "), std::string::npos) << v.output;
  EXPECT_NE(v.output.find("git "), std::string::npos) << v.output;
  Result h = run("--help");
  EXPECT_EQ(h.status, 0);
  EXPECT_NE(h.output.find("talus run SCENE.toml"), std::string::npos);
  EXPECT_EQ(run("frobnicate").status, 2);
  EXPECT_EQ(run("run").status, 2);
  EXPECT_EQ(run("run a.toml --no-such-option").status, 2);
}

TEST(Cli, VersionNamesTheCommitTheBinaryWasBuiltFrom) {
  // The stamp is rewritten at every build (src/core/build_info.cmake), not only when the
  // build directory is configured: output files must name the code that wrote them.
  const auto head = talus_test::shell("git -C " TALUS_SOURCE_DIR " rev-parse --short=12 HEAD");
  if (head.status != 0) GTEST_SKIP() << "the source tree is not a git checkout";
  const std::string hash = head.output.substr(0, head.output.find_first_of("\r\n"));
  ASSERT_EQ(hash.size(), 12u) << head.output;
  EXPECT_EQ(std::string(talus::git_hash()).substr(0, 12), hash)
      << "talus_lib was built from another commit than the tree's HEAD: rebuild";
  Result v = run("--version");
  EXPECT_NE(v.output.find("git " + hash), std::string::npos) << v.output;
}

TEST(Cli, CheckSmallScene) {
  Result r = run("check " + kSmall);
  EXPECT_EQ(r.status, 0) << r.output;
  EXPECT_NE(r.output.find("ok"), std::string::npos) << r.output;
}

TEST(Cli, RunWritesOutputAndRefusesToOverwrite) {
  const fs::path dir = scratch("run");
  write(dir / "two.toml", kTwoDisks);
  Result r = run("run " + (dir / "two.toml").string() + " -o " + (dir / "out").string());
  ASSERT_EQ(r.status, 0) << r.output;
  const fs::path h5 = dir / "out" / "talus.h5";
  EXPECT_TRUE(fs::exists(h5));
  EXPECT_FALSE(fs::exists(dir / "out" / "talus.h5.tmp"));
  EXPECT_TRUE(fs::exists(dir / "out" / "talus.xdmf"));
  EXPECT_NE(r.output.find("step 20/20"), std::string::npos) << r.output;

  // A second run into the same folder must not replace the results.
  const auto size = fs::file_size(h5);
  const auto mtime = fs::last_write_time(h5);
  Result again = run("run " + (dir / "two.toml").string() + " -o " + (dir / "out").string());
  EXPECT_EQ(again.status, 2) << again.output;
  EXPECT_NE(again.output.find("--overwrite"), std::string::npos) << again.output;
  EXPECT_EQ(fs::file_size(h5), size);
  EXPECT_EQ(fs::last_write_time(h5), mtime);
  // With --overwrite it is replaced.
  Result forced = run("run " + (dir / "two.toml").string() + " -o " + (dir / "out").string() +
                      " --overwrite --set solver.steps=30");
  EXPECT_EQ(forced.status, 0) << forced.output;
  EXPECT_NE(forced.output.find("step 30/30"), std::string::npos) << forced.output;
}

TEST(Cli, OutputIsReadableByH5py) {
  const fs::path dir = scratch("h5py");
  write(dir / "two.toml", kTwoDisks);
  ASSERT_EQ(run("run " + (dir / "two.toml").string() + " -o " + (dir / "out").string()).status, 0);
  const std::string cmd = std::string(TALUS_PYTHON) + " " + TALUS_SOURCE_DIR +
                          "/tools/check_output.py " + (dir / "out" / "talus.h5").string() +
                          " > /dev/null 2>&1";
  EXPECT_EQ(std::system(cmd.c_str()), 0);
  // h5dump (hdf5-tools) reads it too: the header and the observables' sweeps.
  const std::string dump = "h5dump -H " + (dir / "out" / "talus.h5").string() + " > /dev/null 2>&1";
  EXPECT_EQ(std::system(dump.c_str()), 0);
  const std::string sweeps = "h5dump -d /observables/sweeps/value " +
                             (dir / "out" / "talus.h5").string() + " > /dev/null 2>&1";
  EXPECT_EQ(std::system(sweeps.c_str()), 0);
}

TEST(Cli, OutputNamesThePersonWhoRanItAsItsAuthor) {
  // H5MD's author: TALUS_AUTHOR (and TALUS_AUTHOR_EMAIL) when set, else the account's name;
  // never the program's ("talus" is the creator). The same on 2 ranks.
  const fs::path dir = scratch("author");
  write(dir / "two.toml", kTwoDisks);
  const auto author_of = [&](const std::string& env, const std::string& out, int ranks) {
    const std::string launch =
        ranks > 1 ? talus_test::kMpi + "-n " + std::to_string(ranks) + " " : "";
    const Result r = talus_test::shell(env + " " + launch + std::string(TALUS_BINARY) + " run " +
                                       (dir / "two.toml").string() + " -o " + (dir / out).string());
    EXPECT_EQ(r.status, 0) << r.output;
    const Result h =
        talus_test::shell(std::string(TALUS_PYTHON) + " -c \"import h5py; a = h5py.File('" +
                          (dir / out / "talus.h5").string() +
                          "')['h5md/author'].attrs; n = a['name']; e = a.get('email', b'-'); "
                          "print((n.decode() if isinstance(n, bytes) else n) + '|' + "
                          "(e.decode() if isinstance(e, bytes) else e))\"");
    EXPECT_EQ(h.status, 0) << h.output;
    return h.output.substr(0, h.output.find('\n'));
  };
  EXPECT_EQ(author_of("TALUS_AUTHOR='Ada Lovelace' TALUS_AUTHOR_EMAIL=ada@example.org", "a", 1),
            "Ada Lovelace|ada@example.org");
  EXPECT_EQ(author_of("TALUS_AUTHOR='Ada Lovelace'", "b", 2), "Ada Lovelace|-");
  const std::string plain = author_of("env -u TALUS_AUTHOR", "c", 1);
  EXPECT_NE(plain.substr(0, plain.find('|')), "talus") << plain;
  EXPECT_FALSE(plain.substr(0, plain.find('|')).empty()) << plain;
}

TEST(Cli, BadInputWritesNothing) {
  const fs::path dir = scratch("bad");
  std::string bad = kTwoDisks;
  bad.replace(bad.find("friction = 0.3"), 14, "frction = 0.3");
  write(dir / "bad.toml", bad);
  Result r = run("run " + (dir / "bad.toml").string() + " -o " + (dir / "out").string());
  EXPECT_EQ(r.status, 2) << r.output;
  EXPECT_NE(r.output.find("frction"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("bad.toml:"), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(dir / "out"));
}

TEST(Cli, OverlappingDisksAreRejected) {
  const fs::path dir = scratch("overlap");
  std::string bad = kTwoDisks;
  bad.replace(bad.find("x = 2.5"), 7, "x = 1.5");
  write(dir / "overlap.toml", bad);
  Result r = run("run " + (dir / "overlap.toml").string() + " -o " + (dir / "out").string());
  EXPECT_EQ(r.status, 2) << r.output;
  EXPECT_NE(r.output.find("overlap"), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(dir / "out"));
}

TEST(Cli, MissingSceneFile) {
  Result r = run("run /nonexistent/scene.toml");
  EXPECT_EQ(r.status, 2);
  EXPECT_NE(r.output.find("/nonexistent/scene.toml"), std::string::npos) << r.output;
}

TEST(Cli, NonFiniteValueIsRejected) {
  const fs::path dir = scratch("nan");
  write(dir / "two.toml", kTwoDisks);
  Result r = run("run " + (dir / "two.toml").string() + " -o " + (dir / "out").string() +
                 " --set solver.dt=nan");
  EXPECT_EQ(r.status, 2) << r.output;
  EXPECT_NE(r.output.find("solver.dt"), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(dir / "out"));
}

TEST(Cli, LostDiskStopsTheRun) {
  // Issue 20: with dt = 1 s every disk of input/small.toml ends below the floor after one
  // step, and the run went on with exit 0. A disk beyond the scene's extent (enlarged by its
  // size) now stops it (here at step 2): exit 1, the disk and the step named, no output under
  // the final name.
  const fs::path dir = scratch("lost");
  Result r = run("run " + kSmall + " -o " + (dir / "out").string() + " --set solver.dt=1.0");
  EXPECT_EQ(r.status, 1) << r.output;
  EXPECT_NE(r.output.find(": disk "), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("is lost: its centre"), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(dir / "out" / "small.h5"));
  // solver.lost_disks = "ignore" lets such a run go on (here for three steps).
  r = run("run " + kSmall + " -o " + (dir / "ignored").string() +
          " --set solver.dt=1.0 --set solver.steps=3 --set solver.lost_disks=\\\"ignore\\\"");
  EXPECT_EQ(r.status, 0) << r.output;
  EXPECT_TRUE(fs::exists(dir / "ignored" / "small.h5"));
}

TEST(Cli, AMassRatioOf1e6StopsOnALostDiskInsteadOfLosingDisksSilently) {
  // Issue 20: heavy disks 10^6 times the mass of the light ones they fall on
  // (input/stability/mass_ratio.toml) lost 27 of 120 disks through the walls with exit 0. The
  // sweeps do not converge at that ratio (counted), and the first disk that leaves the
  // scene's extent stops the run: exit 1, the disk and the step named, no output file.
  const fs::path dir = scratch("mass_ratio");
  Result r = run("run " + std::string(TALUS_SOURCE_DIR) + "/input/stability/mass_ratio.toml -o " +
                 (dir / "out").string() + " --set materials.1.density=2.6e9");
  EXPECT_EQ(r.status, 1) << r.output;
  EXPECT_NE(r.output.find("is lost: its centre"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("non-converged"), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(dir / "out" / "mass_ratio.h5"));
}

TEST(Cli, InfiniteKineticEnergyStopsTheRun) {
  // A disk at 1e200 m/s: its position stays finite for a while, its kinetic energy does not.
  const fs::path dir = scratch("energy");
  std::string scene = kTwoDisks;
  scene.replace(scene.find("vx = -1.0"), 9, "vy = 1e200");
  write(dir / "fast.toml", scene);
  Result r = run("run " + (dir / "fast.toml").string() + " -o " + (dir / "out").string());
  EXPECT_EQ(r.status, 1) << r.output;
  EXPECT_NE(r.output.find("disk 1 has a non-finite kinetic energy"), std::string::npos) << r.output;
}
