#!/usr/bin/python3
"""Compares two talus output files dataset by dataset.

usage: /usr/bin/python3 tools/compare_runs.py A.h5 B.h5 [--rtol R] [--atol A] [--groups G ...]

Default groups: particles, observables, contacts (a name may also be a dataset). With --rtol 0 --atol 0 (the default) the
values must be bit-identical. Timings (observables/wall_seconds) are not compared. Exit status 0 when they match, 1 otherwise (the first
differences are printed), 2 on bad input.
"""
import argparse
import os
import sys

import h5py
import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import talus_h5  # noqa: E402

GROUPS = [talus_h5.PARTICLES, talus_h5.OBSERVABLES, talus_h5.CONTACTS]


def datasets(group, prefix=""):
    out = {}
    for name, obj in group.items():
        path = f"{prefix}/{name}"
        if isinstance(obj, h5py.Dataset):
            out[path] = obj
        elif isinstance(obj, h5py.Group):
            out.update(datasets(obj, path))
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("a")
    ap.add_argument("b")
    ap.add_argument("--rtol", type=float, default=0.0)
    ap.add_argument("--atol", type=float, default=0.0)
    ap.add_argument("--groups", nargs="+", default=GROUPS)
    args = ap.parse_args()
    try:
        fa, fb = h5py.File(args.a, "r"), h5py.File(args.b, "r")
    except OSError as e:
        print(f"compare_runs: {e}", file=sys.stderr)
        return 2
    problems = []
    for g in args.groups:
        if (g in fa) != (g in fb):
            problems.append(f"group /{g} present in only one file")
            continue
        if g not in fa:
            continue
        # A name may be a dataset too (e.g. a prepared sample's /position).
        da, db = ({"/" + g: f[g]} if isinstance(f[g], h5py.Dataset) else datasets(f[g], "/" + g)
                  for f in (fa, fb))
        for path in sorted(set(da) | set(db)):
            if any("/%s/" % t in path for t in talus_h5.TIMING_OBSERVABLES):
                continue  # a timing, different in every run
            if path not in da or path not in db:
                problems.append(f"{path}: present in only one file")
                continue
            x, y = da[path][()], db[path][()]
            if np.shape(x) != np.shape(y):
                problems.append(f"{path}: shapes {np.shape(x)} and {np.shape(y)}")
                continue
            if x.dtype.kind in "fc":
                ok = np.allclose(x, y, rtol=args.rtol, atol=args.atol, equal_nan=True) if (
                    args.rtol or args.atol) else np.array_equal(x, y, equal_nan=True)
            else:
                ok = np.array_equal(x, y)
            if not ok:
                if x.dtype.kind in "fc":
                    d = np.nanmax(np.abs(np.asarray(x, float) - np.asarray(y, float)))
                    problems.append(f"{path}: values differ (max abs difference {d:g})")
                else:
                    problems.append(f"{path}: values differ")
    for p in problems[:20]:
        print(p)
    if problems:
        print(f"compare_runs: {len(problems)} difference(s)")
        return 1
    print("compare_runs: files match")
    return 0


if __name__ == "__main__":
    sys.exit(main())
