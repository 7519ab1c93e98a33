#!/usr/bin/python3
"""Per-contact histories from a run with contact snapshots at every step (issue 14, part 5).

    flicker.py RUN.h5 [--from GAMMA]

For the snapshots with gamma >= --from: Z of force-carrying contacts (N > 0, a wall contact
counts once), the contacts that are closed (gap at the start of the step <= 0) but carry no
force, and for every contact key its on/off history: lengths of the force-carrying periods,
what happens after a contact loses its force (how long until it carries force again, the
largest gap meanwhile), and the force it had before.
"""
import argparse
import json
import sys

import h5py
import numpy as np


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("h5")
    ap.add_argument("--from", dest="gfrom", type=float, default=0.2)
    ap.add_argument("--json")
    ap.add_argument("--window", type=float, default=0.025, help="averaging window (s)")
    a = ap.parse_args()
    with h5py.File(a.h5, "r") as f:
        n = f["particles/disks/radius"].shape[-1]
        rad = f["particles/disks/radius"][()]
        rad = rad.reshape(-1)[-n:] if rad.ndim > 1 else rad
        dmean = 2 * rad.mean()
        ob = f["observables"]
        gstep = ob["shear/gamma/step"][()]
        gval = ob["shear/gamma/value"][()]
        dt = float(ob["shear/gamma/time"][1] - ob["shear/gamma/time"][0]) / float(gstep[1] - gstep[0])
        gam = dict(zip(gstep.tolist(), gval.tolist()))
        names = sorted(f["contacts/frames"])
        steps = [int(f["contacts/frames/" + k].attrs["step"]) for k in names]
        sel = [(s, k) for s, k in zip(steps, names) if gam.get(s, -1) >= a.gfrom]
        sel.sort()
        base = n + 16
        prev_on = {}        # key -> (on since step, last N)
        off_since = {}      # key -> (step lost, N before, max gap since)
        on_lengths, off_lengths, off_maxgap, lost_force = [], [], [], []
        lost_gap_next = []
        z, idle_closed, n_closed, force_mean = [], [], [], []
        last_step = None
        alphas = (0.0, 1e-3, 1e-2, 5e-2, 0.1, 0.5, 1.0)
        z_alpha = {al: [] for al in alphas}
        wsteps = max(1, int(round(a.window / dt)))
        wsum, wn, wins = {}, 0, {al: [] for al in alphas}
        wany = []
        for s, k in sel:
            g = f["contacts/frames/" + k]
            bi = g["body_i"][()]
            bj = g["body_j"][()]
            N = g["impulse"][()][:, 0]
            gap = g["gap"][()]
            jj = np.where(bj >= 0, bj, n - 1 - bj)
            key = bi * base + jj
            on = N > 0
            wall = bj < 0
            z.append((2 * np.sum(on & ~wall) + np.sum(on & wall)) / n)
            closed = gap <= 0
            idle_closed.append((2 * np.sum(closed & ~on & ~wall) + np.sum(closed & ~on & wall)) / n)
            n_closed.append((2 * np.sum((closed | on) & ~wall) + np.sum((closed | on) & wall)) / n)
            fm = N[on].mean() if on.any() else 0.0
            force_mean.append(fm)
            for al in alphas:
                c = N > al * fm
                z_alpha[al].append((2 * np.sum(c & ~wall) + np.sum(c & wall)) / n)
            isw = {kk for kk in key[wall].tolist()}
            for kk, v in zip(key.tolist(), N.tolist()):
                wsum[kk] = wsum.get(kk, 0.0) + v
            wn += 1
            if wn == wsteps:
                vals = np.array(list(wsum.values())) / wn
                wl = np.array([kk % base >= n for kk in wsum])
                m = vals[vals > 0].mean() if (vals > 0).any() else 0.0
                for al in alphas:
                    c = vals > al * m
                    wins[al].append((2 * np.sum(c & ~wl) + np.sum(c & wl)) / n)
                wsum, wn = {}, 0
            gapd = dict(zip(key.tolist(), gap.tolist()))
            onset = set(key[on].tolist())
            Nd = dict(zip(key[on].tolist(), N[on].tolist()))
            # keys that were on and are now off (or gone)
            for kk in list(prev_on):
                if kk not in onset:
                    since, nlast = prev_on.pop(kk)
                    on_lengths.append(s - since)
                    lost_force.append(nlast / fm if fm > 0 else np.nan)
                    gn = gapd.get(kk, np.nan)
                    lost_gap_next.append(gn)
                    off_since[kk] = [s, gn if gn == gn else np.inf]
            for kk in list(off_since):
                if kk in onset:
                    st, mg = off_since.pop(kk)
                    off_lengths.append(s - st)
                    off_maxgap.append(mg)
                else:
                    gv = gapd.get(kk, np.inf)
                    if gv > off_since[kk][1]:
                        off_since[kk][1] = gv
            for kk in onset:
                if kk in prev_on:
                    prev_on[kk] = (prev_on[kk][0], Nd[kk])
                else:
                    prev_on[kk] = (s, Nd[kk])
            last_step = s
    steps_in = len(sel)
    on_lengths = np.array(on_lengths)
    off_lengths = np.array(off_lengths)
    off_maxgap = np.array(off_maxgap)
    lost_force = np.array(lost_force)
    lost_gap_next = np.array(lost_gap_next)
    losses = len(on_lengths)
    out = {
        "file": a.h5, "dt": dt, "snapshots": steps_in, "mean_d": dmean,
        "Z": float(np.mean(z)), "Z_closed_or_on": float(np.mean(n_closed)),
        "Z_closed_idle": float(np.mean(idle_closed)),
        "losses_per_step": losses / max(steps_in - 1, 1),
        "losses_per_second": losses / max(steps_in - 1, 1) / dt,
        "contacts_on_per_snapshot": float(np.mean(z)) * n / 2,
        "on_length_steps_median": float(np.median(on_lengths)) if losses else None,
        "on_length_steps_mean": float(np.mean(on_lengths)) if losses else None,
        "lost_force_over_mean_median": float(np.nanmedian(lost_force)) if losses else None,
        "lost_force_over_mean_p90": float(np.nanpercentile(lost_force, 90)) if losses else None,
        "lost_then_gone_from_list": float(np.mean(~np.isfinite(lost_gap_next))) if losses else None,
        "lost_gap_next_median": float(np.nanmedian(lost_gap_next[np.isfinite(lost_gap_next)])) if losses else None,
        "lost_gap_next_closed_fraction": float(np.mean(lost_gap_next[np.isfinite(lost_gap_next)] <= 0)) if losses else None,
        "returns": len(off_lengths),
        "returns_fraction_of_losses": len(off_lengths) / losses if losses else None,
        "off_length_steps_median": float(np.median(off_lengths)) if len(off_lengths) else None,
        "off_length_seconds_median": float(np.median(off_lengths)) * dt if len(off_lengths) else None,
        "off_maxgap_over_d_median": float(np.median(off_maxgap[np.isfinite(off_maxgap)]) / dmean) if len(off_lengths) else None,
        "returns_within_5_steps": float(np.mean(off_lengths <= 5)) if len(off_lengths) else None,
        "returns_with_maxgap_below_1e-6d": float(np.mean(off_maxgap <= 1e-6 * dmean)) if len(off_lengths) else None,
        "returns_with_maxgap_below_1e-3d": float(np.mean(off_maxgap <= 1e-3 * dmean)) if len(off_lengths) else None,
    }
    out["Z_threshold"] = {str(al): float(np.mean(v)) for al, v in z_alpha.items()}
    out["window_steps"] = wsteps
    out["Z_window_mean_force_threshold"] = {str(al): float(np.mean(v)) for al, v in wins.items() if v}
    # Histogram of off lengths in steps
    if len(off_lengths):
        h = {str(b): int(np.sum(off_lengths == b)) for b in range(1, 11)}
        h[">10"] = int(np.sum(off_lengths > 10))
        out["off_length_hist"] = h
    js = json.dumps(out, indent=1)
    print(js)
    if a.json:
        open(a.json, "w").write(js)


if __name__ == "__main__":
    sys.exit(main())
