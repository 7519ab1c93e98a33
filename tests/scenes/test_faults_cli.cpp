// Faults around a run's output (issue 20), end to end: two runs into one folder (the second is
// refused by the run lock, the first completes untouched), stale locks (one of this host whose
// process is gone is taken over, also by --restart after a kill -9; one of another host is
// refused), the completion marker of a run stopped by SIGTERM (and tools/check_output.py's
// report of it), the .h5 and .xdmf written both or neither, and a disk that fills during the run.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "shell.hpp"

namespace fs = std::filesystem;

namespace {

using talus_test::Result;
using talus_test::shell;

const std::string kTalus = TALUS_BINARY;
const std::string kPython = TALUS_PYTHON;
const std::string kCheck =
    std::string(TALUS_PYTHON) + " " + TALUS_SOURCE_DIR + "/tools/check_output.py ";

// The small scene (about 350 disks), long enough to be stopped or overlapped: at 20 000
// steps several seconds; one frame at the end only.
const std::string kScene = std::string(TALUS_SOURCE_DIR) + "/input/small.toml";
const std::string kLong =
    "--set solver.steps=20000 --set output.frame_every=0 --set output.progress_seconds=0.5 ";

std::string slurp(const fs::path& p) {
  std::ifstream in(p);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

std::string host_name() {
  char name[256] = {};
  gethostname(name, sizeof name - 1);
  return name;
}

/// A root attribute of a run file, printed by h5py ("" when it cannot be read).
std::string root_attribute(const fs::path& h5, const std::string& name) {
  const Result r =
      shell(kPython + " -c \"import h5py,sys; v=h5py.File(sys.argv[1],'r').attrs['" + name +
            "']; print(v.decode() if isinstance(v, bytes) else v)\" " + h5.string());
  if (r.status != 0) return "";
  std::string s = r.output;
  while (!s.empty() && (s.back() == '\n' || s.back() == ' ')) s.pop_back();
  return s;
}

/// A shell loop that waits (at most 20 s) until `path` exists.
std::string wait_for(const fs::path& path) {
  return "for i in $(seq 400); do [ -e " + path.string() + " ] && break; sleep 0.05; done; ";
}

class FaultsCli : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = talus_test::scratch("faults",
                               ::testing::UnitTest::GetInstance()->current_test_info()->name());
    out_ = dir_ / "out";
  }
  fs::path dir_, out_;
};

}  // namespace

