#!/usr/bin/python3
"""Orientation and thickness of the shear bands of a biaxial run (thesis Fig. 3.5b).

    /usr/bin/python3 tools/shear_bands.py RUN.h5 [-o PREFIX] [--from-step K] [--to-step K]

The field is each disk's rotation |Δθ| between two particle frames of RUN.h5: by default the
first frame of the shear stage (observables/biaxial/stage: the first row of stage 1, the
frame at or after it) and the last frame; the thesis shows the bands by these rotations
(Fig. 3.5b). Disks closer than 2 ⟨d⟩ to the sample's edges at the last frame (membranes,
walls; the edges are the 1st and 99th percentiles of the disks' x and y, so that a few ejected
disks do not count) are left out, and the rotations are clipped at their 99th percentile.

Band search (a discrete Radon transform): for every direction β of a band from 1° to 179°
(from the x axis, counter-clockwise, 1° apart), the disks are binned by their distance
s = −x sin β + y cos β across the band (bins of ⟨d⟩); the profile is the mean |Δθ| per bin
(bins with at least 3 disks and a quarter of the median count: not the corners); its score
is the sum of the squared excesses over its median, its contrast the largest excess, both
away from the profile's 3 end bins (a band crosses the sample; a corner of it is not a band).
A band across the direction makes the profile sharpest: the band is the direction of highest
score, the conjugate band the highest score on the other side of the vertical (β < 90°
against β > 90°), if its contrast is at least half the band's (else null: one band). A band's thickness is the width of the contiguous run
of bins around the profile's maximum that stay above half-way from the median to the maximum
(a full width at half maximum), in ⟨d⟩. Its orientation is reported as β folded into
[0°, 90°] (the angle between the band and the horizontal; the thesis: ≈ 60°, thickness
≈ 10 ⟨d⟩ at the end of its tests).

Writes PREFIX.json (default: <RUN stem>.bands) with the frames used, ⟨d⟩, both bands
(beta_deg, orientation_deg, thickness_d, contrast, peak_s) and PREFIX.png (the disks coloured
by |Δθ| with the bands' centre lines, and both profiles). As a module: measure(path, ...)
returns the same dict.
Exit status 0, 2 bad input (no such file, not a biaxial run, fewer than two frames).
"""
import argparse
import json
import math
import os
import sys

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import talus_h5  # noqa: E402

EDGE_D = 2.0  # disks within this many <d> of the edges are left out
MIN_PER_BIN = 3
CONJUGATE_CONTRAST = 0.5  # a conjugate band stands out at least half as much as the band
END_BINS = 3  # a band crosses the sample: its maximum is not in the profile's 3 end bins


class InputError(Exception):
    pass


def frames_of(f):
    try:
        steps = f[talus_h5.disk_path("position", "step")][()]
    except KeyError:
        raise InputError("no %s frames" % talus_h5.disk_path("position"))
    if len(steps) < 2:
        raise InputError("%d particle frame(s): two are needed" % len(steps))
    return steps


def shear_start(f):
    try:
        stage = f[talus_h5.observable_path("stage", "biaxial")][()]
        step = f[talus_h5.observable_path("stage", "biaxial", "step")][()]
    except KeyError:
        raise InputError("no %s (not a biaxial run?)"
                         % talus_h5.observable_path("stage", "biaxial", None))
    rows = np.nonzero(stage >= 1)[0]
    if len(rows) == 0:
        raise InputError("the run never reached its shear stage")
    return int(step[rows[0]])


def profile(x, y, rot, beta, width):
    s = -x * math.sin(beta) + y * math.cos(beta)
    k = np.floor((s - s.min()) / width).astype(int)
    n = np.bincount(k)
    total = np.bincount(k, weights=rot)
    ok = n >= max(MIN_PER_BIN, 0.25 * np.median(n[n > 0]))  # not the corners' few disks
    centres = s.min() + (np.arange(len(n)) + 0.5) * width
    mean = np.where(ok, total / np.maximum(n, 1), np.nan)
    return centres[ok], mean[ok]


def band_of(x, y, rot, width, betas):
    best = None
    for b in betas:
        s, p = profile(x, y, rot, math.radians(b), width)
        if len(p) < 2 * END_BINS + 3:
            continue
        inner = p[END_BINS:-END_BINS] - np.median(p)
        score = float(np.sum(inner ** 2) * width)  # the profile's energy: sharpest aligned
        if best is None or score > best["score"]:
            best = {"beta_deg": float(b), "contrast": float(inner.max()), "score": score,
                    "s": s, "p": p}
    if best is None:
        return None
    s, p = best.pop("s"), best.pop("p")
    k = END_BINS + int(np.argmax(p[END_BINS:-END_BINS]))
    half = np.median(p) + 0.5 * (p[k] - np.median(p))
    lo = hi = k
    while lo > 0 and p[lo - 1] >= half:
        lo -= 1
    while hi < len(p) - 1 and p[hi + 1] >= half:
        hi += 1
    best.update({"thickness_d": float(hi - lo + 1),  # bins of <d>
                 "peak_s": float(s[k]), "profile_s": s.tolist(), "profile": p.tolist(),
                 "orientation_deg": min(best["beta_deg"], 180 - best["beta_deg"])})
    return best


