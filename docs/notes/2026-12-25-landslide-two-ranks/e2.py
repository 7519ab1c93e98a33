#!/usr/bin/python3
"""E2 of the landslide: wall time of the same steps of a 1-rank and a 2-rank run.

    e2.py ONE_RANK.h5 TWO_RANKS.h5
"""
import h5py, numpy as np, sys
def load(p):
    o = h5py.File(p, 'r')['observables']
    return o['sweeps/step'][:], np.diff(o['wall_seconds/value'][:], prepend=0), o['sweeps/value'][:]
s1, w1, sw1 = load(sys.argv[1]); s2, w2, sw2 = load(sys.argv[2])
for a, b in [(1000, 6800), (6900, 8000), (8000, 10000)]:
    m1 = (s1 >= a) & (s1 < b); m2 = (s2 >= a) & (s2 < b)
    t1, t2 = w1[m1].sum(), w2[m2].sum(); n1, n2 = sw1[m1].sum(), sw2[m2].sum()
    print('steps %d-%d: 1 rank %.1f s (%d sweeps), 2 ranks %.1f s (%d sweeps); E2 per step %.2f, per sweep %.2f'
          % (a, b, t1, n1, t2, n2, t1 / (2 * t2), (t1 / n1) / (2 * t2 / n2)))
