#!/usr/bin/python3
"""Plots the microstructure of one frame of an offline analysis file (RUN.analysis.h5) into
PNGs: force and moment PDFs, fabric, contact populations, velocity profile and, with the run
file, the force network of the snapshot.

    /usr/bin/python3 tools/plot_microstructure.py RUN.analysis.h5 [--frame K] -o PREFIX \\
        [--run RUN.h5]

Input: the analysis file's group frames/NNNNNN (attributes step, time, volume) with the
sub-groups stress (sigma [2,2]; attributes p, q, mu_star), populations (names, count,
fraction, mu_star [4]; attributes mu_star_other, k), skeleton (attributes z, z_skeleton,
floating_fraction, nu, nu_skeleton; mask [N] uint8), pdf/fn, pdf/ft, pdf/moment (centers,
density, counts; attributes mean, alpha, alpha_err, beta, beta_err: the fits
P ~ xi^alpha below xi = 1 and P ~ exp(-beta xi) above, xi = x/<x>), fabric (attributes a,
theta, xi0, stress_angle, mean_fn; class_lower, class_upper, class_xi, class_fraction,
a_prime, mu_star) and profile (y, vx_mean, dx_mean, count). --frame K picks frames/<K as
6 digits>; a negative K counts from the end (default -1: the last frame).

Output (a PNG is skipped, with a warning, when its sub-group is missing):
  PREFIX_pdf.png          P(xi) of f_n, |f_t| and |M| on log-log and semi-log axes, with the
                          fitted power law (xi < 1) and exponential (xi > 1); amplitudes are
                          least-squares intercepts for the stored slopes
  PREFIX_fabric.png       polar contact-orientation distribution P(theta): a histogram of the
                          normals of the force-carrying disk-disk contacts of the run's
                          snapshot (with --run) and the fabric's 1 + a cos 2(theta - theta_F),
                          with the major stress direction; a'(xi) and mu*(xi) of the force
                          classes with xi0 marked
  PREFIX_populations.png  fractions and partial mu* of s-nr, ns-r, s-r, ns-nr (k in the title)
  PREFIX_profile.png      <v_x>(y) and <x - x0>(y)
  PREFIX_network.png      (--run) the force network of the snapshot at the frame's step:
                          disks as faint circles (skeleton and floating disks shaded apart
                          when the mask is there), every contact with f_n > 0 as a segment
                          between the centres (to the contact point for a wall contact), width
                          proportional to f_n, strong (f_n > <f_n>) and weak forces in two
                          colours; segments crossing the periodic boundary are split there
The default PREFIX is the analysis file's name without .h5.

--run RUN.h5: the talus output file of the run (contacts/frames/*, particles/disks): its
contact snapshot with the frame's step (else the one with the frame's name, warned) and the
particle frame with that step (else the nearest, warned).

Exit status 0 on success, 2 on bad input (missing file, not HDF5, no frames, no such frame,
--run without a matching contact snapshot or without disks).
"""
import argparse
import math
import os
import sys

import matplotlib

matplotlib.use("Agg")
import h5py  # noqa: E402
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.collections import LineCollection, PatchCollection  # noqa: E402
from matplotlib.lines import Line2D  # noqa: E402
from matplotlib.patches import Circle, Patch  # noqa: E402

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import talus_h5  # noqa: E402

FRAMES = talus_h5.ANALYSIS_FRAMES
CONTACT_FRAMES = talus_h5.CONTACT_FRAMES

PDF_QUANTITIES = tuple(zip(talus_h5.ANALYSIS_PDFS, ("f_n", "|f_t|", "|M|"), ("N/m", "N/m", "N"),
                           ("tab:blue", "tab:orange", "tab:green")))
POPULATION_COLORS = {"s-nr": "tab:red", "ns-r": "tab:blue", "s-r": "tab:purple",
                     "ns-nr": "tab:green"}
POPULATION_TEXT = {"s-nr": "sliding,\nnot rolling", "ns-r": "rolling,\nnot sliding",
                   "s-r": "sliding and\nrolling", "ns-nr": "neither"}
STRONG_COLOR, WEAK_COLOR = "#b2182b", "#2166ac"
SKELETON_FACE, FLOATING_FACE = "#e4e4e4", "#ffedc2"


class InputError(Exception):
    """Bad input: printed as 'plot_microstructure: <message>', exit status 2."""


def warn(message):
    print("plot_microstructure: warning: " + message, file=sys.stderr)


to_str = talus_h5.to_str


