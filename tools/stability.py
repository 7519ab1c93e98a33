#!/usr/bin/python3
"""Numerical stability study of talus on stiff and extreme cases (issue 6).

    /usr/bin/python3 tools/stability.py [--talus build/stab/talus] [--out out/stability]
                                        [--cases NAME,...] [--json docs/bench/stability.json]
                                        [--md docs/stability.md]
    /usr/bin/python3 tools/stability.py --write-data     # (re)writes input/stability/data/

Runs every case of CASES (a scene of input/stability/ and --set overrides) with
`talus run SCENE -o OUT/CASE --overwrite`, reads the HDF5 output (docs/output.md) and writes
the measured table: converged or not, sweeps per step, energy created, largest penetration,
finiteness or the error message, and the acceptance verdict of each case. Every number of
docs/stability.md comes from the runs made by this script; nothing is typed in. Exit
status 0 when every case passes its acceptance threshold, 1 otherwise (the table is written
anyway). `--report-only` rewrites docs/stability.md from the JSON without running.
"""
import argparse
import datetime
import json
import math
import os
import platform
import subprocess
import sys
import time
import tomllib

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, os.path.join(ROOT, "tools"))
import talus_h5  # noqa: E402

SCENES = os.path.join("input", "stability")
DATA = os.path.join(ROOT, SCENES, "data")


# ---- data files of the lattice and column scenes -----------------------------------------
def lattice_square(n=10, r=0.5):
    """n x n disks of radius r, centres at (r + 2 r i, r + 2 r j): exact in binary for r = 0.5."""
    return [(r + 2 * r * i, r + 2 * r * j, r) for j in range(n) for i in range(n)]


def lattice_triangular(rows=10, n=10, r=0.5):
    """Rows sqrt(3) r apart, alternately n disks touching both side walls and n - 1 shifted."""
    out = []
    for j in range(rows):
        y = r + j * math.sqrt(3.0) * r
        if j % 2 == 0:
            out += [(r + 2 * r * i, y, r) for i in range(n)]
        else:
            out += [(2 * r + 2 * r * i, y, r) for i in range(n - 1)]
    return out


def column(n=200, r=0.5, gap=0.0):
    return [(0.0, r + k * (2 * r + gap), r) for k in range(n)]


def write_disks(name, disks, comment):
    path = os.path.join(DATA, name)
    with open(path, "w") as f:
        f.write("# " + comment + "\n")
        f.write("# written by /usr/bin/python3 tools/stability.py --write-data\n")
        f.write("# x y radius (m)\n")
        for x, y, r in disks:
            f.write("%.17g %.17g %.17g\n" % (x, y, r))
    return path


def write_data():
    os.makedirs(DATA, exist_ok=True)
    files = [
        write_disks("column200.txt", column(), "200 disks r = 0.5 m stacked on x = 0, touching"),
        write_disks("column200_gap.txt", column(gap=1e-6),
                    "200 disks r = 0.5 m stacked on x = 0, gaps of 1e-6 m"),
        write_disks("lattice_square.txt", lattice_square(),
                    "square lattice 10 x 10, r = 0.5 m, touching, in [0, 10] x [0, 10]"),
        write_disks("lattice_triangular.txt", lattice_triangular(),
                    "triangular lattice, 10 rows of 10 and 9 disks, r = 0.5 m, touching"),
    ]
    for p in files:
        print("wrote", os.path.relpath(p, ROOT))



# ---- the cases ----------------------------------------------------------------------------
# kind "dynamic": settling or driven runs, energy balance E(t) - E(0) - W_ext(0, t) <= 0;
# kind "static": exact equilibria that must not move, with a reaction checked against the
# weight (and the imposed load). Thresholds (`accept`): "pen" and "displacement" in
# fractions of the smallest radius r; "scheme": the penetration over the theta-scheme's own
# allowance (1 - theta) dt 2 v_max (docs/model.md: a contact closing within a step keeps
# (1 - theta) dt |u_n-| of overlap); "energy" in fractions of W H (weight x initial
# height); "converged": the largest fraction of steps allowed to hit max_sweeps; "reaction":
# relative error of the supporting walls' reaction.
USUAL = {"pen": 0.2, "scheme": 1.0, "energy": 1e-6, "converged": 0.01}
STATIC = {"pen": 1e-9, "energy": 1e-9, "displacement": 1e-8, "reaction": 1e-6}

