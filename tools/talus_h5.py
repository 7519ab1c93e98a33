"""The one reader of talus's files: their layout (paths, units) declared once, and readers.

Every tool under tools/ that reads a talus file imports this module (they run as scripts, with
sys.path set from __file__, so it is a plain module next to them). The files, and their
layout, are described in docs/output.md:

  run file           <name>.h5 (H5MD 1.1): DISKS, CONTACT_FRAMES, CONTACT_PAIRS (H5MD's
                     connectivity), OBSERVABLES (and protocol_path(p)), SUMMARY, PARAMETERS,
                     XDMF (views for the .xdmf companion); Run reads it
  summary            <name>.summary.json next to it: summary_path(run), find_summaries(dir),
                     read_summary(path)
  analysis file      <name>.analysis.h5 (talus analyse): analysis_path(run), ANALYSIS_FRAMES,
                     ANALYSIS_FRAME (the groups of one frame)
  prepared sample    the [sample] file of talus prepare: SAMPLE_ATTRS, SAMPLE_DATASETS
  contact problem    <name>.problemK.h5 (talus run --save-problem), solutions and
                     `talus solve --trace` CSVs: PROBLEM_*, SOLUTION_*, TRACE_COLUMNS,
                     read_trace(path)

tests/tools/test_talus_h5.py checks every path declared here against files freshly written
by the talus binary, so that this declaration and the C++ writers cannot drift apart.

    import talus_h5
    with talus_h5.Run("run.h5") as run:
        f = run.frame(-1)            # dict: step, time, position [N,2], velocity, angle, omega
        obs = run.observables()      # dict name -> Series(step, time, value)
        c = run.contacts(-1)         # dict of numpy arrays of the last contact snapshot

Needs h5py and numpy (Debian: python3-h5py, python3-numpy).
"""
import csv
import json
import os
from collections import namedtuple

import h5py
import numpy as np

Series = namedtuple("Series", ["step", "time", "value"])

# ======================================================================================
# The layout (docs/output.md). Units are the `unit` strings of the files ("" when none).
# ======================================================================================

# ---- run file <name>.h5 -------------------------------------------------------------
# Root attributes: how the run ended, written when the file is closed (int32 1/0; "completed",
# "signal N" or "failed: ..."). Files from before they were recorded have neither.
RUN_ATTRS = ("talus_completed", "talus_stop_reason")
H5MD = "h5md"
H5MD_AUTHOR = H5MD + "/author"       # attribute name
H5MD_CREATOR = H5MD + "/creator"     # attributes name, version
H5MD_GROUPS = (H5MD_AUTHOR, H5MD_CREATOR)
# H5MD modules (h5md/modules/<name>, attribute version [2]): the units module, whose `unit`
# attributes (on the value and time datasets, and on fixed dimensionful datasets) are scalar
# variable-length ASCII strings.
H5MD_MODULES = H5MD + "/modules"
UNITS_MODULE = H5MD_MODULES + "/units"   # attributes version, system
UNITS_MODULE_VERSION = (1, 0)
UNIT_SYSTEM = "SI"
PARTICLES = "particles"
DISKS = PARTICLES + "/disks"
BOX = DISKS + "/box"
BOX_EDGES = BOX + "/edges"              # only when periodic along x
# Per-frame disk series: DISKS/<name>/{step, time, value}.
DISK_SERIES = {"position": "m", "velocity": "m s-1", "angle": "rad", "omega": "rad s-1"}
PARTICLE_SERIES = tuple(DISK_SERIES)
# Fixed per-disk datasets: DISKS/<name>. H5MD's `species` is a hard link to `material` (the
# material index; names in the PARAMETERS attribute `materials`).
DISK_STATIC = {"radius": "m", "material": "", "id": "", "species": ""}
SPECIES = "species"
SERIES_PARTS = ("step", "time", "value")

CONTACTS = "contacts"
CONTACT_FRAMES = CONTACTS + "/frames"   # one group per snapshot, 6-digit names, in order
CONTACT_FRAME_ATTRS = ("step", "time")
CONTACT_UNITS = {"body_i": "", "body_j": "", "point": "m", "normal": "",
                 "impulse": "N s m-1, N s m-1, N s", "force": "N m-1", "moment": "N",
                 "gap": "m", "bond": ""}
