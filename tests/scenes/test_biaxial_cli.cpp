// talus prepare and talus run on a biaxial scene, end to end: the prepared sample, the run
// at 2 ranks with its outputs and summary, the refusals (existing sample, missing sample,
// sample made from other settings), a sample leaking through its membranes (a failed run) and
// a stop by a signal sent to one rank only.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include "shell.hpp"
#include "tiny_biaxial.hpp"

namespace fs = std::filesystem;

namespace {

using talus_test::Result;
using talus_test::shell;

using talus_test::kMpi;
const std::string kTalus = TALUS_BINARY;

using talus_test::read_file;

/// A tiny biaxial scene in `dir` (sample file and outputs inside it).
fs::path write_scene(const fs::path& dir, double axial_strain) {
  return talus_test::write_tiny_biaxial(dir, axial_strain);
}

/// Prepares once per test folder.
Result prepare(const fs::path& scene, const std::string& extra = "") {
  return shell("cd " + scene.parent_path().string() + " && " + kTalus + " prepare " +
               scene.string() + " " + extra);
}

}  // namespace

TEST(BiaxialCli, PrepareThenRunAtTwoRanksWritesOutputsAndSummary) {
  const fs::path dir = talus_test::scratch("bcli", "run");
  const fs::path scene = write_scene(dir, 0.03);
  const Result p = prepare(scene);
  ASSERT_EQ(p.status, 0) << p.output;
  EXPECT_NE(p.output.find("packing fraction"), std::string::npos) << p.output;
  EXPECT_TRUE(fs::exists(dir / "prepared" / "tiny.sample.h5"));
  EXPECT_TRUE(fs::exists(dir / "prepared" / "tiny.sample.relax.h5"));

  const Result r =
      shell(kMpi + "-n 2 " + kTalus + " run " + scene.string() + " -o " + (dir / "out").string());
  ASSERT_EQ(r.status, 0) << r.output;
  EXPECT_NE(r.output.find("shear  eps1"), std::string::npos) << "no progress line\n" << r.output;
  // Both chains' ends found and anchored across the two ranks.
  EXPECT_NE(r.output.find(" links, 4 ends anchored"), std::string::npos) << r.output;
  EXPECT_TRUE(fs::exists(dir / "out" / "tiny.h5"));
  EXPECT_TRUE(fs::exists(dir / "out" / "tiny.xdmf"));
  const std::string json = read_file(dir / "out" / "tiny.summary.json");
  EXPECT_NE(json.find("\"completed\": true"), std::string::npos) << json;
  EXPECT_NE(json.find("\"peak\": {\"phi_deg\""), std::string::npos) << json;
  EXPECT_NE(json.find("\"bond_strength\": 1000000"), std::string::npos) << json;
  // The observables and the summary attributes are in the HDF5 file.
  const Result h =
      shell(std::string(TALUS_PYTHON) + " -c \"import h5py; f = h5py.File('" +
            (dir / "out" / "tiny.h5").string() +
            "'); b = f['observables/biaxial']; "
            "print(sorted(b.keys())); print(f['summary/biaxial'].attrs['completed'])\"");
  ASSERT_EQ(h.status, 0) << h.output;
  EXPECT_NE(h.output.find("'eps_q'"), std::string::npos) << h.output;
  EXPECT_NE(h.output.find("'sigma1'"), std::string::npos) << h.output;
  EXPECT_NE(h.output.find("1.0"), std::string::npos) << h.output;
  fs::remove_all(dir);
}

