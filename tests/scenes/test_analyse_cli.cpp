// talus analyse, end to end: a short run of input/small.toml (3 contact snapshots), then the
// analysis file checked with h5py (layout, the populations' mu* adding up to the stress mu*,
// the Love-Weber tensor recomputed from the raw contacts with the branch of docs/model.md,
// skeleton, fabric, PDFs and their fits redone by tools/study_figures.py's pooling, profiles), the
// frame selection, and the refusals (missing input, not a talus file, existing output, unknown or
// malformed --frames).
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

const std::string kTalus = TALUS_BINARY;
const std::string kPython = TALUS_PYTHON;
const std::string kSmall = std::string(TALUS_SOURCE_DIR) + "/input/small.toml";
using talus_test::kMpi;

using talus_test::read_file;

/// Checks an analysis file against its run; prints "OK <frames>" on success.
const char* kCheck = R"PY(
import sys, math
import h5py, numpy as np
sys.dont_write_bytecode = True
sys.path.insert(0, TOOLS)
import study_figures
run_path, path = sys.argv[1], sys.argv[2]
want = sys.argv[3].split(",") if len(sys.argv) > 3 else None
def fail(msg):
    print("FAIL", msg); sys.exit(1)
with h5py.File(run_path, "r") as run, h5py.File(path, "r") as f:
    for a in ("source", "talus_version", "volume_method"):
        if a not in f.attrs: fail("root attribute " + a)
    text = lambda v: v.decode() if isinstance(v, bytes) else str(v)
    if text(f.attrs["volume_method"]) != "bounding_box": fail("volume_method")
    if text(f.attrs["source"]) != run_path: fail("source " + text(f.attrs["source"]))
    names = sorted(f["frames"])
    if want is not None and names != want: fail("frames %s, expected %s" % (names, want))
    r = run["particles/disks/radius"][...]
    n = len(r)
    steps = list(run["particles/disks/position/step"][...])
    for name in names:
        g = f["frames/" + name]
        c = run["contacts/frames/" + name]
        step = int(g.attrs["step"])
        if step != int(c.attrs["step"]): fail(name + " step")
        if int(g.attrs["n_disks"]) != n: fail(name + " n_disks")
        m = int(g.attrs["n_contacts"])
        if m != len(c["body_i"]): fail(name + " n_contacts")
        # Love-Weber tensor from the raw contacts (not periodic: plain branch vectors).
        x = run["particles/disks/position/value"][steps.index(step)]
        lo = (x - r[:, None]).min(axis=0); hi = (x + r[:, None]).max(axis=0)
        V = float(np.prod(hi - lo))
        if abs(float(g.attrs["volume"]) - V) > 1e-12 * V: fail(name + " volume")
        bi, bj = c["body_i"][...], c["body_j"][...]
        force = c["force"][...]
        normal, gap = c["normal"][...], c["gap"][...]
        S = np.zeros((2, 2))
        for k in range(m):
            # The branch of docs/model.md, from the start-of-step geometry: (r_i + r_j + gap) n
            # between disks, (r_i + gap/2) n from the contact point (mid-gap) on a wall.
            if bj[k] >= 0:
                l = (r[bi[k]] + r[bj[k]] + gap[k]) * normal[k]
            else:
                l = (r[bi[k]] + 0.5 * gap[k]) * normal[k]
            S += np.outer(force[k], l)
        sigma = g["stress/sigma"][...]
        if sigma.shape != (2, 2): fail(name + " sigma shape")
        scale = max(abs(S / V).max(), 1e-300)
        if abs(sigma - S / V).max() > 1e-9 * scale: fail(name + " sigma %s vs %s" % (sigma, S / V))
        st = g["stress"].attrs
        for a in ("p", "q", "mu_star", "sigma1", "sigma2", "angle"):
            if a not in st: fail(name + " stress attribute " + a)
        p = g["populations"]
        if [s.decode() for s in p["names"][...]] != ["s-nr", "ns-r", "s-r", "ns-nr"]: fail("names")
        if p["count"].shape != (4,) or p["fraction"].shape != (4,) or p["mu_star"].shape != (4,):
            fail(name + " population shapes")
        fc = int(p.attrs["force_carrying"])
        if int(p["count"][...].sum()) != fc: fail(name + " population counts")
        sk = g["skeleton"].attrs
        mask = g["skeleton/mask"][...]
        if mask.shape != (n,) or mask.dtype != np.uint8: fail(name + " mask")
        nu = float(sk["nu"])
        if abs(nu - math.pi * (r ** 2).sum() / V) > 1e-12: fail(name + " nu")
        if not sk["nu_skeleton"] <= nu + 1e-15: fail(name + " nu_skeleton > nu")
        for q in ("fn", "ft", "moment"):
            d = g["pdf/" + q]
            if d["density"].shape != d["centers"].shape or d["counts"].shape != d["centers"].shape:
                fail(name + " pdf shapes " + q)
            if (d["density"][...] < 0).any(): fail(name + " negative density " + q)
            for a in ("mean", "total", "below", "above", "alpha", "alpha_err", "beta", "beta_err"):
                if a not in d.attrs: fail(name + " pdf attribute " + a)
            counts = d["counts"][...]
            if d["edges"].shape != (len(counts) + 1,): fail(name + " pdf edges " + q)
            if int(counts.sum()) + int(d.attrs["below"]) + int(d.attrs["above"]) != int(d.attrs["total"]):
                fail(name + " pdf total " + q)
            # The pooled PDF of tools/study_figures.py over this one frame is the frame's own.
            pooled = study_figures.pooled_pdf([counts], [int(d.attrs["total"])], d["edges"][...])
            if not np.allclose(pooled["density"], d["density"][...], rtol=1e-12, atol=0):
                fail(name + " pooled density " + q)
            for a in ("alpha", "alpha_err", "beta", "beta_err"):
                mine, theirs = pooled[a], float(d.attrs[a])
                if mine is None and math.isnan(theirs): continue
                if mine is None or abs(mine - theirs) > 1e-9 * max(1.0, abs(theirs)):
                    fail(name + " pooled %s %s: %r vs talus %r" % (q, a, mine, theirs))
        fa = g["fabric"]
        for a in ("a", "theta", "xi0", "stress_angle", "mean_fn"):
            if a not in fa.attrs: fail(name + " fabric attribute " + a)
        for d in ("class_lower", "class_upper", "class_xi", "class_fraction", "a_prime", "mu_star"):
            if fa[d].shape != (13,): fail(name + " fabric " + d)
        pr = g["profile"]
        for d in ("y", "vx_mean", "dx_mean", "count"):
            if pr[d].shape != (20,): fail(name + " profile " + d)
        if int(pr["count"][...].sum()) != n: fail(name + " profile count")
        if fc == 0:
            continue
        total = float(p["mu_star"][...].sum()) + float(p.attrs["mu_star_other"])
        if abs(total - float(st["mu_star"])) > 1e-9: fail(name + " mu* sum %r vs %r" % (total, st["mu_star"]))
        if not 0 <= float(fa.attrs["a"]) <= 2: fail(name + " fabric a")
        if abs(float(fa["class_fraction"][...].sum()) - 1) > 1e-12: fail(name + " class fractions")
        edges = fa["orientation_edges"][...]
        if edges.shape != (37,) or abs(edges[-1] - math.pi) > 1e-15: fail(name + " orientation edges")
        counts = [int(fa[w].attrs["count"]) for w in ("strong", "weak")]
        grain = int((((force * c["normal"][...]).sum(axis=1) > 0) & (bj >= 0)).sum())
        if sum(counts) != grain: fail(name + " strong + weak %s != %d grain contacts" % (counts, grain))
        for w, cnt in zip(("strong", "weak"), counts):
            o = fa[w + "/orientation"][...]
            if cnt > 0 and abs(float((o * np.diff(edges)).sum()) - 1) > 1e-12:
                fail(name + " " + w + " orientation integral")
        if abs(float(fa.attrs["mean_fn"]) - float(g["pdf/fn"].attrs["mean"])) > 1e-9 * float(fa.attrs["mean_fn"]):
            fail(name + " mean fn")
        carrying = (force * c["normal"][...]).sum(axis=1) > 0
        z = (2 * (carrying & (bj >= 0)).sum() + (carrying & (bj < 0)).sum()) / n
        if abs(float(sk["z"]) - z) > 1e-12: fail(name + " Z %r vs %r" % (sk["z"], z))
        dens = g["pdf/fn/density"][...]
        if dens.sum() <= 0: fail(name + " empty fn pdf")