CONTACT_FIELDS = tuple(CONTACT_UNITS)
# With a force window (output.contacts_average): each contact's mean force and moment over
# the snapshot's last window_steps steps (window_seconds), which `talus analyse` then uses.
CONTACT_WINDOW_UNITS = {"force_mean": "N m-1", "moment_mean": "N"}
CONTACT_WINDOW_ATTRS = ("window_steps", "window_seconds")
# H5MD's connectivity group: the disk-disk contacts of every contact snapshot as a
# time-dependent list of pairs, CONTACT_PAIRS/{step, time, value [S, P, 2]}, row k the pairs
# (body_i, body_j >= 0) of contact snapshot k in its order, PAIR_FILL past its own pairs;
# attribute particles_group, an object reference to DISKS.
CONNECTIVITY = "connectivity"
CONTACT_PAIRS = CONNECTIVITY + "/contacts"
CONTACT_PAIRS_ATTRS = ("particles_group",)
PAIR_FILL = -1
BOND_STATES = {0: "none", 1: "intact", 2: "broken_tension", 3: "broken_sliding",
               4: "broken_rolling", 5: "link"}

OBSERVABLES = "observables"
# The run's own observables: OBSERVABLES/<name>/{step, time, value}.
RUN_OBSERVABLES = {
    "n_contacts": "", "n_active": "", "sweeps": "", "converged": "", "crit_sum_n": "",
    "crit_quad": "", "residual": "", "kinetic_energy": "J m-1", "bonds_intact": "",
    "bonds_broken_tension": "", "bonds_broken_sliding": "", "bonds_broken_rolling": "",
    "links": "", "max_penetration": "m", "not_converged_steps": "",
    "guard_extended_steps": "", "wall_seconds": "s"}
# Observables that are timings: different in every run, even a bit-identical one.
TIMING_OBSERVABLES = ("wall_seconds",)
# OBSERVABLES/walls/<wall>/<quantity>/{step, time, value} ([R, 2]).
WALL_OBSERVABLES = OBSERVABLES + "/walls"
WALL_QUANTITIES = {"position": "m", "force": "N m-1"}
# A protocol's observables: OBSERVABLES/<protocol>/<name>/{step, time, value} ([R] float64).
PROTOCOL_OBSERVABLES = {
    "biaxial": {"stage": "", "sigma1": "N m-1", "sigma1_step": "N m-1", "sigma2": "N m-1",
                "eps1": "", "eps2": "", "eps_q": "", "eps_p": "", "height": "m", "width": "m",
                "phi_deg": "degree", "inertial_number": "", "rms_speed": "m s-1",
                "anchor_pull": "N m-1"},
    "shear": {"gamma": "", "tau": "N m-1", "sigma": "N m-1", "mu_wall": "", "height": "m",
              "volume": "m2", "packing_fraction": "", "shear_rate": "s-1",
              "inertial_number": "", "mu_star": "", "mu_star_s_nr": "", "mu_star_ns_r": "",
              "mu_star_s_r": "", "mu_star_ns_nr": "", "fabric_anisotropy": "",
              "coordination": ""},
    "preparation": {"rms_speed": "m s-1", "wall_speed": "m s-1", "wall_position": "m"},
}
# The protocol's end-of-run results: attributes of SUMMARY/<protocol>.
SUMMARY = "summary"
SUMMARY_ATTRS = {
    "biaxial": ("completed", "pressure", "friction", "rolling_friction", "bond_strength",
                "peak_phi_deg", "peak_eps_q", "peak_sigma1", "peak_sigma2",
                "peak_window_from", "peak_window_to", "softening_eps_q", "peak_smoothing",
                "peak_drop_deg", "peak_eps_q_from", "peak_eps_q_to", "max_phi_deg",
                "max_eps_q", "residual_phi_deg", "residual_eps_q_from", "residual_eps_q_to",
                "psi_deg", "dilatancy_eps_q_from", "dilatancy_eps_q_to",
                "inertial_number_max", "H0", "L0", "definition", "peak_status", "failure"),
    "shear": ("completed", "pressure", "friction", "rolling_friction", "gamma_from",
              "gamma_to", "mu_wall", "mu_wall_error", "mu_star", "mu_star_error",
              "packing_fraction", "packing_fraction_error", "inertial_number", "definition"),
    "preparation": ("packing_fraction", "coordination", "coordination_nonrattler",
                    "relaxation_steps", "membrane_left_disks", "membrane_right_disks",
                    "sample_file"),
}