def attr(g, name, default=float("nan")):
    """A scalar attribute as a float (NaN when missing)."""
    if name not in g.attrs:
        return default
    v = np.asarray(g.attrs[name])
    try:
        return float(v.reshape(-1)[0]) if v.size else default
    except (TypeError, ValueError):
        return default


def fmt(value, error=None, digits=3):
    """'v ± e', 'v' or 'n/a' for NaN."""
    if value is None or not math.isfinite(value):
        return "n/a"
    text = "%.*g" % (digits, value)
    if error is not None and math.isfinite(error) and error > 0:
        text += " ± %.2g" % error
    return text


def open_h5(path, what):
    if not os.path.exists(path):
        raise InputError("%s: no such file" % path)
    try:
        return h5py.File(path, "r")
    except OSError as e:
        raise InputError("%s: cannot open as HDF5 (%s): %s" % (path, what, e))


# ---- analysis file ---------------------------------------------------------------------
def pick_frame(f, path, k):
    """Name of the analysis frame K (see --frame)."""
    if FRAMES not in f or not isinstance(f[FRAMES], h5py.Group) or not len(f[FRAMES]):
        raise InputError("%s: no %s/ group with frames (not an analysis file?)" % (path, FRAMES))
    names = sorted(f[FRAMES].keys())
    if k < 0:
        if -k > len(names):
            raise InputError("%s: --frame %d: only %d frames" % (path, k, len(names)))
        return names[k]
    name = "%06d" % k
    if name not in f[FRAMES]:
        shown = ", ".join(names[:5]) + (" …" if len(names) > 5 else "")
        raise InputError("%s: no %s (frames: %s)" % (path, talus_h5.analysis_frame_path(name),
                                                     shown))
    return name


def read_datasets(g, names):
    return {n: g[n][...] for n in names if n in g and isinstance(g[n], h5py.Dataset)}


def load_analysis(path, k):
    """The frame's content as nested dicts (missing sub-groups are absent)."""
    with open_h5(path, "analysis file") as f:
        name = pick_frame(f, path, k)
        g = f[talus_h5.analysis_frame_path(name)]
        out = {"name": name, "step": attr(g, "step"), "time": attr(g, "time"),
               "volume": attr(g, "volume")}
        if "stress" in g:
            s = g["stress"]
            out["stress"] = dict(read_datasets(s, ("sigma",)),
                                 **{a: attr(s, a) for a in ("p", "q", "mu_star")})
        if "populations" in g:
            s = g["populations"]
            d = read_datasets(s, ("names", "count", "fraction", "mu_star"))
            if "names" in d:
                d["names"] = [to_str(x) for x in np.asarray(d["names"]).reshape(-1)]
            d.update({a: attr(s, a) for a in ("mu_star_other", "k")})
            out["populations"] = d
        if "skeleton" in g:
            s = g["skeleton"]
            d = read_datasets(s, ("mask",))
            d.update({a: attr(s, a) for a in ("z", "z_skeleton", "floating_fraction", "nu",
                                              "nu_skeleton")})
            out["skeleton"] = d
        pdfs = {}
        for q, _, _, _ in PDF_QUANTITIES:
            key = "pdf/" + q
            if key in g and isinstance(g[key], h5py.Group):
                s = g[key]
                d = read_datasets(s, ("centers", "density", "counts", "edges"))
                d.update({a: attr(s, a) for a in ("mean", "alpha", "alpha_err", "beta",
                                                  "beta_err")})
                if "centers" in d and "density" in d:
                    pdfs[q] = d
        if pdfs:
            out["pdf"] = pdfs
        if "fabric" in g:
            s = g["fabric"]
            d = read_datasets(s, ("class_lower", "class_upper", "class_xi", "class_fraction",
                                  "a_prime", "mu_star"))
            d.update({a: attr(s, a) for a in ("a", "theta", "xi0", "stress_angle", "mean_fn")})
            out["fabric"] = d
        if "profile" in g:
            d = read_datasets(g["profile"], ("y", "vx_mean", "dx_mean", "count"))
            if "y" in d:
                out["profile"] = d
    return out


