#!/usr/bin/python3
"""Tests of tools/talus_h5.py, the one reader of talus's files.

    /usr/bin/python3 tests/tools/test_talus_h5.py [--talus build/release/talus] [-v]

The layout check (with --talus, or $TALUS): the talus binary writes tiny files of every kind
(a prepared periodic sample and its relaxation file, a simple-shear run with its summary and
`talus analyse` file, a biaxial run with its summary, a saved contact problem, its solution
and trace), and every path, attribute and unit that talus_h5 declares must be in them, and
nothing that it does not declare: the declaration and the C++ writers cannot drift apart
without this test failing. Without a binary only the helpers are tested (on synthetic
files) and the layout check is skipped.
"""
import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import unittest

import h5py
import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
TOOLS = os.path.normpath(os.path.join(HERE, "..", "..", "tools"))
sys.dont_write_bytecode = True  # no __pycache__ left in tools/
sys.path.insert(0, TOOLS)
import talus_h5 as T  # noqa: E402

TALUS = os.environ.get("TALUS")

from tiny_scenes import BIAXIAL, SHEAR  # noqa: E402  (the tests' folder is on sys.path)


def talus(*args, cwd):
    r = subprocess.run([TALUS] + list(args), cwd=cwd, capture_output=True, text=True,
                       timeout=600)
    if r.returncode != 0:
        raise AssertionError("talus %s failed (%d):\n%s" % (" ".join(args), r.returncode,
                                                           r.stdout[-2000:] + r.stderr[-2000:]))


def unit(obj):
    u = obj.attrs.get("unit")
    return "" if u is None else T.to_str(u)


# ---- the helpers, on synthetic files ---------------------------------------------------
class Helpers(unittest.TestCase):
    def test_paths(self):
        self.assertEqual(T.observable_path("sweeps"), "observables/sweeps/value")
        self.assertEqual(T.observable_path("gamma", "shear", "step"),
                         "observables/shear/gamma/step")
        self.assertEqual(T.observable_path("stage", "biaxial", None), "observables/biaxial/stage")
        self.assertEqual(T.protocol_path("biaxial"), "observables/biaxial")
        self.assertEqual(T.wall_observable_path("top", "force"),
                         "observables/walls/top/force/value")
        self.assertEqual(T.disk_path("radius"), "particles/disks/radius")
        self.assertEqual(T.disk_path("position", "step"), "particles/disks/position/step")
        self.assertEqual(T.contact_frame_path("000003"), "contacts/frames/000003")
        self.assertEqual(T.summary_group_path("shear"), "summary/shear")
        self.assertEqual(T.analysis_frame_path("000001", "pdf/fn"), "frames/000001/pdf/fn")
        self.assertEqual(T.problem_path("out", "tiny", 5), os.path.join("out", "tiny.problem5.h5"))

    def test_companions(self):
        self.assertEqual(T.summary_path("runs/a/b.h5"), "runs/a/b.summary.json")
        self.assertEqual(T.analysis_path("runs/a/b.h5"), "runs/a/b.analysis.h5")
        self.assertEqual(T.run_of_summary("runs/a/b.summary.json"), "runs/a/b.h5")
        self.assertEqual(T.summary_stem("runs/a/b.summary.json"), "runs/a/b")
        self.assertEqual(T.run_of_summary(T.summary_path("x/y.h5")), "x/y.h5")

    def test_find_and_read_summaries(self):
        with tempfile.TemporaryDirectory() as d:
            for rel in ("b/2.summary.json", "a/z.summary.json", "a/1.summary.json", "top.json",
                        "a/c/x.summary.json"):
                os.makedirs(os.path.dirname(os.path.join(d, rel)) or d, exist_ok=True)
                with open(os.path.join(d, rel), "w") as f:
                    json.dump({"name": rel}, f)
            found = [os.path.relpath(p, d) for p in T.find_summaries(d)]
            self.assertEqual(found, ["a/1.summary.json", "a/z.summary.json",
                                     "a/c/x.summary.json", "b/2.summary.json"])
            self.assertEqual(T.read_summary(os.path.join(d, "a/1.summary.json")),
                             {"name": "a/1.summary.json"})
            with open(os.path.join(d, "bad.summary.json"), "w") as f:
                f.write("{")
            with self.assertRaises(ValueError):
                T.read_summary(os.path.join(d, "bad.summary.json"))

    def test_read_trace(self):
        with tempfile.TemporaryDirectory() as d:
            p = os.path.join(d, "t.csv")
            with open(p, "w") as f:
                f.write(",".join(T.TRACE_COLUMNS) + "\n")
                f.write("p,nlgs,2,1,0,0.5,nan,nan,1e-3,2e-3,3e-3,0\n")
                f.write("p,nlgs,2,2,0,0.75,0.1,0.2,1e-4,2e-4,3e-4,1\n")
            t = T.read_trace(p)
            self.assertEqual(t["method"], "nlgs")
            self.assertEqual(t["ranks"], 2)
            np.testing.assert_array_equal(t["iteration"], [1.0, 2.0])
            np.testing.assert_array_equal(t["seconds"], [0.5, 0.75])
            self.assertTrue(np.isnan(t["impulse_error"][0]))
            self.assertEqual(set(t) - {"method", "ranks"}, set(T.TRACE_NUMBERS))

    def test_declared_names_are_unique_and_consistent(self):
        self.assertEqual(T.PARTICLE_SERIES, tuple(T.DISK_SERIES))
        self.assertEqual(T.CONTACT_FIELDS, tuple(T.CONTACT_UNITS))
        self.assertTrue(set(T.TIMING_OBSERVABLES) <= set(T.RUN_OBSERVABLES))
        for p in T.PROTOCOL_OBSERVABLES:
            self.assertNotIn(p, T.RUN_OBSERVABLES)
            self.assertEqual(len(T.SUMMARY_ATTRS[p]), len(set(T.SUMMARY_ATTRS[p])))
        self.assertEqual(T.TRACE_NUMBERS, T.TRACE_COLUMNS[3:])