def measure(path, from_step=None, to_step=None):
    if not os.path.isfile(path):
        raise InputError("%s: no such file" % path)
    try:
        f = talus_h5.open_file(path)
    except OSError as e:
        raise InputError("%s: cannot open it: %s" % (path, e))
    with f:
        steps = frames_of(f)
        start = shear_start(f) if from_step is None else from_step
        i0 = int(np.searchsorted(steps, start))
        i1 = len(steps) - 1 if to_step is None else int(np.searchsorted(steps, to_step, "right")) - 1
        if not 0 <= i0 < i1 < len(steps):
            raise InputError("%s: no two frames between steps %s and %s (frames at %s)"
                             % (path, start, to_step, steps.tolist()))
        pos = f[talus_h5.disk_path("position", "value")][i1]
        angle = f[talus_h5.disk_path("angle", "value")]
        rot = np.abs(angle[i1] - angle[i0])
        radius = f[talus_h5.disk_path("radius")][()]
    d = float(np.mean(2 * radius))
    x, y = pos[:, 0], pos[:, 1]
    # the sample's extent without the few disks a run may eject; rotations clipped at their
    # 99th percentile, so that a loose spinning disk does not make a band
    (x0, x1), (y0, y1) = np.percentile(x, [1, 99]), np.percentile(y, [1, 99])
    keep = ((x - x0 > EDGE_D * d) & (x1 - x > EDGE_D * d)
            & (y - y0 > EDGE_D * d) & (y1 - y > EDGE_D * d))
    rot = np.minimum(rot, np.percentile(rot[keep], 99) if keep.any() else rot)
    if keep.sum() < 20:
        raise InputError("%s: %d disks away from the edges: too few for a band" % (path, keep.sum()))
    first = band_of(x[keep], y[keep], rot[keep], d, range(1, 180))
    if first is None:
        raise InputError("%s: no band profile" % path)
    other = range(91, 180) if first["beta_deg"] < 90 else range(1, 90)
    second = band_of(x[keep], y[keep], rot[keep], d, other)
    if second is not None and second["contrast"] < CONJUGATE_CONTRAST * first["contrast"]:
        second = None  # no second band: nothing there stands out as much
    return {"run": path, "from_step": int(steps[i0]), "to_step": int(steps[i1]),
            "mean_diameter": d, "disks": int(keep.sum()), "band": first, "conjugate": second,
            "_field": (x, y, rot, keep)}


def plot(result, path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    x, y, rot, keep = result["_field"]
    fig, (a, b) = plt.subplots(1, 2, figsize=(10, 5), gridspec_kw={"width_ratios": [1, 1.3]})
    sc = a.scatter(x, y, c=rot, s=4, cmap="inferno")
    a.set_aspect("equal")
    fig.colorbar(sc, ax=a, label="|Δθ| (rad)")
    cx, cy = x[keep].mean(), y[keep].mean()
    for name, style in (("band", "c-"), ("conjugate", "c--")):
        band = result[name]
        if not band:
            continue
        beta = math.radians(band["beta_deg"])
        nrm = np.array([-math.sin(beta), math.cos(beta)])
        # the centre line: s = peak_s, through the point of the sample's middle line
        base = np.array([cx, cy]) + (band["peak_s"] - nrm @ [cx, cy]) * nrm
        t = np.linspace(-100, 100, 2)
        a.plot(base[0] + t * math.cos(beta), base[1] + t * math.sin(beta), style, lw=1)
        b.plot(np.array(band["profile_s"]) / result["mean_diameter"], band["profile"], style[0] +
               style[1:], label="%s: %.0f°, %.1f ⟨d⟩" % (name, band["orientation_deg"],
                                                       band["thickness_d"]))
    a.set_xlim(x.min(), x.max())
    a.set_ylim(y.min(), y.max())
    a.set_title("rotations, steps %d → %d" % (result["from_step"], result["to_step"]), fontsize=9)
    b.set_xlabel("distance across the band s / ⟨d⟩")
    b.set_ylabel("mean |Δθ| (rad)")
    b.legend(fontsize=8)
    b.set_title("thesis: two conjugate bands at ≈ 60°, ≈ 10 ⟨d⟩ thick", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("run")
    ap.add_argument("-o", "--output")
    ap.add_argument("--from-step", type=int)
    ap.add_argument("--to-step", type=int)
    a = ap.parse_args(argv)
    try:
        r = measure(a.run, a.from_step, a.to_step)
    except InputError as e:
        print("shear_bands: error: %s" % e, file=sys.stderr)
        return 2
    prefix = a.output or os.path.splitext(a.run)[0] + ".bands"
    plot(r, prefix + ".png")
    r.pop("_field")
    with open(prefix + ".json", "w") as f:
        json.dump(r, f, indent=1)
    for name in ("band", "conjugate"):
        if r[name]:
            print("%s: orientation %.0f deg (beta %.0f), thickness %.1f <d>, contrast %.3g rad"
                  % (name, r[name]["orientation_deg"], r[name]["beta_deg"],
                     r[name]["thickness_d"], r[name]["contrast"]))
    return 0


if __name__ == "__main__":
    sys.exit(main())
