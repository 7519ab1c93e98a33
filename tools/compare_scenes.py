#!/usr/bin/python3
"""Runs every shipped scene, shortened, with two talus binaries and compares their files bit for bit.

usage: /usr/bin/python3 tools/compare_scenes.py A_TALUS B_TALUS [--out DIR] [--ranks 1 2]
           [--steps N] [--prepare-steps N] [--only NAME ...] [--keep]

The evidence that a change which should not change the numbers does not (a refactoring, a
faster step): each scene under input/ (or the --only ones, by stem) is run by both binaries
at each rank count, in folders of their own (DIR/<a|b>/<scene>/r<ranks>); a scene with a
preparation ([sample], [slope]) is prepared first (ended after --prepare-steps steps, by
default --steps; 0: until static) into its own
folder and the test runs on that. Every file a run writes is compared:

  - HDF5 files (runs, prepared samples and slopes): every dataset and every attribute, bit
    for bit, except the timings (observables wall_seconds, attributes that hold seconds or a
    date) and the version and command-line strings;
  - the XDMF and CSV files, text equal;
  - summary JSON files: equal after removing talus_version, command_line and timing fields.

Prints one line per run and a table; exit 0 when everything matches, 1 otherwise, 2 on bad
input or when a run fails (a scene that fails with both binaries alike is reported, and
counts as a match when both fail with the same exit code and message).
"""
import argparse
import json
import os
import shutil
import subprocess
import sys
import tomllib

import h5py
import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))

# Attribute, dataset and JSON names that differ between any two runs (not results): exact
# names, and any name ending in "_seconds".
VOLATILE = {"wall_seconds", "seconds", "talus_version", "version", "command_line", "created",
            "creation_date", "date", "host", "hostname", "git", "git_hash", "elapsed", "program",
            "program_version"}


def volatile_name(part):
    part = part.lower()
    return part in VOLATILE or part.endswith("_seconds")


def volatile(name):
    """A path (or 'path@attribute') any of whose parts names a timing or a version."""
    return any(volatile_name(p) for p in name.replace("@", "/").split("/"))


def h5_items(path):
    """{path: value} of every dataset and attribute (attributes as 'path@name')."""
    out = {}
    with h5py.File(path, "r") as f:
        def value(v):
            # An object reference (H5MD's connectivity particles_group): the path it names.
            return ("reference", f[v].name if v else None) if isinstance(v, h5py.Reference) else v

        def visit(name, obj):
            for a, v in obj.attrs.items():
                out[f"/{name}@{a}"] = value(v)
            if isinstance(obj, h5py.Dataset):
                out["/" + name] = obj[()]
        for a, v in f.attrs.items():
            out[f"/@{a}"] = value(v)
        f.visititems(visit)
    return out


def same(x, y):
    if isinstance(x, np.ndarray) or isinstance(y, np.ndarray):
        x, y = np.asarray(x), np.asarray(y)
        if x.shape != y.shape or x.dtype.kind != y.dtype.kind:
            return False
        if x.dtype.kind in "fc":
            return bool(np.array_equal(x, y, equal_nan=True))
        return bool(np.array_equal(x, y))
    if isinstance(x, float) and isinstance(y, float) and np.isnan(x) and np.isnan(y):
        return True
    return x == y


def compare_h5(a, b):
    ia, ib = h5_items(a), h5_items(b)
    problems, n = [], 0
    for k in sorted(set(ia) | set(ib)):
        if volatile(k):
            continue
        n += 1
        if k not in ia or k not in ib:
            problems.append(f"{k}: in one file only")
        elif not same(ia[k], ib[k]):
            problems.append(f"{k}: differs")
    return n, problems


def strip_json(v):
    if isinstance(v, dict):
        return {k: strip_json(x) for k, x in v.items() if not volatile_name(k)}
    if isinstance(v, list):
        return [strip_json(x) for x in v]
    return v


def compare_file(a, b):
    if a.endswith(".h5"):
        return compare_h5(a, b)
    if a.endswith(".json"):
        with open(a) as fa, open(b) as fb:
            ja, jb = strip_json(json.load(fa)), strip_json(json.load(fb))
        return 1, ([] if ja == jb else [f"{os.path.basename(a)}: JSON differs"])
    with open(a, "rb") as fa, open(b, "rb") as fb:
        return 1, ([] if fa.read() == fb.read() else [f"{os.path.basename(a)}: text differs"])


def files_under(d):
    out = []
    for dirpath, _, names in os.walk(d):
        for n in names:
            if n.endswith((".h5", ".xdmf", ".json", ".csv")) and ".checkpoint" not in dirpath:
                out.append(os.path.relpath(os.path.join(dirpath, n), d))
    return sorted(out)


def run(cmd, cwd, ranks):
    env = dict(os.environ, OMPI_ALLOW_RUN_AS_ROOT="1", OMPI_ALLOW_RUN_AS_ROOT_CONFIRM="1",
               OMPI_MCA_rmaps_base_oversubscribe="1", OMP_NUM_THREADS="1",
               # ranks that wait give their core away (a loaded machine; results unchanged)
               OMPI_MCA_mpi_yield_when_idle="1")
    full = (["mpiexec", "-n", str(ranks)] if ranks > 1 else []) + cmd
    p = subprocess.run(full, cwd=cwd, env=env, capture_output=True, text=True)
    last = (p.stderr.strip().splitlines() or [""])[-1]
    return p.returncode, last


