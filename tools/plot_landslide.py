#!/usr/bin/python3
"""Pictures of a landslide run (`talus run` of a [landslide]; docs/model.md "Landslide").

    tools/plot_landslide.py RUN.h5 [OUT_PREFIX] [--frames K ...] [--dc D_C]
                            [--animate] [--max-frames 120]

Phases (the thesis's Fig. 5.11; docs/model.md "Phases of a landslide run"), found in the
observables/landslide series (one row per step) by this rule, with
v_lim = failure_velocity sqrt(|g| <d>) the run's failure limit (scene [landslide], default
1e-2; <d> the disks' mean diameter) and V the peak of the mass-weighted mean speed v_mean
after the failure:

  static          from the start to the failure: summary/landslide failure_time (the first of
                  a streak of at least 10 steps with v_mean > v_lim in which the mean
                  displacement mean_slip passes failure_displacement <d>, default 0.1; -1: no
                  failure, the whole run is static); without a summary the same rule is
                  applied here (to v_mean alone for files without mean_slip).
  destabilisation from the failure to the first of 10 steps in a row with
                  v_mean >= max(0.1 V, 10 v_lim), or, if earlier, the first step with half the
                  disks or more weakened (observable weakened_disks): the mass creeps while the
                  bonds with SR break.
  avalanche       from there to the first of 10 steps in a row after the peak with
                  v_mean < 0.9 V: the acceleration and the peak.
  propagation     from the peak's decay to the deposit: summary deposit_time when stored,
                  else the run's own rest rule applied here (v_mean < v_lim for rest_steps
                  steps in a row after the failure, default 200, dated at the last of them,
                  where talus ends the run); the end of the run if the mass is not at rest.

Why these thresholds: 10 steps is the code's own failure streak, so one step's spike
(rigid contacts are impulsive) moves no boundary. 0.1 V separates a creep (speeds of v_lim to a
few % of V) from the run-away; as a fraction of the run's own peak it needs no speed scale of
the slope. Half the disks weakened (moved beyond D_c) means the mass as a whole has left its
place even if the speed is still low; on the small slope's run the two agree to within a
second (0.1 V at 18.95 s, half weakened at 19.90 s; docs/model.md). The floor 10 v_lim keeps a
creep that stops (its own peak is low, so 0.1 V is below v_lim) from being called an
avalanche. The peak of v_mean is a broad plateau (its argmax is not a stable time), so the
propagation starts where the speed has left the plateau, 0.9 V. A phase that does not happen
(no failure; at rest before the avalanche; no decay before the run ends) has start and end
null.

Writes
  OUT_PREFIX.histories.png  the Fig. 5.11 measures against time: the water level, the forces
      on the rupture surface (N'_SR, T_SR, U_SR) and on the frontal buttress (N'_BF), the
      mobilised ratio T_SR / N'_SR, the largest, mean and front speeds, the phases shaded.
  OUT_PREFIX.morphology.png frames of the slope like Fig. 5.10 (by default the first, each
      phase's first frame and the last; --frames picks frame indices): disks coloured by layer
      (their material, "<m>~weakened" counted as m), tinted blue by their submerged area
      fraction, darkened when beyond D_c; the wall lines (SR red) and the water table.
  OUT_PREFIX.phases.json    {"run", "rule", "v_lim", "dc", "peak_mean_speed", "at_rest",
      "phases": [{name, start, end, h_w_start, v_max_peak, v_mean_peak, v_front_peak}],
      "frames": [{index, time, h_w, phase, submerged, beyond_dc, state}]} (times s, lengths m,
      speeds m/s).
  OUT_PREFIX.morphology.gif with --animate: the frames (at most --max-frames, evenly
      subsampled, the last always in), time, h_w and phase in each title.

Per-disk state: the frames' datasets particles/disks/{slip,submerged,weakened} (H5MD
time-dependent like angle: {step,time,value}, value frames x N) are used when present: the
submerged area fraction tints, weakened = 1 (else slip > D_c) darkens, eroded = 1 (disks the
erosion removed, whose rows keep their state at removal) are not drawn. A file without them
(written before them) gets D = |x - x(frame 0)| > D_c and no submerged tint; "state" in the JSON
says which ("datasets" or "positions"). D_c: --dc, else the scene's weakening_distance, else 5 m.

The water table is the line parallel to SR's chord (its first to its last point) at h_w
(observable water_level, at the frame's time) along the chord's normal on the mass's side (the
side of the disks' mean position in frame 0), as the code places it. SR is the wall of
parameters/walls whose attribute role is "rupture_surface"; the run files do not store a role
(docs/output.md lists shape, material, normal, points), so without one the wall named "SR" is
taken (the shipped cross-sections name it so); with neither, no water table is drawn.

Prints the phase boundaries (time and h_w) and, for each morphology frame, the counts of
submerged and beyond-D_c disks. OUT_PREFIX defaults to RUN without .h5. Exit 2 with a message
naming the file for a file that is not a landslide run.
"""
import argparse
import json
import math
import os
import sys