PARAMETERS = "parameters"
SCENE = PARAMETERS + "/scene"           # scalar string: the resolved scene (TOML)
PARAMETER_ATTRS = ("scene_file", "command_line", "kernel", "dt", "materials", "wall_names")
BUILD = PARAMETERS + "/build"
BUILD_ATTRS = ("version", "git_hash", "build_type", "compiler", "have_petsc")
WALL_GEOMETRY = PARAMETERS + "/walls"   # <wall>/points, attributes shape, material (normal)
# The XDMF companion's per-frame arrays (<name>.xdmf, for ParaView): XDMF_FRAMES/<6-digit
# frame>/<view>, HDF5 virtual datasets onto frame k's row of a disk series (no copy of the
# data): view -> (series, column or None for the whole row, unit).
XDMF = "xdmf"
XDMF_FRAMES = XDMF + "/frames"
XDMF_VIEWS = {"position": ("position", None, "m"), "vx": ("velocity", 0, "m s-1"),
              "vy": ("velocity", 1, "m s-1"), "angle": ("angle", None, "rad"),
              "omega": ("omega", None, "rad s-1")}


def disk_path(name, part=None):
    """DISKS/<name>, or DISKS/<name>/<part> (part: step, time, value of a series)."""
    return DISKS + "/" + name + ("/" + part if part else "")


def protocol_path(protocol):
    """The group of a protocol's observables: observables/<protocol>."""
    return OBSERVABLES + "/" + protocol


def observable_path(name, protocol=None, part="value"):
    """observables[/<protocol>]/<name>[/<part>] (part: value, step, time or None)."""
    group = protocol_path(protocol) if protocol else OBSERVABLES
    return group + "/" + name + ("/" + part if part else "")


def wall_observable_path(wall, quantity, part="value"):
    """observables/walls/<wall>/<quantity>[/<part>] (quantity: position or force)."""
    return WALL_OBSERVABLES + "/" + wall + "/" + quantity + ("/" + part if part else "")


def summary_group_path(protocol):
    return SUMMARY + "/" + protocol


def contact_frame_path(name):
    return CONTACT_FRAMES + "/" + name


def xdmf_frame_path(frame):
    """XDMF_FRAMES/<6-digit frame>: the views of frame `frame` (0, 1, ...)."""
    return "%s/%06d" % (XDMF_FRAMES, frame)


def xdmf_view_path(frame, view):
    """XDMF_FRAMES/<6-digit frame>/<view>: frame `frame`'s array `view` (XDMF_VIEWS)."""
    return xdmf_frame_path(frame) + "/" + view


# ---- summary <name>.summary.json ------------------------------------------------------
SUMMARY_SUFFIX = ".summary.json"
# Top-level keys of a protocol's summary (others may follow: "peak_search", "failure", ...).
SUMMARY_KEYS = {
    "biaxial": ("completed", "talus_version", "parameters", "peak", "peak_search", "max_phi",
                "residual", "dilatancy", "inertial_number_max"),
    "shear": ("completed", "talus_version", "parameters", "critical_state"),
}


def summary_path(run_path):
    """<stem>.summary.json next to the run file <stem>.h5."""
    return os.path.splitext(run_path)[0] + SUMMARY_SUFFIX


def summary_stem(path):
    """The <dir>/<stem> of a summary <dir>/<stem>.summary.json."""
    return path[:-len(SUMMARY_SUFFIX)] if path.endswith(SUMMARY_SUFFIX) else path


def run_of_summary(path):
    """The run file <stem>.h5 of a summary <stem>.summary.json."""
    return summary_stem(path) + ".h5"


def is_summary(filename):
    return filename.endswith(SUMMARY_SUFFIX)


def find_summaries(folder):
    """Every *.summary.json under folder (recursively), folders and files in sorted order."""
    out = []
    for root, dirs, files in os.walk(folder):
        dirs.sort()
        out += [os.path.join(root, f) for f in sorted(files) if is_summary(f)]
    return out


def read_summary(path):
    """The summary's dict (json.load: raises OSError or ValueError on a bad file)."""
    with open(path) as f:
        return json.load(f)


