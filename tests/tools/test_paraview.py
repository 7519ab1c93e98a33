#!/usr/bin/python3
"""ParaView opens talus's output: every XDMF reader, every frame's arrays and times.

    /usr/bin/python3 tests/tools/test_paraview.py --talus build/release/talus [--mpiexec mpiexec]
                                                  [--keep DIR] [-v]

The talus binary prepares a tiny biaxial sample (`talus prepare`: its relaxation file
<sample>.relax.h5 and .xdmf) and runs the test on it on 2 MPI ranks (with --mpiexec; else on
one). Each .xdmf is then opened in `pvpython` (ParaView's Python) with each of the three
readers ParaView 5.11 offers for it, Xdmf3ReaderS, Xdmf3ReaderT and the legacy XDMFReader,
each in its own process with a timeout, so that a reader that crashes (as the Xdmf3 readers
did on the HyperSlab DataItems of earlier files) fails this test and not the suite. For each
reader, at the first and the last time step: the reader's times are the frames' times of the
HDF5 file, the grid has one point (and one vertex cell) per disk at the frame's positions, its
point arrays are radius, material, vx, vy, angle and omega, each with the file's values (and
the radius range), and the reader reports no error; the last frame is rendered to a PNG
(points coloured by vx), which must not be blank. `tools/check_output.py` must find both files
valid too.

pvpython needs an X display to render: $DISPLAY, or a private Xvfb that the test starts and
stops (Debian's paraview has no offscreen-only build). Exit 77 (ctest's SKIP_RETURN_CODE) with the
reason when pvpython is missing, or when there is no display to render on (the readers are
then still checked); tools/setup.sh installs paraview, python3-paraview and xvfb.
"""
import argparse
import json
import os
import re
import select
import shutil
import subprocess
import sys
import tempfile
import time

HERE = os.path.dirname(os.path.abspath(__file__))
TOOLS = os.path.normpath(os.path.join(HERE, "..", "..", "tools"))
READERS = ("Xdmf3ReaderS", "Xdmf3ReaderT", "XDMFReader")
ARRAYS = ("radius", "material", "vx", "vy", "angle", "omega")
SKIP = 77
PV_TIMEOUT = 60  # s, per reader: a hung reader fails too

from tiny_scenes import BIAXIAL as SCENE  # noqa: E402  (shared with test_talus_h5.py)


# ---- inside pvpython: open one file with one reader, report what it read ----------------
def in_paraview(reader_name, xdmf, out_json, png):
    import paraview.simple as pvs

    ctor = getattr(pvs, reader_name)
    reader = ctor(FileNames=[xdmf]) if reader_name == "XDMFReader" else ctor(FileName=[xdmf])
    reader.UpdatePipelineInformation()
    times = [float(t) for t in reader.TimestepValues]
    report = {"times": times, "frames": []}

    def leaves(d):
        if d.IsA("vtkCompositeDataSet"):
            it = d.NewIterator()
            it.InitTraversal()
            while not it.IsDoneWithTraversal():
                yield from leaves(it.GetCurrentDataObject())
                it.GoToNextItem()
        else:
            yield d

    if png and times:
        view = pvs.GetActiveViewOrCreate("RenderView")
        view.ViewSize = [400, 400]
        view.OrientationAxesVisibility = 0
        view.ViewTime = times[-1]
        shown = pvs.Show(reader, view)
        shown.SetRepresentationType("Points")
        shown.PointSize = 6
        pvs.ColorBy(shown, ("POINTS", "vx"))
        view.ResetCamera()
        pvs.Render(view)
        pvs.SaveScreenshot(png, view, ImageResolution=[400, 400])
        # The view goes before the reads below: left alive, its GLX context fails (under
        # Mesa's GLX, GLXBadContext) when the process ends.
        pvs.Delete(shown)
        pvs.Delete(view)
        del shown, view
    for t in (times[0], times[-1]) if times else ():
        reader.UpdatePipeline(t)
        blocks = []
        # pvpython's built-in server: the reader's own output (no Fetch needed)
        for d in leaves(reader.GetClientSideObject().GetOutputDataObject(0)):
            pd = d.GetPointData()
            arrays = {}
            for i in range(pd.GetNumberOfArrays()):
                a = pd.GetArray(i)
                arrays[pd.GetArrayName(i)] = {
                    "components": a.GetNumberOfComponents(),
                    "range": list(a.GetRange()),
                    "values": [a.GetTuple(k)[0] for k in range(a.GetNumberOfTuples())]}
            blocks.append({"class": d.GetClassName(), "points": d.GetNumberOfPoints(),
                           "cells": d.GetNumberOfCells(),
                           "xyz": [list(d.GetPoint(k)) for k in range(d.GetNumberOfPoints())],
                           "arrays": arrays})
        report["frames"].append({"time": t, "blocks": blocks})
    with open(out_json, "w") as f:
        json.dump(report, f)


# ---- the test, with Debian's python3 ------------------------------------------------------
class Failure(Exception):
    pass