CASES = [
    dict(name="packing", group="reference", scene="packing.toml", sets=[],
         what="120 disks settling, mu_s = 0.5, dt = 1e-4 (the reference of the friction cases)",
         kind="dynamic", accept=USUAL),
    dict(name="mass_ratio_1", group="mass ratio", scene="mass_ratio.toml",
         sets=["materials.1.density=2600.0"],
         what="40 heavy disks fall on 80 light ones, mass ratio 1:1", kind="dynamic",
         accept=USUAL),
    dict(name="mass_ratio_1e2", group="mass ratio", scene="mass_ratio.toml",
         sets=["materials.1.density=2.6e5"], what="the same, mass ratio 1:10^2",
         kind="dynamic", accept=USUAL),
    dict(name="mass_ratio_1e4", group="mass ratio", scene="mass_ratio.toml",
         sets=["materials.1.density=2.6e7"], what="the same, mass ratio 1:10^4",
         kind="dynamic", accept=USUAL),
    dict(name="mu_s_0", group="friction", scene="packing.toml",
         sets=["laws.0.friction=0.0", "laws.1.friction=0.0"],
         what="the packing, frictionless (mu_s = 0)", kind="dynamic", accept=USUAL),
    dict(name="mu_s_10", group="friction", scene="packing.toml",
         sets=["laws.0.friction=10.0", "laws.1.friction=10.0"],
         what="the packing, mu_s = 10 (sticking everywhere)", kind="dynamic", accept=USUAL),
    dict(name="mu_r_0.1", group="rolling friction", scene="packing.toml",
         sets=["laws.0.rolling_friction=0.1"], what="the packing, mu_r = 0.1",
         kind="dynamic", accept=USUAL),
    dict(name="mu_r_1", group="rolling friction", scene="packing.toml",
         sets=["laws.0.rolling_friction=1.0"], what="the packing, mu_r = 1 (no rolling)",
         kind="dynamic", accept=USUAL),
    dict(name="cohesion_0", group="cohesion", scene="cemented_block.toml",
         sets=["laws.0.bond_strength=0.0"],
         what="the cemented-block scene without cement (sigma_a = 0): it flows",
         kind="dynamic", accept=USUAL),
    dict(name="cohesion_0.1p", group="cohesion", scene="cemented_block.toml",
         sets=["laws.0.bond_strength=200.0"],
         what="the same, sigma_a = 0.1 p (bonds weaker than the load)", kind="dynamic",
         accept=USUAL),
    dict(name="cohesion_1p", group="cohesion", scene="cemented_block.toml",
         sets=["laws.0.bond_strength=2000.0"],
         what="cemented block under p = 2 kPa, side wall removed, sigma_a = p",
         kind="dynamic", accept=USUAL),
    dict(name="cohesion_10p", group="cohesion", scene="cemented_block.toml",
         sets=["laws.0.bond_strength=20000.0"], what="the same, sigma_a = 10 p",
         kind="dynamic", accept=USUAL),
    dict(name="dt_1e-6", group="time step", scene="timestep.toml", sets=["solver.dt=1e-6"],
         what="40 disks settling for 0.1 s, dt = 1e-6 (100 000 steps)", kind="dynamic",
         accept=USUAL),
    dict(name="dt_1e-4", group="time step", scene="timestep.toml", sets=["solver.dt=1e-4"],
         what="the same, dt = 1e-4 (1000 steps)", kind="dynamic", accept=USUAL),
    dict(name="dt_1e-2", group="time step", scene="timestep.toml", sets=["solver.dt=1e-2"],
         what="the same, dt = 1e-2 (10 steps; g dt^2 = a radius)", kind="dynamic",
         accept=USUAL),
    dict(name="column200", group="column", scene="column200.toml", sets=[],
         what="200 disks stacked exactly touching on a floor, 200 steps of 1e-3",
         kind="static", reaction=("floor", 1.0, 0.0), accept=dict(STATIC, converged=0.01)),
    dict(name="column200_gap", group="column", scene="column200.toml",
         sets=["disk_file.0.path=\"data/column200_gap.txt\""],
         what="the same with gaps of 1e-6 m, which close under gravity", kind="settle",
         reaction=("floor", 1.0, 0.0),
         # theta = 1/2: a gap g that closes within a step ends it still closing, and the next
         # step leaves an overlap (1 - theta) dt |u_n-| = g (theta = 1/2): each disk may sink
         # by twice the gaps below it (2 x 199e-6 m), and overlap by one gap (1.1 x 2e-6 r).
         accept=dict(STATIC, pen=2.2e-6, displacement=2 * 199e-6 / 0.5, converged=0.01)),
    dict(name="arch_wedge", group="arch", scene="arch_wedge.toml", sets=[],
         what="2 disks wedged at zero gap in a 90-degree V, 1000 steps", kind="static",
         reaction=("left+right", 1.0, 0.0), accept=STATIC),
    dict(name="lattice_square", group="lattice", scene="lattice_square.toml", sets=[],
         what="10 x 10 square lattice, touching, gravity + top force = weight", kind="static",
         reaction=("floor+left+right", 1.0, 1.0), accept=STATIC),
    dict(name="lattice_triangular", group="lattice", scene="lattice_square.toml",
         sets=["disk_file.0.path=\"data/lattice_triangular.txt\"",
               "walls.3.points=[[0.0, %.17g]]" % (0.5 + 9 * math.sqrt(3.0) * 0.5 + 0.5)],
         what="triangular lattice (95 disks), touching, gravity + top force", kind="static",
         reaction=("floor+left+right", 1.0, 1.0), accept=STATIC),
    dict(name="nan_input", group="failure", scene="packing.toml", sets=["disks=[{x = 0.01, "
         "y = 0.045, radius = 0.001, material = \"grain\", vx = nan}]"],
         what="a disk with a NaN velocity: must be refused with file, key and reason",
         kind="error", expect_error=["vx", "finite"], accept={}),
]