# ---- analysis file <name>.analysis.h5 (talus analyse) ----------------------------------
ANALYSIS_SUFFIX = ".analysis.h5"
ANALYSIS_ATTRS = ("source", "talus_version", "volume_method")
ANALYSIS_FRAMES = "frames"              # one group per analysed contact snapshot
ANALYSIS_PDFS = ("fn", "ft", "moment")
ANALYSIS_NETWORKS = ("strong", "weak")
# The groups of one frame (relative to ANALYSIS_FRAMES/<name>; "" is the frame group itself):
# group -> (attributes, datasets).
ANALYSIS_FRAME = {
    "": (("step", "time", "volume", "n_disks", "n_contacts", "force_window_steps"), ()),
    "stress": (("p", "q", "mu_star", "sigma1", "sigma2", "angle"), ("sigma",)),
    "populations": (("mu_star_other", "k", "force_carrying"),
                    ("names", "count", "fraction", "mu_star")),
    "skeleton": (("z", "z_skeleton", "floating_fraction", "nu", "nu_skeleton"), ("mask",)),
    **{"pdf/" + q: (("mean", "total", "below", "above", "alpha", "alpha_err", "beta",
                     "beta_err"), ("centers", "density", "counts", "edges"))
       for q in ANALYSIS_PDFS},
    "fabric": (("a", "theta", "xi0", "stress_angle", "mean_fn", "network_split"),
               ("class_lower", "class_upper", "class_xi", "class_fraction", "class_count",
                "a_prime", "mu_star", "orientation_edges")),
    **{"fabric/" + w: (("count", "a", "theta"), ("orientation",)) for w in ANALYSIS_NETWORKS},
    "profile": (("y_min", "y_max"), ("y", "vx_mean", "dx_mean", "count")),
}
ANALYSIS_UNITS = {"volume": "m2", "stress/sigma": "N m-1", "profile/y": "m",
                  "profile/vx_mean": "m s-1", "profile/dx_mean": "m",
                  "fabric/orientation_edges": "rad"}


def analysis_path(run_path):
    """<stem>.analysis.h5 next to the run file <stem>.h5 (talus analyse's default)."""
    return os.path.splitext(run_path)[0] + ANALYSIS_SUFFIX


def analysis_frame_path(name, group=""):
    """frames/<name>[/<group>] of an analysis file."""
    return ANALYSIS_FRAMES + "/" + name + ("/" + group if group else "")


# ---- prepared sample (talus prepare's [sample] file) ----------------------------------
SAMPLE_FORMAT = "talus prepared sample"
SAMPLE_ATTRS = {"format": "", "format_version": "", "talus_version": "", "preparation": "",
                "material": "", "density": "kg m-2", "x_left": "m", "x_right": "m",
                "y_floor": "m", "y_top": "m", "packing_fraction": "", "coordination": "",
                "coordination_nonrattler": "", "relaxation_time": "s",
                "deposition_seconds": "s", "relaxation_steps": "", "n_disks": "",
                "periodic": ""}
SAMPLE_DATASETS = {"position": "m", "radius": "m", "membrane_left": "", "membrane_right": "",
                   "loose_left": "", "loose_right": ""}
RELAX_SUFFIX = ".relax.h5"              # the preparation's own run file, next to the sample


# ---- contact problems, solutions, traces (talus run --save-problem, talus solve) --------
PROBLEM_FORMAT = "talus contact problem"
PROBLEM_ATTRS = ("format", "format_version", "talus_version", "source", "step", "n_disks",
                 "n_bodies", "n_contacts", "dt", "rolling", "cohesion", "coupled")
PROBLEM_DATASETS = ("disk_position", "disk_radius", "v_free", "w_free", "inv_mass",
                    "inv_inertia", "contact_bodies", "contact_key", "contact_normal",
                    "contact_arms", "contact_block", "contact_shift", "contact_law",
                    "contact_lever", "warm_start")
SOLUTION_FORMAT = "talus contact solution"
SOLUTION_ATTRS = ("format", "format_version", "talus_version", "source", "method", "residual",
                  "iterations", "n_contacts", "n_bodies")