def run(cmd, cwd, timeout=300):
    r = subprocess.run(cmd, cwd=cwd, capture_output=True, text=True, timeout=timeout)
    if r.returncode != 0:
        raise Failure("%s failed (%d):\n%s" % (" ".join(cmd), r.returncode,
                                              (r.stdout + r.stderr)[-3000:]))
    return r


class Display:
    """An X display for pvpython: $DISPLAY, else a private Xvfb of this test (started with
    -displayfd, so that the server itself takes a free display number: no race with another
    Xvfb; and -noreset: by default an X server resets when its last client leaves, and a
    pvpython connecting during the reset aborts with "bad X server connection", as about one
    run in eight did under xvfb-run), else none (`display` None)."""

    def __init__(self):
        self.display, self.server = os.environ.get("DISPLAY"), None
        xvfb = shutil.which("Xvfb")
        if self.display or not xvfb:
            return
        read_end, write_end = os.pipe()
        self.server = subprocess.Popen(
            [xvfb, "-displayfd", str(write_end), "-screen", "0", "1024x768x24", "-nolisten",
             "tcp", "-noreset"],
            pass_fds=(write_end,), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        os.close(write_end)
        number = b""
        deadline = time.monotonic() + 30
        while not number.endswith(b"\n") and time.monotonic() < deadline:
            ready, _, _ = select.select([read_end], [], [], 1.0)
            if ready:
                chunk = os.read(read_end, 16)
                if not chunk:
                    break
                number += chunk
        os.close(read_end)
        if not number.strip().isdigit():
            self.close()
            raise Failure("Xvfb did not start (display number %r)" % number)
        self.display = ":" + number.strip().decode()

    def env(self):
        return dict(os.environ, DISPLAY=self.display)

    def close(self):
        if self.server is not None:
            self.server.terminate()
            try:
                self.server.wait(timeout=10)
            except subprocess.TimeoutExpired:
                self.server.kill()
                self.server.wait()
            self.server = None


def frames_of(h5):
    """What the readers must show: the file's frames (times, positions, arrays)."""
    import h5py
    import numpy as np
    sys.path.insert(0, TOOLS)
    import talus_h5 as T
    with h5py.File(h5, "r") as f:
        p = T.disk_path
        return {"times": f[p("position", "time")][...],
                "position": f[p("position", "value")][...],
                "velocity": f[p("velocity", "value")][...],
                "angle": f[p("angle", "value")][...],
                "omega": f[p("omega", "value")][...],
                "radius": f[p("radius")][...],
                "material": f[p("material")][...].astype(np.float64)}


def check_reader(report, want, label):
    """Raises Failure unless the reader's report shows the file's frames."""
    import numpy as np
    times = np.array(report["times"])
    if times.shape != want["times"].shape or not np.allclose(times, want["times"], rtol=1e-12,
                                                             atol=1e-15):
        raise Failure("%s: times %s, the file's %s" % (label, times, want["times"]))
    n = want["radius"].shape[0]
    for frame, k in zip(report["frames"], (0, len(times) - 1)):
        where = "%s at t = %g (frame %d)" % (label, frame["time"], k)
        if len(frame["blocks"]) != 1:
            raise Failure("%s: %d blocks, expected 1 (the disks)" % (where, len(frame["blocks"])))
        b = frame["blocks"][0]
        if b["points"] != n or b["cells"] != n:
            raise Failure("%s: %d points and %d cells for %d disks" %
                          (where, b["points"], b["cells"], n))
        if sorted(b["arrays"]) != sorted(ARRAYS):
            raise Failure("%s: point arrays %s, expected %s" % (where, sorted(b["arrays"]),
                                                               sorted(ARRAYS)))
        xyz = np.array(b["xyz"])
        if not np.array_equal(xyz[:, :2], want["position"][k]) or np.any(xyz[:, 2] != 0):
            raise Failure("%s: the points are not the frame's positions" % where)
        a = b["arrays"]
        expected = {"radius": want["radius"], "material": want["material"],
                    "vx": want["velocity"][k][:, 0], "vy": want["velocity"][k][:, 1],
                    "angle": want["angle"][k], "omega": want["omega"][k]}
        for name, values in expected.items():
            if a[name]["components"] != 1 or not np.array_equal(a[name]["values"], values):
                raise Failure("%s: %s differs from the file's (range %s, the file's [%g, %g])" %
                              (where, name, a[name]["range"], values.min(), values.max()))
        if not np.allclose(a["radius"]["range"], [want["radius"].min(), want["radius"].max()],
                           rtol=1e-12, atol=0):
            raise Failure("%s: radius range %s" % (where, a["radius"]["range"]))


def check_png(png, label):
    import matplotlib.image
    import numpy as np
    if not os.path.exists(png):
        raise Failure("%s: no PNG written" % label)
    img = matplotlib.image.imread(png)[..., :3]
    background = img[0, 0]
    drawn = np.any(np.abs(img - background) > 0.1, axis=-1).mean()
    if drawn < 1e-3:
        raise Failure("%s: the PNG is blank (%.2g%% of the pixels drawn)" % (label, 100 * drawn))
    return drawn


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--talus", default=os.environ.get("TALUS"), help="the talus binary")
    ap.add_argument("--mpiexec", help="run the biaxial test on 2 ranks through this mpiexec")
    ap.add_argument("--keep", help="write the files to DIR and keep them")
    ap.add_argument("--pvpython", default=os.environ.get("PVPYTHON") or shutil.which("pvpython"))
    ap.add_argument("-v", "--verbose", action="store_true")
    ap.add_argument("--in-paraview", nargs=4, metavar=("READER", "XDMF", "JSON", "PNG"),
                    help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.in_paraview:
        reader, xdmf, out, png = args.in_paraview
        in_paraview(reader, xdmf, out, None if png == "-" else png)
        return 0
    if not args.pvpython:
        print("SKIP: pvpython not found: ParaView's readers cannot be tested "
              "(Debian: apt-get install paraview python3-paraview xvfb; tools/setup.sh does)")
        return SKIP
    if not args.talus:
        print("test_paraview: needs --talus (or $TALUS)", file=sys.stderr)
        return 2
    talus = os.path.abspath(args.talus)
    start = time.monotonic()
    d = args.keep or tempfile.mkdtemp(prefix="talus_paraview_")
    os.makedirs(d, exist_ok=True)
    display = None
    try:
        display = Display()
        render = display.display is not None
        with open(os.path.join(d, "tiny.toml"), "w") as f:
            f.write(SCENE % {"dir": d})
        run([talus, "prepare", "tiny.toml", "--overwrite"], cwd=d)
        ranks = [args.mpiexec, "-n", "2", "--oversubscribe"] if args.mpiexec else []
        run(ranks + [talus, "run", "tiny.toml", "-o", "run", "--overwrite"], cwd=d)
        files = [os.path.join(d, "prepared", "tiny.sample.relax.h5"),
                 os.path.join(d, "run", "tiny.h5")]
        for h5 in files:
            want = frames_of(h5)
            xdmf = os.path.splitext(h5)[0] + ".xdmf"
            for reader in READERS:
                label = "%s with %s" % (os.path.basename(xdmf), reader)
                out = os.path.join(d, "%s.%s.json" % (os.path.basename(h5), reader))
                png = os.path.join(d, "%s.%s.png" % (os.path.basename(h5), reader))
                cmd = [args.pvpython, os.path.abspath(__file__),
                       "--in-paraview", reader, xdmf, out, png if render else "-"]
                t0 = time.monotonic()
                try:
                    r = subprocess.run(cmd, capture_output=True, text=True, cwd=d,
                                       timeout=PV_TIMEOUT, env=display.env() if render else None)
                except subprocess.TimeoutExpired:
                    raise Failure("%s: pvpython did not finish in %d s" % (label, PV_TIMEOUT))
                # without the frames of a stack trace: the reader's own messages
                log = "\n".join(line for line in (r.stdout + r.stderr).splitlines()
                                 if not re.match(r"\s*\d+\s+0x", line))[-3000:]
                if r.returncode != 0:
                    raise Failure("%s: pvpython failed (status %d%s):\n%s" % (
                        label, r.returncode, ", a segmentation fault" if r.returncode in (
                            -11, 139) else "", log))
                for bad in ("Skipping unrecognized array type", "ERR|"):
                    if bad in r.stderr:
                        raise Failure("%s: the reader reports an error:\n%s" % (label, log))
                with open(out) as f:
                    check_reader(json.load(f), want, label)
                drawn = check_png(png, label) if render else None
                if args.verbose:
                    print("%s: %d times, %d disks%s, %.1f s" % (
                        label, len(want["times"]), want["radius"].shape[0],
                        "" if drawn is None else ", PNG %.1f%% drawn" % (100 * drawn),
                        time.monotonic() - t0))
        # and tools/check_output.py, which knows what the readers need, agrees
        for h5 in files:
            r = subprocess.run(["/usr/bin/python3", os.path.join(TOOLS, "check_output.py"), h5],
                               capture_output=True, text=True, timeout=120)
            if r.returncode != 0:
                raise Failure("check_output.py %s:\n%s" % (h5, (r.stdout + r.stderr)[-3000:]))
    except Failure as e:
        print("FAIL: %s" % e, file=sys.stderr)
        return 1
    finally:
        if display is not None:
            display.close()
        if not args.keep:
            shutil.rmtree(d, ignore_errors=True)
    took = time.monotonic() - start
    if not render:
        print("SKIP: the readers load both files, but no display to render on ($DISPLAY unset, "
              "no Xvfb: apt-get install xvfb) (%.1f s)" % took)
        return SKIP
    print("ok: %d files x %d readers (%s), every array and time; PNGs rendered (%.1f s)" %
          (len(files), len(READERS), ", ".join(READERS), took))
    return 0


if __name__ == "__main__":
    sys.exit(main())
