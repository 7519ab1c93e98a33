#!/usr/bin/env bash
# Effect of the NLGS stopping tolerance on a macroscopic result (issue 6): the reduced
# biaxial test (input/biaxial_small.toml, 400 cemented disks) to eps1 = 6 %, run with the
# scene's thesis criterion (sum_n, tolerance 5e-4) and with a ten times tighter one (5e-5),
# and with the contact-law residual at 1e-4 for comparison; compares the peak friction
# angle, the residual angle and the dilatancy angle, and writes docs/bench/tolerance_effect.json.
# Usage: tools/tolerance_effect.sh [-b BUILD_DIR] [-o OUT_DIR]
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build="$root/build/release"
out="$root/out/tolerance_effect"
while [[ $# -gt 0 ]]; do
  case "$1" in
    -b) build="$2"; shift 2 ;;
    -o) out="$2"; shift 2 ;;
    *) echo "tolerance_effect.sh: unknown argument '$1'" >&2; exit 2 ;;
  esac
done
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
talus="$build/talus"
[[ -x "$talus" ]] || { echo "tolerance_effect.sh: $talus not found; build first" >&2; exit 2; }
cd "$root"
[[ -f prepared/biaxial_small.sample.h5 ]] || "$talus" prepare input/biaxial_small.toml -q
mkdir -p "$out"
run() {  # name criterion tolerance
  "$talus" run input/biaxial_small.toml -o "$out/$1" --overwrite -q \
    --set biaxial.axial_strain=0.06 --set "solver.criterion=\"$2\"" --set "solver.tolerance=$3" \
    --set solver.max_sweeps=20000
}
start=$(date +%s)
run thesis sum_n 5e-4
run tight sum_n 5e-5
run residual residual 1e-4
/usr/bin/python3 - "$out" "$root/docs/bench/tolerance_effect.json" "$start" "$root/tools" <<'PY'
import json, sys, time, numpy as np
out, dest, start = sys.argv[1], sys.argv[2], float(sys.argv[3])
sys.path.insert(0, sys.argv[4])
import talus_h5  # noqa: E402
rows = {}
for name in ("thesis", "tight", "residual"):
    h5 = f"{out}/{name}/biaxial_small.h5"
    s = talus_h5.read_summary(talus_h5.summary_path(h5))
    with talus_h5.open_file(h5) as f:
        obs = f[talus_h5.OBSERVABLES]
        sweeps = np.asarray(obs["sweeps"]["value"]) if "sweeps" in obs else np.array([np.nan])
        wall = np.asarray(obs["wall_seconds"]["value"]) if "wall_seconds" in obs else np.array([np.nan])
    rows[name] = {"criterion": s["parameters"]["criterion"], "tolerance": s["parameters"]["tolerance"],
                  "peak_phi_deg": s["peak"]["phi_deg"], "peak_eps_q": s["peak"]["eps_q"],
                  "residual_phi_deg": s["residual"]["phi_deg"], "psi_deg": s["dilatancy"]["psi_deg"],
                  "mean_sweeps_per_step": float(np.nanmean(sweeps)),
                  "wall_seconds": float(wall[-1]) if wall.size else None}
d = {k: rows["tight"][k] - rows["thesis"][k] for k in ("peak_phi_deg", "residual_phi_deg", "psi_deg")}
res = {"date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()), "scene": "input/biaxial_small.toml",
       "axial_strain": 0.06, "runs": rows, "tight_minus_thesis": d, "script_seconds": time.time() - start}
json.dump(res, open(dest, "w"), indent=1)
print("| run | criterion | tolerance | sweeps/step | peak φ (°) | ε_q at peak | residual φ (°) | ψ (°) |")
print("|---|---|---|---|---|---|---|---|")
for n, r in rows.items():
    print(f"| {n} | {r['criterion']} | {r['tolerance']:g} | {r['mean_sweeps_per_step']:.1f} | "
          f"{r['peak_phi_deg']:.2f} | {r['peak_eps_q']:.4f} | {r['residual_phi_deg']:.2f} | {r['psi_deg']:.2f} |")
print(f"tight - thesis: peak {d['peak_phi_deg']:+.2f}°, residual {d['residual_phi_deg']:+.2f}°, psi {d['psi_deg']:+.2f}°")
PY