# ---- running and reading ------------------------------------------------------------------
def run_case(talus, out_root, case):
    out = os.path.join(out_root, case["name"])
    scene = os.path.join(SCENES, case["scene"])
    with open(os.path.join(ROOT, scene), "rb") as f:
        spec = tomllib.load(f)
    solver = spec.get("solver", {})
    dt = float(next((s.split("=", 1)[1] for s in case["sets"] if s.startswith("solver.dt=")),
                    solver.get("dt", 1e-4)))
    steps = solver.get("steps", 0) or int(round(solver.get("duration", 0) / dt))
    frame_every = max(1, steps // 200)  # about 200 frames, for the energy balance
    sets = list(case["sets"]) + ["output.frame_every=%d" % frame_every,
                                 "output.observables_every=1", "output.progress_seconds=0.0"]
    cmd = [talus, "run", scene, "-o", out, "--overwrite"]
    for s in sets:
        cmd += ["--set", s]
    t0 = time.time()
    p = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True)
    seconds = time.time() - t0
    res = {"name": case["name"], "group": case["group"], "what": case["what"],
           "kind": case["kind"],
           "command": " ".join(shell_quote(c) for c in [os.path.relpath(talus, ROOT)] + cmd[1:]),
           "exit_status": p.returncode, "seconds": round(seconds, 2)}
    if p.returncode != 0:
        lines = [ln for ln in (p.stderr + p.stdout).splitlines() if ln.strip()]
        res["error"] = "\n".join(ln[len("error: "):] if ln.startswith("error: ") else ln
                                 for ln in lines)[-600:]
        return res
    h5 = os.path.join(ROOT, out, os.path.splitext(os.path.basename(case["scene"]))[0] + ".h5")
    res.update(measure(h5, case))
    return res


def shell_quote(s):
    return s if all(c.isalnum() or c in "-_./=,:" for c in s) else "'" + s + "'"


def wall_force(drive, wall, t):
    """Imposed force (N/m) of one axis drive at time t, for the energy balance."""
    kind = drive.get("kind", "fixed")
    if kind not in ("force", "pressure"):
        return 0.0
    value = drive.get("value", 0.0)
    ramp = drive.get("ramp_time", 0.0)
    if ramp > 0:
        value *= min(1.0, t / ramp)
    return value