TEST_F(FaultsCli, ASecondRunIntoTheSameFolderIsRefusedAndTheFirstCompletes) {
  const fs::path lock = out_ / "small.h5.lock";
  const std::string a = kTalus + " run " + kScene + " " + kLong + "-o " + out_.string();
  const Result r =
      shell("cd " + dir_.string() + " && (" + a + " > a.log 2>&1 & echo $! > a.pid; " +
            wait_for(lock) + "cat " + lock.string() + "; " + kTalus + " run " + kScene + " " +
            kLong + "-o " + out_.string() + "; echo \"second: $?\"; ls " + out_.string() +
            "; wait $(cat a.pid); echo \"first: $?\")");
  const std::string pid = [&] {
    std::string s = slurp(dir_ / "a.pid");
    while (!s.empty() && s.back() == '\n') s.pop_back();
    return s;
  }();
  EXPECT_NE(r.output.find("second: 1"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("output folder " + out_.string() + " is in use by another talus run"),
            std::string::npos)
      << r.output;
  EXPECT_NE(r.output.find("pid " + pid + " on host " + host_name()), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("first: 0"), std::string::npos) << r.output << slurp(dir_ / "a.log");
  // The first run's file is whole, says it completed, and the lock is gone with it.
  const Result c = shell(kCheck + (out_ / "small.h5").string());
  EXPECT_EQ(c.status, 0) << c.output;
  EXPECT_NE(c.output.find("run: completed"), std::string::npos) << c.output;
  EXPECT_EQ(root_attribute(out_ / "small.h5", "talus_completed"), "1");
  EXPECT_EQ(root_attribute(out_ / "small.h5", "talus_stop_reason"), "completed");
  EXPECT_FALSE(fs::exists(lock));
  EXPECT_FALSE(fs::exists(out_ / "small.h5.tmp"));
}

TEST_F(FaultsCli, AStaleLockOfThisHostIsTakenOverAndOneOfAnotherHostRefused) {
  fs::create_directories(out_);
  const fs::path lock = out_ / "small.h5.lock";
  // A process that has ended: its pid is free.
  const Result dead = shell("sh -c 'echo $$'");
  ASSERT_EQ(dead.status, 0);
  std::string pid = dead.output;
  while (!pid.empty() && pid.back() == '\n') pid.pop_back();
  std::ofstream(lock) << "pid " << pid << "\nhost " << host_name() << "\n";
  Result r = shell(kTalus + " run " + kScene + " --set solver.steps=20 -o " + out_.string());
  EXPECT_EQ(r.status, 0) << r.output;
  EXPECT_NE(r.output.find("taking over the stale lock " + lock.string() + " of pid " + pid),
            std::string::npos)
      << r.output;
  EXPECT_TRUE(fs::exists(out_ / "small.h5"));
  EXPECT_FALSE(fs::exists(lock));
  // On this host the flock decides, even when the pid exists (here this test's own: a killed
  // rank being torn down after an MPI abort, or the pid reused).
  std::ofstream(lock) << "pid " << getpid() << "\nhost " << host_name() << "\n";
  r = shell(kTalus + " run " + kScene + " --set solver.steps=20 --overwrite -o " + out_.string());
  EXPECT_EQ(r.status, 0) << r.output;
  EXPECT_NE(r.output.find("of pid " + std::to_string(getpid()) + " on host " + host_name() +
                          ", which no longer holds it"),
            std::string::npos)
      << r.output;
  EXPECT_FALSE(fs::exists(lock));

  // Another host's lock: this host cannot tell whether that run is alive.
  const fs::path other = dir_ / "other";
  fs::create_directories(other);
  std::ofstream(other / "small.h5.lock") << "pid 4242\nhost no-such-host.example\n";
  r = shell(kTalus + " run " + kScene + " --set solver.steps=20 -o " + other.string());
  EXPECT_EQ(r.status, 1) << r.output;
  EXPECT_NE(r.output.find("pid 4242 on host no-such-host.example"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("remove " + (other / "small.h5.lock").string()), std::string::npos)
      << r.output;
  EXPECT_TRUE(fs::exists(other / "small.h5.lock")) << "another run's lock is not removed";
  int n = 0;
  for ([[maybe_unused]] const auto& e : fs::directory_iterator(other)) ++n;
  EXPECT_EQ(n, 1) << "the refused run wrote nothing";
}

TEST_F(FaultsCli, ARestartAfterKillMinus9TakesItsOwnStaleLockOver) {
  const fs::path ck = out_ / "small.checkpoint";
  const Result k = shell("cd " + dir_.string() + " && (" + kTalus + " run " + kScene + " " + kLong +
                         "--checkpoint-steps 500 -o " + out_.string() + " > a.log 2>&1 & pid=$!; " +
                         wait_for(ck / "step-000000001000") +
                         "sleep 0.3; kill -KILL $pid; wait $pid; echo \"killed: $?\")");
  ASSERT_NE(k.output.find("killed: 137"), std::string::npos) << k.output;
  ASSERT_TRUE(fs::exists(out_ / "small.h5.lock")) << "kill -9 leaves the lock file";
  const Result r = shell(kTalus + " run " + kScene + " " + kLong + "--restart -o " + out_.string());
  EXPECT_EQ(r.status, 0) << r.output;
  EXPECT_NE(r.output.find("taking over the stale lock"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("resumed from the checkpoint of step"), std::string::npos) << r.output;
  EXPECT_EQ(root_attribute(out_ / "small.h5", "talus_completed"), "1");
  EXPECT_FALSE(fs::exists(out_ / "small.h5.lock"));
}

TEST_F(FaultsCli, ARunStoppedBySigtermSaysItDidNotComplete) {
  const Result r = shell("cd " + dir_.string() + " && (" + kTalus + " run " + kScene + " " + kLong +
                         "-o " + out_.string() + " & pid=$!; " + wait_for(out_ / "small.h5.tmp") +
                         "sleep 1; kill -TERM $pid; wait $pid; echo \"stopped: $?\")");
  EXPECT_NE(r.output.find("stopped: 1"), std::string::npos) << r.output;
  const fs::path h5 = out_ / "small.h5";
  ASSERT_TRUE(fs::exists(h5)) << r.output;
  EXPECT_EQ(root_attribute(h5, "talus_completed"), "0");
  EXPECT_EQ(root_attribute(h5, "talus_stop_reason"), "signal 15");
  Result c = shell(kCheck + h5.string());
  EXPECT_EQ(c.status, 1) << c.output;
  EXPECT_NE(c.output.find("run: INCOMPLETE (signal 15)"), std::string::npos) << c.output;
  c = shell(kCheck + h5.string() + " --allow-incomplete");
  EXPECT_EQ(c.status, 0) << c.output;
  EXPECT_FALSE(fs::exists(out_ / "small.h5.lock"));
}

TEST_F(FaultsCli, TheRunFileAndItsXdmfAreWrittenBothOrNeither) {
  // A folder where the XDMF should go: its rename fails at the end of the run.
  fs::create_directories(out_ / "small.xdmf");
  const Result r = shell(kTalus + " run " + kScene + " --set solver.steps=20 -o " + out_.string());
  EXPECT_EQ(r.status, 1) << r.output;
  EXPECT_NE(r.output.find("small.xdmf"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("no output file was written"), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(out_ / "small.h5")) << r.output;
  EXPECT_FALSE(fs::exists(out_ / "small.h5.tmp"));
  EXPECT_FALSE(fs::exists(out_ / "small.xdmf.tmp"));
  EXPECT_TRUE(fs::is_directory(out_ / "small.xdmf")) << "what was in the way is untouched";
  EXPECT_FALSE(fs::exists(out_ / "small.h5.lock"));
  // Once the way is clear, both are written.
  fs::remove(out_ / "small.xdmf");
  const Result ok = shell(kTalus + " run " + kScene + " --set solver.steps=20 -o " + out_.string());
  EXPECT_EQ(ok.status, 0) << ok.output;
  EXPECT_TRUE(fs::is_regular_file(out_ / "small.xdmf"));
  EXPECT_TRUE(fs::exists(out_ / "small.h5"));
}

TEST_F(FaultsCli, AFullDiskEndsTheRunWithExit1AndNoCrashAtOneTwoAndThreeRanks) {
  // The output on a 200 KB tmpfs: the disk fills a few hundred steps in (the frames and the
  // contact snapshots of small.toml need about 1 MB). Before, the message was right and the
  // process then crashed in HDF5's clean-up at MPI_Finalize (exit 139, one rank): the file's
  // close had failed on the full disk and left HDF5 a half-closed file. Needs to mount a
  // tmpfs (root); skipped otherwise.
  const fs::path disk = dir_ / "tiny";
  fs::create_directories(disk);
  if (geteuid() != 0) GTEST_SKIP() << "mounting a tmpfs needs root";
  const Result m = shell("mount -t tmpfs -o size=200k tmpfs " + disk.string());
  if (m.status != 0) GTEST_SKIP() << "cannot mount a tmpfs here: " << m.output;
  // At 3 ranks Open MPI's default collective writer (vulcan) ignored the failed writes: the
  // run went on to its end and failed only at the XDMF (talus asks for two_phase).
  for (const char* ranks : {"1", "2", "3"}) {
    const fs::path out = disk / (std::string("out") + ranks);
    const std::string run = std::string(ranks) == "1"
                                ? kTalus
                                : talus_test::kMpi + "-n " + std::string(ranks) + " " + kTalus;
    const Result r =
        shell(run + " run " + kScene + " --set solver.steps=600 -q -o " + out.string());
    EXPECT_EQ(r.status, 1) << ranks << " rank(s):\n" << r.output;
    EXPECT_NE(r.output.find("run failed at step"), std::string::npos) << r.output;
    EXPECT_NE(r.output.find("HDF5 output"), std::string::npos) << "not the write that failed\n"
                                                               << r.output;
    EXPECT_NE(r.output.find("no output file was written"), std::string::npos) << r.output;
    EXPECT_EQ(r.output.find("Segmentation fault"), std::string::npos) << r.output;
    // Nothing is left: no run file, no temporary, no companion, no lock.
    std::error_code ec;
    std::vector<std::string> left;
    for (const auto& e : fs::directory_iterator(out, ec)) left.push_back(e.path().string());
    EXPECT_TRUE(left.empty()) << ranks << " rank(s) left " << left.size() << " file(s), e.g. "
                              << (left.empty() ? "" : left.front());
    fs::remove_all(out, ec);
  }
  shell("umount " + disk.string());
}
