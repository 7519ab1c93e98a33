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

OBSERVABLES = ("n_contacts", "n_active", "sweeps", "converged", "crit_sum_n", "crit_quad",
               "residual", "kinetic_energy", "bonds_intact", "bonds_broken_tension",
               "bonds_broken_sliding", "bonds_broken_rolling", "links", "max_penetration",
               "not_converged_steps", "guard_extended_steps")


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
        for name in ("step", "time", "value"):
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
        h5md = self.need("h5md", "group")
        if h5md is not None:
            if list(h5md.attrs.get("version", [])) != [1, 1]:
                self.err("h5md/version is not [1, 1]")
            for g in ("author", "creator"):
                if "h5md/" + g not in f or "name" not in f["h5md/" + g].attrs:
                    self.err("missing h5md/%s with a name" % g)
        box = self.need("particles/disks/box", "group")
        if box is not None:
            if int(box.attrs.get("dimension", 0)) != 2:
                self.err("particles/disks/box: dimension is not 2")
            boundary = talus_h5.to_str(box.attrs.get("boundary", np.array([])))
            if len(boundary) != 2 or any(b not in ("periodic", "none") for b in boundary):
                self.err("particles/disks/box: bad boundary %s" % boundary)
            elif "periodic" in boundary and "edges" not in box:
                self.err("particles/disks/box: periodic without edges")
        n = self.run.n_disks
        self.n_frames = 0
        if "particles/disks/position" in f:
            self.n_frames = self.series("particles/disks/position", (n, 2))
            for name, shape in (("velocity", (n, 2)), ("angle", (n,)), ("omega", (n,))):
                if self.series("particles/disks/" + name, shape) != self.n_frames:
                    self.err("particles/disks/%s has a different number of frames" % name)
        for name in ("radius", "material", "id"):
            d = f.get("particles/disks/" + name)
            if d is not None and d.shape != (n,):
                self.err("particles/disks/%s has shape %s, expected (%d,)" % (name, d.shape, n))
        if "particles/disks/id" in f and n > 0:
            if not np.array_equal(f["particles/disks/id"][...], np.arange(n)):
                self.err("particles/disks/id is not 0..N-1 (rows are global ids)")
        if "particles/disks/radius" in f and n > 0 and np.any(f["particles/disks/radius"][...] <= 0):
            self.err("particles/disks/radius has non-positive values")
        # contacts
        self.need("contacts/frames", "group")
        self.n_contacts_last = None
        for name in self.run.contact_frames():
            g = f["contacts/frames/" + name]
            if "step" not in g.attrs or "time" not in g.attrs:
                self.err("contacts/frames/%s lacks step/time attributes" % name)
            m = g["body_i"].shape[0] if "body_i" in g else -1
            widths = {"body_i": (), "body_j": (), "point": (2,), "normal": (2,),
                      "impulse": (3,), "force": (2,), "moment": (), "gap": (), "bond": ()}
            for field, w in widths.items():
                if field not in g:
                    self.err("missing contacts/frames/%s/%s" % (name, field))
                elif g[field].shape != (m,) + w:
                    self.err("contacts/frames/%s/%s has shape %s" % (name, field, g[field].shape))
            if m > 0 and "body_i" in g and "body_j" in g:
                bi, bj = g["body_i"][...], g["body_j"][...]
                if np.any(bi < 0) or np.any(bi >= max(n, 1)) or np.any(bj >= max(n, 1)):
                    self.err("contacts/frames/%s: body ids out of range" % name)
            self.n_contacts_last = m
        # observables
        self.n_rows = 0
        if self.need("observables", "group") is not None and len(f["observables"]) > 0:
            rows = set()
            for name in OBSERVABLES:
                rows.add(self.series("observables/" + name, ()))
            for wname in f.get("observables/walls", {}):
                for q in ("position", "force"):
                    rows.add(self.series("observables/walls/%s/%s" % (wname, q), (2,)))
            if len(rows) != 1:
                self.err("observables have different row counts: %s" % sorted(rows))
            self.n_rows = max(rows) if rows else 0
        p = self.need("parameters", "group")
        if p is not None:
            self.need("parameters/scene", "dataset")
            for a in ("scene_file", "command_line", "kernel", "materials"):
                if a not in p.attrs:
                    self.err("parameters lacks attribute " + a)
            if "parameters/build" not in f:
                self.err("missing parameters/build")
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
        times = self.f["particles/disks/position/time"][...] if self.n_frames else []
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
        creator = run.file.get("h5md/creator")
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
            elif c.n_frames and "particles/disks/id" in run.file:
                c.err("missing XDMF companion " + xdmf)
    for e in c.errors:
        print("error: " + e, file=sys.stderr)
    print("valid" if not c.errors else "INVALID (%d errors)" % len(c.errors))
    return 0 if not c.errors else 1


if __name__ == "__main__":
    sys.exit(main())
