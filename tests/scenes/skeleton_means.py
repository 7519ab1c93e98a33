#!/usr/bin/python3
"""Means of the load-bearing skeleton's measures over a sheared run's contact snapshots
(thesis section 4.3.3; docs/model.md, "Force windows"). Used by
ShearCli.FloatingParticlesAreFewAtLowFrictionAndMostAtHigh.

    skeleton_means.py RUN.h5 [SKIP]

RUN.h5 has been analysed (`talus analyse --frames all`, <stem>.analysis.h5). Prints the means,
over the snapshots in step order without the first SKIP (default 2: the start of the shear)
and without the last (the run's final frame, off the snapshot grid), of talus analyse's
skeleton measures, as "floating F nu_skeleton V z Z snapshots N".
"""
import os
import sys

import h5py
import numpy as np


def main():
    run = sys.argv[1]
    skip = int(sys.argv[2]) if len(sys.argv) > 2 else 2
    analysis = os.path.splitext(run)[0] + ".analysis.h5"
    rows = []
    with h5py.File(analysis, "r") as f:
        for g in f["frames"].values():
            s = g["skeleton"].attrs
            rows.append((int(g.attrs["step"]), s["floating_fraction"], s["nu_skeleton"], s["z"]))
    rows.sort()
    rows = np.array(rows[skip:-1])
    if len(rows) < 3:
        print("too few snapshots: %d" % len(rows))
        return 1
    m = rows[:, 1:].mean(0)
    print("floating %.4f nu_skeleton %.4f z %.4f snapshots %d" % (m[0], m[1], m[2], len(rows)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
