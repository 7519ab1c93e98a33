"""Small reader for talus output files (H5MD 1.1 layout, see docs/output.md).

    import talus_h5
    with talus_h5.Run("run.h5") as run:
        f = run.frame(-1)            # dict: step, time, position [N,2], velocity, angle, omega
        obs = run.observables()      # dict name -> Series(step, time, value)
        c = run.contacts(-1)         # dict of numpy arrays of the last contact snapshot

Needs h5py and numpy (Debian: python3-h5py, python3-numpy).
"""
from collections import namedtuple

import h5py
import numpy as np

Series = namedtuple("Series", ["step", "time", "value"])

PARTICLE_SERIES = ("position", "velocity", "angle", "omega")
CONTACT_FIELDS = ("body_i", "body_j", "point", "normal", "impulse", "force", "moment", "gap",
                  "bond")
BOND_STATES = {0: "none", 1: "intact", 2: "broken_tension", 3: "broken_sliding",
               4: "broken_rolling", 5: "link"}


def to_str(x):
    """Decodes an HDF5 string (fixed-length bytes, numpy bytes, arrays of them)."""
    if isinstance(x, h5py.Empty):
        return []
    if isinstance(x, np.ndarray):
        if x.shape == ():
            return to_str(x[()])
        return [to_str(v) for v in x]
    if isinstance(x, (bytes, np.bytes_)):
        return x.decode("utf-8").rstrip("\0")
    return str(x)


class Run:
    """A talus output file opened read-only."""

    def __init__(self, path):
        self.path = path
        self.file = h5py.File(path, "r")

    def close(self):
        self.file.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    # ---- particles -------------------------------------------------------------------
    @property
    def disks(self):
        return self.file["particles/disks"]

    @property
    def n_disks(self):
        if "position" in self.disks:
            return self.disks["position/value"].shape[1]
        if "radius" in self.disks:
            return self.disks["radius"].shape[0]
        return 0

    @property
    def n_frames(self):
        if "position" not in self.disks:
            return 0
        return self.disks["position/step"].shape[0]

    def frame_steps(self):
        return self.disks["position/step"][...], self.disks["position/time"][...]

    def frame(self, k):
        """Frame k (negative counts from the end) as a dict of numpy arrays."""
        n = self.n_frames
        if n == 0:
            raise IndexError("no frames in " + self.path)
        k = k % n
        out = {"index": k, "step": int(self.disks["position/step"][k]),
               "time": float(self.disks["position/time"][k])}
        for name in PARTICLE_SERIES:
            out[name] = self.disks[name + "/value"][k]
        return out

    def static(self):
        """radius [N] (m), material [N] (int), id [N] (global ids), when written."""
        return {name: self.disks[name][...] for name in ("radius", "material", "id")
                if name in self.disks}

    def box(self):
        b = self.disks["box"]
        out = {"dimension": int(b.attrs["dimension"]), "boundary": to_str(b.attrs["boundary"])}
        if "edges" in b:
            out["edges"] = b["edges"][...]
        if "x_range" in b.attrs:
            out["x_range"] = b.attrs["x_range"][...]
        return out

    # ---- observables -----------------------------------------------------------------
    def observables(self):
        """Scalar observables: name -> Series(step, time, value)."""
        out = {}
        if "observables" not in self.file:
            return out
        for name, g in self.file["observables"].items():
            if name == "walls" or not isinstance(g, h5py.Group) or "value" not in g:
                continue
            out[name] = Series(g["step"][...], g["time"][...], g["value"][...])
        return out

    def wall_observables(self):
        """name -> {"position": Series, "force": Series} (values [n, 2])."""
        out = {}
        if "observables/walls" not in self.file:
            return out
        for name, g in self.file["observables/walls"].items():
            out[name] = {q: Series(g[q + "/step"][...], g[q + "/time"][...], g[q + "/value"][...])
                         for q in ("position", "force") if q in g}
        return out

    def walls(self):
        """Wall geometry at the reference position: name -> {shape, points [m,2], normal}."""
        out = {}
        if "parameters/walls" not in self.file:
            return out
        for name, g in self.file["parameters/walls"].items():
            w = {"shape": to_str(g.attrs["shape"]), "points": g["points"][...],
                 "material": int(g.attrs["material"])}
            if "normal" in g.attrs:
                w["normal"] = g.attrs["normal"][...]
            out[name] = w
        return out

    # ---- contacts --------------------------------------------------------------------
    def contact_frames(self):
        """Names of the contact snapshots, in order."""
        if "contacts/frames" not in self.file:
            return []
        return sorted(self.file["contacts/frames"].keys())

    def contacts(self, k):
        """Contact snapshot k (negative from the end) as a dict of numpy arrays."""
        names = self.contact_frames()
        if not names:
            raise IndexError("no contact snapshots in " + self.path)
        g = self.file["contacts/frames/" + names[k]]
        out = {name: g[name][...] for name in CONTACT_FIELDS}
        out["step"] = int(g.attrs["step"])
        out["time"] = float(g.attrs["time"])
        return out

    # ---- parameters ------------------------------------------------------------------
    def parameters(self):
        p = self.file["parameters"]
        out = {k: to_str(v) for k, v in p.attrs.items() if k != "dt"}
        out["dt"] = float(p.attrs["dt"]) if "dt" in p.attrs else None
        out["scene"] = to_str(p["scene"][()]) if "scene" in p else ""
        if "build" in p:
            out["build"] = {k: (to_str(v) if k != "have_petsc" else bool(v))
                            for k, v in p["build"].attrs.items()}
        return out


def open_run(path):
    return Run(path)
