#!/usr/bin/python3
"""Time-step study of the simple shear test (issue 14, part 5).

Runs one case of input/shear_small.toml (600 disks; another shear scene with --scene, e.g.
input/shear.toml at thesis size) with a given time step and extra --set overrides, analyses
it, prints one CSV row and appends it to the results CSV.

    talus prepare input/shear_small.toml --set sample.file=prepared/shear_small.sample.h5
    tools/shear_dt_study.py CASE DT [--set key=value ...] [--bin talus] [--gamma 1.0]
                      [--from 0.2] [--csv results.csv] [--keep] [--restart]

Run from a scratch folder: the runs go to ./runs/CASE_dtDT, the rows to ./results.csv.
With TALUS_DIAG set and a binary built with the diagnostic patch of
docs/notes/2026-12-18-shear-dt.md, the per-step contact turnover is written too.

Measures over the steady part (gamma >= --from):
  Z, floating, nu'    contact snapshots every --snap-time seconds, `talus analyse`
                      (force-carrying: fn > 0; wall contacts count; floating = not in the
                      skeleton), means over the snapshots with gamma >= from
  Z_01                Z counting only contacts with fn > 0.01 <fn> (same snapshots)
  Z_otf               the run's on-the-fly `coordination` (disk-disk, fn > 0): every 10 steps,
                      or with force windows the windowed snapshots' (held between them)
  mu*, mu*_se         the run's summary (on-the-fly mu*, block averages, 10 blocks)
  dF_rel              rms of the step-to-step change of the top wall's vertical force over
                      its mean, every step (observables_every = 1)
  F_cv                standard deviation of that force over its mean
  nu, I, sweeps, residual (median), active/contacts
"""
import argparse
import csv
import os
import subprocess
import sys
import time
import tomllib

import numpy as np

HERE = os.getcwd()
REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, os.path.join(REPO, "tools"))
import talus_h5  # noqa: E402

FIELDS = ["case", "dt", "sets", "gamma_from", "gamma_to", "snapshots", "Z", "Z_se", "floating",
          "floating_se", "nu_skel", "Z_01", "Z_otf", "mu_star", "mu_star_se", "mu_wall",
          "mu_wall_se", "nu", "I", "F_mean_over_sigmaL", "dF_rel", "F_cv", "sweeps_mean",
          "residual_median", "active_frac", "wall_seconds"]