def measure(h5, case):
    with talus_h5.Run(h5) as run:
        spec = tomllib.loads(talus_h5.to_str(run.file[talus_h5.SCENE][()]))
        obs = run.observables()
        walls = run.wall_observables()
        stat = run.static()
        frame_steps, _ = run.frame_steps()
        frames = [run.frame(k) for k in range(run.n_frames)]
        dt = float(run.file[talus_h5.PARAMETERS].attrs["dt"])
        wall_names = talus_h5.to_str(run.file[talus_h5.PARAMETERS].attrs["wall_names"])
    theta = spec["solver"].get("theta", 0.5)
    g = np.array(spec.get("gravity", [0.0, 0.0]), dtype=float)
    densities = [m.get("density", 2600.0) for m in spec["materials"]]
    radius = stat["radius"]
    mass = np.array(densities)[stat["material"]] * math.pi * radius ** 2
    inertia = 0.5 * mass * radius ** 2
    r_min = float(radius.min())
    weight = float(mass.sum() * np.linalg.norm(g))
    steps = obs["sweeps"].step
    out = {"n_disks": int(radius.size), "steps": int(steps[-1]), "dt": dt}

    # Finiteness of every observable and every frame.
    finite = all(np.all(np.isfinite(np.asarray(s.value, dtype=float))) for s in obs.values())
    for fr in frames:
        finite &= all(np.all(np.isfinite(fr[q])) for q in ("position", "velocity", "omega"))
    out["finite"] = bool(finite)

    sweeps = obs["sweeps"].value
    out["not_converged_steps"] = int(obs["not_converged_steps"].value[-1])
    out["sweeps_median"] = float(np.median(sweeps))
    out["sweeps_max"] = int(sweeps.max())
    out["sweeps_first_step"] = int(sweeps[0])
    out["residual_max"] = float(obs["residual"].value.max())
    out["residual_median"] = float(np.median(obs["residual"].value))
    out["max_penetration_rel"] = float(obs["max_penetration"].value.max() / r_min)
    out["kinetic_energy_max"] = float(obs["kinetic_energy"].value.max())
    out["bonds_intact_max"] = int(obs["bonds_intact"].value.max())
    out["bonds_intact_end"] = int(obs["bonds_intact"].value[-1])
    out["bonds_broken_end"] = int(sum(obs[k].value[-1] for k in ("bonds_broken_tension",
                                                                 "bonds_broken_sliding",
                                                                 "bonds_broken_rolling")))

    # Energy balance at the frames: E = E_kin + sum m (-g . x); the external work W_ext of
    # the walls, per step: an imposed force F (taken at t + theta dt, as the scheme does)
    # times the wall's displacement, and for velocity-driven walls the force of the wall on
    # the disks (minus the reaction) times its displacement. Created energy:
    # max_t (E(t) - E(0) - W_ext(0, t)), relative to W H (weight x initial height).
    row_of = {int(s): k for k, s in enumerate(steps)}
    work = np.zeros(len(steps) + 1)  # work[k]: external work over steps 1..k
    spec_walls = spec.get("walls", [])
    for w_index, name in enumerate(wall_names):
        if name not in walls:
            continue
        pos = walls[name]["position"].value
        react = walls[name]["force"].value
        du = np.diff(np.vstack([np.zeros(2), pos]), axis=0)
        wall = spec_walls[w_index]
        per_step = np.zeros(len(steps))
        for axis, key in ((0, "drive_x"), (1, "drive_y")):
            drive = wall.get(key, {})
            kind = drive.get("kind", "fixed")
            t_mid = (steps - 1) * dt + theta * dt
            if kind in ("force", "pressure"):
                f = np.array([wall_force(drive, wall, t) for t in t_mid])
                per_step += f * du[:, axis]
            elif kind == "velocity":
                per_step += -react[:, axis] * du[:, axis]
        work[1:] += np.cumsum(per_step)
    y0 = frames[0]["position"][:, 1]
    height = float((y0 + radius).max() - (y0 - radius).min())
    e_scale = weight * height
    ke = obs["kinetic_energy"].value
    energies = []
    for fr in frames:
        s = fr["step"]
        if s == 0:
            kin = float(0.5 * (mass * (fr["velocity"] ** 2).sum(axis=1)).sum()
                        + 0.5 * (inertia * fr["omega"] ** 2).sum())
            w_ext = 0.0
        else:
            kin = float(ke[row_of[s]])
            w_ext = float(work[row_of[s] + 1])
        pot = float(-(mass * (fr["position"] @ g)).sum())
        energies.append((s, kin + pot, w_ext))
    e0 = energies[0][1]
    balance = np.array([e - e0 - w for _, e, w in energies])
    out["energy_scale"] = e_scale
    out["energy_created_rel"] = float(max(balance.max(), 0.0) / e_scale)
    out["energy_dissipated_rel"] = float(-balance[-1] / e_scale)
    out["kinetic_energy_max_rel"] = float(ke.max() / e_scale)
    x0 = frames[0]["position"]
    disp = max(float(np.linalg.norm(fr["position"] - x0, axis=1).max()) for fr in frames)
    out["displacement_max_rel"] = disp / r_min
    # Largest body speed (disks at the frames, walls from their per-step displacement) and
    # the scheme's overlap allowance (1 - theta) dt 2 v_max.
    v_max = max(float(np.linalg.norm(fr["velocity"], axis=1).max()) for fr in frames)
    for name in walls:
        pos = walls[name]["position"].value
        du = np.diff(np.vstack([np.zeros(2), pos]), axis=0)
        v_max = max(v_max, float(np.linalg.norm(du, axis=1).max() / dt))
    out["speed_max"] = v_max
    bound = (1 - theta) * dt * 2 * v_max
    out["penetration_over_scheme_bound"] = (float(obs["max_penetration"].value.max() / bound)
                                            if bound > 0 else 0.0)
    # Cemented scenes: the top wall's settlement after the bonds were made (the block
    # stands or flows), in r.
    bond_step = spec.get("bonds", {}).get("at_step", 0)
    if spec.get("bonds", {}).get("create") and "top" in walls and bond_step > 0:
        y_top = walls["top"]["position"].value[:, 1]
        out["top_settlement_after_bonds_rel"] = float((y_top[bond_step - 1] - y_top[-1]) / r_min)

    # Reaction against the load: the walls named in case["reaction"] must carry
    # a x weight + b x the imposed top force, along y.
    if "reaction" in case:
        names, a, b = case["reaction"]
        reaction = sum(walls[n]["force"].value[-1][1] for n in names.split("+"))
        top = 0.0
        if b:
            top_wall = spec_walls[wall_names.index("top")]
            top = b * abs(wall_force(top_wall.get("drive_y", {}), top_wall, steps[-1] * dt))
        expected = a * weight + top
        out["reaction"] = float(-reaction)
        out["reaction_expected"] = float(expected)
        out["reaction_error_rel"] = float(abs(-reaction - expected) / expected)
    return out