print("OK", ",".join(names))
)PY";

class AnalyseCli : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = talus_test::scratch("acli", "run");
    std::ofstream(dir_ / "check.py") << "TOOLS = '" << TALUS_SOURCE_DIR << "/tools'\n" << kCheck;
    const Result r =
        shell("cd " + dir_.string() + " && " + kTalus + " run " + kSmall +
              " --set solver.steps=300 --set output.frame_every=100 -o " + (dir_ / "out").string());
    run_status_ = r.status;
    run_output_ = r.output;
  }
  static void TearDownTestSuite() { fs::remove_all(dir_.parent_path()); }

  void SetUp() override {
    ASSERT_EQ(run_status_, 0) << run_output_;
    ASSERT_TRUE(fs::exists(run_file()));
  }

  static fs::path run_file() { return dir_ / "out" / "small.h5"; }
  static Result analyse(const std::string& args) {
    return shell(kTalus + " analyse " + run_file().string() + " " + args);
  }
  static Result check(const fs::path& file, const std::string& frames = "") {
    return shell(kPython + " " + (dir_ / "check.py").string() + " " + run_file().string() + " " +
                 file.string() + (frames.empty() ? "" : " " + frames));
  }

  static inline fs::path dir_;
  static inline int run_status_ = -1;
  static inline std::string run_output_;
};