PHASES = ("static", "destabilisation", "avalanche", "propagation")
HOLD_STEPS = 10         # a crossing counts when it holds for this many steps (the code's streak)
AVALANCHE_FRACTION = 0.1  # v_mean >= this x its peak: the avalanche has started ...
AVALANCHE_FLOOR = 10.0    # ... and >= this x v_lim (a creep that stops has a low peak too)
DECAY_FRACTION = 0.9      # v_mean < this x its peak after the peak: the propagation
PHASE_COLORS = {"static": "0.85", "destabilisation": "#fdd9a0", "avalanche": "#f4a3a3",
                "propagation": "#b9d7ee"}


def first_run(mask, start, hold):
    """First index i >= start with mask[i:i + hold] all true (fewer at the end: all of them
    left), or None."""
    import numpy as np
    n = len(mask)
    if start >= n:
        return None
    m = np.asarray(mask[start:], dtype=np.int64)
    c = np.concatenate([[0], np.cumsum(m)])
    for i in np.flatnonzero(m):
        j = min(i + hold, len(m))
        if c[j] - c[i] == j - i:
            return start + int(i)
    return None


def failure_index(v_mean, v_lim, hold=HOLD_STEPS, slip=None, slip_limit=0.0):
    """talus's failure rule: the first row of a streak of at least `hold` rows with
    v_mean > v_lim within which slip (the mean displacement, one value per row; None: not
    checked) passes slip_limit; None if there is none."""
    start, count = 0, 0
    for i, v in enumerate(v_mean):
        if v > v_lim:
            if count == 0:
                start = i
            count += 1
            if count >= hold and (slip is None or slip[i] > slip_limit):
                return start
        else:
            count = 0
    return None


