#!/usr/bin/python3
"""The residual guard's effect on a scene: runs it once per guard value, side by side, and
tables what the solve cost and what it changed.

    guard_effect.py SCENE.toml --guards 0 3e-3 1e-3 [--residual 1e-4] [--ranks N]
                    [--wall floor] [--set key=value ...] [--talus build/release/talus]
                    -o PREFIX

Each run is `talus run SCENE --set solver.residual_guard=G` (G = 0: the guard off, the old
behaviour); `--residual TOL` adds a run with criterion = "residual" at TOL. From each run's
observables: total sweeps, wall time, steps that hit the cap, steps the guard extended, the
largest law residual of a step, the largest kinetic energy and, with --wall, the range of
that wall's normal force over the steps after the fifth, relative to the disks' weight
(gravity scenes). From a protocol's summary JSON (biaxial, shear): the peak and residual
friction angles, the dilatancy angle, mu*. Writes PREFIX.csv and PREFIX.json.
"""
import argparse
import csv
import glob
import json
import os
import subprocess
import sys
import time

import h5py
import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import talus_h5  # noqa: E402


def run(args, label, sets, out_dir):
    cmd = [args.talus, "run", args.scene, "-o", out_dir, "--overwrite"]
    for s in args.set + sets:
        cmd += ["--set", s]
    if args.ranks > 1:
        cmd = ["mpiexec", "-n", str(args.ranks)] + cmd
    t0 = time.time()
    p = subprocess.run(cmd, capture_output=True, text=True)
    seconds = time.time() - t0
    if p.returncode != 0:
        sys.exit("guard_effect: %s failed (exit %d):\n%s" % (" ".join(cmd), p.returncode,
                                                              p.stderr[-2000:]))
    h5 = sorted(glob.glob(os.path.join(out_dir, "*.h5")))
    if not h5:
        sys.exit("guard_effect: no output file in " + out_dir)
    row = {"case": label, "seconds": round(seconds, 2)}
    with talus_h5.open_file(h5[0]) as f:
        def obs(name, part="value"):
            return f[talus_h5.observable_path(name, part=part)][:]
        sweeps = obs("sweeps")
        steps = obs("sweeps", "step")
        row["steps"] = int(steps[-1])
        row["rows"] = int(len(steps))
        row["sweeps_sampled"] = int(sweeps.sum())
        row["mean_sweeps"] = float(sweeps.mean())
        row["residual_max"] = float(obs("residual").max())
        row["residual_median"] = float(np.median(obs("residual")))
        row["not_converged_steps"] = int(obs("not_converged_steps")[-1])
        if talus_h5.observable_path("guard_extended_steps", part=None) in f:
            row["guard_extended_steps"] = int(obs("guard_extended_steps")[-1])
        row["kinetic_max"] = float(obs("kinetic_energy").max())
        if args.wall:
            force = f[talus_h5.wall_observable_path(args.wall, "force")][:]
            radius = f[talus_h5.disk_path("radius")]
            radius = radius["value"][...] if isinstance(radius, h5py.Group) else radius[...]
            # No density in today's files (docs/output.md): --density is used.
            density = talus_h5.disk_path("density")
            rho = f[density] if density in f else None
            density = args.density if rho is None else float(np.asarray(rho).ravel()[0])
            weight = density * np.pi * (np.asarray(radius) ** 2).sum() * abs(args.gravity)
            fn = np.abs(force[5:, 1]) / weight
            row["wall_force_min_W"] = float(fn.min())
            row["wall_force_max_W"] = float(fn.max())
    for js in glob.glob(os.path.join(out_dir, "*" + talus_h5.SUMMARY_SUFFIX)):
        s = talus_h5.read_summary(js)
        for key in ("peak", "residual"):
            if isinstance(s.get(key), dict) and "phi_deg" in s[key]:
                row[key + "_phi_deg"] = s[key]["phi_deg"]
        if isinstance(s.get("dilatancy"), dict):
            row["psi_deg"] = s["dilatancy"].get("psi_deg")
        if isinstance(s.get("critical_state"), dict):
            for k2 in ("mu_star", "mu_star_error", "mu_wall", "packing_fraction"):
                row[k2] = s["critical_state"].get(k2)
    return row


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("scene")
    ap.add_argument("--guards", nargs="+", type=float, default=[0.0, 1e-3])
    ap.add_argument("--residual", type=float, default=None,
                    help="also a run with criterion = residual at this tolerance")
    ap.add_argument("--ranks", type=int, default=1)
    ap.add_argument("--wall", default=None, help="wall whose normal force to table (gravity)")
    ap.add_argument("--density", type=float, default=2600.0)
    ap.add_argument("--gravity", type=float, default=9.81)
    ap.add_argument("--set", action="append", default=[])
    ap.add_argument("--talus", default="build/release/talus")
    ap.add_argument("--work", default="out/guard_effect")
    ap.add_argument("-o", "--output", required=True)
    args = ap.parse_args()
    if not os.path.exists(args.scene):
        sys.exit("guard_effect: no scene file " + args.scene)
    rows = []
    for g in args.guards:
        label = "guard off" if g == 0 else "guard %g" % g
        print("guard_effect: %s ..." % label, flush=True)
        rows.append(run(args, label, ["solver.residual_guard=%r" % g],
                        os.path.join(args.work, "guard_%g" % g)))
    if args.residual is not None:
        label = "residual %g" % args.residual
        print("guard_effect: %s ..." % label, flush=True)
        rows.append(run(args, label, ['solver.criterion="residual"',
                                      "solver.tolerance=%r" % args.residual],
                        os.path.join(args.work, "residual_%g" % args.residual)))
    keys = []
    for r in rows:
        keys += [k for k in r if k not in keys]
    os.makedirs(os.path.dirname(args.output) or ".", exist_ok=True)
    with open(args.output + ".csv", "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=keys)
        w.writeheader()
        for r in rows:
            w.writerow(r)
    with open(args.output + ".json", "w") as fh:
        json.dump({"scene": args.scene, "ranks": args.ranks, "set": args.set, "runs": rows},
                  fh, indent=1)
    for r in rows:
        print("  " + ", ".join("%s=%s" % (k, r[k]) for k in keys if k in r))


if __name__ == "__main__":
    main()
