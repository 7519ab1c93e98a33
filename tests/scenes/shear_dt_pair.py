#!/usr/bin/python3
"""Paired time-step check of the shear measures (issue 14, part 5; docs/model.md, "Force
windows"). Used by ShearCli.WindowedCoordinationDoesNotDependOnTheTimeStep.

    shear_dt_pair.py COARSE.h5 FINE.h5 [COARSE2.h5 FINE2.h5 ...]

COARSE and FINE are the same sample sheared over the same time at two time steps, with
contact snapshots at the same times, each with its 5 ms force window, and their analysis files
(`talus analyse --frames all`, <stem>.analysis.h5). For each pair, over every snapshot but the
first and the last (the last is the run's final frame), the ratio FINE / COARSE of the means of
the windowed Z, floating fraction and nu' (talus analyse's skeleton), and of the one-step Z
(the count of the snapshot step's impulses, N > 0, walls counted once), printed as
"pair K z_window R floating R nu_skeleton R z_step R"; then the means of those ratios over
the pairs as "ratios z_window R floating R nu_skeleton R z_step R snapshots N pairs P"
(N: the snapshots of each pair).
"""
import os
import sys

import h5py
import numpy as np


def measures(run):
    analysis = os.path.splitext(run)[0] + ".analysis.h5"
    with h5py.File(run, "r") as f:
        n = f["particles/disks/radius"].shape[-1]
        step_z = {}
        for g in f["contacts/frames"].values():
            on = g["impulse"][()][:, 0] > 0
            wall = g["body_j"][()] < 0
            step_z[int(g.attrs["step"])] = (2 * np.sum(on & ~wall) + np.sum(on & wall)) / n
        time_of = dict(zip(f["observables/shear/gamma/step"][()].tolist(),
                           f["observables/shear/gamma/time"][()].tolist()))
    rows = []
    with h5py.File(analysis, "r") as f:
        for g in f["frames"].values():
            step = int(g.attrs["step"])
            s = g["skeleton"].attrs
            rows.append((time_of.get(step, np.nan), s["z"], s["floating_fraction"],
                         s["nu_skeleton"], step_z[step], int(g.attrs["force_window_steps"])))
    rows.sort()
    return np.array(rows[1:-1])


def main():
    args = sys.argv[1:]
    if len(args) < 2 or len(args) % 2:
        print("usage: shear_dt_pair.py COARSE.h5 FINE.h5 [COARSE2.h5 FINE2.h5 ...]")
        return 2
    ratios, counts = [], set()
    for k in range(0, len(args), 2):
        coarse, fine = measures(args[k]), measures(args[k + 1])
        if len(coarse) != len(fine) or len(coarse) < 5:
            print("pair %d: snapshots differ or too few: %d, %d" % (k // 2, len(coarse), len(fine)))
            return 1
        if np.max(np.abs(coarse[:, 0] - fine[:, 0])) > 1e-6:
            print("pair %d: the snapshots are not at the same times" % (k // 2))
            return 1
        if (coarse[:, 5] <= 1).any() or (fine[:, 5] <= 1).any():
            print("pair %d: a snapshot without its force window" % (k // 2))
            return 1
        r = fine[:, 1:5].mean(0) / coarse[:, 1:5].mean(0)
        print("pair %d z_window %.4f floating %.4f nu_skeleton %.4f z_step %.4f"
              % (k // 2, r[0], r[1], r[2], r[3]))
        ratios.append(r)
        counts.add(len(coarse))
    r = np.mean(ratios, axis=0)
    print("ratios z_window %.4f floating %.4f nu_skeleton %.4f z_step %.4f snapshots %d pairs %d"
          % (r[0], r[1], r[2], r[3], min(counts), len(ratios)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