def block_se(x, blocks=10):
    x = np.asarray(x, float)
    if len(x) < blocks:
        return float("nan")
    n = len(x) // blocks
    m = x[: n * blocks].reshape(blocks, n).mean(axis=1)
    return float(m.std(ddof=1) / np.sqrt(blocks))


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("case")
    ap.add_argument("dt", type=float)
    ap.add_argument("--set", action="append", default=[], dest="sets")
    ap.add_argument("--bin", default=os.path.join(REPO, "build/release/talus"))
    ap.add_argument("--scene", default=os.path.join(REPO, "input/shear_small.toml"))
    ap.add_argument("--sample", default=os.path.join(HERE, "prepared/shear_small.sample.h5"))
    ap.add_argument("--gamma", type=float, default=1.0)
    ap.add_argument("--from", dest="gfrom", type=float, default=0.2)
    ap.add_argument("--snap-time", type=float, default=0.05)
    ap.add_argument("--csv", default=os.path.join(HERE, "results.csv"))
    ap.add_argument("--runs", default=os.path.join(HERE, "runs"))
    ap.add_argument("--keep", action="store_true", help="keep the run's HDF5 files")
    ap.add_argument("--restart", action="store_true",
                    help="continue the case's run from its checkpoint (same arguments), then "
                         "analyse it as usual")
    a = ap.parse_args()

    tag = f"{a.case}_dt{a.dt:g}"
    out = os.path.join(a.runs, tag)
    snap = max(1, int(round(a.snap_time / a.dt)))
    cmd = [a.bin, "run", a.scene, "-o", out, "--set", f"sample.file={a.sample}",
           "--set", f"solver.dt={a.dt}", "--set", f"shear.gamma={a.gamma}",
           "--set", f"shear.critical_window=[{a.gfrom / a.gamma}, 1.0]",
           "--set", "output.observables_every=1", "--set", f"output.frame_every={snap}",
           "--set", f"output.contacts_every={snap}", "--set", "output.progress_seconds=0"]
    for s in a.sets:
        cmd += ["--set", s]
    if a.restart:
        cmd.append("--restart")
    env = dict(os.environ, OMPI_ALLOW_RUN_AS_ROOT="1", OMPI_ALLOW_RUN_AS_ROOT_CONFIRM="1",
               OMPI_MCA_rmaps_base_oversubscribe="1")
    t0 = time.time()
    r = subprocess.run(cmd, env=env, capture_output=True, text=True)
    if r.returncode != 0:
        sys.exit(f"run failed ({r.returncode}):\n{r.stderr[-3000:]}")
    wall = time.time() - t0
    with open(a.scene, "rb") as sf:
        scene = tomllib.load(sf)
    h5 = os.path.join(out, scene["output"]["file"])
    an = talus_h5.analysis_path(h5)
    r = subprocess.run([a.bin, "analyse", h5, "--frames", "all", "--overwrite", "-o", an],
                       env=env, capture_output=True, text=True)
    if r.returncode != 0:
        sys.exit(f"analyse failed:\n{r.stderr[-3000:]}")
    summ = talus_h5.read_summary(talus_h5.summary_path(h5))
    cs = summ["critical_state"]

    def obs(name, protocol=None, part="value"):
        return f[talus_h5.observable_path(name, protocol, part)][()]

    with talus_h5.open_file(h5) as f:
        step = obs("gamma", "shear", "step")
        gamma = obs("gamma", "shear")
        sel = gamma >= a.gfrom
        fy = f[talus_h5.wall_observable_path("top", "force")][()][:, 1]
        # Sign: the disks push the top wall up; use the magnitude.
        fy = np.abs(fy[sel])
        df = np.diff(fy)
        dF_rel = float(np.sqrt(np.mean(df ** 2)) / np.mean(fy))
        F_cv = float(np.std(fy) / np.mean(fy))
        sigmaL = float(scene["shear"]["pressure"]) * float(scene["sample"]["width"])
        z_otf = obs("coordination", "shear")[sel]
        sweeps = obs("sweeps")[sel]
        resid = obs("residual")[sel]
        act = obs("n_active")[sel] / np.maximum(obs("n_contacts")[sel], 1)
        nu_obs = obs("packing_fraction", "shear")[sel]
        gam_of_step = dict(zip(step.tolist(), gamma.tolist()))
        # Z with a threshold, from the raw snapshots
        z01 = {}
        n = f[talus_h5.disk_path("radius")].shape[0]
        for k, g in f[talus_h5.CONTACT_FRAMES].items():
            fn = g["impulse"][()][:, 0]
            bj = g["body_j"][()]
            fn = fn  # impulse; the ratio to the mean is what counts
            pos = fn > 0
            if not pos.any():
                continue
            thr = 0.01 * fn[pos].mean()
            c = fn > thr
            onwall = bj < 0
            z01[int(g.attrs["step"])] = (2 * np.sum(c & ~onwall) + np.sum(c & onwall)) / n
    Z, fl, nus, z01s = [], [], [], []
    with talus_h5.open_file(an) as f:
        for k, g in f[talus_h5.ANALYSIS_FRAMES].items():
            st = int(g.attrs["step"])
            if gam_of_step.get(st, -1) < a.gfrom:
                continue
            s = g["skeleton"].attrs
            Z.append(s["z"])
            fl.append(s["floating_fraction"])
            nus.append(s["nu_skeleton"])
            if st in z01:
                z01s.append(z01[st])
    row = dict(case=a.case, dt=a.dt, sets=" ".join(a.sets), gamma_from=a.gfrom,
               gamma_to=float(gamma[-1]), snapshots=len(Z), Z=np.mean(Z), Z_se=block_se(Z),
               floating=np.mean(fl), floating_se=block_se(fl), nu_skel=np.mean(nus),
               Z_01=np.mean(z01s) if z01s else float("nan"),
               Z_otf=float(np.nanmean(z_otf)) if np.isfinite(z_otf).any() else float("nan"),
               mu_star=cs["mu_star"], mu_star_se=cs["mu_star_error"], mu_wall=cs["mu_wall"],
               mu_wall_se=cs["mu_wall_error"], nu=float(np.mean(nu_obs)),
               I=cs["inertial_number"], F_mean_over_sigmaL=float(np.mean(fy) / sigmaL),
               dF_rel=dF_rel, F_cv=F_cv, sweeps_mean=float(np.mean(sweeps)),
               residual_median=float(np.median(resid)), active_frac=float(np.mean(act)),
               wall_seconds=wall)
    fmt = {k: (f"{v:.4g}" if isinstance(v, (float, np.floating)) else v) for k, v in row.items()}
    new = not os.path.exists(a.csv)
    with open(a.csv, "a", newline="") as f:
        w = csv.DictWriter(f, fieldnames=FIELDS)
        if new:
            w.writeheader()
        w.writerow(fmt)
    print(",".join(str(fmt[k]) for k in FIELDS))
    if not a.keep:
        for p in (h5, an):
            os.remove(p)


if __name__ == "__main__":
    main()
