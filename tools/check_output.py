#!/usr/bin/python3
"""Validates a talus output file (H5MD 1.1 layout, docs/output.md) and its XDMF companion,
and prints a summary. Exit status 0 when valid, 1 when not, 2 on bad usage.

    /usr/bin/python3 tools/check_output.py RUN.h5 [--no-xdmf]
"""
import argparse
import os
import sys
import xml.etree.ElementTree as ET

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import talus_h5  # noqa: E402

# The run's observables (docs/output.md), the timings left out as before.
OBSERVABLES = tuple(n for n in talus_h5.RUN_OBSERVABLES if n not in talus_h5.TIMING_OBSERVABLES)
DISKS, BOX, CONTACT_FRAMES = talus_h5.DISKS, talus_h5.BOX, talus_h5.CONTACT_FRAMES
disk_path = talus_h5.disk_path


class Checker:
    def __init__(self, run):
        self.run = run
        self.f = run.file
        self.errors = []

    def err(self, msg):
        self.errors.append(msg)

    def need(self, path, kind=None):
        if path not in self.f:
            self.err("missing " + path)
            return None
        obj = self.f[path]
        if kind == "group" and not isinstance(obj, talus_h5.h5py.Group):
            self.err(path + " is not a group")
        if kind == "dataset" and not isinstance(obj, talus_h5.h5py.Dataset):
            self.err(path + " is not a dataset")
        return obj

    def series(self, path, inner_shape):
        """A H5MD time series: step, time, value with value.shape[1:] == inner_shape."""
        g = self.need(path, "group")
        if g is None:
            return 0
        for name in talus_h5.SERIES_PARTS:
            if name not in g:
                self.err("missing %s/%s" % (path, name))
                return 0
        n = g["step"].shape[0]
        if g["time"].shape != (n,):
            self.err("%s/time has shape %s, expected (%d,)" % (path, g["time"].shape, n))
        if g["value"].shape[0] != n or tuple(g["value"].shape[1:]) != tuple(inner_shape):
            self.err("%s/value has shape %s, expected (%d, %s)" %
                     (path, g["value"].shape, n, inner_shape))
        if g["step"].dtype.kind != "i":
            self.err(path + "/step is not an integer dataset")
        if n > 1 and np.any(np.diff(g["step"][...]) < 0):
            self.err(path + "/step is not increasing")
        return n

    def check(self):
        f = self.f
        h5md = self.need(talus_h5.H5MD, "group")
        if h5md is not None:
            if list(h5md.attrs.get("version", [])) != [1, 1]:
                self.err("%s/version is not [1, 1]" % talus_h5.H5MD)
            for g in talus_h5.H5MD_GROUPS:
                if g not in f or "name" not in f[g].attrs:
                    self.err("missing %s with a name" % g)
        box = self.need(BOX, "group")
        if box is not None:
            if int(box.attrs.get("dimension", 0)) != 2:
                self.err("%s: dimension is not 2" % BOX)
            boundary = talus_h5.to_str(box.attrs.get("boundary", np.array([])))
            if len(boundary) != 2 or any(b not in ("periodic", "none") for b in boundary):
                self.err("%s: bad boundary %s" % (BOX, boundary))
            elif "periodic" in boundary and "edges" not in box:
                self.err("%s: periodic without edges" % BOX)
        n = self.run.n_disks
        self.n_frames = 0
        if disk_path("position") in f:
            self.n_frames = self.series(disk_path("position"), (n, 2))
            for name, shape in (("velocity", (n, 2)), ("angle", (n,)), ("omega", (n,))):
                if self.series(disk_path(name), shape) != self.n_frames:
                    self.err("%s has a different number of frames" % disk_path(name))
        for name in talus_h5.DISK_STATIC:
            d = f.get(disk_path(name))
            if d is not None and d.shape != (n,):
                self.err("%s has shape %s, expected (%d,)" % (disk_path(name), d.shape, n))
        if disk_path("id") in f and n > 0:
            if not np.array_equal(f[disk_path("id")][...], np.arange(n)):
                self.err("%s is not 0..N-1 (rows are global ids)" % disk_path("id"))
        if disk_path("radius") in f and n > 0 and np.any(f[disk_path("radius")][...] <= 0):
            self.err("%s has non-positive values" % disk_path("radius"))
        # contacts
        self.need(CONTACT_FRAMES, "group")
        self.n_contacts_last = None
        for name in self.run.contact_frames():
            where = talus_h5.contact_frame_path(name)
            g = f[where]
            if any(a not in g.attrs for a in talus_h5.CONTACT_FRAME_ATTRS):
                self.err("%s lacks step/time attributes" % where)
            m = g["body_i"].shape[0] if "body_i" in g else -1
            widths = {"body_i": (), "body_j": (), "point": (2,), "normal": (2,),
                      "impulse": (3,), "force": (2,), "moment": (), "gap": (), "bond": ()}
            for field, w in widths.items():
                if field not in g:
                    self.err("missing %s/%s" % (where, field))
                elif g[field].shape != (m,) + w:
                    self.err("%s/%s has shape %s" % (where, field, g[field].shape))
            if m > 0 and "body_i" in g and "body_j" in g:
                bi, bj = g["body_i"][...], g["body_j"][...]
                if np.any(bi < 0) or np.any(bi >= max(n, 1)) or np.any(bj >= max(n, 1)):
                    self.err("%s: body ids out of range" % where)
            self.n_contacts_last = m
        # observables
        self.n_rows = 0
        if (self.need(talus_h5.OBSERVABLES, "group") is not None
                and len(f[talus_h5.OBSERVABLES]) > 0):
            rows = set()
            for name in OBSERVABLES:
                rows.add(self.series(talus_h5.observable_path(name, part=None), ()))
            for wname in f.get(talus_h5.WALL_OBSERVABLES, {}):
                for q in talus_h5.WALL_QUANTITIES:
                    rows.add(self.series(talus_h5.wall_observable_path(wname, q, None), (2,)))
            if len(rows) != 1:
                self.err("observables have different row counts: %s" % sorted(rows))
            self.n_rows = max(rows) if rows else 0
        p = self.need(talus_h5.PARAMETERS, "group")
        if p is not None:
            self.need(talus_h5.SCENE, "dataset")
            for a in ("scene_file", "command_line", "kernel", "materials"):
                if a not in p.attrs:
                    self.err("%s lacks attribute %s" % (talus_h5.PARAMETERS, a))
            if talus_h5.BUILD not in f:
                self.err("missing " + talus_h5.BUILD)
        return not self.errors

    # ---- XDMF ------------------------------------------------------------------------
    def check_xdmf(self, xdmf_path):
        try:
            root = ET.parse(xdmf_path).getroot()
        except ET.ParseError as e:
            self.err("%s: not well-formed XML: %s" % (xdmf_path, e))
            return 0
        base = os.path.dirname(os.path.abspath(xdmf_path))
        h5_name = os.path.abspath(self.run.path)

        def dims_of(item):
            return tuple(int(x) for x in item.get("Dimensions", "").split())

        def hdf_dataset(item):
            fname, _, dpath = (item.text or "").strip().partition(":")
            if os.path.abspath(os.path.join(base, fname)) != h5_name:
                self.err("XDMF refers to %s, not to %s" % (fname, self.run.path))
                return None
            if dpath not in self.f:
                self.err("XDMF refers to missing dataset " + dpath)
                return None
            d = self.f[dpath]
            if tuple(d.shape) != dims_of(item):
                self.err("XDMF declares %s as %s, the file has %s" %
                         (dpath, dims_of(item), d.shape))
            return d

        def check_item(item):
            if item.get("ItemType") == "HyperSlab":
                kids = item.findall("DataItem")
                if len(kids) != 2:
                    self.err("HyperSlab DataItem needs 2 children")
                    return
                sel = np.array(kids[0].text.split(), dtype=np.int64).reshape(dims_of(kids[0]))
                d = hdf_dataset(kids[1])
                if d is None:
                    return
                start, stride, count = sel
                if len(start) != d.ndim:
                    self.err("HyperSlab rank differs from the dataset's")
                    return
                if np.any(start + (count - 1) * stride >= np.array(d.shape)):
                    self.err("HyperSlab out of bounds of " + kids[1].text.strip())
                if tuple(count) != dims_of(item):
                    self.err("HyperSlab Dimensions %s differ from its count %s" %
                             (dims_of(item), tuple(count)))
            elif item.get("Format") == "HDF":
                hdf_dataset(item)

        grids = root.findall(".//Grid[@GridType='Uniform']")
        n = self.run.n_disks
        times = self.f[disk_path("position", "time")][...] if self.n_frames else []
        if len(grids) != self.n_frames:
            self.err("XDMF has %d grids for %d frames" % (len(grids), self.n_frames))
        for k, g in enumerate(grids):
            t = g.find("Time")
            if t is None or (k < len(times) and not np.isclose(float(t.get("Value")), times[k])):
                self.err("XDMF grid %d: bad Time" % k)
            topo = g.find("Topology")
            if topo is None or int(topo.get("NumberOfElements", -1)) != n:
                self.err("XDMF grid %d: bad Topology" % k)
            if g.find("Geometry") is None or g.find("Geometry").get("GeometryType") != "XY":
                self.err("XDMF grid %d: needs an XY Geometry" % k)
            for part in g:
                for item in part.findall("DataItem"):
                    check_item(item)
        return len(grids)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("file")
    ap.add_argument("--no-xdmf", action="store_true", help="do not check the .xdmf companion")
    args = ap.parse_args()
    try:
        run = talus_h5.Run(args.file)
    except OSError as e:
        print("check_output: cannot open %s: %s" % (args.file, e), file=sys.stderr)
        return 1
    with run:
        c = Checker(run)
        c.check()
        creator = run.file.get(talus_h5.H5MD_CREATOR)
        print("file: %s" % args.file)
        if creator is not None:
            print("creator: %s %s" % (talus_h5.to_str(creator.attrs.get("name", b"?")),
                                      talus_h5.to_str(creator.attrs.get("version", b"?"))))
        print("disks: %d" % run.n_disks)
        if c.n_frames:
            steps, times = run.frame_steps()
            print("frames: %d (steps %d..%d, t = %g..%g s)" %
                  (c.n_frames, steps[0], steps[-1], times[0], times[-1]))
        else:
            print("frames: 0")
        print("contact snapshots: %d%s" % (len(run.contact_frames()),
              "" if c.n_contacts_last is None else " (last: %d contacts)" % c.n_contacts_last))
        print("observable rows: %d, walls: %s" %
              (c.n_rows, ", ".join(sorted(run.wall_observables())) or "none"))
        xdmf = os.path.splitext(args.file)[0] + ".xdmf"
        if not args.no_xdmf:
            if os.path.exists(xdmf):
                n_before = len(c.errors)
                grids = c.check_xdmf(xdmf)
                if len(c.errors) == n_before:
                    print("xdmf: ok (%d grids)" % grids)
            elif c.n_frames and disk_path("id") in run.file:
                c.err("missing XDMF companion " + xdmf)
    for e in c.errors:
        print("error: " + e, file=sys.stderr)
    print("valid" if not c.errors else "INVALID (%d errors)" % len(c.errors))
    return 0 if not c.errors else 1


if __name__ == "__main__":
    sys.exit(main())