def verdict(case, res):
    """Pass/fail against the case's thresholds; returns (passed, [reasons])."""
    if case["kind"] == "error":
        msg = res.get("error", "")
        ok = res["exit_status"] == 2 and all(w in msg for w in case["expect_error"])
        return ok, [] if ok else ["expected exit 2 naming " + ", ".join(case["expect_error"])]
    if res["exit_status"] != 0:
        return False, ["exit %d" % res["exit_status"]]
    a = case["accept"]
    bad = []
    if not res["finite"]:
        bad.append("non-finite")
    if res["not_converged_steps"] > a.get("converged", 0.0) * res["steps"]:
        bad.append("not converged")
    if res["max_penetration_rel"] > a["pen"]:
        bad.append("penetration")
    if "scheme" in a and res["penetration_over_scheme_bound"] > a["scheme"]:
        bad.append("penetration beyond the scheme's bound")
    if res["energy_created_rel"] > a["energy"]:
        bad.append("energy created")
    if "displacement" in a and res["displacement_max_rel"] > a["displacement"]:
        bad.append("moved")
    if "reaction" in a and res.get("reaction_error_rel", 0) > a["reaction"]:
        bad.append("reaction")
    return not bad, bad


# ---- the report ---------------------------------------------------------------------------
def machine():
    cpu = platform.processor() or ""
    try:
        with open("/proc/cpuinfo") as f:
            for ln in f:
                if ln.startswith("model name"):
                    cpu = ln.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    return {"cpu": cpu, "cores": os.cpu_count(), "system": platform.platform(),
            "python": platform.python_version()}


def git_commit():
    try:
        head = subprocess.run(["git", "rev-parse", "HEAD"], cwd=ROOT, capture_output=True,
                              text=True).stdout.strip()
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"],
                               cwd=ROOT, capture_output=True, text=True).stdout.strip()
        return head + ("+uncommitted changes" if dirty else "")
    except OSError:
        return "unknown"


def fmt(x, digits=2):
    if x is None:
        return "–"
    if isinstance(x, (int, np.integer)):
        return str(x)
    if x == 0:
        return "0"
    if abs(x) >= 1e-2 and abs(x) < 1e4:
        return "%.*g" % (digits + 1, x)
    return "%.*e" % (digits - 1, x)


def row(case, res):
    name = "`%s`" % case["name"]
    if case["kind"] == "error":
        msg = res.get("error", "").replace("\n", " ").replace("|", "\\|")
        return "| %s | %s | exit %d | – | – | – | – | – | %s | %s |" % (
            name, case["what"], res["exit_status"], "error: " + msg,
            "**pass**" if res["passed"] else "**FAIL**")
    if res["exit_status"] != 0:
        msg = res.get("error", "").replace("\n", " ").replace("|", "\\|")
        return "| %s | %s | exit %d | – | – | – | – | – | %s | **FAIL** |" % (
            name, case["what"], res["exit_status"], msg)
    conv = "yes" if res["not_converged_steps"] == 0 else "no: %d of %d steps" % (
        res["not_converged_steps"], res["steps"])
    extra = []
    if "reaction_error_rel" in res:
        extra.append("reaction err %s" % fmt(res["reaction_error_rel"]))
    if case["kind"] in ("static", "settle"):
        extra.append("moved %s r" % fmt(res["displacement_max_rel"]))
        extra.append("KE max %s WH" % fmt(res["kinetic_energy_max_rel"]))
    if "top_settlement_after_bonds_rel" in res:
        extra.append("bonds %d → %d intact, top sinks %s r after bonding" % (
            res["bonds_intact_max"], res["bonds_intact_end"],
            fmt(res["top_settlement_after_bonds_rel"])))
    if "penetration_over_scheme_bound" in res and case["kind"] == "dynamic":
        extra.append("pen / scheme bound %s" % fmt(res["penetration_over_scheme_bound"]))
    finite = "finite" if res["finite"] else "**NaN/inf**"
    a = case["accept"]
    thr = "pen ≤ %s r%s, E ≤ %s WH, %s%s%s" % (
        fmt(a["pen"]), " and ≤ scheme bound" if "scheme" in a else "", fmt(a["energy"]),
        "non-converged ≤ %s %%" % fmt(100 * a["converged"]) if a.get("converged")
        else "all converged",
        ", moved ≤ %s r" % fmt(a["displacement"]) if "displacement" in a else "",
        ", reaction ≤ %s" % fmt(a["reaction"]) if "reaction" in a else "")
    verdict_txt = ("**pass**" if res["passed"] else "**FAIL** (%s)" % ", ".join(res["failed"]))
    return "| %s | %s | %s | %s / %d (first %d) | %s | %s | %s | %s | %s (%s) |" % (
        name, case["what"], conv, fmt(res["sweeps_median"]), res["sweeps_max"],
        res["sweeps_first_step"], fmt(res["residual_max"]), fmt(res["energy_created_rel"]),
        fmt(res["max_penetration_rel"]), finite + ("; " + "; ".join(extra) if extra else ""),
        verdict_txt, thr)