TEST(BiaxialCli, SampleLeakingThroughItsMembranesStopsTheRunAsAFailure) {
  // Nearly frictionless, cohesionless and at 16 times the pressure, the tiny sample with its
  // membranes' ends free on the walls squeezes a disk out past a chain's end by eps1 ~ 0.08:
  // the run stops there, writes what it has, says why in its summary and exits 1, and leaves
  // no checkpoint to resume.
  const fs::path dir = talus_test::scratch("bcli", "leak");
  const fs::path scene = write_scene(dir, 0.4);
  ASSERT_EQ(prepare(scene).status, 0);
  const std::string leaky =
      " --set laws.0.friction=0.01 --set laws.0.bond_strength=0"
      " --set biaxial.pressure=16e6";
  const Result r = shell(kTalus + " run " + scene.string() + leaky +
                         " --set biaxial.anchor_membranes=false --checkpoint-steps 1000 -o " +
                         (dir / "out").string());
  EXPECT_EQ(r.status, 1) << r.output;
  EXPECT_NE(r.output.find("left the sample through the membranes"), std::string::npos) << r.output;
  EXPECT_TRUE(fs::exists(dir / "out" / "tiny.h5"));
  EXPECT_FALSE(fs::exists(dir / "out" / "tiny.checkpoint"));
  const std::string json = read_file(dir / "out" / "tiny.summary.json");
  EXPECT_NE(json.find("\"completed\": false"), std::string::npos) << json;
  EXPECT_NE(json.find("\"failure\": \"biaxial: 1 disk(s) left the sample"), std::string::npos)
      << json;
  EXPECT_NE(json.find("\"anchor_membranes\": false"), std::string::npos) << json;
  // The same test with the chains' ends anchored to the walls (the default) keeps its disks
  // to eps1 = 0.2, 2.5 times the strain at which the free ends let one out.
  const Result held = shell(kTalus + " run " + scene.string() + leaky +
                            " --set biaxial.axial_strain=0.2 -o " + (dir / "held").string());
  EXPECT_EQ(held.status, 0) << held.output;
  EXPECT_EQ(held.output.find("left the sample"), std::string::npos) << held.output;
  EXPECT_NE(held.output.find("4 ends anchored"), std::string::npos) << held.output;
  const std::string held_json = read_file(dir / "held" / "tiny.summary.json");
  EXPECT_NE(held_json.find("\"completed\": true"), std::string::npos) << held_json;
  EXPECT_NE(held_json.find("\"anchor_membranes\": true"), std::string::npos) << held_json;
  // The anchors pull on the top wall (this sample's chains go taut), and sigma1 is the grains'
  // force only: sigma1_step <L> is the wall's reaction plus the pull (never less), and above it
  // on some rows.
  const Result pull =
      shell(std::string(TALUS_PYTHON) + " -c \"import h5py, numpy as np; f = h5py.File('" +
            (dir / "held" / "tiny.h5").string() +
            "'); b = f['observables/biaxial']; s = b['stage/value'][:] == 1; "
            "extra = (b['sigma1_step/value'][:] * b['width/value'][:] - "
            "f['observables/walls/top/force/value'][:, 1])[s]; "
            "scale = np.abs(f['observables/walls/top/force/value'][:, 1][s]).max(); "
            "print('pull', b['anchor_pull/value'][:][s].max() > 0, extra.min() >= -1e-9 * scale, "
            "extra.max() > 1e-3 * scale); l = f['observables/links/value'][:]; "
            "print('links', l.min(), l.max())\"");
  ASSERT_EQ(pull.status, 0) << pull.output;
  EXPECT_NE(pull.output.find("pull True True True"), std::string::npos) << pull.output;
  // Every chain link and the four anchors, all along the run (links never break).
  const auto at = held.output.find(" links, 4 ends anchored");
  ASSERT_NE(at, std::string::npos) << held.output;
  const auto from = held.output.rfind('(', at) + 1;
  const long chain_links = std::stol(held.output.substr(from, at - from));
  const std::string n = std::to_string(chain_links + 4);
  EXPECT_NE(pull.output.find("links " + n + " " + n), std::string::npos) << pull.output;
  // The scene with its own friction and cement keeps its disks: no false alarm.
  const Result ok = shell(kTalus + " run " + scene.string() +
                          " --set biaxial.axial_strain=0.1 -o " + (dir / "ok").string());
  EXPECT_EQ(ok.status, 0) << ok.output;
  EXPECT_EQ(ok.output.find("left the sample"), std::string::npos) << ok.output;
  fs::remove_all(dir);
}