TEST_F(AnalyseCli, LastFrameByDefaultNextToTheRun) {
  const fs::path out = dir_ / "out" / "small.analysis.h5";
  fs::remove(out);
  const Result r = analyse("");
  ASSERT_EQ(r.status, 0) << r.output;
  EXPECT_TRUE(fs::exists(out));
  EXPECT_FALSE(fs::exists(out.string() + ".tmp"));
  EXPECT_NE(r.output.find("frame 000002  step 300  mu* "), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("wrote " + out.string()), std::string::npos) << r.output;
  const Result c = check(out, "000002");
  EXPECT_EQ(c.status, 0) << c.output;
  EXPECT_NE(c.output.find("OK 000002"), std::string::npos) << c.output;
}

TEST_F(AnalyseCli, AllFramesAndAListOfFrames) {
  const fs::path all = dir_ / "all.h5";
  Result r = analyse("--frames all -o " + all.string());
  ASSERT_EQ(r.status, 0) << r.output;
  for (const char* f :
       {"frame 000000  step 100", "frame 000001  step 200", "frame 000002  step 300"})
    EXPECT_NE(r.output.find(f), std::string::npos) << r.output;
  Result c = check(all, "000000,000001,000002");
  EXPECT_EQ(c.status, 0) << c.output;

  const fs::path some = dir_ / "sub" / "some.h5";  // the folder is created
  r = analyse("--frames 2,0 -o " + some.string());
  ASSERT_EQ(r.status, 0) << r.output;
  c = check(some, "000000,000002");
  EXPECT_EQ(c.status, 0) << c.output;
}

TEST_F(AnalyseCli, UnderMpiRankZeroDoesTheWork) {
  const fs::path out = dir_ / "mpi.h5";
  const Result r =
      shell(kMpi + "-n 2 " + kTalus + " analyse " + run_file().string() + " -o " + out.string());
  ASSERT_EQ(r.status, 0) << r.output;
  const Result c = check(out, "000002");
  EXPECT_EQ(c.status, 0) << c.output;
}

TEST_F(AnalyseCli, MissingOrForeignInputIsBadInput) {
  const fs::path missing = dir_ / "nope" / "absent.h5";
  Result r = shell(kTalus + " analyse " + missing.string());
  EXPECT_EQ(r.status, 2) << r.output;
  EXPECT_NE(r.output.find(missing.string()), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(dir_ / "nope"));

  // Not HDF5 (the XDMF companion), then HDF5 but not a run (an analysis file).
  const fs::path xdmf = dir_ / "out" / "small.xdmf";
  r = shell(kTalus + " analyse " + xdmf.string() + " -o " + (dir_ / "x.h5").string());
  EXPECT_EQ(r.status, 2) << r.output;
  EXPECT_NE(r.output.find(xdmf.string()), std::string::npos) << r.output;
  const fs::path first = dir_ / "first.h5";
  ASSERT_EQ(analyse("-o " + first.string()).status, 0);
  r = shell(kTalus + " analyse " + first.string() + " -o " + (dir_ / "second.h5").string());
  EXPECT_EQ(r.status, 2) << r.output;
  EXPECT_NE(r.output.find("not a valid talus output"), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(dir_ / "second.h5"));

  r = shell(kTalus + " analyse");
  EXPECT_EQ(r.status, 2) << r.output;
}

TEST_F(AnalyseCli, ExistingOutputIsKeptWithoutOverwrite) {
  const fs::path out = dir_ / "keep.h5";
  ASSERT_EQ(analyse("-o " + out.string()).status, 0);
  const std::string before = read_file(out);
  const auto time = fs::last_write_time(out);
  Result r = analyse("--frames all -o " + out.string());
  EXPECT_EQ(r.status, 2) << r.output;
  EXPECT_NE(r.output.find(out.string()), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("--overwrite"), std::string::npos) << r.output;
  EXPECT_EQ(read_file(out), before);
  EXPECT_EQ(fs::last_write_time(out), time);

  r = analyse("--frames all --overwrite -o " + out.string());
  ASSERT_EQ(r.status, 0) << r.output;
  const Result c = check(out, "000000,000001,000002");
  EXPECT_EQ(c.status, 0) << c.output;
}

TEST_F(AnalyseCli, UnknownOrMalformedFramesAreBadInput) {
  const fs::path out = dir_ / "frames.h5";
  Result r = analyse("--frames 99 -o " + out.string());
  EXPECT_EQ(r.status, 2) << r.output;
  EXPECT_NE(r.output.find("no contact snapshot 99"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find(run_file().string()), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(out));
  EXPECT_FALSE(fs::exists(out.string() + ".tmp"));
  for (const char* bad : {"x", "1,,2", "-1", "1,", "last,1"}) {
    r = analyse(std::string("--frames ") + bad + " -o " + out.string());
    EXPECT_EQ(r.status, 2) << bad << "\n" << r.output;
    EXPECT_NE(r.output.find("--frames"), std::string::npos) << r.output;
    EXPECT_FALSE(fs::exists(out));
  }
}

}  // namespace