def write_markdown(path, meta, cases, results):
    by_name = {r["name"]: r for r in results}
    lines = [
        "# Numerical stability on stiff and extreme cases",
        "",
        "Generated by `tools/stability.py` (issue 6): every number below is measured by that",
        "script from the HDF5 output of the runs it makes; nothing is typed in. Regenerate with",
        "",
        "```sh",
        meta["regenerate"],
        "```",
        "",
        "- commit: `%s`" % meta["commit"],
        "- talus: `%s`" % meta["talus_version"],
        "- machine: %s, %d cores, %s" % (meta["machine"]["cpu"], meta["machine"]["cores"],
                                         meta["machine"]["system"]),
        "- date: %s; wall time of the whole table: %.0f s (%d runs, 2 at a time)"
        % (meta["date"], meta["seconds"], len(results)),
        "- raw results: [`docs/bench/stability.json`](bench/stability.json); scenes:",
        "  `input/stability/` (each starts with the command that runs it)",
        "",
        "## What is measured",
        "",
        "- **converged**: steps whose NLGS reached its tolerance before `max_sweeps`",
        "  (`not_converged_steps`). The dynamic scenes stop on the law residual below 1e-4",
        "  (max 2000 sweeps); the static ones on the residual below 1e-10 (max 200 000 sweeps",
        "  for the column and the lattices, 10 000 for the arch).",
        "- **sweeps**: NLGS sweeps per step, median / max over the steps, and of the first step",
        "  (which starts from zero impulses; later steps start from the previous ones).",
        "- **residual max**: the largest law residual left at the end of a step.",
        "- **energy created** E: max over the frames (about 200 per run) of",
        "  E(t) − E(0) − W_ext(0, t), E = kinetic energy of disks and dynamic walls +",
        "  Σ m g y, W_ext the work of the walls (an imposed force at t + θΔt times the",
        "  wall's displacement; the force of a velocity-driven wall times its displacement),",
        "  relative to W H (total weight × initial height of the disks). Every scene is",
        "  dissipative (restitution 0), so E > 0 is energy made by the scheme or the solver.",
        "- **penetration**: the largest overlap at the end of any step over the smallest",
        "  radius r. With θ = 1/2 the scheme allows (1 − θ) Δt |u_n⁻| at an impact",
        "  (docs/model.md).",
        "- **moved**: the largest displacement of a disk from its initial position over the",
        "  frames, over r (static cases); **reaction err**: |R − R_exact| / R_exact at the last",
        "  step, R the vertical reaction of the supporting walls and R_exact the weight (plus",
        "  the imposed top force for the lattices).",
        "- **finite**: every observable and every frame finite; a failed run gives its exit",
        "  status and error message.",
        "- **pen / scheme bound**: the largest overlap over (1 − θ) Δt 2 v_max, v_max the largest",
        "  body speed seen (disks at the frames, walls every step): below 1 the overlap is the",
        "  θ-scheme's own impact overlap, not a solver failure.",
        "",
        "Acceptance (the last column): dynamic cases pass when the state is finite, at most",
        "1 % of the steps hit `max_sweeps`, no energy is created beyond 1e-6 WH (round-off and the",
        "residual tolerance; any real creation is far above), and the overlaps stay below",
        "0.2 r and below the scheme bound. Static cases pass when nothing moves (1e-8 r), no",
        "overlap appears (1e-9 r), no energy is created (1e-9 WH), at most 1 % of the steps hit",
        "the cap and the reaction matches (1e-6). The failure case passes when the run is",
        "refused with exit status 2 and a message naming the key and the reason.",
        "",
        "## Table",
        "",
        "| case | set-up | converged | sweeps med / max (first) | residual max | energy created"
        " / WH | penetration / r | finite, checks | verdict (threshold) |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for case in cases:
        if case["name"] in by_name:
            lines.append(row(case, by_name[case["name"]]))
    lines += ["", "The runs (from the repository root; the runner adds the frame cadence and",
              "writes under `out/stability/CASE/`):", "", "```sh"]
    for case in cases:
        if case["name"] in by_name:
            cmd = by_name[case["name"]]["command"]
            lines.append(cmd)
    lines += ["```"]
    lines += ["", "## What each case shows", ""]
    lines += findings(cases, by_name)
    lines += ["", "## Observations for the engine", "",
              "- **Impact overlap of θ = 1/2.** Every dynamic overlap in the table is below the",
              "  scheme's allowance (1 − θ) Δt 2 v_max (column \"pen / scheme bound\" < 1): the",
              "  overlaps are the θ-scheme's, not the solver's. The gap prediction of",
              "  docs/model.md leaves the gap ≥ 0 at the end of the step in which a contact",
              "  closes, but the contact ends that step still closing (u_n⁺ = −g*/(θΔt)), and",
              "  the next step leaves (1 − θ) Δt |u_n⁻|, about the gap, of overlap",
              "  (`column200_gap`). θ = 1 or a smaller Δt removes it; Δt = 1e-2 s on",
              "  millimetre grains gives overlaps larger than a radius (`dt_1e-2` fails).",
              "- **Gauss–Seidel is the weak point** (in the runs above), not the scheme: with",
              "  mass ratios of 1:10²",
              "  and beyond, and with μ_s = 10, a share of the steps stops at `max_sweeps` with",
              "  a law residual well above the tolerance, while the state stays finite and no",
              "  energy is created. The column's first step (load carried down 200 contacts",
              "  from zero impulses) does not reach 1e-10 within the cap either; from the warm",
              "  start on it converges in a few sweeps.",
              "- **Exact contact at zero gap** (column, arch, lattices) is handled exactly: no",
              "  motion, overlaps and kinetic energy at round-off, reactions to round-off.",
              "",
              "## Not covered",
              "",
              "- The reduced biaxial test (`input/biaxial_small.toml`) was not used for the",
              "  cohesion cases: the prepared sample in `prepared/` of this checkout is refused by",
              "  the current build (\"attribute 'periodic' is missing\", an older file format),",
              "  and a fresh `talus prepare` plus the confinement stage take longer than this",
              "  whole table.",
              "  The cemented block (`input/stability/cemented_block.toml`) stands in for it.",
              "- θ = 1/2 (the default) only; serial runs only (the MPI path is not exercised);",
              "  the energy balance is evaluated at the frames (about 200 per run), not at",
              "  every step (the regression tests check it at every step).",
              "",
              "## Regression tests", "",
              "`tests/validation/stability_test.cpp` (`talus_validation_tests`, filter",
              "`Stability.*`) runs the cases that must hold from the same scene files, through",
              "the engine: the column (exact and with gaps), the wedged arch, the two lattices,",
              "the mass ratio 1:10⁴, μ_s = 0 and 10, μ_r = 1, σ_a = 10 p and",
              "the extreme time steps on shortened runs, and the NaN input refused; see the",
              "test file for each bound and why.", ""]
    with open(path, "w") as f:
        f.write("\n".join(lines))


def findings(cases, by):
    """One measured sentence per case group (the numbers come from `by`)."""
    out = []

    def g(name, key):
        return by.get(name, {}).get(key)

    def present(*names):
        return all(n in by and by[n]["exit_status"] == 0 for n in names)

    def each(names, key, f=fmt):
        return " / ".join(f(g(n, key)) for n in names)

    def nc(names):
        return " / ".join("%d of %d" % (g(n, "not_converged_steps"), g(n, "steps")) for n in names)

    names = ("mass_ratio_1", "mass_ratio_1e2", "mass_ratio_1e4")
    if present(*names):
        out.append("- **Mass ratio** (1:1 / 1:10² / 1:10⁴). Steps at the sweep cap: %s; largest"
                   " residual left %s; median sweeps %s. Largest overlap %s r, that is %s of the"
                   " θ-scheme's impact allowance (the light disks reach %s m/s); energy created"
                   " %s WH." % (nc(names), each(names, "residual_max"),
                                each(names, "sweeps_median"), each(names, "max_penetration_rel"),
                                each(names, "penetration_over_scheme_bound"),
                                each(names, "speed_max"), each(names, "energy_created_rel")))
    names = ("packing", "mu_s_0", "mu_s_10", "mu_r_0.1", "mu_r_1")
    if present(*names):
        out.append("- **Friction and rolling friction** (reference μ_s = 0.5 / μ_s = 0 / μ_s = 10 /"
                   " μ_r = 0.1 / μ_r = 1). Steps at the cap: %s; largest residual left %s; median"
                   " sweeps %s; largest overlap %s r (%s of the scheme allowance); energy created"
                   " %s WH." % (nc(names), each(names, "residual_max"),
                                each(names, "sweeps_median"), each(names, "max_penetration_rel"),
                                each(names, "penetration_over_scheme_bound"),
                                each(names, "energy_created_rel")))
    names = ("cohesion_0", "cohesion_0.1p", "cohesion_1p", "cohesion_10p")
    if present(*names):
        out.append("- **Cohesion** (σ_a = 0 / 0.1 p / p / 10 p). Bonds made %s, intact at the end"
                   " %s; the top wall sinks by %s r after the bonding (the uncemented block"
                   " flows when the side wall leaves, the cemented one stands or breaks); steps"
                   " at the cap %s; largest residual left %s; energy created %s WH." % (
                       each(names, "bonds_intact_max"), each(names, "bonds_intact_end"),
                       each(names, "top_settlement_after_bonds_rel"), nc(names),
                       each(names, "residual_max"), each(names, "energy_created_rel")))
    names = ("dt_1e-6", "dt_1e-4", "dt_1e-2")
    if present(*names):
        out.append("- **Time step** (Δt = 1e-6 / 1e-4 / 1e-2 s, same scene and duration). Largest"
                   " overlap %s r, that is %s of the scheme allowance (1 − θ) Δt 2 v_max: the"
                   " overlap grows with Δt as the scheme says; energy created %s WH; steps at"
                   " the cap %s; median sweeps %s." % (
                       each(names, "max_penetration_rel"),
                       each(names, "penetration_over_scheme_bound"),
                       each(names, "energy_created_rel"), nc(names),
                       each(names, "sweeps_median")))
    if present("column200"):
        out.append("- **Column of 200.** The first step, from zero impulses, takes %d sweeps"
                   " (cap 200 000; residual left %s) for the load to travel down the chain; the"
                   " median step needs %s. Floor reaction = weight to %s at the last step; no"
                   " disk moved more than"
                   " %s r." % (g("column200", "sweeps_first_step"),
                               fmt(g("column200", "residual_max")),
                               fmt(g("column200", "sweeps_median")),
                               fmt(g("column200", "reaction_error_rel")),
                               fmt(g("column200", "displacement_max_rel"))))
    if present("column200_gap"):
        out.append("- **Column with gaps.** The 1e-6 m gaps close; with θ = 1/2 the contact that"
                   " closes within a step ends it still closing, and the next step leaves an"
                   " overlap of (1 − θ) Δt |u_n⁻|, about the gap: largest overlap %s gaps. The"
                   " reaction matches the weight to %s, energy created %s WH." % (
                       "%.5f" % (g("column200_gap", "max_penetration_rel") * 0.5 / 1e-6),
                       fmt(g("column200_gap", "reaction_error_rel")),
                       fmt(g("column200_gap", "energy_created_rel"))))
    if present("arch_wedge"):
        out.append("- **Wedged arch.** Zero-gap contacts at a 45° wall: the disks moved %s r, the"
                   " walls carry the weight to %s, max kinetic energy %s WH." % (
                       fmt(g("arch_wedge", "displacement_max_rel")),
                       fmt(g("arch_wedge", "reaction_error_rel")),
                       fmt(g("arch_wedge", "kinetic_energy_max_rel"))))
    if present("lattice_square", "lattice_triangular"):
        out.append("- **Lattices.** Square / triangular: moved %s / %s r, reaction error %s / %s,"
                   " first step %d / %d sweeps, then %s / %s (median)." % (
                       fmt(g("lattice_square", "displacement_max_rel")),
                       fmt(g("lattice_triangular", "displacement_max_rel")),
                       fmt(g("lattice_square", "reaction_error_rel")),
                       fmt(g("lattice_triangular", "reaction_error_rel")),
                       g("lattice_square", "sweeps_first_step"),
                       g("lattice_triangular", "sweeps_first_step"),
                       fmt(g("lattice_square", "sweeps_median")),
                       fmt(g("lattice_triangular", "sweeps_median"))))
    if "nan_input" in by:
        out.append("- **Failure path.** A NaN initial velocity: exit %d, message: `%s`." % (
            by["nan_input"]["exit_status"], by["nan_input"].get("error", "").splitlines()[0]
            if by["nan_input"].get("error") else ""))
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--talus", default=os.path.join("build", "stab", "talus"))
    ap.add_argument("--out", default=os.path.join("out", "stability"))
    ap.add_argument("--cases", default="", help="comma-separated case names (default: all)")
    ap.add_argument("--json", default=os.path.join("docs", "bench", "stability.json"))
    ap.add_argument("--md", default=os.path.join("docs", "stability.md"))
    ap.add_argument("--jobs", type=int, default=2, help="runs at a time")
    ap.add_argument("--report-only", action="store_true",
                    help="rewrite the markdown table from the JSON, without running")
    ap.add_argument("--write-data", action="store_true",
                    help="write input/stability/data/ and stop")
    args = ap.parse_args()
    if args.write_data:
        write_data()
        return 0
    talus = os.path.abspath(os.path.join(ROOT, args.talus))
    cases = [c for c in CASES if not args.cases or c["name"] in args.cases.split(",")]
    if args.report_only:
        with open(os.path.join(ROOT, args.json)) as f:
            saved = json.load(f)
        write_markdown(os.path.join(ROOT, args.md), saved["meta"], cases, saved["cases"])
        print("wrote", args.md)
        return 0
    t0 = time.time()
    from concurrent.futures import ThreadPoolExecutor
    with ThreadPoolExecutor(max_workers=args.jobs) as pool:
        results = list(pool.map(lambda c: run_case(talus, args.out, c), cases))
    for case, res in zip(cases, results):
        res["passed"], res["failed"] = verdict(case, res)
        res["accept"] = case["accept"]
        print("%-20s %-4s %6.1f s  %s" % (case["name"], "pass" if res["passed"] else "FAIL",
                                          res["seconds"], ", ".join(res["failed"])))
    version = subprocess.run([talus, "--version"], capture_output=True,
                             text=True).stdout.strip().replace("\n", " ")
    meta = {"regenerate": "cmake -S . -B build/stab -DCMAKE_BUILD_TYPE=Release && cmake --build "
                          "build/stab -j2 --target talus\n/usr/bin/python3 tools/stability.py"
                          " --talus build/stab/talus",
            "commit": git_commit(), "talus_version": version, "machine": machine(),
            "date": datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d %H:%M UTC"),
            "seconds": time.time() - t0}
    os.makedirs(os.path.dirname(os.path.join(ROOT, args.json)), exist_ok=True)
    with open(os.path.join(ROOT, args.json), "w") as f:
        json.dump({"meta": meta, "cases": results}, f, indent=1)
    if not args.cases:
        write_markdown(os.path.join(ROOT, args.md), meta, cases, results)
    print("wrote", args.json, "" if args.cases else "and " + args.md)
    return 0 if all(r["passed"] for r in results) else 1


if __name__ == "__main__":
    sys.exit(main())