SOLUTION_DATASETS = ("impulse", "velocity", "spin")
# Columns of `talus solve --trace T.csv` (docs/solver_accuracy.md), the numeric ones last.
TRACE_COLUMNS = ("problem", "method", "ranks", "iteration", "outer", "seconds",
                 "impulse_error", "velocity_error", "residual", "sum_n", "quad", "gluing")
TRACE_NUMBERS = TRACE_COLUMNS[3:]


def problem_path(out_dir, output_stem, step):
    """OUTDIR/<output stem>.problemK.h5 of `talus run --save-problem K`."""
    return os.path.join(out_dir, "%s.problem%d.h5" % (output_stem, step))


def read_trace(path):
    """A trace CSV: numeric columns as float arrays, "method" and "ranks" of its first row."""
    with open(path) as f:
        rows = list(csv.DictReader(f))
    out = {k: np.array([float(r[k]) for r in rows]) for k in TRACE_NUMBERS}
    out["method"] = rows[0]["method"] if rows else "?"
    out["ranks"] = int(rows[0]["ranks"]) if rows else 0
    return out


# ======================================================================================
# Readers
# ======================================================================================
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


def open_file(path):
    """Any talus HDF5 file (run, analysis, sample, problem) opened read-only (h5py.File)."""
    return h5py.File(path, "r")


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
        return self.file[DISKS]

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
        if OBSERVABLES not in self.file:
            return out
        for name, g in self.file[OBSERVABLES].items():
            if name == "walls" or not isinstance(g, h5py.Group) or "value" not in g:
                continue
            out[name] = Series(g["step"][...], g["time"][...], g["value"][...])
        return out

    def wall_observables(self):
        """name -> {"position": Series, "force": Series} (values [n, 2])."""
        out = {}
        if WALL_OBSERVABLES not in self.file:
            return out
        for name, g in self.file[WALL_OBSERVABLES].items():
            out[name] = {q: Series(g[q + "/step"][...], g[q + "/time"][...], g[q + "/value"][...])
                         for q in WALL_QUANTITIES if q in g}
        return out

    def walls(self):
        """Wall geometry at the reference position: name -> {shape, points [m,2], normal}."""
        out = {}
        if WALL_GEOMETRY not in self.file:
            return out
        for name, g in self.file[WALL_GEOMETRY].items():
            w = {"shape": to_str(g.attrs["shape"]), "points": g["points"][...],
                 "material": int(g.attrs["material"])}
            if "normal" in g.attrs:
                w["normal"] = g.attrs["normal"][...]
            out[name] = w
        return out

    # ---- contacts --------------------------------------------------------------------
    def contact_frames(self):
        """Names of the contact snapshots, in order."""
        if CONTACT_FRAMES not in self.file:
            return []
        return sorted(self.file[CONTACT_FRAMES].keys())

    def contacts(self, k):
        """Contact snapshot k (negative from the end) as a dict of numpy arrays."""
        names = self.contact_frames()
        if not names:
            raise IndexError("no contact snapshots in " + self.path)
        g = self.file[contact_frame_path(names[k])]
        out = {name: g[name][...] for name in CONTACT_FIELDS}
        for name in CONTACT_WINDOW_UNITS:
            if name in g:
                out[name] = g[name][...]
        for name in CONTACT_WINDOW_ATTRS:
            if name in g.attrs:
                out[name] = g.attrs[name].item()
        out["step"] = int(g.attrs["step"])
        out["time"] = float(g.attrs["time"])
        return out

    def contact_pairs(self, k):
        """The disk-disk pairs [P_k, 2] of contact snapshot k (negative from the end), from
        H5MD's connectivity group (CONTACT_PAIRS), the fill rows left out."""
        value = self.file[CONTACT_PAIRS + "/value"]
        rows = value[k]
        return rows[~np.any(rows == PAIR_FILL, axis=1)]

    # ---- parameters ------------------------------------------------------------------
    def parameters(self):
        p = self.file[PARAMETERS]
        out = {k: to_str(v) for k, v in p.attrs.items() if k != "dt"}
        out["dt"] = float(p.attrs["dt"]) if "dt" in p.attrs else None
        out["scene"] = to_str(p["scene"][()]) if "scene" in p else ""
        if "build" in p:
            out["build"] = {k: (to_str(v) if k != "have_petsc" else bool(v))
                            for k, v in p["build"].attrs.items()}
        return out


def open_run(path):
    return Run(path)