def detect_phases(t, v_mean, weakened, n_disks, v_lim, failure_time=None, deposit_time=None,
                  rest_steps=200, t_start=None, hold=HOLD_STEPS, avalanche=AVALANCHE_FRACTION,
                  decay=DECAY_FRACTION, slip=None, slip_limit=0.0):
    """The four phases of a landslide run from its mean-speed history (module docstring).

    t, v_mean, weakened: one value per observables row (s, m/s, count); v_lim (m/s);
    failure_time: the summary's (s; < 0: no failure; None: recomputed from v_mean and, when
    given, slip against slip_limit: failure_index);
    deposit_time: the summary's (s; None or < 0: recomputed); t_start: the run's start (s;
    default t[0], the first row, which is after the first step). Returns {"phases": [(name,
    start, end)], "peak_mean_speed", "at_rest"}, a phase that did not happen (None, None)."""
    import numpy as np
    t = np.asarray(t, float)
    v = np.asarray(v_mean, float)
    n = len(t)
    t_end = float(t[-1])
    t0 = float(t[0]) if t_start is None else min(float(t_start), float(t[0]))
    none = {"phases": [("static", t0, t_end)] + [(p, None, None) for p in PHASES[1:]],
            "peak_mean_speed": float(v.max()) if n else 0.0, "at_rest": True}
    if failure_time is None:
        i_fail = failure_index(v, v_lim, hold, slip, slip_limit)
    elif failure_time < 0:
        i_fail = None
    else:
        i_fail = min(int(np.searchsorted(t, failure_time - 1e-9)), n - 1)
    if i_fail is None:
        return none
    t_fail = float(t[i_fail]) if failure_time is None or failure_time < 0 else float(failure_time)
    # The deposit: the code's rule (after the failure, rest_steps in a row below v_lim).
    if deposit_time is not None and deposit_time >= 0:
        i_rest = min(int(np.searchsorted(t, deposit_time - 1e-9)), n - 1)
        t_rest, at_rest = float(deposit_time), True
    else:
        i0 = first_run(v < v_lim, i_fail + 1, rest_steps) if rest_steps > 0 else None
        if i0 is not None and i0 + rest_steps - 1 < n:
            i_rest = i0 + rest_steps - 1
            t_rest, at_rest = float(t[i_rest]), True
        else:
            i_rest, t_rest, at_rest = n - 1, t_end, False
    seg = v[i_fail:i_rest + 1]
    peak = float(seg.max())
    i_peak = i_fail + int(np.argmax(seg))
    i_fast = first_run(v >= max(avalanche * peak, AVALANCHE_FLOOR * v_lim), i_fail, hold)
    i_half = None
    if weakened is not None and n_disks > 0:
        w = np.flatnonzero(np.asarray(weakened)[i_fail:] >= 0.5 * n_disks)
        i_half = i_fail + int(w[0]) if len(w) else None
    cands = [i for i in (i_fast, i_half) if i is not None and i <= i_rest]
    phases = [("static", t0, t_fail)]
    if not cands or peak <= v_lim:
        # The mass crept and stopped (or the run ended) before running away.
        phases += [("destabilisation", t_fail, t_rest), ("avalanche", None, None),
                   ("propagation", None, None)]
        return {"phases": phases, "peak_mean_speed": peak, "at_rest": at_rest}
    i_av = min(cands)
    t_av = max(float(t[i_av]), t_fail)
    i_pr = first_run(v < decay * peak, max(i_peak, i_av) + 1, hold)
    phases.append(("destabilisation", t_fail, t_av))
    if i_pr is None or i_pr > i_rest:
        phases += [("avalanche", t_av, t_rest), ("propagation", None, None)]
    else:
        t_pr = float(t[i_pr])
        phases += [("avalanche", t_av, t_pr), ("propagation", t_pr, t_rest)]
    return {"phases": phases, "peak_mean_speed": peak, "at_rest": at_rest}


def phase_at(phases, time):
    """The phase a time falls in (the last whose start is <= time), or "static"."""
    name = "static"
    for p, s, e in phases:
        if s is not None and time >= s - 1e-9:
            name = p
    return name


def read_scene(f):
    """The resolved scene's TOML (parameters/scene) as a dict, {} if absent or unreadable."""
    import tomllib
    if "parameters/scene" not in f:
        return {}
    s = f["parameters/scene"][()]
    try:
        return tomllib.loads(s.decode() if isinstance(s, bytes) else str(s))
    except (tomllib.TOMLDecodeError, UnicodeDecodeError):
        return {}


def text_attr(v):
    return v.decode() if isinstance(v, bytes) else str(v)


def rupture_surface(f):
    """(name, points [m, 2]) of SR: the wall with role "rupture_surface", else the one named
    "SR", else None (module docstring)."""
    if "parameters/walls" not in f:
        return None
    walls = f["parameters/walls"]
    for w in walls:
        if text_attr(walls[w].attrs.get("role", "")) == "rupture_surface":
            return w, walls[w]["points"][:]
    if "SR" in walls:
        return "SR", walls["SR"]["points"][:]
    return None


def water_line(sr_points, mass_centre, level, x_range):
    """The water table's two end points over x_range: parallel to SR's chord at `level` along
    its normal on the mass's side (protocols/landslide.cpp line_frame)."""
    import numpy as np
    a, b = sr_points[0], sr_points[-1]
    tvec = (b - a) / np.linalg.norm(b - a)
    nvec = np.array([-tvec[1], tvec[0]])
    if np.dot(mass_centre - a, nvec) < 0:
        nvec = -nvec
    p = a + level * nvec
    if abs(tvec[0]) < 1e-12:
        return None
    s = (np.asarray(x_range) - p[0]) / tvec[0]
    return p[0] + s * tvec[0], p[1] + s * tvec[1]