def scene_plan(path, steps, prepare_steps):
    """(preparation settings or None, run settings or None) for a shipped scene."""
    with open(path, "rb") as f:
        t = tomllib.load(f)
    cap = [f"solver.steps={steps}"]
    if "duration" in t.get("solver", {}):
        cap.append("solver.duration=0")  # the step count decides
    # A preparation ends when the sample or slope is static: with a limit no speed exceeds it
    # ends after `prepare_steps` steps instead (the slope is not held); 0: as the scene says.
    # The test is given the same settings (it checks that its file was made from them).
    if "sample" in t:
        made = ["sample.file=\"prepared/sample.h5\""]
        if prepare_steps > 0:
            made += [f"sample.relaxation.min_steps={prepare_steps}",
                     "sample.relaxation.static_velocity=1e300", "sample.relaxation.static_steps=1"]
        test = ("biaxial" in t or "shear" in t)
        extra = ["biaxial.confine_max_steps=" + str(steps), "biaxial.confine_min_steps=0"] \
            if "biaxial" in t else []
        return cap + made, (cap + made + extra) if test else None
    if "slope" in t:
        made = ["slope.file=\"prepared/slope.h5\""]
        if prepare_steps > 0:
            made += [f"slope.settling.min_steps={prepare_steps}",
                     "slope.settling.static_velocity=1e300", "slope.settling.static_steps=1",
                     "slope.settling.hold_steps=0"]
        return cap + made, (cap + made) if "landslide" in t else None
    return None, cap


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("a")
    ap.add_argument("b")
    ap.add_argument("--out", default=os.path.join(ROOT, "out", "compare_scenes"))
    ap.add_argument("--ranks", type=int, nargs="+", default=[1, 2])
    ap.add_argument("--steps", type=int, default=20)
    ap.add_argument("--prepare-steps", type=int, default=None,
                    help="steps of a preparation (default --steps; 0: until static, as the scene says)")
    ap.add_argument("--only", nargs="+", default=None, help="scene stems (e.g. small biaxial)")
    ap.add_argument("--keep", action="store_true", help="keep the run folders")
    args = ap.parse_args()
    binaries = {"a": os.path.abspath(args.a), "b": os.path.abspath(args.b)}
    for k, b in binaries.items():
        if not os.access(b, os.X_OK):
            print(f"compare_scenes: {b} is not an executable", file=sys.stderr)
            return 2
    scenes = []
    for dirpath, _, names in os.walk(os.path.join(ROOT, "input")):
        for n in names:
            if n.endswith(".toml"):
                scenes.append(os.path.join(dirpath, n))
    scenes.sort()
    if args.only:
        scenes = [s for s in scenes if os.path.splitext(os.path.basename(s))[0] in args.only
                  or os.path.relpath(s, os.path.join(ROOT, "input")) in args.only]
    if not scenes:
        print("compare_scenes: no scene selected", file=sys.stderr)
        return 2
    rows, failed, n_items, n_files = [], False, 0, 0
    for scene in scenes:
        rel = os.path.relpath(scene, os.path.join(ROOT, "input"))
        stem = rel[:-5].replace(os.sep, "_")
        prep, test = scene_plan(scene, args.steps,
                                args.steps if args.prepare_steps is None else args.prepare_steps)
        for ranks in args.ranks:
            outcome = {}
            for k, talus in binaries.items():
                d = os.path.join(args.out, k, stem, f"r{ranks}")
                shutil.rmtree(d, ignore_errors=True)
                os.makedirs(d)
                res = []
                if prep is not None:
                    cmd = [talus, "prepare", scene, "-q", "-o", "prep"]
                    for s in prep:
                        cmd += ["--set", s]
                    res.append(run(cmd, d, ranks))
                if test is not None and (not res or res[-1][0] == 0):
                    cmd = [talus, "run", scene, "-q", "-o", "run"]
                    for s in test:
                        cmd += ["--set", s]
                    res.append(run(cmd, d, ranks))
                outcome[k] = (d, res)
            (da, ra), (db, rb) = outcome["a"], outcome["b"]
            codes_a, codes_b = [r[0] for r in ra], [r[0] for r in rb]
            problems, items = [], 0
            if codes_a != codes_b or (any(codes_a) and ra[-1][1] != rb[-1][1]):
                problems.append(f"exit codes {codes_a} and {codes_b}: {ra[-1][1]!r} / {rb[-1][1]!r}")
            fa, fb = files_under(da), files_under(db)
            if fa != fb:
                problems.append(f"files differ: {sorted(set(fa) ^ set(fb))}")
            for f in sorted(set(fa) & set(fb)):
                n, p = compare_file(os.path.join(da, f), os.path.join(db, f))
                items += n
                problems += [f"{f}: {x}" for x in p]
            n_items += items
            n_files += len(fa)
            status = "match" if not problems else "DIFFER"
            note = "" if not any(codes_a) else f" (both exit {codes_a[-1]})"
            print(f"{rel:40s} ranks {ranks}: {status}, {len(fa)} files, {items} items{note}",
                  flush=True)
            for p in problems[:10]:
                print("    " + p)
            failed = failed or bool(problems)
            rows.append((rel, ranks, status, len(fa), items))
            if not args.keep and not problems:
                for k in outcome:
                    shutil.rmtree(outcome[k][0], ignore_errors=True)
    print(f"compare_scenes: {sum(r[2] == 'match' for r in rows)} of {len(rows)} runs match "
          f"({n_files} files, {n_items} datasets and attributes compared)")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
