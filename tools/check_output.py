#!/usr/bin/python3
"""Validates a talus output file (H5MD 1.1 layout, docs/output.md) and its XDMF companion,
and prints a summary. Exit status 0 when valid, 1 when not, 2 on bad usage.

    /usr/bin/python3 tools/check_output.py RUN.h5 [--no-xdmf] [--allow-incomplete]

A run that did not complete (stopped by a signal, failed: the root attributes talus_completed
and talus_stop_reason, docs/output.md) is reported, and is an error unless --allow-incomplete;
a file from a talus that did not record it is reported as such.

The XDMF check is what ParaView's three XDMF readers need to load every grid: plain DataItems
(no HyperSlab: the Xdmf3 readers crash on one), each naming a whole dataset of the run file
with its shape and type, geometry, topology and attributes of consistent sizes, increasing
times equal to the frames'; and the per-frame views they read equal to the frames' rows.
tests/tools/test_paraview.py opens the files in ParaView itself.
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
        self.notes = []  # what an older file lacks (not errors)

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
            self.check_units_module()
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
        species, material = disk_path(talus_h5.SPECIES), disk_path("material")
        if species in f and material in f and not np.array_equal(f[species][...], f[material][...]):
            self.err("%s differs from %s" % (species, material))
        if material in f and species not in f:
            self.notes.append("species: none (written by a talus before H5MD's species)")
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
        self.check_connectivity()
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

    def check_units_module(self):
        """H5MD's units module: h5md/modules/units with version [1, 0] and system "SI"; the
        `unit` attributes scalar variable-length strings (files from a talus before it have
        no module and fixed-length units: a note)."""
        f = self.f
        if talus_h5.UNITS_MODULE not in f:
            self.notes.append("units module: not declared (written by a talus before it)")
            return
        u = f[talus_h5.UNITS_MODULE]
        if tuple(u.attrs.get("version", ())) != talus_h5.UNITS_MODULE_VERSION:
            self.err("%s: version is not %s" % (talus_h5.UNITS_MODULE,
                                                list(talus_h5.UNITS_MODULE_VERSION)))
        if talus_h5.to_str(u.attrs.get("system", b"")) != talus_h5.UNIT_SYSTEM:
            self.err("%s: system is not %s" % (talus_h5.UNITS_MODULE, talus_h5.UNIT_SYSTEM))
        bad = []

        def visit(name, obj):
            if isinstance(obj, talus_h5.h5py.Dataset) and "unit" in obj.attrs:
                a = obj.attrs.get_id("unit")
                info = talus_h5.h5py.check_string_dtype(a.dtype)
                if info is None or info.length is not None or a.shape != ():
                    bad.append(name)
        for g in (talus_h5.PARTICLES, talus_h5.OBSERVABLES, talus_h5.CONNECTIVITY):
            if g in f:
                f[g].visititems(lambda name, obj, g=g: visit(g + "/" + name, obj))
        if bad:
            self.err("unit attributes that are not scalar variable-length strings (units "
                     "module): %s%s" % (", ".join(bad[:3]), " ..." if len(bad) > 3 else ""))

    def check_connectivity(self):
        """H5MD's connectivity/contacts: one row of disk-disk pairs per contact snapshot,
        padded with the fill value, referring to particles/disks; the last snapshot's pairs
        equal to its contacts between disks."""
        f, path = self.f, talus_h5.CONTACT_PAIRS
        frames = self.run.contact_frames()
        if path not in f:
            if frames:
                self.notes.append("connectivity: none (written by a talus before H5MD's "
                                  "connectivity)")
            return
        g = f[path]
        if any(p not in g for p in talus_h5.SERIES_PARTS):
            self.err("%s lacks step, time or value" % path)
            return
        value = g["value"]
        if value.ndim != 3 or value.shape[2] != 2 or value.shape[0] != len(frames):
            self.err("%s/value has shape %s, expected (%d, P, 2)" % (path, value.shape,
                                                                    len(frames)))
            return
        if g["step"].shape != (len(frames),) or g["time"].shape != (len(frames),):
            self.err("%s: step or time is not one row per contact snapshot" % path)
        ref = g.attrs.get("particles_group")
        try:
            target = f[ref].name if ref is not None else None
        except (TypeError, ValueError, KeyError):
            target = None
        if target != "/" + talus_h5.DISKS:
            self.err("%s: particles_group does not refer to /%s" % (path, talus_h5.DISKS))
        if frames:
            c = f[talus_h5.contact_frame_path(frames[-1])]
            if "body_i" in c and "body_j" in c:
                disk = c["body_j"][...] >= 0
                want = np.stack([c["body_i"][...][disk], c["body_j"][...][disk]], axis=1)
                rows = value[len(frames) - 1]
                if (len(want) > rows.shape[0] or not np.array_equal(rows[:len(want)], want)
                        or np.any(rows[len(want):] != talus_h5.PAIR_FILL)):
                    self.err("%s: the last row differs from the disk-disk contacts of %s" %
                             (path, c.name))
            if int(g["step"][-1]) != int(c.attrs.get("step", -1)):
                self.err("%s: the last step differs from %s's" % (path, c.name))

    # ---- XDMF ------------------------------------------------------------------------
    # What the three XDMF readers of ParaView (5.11: Xdmf3ReaderS, Xdmf3ReaderT and the legacy
    # XDMFReader) need to load every grid with its arrays. The Xdmf3 readers take an array's
    # type from its DataItem before reading it: a HyperSlab (or Function) DataItem has none,
    # so they crash on such a geometry and drop such an attribute. Every DataItem must
    # therefore name a whole dataset (Format HDF) or hold its values (Format XML), with a
    # NumberType and Precision that match the data.
    NUMBER_TYPES = {("Float", 4): "f4", ("Float", 8): "f8", ("Int", 1): "i1", ("Int", 2): "i2",
                    ("Int", 4): "i4", ("Int", 8): "i8", ("UInt", 1): "u1", ("UInt", 2): "u2",
                    ("UInt", 4): "u4", ("Char", 1): "i1", ("UChar", 1): "u1"}

    def check_xdmf(self, xdmf_path):
        try:
            root = ET.parse(xdmf_path).getroot()
        except ET.ParseError as e:
            self.err("%s: not well-formed XML: %s" % (xdmf_path, e))
            return 0
        base = os.path.dirname(os.path.abspath(xdmf_path))
        h5_name = os.path.abspath(self.run.path)
        if root.tag != "Xdmf" or root.find("Domain") is None:
            self.err("XDMF: the root is not <Xdmf> with a <Domain>")
            return 0

        def dims_of(item):
            try:
                return tuple(int(x) for x in item.get("Dimensions", "").split())
            except ValueError:
                return ()

        def check_item(item, where):
            """One DataItem: the whole data of an array. Returns its dimensions or None."""
            kind = item.get("ItemType", "Uniform")
            if kind != "Uniform" or item.findall("DataItem"):
                self.err("XDMF %s: a %s DataItem (the Xdmf3 readers of ParaView need a plain "
                         "one naming a whole dataset: they crash on a HyperSlab geometry and drop "
                         "a HyperSlab attribute)" % (where, kind))
                return None
            dims = dims_of(item)
            if not dims:
                self.err("XDMF %s: DataItem without Dimensions" % where)
                return None
            key = (item.get("NumberType", item.get("DataType")), int(item.get("Precision", 0)))
            if key not in self.NUMBER_TYPES:
                self.err("XDMF %s: DataItem needs a NumberType and Precision, has %s %s" %
                         (where, key[0], key[1] or "no Precision"))
                return None
            fmt = item.get("Format", "XML")
            if fmt == "XML":
                values = (item.text or "").split()
                if len(values) != int(np.prod(dims)):
                    self.err("XDMF %s: %d XML values for Dimensions %s" %
                             (where, len(values), dims))
                return dims
            if fmt != "HDF":
                self.err("XDMF %s: Format %s (HDF or XML expected)" % (where, fmt))
                return None
            fname, _, dpath = (item.text or "").strip().partition(":")
            if os.path.abspath(os.path.join(base, fname)) != h5_name:
                self.err("XDMF %s refers to %s, not to %s" % (where, fname, self.run.path))
                return None
            d = self.f.get(dpath)
            if not isinstance(d, talus_h5.h5py.Dataset):
                self.err("XDMF %s refers to missing dataset %s" % (where, dpath))
                return None
            if tuple(d.shape) != dims:
                self.err("XDMF %s declares %s as %s, the file has %s" %
                         (where, dpath, dims, d.shape))
            if np.dtype(self.NUMBER_TYPES[key]) != d.dtype.newbyteorder("="):
                self.err("XDMF %s declares %s as %s %d, the file has %s" %
                         (where, dpath, key[0], key[1], d.dtype))
            if d.is_virtual and d.size > 0:
                try:
                    d[(0,) * d.ndim]  # a virtual dataset whose source is gone reads as fill
                    for src in d.virtual_sources():
                        if src.file_name != "." or src.dset_name not in self.f:
                            self.err("XDMF %s: %s maps onto %s:%s, not in the file" %
                                     (where, dpath, src.file_name, src.dset_name))
                except OSError as e:
                    self.err("XDMF %s: cannot read %s: %s" % (where, dpath, e))
            return dims

        def the_item(part, where):
            items = part.findall("DataItem")
            if len(items) != 1:
                self.err("XDMF %s: needs one DataItem, has %d" % (where, len(items)))
                return None
            return check_item(items[0], where)

        def check_grid(g, where):
            """A Uniform grid: topology, geometry, attributes sized to them. Its point count."""
            geo, topo = g.find("Geometry"), g.find("Topology")
            if geo is None or topo is None:
                self.err("XDMF %s: needs a Topology and a Geometry" % where)
                return None
            width = {"XY": 2, "XYZ": 3}.get(geo.get("GeometryType", geo.get("Type", "XYZ")))
            dims = the_item(geo, where + " Geometry")
            n_points = None  # unknown when the geometry is bad: the attributes' rows unchecked
            if width is None:
                self.err("XDMF %s: Geometry must be XY or XYZ" % where)
            elif dims is not None and (len(dims) != 2 or dims[1] != width):
                self.err("XDMF %s: Geometry %s of %d components has Dimensions %s" %
                         (where, geo.get("GeometryType"), width, dims))
            elif dims is not None:
                n_points = dims[0]
            ttype = topo.get("TopologyType", topo.get("Type"))
            n_cells = int(topo.get("NumberOfElements", -1))
            per_cell = {"Polyvertex": int(topo.get("NodesPerElement", 1)), "Polyline":
                        int(topo.get("NodesPerElement", 2)), "Triangle": 3,
                        "Quadrilateral": 4}.get(ttype)
            if per_cell is None:
                self.err("XDMF %s: Topology %s is not checked here" % (where, ttype))
            else:
                tdims = the_item(topo, where + " Topology")
                if tdims is not None and int(np.prod(tdims)) != n_cells * per_cell:
                    self.err("XDMF %s: Topology of %d %s cells has Dimensions %s" %
                             (where, n_cells, ttype, tdims))
            names = set()
            for a in g.findall("Attribute"):
                name = a.get("Name", "")
                at = "%s attribute %s" % (where, name)
                if not name or name in names:
                    self.err("XDMF %s: an attribute without a name, or twice" % where)
                names.add(name)
                adims = the_item(a, at)
                if adims is None:
                    continue
                centre = a.get("Center", "Node")
                if centre not in ("Node", "Cell"):
                    self.err("XDMF %s: Center %s (Node or Cell expected)" % (at, centre))
                    continue
                rows = n_points if centre == "Node" else n_cells
                if rows is None:
                    continue
                ncomp = {"Scalar": 1, "Vector": 3, "Tensor6": 6, "Tensor": 9}.get(
                    a.get("AttributeType", "Scalar"))
                if adims[0] != rows or (ncomp is not None and int(np.prod(adims)) != rows * ncomp):
                    self.err("XDMF %s: Dimensions %s for %d %s values of %s" %
                             (at, adims, rows, centre.lower(), a.get("AttributeType", "Scalar")))
            return n_points, sorted(names)

        n = self.run.n_disks
        times = self.f[disk_path("position", "time")][...] if self.n_frames else []
        n_grids = 0
        disks = None
        for c in root.iter("Grid"):
            if c.get("GridType") != "Collection":
                continue
            kids = c.findall("Grid")
            ctimes = []
            for k, g in enumerate(kids):
                where = "%s/%s" % (c.get("Name", "?"), g.get("Name", k))
                if c.get("CollectionType") == "Temporal":
                    t = g.find("Time")
                    try:
                        ctimes.append(float(t.get("Value")))
                    except (AttributeError, TypeError, ValueError):
                        self.err("XDMF %s: a temporal grid without a Time Value" % where)
                if g.get("GridType", "Uniform") == "Uniform":
                    n_grids += 1
                    got = check_grid(g, where)
                    if c.get("Name") == "disks" and got and got[0] not in (None, n):
                        self.err("XDMF %s: %d points for %d disks" % (where, got[0], n))
            if len(ctimes) > 1 and np.any(np.diff(ctimes) <= 0):
                self.err("XDMF %s: times are not increasing" % c.get("Name", "?"))
            if c.get("Name") == "disks":
                disks = (len(kids), ctimes)
        if disks is None:
            self.err("XDMF: no temporal collection named disks")
        else:
            if disks[0] != self.n_frames:
                self.err("XDMF has %d disk grids for %d frames" % (disks[0], self.n_frames))
            elif len(disks[1]) != len(times) or not np.allclose(disks[1], times, rtol=1e-12,
                                                                atol=0):
                self.err("XDMF: the disk grids' times differ from %s" %
                         disk_path("position", "time"))
        self.check_xdmf_views()
        return n_grids

    def check_xdmf_views(self):
        """The per-frame views the disk grids read (talus_h5.XDMF_VIEWS): one group per frame,
        the first and last frames' views equal to their rows of the disk series."""
        if not self.n_frames or not self.run.n_disks:
            return
        if self.need(talus_h5.XDMF_FRAMES, "group") is None:
            return
        if len(self.f[talus_h5.XDMF_FRAMES]) != self.n_frames:
            self.err("%s has %d frames, the disks %d" %
                     (talus_h5.XDMF_FRAMES, len(self.f[talus_h5.XDMF_FRAMES]), self.n_frames))
        for k in sorted({0, self.n_frames - 1}):
            for view, (series, column, _) in talus_h5.XDMF_VIEWS.items():
                path = talus_h5.xdmf_view_path(k, view)
                d = self.need(path, "dataset")
                if not isinstance(d, talus_h5.h5py.Dataset):
                    continue
                row = self.f[disk_path(series, "value")][k]
                want = row if column is None else row[:, column]
                if d.shape != want.shape or not np.array_equal(d[...], want):
                    self.err("%s differs from frame %d of %s" %
                             (path, k, disk_path(series, "value")))


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("file")
    ap.add_argument("--no-xdmf", action="store_true", help="do not check the .xdmf companion")
    ap.add_argument("--allow-incomplete", action="store_true",
                    help="accept a run that did not complete (a partial file is valid)")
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
        completed = run.file.attrs.get(talus_h5.RUN_ATTRS[0])
        reason = talus_h5.to_str(run.file.attrs.get(talus_h5.RUN_ATTRS[1], b"?"))
        if completed is None:
            print("run: completion not recorded (written by a talus that did not record it)")
        elif int(completed) == 1:
            print("run: completed")
        else:
            print("run: INCOMPLETE (%s)" % reason)
            if not args.allow_incomplete:
                c.err("the run did not complete (%s): the file holds it up to its last frame; "
                      "--allow-incomplete accepts it" % reason)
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
    for note in c.notes:
        print("note: " + note)
    for e in c.errors:
        print("error: " + e, file=sys.stderr)
    print("valid" if not c.errors else "INVALID (%d errors)" % len(c.errors))
    return 0 if not c.errors else 1


if __name__ == "__main__":
    sys.exit(main())