class DiskState:
    """The disks' layer colours and their per-frame state (submerged fraction, beyond D_c)."""

    def __init__(self, f, dc):
        import h5py
        import numpy as np
        import matplotlib.pyplot as plt
        d = f["particles/disks"]
        self.pos = d["position/value"]
        self.times = d["position/time"][:]
        self.x0 = self.pos[0]
        self.dc = dc
        names = [text_attr(m) for m in f["parameters"].attrs.get("materials", [])]
        mat = d["material"]
        # Written once at the start (its layer material); a time-dependent one: its frame 0.
        mat = mat["value"][0] if isinstance(mat, h5py.Group) else mat[:]
        base = np.asarray(mat, dtype=np.int64)
        if names:
            index = {n: k for k, n in enumerate(names)}
            base = np.array([index.get(names[m].split("~")[0], m) if m < len(names) else m
                             for m in base])
        self.layers = sorted(set(base.tolist()))
        self.layer_names = [names[m] if m < len(names) else str(m) for m in self.layers]
        cmap = plt.get_cmap("tab10")
        slot = {m: k for k, m in enumerate(self.layers)}
        self.base_colors = np.array([cmap(slot[m] % 10) for m in self.layers])
        self.colors0 = self.base_colors[[slot[m] for m in base]]

        def series(name):
            if name in d and "value" in d[name] and d[name]["value"].shape[0] == len(self.times):
                return d[name]["value"]
            return None
        self.slip = series("slip")
        self.submerged = series("submerged")
        self.weakened = series("weakened")
        self.eroded = series("eroded")  # removed by the erosion: their rows stay, not drawn
        self.from_datasets = self.weakened is not None or self.slip is not None

    def frame(self, k, x=None):
        """(colours [N, 4], submerged fraction [N] or None, beyond D_c [N] bool) at frame k."""
        import numpy as np
        if self.weakened is not None:
            beyond = np.asarray(self.weakened[k]) > 0.5
        elif self.slip is not None:
            beyond = np.asarray(self.slip[k]) > self.dc
        else:
            x = self.pos[k] if x is None else x
            beyond = np.linalg.norm(x - self.x0, axis=1) > self.dc
        colors = self.colors0.copy()
        sub = None
        if self.submerged is not None:
            sub = np.clip(np.asarray(self.submerged[k], float), 0, 1)
            blue = np.array([0.12, 0.35, 0.85])
            colors[:, :3] = (1 - 0.55 * sub[:, None]) * colors[:, :3] + 0.55 * sub[:, None] * blue
        colors[beyond, :3] *= 0.45
        if self.eroded is not None:
            colors[np.asarray(self.eroded[k]) > 0.5, 3] = 0.0  # transparent: left the run
        return colors, sub, beyond


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("run")
    ap.add_argument("prefix", nargs="?")
    ap.add_argument("--frames", nargs="+", type=int)
    ap.add_argument("--dc", type=float, default=None,
                    help="weakening distance D_c (m); default: the scene's, else 5")
    ap.add_argument("--animate", action="store_true", help="also write OUT_PREFIX.morphology.gif")
    ap.add_argument("--max-frames", type=int, default=120)
    a = ap.parse_args(argv)
    if not os.path.exists(a.run):
        print(f"plot_landslide: {a.run}: no such file", file=sys.stderr)
        return 2
    import h5py
    import numpy as np
    try:
        f = h5py.File(a.run, "r")
    except OSError as e:
        print(f"plot_landslide: {a.run}: cannot open as HDF5 ({e})", file=sys.stderr)
        return 2
    if "observables/landslide" not in f:
        print(f"plot_landslide: {a.run}: not a landslide run (no observables/landslide)",
              file=sys.stderr)
        return 2
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.collections import EllipseCollection
    from matplotlib.patches import Patch
    o = f["observables/landslide"]
    t = o["v_max/time"][:]

    def col(name):
        return o[name + "/value"][:]
    attrs = f["summary/landslide"].attrs if "summary/landslide" in f else None
    scene = read_scene(f)
    ls = scene.get("landslide", {})
    r = f["particles/disks/radius"][:]
    g = scene.get("gravity", [0.0, -9.81])
    v_lim = float(ls.get("failure_velocity", 1e-2)) * math.sqrt(math.hypot(*g) * np.mean(2 * r))
    dc = a.dc if a.dc is not None else float(ls.get("weakening_distance", 5.0))
    failure_time = float(attrs["failure_time"]) if attrs is not None and "failure_time" in attrs \
        else None
    deposit_time = float(attrs["deposit_time"]) if attrs is not None and "deposit_time" in attrs \
        else None
    level = col("water_level")
    weak = col("weakened_disks") if "weakened_disks" in o else None
    slip = col("mean_slip") if "mean_slip" in o else None
    found = detect_phases(t, col("v_mean"), weak, len(r), v_lim, failure_time, deposit_time,
                          int(ls.get("rest_steps", 200)),
                          t_start=float(f["particles/disks/position/time"][0]), slip=slip,
                          slip_limit=float(ls.get("failure_displacement", 0.1)) *
                          float(np.mean(2 * r)))
    phases = found["phases"]
    prefix = a.prefix or os.path.splitext(a.run)[0]

    def h_at(time):
        return float(np.interp(time, t, level))

    # The phases: printed, and in the JSON with each one's peak speeds.
    speeds = {k: col(k) for k in ("v_max", "v_mean", "v_front")}
    rows = []
    print(f"plot_landslide: phases of {a.run} (v_lim {v_lim:.4g} m/s, peak mean speed "
          f"{found['peak_mean_speed']:.4g} m/s):")
    for name, s, e in phases:
        row = {"name": name, "start": s, "end": e, "h_w_start": None}
        if s is not None:
            # [start, end): a boundary row belongs to the phase it starts; the last phase
            # keeps its end row.
            last = e == max(p[2] for p in phases if p[2] is not None)
            sel = (t >= s - 1e-9) & ((t <= e + 1e-9) if last else (t < e - 1e-9))
            row["h_w_start"] = h_at(s)
            for k, v in speeds.items():
                row[k + "_peak"] = float(v[sel].max()) if sel.any() else None
            print(f"  {name:16s} {s:9.3f} s to {e:9.3f} s   h_w at start {row['h_w_start']:7.3f} m"
                  f"   peak v_mean {row['v_mean_peak']:.3g} m/s")
        else:
            for k in speeds:
                row[k + "_peak"] = None
            print(f"  {name:16s} (did not happen)")
        rows.append(row)
    if not found["at_rest"]:
        print("  the mass is not at rest at the end of the run: propagation ends there")

    # The frames checked before anything is written.
    state = DiskState(f, dc)
    times = state.times
    frames = a.frames
    if not frames:
        frames = {0, len(times) - 1}
        for name, s, e in phases[1:]:
            if s is not None:
                frames.add(min(int(np.searchsorted(times, s - 1e-9)), len(times) - 1))
        frames = sorted(frames)
    bad = [k for k in frames if not -len(times) <= k < len(times)]
    if bad:
        print(f"plot_landslide: {a.run}: frame(s) {bad} out of range (0..{len(times) - 1})",
              file=sys.stderr)
        return 2
    frames = [k % len(times) for k in frames]

    fig, ax = plt.subplots(4, 1, figsize=(10, 11), sharex=True)
    ax[0].plot(t, level, color="tab:blue")
    ax[0].set_ylabel("water level h_w (m)")
    for name, label in [("N_eff_SR", "N'_SR"), ("T_SR", "T_SR"), ("U_SR", "U_SR"),
                        ("N_eff_BF", "N'_BF")]:
        ax[1].plot(t, col(name) / 1e6, label=label)
    # Rigid contacts: a step's force is impulsive in the avalanche; the axis shows the bulk of
    # the values (up to 1.5 x their 99th percentile), not the single-step spikes.
    allf = np.concatenate([np.abs(col(k)) for k in ("N_eff_SR", "T_SR", "U_SR", "N_eff_BF")])
    top = 1.5 * np.percentile(allf, 99) / 1e6
    if top > 0:
        ax[1].set_ylim(-0.05 * top, top)
    ax[1].set_ylabel("force (MN/m; spikes above clipped)")
    ax[1].legend(loc="best", fontsize=8)
    n_eff = col("N_eff_SR")
    ratio = np.where(n_eff > 0, col("T_SR") / np.where(n_eff > 0, n_eff, 1), np.nan)
    ax[2].plot(t, ratio, color="tab:red")
    ax[2].set_ylabel("T_SR / N'_SR")
    for name, label in [("v_max", "largest"), ("v_mean", "mean"), ("v_front", "front")]:
        ax[3].plot(t, speeds[name], label=label)
    ax[3].set_ylabel("speed (m/s)")
    ax[3].set_xlabel("time (s)")
    for x in ax:
        for name, s, e in phases:
            if s is not None and e > s:
                x.axvspan(s, e, color=PHASE_COLORS[name], alpha=0.6, lw=0, zorder=0)
    for name, s, e in phases:
        if s is not None and e > s:
            ax[0].text(0.5 * (s + e), 0.97, name, transform=ax[0].get_xaxis_transform(),
                       ha="center", va="top", fontsize=8, rotation=90 if e - s < 0.08 * (
                           t[-1] - t[0]) else 0)
    ax[3].legend(loc="best", fontsize=8)
    title = os.path.basename(a.run)
    t_fail = phases[1][1]
    if t_fail is not None:
        title += f": failure at t = {t_fail:.1f} s, h_w = {h_at(t_fail):.2f} m"
    ax[0].set_title(title)
    fig.tight_layout()
    fig.savefig(prefix + ".histories.png", dpi=110)
    plt.close(fig)

    sr = rupture_surface(f)
    walls = {w: f["parameters/walls/" + w + "/points"][:] for w in f["parameters/walls"]} \
        if "parameters/walls" in f else {}
    centre = state.x0.mean(axis=0)
    all_pts = np.concatenate([p for p in walls.values()] + [state.x0, state.pos[len(times) - 1]])
    x_range = (all_pts[:, 0].min(), all_pts[:, 0].max())
    legend = [Patch(color=c, label=n) for c, n in zip(state.base_colors, state.layer_names)]
    legend.append(Patch(color="0.2", label=f"beyond D_c = {dc:g} m (dark)"))
    if state.submerged is not None:
        legend.append(Patch(color=(0.12, 0.35, 0.85), label="submerged (blue tint)"))

    def draw_walls(ax):
        for w, p in walls.items():
            ax.plot(p[:, 0], p[:, 1], color="tab:red" if sr and w == sr[0] else "0.3", lw=1.2)

    def add_water(ax):
        """The water table's line, after the limits are set: it runs on under the separation
        surface, and the limits stay those of the disks and walls."""
        line = water_line(sr[1], centre, 0.0, x_range) if sr is not None else None
        if line is None:
            return None
        lim = ax.get_xlim(), ax.get_ylim()
        wl = ax.plot(*line, color="tab:blue", ls="--", lw=1.0)[0]
        ax.set_xlim(lim[0])
        ax.set_ylim(lim[1])
        return wl

    def frame_info(k, sub, beyond):
        tk = float(times[k])
        return {"index": int(k), "time": tk, "h_w": h_at(tk), "phase": phase_at(phases, tk),
                "submerged": None if sub is None else int((sub > 1e-9).sum()),
                "beyond_dc": int(beyond.sum()),
                "state": "datasets" if state.from_datasets else "positions"}

    def set_water(wl, hk):
        if wl is not None:
            wl.set_data(*water_line(sr[1], centre, hk, x_range))

    infos = []
    # A panel as tall as the section's aspect needs at 12.4 in wide (plus its title).
    y_span = all_pts[:, 1].max() - all_pts[:, 1].min()
    panel = max(2.0, 12.4 * y_span / max(x_range[1] - x_range[0], 1e-9) + 0.6)
    fig, axes = plt.subplots(len(frames), 1, figsize=(13, panel * len(frames)), squeeze=False)
    for ax, k in zip(axes[:, 0], frames):
        colors, sub, beyond = state.frame(k)
        info = frame_info(k, sub, beyond)
        infos.append(info)
        ax.add_collection(EllipseCollection(2 * r, 2 * r, 0, units="xy", offsets=state.pos[k],
                                            transOffset=ax.transData, facecolors=colors,
                                            edgecolors="none"))
        draw_walls(ax)
        ax.set_aspect("equal")
        ax.autoscale_view()
        set_water(add_water(ax), info["h_w"])
        text = f"t = {info['time']:.1f} s, h_w = {info['h_w']:.2f} m, {info['phase']}: " \
               f"{info['beyond_dc']} disks beyond D_c (dark)"
        if sub is not None:
            text += f", {info['submerged']} submerged"
        ax.set_title(text)
        print(f"plot_landslide: frame {k}: t {info['time']:.3f} s, h_w {info['h_w']:.3f} m, "
              f"{info['phase']}, beyond D_c {info['beyond_dc']}, submerged "
              f"{'-' if sub is None else info['submerged']} ({info['state']})")
    axes[0, 0].legend(handles=legend, loc="upper right", fontsize=7, ncol=2)
    fig.tight_layout()
    fig.savefig(prefix + ".morphology.png", dpi=110)
    plt.close(fig)
    wrote = [prefix + ".histories.png", prefix + ".morphology.png", prefix + ".phases.json"]

    if a.animate:
        from matplotlib.animation import PillowWriter
        n = len(times)
        picks = sorted(set(np.linspace(0, n - 1, max(1, min(n, a.max_frames))).round()
                           .astype(int).tolist()))
        fig, ax = plt.subplots(figsize=(10, max(2.0, 9.6 * y_span / max(
            x_range[1] - x_range[0], 1e-9) + 0.8)))
        colors, sub, beyond = state.frame(picks[0])
        coll = EllipseCollection(2 * r, 2 * r, 0, units="xy", offsets=state.pos[picks[0]],
                                 transOffset=ax.transData, facecolors=colors, edgecolors="none")
        ax.add_collection(coll)
        draw_walls(ax)
        ax.set_aspect("equal")
        span = np.concatenate([all_pts, state.pos[picks[len(picks) // 2]]])
        pad = 0.02 * (span[:, 0].max() - span[:, 0].min())
        ax.set_xlim(span[:, 0].min() - pad, span[:, 0].max() + pad)
        ax.set_ylim(span[:, 1].min() - pad, span[:, 1].max() + pad)
        wl = add_water(ax)
        ax.legend(handles=legend, loc="upper right", fontsize=6, ncol=2)
        title = ax.set_title("")
        fig.tight_layout()
        writer = PillowWriter(fps=10)
        with writer.saving(fig, prefix + ".morphology.gif", dpi=80):
            for k in picks:
                x = state.pos[k]
                colors, sub, beyond = state.frame(k, x)
                info = frame_info(k, sub, beyond)
                coll.set_offsets(x)
                coll.set_facecolor(colors)
                set_water(wl, info["h_w"])
                title.set_text(f"t = {info['time']:.1f} s   h_w = {info['h_w']:.2f} m   "
                               f"{info['phase']}   beyond D_c {info['beyond_dc']}")
                writer.grab_frame()
        plt.close(fig)
        wrote.append(prefix + ".morphology.gif")
        print(f"plot_landslide: animation of {len(picks)} of {n} frames")

    with open(prefix + ".phases.json", "w") as out:
        json.dump({"run": a.run, "rule": "docs/model.md, Phases of a landslide run",
                   "v_lim": v_lim, "dc": dc, "peak_mean_speed": found["peak_mean_speed"],
                   "at_rest": found["at_rest"], "phases": rows, "frames": infos}, out, indent=1)
    print("plot_landslide: wrote " + ", ".join(wrote))
    return 0


if __name__ == "__main__":
    sys.exit(main())