# ---- run file --------------------------------------------------------------------------
def load_run(path, frame):
    """The run's contact snapshot and particle frame at the analysis frame's step."""
    with open_h5(path, "run file") as f:
        if CONTACT_FRAMES not in f or not len(f[CONTACT_FRAMES]):
            raise InputError("%s: no contact snapshots (%s)" % (path, CONTACT_FRAMES))
        cf = f[CONTACT_FRAMES]
        names = sorted(cf.keys())
        steps = {n: attr(cf[n], "step") for n in names}
        match = [n for n in names if steps[n] == frame["step"]]
        if match:
            cname = match[0]
        elif frame["name"] in cf:
            cname = frame["name"]
            warn("%s: no contact snapshot at step %s: using %s (step %s)" % (
                path, fmt(frame["step"], digits=12), talus_h5.contact_frame_path(cname),
                fmt(steps[cname], digits=12)))
        else:
            raise InputError("%s: no contact snapshot at step %s (analysis frame %s)" % (
                path, fmt(frame["step"], digits=12), frame["name"]))
        c = cf[cname]
        missing = [n for n in ("body_i", "body_j", "normal", "force") if n not in c]
        if missing:
            raise InputError("%s: %s has no %s" % (path, talus_h5.contact_frame_path(cname),
                                                   ", ".join(missing)))
        contacts = {n: c[n][...] for n in ("body_i", "body_j", "point", "normal", "force",
                                           "moment") if n in c}
        contacts["name"], contacts["step"] = cname, steps[cname]
        disks = None
        d = f[talus_h5.DISKS] if talus_h5.DISKS in f else None
        if d is not None and "position" in d and "radius" in d:
            psteps = d["position/step"][...] if "step" in d["position"] else None
            nframes = d["position/value"].shape[0]
            if nframes:
                if psteps is None or not len(psteps):
                    idx = nframes - 1
                    warn("%s: no %s: using the last frame"
                         % (path, talus_h5.disk_path("position", "step")))
                else:
                    idx = int(np.argmin(np.abs(psteps.astype(float) - contacts["step"])))
                    if psteps[idx] != contacts["step"]:
                        warn("%s: no particle frame at step %s: using frame %d (step %d)" % (
                            path, fmt(contacts["step"], digits=12), idx, psteps[idx]))
                disks = {"position": d["position/value"][idx], "radius": d["radius"][...]}
                box = d["box"] if "box" in d else None
                disks["x_range"] = None
                if box is not None and "boundary" in box.attrs:
                    boundary = [to_str(b) for b in np.asarray(box.attrs["boundary"]).reshape(-1)]
                    if boundary and boundary[0] == "periodic":
                        if "x_range" in box.attrs:
                            disks["x_range"] = tuple(float(x) for x in box.attrs["x_range"])
                        else:
                            warn("%s: periodic box without x_range: drawn as non-periodic"
                                 % path)
    return {"path": path, "contacts": contacts, "disks": disks}


def normal_forces(c):
    return np.einsum("ij,ij->i", c["force"], c["normal"])


# ---- PDFs ------------------------------------------------------------------------------
def fit_lines(d):
    """(xs, ys) of the power law on xi < 1 and of the exponential on xi > 1, or None each."""
    x, p = np.asarray(d["centers"], float), np.asarray(d["density"], float)
    if "edges" in d and len(d["edges"]) == len(x) + 1:
        e = np.asarray(d["edges"], float)
        lo, hi = e[:-1], e[1:]
        with np.errstate(invalid="ignore"):
            xlog = np.sqrt(lo * hi)
    else:
        lo = hi = x
        xlog = x
    ok = np.isfinite(p) & (p > 0)
    power = expo = None
    alpha, beta = d.get("alpha", np.nan), d.get("beta", np.nan)
    sel = ok & (lo > 0) & (hi <= 1) & (xlog > 0)
    if math.isfinite(alpha) and np.any(sel):
        c0 = np.mean(np.log(p[sel]) - alpha * np.log(xlog[sel]))
        xs = np.geomspace(xlog[sel].min(), 1.0, 50)
        power = (xs, np.exp(c0) * xs ** alpha)
    sel = ok & (lo >= 1)
    if math.isfinite(beta) and np.any(sel):
        c0 = np.mean(np.log(p[sel]) + beta * x[sel])
        xs = np.linspace(1.0, x[sel].max(), 50)
        expo = (xs, np.exp(c0 - beta * xs))
    return power, expo