TEST(BiaxialCli, SampleProblemsAreClearInputErrors) {
  const fs::path dir = talus_test::scratch("bcli", "errors");
  const fs::path scene = write_scene(dir, 0.03);
  // No sample yet: the run says how to make it and writes nothing.
  Result r = shell(kTalus + " run " + scene.string() + " -o " + (dir / "out").string());
  EXPECT_EQ(r.status, 2) << r.output;
  EXPECT_NE(r.output.find("talus prepare"), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(dir / "out" / "tiny.h5"));

  ASSERT_EQ(prepare(scene).status, 0);
  const auto size = fs::file_size(dir / "prepared" / "tiny.sample.h5");
  const auto time = fs::last_write_time(dir / "prepared" / "tiny.sample.h5");
  // A second prepare does not replace the sample without --overwrite.
  r = prepare(scene);
  EXPECT_EQ(r.status, 2) << r.output;
  EXPECT_NE(r.output.find("exists"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("pass --overwrite or change sample.file"), std::string::npos) << r.output;
  EXPECT_EQ(fs::file_size(dir / "prepared" / "tiny.sample.h5"), size);
  EXPECT_EQ(fs::last_write_time(dir / "prepared" / "tiny.sample.h5"), time);

  // Other [sample] settings than the sample was made from: refused, naming the setting.
  r = shell(kTalus + " run " + scene.string() + " --set sample.count=81 -o " +
            (dir / "out").string());
  EXPECT_EQ(r.status, 2) << r.output;
  EXPECT_NE(r.output.find("count = 80"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("count = 81"), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(dir / "out" / "tiny.h5"));

  // [sample] without a test section cannot be run, only prepared.
  std::string text = read_file(scene);
  text = text.substr(0, text.find("[biaxial]")) + text.substr(text.find("[solver]"));
  std::ofstream(dir / "sample_only.toml") << text;
  r = shell(kTalus + " run " + (dir / "sample_only.toml").string() + " -o " +
            (dir / "out2").string());
  EXPECT_EQ(r.status, 2) << r.output;
  EXPECT_NE(r.output.find("talus prepare"), std::string::npos) << r.output;
  fs::remove_all(dir);
}

TEST(BiaxialCli, AnUnrelaxedSampleWhoseMembranesMeetIsRefusedAndNotWritten) {
  // input/biaxial_small.toml relaxed for 20 steps only (no speed limit stops it earlier): the
  // deposit does not reach the top wall yet, the walk along the left wall goes over the top
  // and down the right one. Such a sample would not load; it is refused before it is written.
  const fs::path dir = talus_test::scratch("bcli", "unrelaxed");
  const Result r =
      shell("cd " + dir.string() + " && " + kTalus + " prepare " + TALUS_SOURCE_DIR +
            "/input/biaxial_small.toml -q --set 'sample.file=\"prepared/s.h5\"' "
            "--set sample.relaxation.min_steps=20 --set sample.relaxation.static_velocity=1e300 "
            "--set sample.relaxation.static_steps=1");
  EXPECT_EQ(r.status, 1) << r.output;
  EXPECT_NE(r.output.find("on the left membrane and on the right membrane after 20 relaxation"),
            std::string::npos)
      << r.output;
  EXPECT_NE(r.output.find("no sample was written"), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(dir / "prepared" / "s.h5"));
  EXPECT_FALSE(fs::exists(dir / "prepared" / "s.relax.h5"));
  fs::remove_all(dir);
}

TEST(BiaxialCli, SignalToOneRankStopsBothAndKeepsAPartialRun) {
  const fs::path dir = talus_test::scratch("bcli", "signal");
  const fs::path scene = write_scene(dir, 0.5);  // far longer than the test waits
  ASSERT_EQ(prepare(scene).status, 0);
  const fs::path log = dir / "run.log";
  // Start at 2 ranks, wait for the shear stage, then SIGTERM the first talus rank only.
  const std::string cmd = "cd " + dir.string() + " && (" + kMpi + "-n 2 " + kTalus + " run " +
                          scene.string() + " -o out > " + log.string() +
                          " 2>&1; echo $? > status) & "
                          "for i in $(seq 1 600); do grep -q 'shear  eps1' " +
                          log.string() +
                          " 2>/dev/null && break; sleep 0.1; done; "
                          "kill -TERM $(pgrep -f '^" +
                          kTalus + " run " + scene.string() + "' | sort -n | head -1); wait; cat " +
                          (dir / "status").string();
  const Result r = shell(cmd);
  const std::string out = read_file(log);
  EXPECT_EQ(r.output, "1\n") << "exit status of the stopped run\n" << out;
  EXPECT_NE(out.find("signal 15 received"), std::string::npos) << out;
  EXPECT_TRUE(fs::exists(dir / "out" / "tiny.h5")) << out;
  const std::string json = read_file(dir / "out" / "tiny.summary.json");
  EXPECT_NE(json.find("\"completed\": false"), std::string::npos) << json << out;
  fs::remove_all(dir);
}