# ---- the layout, on files the talus binary writes ----------------------------------------
class Layout(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        if not TALUS:
            raise unittest.SkipTest("no talus binary (--talus or $TALUS)")
        cls.dir = tempfile.mkdtemp(prefix="talus_h5_")
        d = cls.dir
        with open(os.path.join(d, "tiny_shear.toml"), "w") as f:
            f.write(SHEAR % {"dir": d})
        with open(os.path.join(d, "tiny.toml"), "w") as f:
            f.write(BIAXIAL % {"dir": d})
        talus("prepare", "tiny_shear.toml", cwd=d)
        # Contact snapshots every 20 steps with a force window of 8 of them.
        talus("run", "tiny_shear.toml", "-o", "shear", "--set", "output.contacts_average=4e-3",
              cwd=d)
        cls.shear = os.path.join(d, "shear", "tiny_shear.h5")
        talus("analyse", cls.shear, "--frames", "all", cwd=d)
        talus("prepare", "tiny.toml", cwd=d)
        talus("run", "tiny.toml", "-o", "biaxial", cwd=d)
        cls.biaxial = os.path.join(d, "biaxial", "tiny.h5")
        talus("run", "tiny.toml", "-o", "problem", "--set", "solver.steps=6", "--save-problem",
              "5", cwd=d)
        cls.problem = T.problem_path(os.path.join(d, "problem"), "tiny", 5)
        cls.solution = os.path.join(d, "problem", "solution.h5")
        cls.trace = os.path.join(d, "problem", "trace.csv")
        talus("solve", cls.problem, "--save-solution", cls.solution, "--trace", cls.trace,
              cwd=d)

    @classmethod
    def tearDownClass(cls):
        shutil.rmtree(cls.dir, ignore_errors=True)

    def assertNames(self, found, declared, where):
        """found (an iterable of names) is exactly the declared set."""
        found, declared = set(found), set(declared)
        self.assertEqual(found - declared, set(), "%s: written but not declared" % where)
        self.assertEqual(declared - found, set(), "%s: declared but not written" % where)

    def assertUnitAttribute(self, obj):
        """The units module's `unit`: a scalar variable-length ASCII string, when there is one."""
        if "unit" not in obj.attrs:
            return
        a = obj.attrs.get_id("unit")
        info = h5py.check_string_dtype(a.dtype)
        self.assertIsNotNone(info, obj.name)
        self.assertIsNone(info.length, obj.name + ": unit is not a variable-length string")
        self.assertEqual(info.encoding, "ascii", obj.name)
        self.assertEqual(a.shape, (), obj.name)

    def check_series(self, f, path, declared_unit):
        for part in T.SERIES_PARTS:
            self.assertIn(path + "/" + part, f)
        self.assertEqual(unit(f[path + "/value"]), declared_unit, path)
        self.assertEqual(unit(f[path + "/time"]), "s", path)
        self.assertUnitAttribute(f[path + "/value"])
        self.assertUnitAttribute(f[path + "/time"])

    def check_h5md_1_1(self, f, path):
        """The H5MD 1.1 items: the units module, species, the contacts in connectivity."""
        self.assertNames(f[T.H5MD_MODULES], [T.UNITS_MODULE.split("/")[-1]], T.H5MD_MODULES)
        units = f[T.UNITS_MODULE]
        self.assertNames(units.attrs, ("version", "system"), T.UNITS_MODULE)
        self.assertEqual(tuple(units.attrs["version"]), T.UNITS_MODULE_VERSION)
        self.assertEqual(units.attrs.get_id("version").dtype.kind, "i")
        self.assertEqual(T.to_str(units.attrs["system"]), T.UNIT_SYSTEM)
        self.assertIsNone(h5py.check_string_dtype(units.attrs.get_id("system").dtype).length)
        # species: the material index under the standard's name (one dataset, two links)
        species, material = f[T.disk_path(T.SPECIES)], f[T.disk_path("material")]
        where = [(lambda i: getattr(i, "token", None) or i.addr)(h5py.h5o.get_info(d.id))
                 for d in (species, material)]
        self.assertEqual(where[0], where[1], "species is not a hard link to material")
        self.assertEqual(species.dtype.kind, "i")
        n = f[T.disk_path("radius")].shape[0]
        self.assertEqual(species.shape, (n,))
        # connectivity: one row of disk-disk pairs per contact snapshot
        self.assertNames(f[T.CONNECTIVITY], [T.CONTACT_PAIRS.split("/")[-1]], T.CONNECTIVITY)
        g = f[T.CONTACT_PAIRS]
        self.assertNames(g, T.SERIES_PARTS, T.CONTACT_PAIRS)
        self.assertNames(g.attrs, T.CONTACT_PAIRS_ATTRS, T.CONTACT_PAIRS)
        self.assertEqual(f[g.attrs["particles_group"]].name, "/" + T.DISKS)
        self.assertEqual(unit(g["time"]), "s")
        self.assertUnitAttribute(g["time"])
        frames = sorted(f[T.CONTACT_FRAMES])
        value = g["value"]
        self.assertEqual(value.dtype.kind, "i")
        self.assertEqual(value.shape[0], len(frames), path)
        self.assertEqual(value.shape[2], 2)
        self.assertEqual(value.fillvalue, T.PAIR_FILL)
        widest = 0
        for k, name in enumerate(frames):
            c = f[T.contact_frame_path(name)]
            self.assertEqual(int(g["step"][k]), int(c.attrs["step"]), name)
            self.assertEqual(float(g["time"][k]), float(c.attrs["time"]), name)
            disk = c["body_j"][...] >= 0
            want = np.stack([c["body_i"][...][disk], c["body_j"][...][disk]], axis=1)
            rows = value[k]
            np.testing.assert_array_equal(rows[:len(want)], want, name)
            np.testing.assert_array_equal(rows[len(want):], T.PAIR_FILL, name)
            widest = max(widest, len(want))
        self.assertEqual(value.shape[1], widest)
        self.assertGreater(widest, 0, path)
        with T.Run(path) as run:
            self.assertEqual(run.contact_pairs(-1).shape[1], 2)

    def check_run(self, path, protocol):
        with T.open_file(path) as f:
            self.assertNames(f.attrs, T.RUN_ATTRS, path)
            self.assertEqual(int(f.attrs["talus_completed"]), 1, path)
            self.assertEqual(T.to_str(f.attrs["talus_stop_reason"]), "completed", path)
            # h5md
            self.assertIn(T.H5MD, f)
            for g in T.H5MD_GROUPS:
                self.assertIn("name", f[g].attrs, g)
            # disks
            self.assertNames(f[T.DISKS], list(T.DISK_SERIES) + list(T.DISK_STATIC) + ["box"],
                             T.DISKS)
            for name, u in T.DISK_SERIES.items():
                self.check_series(f, T.disk_path(name), u)
            for name, u in T.DISK_STATIC.items():
                self.assertEqual(unit(f[T.disk_path(name)]), u, name)
                self.assertUnitAttribute(f[T.disk_path(name)])
            self.check_h5md_1_1(f, path)
            self.assertEqual(T.BOX, T.DISKS + "/box")
            # contacts
            self.assertNames(f[T.CONTACTS], [T.CONTACT_FRAMES.split("/")[-1]], T.CONTACTS)
            frames = f[T.CONTACT_FRAMES]
            self.assertGreater(len(frames), 0)
            windowed = 0
            for name in frames:
                g = f[T.contact_frame_path(name)]
                w = "force_mean" in g
                windowed += w
                self.assertNames(g, T.CONTACT_FIELDS + (tuple(T.CONTACT_WINDOW_UNITS) if w else ()),
                                 g.name)
                self.assertNames(g.attrs, T.CONTACT_FRAME_ATTRS + (T.CONTACT_WINDOW_ATTRS if w else ()),
                                 g.name)
                units = dict(T.CONTACT_UNITS, **(T.CONTACT_WINDOW_UNITS if w else {}))
                for field, u in units.items():
                    self.assertEqual(unit(g[field]), u, g.name + "/" + field)
                    self.assertUnitAttribute(g[field])
            # The shear run has a force window (setUpClass), the biaxial run none.
            self.assertEqual(windowed > 0, protocol == "shear", path)
            # observables
            obs = f[T.OBSERVABLES]
            self.assertNames([n for n in obs if n not in ("walls", protocol)],
                             T.RUN_OBSERVABLES, T.OBSERVABLES)
            for name, u in T.RUN_OBSERVABLES.items():
                self.check_series(f, T.observable_path(name, part=None), u)
            walls = T.to_str(f[T.PARAMETERS].attrs["wall_names"])
            self.assertNames(f[T.WALL_OBSERVABLES], walls, T.WALL_OBSERVABLES)
            for w in walls:
                for q, u in T.WALL_QUANTITIES.items():
                    self.check_series(f, T.wall_observable_path(w, q, None), u)
            self.assertNames(f[T.protocol_path(protocol)], T.PROTOCOL_OBSERVABLES[protocol],
                             T.protocol_path(protocol))
            for name, u in T.PROTOCOL_OBSERVABLES[protocol].items():
                self.check_series(f, T.observable_path(name, protocol, None), u)
            # summary
            self.assertNames(f[T.SUMMARY], [protocol], T.SUMMARY)
            self.assertNames(f[T.summary_group_path(protocol)].attrs, T.SUMMARY_ATTRS[protocol],
                             T.summary_group_path(protocol))
            # parameters
            self.assertNames(f[T.PARAMETERS].attrs, T.PARAMETER_ATTRS, T.PARAMETERS)
            self.assertNames(f[T.PARAMETERS], ["scene", "build", "walls"], T.PARAMETERS)
            self.assertIsInstance(f[T.SCENE], h5py.Dataset)
            self.assertNames(f[T.BUILD].attrs, T.BUILD_ATTRS, T.BUILD)
            self.assertNames(f[T.WALL_GEOMETRY], walls, T.WALL_GEOMETRY)
            # the XDMF companion's views: one group per frame, each view frame k's row
            n_frames = f[T.disk_path("position", "step")].shape[0]
            self.assertNames(f[T.XDMF], [T.XDMF_FRAMES.split("/")[-1]], T.XDMF)
            self.assertNames(["%s/%s" % (T.XDMF_FRAMES, k) for k in f[T.XDMF_FRAMES]],
                             [T.xdmf_frame_path(k) for k in range(n_frames)], T.XDMF_FRAMES)
            for k in (0, n_frames - 1):
                for view, (series, column, u) in T.XDMF_VIEWS.items():
                    d = f[T.xdmf_view_path(k, view)]
                    self.assertTrue(d.is_virtual, d.name)
                    self.assertEqual(unit(d), u, d.name)
                    row = f[T.disk_path(series, "value")][k]
                    np.testing.assert_array_equal(d[...], row if column is None else
                                                  row[:, column], d.name)
                self.assertNames(f[T.xdmf_frame_path(k)], T.XDMF_VIEWS, T.xdmf_frame_path(k))
            self.assertNames(f, [T.H5MD, T.PARTICLES, T.CONTACTS, T.CONNECTIVITY, T.OBSERVABLES,
                                 T.SUMMARY, T.PARAMETERS, T.XDMF], path)
            self.assertNames(f[T.H5MD], [g.split("/")[-1] for g in T.H5MD_GROUPS]
                             + [T.H5MD_MODULES.split("/")[-1]], T.H5MD)
        # the summary next to it
        s = T.read_summary(T.summary_path(path))
        missing = [k for k in T.SUMMARY_KEYS[protocol] if k not in s]
        self.assertEqual(missing, [], T.summary_path(path))
        self.assertEqual(T.run_of_summary(T.summary_path(path)), path)

    def test_shear_run(self):
        self.check_run(self.shear, "shear")
        with T.open_file(self.shear) as f:
            self.assertIn(T.BOX_EDGES, f)  # periodic
            self.assertIn("x_range", f[T.BOX].attrs)

    def test_biaxial_run(self):
        self.check_run(self.biaxial, "biaxial")
        with T.open_file(self.biaxial) as f:
            self.assertNotIn(T.BOX_EDGES, f)

    def test_reader_on_a_run(self):
        with T.Run(self.shear) as run:
            self.assertGreater(run.n_frames, 0)
            self.assertEqual(set(run.frame(-1)) - {"index", "step", "time"},
                             set(T.PARTICLE_SERIES))
            self.assertEqual(set(run.observables()), set(T.RUN_OBSERVABLES))
            self.assertEqual(set(run.contacts(-1)) - {"step", "time"} - set(T.CONTACT_WINDOW_UNITS)
                             - set(T.CONTACT_WINDOW_ATTRS), set(T.CONTACT_FIELDS))
            self.assertEqual(set(run.wall_observables()), set(run.walls()))

    def test_analysis_file(self):
        path = T.analysis_path(self.shear)
        with T.open_file(path) as f:
            self.assertNames(f.attrs, T.ANALYSIS_ATTRS, path)
            self.assertNames(f, [T.ANALYSIS_FRAMES], path)
            frames = f[T.ANALYSIS_FRAMES]
            self.assertGreater(len(frames), 0)
            for name in frames:
                g = f[T.analysis_frame_path(name)]
                written = set()
                g.visit(written.add)
                groups = {n for n in written if isinstance(g[n], h5py.Group)}
                self.assertNames(groups | {"", "pdf"}, list(T.ANALYSIS_FRAME) + ["pdf"], g.name)
                for group, (attrs, datasets) in T.ANALYSIS_FRAME.items():
                    h = f[T.analysis_frame_path(name, group)]
                    self.assertNames(h.attrs, attrs, h.name)
                    own = [n for n in h if isinstance(h[n], h5py.Dataset)]
                    self.assertNames(own, datasets, h.name)
                    for n in own:
                        declared = T.ANALYSIS_UNITS.get((group + "/" if group else "") + n, "")
                        self.assertIn(unit(h[n]), ("", declared), h.name + "/" + n)

    def test_sample_files(self):
        for stem, periodic in (("tiny_shear", 1), ("tiny", 0)):
            path = os.path.join(self.dir, "prepared", stem + ".sample.h5")
            with T.open_file(path) as f:
                self.assertNames(f.attrs, T.SAMPLE_ATTRS, path)
                self.assertNames(f, T.SAMPLE_DATASETS, path)
                self.assertEqual(T.to_str(f.attrs["format"]), T.SAMPLE_FORMAT)
                self.assertEqual(int(f.attrs["periodic"]), periodic)
                for n, u in T.SAMPLE_DATASETS.items():
                    self.assertEqual(unit(f[n]), u, n)
            relax = os.path.join(self.dir, "prepared", stem + ".sample" + T.RELAX_SUFFIX)
            with T.open_file(relax) as f:
                self.assertNames(f[T.protocol_path("preparation")],
                                 T.PROTOCOL_OBSERVABLES["preparation"], relax)
                for name, u in T.PROTOCOL_OBSERVABLES["preparation"].items():
                    self.check_series(f, T.observable_path(name, "preparation", None), u)
                self.assertNames(f[T.summary_group_path("preparation")].attrs,
                                 T.SUMMARY_ATTRS["preparation"], relax)

    def test_problem_solution_trace(self):
        with T.open_file(self.problem) as f:
            self.assertNames(f.attrs, T.PROBLEM_ATTRS, self.problem)
            self.assertNames(f, T.PROBLEM_DATASETS, self.problem)
            self.assertEqual(T.to_str(f.attrs["format"]), T.PROBLEM_FORMAT)
            self.assertEqual(int(f.attrs["step"]), 5)
        with T.open_file(self.solution) as f:
            self.assertNames(f.attrs, T.SOLUTION_ATTRS, self.solution)
            self.assertNames(f, T.SOLUTION_DATASETS, self.solution)
            self.assertEqual(T.to_str(f.attrs["format"]), T.SOLUTION_FORMAT)
        with open(self.trace) as fh:
            self.assertEqual(tuple(fh.readline().strip().split(",")), T.TRACE_COLUMNS)
        t = T.read_trace(self.trace)
        self.assertEqual(t["method"], "nlgs")
        self.assertEqual(t["ranks"], 1)
        self.assertGreater(len(t["iteration"]), 0)


if __name__ == "__main__":
    ap = argparse.ArgumentParser(add_help=False)
    ap.add_argument("--talus")
    a, rest = ap.parse_known_args()
    if a.talus:
        TALUS = os.path.abspath(a.talus)
    unittest.main(argv=[sys.argv[0]] + rest)