def plot_pdf(frame, out, where):
    pdfs = frame["pdf"]
    fig, axes = plt.subplots(1, 2, figsize=(13, 5.2))
    for q, symbol, unit, color in PDF_QUANTITIES:
        if q not in pdfs:
            continue
        d = pdfs[q]
        x, p = np.asarray(d["centers"], float), np.asarray(d["density"], float)
        ok = np.isfinite(x) & np.isfinite(p) & (p > 0) & (x > 0)
        power, expo = fit_lines(d)
        mean = "⟨%s⟩ = %s %s" % (symbol, fmt(d["mean"]), unit)
        for ax, fit, text in ((axes[0], power, "α = " + fmt(d["alpha"], d["alpha_err"])),
                              (axes[1], expo, "β = " + fmt(d["beta"], d["beta_err"]))):
            ax.plot(x[ok], p[ok], "o-", color=color, ms=3.5, lw=0.8,
                    label="%s (%s)" % (symbol, mean))
            if fit is not None:
                ax.plot(fit[0], fit[1], "--", color=color, lw=2.0, alpha=0.85,
                        label="  fit: %s" % text)
    for ax in axes:
        ax.axvline(1.0, color="0.6", lw=0.8)
        ax.set_yscale("log")
        ax.set_ylabel("probability density P(ξ)")
        ax.grid(alpha=0.3, which="both")
        ax.legend(fontsize=8, loc="lower left")
    axes[0].set_xscale("log")
    axes[0].set_xlabel("ξ = x / ⟨x⟩  (log)")
    axes[0].set_title("(a) log-log: P ∝ ξ^α for ξ < 1")
    axes[1].set_xlabel("ξ = x / ⟨x⟩")
    axes[1].set_title("(b) semi-log: P ∝ exp(−βξ) for ξ > 1")
    fig.suptitle("force and moment PDFs, x = f_n, |f_t|, |M| — " + where)
    save(fig, out)


# ---- fabric ----------------------------------------------------------------------------
def contact_angles(run):
    """Normal directions (rad, both n and -n) of the force-carrying disk-disk contacts."""
    c = run["contacts"]
    fn = normal_forces(c)
    sel = (fn > 0) & (c["body_j"] >= 0)
    n = c["normal"][sel]
    theta = np.arctan2(n[:, 1], n[:, 0])
    return np.concatenate([theta, theta + np.pi]) % (2 * np.pi)


def plot_fabric(frame, run, out, where):
    fab = frame["fabric"]
    fig = plt.figure(figsize=(15, 6.4))
    fig.subplots_adjust(left=0.03, right=0.985, bottom=0.25, top=0.85, wspace=0.28)
    ax = fig.add_subplot(1, 3, 1, projection="polar")
    a, theta_f = fab.get("a", np.nan), fab.get("theta", np.nan)
    t = np.linspace(0, 2 * np.pi, 361)
    rmax = 0.0
    if run is not None:
        angles = contact_angles(run)
        if len(angles):
            nb = 36
            counts, edges = np.histogram(angles, bins=nb, range=(0, 2 * np.pi))
            density = counts / (len(angles) * (2 * np.pi / nb))
            ax.bar(edges[:-1], density, width=2 * np.pi / nb, align="edge", color="0.75",
                   edgecolor="0.45", lw=0.5,
                   label="P(θ) (1/rad): %d force-carrying disk-disk\ncontacts of the snapshot"
                   % (len(angles) // 2))
            rmax = max(rmax, float(density.max()))
        else:
            warn("%s: no force-carrying disk-disk contact in the snapshot" % run["path"])
    if math.isfinite(a) and math.isfinite(theta_f):
        r = (1 + a * np.cos(2 * (t - theta_f))) / (2 * np.pi)
        ax.plot(t, r, "-", color="tab:red", lw=2.0,
                label="(1 + a cos 2(θ − θ_F)) / 2π\na = %s, θ_F = %.1f°" % (
                    fmt(a), math.degrees(theta_f)))
        rmax = max(rmax, float(r.max()))
    rmax = rmax * 1.1 if rmax > 0 else 1 / math.pi
    sa = fab.get("stress_angle", np.nan)
    if math.isfinite(sa):
        ax.plot([sa, sa + np.pi], [rmax, rmax], color="k", lw=0)  # keeps the limit
        ax.annotate("", xy=(sa, rmax), xytext=(sa + np.pi, rmax),
                    arrowprops=dict(arrowstyle="<->", color="k", lw=1.2, ls="--"))
        ax.plot([], [], "k--", lw=1.2, label="major stress direction θ_s = %.1f°"
                % math.degrees(sa))
    ax.set_ylim(0, rmax)
    ax.set_title("(a) contact orientations", pad=14)
    ax.tick_params(labelsize=7)
    ax.legend(fontsize=8, loc="upper center", bbox_to_anchor=(0.5, -0.08))

    xi0 = fab.get("xi0", np.nan)
    xi = np.asarray(fab.get("class_xi", []), float)
    for i, (key, ylabel, label) in enumerate((
            ("a_prime", "signed anisotropy a'(ξ)", "(b) anisotropy of the force classes"),
            ("mu_star", "partial friction coefficient μ*(ξ)",
             "(c) friction carried by the force classes"))):
        ax = fig.add_subplot(1, 3, 2 + i)
        if key in fab and len(xi):
            y = np.asarray(fab[key], float)
            ok = np.isfinite(xi) & np.isfinite(y)
            ax.plot(xi[ok], y[ok], "o-", color="tab:blue", ms=4, lw=1.0,
                    label=("a'(ξ) of class ξ (stress frame)" if key == "a_prime"
                           else "μ*(ξ) of class ξ"))
            if key == "mu_star":
                cum = np.cumsum(np.where(np.isfinite(y), y, 0.0))
                ax.plot(xi[ok], cum[ok], "s--", color="tab:orange", ms=3, lw=1.0,
                        label="Σ μ* of the classes up to ξ")
                total = frame.get("stress", {}).get("mu_star", np.nan)
                if math.isfinite(total):
                    ax.axhline(total, color="k", ls=":", lw=1.2, label="μ* = %s" % fmt(total))
        else:
            ax.text(0.5, 0.5, "no fabric/class_xi, %s" % key, transform=ax.transAxes,
                    ha="center", va="center", color="0.5")
        ax.axhline(0.0, color="0.6", lw=0.8)
        if math.isfinite(xi0):
            ax.axvline(xi0, color="tab:red", ls="--", lw=1.3, label="ξ0 = %s" % fmt(xi0))
        ax.axvline(1.0, color="0.6", lw=0.6, ls=":")
        ax.set_xlabel("ξ = f_n / ⟨f_n⟩ (class mean)")
        ax.set_ylabel(ylabel)
        ax.set_title(label)
        ax.grid(alpha=0.3)
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=8, loc="best")
    mean_fn = fab.get("mean_fn", np.nan)
    fig.suptitle("fabric — %s — ⟨f_n⟩ = %s N/m" % (where, fmt(mean_fn)))
    save(fig, out, tight=False)


# ---- populations -----------------------------------------------------------------------
def plot_populations(frame, out, where):
    pop = frame["populations"]
    names = pop.get("names") or ["s-nr", "ns-r", "s-r", "ns-nr"]
    n = len(names)
    colors = [POPULATION_COLORS.get(nm, "0.5") for nm in names]
    ticks = ["%s\n%s" % (nm, POPULATION_TEXT.get(nm, "")) for nm in names]
    fig, axes = plt.subplots(1, 2, figsize=(12, 5))
    x = np.arange(n)
    ax = axes[0]
    if "fraction" in pop:
        frac = np.asarray(pop["fraction"], float)[:n]
        bars = ax.bar(x[:len(frac)], frac, color=colors[:len(frac)], edgecolor="k", lw=0.6)
        counts = np.asarray(pop["count"]).reshape(-1) if "count" in pop else None
        for i, b in enumerate(bars):
            text = "%.3f" % frac[i] + ("\n(%d)" % counts[i] if counts is not None
                                        and i < len(counts) else "")
            ax.annotate(text, (b.get_x() + b.get_width() / 2, b.get_height()),
                        textcoords="offset points", xytext=(0, 3), ha="center", fontsize=8)
        ax.set_ylim(0, max(1e-9, float(np.nanmax(frac))) * 1.25)
    ax.set_xticks(x, ticks, fontsize=8)
    ax.set_ylabel("fraction of the force-carrying contacts")
    ax.set_title("(a) population fractions (count)")
    ax.grid(alpha=0.3, axis="y")

    ax = axes[1]
    mu_total = frame.get("stress", {}).get("mu_star", np.nan)
    other = pop.get("mu_star_other", np.nan)
    if "mu_star" in pop:
        mu = np.asarray(pop["mu_star"], float)[:n]
        xs, ys, cs = list(x[:len(mu)]), list(mu), colors[:len(mu)]
        labels = ticks[:len(mu)]
        if math.isfinite(other):
            xs.append(n)
            ys.append(other)
            cs = cs + ["0.7"]
            labels = labels + ["other\n(no force)"]
        bars = ax.bar(xs, ys, color=cs, edgecolor="k", lw=0.6)
        for b, v in zip(bars, ys):
            ax.annotate("%.3f" % v, (b.get_x() + b.get_width() / 2, max(v, 0.0)),
                        textcoords="offset points", xytext=(0, 3), ha="center", fontsize=8)
        ax.set_xticks(xs, labels, fontsize=8)
        total = float(np.nansum(ys))
        ax.axhline(total, color="k", ls="--", lw=1.0, label="sum = %.3f" % total)
        if math.isfinite(mu_total):
            ax.axhline(mu_total, color="tab:red", ls=":", lw=1.4,
                       label="μ* (stress) = %.3f" % mu_total)
        ax.legend(fontsize=8, loc="best")
        top = max([0.0, total] + [v for v in ys if math.isfinite(v)])
        ax.set_ylim(min(0.0, float(np.nanmin(ys)) * 1.2), top * 1.2 if top > 0 else 1.0)
    ax.axhline(0.0, color="0.4", lw=0.8)
    ax.set_ylabel("partial friction coefficient μ*_P")
    ax.set_title("(b) partial μ* = (σᴾxy + σᴾyx)/(σxx + σyy)")
    ax.grid(alpha=0.3, axis="y")
    k = pop.get("k", np.nan)
    fig.suptitle("contact populations — %s\nk = (μ*s-nr − μ*ns-r)/(μ*s-nr + μ*ns-r) = %s"
                 % (where, fmt(k)))
    save(fig, out)


# ---- profile ---------------------------------------------------------------------------
def plot_profile(frame, out, where):
    prof = frame["profile"]
    y = np.asarray(prof["y"], float)
    count = np.asarray(prof["count"]).reshape(-1) if "count" in prof else None
    fig, axes = plt.subplots(1, 2, figsize=(11, 5.5), sharey=True)
    for ax, key, xlabel, title in (
            (axes[0], "vx_mean", "mean velocity ⟨v_x⟩ (m/s)", "(a) velocity profile"),
            (axes[1], "dx_mean", "mean displacement ⟨x − x0⟩ (m)", "(b) displacement profile")):
        if key in prof:
            v = np.asarray(prof[key], float)
            ok = np.isfinite(v) & np.isfinite(y)
            if count is not None and len(count) == len(y):
                ok &= count > 0
            ax.plot(v[ok], y[ok], "o-", ms=3.5, lw=1.0, color="tab:blue")
        else:
            ax.text(0.5, 0.5, "no profile/" + key, transform=ax.transAxes, ha="center",
                    va="center", color="0.5")
        ax.axvline(0.0, color="0.6", lw=0.8)
        ax.set_xlabel(xlabel)
        ax.set_title(title)
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("height y (m)")
    fig.suptitle("profiles across the shear cell — " + where)
    save(fig, out)


# ---- force network ---------------------------------------------------------------------
def wrap(x, x_range):
    lo, hi = x_range
    return lo + np.mod(x - lo, hi - lo)


def network_segments(p, q, x_range=None):
    """Segments from the points p [M,2] to q [M,2]; with a periodic x_range both are wrapped
    into it, q is taken at its image nearest p and a segment that crosses the boundary is
    split there into two pieces, one at each side. Returns (segments [K,2,2], owner [K]):
    owner is the row of p/q a piece comes from."""
    p, q = np.asarray(p, float).reshape(-1, 2), np.asarray(q, float).reshape(-1, 2)
    rows = np.arange(len(p))
    if x_range is None:
        return np.stack([p, q], axis=1), rows
    lo, hi = x_range
    length = hi - lo
    p = np.column_stack([wrap(p[:, 0], x_range), p[:, 1]])
    q = np.column_stack([wrap(q[:, 0], x_range), q[:, 1]])
    qi = q.copy()  # the image of q nearest p, possibly outside [lo, hi)
    qi[:, 0] -= length * np.round((q[:, 0] - p[:, 0]) / length)
    cross = (qi[:, 0] >= hi) | (qi[:, 0] < lo)
    whole = np.stack([p[~cross], qi[~cross]], axis=1)
    pc, qc, qw = p[cross], qi[cross], q[cross]
    xb = np.where(qc[:, 0] >= hi, hi, lo)
    t = (xb - pc[:, 0]) / (qc[:, 0] - pc[:, 0])
    yb = pc[:, 1] + t * (qc[:, 1] - pc[:, 1])
    first = np.stack([pc, np.column_stack([xb, yb])], axis=1)
    other = np.where(xb == hi, lo, hi)
    second = np.stack([np.column_stack([other, yb]), qw], axis=1)
    segments = np.concatenate([whole, first, second]).reshape(-1, 2, 2)
    owner = np.concatenate([rows[~cross], rows[cross], rows[cross]])
    return segments, owner


def disk_images(position, radius, x_range):
    """Centres and radii of the disks, plus the images of those crossing a periodic side."""
    if x_range is None:
        return position, radius, np.arange(len(radius))
    lo, hi = x_range
    length = hi - lo
    pos = np.column_stack([wrap(position[:, 0], x_range), position[:, 1]])
    rows = np.arange(len(radius))
    left = pos[:, 0] - radius < lo
    right = pos[:, 0] + radius > hi
    img_l = pos[left] + [length, 0.0]
    img_r = pos[right] - [length, 0.0]
    return (np.concatenate([pos, img_l, img_r]),
            np.concatenate([radius, radius[left], radius[right]]),
            np.concatenate([rows, rows[left], rows[right]]))


def plot_network(frame, run, out, where):
    c, disks = run["contacts"], run["disks"]
    pos, radius = np.asarray(disks["position"], float), np.asarray(disks["radius"], float)
    n = len(radius)
    x_range = disks["x_range"]
    fn = normal_forces(c)
    bi, bj = c["body_i"].astype(np.int64), c["body_j"].astype(np.int64)
    valid = (bi >= 0) & (bi < n) & (bj < n)
    if not np.all(valid):
        warn("%s: %d contacts name disks outside 0..%d: skipped" % (
            run["path"], int(np.sum(~valid)), n - 1))
    carrying = valid & (fn > 0)
    wall = carrying & (bj < 0)
    if np.any(wall) and "point" not in c:
        warn("%s: no contact points: wall contacts not drawn" % run["path"])
        carrying &= bj >= 0
        wall[:] = False
    idx = np.nonzero(carrying)[0]
    p = pos[bi[idx]]
    q = np.where((bj[idx] >= 0)[:, None], pos[np.maximum(bj[idx], 0)],
                 c["point"][idx] if "point" in c else 0.0)
    segments, owner = network_segments(p, q, x_range)
    force = fn[idx][owner]
    mean_fn = float(np.mean(fn[idx])) if len(idx) else float("nan")

    # Extent and figure size from the disks.
    if x_range is not None:
        xlo, xhi = x_range
    else:
        xlo, xhi = float(np.min(pos[:, 0] - radius)), float(np.max(pos[:, 0] + radius))
    ylo, yhi = float(np.min(pos[:, 1] - radius)), float(np.max(pos[:, 1] + radius))
    pad = 0.5 * float(np.mean(radius))
    ylo, yhi = ylo - pad, yhi + pad
    if x_range is None:
        xlo, xhi = xlo - pad, xhi + pad
    width_in, left_in, right_in, top_in, bottom_in = 10.0, 0.7, 0.2, 0.75, 1.15
    aspect = (yhi - ylo) / max(xhi - xlo, 1e-300)
    axes_w = width_in - left_in - right_in
    axes_h = min(max(axes_w * aspect, 2.0), 14.0)  # equal aspect shrinks the other side
    height = axes_h + top_in + bottom_in
    fig, ax = plt.subplots(figsize=(width_in, height))
    fig.subplots_adjust(left=left_in / width_in, right=1 - right_in / width_in,
                        top=1 - top_in / height, bottom=bottom_in / height)

    # Disks: faint circles, skeleton / floating shaded apart when the mask is there.
    mask = frame.get("skeleton", {}).get("mask")
    if mask is not None and len(mask) != n:
        warn("skeleton mask has %d entries for %d disks: not used" % (len(mask), n))
        mask = None
    centres, radii, rows = disk_images(pos, radius, x_range)
    if mask is not None:
        faces = [SKELETON_FACE if m > 0 else FLOATING_FACE for m in np.asarray(mask)[rows]]
    else:
        faces = "none"
    circles = PatchCollection([Circle(xy, r) for xy, r in zip(centres, radii)],
                              facecolors=faces, edgecolors="0.55", linewidths=0.35, zorder=1)
    ax.add_collection(circles)

    # Walls: a line through the contact points of each wall that has some.
    if np.any(wall):
        for w in np.unique(bj[wall]):
            ys = c["point"][wall & (bj == w), 1]
            if np.ptp(ys) < 0.2 * float(np.mean(radius)):
                ax.axhline(float(np.mean(ys)), color="0.25", lw=1.5, zorder=2)

    # Forces: width proportional to f_n, strong over weak.
    ax.set_xlim(xlo, xhi)
    ax.set_ylim(ylo, yhi)
    ax.set_aspect("equal")
    scale = min(axes_w / (xhi - xlo), axes_h / (yhi - ylo))  # inches per metre
    diameter_pt = 2.0 * float(np.mean(radius)) * scale * 72.0
    unit_lw = max(0.2, 0.08 * diameter_pt)  # line width (points) at f_n = <f_n>
    if len(segments) and math.isfinite(mean_fn) and mean_fn > 0:
        lw = np.clip(unit_lw * force / mean_fn, 0.1, max(0.45 * diameter_pt, unit_lw))
        strong = force > mean_fn
        for sel, color, z in ((~strong, WEAK_COLOR, 3), (strong, STRONG_COLOR, 4)):
            if np.any(sel):
                ax.add_collection(LineCollection(segments[sel], linewidths=lw[sel],
                                                 colors=color, capstyle="round", zorder=z))
    if x_range is not None:
        for xb in x_range:
            ax.axvline(xb, color="0.4", lw=0.8, ls=":", zorder=5)

    handles = [Line2D([], [], color=STRONG_COLOR, lw=3.0),
               Line2D([], [], color=WEAK_COLOR, lw=1.2)]
    names = ["strong: f_n > ⟨f_n⟩ (%d)" % int(np.sum(fn[idx] > mean_fn)),
             "weak: f_n ≤ ⟨f_n⟩ (%d)" % int(np.sum(fn[idx] <= mean_fn))]
    if mask is not None:
        sk = frame["skeleton"]
        handles += [Patch(facecolor=SKELETON_FACE, edgecolor="0.55"),
                    Patch(facecolor=FLOATING_FACE, edgecolor="0.55")]
        names += ["skeleton disk (Z' = %s)" % fmt(sk.get("z_skeleton")),
                  "floating disk (%s of N)" % fmt(sk.get("floating_fraction"))]
    if x_range is not None:
        handles.append(Line2D([], [], color="0.4", lw=0.8, ls=":"))
        names.append("periodic boundary")
    ax.legend(handles, names, fontsize=8, loc="upper center", bbox_to_anchor=(0.5, -0.06),
              ncol=min(len(names), 3), frameon=False)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.tick_params(labelsize=8)
    ax.set_title("force network — %s\n%s contacts/frames/%s: %d force-carrying contacts, "
                 "⟨f_n⟩ = %s N/m; line width ∝ f_n" % (
                     where, os.path.basename(run["path"]), c["name"], len(idx), fmt(mean_fn)),
                 fontsize=9)
    save(fig, out, tight=False)


# ---- main ------------------------------------------------------------------------------
def save(fig, out, tight=True):
    if tight:
        fig.tight_layout()
    try:
        fig.savefig(out, dpi=110)
    except OSError as e:
        raise InputError("cannot write %s: %s" % (out, e))
    finally:
        plt.close(fig)
    print("wrote " + out)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("analysis", metavar="RUN.analysis.h5")
    ap.add_argument("--frame", type=int, default=-1, metavar="K",
                    help="frame frames/<K as 6 digits>, negative from the end (default -1)")
    ap.add_argument("-o", "--output", metavar="PREFIX",
                    help="output prefix (default: the analysis file without .h5)")
    ap.add_argument("--run", metavar="RUN.h5",
                    help="the run's output file: contact orientations and the force network")
    args = ap.parse_args()
    try:
        frame = load_analysis(args.analysis, args.frame)
        run = load_run(args.run, frame) if args.run else None
        if run is not None and run["disks"] is None:
            raise InputError("%s: no particles/disks/position and radius: no network"
                             % args.run)
        prefix = args.output or os.path.splitext(args.analysis)[0]
        where = "%s frame %s (step %s, t = %s s)" % (
            os.path.basename(args.analysis), frame["name"], fmt(frame["step"], digits=12),
            fmt(frame["time"], digits=6))
        written = 0
        for key, suffix, plot in (("pdf", "pdf", plot_pdf), ("fabric", "fabric", plot_fabric),
                                  ("populations", "populations", plot_populations),
                                  ("profile", "profile", plot_profile)):
            if key not in frame:
                warn("%s: frames/%s has no %s: %s_%s.png not written" % (
                    args.analysis, frame["name"], key, prefix, suffix))
                continue
            out = "%s_%s.png" % (prefix, suffix)
            if plot is plot_fabric:
                plot(frame, run, out, where)
            else:
                plot(frame, out, where)
            written += 1
        if run is not None:
            plot_network(frame, run, "%s_network.png" % prefix, where)
            written += 1
    except InputError as e:
        print("plot_microstructure: %s" % e, file=sys.stderr)
        return 2
    if not written:
        print("plot_microstructure: %s: frames/%s has nothing to plot" % (
            args.analysis, frame["name"]), file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
